//! Skybox (techniques.md §3): the background as six textures on a unit cube with the observer at
//! its centre, i.e. cube mapping seen directly.
//!
//! Lecture order: drawn first, with lighting, depth test, depth write and blending off, by a
//! camera at the origin with the main camera's orientation (rotation only), so translating
//! the camera never changes a sky pixel and all scene geometry draws over it. The view
//! direction through a pixel indexes the cube with the table of
//! [`crate::techniques::environment::cube_face_uv`].
//!
//! Limits: the sky is infinitely far (no parallax); for an orthographic main camera the
//! sky is seen through the same orthographic projection, so it shows a small patch.

use crate::error::Result;
use crate::frame::FrameStage;
use crate::frame::stage::{
    SceneInputs, StageParticipant, StagePass, StagePlace, StageSetup, StageTarget,
};
use crate::gpu::GpuCubeTexture;
use crate::gpu::{GpuContext, OverFramePipelines};
use crate::shaders;

/// Pipelines for the skybox, one per (colour format, sample count).
pub struct SkyboxRenderer {
    /// Layout of the sky's bind group (cube texture + sampler).
    pub group_layout: wgpu::BindGroupLayout,
    /// Seen from inside (no culling), depth test and write off.
    pipelines: OverFramePipelines,
}

impl SkyboxRenderer {
    /// Creates the shader and layouts; `frame_layout` is the renderer's group 0.
    pub fn new(setup: &StageSetup) -> Self {
        let (device, frame_layout) = (&setup.gpu.device, setup.frame_layout);
        let group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("skybox layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::Cube,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("skybox pipeline layout"),
            bind_group_layouts: &[Some(frame_layout), Some(&group_layout)],
            immediate_size: 0,
        });
        let shader = shaders::module(device, "skybox shader", "skybox");
        SkyboxRenderer {
            group_layout,
            pipelines: OverFramePipelines::new(
                "skybox pipeline",
                Some(layout),
                shader,
                ("vs_sky", "fs_sky"),
                None,
            ),
        }
    }

    /// The bind group showing `cube` as the sky.
    pub fn bind_group(&self, gpu: &GpuContext, cube: &GpuCubeTexture) -> wgpu::BindGroup {
        gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("skybox bind group"),
            layout: &self.group_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&cube.view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&cube.sampler),
                },
            ],
        })
    }
}

/// The sky at [`FrameStage::Skybox`], in the main view and in every capture that draws that
/// stage (mirror views, probe faces), for a scene whose environment says `skybox`.
impl StageParticipant for SkyboxRenderer {
    /// The bind group of the scene's environment cube.
    type Part = wgpu::BindGroup;

    const PLACE: StagePlace = StagePlace {
        id: "skybox",
        stage: FrameStage::Skybox,
        in_captures: true,
    };

    fn upload(&self, inputs: &SceneInputs) -> Result<Option<wgpu::BindGroup>> {
        let shown = inputs.data.environment.as_ref().is_some_and(|e| e.skybox);
        Ok(inputs
            .environment
            .filter(|_| shown)
            .map(|cube| self.bind_group(inputs.gpu, cube)))
    }

    fn prepare(&mut self, device: &wgpu::Device, _part: &Self::Part, target: &StageTarget) {
        let target = (target.format, target.sample_count);
        self.pipelines.prepare(device, target);
    }

    fn draw(
        &self,
        _gpu: &GpuContext,
        pass: &mut wgpu::RenderPass<'_>,
        sky_group: &wgpu::BindGroup,
        view: &StagePass,
    ) {
        if let Some(pipeline) = self.pipelines.get((view.format, view.sample_count)) {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, view.frame_group, &[]);
            pass.set_bind_group(1, sky_group, &[]);
            pass.draw(0..36, 0..1);
        }
    }
}
