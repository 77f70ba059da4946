//! The renderer: GPU objects made from a [`SceneData`], and the frame's pass order.
//!
//! Data flows one way: [`SceneData`] → [`GpuScene`] (uploaded once) → [`Renderer::render`]
//! records the passes of [`FRAME_ORDER`] into any colour/depth views (an offscreen target in
//! tests and the CLI, a window surface in the viewer).

mod pipelines;
mod uniforms;

use std::collections::HashMap;

use wgpu::util::DeviceExt;

pub use pipelines::{CullMode, SurfacePipelineKey};
pub use uniforms::{FrameUniform, LightUniform, MaterialUniform, ObjectUniform};

use crate::assets::{ColorSpace, Image, Mesh, Vertex};
use crate::error::{Error, Result};
use crate::gpu::{GpuContext, GpuTexture, OffscreenTarget, RgbaImage, SamplerOptions};
use crate::scene::SceneData;

/// The stages of a frame, in the order they run. Captures render into their own targets
/// (dynamic cube maps, mirror views, impostors) before the main pass; the others draw into
/// the frame's target in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrameStage {
    /// Off-screen captures of the scene from other viewpoints.
    Captures,
    /// The background at infinity.
    Skybox,
    /// Lit, depth-tested, depth-writing surfaces.
    Opaque,
    /// Alpha-blended billboards and particles, depth test on, depth write off.
    Blended,
    /// Lens flare, additive, over the whole frame.
    LensFlare,
    /// 2D sprites and HUD, mapped 1:1 to pixels.
    Overlay,
}

/// The frame's pass order (DESIGN.md). Techniques plug into one of these stages.
pub const FRAME_ORDER: [FrameStage; 6] = [
    FrameStage::Captures,
    FrameStage::Skybox,
    FrameStage::Opaque,
    FrameStage::Blended,
    FrameStage::LensFlare,
    FrameStage::Overlay,
];

/// Where a frame goes: views of a colour and a depth attachment plus their format/samples.
pub struct FrameTarget<'a> {
    /// Colour view drawn into (multisampled under MSAA).
    pub color: &'a wgpu::TextureView,
    /// Resolve view under MSAA.
    pub resolve: Option<&'a wgpu::TextureView>,
    /// Depth view (same sample count as `color`).
    pub depth: &'a wgpu::TextureView,
    /// Colour format.
    pub format: wgpu::TextureFormat,
    /// Samples per pixel.
    pub sample_count: u32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl<'a> FrameTarget<'a> {
    /// The views of an offscreen target.
    pub fn offscreen(target: &'a OffscreenTarget) -> Self {
        let (color, resolve) = target.color_views();
        FrameTarget {
            color,
            resolve,
            depth: target.depth_view(),
            format: crate::gpu::COLOR_FORMAT,
            sample_count: target.sample_count,
            width: target.width,
            height: target.height,
        }
    }
}

/// A mesh on the GPU.
pub struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
}

impl GpuMesh {
    /// Uploads `mesh` (which must pass [`Mesh::validate`]).
    pub fn new(gpu: &GpuContext, mesh: &Mesh, label: &str) -> Result<Self> {
        mesh.validate()
            .map_err(|e| Error::InvalidArgument(format!("mesh {label}: {e}")))?;
        let vertices = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("{label} vertices")),
                contents: bytemuck::cast_slice(&mesh.vertices),
                usage: wgpu::BufferUsages::VERTEX,
            });
        let indices = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("{label} indices")),
                contents: bytemuck::cast_slice(&mesh.indices),
                usage: wgpu::BufferUsages::INDEX,
            });
        Ok(GpuMesh {
            vertices,
            indices,
            index_count: mesh.indices.len() as u32,
        })
    }
}

struct GpuMaterial {
    bind_group: wgpu::BindGroup,
    blended: bool,
}

/// Bind group layouts shared by every surface pipeline.
struct Layouts {
    frame: wgpu::BindGroupLayout,
    objects: wgpu::BindGroupLayout,
    material: wgpu::BindGroupLayout,
}

/// Owns the shaders, layouts and pipeline variants; renders [`GpuScene`]s.
pub struct Renderer {
    gpu: GpuContext,
    layouts: Layouts,
    surface_shader: wgpu::ShaderModule,
    surface_layout: wgpu::PipelineLayout,
    pipelines: HashMap<SurfacePipelineKey, wgpu::RenderPipeline>,
    white: GpuTexture,
}

/// A scene uploaded to the GPU.
pub struct GpuScene {
    /// The CPU description it was made from (animation reads it every frame).
    pub data: SceneData,
    meshes: Vec<GpuMesh>,
    materials: Vec<GpuMaterial>,
    _textures: Vec<GpuTexture>,
    frame_buffer: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
    object_buffer: wgpu::Buffer,
    object_group: wgpu::BindGroup,
}

impl Renderer {
    /// Creates the shared GPU state.
    pub fn new(gpu: &GpuContext) -> Result<Self> {
        let layouts = Layouts::new(&gpu.device);
        let surface_shader = gpu
            .device
            .create_shader_module(wgpu::include_wgsl!("lit.wgsl"));
        let surface_layout = gpu
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("surface pipeline layout"),
                bind_group_layouts: &[
                    Some(&layouts.frame),
                    Some(&layouts.objects),
                    Some(&layouts.material),
                ],
                immediate_size: 0,
            });
        let white_image = Image::from_rgba8(1, 1, vec![255; 4], ColorSpace::Srgb);
        let white = GpuTexture::new(
            gpu,
            &white_image,
            &SamplerOptions::nearest_exact(),
            "white texture",
        )?;
        gpu.check_validation()?;
        Ok(Renderer {
            gpu: gpu.clone(),
            layouts,
            surface_shader,
            surface_layout,
            pipelines: HashMap::new(),
            white,
        })
    }

    /// The GPU context.
    pub fn gpu(&self) -> &GpuContext {
        &self.gpu
    }

    /// Number of distinct surface pipelines built so far.
    pub fn pipeline_count(&self) -> usize {
        self.pipelines.len()
    }

    fn pipeline(&mut self, key: SurfacePipelineKey) -> &wgpu::RenderPipeline {
        let Renderer {
            gpu,
            surface_shader,
            surface_layout,
            pipelines,
            ..
        } = self;
        pipelines.entry(key).or_insert_with(|| {
            pipelines::surface_pipeline(&gpu.device, surface_layout, surface_shader, key)
        })
    }

    /// Uploads a scene.
    pub fn prepare(&self, data: SceneData) -> Result<GpuScene> {
        let gpu = &self.gpu;
        let textures = data
            .textures
            .iter()
            .map(|t| GpuTexture::new(gpu, &t.image, &t.sampler, &format!("texture {}", t.name)))
            .collect::<Result<Vec<_>>>()?;
        let materials = data
            .materials
            .iter()
            .map(|m| {
                let texture = m
                    .texture
                    .and_then(|i| textures.get(i))
                    .unwrap_or(&self.white);
                let uniform = MaterialUniform::from(m);
                let buffer = gpu
                    .device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some(&format!("material {} uniform", m.name)),
                        contents: bytemuck::bytes_of(&uniform),
                        usage: wgpu::BufferUsages::UNIFORM,
                    });
                let bind_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some(&format!("material {} bind group", m.name)),
                    layout: &self.layouts.material,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: buffer.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureView(&texture.view),
                        },
                        wgpu::BindGroupEntry {
                            binding: 2,
                            resource: wgpu::BindingResource::Sampler(&texture.sampler),
                        },
                    ],
                });
                GpuMaterial {
                    bind_group,
                    blended: m.base_color.w < 1.0,
                }
            })
            .collect::<Vec<_>>();
        let meshes = data
            .meshes
            .iter()
            .enumerate()
            .map(|(i, m)| GpuMesh::new(gpu, m, &format!("mesh {i}")))
            .collect::<Result<Vec<_>>>()?;
        for o in &data.objects {
            if o.mesh >= meshes.len() || o.material >= materials.len() {
                return Err(Error::InvalidArgument(format!(
                    "object {} refers to a mesh or material that does not exist",
                    o.name
                )));
            }
        }
        let frame_buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniform"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame bind group"),
            layout: &self.layouts.frame,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_buffer.as_entire_binding(),
            }],
        });
        let object_count = data.objects.len().max(1);
        let object_buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("object transforms"),
            size: (object_count * std::mem::size_of::<ObjectUniform>()) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let object_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("object bind group"),
            layout: &self.layouts.objects,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: object_buffer.as_entire_binding(),
            }],
        });
        gpu.check_validation()?;
        Ok(GpuScene {
            data,
            meshes,
            materials,
            _textures: textures,
            frame_buffer,
            frame_group,
            object_buffer,
            object_group,
        })
    }

    /// Records and submits one frame of `scene` at time `t` seconds into `target`.
    pub fn render(&mut self, scene: &GpuScene, t: f32, target: &FrameTarget) -> Result<()> {
        let gpu = self.gpu.clone();
        let aspect = target.width as f32 / target.height as f32;
        let camera = scene.data.camera_at(t);
        let frame = FrameUniform::new(&camera, aspect, scene.data.ambient, &scene.data.lights);
        gpu.queue
            .write_buffer(&scene.frame_buffer, 0, bytemuck::bytes_of(&frame));
        let objects: Vec<ObjectUniform> = scene
            .data
            .objects
            .iter()
            .map(|o| ObjectUniform::new(o.model_matrix(t)))
            .collect();
        if !objects.is_empty() {
            gpu.queue
                .write_buffer(&scene.object_buffer, 0, bytemuck::cast_slice(&objects));
        }
        let opaque_key = SurfacePipelineKey {
            format: target.format,
            sample_count: target.sample_count,
            cull: CullMode::Back,
            blended: false,
        };
        let blended_key = SurfacePipelineKey {
            blended: true,
            ..opaque_key
        };
        // Build the variants before the pass borrows them.
        self.pipeline(opaque_key);
        self.pipeline(blended_key);
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame encoder"),
            });
        {
            let bg = scene.data.background;
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("main pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target.color,
                    depth_slice: None,
                    resolve_target: target.resolve,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: bg.x as f64,
                            g: bg.y as f64,
                            b: bg.z as f64,
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: target.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            for stage in FRAME_ORDER {
                match stage {
                    FrameStage::Opaque => {
                        self.draw_surfaces(&mut pass, scene, &self.pipelines[&opaque_key], false)
                    }
                    FrameStage::Blended => {
                        self.draw_surfaces(&mut pass, scene, &self.pipelines[&blended_key], true)
                    }
                    // No technique of these stages exists yet; they keep their place in
                    // the order so that later ones slot in without reordering the frame.
                    FrameStage::Captures
                    | FrameStage::Skybox
                    | FrameStage::LensFlare
                    | FrameStage::Overlay => {}
                }
            }
        }
        gpu.queue.submit([encoder.finish()]);
        gpu.check_validation()
    }

    fn draw_surfaces(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        scene: &GpuScene,
        pipeline: &wgpu::RenderPipeline,
        blended: bool,
    ) {
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &scene.frame_group, &[]);
        pass.set_bind_group(1, &scene.object_group, &[]);
        for (i, o) in scene.data.objects.iter().enumerate() {
            let material = &scene.materials[o.material];
            if material.blended != blended {
                continue;
            }
            let mesh = &scene.meshes[o.mesh];
            pass.set_bind_group(2, &material.bind_group, &[]);
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            let instance = i as u32;
            pass.draw_indexed(0..mesh.index_count, 0, instance..instance + 1);
        }
    }

    /// Renders one frame offscreen and reads it back.
    pub fn render_image(
        &mut self,
        scene: &GpuScene,
        t: f32,
        width: u32,
        height: u32,
        msaa: bool,
    ) -> Result<RgbaImage> {
        let target = OffscreenTarget::new(&self.gpu, width, height, msaa)?;
        self.render(scene, t, &FrameTarget::offscreen(&target))?;
        target.read(&self.gpu)
    }
}

impl Layouts {
    fn new(device: &wgpu::Device) -> Self {
        let uniform = |binding, visibility| wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let frame = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame layout"),
            entries: &[uniform(
                0,
                wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
            )],
        });
        let objects = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("objects layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: true },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let material = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("material layout"),
            entries: &[
                uniform(0, wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        Layouts {
            frame,
            objects,
            material,
        }
    }
}

/// The vertex layout of [`Vertex`].
pub const VERTEX_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: std::mem::size_of::<Vertex>() as u64,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Float32x4],
};
