//! The flare's GPU side: a visibility compute pass over the frame's depth and an additive
//! pass of instanced element quads.

use std::collections::HashMap;
use std::sync::Mutex;

use glam::Mat4;
use wgpu::util::DeviceExt;

use super::{LensFlare, light_screen_position};
use crate::gpu::GpuContext;
use crate::math::Light;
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

/// Shader and pipelines of lens flares.
pub struct FlareRenderer {
    shader: wgpu::ShaderModule,
    draw: HashMap<(wgpu::TextureFormat, u32), wgpu::RenderPipeline>,
    visibility: HashMap<bool, wgpu::ComputePipeline>,
}

/// One scene's flare on the GPU.
pub struct GpuFlare {
    /// The settings.
    pub flare: LensFlare,
    uniform: wgpu::Buffer,
    elements: wgpu::Buffer,
    visibility: wgpu::Buffer,
    readback: wgpu::Buffer,
    /// Bind groups made once and kept: the draw's per target kind, and the visibility
    /// pass's for the last depth view it read (a new view, after a resize, replaces it).
    draw_groups: Mutex<HashMap<(wgpu::TextureFormat, u32), wgpu::BindGroup>>,
    visibility_group: Mutex<Option<(wgpu::TextureView, wgpu::BindGroup)>>,
}

impl FlareRenderer {
    /// Creates the shader.
    pub fn new(gpu: &GpuContext) -> Self {
        FlareRenderer {
            shader: shaders::module(&gpu.device, "lens flare shader", "lens_flare"),
            draw: HashMap::new(),
            visibility: HashMap::new(),
        }
    }

    /// Builds (once) the pipelines for a target.
    pub fn prepare(&mut self, device: &wgpu::Device, format: wgpu::TextureFormat, samples: u32) {
        let shader = &self.shader;
        self.draw.entry((format, samples)).or_insert_with(|| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("lens flare pipeline"),
                layout: None,
                vertex: wgpu::VertexState {
                    module: shader,
                    entry_point: Some("vs_flare"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: crate::gpu::depth_state(false, wgpu::CompareFunction::Always),
                multisample: crate::gpu::multisample(samples),
                fragment: Some(wgpu::FragmentState {
                    module: shader,
                    entry_point: Some("fs_flare"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        // Additive colour; the frame's alpha is kept.
                        blend: Some(wgpu::BlendState {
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
                        }),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        });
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

    /// Uploads `flare`.
    pub fn flare(&self, gpu: &GpuContext, flare: &LensFlare) -> GpuFlare {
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
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("lens flare visibility readback"),
            size: 16,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        GpuFlare {
            flare: flare.clone(),
            uniform,
            elements,
            visibility,
            readback,
            draw_groups: Mutex::new(HashMap::new()),
            visibility_group: Mutex::new(None),
        }
    }

    /// Writes this frame's uniform; `false` when the light is behind the camera (no flare).
    pub fn update(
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
    pub fn record_visibility(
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
    pub fn draw(
        &self,
        gpu: &GpuContext,
        pass: &mut wgpu::RenderPass<'_>,
        target: (wgpu::TextureFormat, u32),
        f: &GpuFlare,
    ) {
        let Some(pipeline) = crate::gpu::prepared(self.draw.get(&target), "flare") else {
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

impl GpuFlare {
    /// Copies the last visibility (an `f32`) to `offset` of `buffer` (a multiple of 4).
    pub fn copy_visibility(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        (buffer, offset): (&wgpu::Buffer, u64),
    ) {
        encoder.copy_buffer_to_buffer(&self.visibility, 0, buffer, offset, 4);
    }

    /// Reads back the last visibility (0..1): the fraction of samples that saw the light.
    pub fn read_visibility(&self, gpu: &GpuContext) -> crate::Result<f32> {
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("lens flare visibility copy"),
            });
        encoder.copy_buffer_to_buffer(&self.visibility, 0, &self.readback, 0, 16);
        gpu.queue.submit([encoder.finish()]);
        let bytes = crate::gpu::map_read(gpu, &self.readback)?;
        let v = f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]);
        Ok(v)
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
