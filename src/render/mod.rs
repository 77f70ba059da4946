//! The renderer: GPU objects made from a [`SceneData`], and the frame's pass order.
//!
//! Data flows one way: [`SceneData`] → [`GpuScene`] (uploaded once) → [`Renderer::render`]
//! records the passes of [`FRAME_ORDER`] into any colour/depth views (an offscreen target in
//! tests and the CLI, a window surface in the viewer).

mod pipelines;
pub mod shaders;
mod uniforms;

use std::collections::HashMap;

use wgpu::util::DeviceExt;

pub use pipelines::{CullMode, SurfacePipelineKey};
pub use uniforms::{FrameUniform, LightUniform, MaterialUniform, ObjectUniform};

use crate::assets::{ColorSpace, Image, Mesh, Vertex};
use crate::error::{Error, Result};
use crate::gpu::{GpuContext, GpuTexture, OffscreenTarget, RgbaImage, SamplerOptions};
use crate::scene::{MaterialData, SceneData};
use crate::techniques::environment::{CubeImage, GpuCubeTexture};
use crate::techniques::skybox::SkyboxRenderer;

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
    skybox: SkyboxRenderer,
    white: GpuTexture,
    black_cube: GpuCubeTexture,
}

/// A scene uploaded to the GPU.
pub struct GpuScene {
    /// The CPU description it was made from (animation reads it every frame).
    pub data: SceneData,
    meshes: Vec<GpuMesh>,
    materials: Vec<GpuMaterial>,
    _textures: Vec<GpuTexture>,
    _environment: Option<GpuCubeTexture>,
    sky_group: Option<wgpu::BindGroup>,
    main_view: SceneView,
    object_buffer: wgpu::Buffer,
    object_group: wgpu::BindGroup,
}

/// One viewpoint's frame uniform (the main camera, a cube face, a mirror view).
struct SceneView {
    buffer: wgpu::Buffer,
    group: wgpu::BindGroup,
}

impl SceneView {
    fn new(gpu: &GpuContext, layout: &wgpu::BindGroupLayout, label: &str) -> Self {
        let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&format!("{label} frame uniform")),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("{label} frame bind group")),
            layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: buffer.as_entire_binding(),
            }],
        });
        SceneView { buffer, group }
    }
}

/// How one pass draws the scene.
struct DrawSpec<'a> {
    frame_group: &'a wgpu::BindGroup,
    format: wgpu::TextureFormat,
    sample_count: u32,
    cull: CullMode,
    /// An object left out (the probe's or the mirror's own).
    exclude: Option<usize>,
}

impl Renderer {
    /// Creates the shared GPU state.
    pub fn new(gpu: &GpuContext) -> Result<Self> {
        let layouts = Layouts::new(&gpu.device);
        let surface_shader =
            shaders::module(&gpu.device, "surface shader", shaders::surface_source());
        let skybox = SkyboxRenderer::new(gpu, &layouts.frame);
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
        let black = Image::from_rgba8(1, 1, vec![0, 0, 0, 255], ColorSpace::Srgb);
        let black_cube = CubeImage::from_faces(std::array::from_fn(|_| black.clone()))
            .map_err(Error::InvalidArgument)?;
        let black_cube = GpuCubeTexture::new(gpu, &black_cube, "black cube (no environment)")?;
        gpu.check_validation()?;
        Ok(Renderer {
            gpu: gpu.clone(),
            layouts,
            surface_shader,
            surface_layout,
            pipelines: HashMap::new(),
            skybox,
            white,
            black_cube,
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
        let environment = match &data.environment {
            Some(env) => Some(GpuCubeTexture::new(gpu, &env.cube, "environment cube")?),
            None => None,
        };
        let sky_group = match (&data.environment, &environment) {
            (Some(env), Some(cube)) if env.skybox => Some(self.skybox.bind_group(gpu, cube)),
            _ => None,
        };
        let env_cube = environment.as_ref().unwrap_or(&self.black_cube);
        let materials = data
            .materials
            .iter()
            .map(|m| {
                let env_image = m
                    .env_image
                    .and_then(|i| textures.get(i))
                    .unwrap_or(&self.white);
                self.material(
                    m,
                    &textures,
                    env_cube,
                    (&env_image.view, &env_image.sampler),
                )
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
        let main_view = SceneView::new(gpu, &self.layouts.frame, "main view");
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
            _environment: environment,
            sky_group,
            main_view,
            object_buffer,
            object_group,
        })
    }

    /// The bind group of material `m`, reflecting `env_cube` and with `env_image` as its
    /// sphere map / mirror image.
    fn material(
        &self,
        m: &MaterialData,
        textures: &[GpuTexture],
        env_cube: &GpuCubeTexture,
        env_image: (&wgpu::TextureView, &wgpu::Sampler),
    ) -> GpuMaterial {
        let gpu = &self.gpu;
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
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(&env_cube.view),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::Sampler(&env_cube.sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: wgpu::BindingResource::TextureView(env_image.0),
                },
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: wgpu::BindingResource::Sampler(env_image.1),
                },
            ],
        });
        GpuMaterial {
            bind_group,
            blended: m.base_color.w < 1.0,
        }
    }

    /// Records and submits one frame of `scene` at time `t` seconds into `target`.
    pub fn render(&mut self, scene: &GpuScene, t: f32, target: &FrameTarget) -> Result<()> {
        let gpu = self.gpu.clone();
        let aspect = target.width as f32 / target.height as f32;
        let camera = scene.data.camera_at(t);
        let frame = FrameUniform::new(&camera, aspect, scene.data.ambient, &scene.data.lights);
        gpu.queue
            .write_buffer(&scene.main_view.buffer, 0, bytemuck::bytes_of(&frame));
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
        let spec = DrawSpec {
            frame_group: &scene.main_view.group,
            format: target.format,
            sample_count: target.sample_count,
            cull: CullMode::Back,
            exclude: None,
        };
        self.prepare_pipelines(&spec);
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame encoder"),
            });
        {
            let mut pass = begin_scene_pass(
                &mut encoder,
                "main pass",
                target.color,
                target.resolve,
                target.depth,
                scene.data.background,
            );
            for stage in FRAME_ORDER {
                self.draw_stage(&mut pass, scene, stage, &spec);
            }
        }
        gpu.queue.submit([encoder.finish()]);
        gpu.check_validation()
    }

    /// Builds the pipeline variants a pass will use, before the pass borrows them.
    fn prepare_pipelines(&mut self, spec: &DrawSpec) {
        for blended in [false, true] {
            self.pipeline(SurfacePipelineKey {
                format: spec.format,
                sample_count: spec.sample_count,
                cull: spec.cull,
                blended,
            });
        }
        self.skybox
            .prepare(&self.gpu.device, spec.format, spec.sample_count);
    }

    /// Draws one stage of the frame into `pass`.
    fn draw_stage(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        scene: &GpuScene,
        stage: FrameStage,
        spec: &DrawSpec,
    ) {
        match stage {
            FrameStage::Skybox => {
                if let Some(sky) = &scene.sky_group {
                    self.skybox
                        .draw(pass, spec.format, spec.sample_count, spec.frame_group, sky);
                }
            }
            FrameStage::Opaque => self.draw_surfaces(pass, scene, spec, false),
            FrameStage::Blended => self.draw_surfaces(pass, scene, spec, true),
            // Captures record their own passes before the main one; the remaining stages
            // have no technique yet and keep their place in the order.
            FrameStage::Captures | FrameStage::LensFlare | FrameStage::Overlay => {}
        }
    }

    fn draw_surfaces(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        scene: &GpuScene,
        spec: &DrawSpec,
        blended: bool,
    ) {
        let key = SurfacePipelineKey {
            format: spec.format,
            sample_count: spec.sample_count,
            cull: spec.cull,
            blended,
        };
        let Some(pipeline) = self.pipelines.get(&key) else {
            return;
        };
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, spec.frame_group, &[]);
        pass.set_bind_group(1, &scene.object_group, &[]);
        for (i, o) in scene.data.objects.iter().enumerate() {
            let material = &scene.materials[o.material];
            if material.blended != blended || spec.exclude == Some(i) {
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

/// Begins a pass that clears colour to `background` and depth to 1.
fn begin_scene_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    color: &wgpu::TextureView,
    resolve: Option<&wgpu::TextureView>,
    depth: &wgpu::TextureView,
    background: glam::Vec3,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: color,
            depth_slice: None,
            resolve_target: resolve,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color {
                    r: background.x as f64,
                    g: background.y as f64,
                    b: background.z as f64,
                    a: 1.0,
                }),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(1.0),
                store: wgpu::StoreOp::Discard,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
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
        let texture = |binding, view_dimension| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: true },
                view_dimension,
                multisampled: false,
            },
            count: None,
        };
        let sampler = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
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
                texture(1, wgpu::TextureViewDimension::D2),
                sampler(2),
                texture(3, wgpu::TextureViewDimension::Cube),
                sampler(4),
                texture(5, wgpu::TextureViewDimension::D2),
                sampler(6),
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
