//! The flare's GPU side: a visibility compute pass over the frame's depth and an additive
//! pass of instanced element quads.

use std::collections::HashMap;
use std::sync::Mutex;

use glam::Mat4;
use wgpu::util::DeviceExt;

use super::{LensFlare, light_screen_position};
use crate::error::Result;
use crate::frame::stage::{
    SceneInputs, StageParticipant, StagePass, StagePlace, StageReading, StageTarget,
};
use crate::frame::{FrameContext, FrameStage};
use crate::gpu::{GpuContext, OverFramePipelines};
use crate::math::Light;
use crate::scene::SceneData;
use crate::shaders;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FlareUniform {
    light: [f32; 4],
    params: [f32; 4],
    viewport: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ElementGpu {
    t_size_shape: [f32; 4],
    color: [f32; 4],
}

/// Radius of the visibility samples around the light, pixels.
pub const SAMPLE_RADIUS: f32 = 6.0;

/// The name of the flare's [`StageReading`]: the fraction (0..1) of the depth samples
/// around the light that saw it, in the last frame.
pub const VISIBILITY_READING: &str = "lens flare visibility";

/// Shader and pipelines of lens flares.
pub struct FlareRenderer {
    shader: wgpu::ShaderModule,
    /// The elements, added over the frame.
    draw: OverFramePipelines,
    visibility: HashMap<bool, wgpu::ComputePipeline>,
}

/// One scene's flare on the GPU.
pub struct GpuFlare {
    /// The settings.
    pub flare: LensFlare,
    uniform: wgpu::Buffer,
    elements: wgpu::Buffer,
    visibility: wgpu::Buffer,
    /// Bind groups made once and kept: the draw's per target kind, and the visibility
    /// pass's for the last depth view it read (a new view, after a resize, replaces it).
    draw_groups: Mutex<HashMap<(wgpu::TextureFormat, u32), wgpu::BindGroup>>,
    visibility_group: Mutex<Option<(wgpu::TextureView, wgpu::BindGroup)>>,
}

impl FlareRenderer {
    /// Creates the shader.
    pub fn new(gpu: &GpuContext) -> Self {
        let shader = shaders::module(&gpu.device, "lens flare shader", "lens_flare");
        // Additive colour; the frame's alpha is kept.
        let add = wgpu::BlendState {
            color: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::One,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            },
            alpha: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::Zero,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            },
        };
        FlareRenderer {
            draw: OverFramePipelines::new(
                "lens flare pipeline",
                None,
                shader.clone(),
                ("vs_flare", "fs_flare"),
                Some(add),
            ),
            shader,
            visibility: HashMap::new(),
        }
    }

    /// Uploads `flare`.
    fn flare(&self, gpu: &GpuContext, flare: &LensFlare) -> GpuFlare {
        let device = &gpu.device;
        let elements: Vec<ElementGpu> = flare
            .elements
            .iter()
            .map(|e| ElementGpu {
                t_size_shape: [e.t, e.size, e.shape.shader_shape() as f32, 0.0],
                color: e.color.extend(1.0).to_array(),
            })
            .collect();
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("lens flare uniform"),
            size: std::mem::size_of::<FlareUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let elements = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("lens flare elements"),
            contents: bytemuck::cast_slice(&elements),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let visibility = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("lens flare visibility"),
            size: 16,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        GpuFlare {
            flare: flare.clone(),
            uniform,
            elements,
            visibility,
            draw_groups: Mutex::new(HashMap::new()),
            visibility_group: Mutex::new(None),
        }
    }

    /// Writes this frame's uniform; `false` when the light is behind the camera (no flare).
    fn write_uniform(
        &self,
        gpu: &GpuContext,
        f: &GpuFlare,
        view_proj: Mat4,
        lights: &[Light],
        size: (u32, u32),
    ) -> bool {
        let Some((ndc, depth)) = lights
            .get(f.flare.light)
            .and_then(|l| light_screen_position(view_proj, l))
        else {
            return false;
        };
        let u = FlareUniform {
            light: [ndc.x, ndc.y, depth, 1.0],
            params: [
                f.flare.intensity,
                SAMPLE_RADIUS,
                size.0 as f32 / size.1 as f32,
                0.0,
            ],
            viewport: [size.0 as f32, size.1 as f32, 0.0, 0.0],
        };
        gpu.queue
            .write_buffer(&f.uniform, 0, bytemuck::bytes_of(&u));
        true
    }

    /// Records the visibility samples over `depth` (multisampled when `samples > 1`).
    fn record_visibility(
        &self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        f: &GpuFlare,
        depth: &wgpu::TextureView,
        samples: u32,
    ) {
        let msaa = samples > 1;
        let Some(pipeline) = crate::gpu::prepared(self.visibility.get(&msaa), "flare visibility")
        else {
            return;
        };
        let mut cached = f
            .visibility_group
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if cached.as_ref().is_none_or(|(view, _)| view != depth) {
            let group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("lens flare visibility bind group"),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: f.uniform.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: if msaa { 4 } else { 3 },
                        resource: wgpu::BindingResource::TextureView(depth),
                    },
                    wgpu::BindGroupEntry {
                        binding: 5,
                        resource: f.visibility.as_entire_binding(),
                    },
                ],
            });
            *cached = Some((depth.clone(), group));
        }
        let Some((_, group)) = cached.as_ref() else {
            return;
        };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("lens flare visibility pass"),
            timestamp_writes: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.dispatch_workgroups(1, 1, 1);
    }

    /// Draws the elements additively (after [`FlareRenderer::record_visibility`]).
    fn draw_elements(
        &self,
        gpu: &GpuContext,
        pass: &mut wgpu::RenderPass<'_>,
        target: (wgpu::TextureFormat, u32),
        f: &GpuFlare,
    ) {
        let Some(pipeline) = self.draw.get(target) else {
            return;
        };
        let mut groups = f
            .draw_groups
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        let group = groups.entry(target).or_insert_with(|| {
            gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("lens flare bind group"),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: f.uniform.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: f.elements.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: f.visibility.as_entire_binding(),
                    },
                ],
            })
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &*group, &[]);
        pass.draw(0..6, 0..f.flare.elements.len() as u32);
    }
}

/// The flare at [`FrameStage::LensFlare`], in the main view only: its visibility pass reads
/// the depth the surfaces wrote (so the core ends the main pass before it), then its
/// elements are added over the frame.
impl StageParticipant for FlareRenderer {
    type Part = GpuFlare;

    const PLACE: StagePlace = StagePlace {
        id: "lens-flare",
        stage: FrameStage::LensFlare,
        in_captures: false,
    };

    /// On wgpu's GL backend the visibility pass cannot be built: it reads the depth buffer
    /// with `textureLoad` in a compute shader, which the GLSL translation lacks (and GLSL
    /// has no multisampled shadow sampler to do it another way).
    fn fit_to_adapter(&self, data: &mut SceneData, backend: wgpu::Backend) -> Option<String> {
        (backend == wgpu::Backend::Gl && data.lens_flare.take().is_some()).then(|| {
            "the lens flare needs to read the depth buffer in a compute shader \
             (textureLoad of a depth texture), which wgpu's GL backend cannot do"
                .to_string()
        })
    }

    fn upload(&self, inputs: &SceneInputs) -> Result<Option<GpuFlare>> {
        Ok(inputs
            .data
            .lens_flare
            .as_ref()
            .map(|f| self.flare(inputs.gpu, f)))
    }

    /// The elements' pipeline for the target, and the visibility passes (single- and
    /// multisampled depth).
    fn prepare(&mut self, device: &wgpu::Device, _part: &Self::Part, target: &StageTarget) {
        let target = (target.format, target.sample_count);
        self.draw.prepare(device, target);
        let shader = &self.shader;
        for msaa in [false, true] {
            self.visibility.entry(msaa).or_insert_with(|| {
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some("lens flare visibility"),
                    layout: None,
                    module: shader,
                    entry_point: Some(if msaa {
                        "cs_visibility_msaa"
                    } else {
                        "cs_visibility"
                    }),
                    compilation_options: Default::default(),
                    cache: None,
                })
            });
        }
    }

    fn update(&self, gpu: &GpuContext, f: &GpuFlare, ctx: &FrameContext) -> bool {
        let view_proj = ctx.projection * ctx.camera.view();
        self.write_uniform(gpu, f, view_proj, &ctx.lights, ctx.size)
    }

    fn reads_depth(&self) -> bool {
        true
    }

    fn record_depth_read(
        &self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        f: &GpuFlare,
        (depth, samples): (&wgpu::TextureView, u32),
    ) {
        self.record_visibility(gpu, encoder, f, depth, samples);
    }

    fn draw(
        &self,
        gpu: &GpuContext,
        pass: &mut wgpu::RenderPass<'_>,
        f: &GpuFlare,
        view: &StagePass,
    ) {
        self.draw_elements(gpu, pass, (view.format, view.sample_count), f);
    }

    fn readings<'a>(&self, f: &'a GpuFlare) -> Vec<StageReading<'a>> {
        vec![StageReading {
            name: VISIBILITY_READING,
            buffer: &f.visibility,
        }]
    }
}

#[cfg(test)]
mod layout_tests {
    use super::*;

    #[test]
    fn uniform_sizes_match_naga_layouts_of_the_wgsl_structs() {
        crate::shaders::layout::assert_sizes(
            "lens_flare",
            &[
                ("Flare", std::mem::size_of::<FlareUniform>()),
                ("Element", std::mem::size_of::<ElementGpu>()),
            ],
        );
    }
}
