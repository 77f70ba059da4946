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

use std::collections::HashMap;

use crate::gpu::GpuContext;
use crate::shaders;
use crate::techniques::environment::GpuCubeTexture;

/// Pipelines for the skybox, one per (colour format, sample count).
pub struct SkyboxRenderer {
    shader: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
    /// Layout of the sky's bind group (cube texture + sampler).
    pub group_layout: wgpu::BindGroupLayout,
    pipelines: HashMap<(wgpu::TextureFormat, u32), wgpu::RenderPipeline>,
}

impl SkyboxRenderer {
    /// Creates the shader and layouts; `frame_layout` is the renderer's group 0.
    pub fn new(gpu: &GpuContext, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let device = &gpu.device;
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
            shader,
            layout,
            group_layout,
            pipelines: HashMap::new(),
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

    /// Builds (once) the pipeline for a target.
    pub fn prepare(&mut self, device: &wgpu::Device, format: wgpu::TextureFormat, samples: u32) {
        let SkyboxRenderer {
            shader,
            layout,
            pipelines,
            ..
        } = self;
        pipelines.entry((format, samples)).or_insert_with(|| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("skybox pipeline"),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module: shader,
                    entry_point: Some("vs_sky"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                // Seen from inside: no culling.
                primitive: wgpu::PrimitiveState::default(),
                // Depth test and write off (the attachment is still declared).
                depth_stencil: crate::gpu::depth_state(false, wgpu::CompareFunction::Always),
                multisample: crate::gpu::multisample(samples),
                fragment: Some(wgpu::FragmentState {
                    module: shader,
                    entry_point: Some("fs_sky"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        });
    }

    /// Draws the sky (call [`SkyboxRenderer::prepare`] for this target first).
    pub fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        format: wgpu::TextureFormat,
        samples: u32,
        frame_group: &wgpu::BindGroup,
        sky_group: &wgpu::BindGroup,
    ) {
        if let Some(pipeline) =
            crate::gpu::prepared(self.pipelines.get(&(format, samples)), "skybox")
        {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, frame_group, &[]);
            pass.set_bind_group(1, sky_group, &[]);
            pass.draw(0..36, 0..1);
        }
    }
}
