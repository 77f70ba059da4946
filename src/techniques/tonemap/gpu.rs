//! The HDR frame's attachments and the tone-mapping pass (`tonemap.wgsl`): the frame's
//! output (`frame::output`) whenever a scene maps its tones.

use std::collections::HashMap;

use super::{ToneMapper, ToneMapping};
use crate::frame::DebugView;
use crate::frame::output::{FrameOutput, OutputAttachments};
use crate::gpu::GpuContext;
use crate::gpu::layout::{bind_entries, layout_entry, uniform_buffer};
use crate::scene::SceneData;

/// The format of the HDR frame: half floats, renderable, blendable and multisampled on
/// every backend mappa runs on (WebGPU's core set included).
pub const HDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// `tonemap.wgsl`'s `ToneUniform`.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ToneUniform {
    /// `2^EV`.
    pub scale: f32,
    /// Padding to 16 bytes.
    pub pad: [u32; 3],
}

impl ToneUniform {
    /// The uniform of `mapping`.
    pub fn of(mapping: &ToneMapping) -> Self {
        ToneUniform {
            scale: mapping.scale(),
            pad: [0; 3],
        }
    }
}

/// Owns the HDR attachments of the last frame size and the tone-mapping pipelines (one
/// per output format, sample count and mapper: the mapper is the shader's `TONE_MAPPER`
/// constant).
pub struct ToneMapPass {
    shader: wgpu::ShaderModule,
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    pipelines: HashMap<(wgpu::TextureFormat, u32, ToneMapper), wgpu::RenderPipeline>,
    uniform: wgpu::Buffer,
    /// (width, height, samples) and the attachments made for them.
    attachments: Option<((u32, u32, u32), OutputAttachments)>,
}

impl ToneMapPass {
    /// The pass's layouts and uniform; pipelines and attachments are made on first use.
    pub fn new(gpu: &GpuContext) -> Self {
        let device = &gpu.device;
        let shader = crate::shaders::module(device, "tone mapping shader", "tonemap");
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tone mapping layout"),
            entries: &[
                layout_entry(
                    0,
                    fragment,
                    wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                ),
                layout_entry(1, fragment, uniform_buffer(false)),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("tone mapping pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("tone mapping uniform"),
            size: std::mem::size_of::<ToneUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        ToneMapPass {
            shader,
            layout,
            pipeline_layout,
            pipelines: HashMap::new(),
            uniform,
            attachments: None,
        }
    }

    /// The HDR attachments ([`HDR_FORMAT`]) of a `width × height` frame of `samples`
    /// samples, made again only when one of those changed.
    pub fn hdr_attachments(
        &mut self,
        gpu: &GpuContext,
        (width, height, samples): (u32, u32, u32),
    ) -> OutputAttachments {
        let key = (width, height, samples);
        if let Some((made_for, views)) = &self.attachments
            && *made_for == key
        {
            return views.clone();
        }
        let texture = |label: &str, samples: u32, usage: wgpu::TextureUsages| {
            crate::gpu::attachment_view(gpu, label, (width, height, samples), (HDR_FORMAT, usage))
        };
        let resolved = texture(
            "HDR frame",
            1,
            wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC,
        );
        let views = if samples > 1 {
            OutputAttachments {
                color: texture(
                    "HDR frame (multisampled)",
                    samples,
                    wgpu::TextureUsages::empty(),
                ),
                resolve: Some(resolved),
                format: HDR_FORMAT,
            }
        } else {
            OutputAttachments {
                color: resolved,
                resolve: None,
                format: HDR_FORMAT,
            }
        };
        self.attachments = Some((key, views.clone()));
        views
    }

    /// Records the pass: every pixel of `source` (a one-sample HDR view) mapped by
    /// `mapping` into `dest` (`format`, `samples`), which it covers.
    pub fn record(
        &mut self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        source: &wgpu::TextureView,
        (dest, format, samples): (&wgpu::TextureView, wgpu::TextureFormat, u32),
        mapping: &ToneMapping,
    ) {
        gpu.queue.write_buffer(
            &self.uniform,
            0,
            bytemuck::bytes_of(&ToneUniform::of(mapping)),
        );
        let (shader, layout) = (&self.shader, &self.pipeline_layout);
        let key = (format, samples, mapping.mapper);
        let pipeline = self.pipelines.entry(key).or_insert_with(|| {
            let constants = [("TONE_MAPPER", f64::from(mapping.mapper.code()))];
            let options = wgpu::PipelineCompilationOptions {
                constants: &constants,
                zero_initialize_workgroup_memory: false,
            };
            gpu.device
                .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some("tone mapping pipeline"),
                    layout: Some(layout),
                    vertex: wgpu::VertexState {
                        module: shader,
                        entry_point: Some("vs_fullscreen_triangle"),
                        compilation_options: options.clone(),
                        buffers: &[],
                    },
                    primitive: Default::default(),
                    depth_stencil: None,
                    multisample: wgpu::MultisampleState {
                        count: samples,
                        ..Default::default()
                    },
                    fragment: Some(wgpu::FragmentState {
                        module: shader,
                        entry_point: Some("fs_tonemap"),
                        compilation_options: options,
                        targets: &[Some(format.into())],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
        });
        let group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tone mapping group"),
            layout: &self.layout,
            entries: &bind_entries(&[
                (0, wgpu::BindingResource::TextureView(source)),
                (1, self.uniform.as_entire_binding()),
            ]),
        });
        let mut pass = crate::gpu::begin_color_pass(encoder, "tone mapping pass", dest);
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.draw(0..3, 0..1);
    }
}

/// A scene that maps its tones (techniques.md §14) is drawn into half floats and mapped
/// into the target at the end; debug views show values, unmapped, and a scene whose
/// mapping is the identity draws into the target directly.
impl FrameOutput for ToneMapPass {
    fn id(&self) -> &'static str {
        "tone-mapping"
    }

    fn takes(&self, data: &SceneData, debug_view: DebugView) -> bool {
        !data.tone_mapping.is_identity() && debug_view == DebugView::None
    }

    fn attachments(&mut self, gpu: &GpuContext, size: (u32, u32, u32)) -> OutputAttachments {
        self.hdr_attachments(gpu, size)
    }

    fn record(
        &mut self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        data: &SceneData,
        drawn: &OutputAttachments,
        dest: (&wgpu::TextureView, wgpu::TextureFormat, u32),
    ) {
        ToneMapPass::record(
            self,
            gpu,
            encoder,
            drawn.resolved(),
            dest,
            &data.tone_mapping,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_uniform_is_its_wgsl_twins_size() {
        crate::shaders::layout::assert_sizes(
            "tonemap",
            &[("ToneUniform", std::mem::size_of::<ToneUniform>())],
        );
    }
}
