//! The renderer: GPU objects made from a [`SceneData`], and the frame's pass order.
//!
//! Data flows one way: [`SceneData`] → [`GpuScene`] (uploaded once) → [`Renderer::render`]
//! records the passes of [`FRAME_ORDER`] into any colour/depth views (an offscreen target in
//! tests and the CLI, a window surface in the viewer).

mod pipelines;
pub use crate::shaders;
mod uniforms;

use std::collections::HashMap;

use wgpu::util::DeviceExt;

pub use pipelines::{
    DebugView, SurfacePipelineKey, features, light_features, material_features, pass_features,
};
pub use uniforms::{FrameUniform, LightUniform, MaterialUniform, ObjectUniform};

use crate::assets::{ColorSpace, Image, Mesh, Vertex};
use crate::error::{Error, Result};
use crate::frame::{CaptureJob, FrameContext, SceneView};
pub use crate::frame::{FRAME_ORDER, FrameStage};
use crate::gpu::{GpuContext, GpuTexture, OffscreenTarget, RgbaImage, SamplerOptions};
use crate::scene::{EnvMapping, MaterialData, MirrorSettings, SceneData};
use crate::techniques::billboard::{
    BillboardDebug, BillboardRenderer, BillboardTexture, GpuBillboards, GpuSprite, back_to_front,
};
use crate::techniques::billboard::{BillboardGroup, BillboardMode};
use crate::techniques::bump::SlopeMapBuilder;
use crate::techniques::dynamic_cube::{GpuProbe, ProbeState};
use crate::techniques::environment::{CubeFace, CubeImage, GpuCubeTexture};
use crate::techniques::impostor::{GpuImpostor, ImpostorAtlas, ImpostorParts, bounding_sphere};
use crate::techniques::lens_flare::{FlareRenderer, GpuFlare};
use crate::techniques::mirror::{GpuMirror, MirrorStats};
use crate::techniques::particles::gpu::SoftDepth;
use crate::techniques::particles::{GpuParticles, ParticleRenderer};
use crate::techniques::skybox::SkyboxRenderer;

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
    /// Its shader features (lights and clipping are added per pass).
    features: u32,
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
    billboards: BillboardRenderer,
    /// Mip chains of impostor captures.
    mips: crate::gpu::MipGenerator,
    flares: FlareRenderer,
    particles: ParticleRenderer,
    debug_view: DebugView,
    white: GpuTexture,
    black_cube: GpuCubeTexture,
    /// Stand-ins bound when a material has no height map, normal map or splat layers.
    zero_height: GpuTexture,
    zero_slopes: GpuTexture,
    /// Makes the slope maps of height fields (bump mapping, displaced normals).
    slopes: SlopeMapBuilder,
    flat_normal: GpuTexture,
    no_layers: GpuTexture,
}

/// A scene uploaded to the GPU.
pub struct GpuScene {
    /// The CPU description it was made from (animation reads it every frame).
    pub data: SceneData,
    meshes: Vec<GpuMesh>,
    materials: Vec<GpuMaterial>,
    textures: Vec<GpuTexture>,
    layer_arrays: Vec<Option<GpuTexture>>,
    /// The slope map of each texture that some material bumps or displaces with.
    slope_maps: Vec<Option<GpuTexture>>,
    environment: Option<GpuCubeTexture>,
    sky_group: Option<wgpu::BindGroup>,
    main_view: SceneView,
    object_buffer: wgpu::Buffer,
    object_group: wgpu::BindGroup,
    /// The material bind group each object draws with in the main view (probes and
    /// mirrors get their own; captures use `ObjectData::material`).
    object_materials: Vec<usize>,
    probes: Vec<GpuProbe>,
    mirrors: Vec<GpuMirror>,
    billboard_groups: Vec<GpuBillboards>,
    sprites: Vec<GpuSprite>,
    flare: Option<GpuFlare>,
    impostors: Vec<GpuImpostor>,
    impostor_billboards: Vec<GpuBillboards>,
    particles: Vec<GpuParticles>,
}

impl GpuScene {
    fn probe(&self, object: usize) -> Option<&GpuProbe> {
        self.probes.iter().find(|p| p.object == object)
    }

    fn mirror(&self, object: usize) -> Option<&GpuMirror> {
        self.mirrors.iter().find(|m| m.object == object)
    }

    /// The refresh bookkeeping of the probe on `object`.
    pub fn probe_state(&self, object: usize) -> Option<&ProbeState> {
        self.probe(object).map(|p| &p.state)
    }

    /// Asks the probe on `object` to refresh at the next frame (on-demand policy).
    pub fn request_probe_refresh(&mut self, object: usize) {
        if let Some(p) = self.probes.iter_mut().find(|p| p.object == object) {
            p.state.request();
        }
    }

    /// Reads back one face of the probe on `object`.
    pub fn read_probe_face(
        &self,
        gpu: &GpuContext,
        object: usize,
        face: CubeFace,
    ) -> Result<RgbaImage> {
        let p = self
            .probe(object)
            .ok_or_else(|| Error::InvalidArgument(format!("object {object} has no probe")))?;
        let size = p.settings.size;
        crate::gpu::readback_texture_layer(gpu, &p.target.texture, face.layer(), size, size)
    }

    /// One line per capture: probe face renders and mirror renders/reuses so far.
    pub fn capture_report(&self) -> Vec<String> {
        let name = |i: usize| self.data.objects[i].name.clone();
        let probes = self.probes.iter().map(|p| {
            format!(
                "probe {:?}: {} face renders in {} frames ({:?})",
                name(p.object),
                p.state.faces_rendered,
                p.state.frame,
                p.settings.refresh
            )
        });
        let mirrors = self.mirrors.iter().map(|m| {
            format!(
                "mirror {:?}: {} renders, {} reuses",
                name(m.object),
                m.stats.renders,
                m.stats.reuses
            )
        });
        probes.chain(mirrors).collect()
    }

    /// The lens flare's visibility at the last frame (fraction of depth samples around the
    /// light that saw it), when the scene has a flare.
    pub fn flare_visibility(&self, gpu: &GpuContext) -> Option<Result<f32>> {
        self.flare.as_ref().map(|f| f.read_visibility(gpu))
    }

    /// Captures made so far by impostor group `group`.
    pub fn impostor_captures(&self, group: usize) -> Option<u64> {
        self.impostors.get(group).map(|i| i.state.captures)
    }

    /// Reads back the current capture of impostor group `group`.
    pub fn read_impostor(&self, gpu: &GpuContext, group: usize) -> Result<RgbaImage> {
        self.read_impostor_level(gpu, group, 0)?
            .ok_or_else(|| Error::Device("an impostor capture without level 0".into()))
    }

    /// Reads back mip level `level` of impostor group `group`'s capture (`None` past its
    /// last level).
    pub fn read_impostor_level(
        &self,
        gpu: &GpuContext,
        group: usize,
        level: u32,
    ) -> Result<Option<RgbaImage>> {
        let i = self
            .impostors
            .get(group)
            .ok_or_else(|| Error::InvalidArgument(format!("no impostor group {group}")))?;
        if level >= i.target.texture.mip_level_count() {
            return Ok(None);
        }
        let side = (i.side() >> level).max(1);
        crate::gpu::readback_texture_level(gpu, &i.target.texture, (level, 0), side, side).map(Some)
    }

    /// Whether a visible particle system fades near the scene (the main view then samples
    /// its depth in the Blended pass).
    fn has_soft_particles(&self) -> bool {
        self.particles
            .iter()
            .any(|p| p.system.visible && p.system.soft > 0.0)
    }

    /// The particle systems on the GPU, in `SceneData::particles` order.
    pub fn particles(&self) -> &[GpuParticles] {
        &self.particles
    }

    /// Renders and reuses of the mirror on `object`.
    pub fn mirror_stats(&self, object: usize) -> Option<MirrorStats> {
        self.mirror(object).map(|m| m.stats)
    }

    /// Reads back the current image of the mirror on `object`.
    pub fn read_mirror_image(&self, gpu: &GpuContext, object: usize) -> Result<RgbaImage> {
        let m = self
            .mirror(object)
            .ok_or_else(|| Error::InvalidArgument(format!("object {object} is not a mirror")))?;
        let (w, h) = (m.target.shape.width, m.target.shape.height);
        crate::gpu::readback_texture(gpu, &m.target.texture, w, h)
    }
}

/// One mesh draw: which material and mesh, and which object-buffer entries (instances).
struct MeshDraw {
    material: usize,
    mesh: usize,
    instances: std::ops::Range<u32>,
}

/// Per-material GPU inputs that are not plain scene textures.
struct DetailInputs<'a> {
    /// The material's splat layers as one texture array.
    layers: Option<&'a GpuTexture>,
    /// Its height map's slope map.
    slopes: Option<&'a GpuTexture>,
    /// Its height map's size (texel spacing of the central differences).
    height_size: Option<(u32, u32)>,
}

/// The detail inputs of material `mi`.
fn detail_inputs<'a>(
    data: &SceneData,
    (layer_arrays, slope_maps): (&'a [Option<GpuTexture>], &'a [Option<GpuTexture>]),
    mi: usize,
) -> DetailInputs<'a> {
    let height_map = data.materials.get(mi).and_then(|m| m.detail.height_map);
    DetailInputs {
        layers: layer_arrays.get(mi).and_then(Option::as_ref),
        slopes: height_map
            .and_then(|i| slope_maps.get(i))
            .and_then(Option::as_ref),
        height_size: height_map
            .and_then(|i| data.textures.get(i))
            .map(|t| (t.image.width, t.image.height)),
    }
}

/// Which passes a set of pipelines is prepared for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PassKind {
    /// The frame's own view (debug views and soft particles apply).
    Main,
    /// Probe faces and mirror views (reflected winding, clip plane).
    Mirrored,
    /// Impostor captures.
    Capture,
}

/// How one pass draws the scene.
#[derive(Clone, Copy)]
struct DrawSpec<'a> {
    frame_group: &'a wgpu::BindGroup,
    format: wgpu::TextureFormat,
    sample_count: u32,
    /// The view contains a reflection (see [`SurfacePipelineKey::mirrored`]).
    mirrored: bool,
    /// An object left out (the probe's or the mirror's own).
    exclude: Option<usize>,
    /// Discard fragments behind the frame's clip plane (mirror views).
    clip: bool,
    /// The lights' feature bits (count and kinds: pipeline constants).
    lights: u32,
    /// A capture pass: objects draw with their scene material (a mirror seen by a probe
    /// or another mirror shows its own surface, not its reflection).
    capture: bool,
    /// Draw only this object (impostor captures); otherwise every visible one.
    only: Option<usize>,
    /// The scene depth for soft particles (the main view's Blended pass).
    soft_depth: Option<&'a SoftDepth>,
    /// Debug-view bits added to every surface pipeline's features (main view only).
    debug: u32,
    /// The particle-cells debug view (main view only).
    debug_cells: bool,
    /// The billboard debug view (main view only).
    billboard_debug: BillboardDebug,
}

impl Renderer {
    /// Creates the shared GPU state.
    pub fn new(gpu: &GpuContext) -> Result<Self> {
        let layouts = Layouts::new(&gpu.device);
        let surface_shader = shaders::module(&gpu.device, "surface shader", "lit");
        let skybox = SkyboxRenderer::new(gpu, &layouts.frame);
        // One index buffer draws the quad lists of billboard groups and particles.
        let quads = crate::gpu::QuadIndices::new(&gpu.device);
        let billboards = BillboardRenderer::new(gpu, &layouts.frame, quads.clone());
        let flares = FlareRenderer::new(gpu);
        let particles = ParticleRenderer::new(gpu, &layouts.frame, quads);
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
        let nearest = SamplerOptions::nearest_exact();
        let zero = Image::from_rgba8(1, 1, vec![0, 0, 0, 255], ColorSpace::Linear);
        let zero_height = GpuTexture::new(gpu, &zero, &nearest, "zero height map")?;
        let slopes = SlopeMapBuilder::new(gpu);
        let zero_slopes = slopes.build(gpu, &zero_height, &nearest, "zero height map")?;
        let flat = Image::from_rgba8(1, 1, vec![128, 128, 255, 255], ColorSpace::Linear);
        let flat_normal = GpuTexture::new(gpu, &flat, &nearest, "flat normal map")?;
        let no_layers = GpuTexture::new_array(gpu, &[&white_image], &nearest, "no splat layers")?;
        gpu.check_validation()?;
        Ok(Renderer {
            gpu: gpu.clone(),
            layouts,
            surface_shader,
            surface_layout,
            pipelines: HashMap::new(),
            skybox,
            billboards,
            mips: crate::gpu::MipGenerator::new(gpu),
            flares,
            particles,
            debug_view: DebugView::None,
            white,
            black_cube,
            zero_height,
            zero_slopes,
            slopes,
            flat_normal,
            no_layers,
        })
    }

    /// The GPU context.
    pub fn gpu(&self) -> &GpuContext {
        &self.gpu
    }

    /// What the main view shows: the shaded scene or one technique's math.
    pub fn set_debug_view(&mut self, view: DebugView) {
        self.debug_view = view;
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
        check_references(&data)?;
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
        let env_cube = (&env_cube.view, &env_cube.sampler);
        let env_image = |m: &MaterialData| {
            let t = m
                .env_image
                .and_then(|i| textures.get(i))
                .unwrap_or(&self.white);
            (&t.view, &t.sampler)
        };
        // One texture array per splatting material (its four layers).
        let layer_arrays = data
            .materials
            .iter()
            .map(|m| match m.detail.splat {
                Some(sp) => {
                    let images: Vec<&Image> =
                        sp.layers.iter().map(|&i| &data.textures[i].image).collect();
                    let sampler = data.textures[sp.layers[0]].sampler;
                    let label = format!("{} splat layers", m.name);
                    GpuTexture::new_array(gpu, &images, &sampler, &label).map(Some)
                }
                None => Ok(None),
            })
            .collect::<Result<Vec<_>>>()?;
        // One slope map per height field that a material's shader reads slopes of (its
        // bump or displacement feature bits).
        let mut slope_maps: Vec<Option<GpuTexture>> = data.textures.iter().map(|_| None).collect();
        for m in &data.materials {
            let reads_slopes = material_features(m) & (features::BUMP | features::DISPLACE) != 0;
            let Some(i) = m.detail.height_map.filter(|_| reads_slopes) else {
                continue;
            };
            if slope_maps[i].is_none() {
                let t = &data.textures[i];
                let label = format!("texture {}", t.name);
                slope_maps[i] = Some(self.slopes.build(gpu, &textures[i], &t.sampler, &label)?);
            }
        }
        let mut materials = data
            .materials
            .iter()
            .enumerate()
            .map(|(mi, m)| {
                let inputs = detail_inputs(&data, (&layer_arrays, &slope_maps), mi);
                self.material(m, &textures, env_cube, env_image(m), &inputs)
            })
            .collect::<Vec<_>>();
        let mut object_materials: Vec<usize> = data.objects.iter().map(|o| o.material).collect();
        let mut probes = Vec::new();
        let mut mirrors = Vec::new();
        for (i, o) in data.objects.iter().enumerate() {
            let Some(m) = data.materials.get(o.material) else {
                continue; // check_references rejected this already
            };
            if let Some(settings) = o.probe {
                let label = format!("probe {}", o.name);
                let probe = GpuProbe::new(gpu, i, settings, &self.layouts.frame, &label);
                materials.push(self.material(
                    m,
                    &textures,
                    (&probe.target.sampled, &probe.target.sampler),
                    env_image(m),
                    &detail_inputs(&data, (&layer_arrays, &slope_maps), o.material),
                ));
                object_materials[i] = materials.len() - 1;
                probes.push(probe);
            }
            if let Some(settings) = o.mirror {
                let label = format!("mirror {}", o.name);
                let mirror = GpuMirror::new(
                    gpu,
                    i,
                    settings,
                    &self.layouts.frame,
                    materials.len(),
                    &label,
                );
                let surface = mirror_material(m, &settings);
                materials.push(self.material(
                    &surface,
                    &textures,
                    env_cube,
                    (&mirror.target.sampled, &mirror.target.sampler),
                    &detail_inputs(&data, (&layer_arrays, &slope_maps), o.material),
                ));
                object_materials[i] = materials.len() - 1;
                mirrors.push(mirror);
            }
        }
        let meshes = data
            .meshes
            .iter()
            .enumerate()
            .map(|(i, m)| GpuMesh::new(gpu, m, &format!("mesh {i}")))
            .collect::<Result<Vec<_>>>()?;
        let main_view = SceneView::new(gpu, &self.layouts.frame, "main view");
        let flare = data.lens_flare.as_ref().map(|f| self.flares.flare(gpu, f));
        let mut impostors = Vec::new();
        let mut impostor_billboards = Vec::new();
        for (k, g) in data.impostors.iter().enumerate() {
            let o = &data.objects[g.object];
            let (centre, radius) = bounding_sphere(&data.meshes[o.mesh], o.model_matrix(0.0));
            let offset = centre - o.position;
            let label = format!("impostor {k} ({})", o.name);
            // At most MAX_ATLAS_SIDE texels a side (what scene files may ask for), whatever
            // the caller built (the viewer's atlas control, say).
            let mut settings = g.settings;
            settings.atlas = settings.atlas.map(|a| ImpostorAtlas {
                cells: a.cells.clamp(2, 16),
                ..a
            });
            let cells = settings.atlas.map_or(1, |a| a.cells);
            let side = gpu
                .max_texture_side()
                .min(crate::techniques::impostor::MAX_ATLAS_SIDE);
            let cell = settings.resolution.clamp(8, (side / cells).max(8));
            let imp = GpuImpostor::new(
                gpu,
                ImpostorParts {
                    object: g.object,
                    settings,
                    cell,
                    cells,
                    offset,
                    radius,
                    positions: g.centres.clone(),
                    near_distance: g.near_distance,
                },
                &self.layouts.frame,
                &label,
            );
            let quads = BillboardGroup {
                texture: 0,
                mode: BillboardMode::Viewpoint,
                axis: glam::Vec3::Y,
                size: glam::Vec2::splat(2.0 * radius),
                anchor: glam::Vec2::ZERO,
                cutoff: 0.5,
                blend: false,
                quads: 1,
                tint: glam::Vec4::ONE,
                centres: g.centres.iter().map(|c| *c + offset).collect(),
            };
            let texture = BillboardTexture {
                view: &imp.target.sampled,
                sampler: &imp.target.sampler,
                atlas: settings.atlas,
            };
            impostor_billboards.push(self.billboards.group(gpu, &quads, texture, &label));
            impostors.push(imp);
        }
        let billboard_groups = data
            .billboards
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let t = &textures[g.texture];
                let texture = BillboardTexture {
                    view: &t.view,
                    sampler: &t.sampler,
                    atlas: None,
                };
                self.billboards
                    .group(gpu, g, texture, &format!("billboards {i}"))
            })
            .collect();
        let sprites = data
            .sprites
            .iter()
            .map(|sp| {
                let img = &data.textures[sp.texture].image;
                self.billboards
                    .sprite(gpu, sp, &textures[sp.texture], (img.width, img.height))
            })
            .collect();
        // Room after the scene's objects for impostor instances drawn as real meshes.
        let mut object_count = data.objects.len();
        for imp in &mut impostors {
            imp.near_base = object_count as u32;
            if imp.near_distance > 0.0 {
                object_count += imp.positions.len();
            }
        }
        let object_count = object_count.max(1);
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
        let particles = data
            .particles
            .iter()
            .map(|p| {
                let t = &textures[p.texture];
                GpuParticles::new(gpu, &self.particles, p, (&t.view, &t.sampler))
            })
            .collect::<Result<Vec<_>>>()?;
        gpu.check_validation()?;
        Ok(GpuScene {
            data,
            meshes,
            materials,
            textures,
            layer_arrays,
            slope_maps,
            environment,
            sky_group,
            main_view,
            object_buffer,
            object_group,
            object_materials,
            probes,
            mirrors,
            billboard_groups,
            sprites,
            flare,
            impostors,
            impostor_billboards,
            particles,
        })
    }

    /// The bind group of material `m`, reflecting `env_cube` and with `env_image` as its
    /// sphere map / mirror image.
    fn material(
        &self,
        m: &MaterialData,
        textures: &[GpuTexture],
        env_cube: (&wgpu::TextureView, &wgpu::Sampler),
        env_image: (&wgpu::TextureView, &wgpu::Sampler),
        inputs: &DetailInputs,
    ) -> GpuMaterial {
        let gpu = &self.gpu;
        let texture = m
            .texture
            .and_then(|i| textures.get(i))
            .unwrap_or(&self.white);
        let d = &m.detail;
        let height = d
            .height_map
            .and_then(|i| textures.get(i))
            .unwrap_or(&self.zero_height);
        let normal = d
            .normal_map
            .and_then(|n| textures.get(n.texture))
            .unwrap_or(&self.flat_normal);
        let control = d
            .splat
            .and_then(|sp| textures.get(sp.control))
            .unwrap_or(&self.white);
        let layers = inputs.layers.unwrap_or(&self.no_layers);
        let slopes = inputs.slopes.unwrap_or(&self.zero_slopes);
        let uniform = MaterialUniform::new(m, inputs.height_size);
        let buffer = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("material {} uniform", m.name)),
                contents: bytemuck::bytes_of(&uniform),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        // Bindings 0..=16 in layout order (see `Layouts::new` and `lit.wgsl`).
        let resources = [
            buffer.as_entire_binding(),
            wgpu::BindingResource::TextureView(&texture.view),
            wgpu::BindingResource::Sampler(&texture.sampler),
            wgpu::BindingResource::TextureView(env_cube.0),
            wgpu::BindingResource::Sampler(env_cube.1),
            wgpu::BindingResource::TextureView(env_image.0),
            wgpu::BindingResource::Sampler(env_image.1),
            wgpu::BindingResource::TextureView(&height.view),
            wgpu::BindingResource::Sampler(&height.sampler),
            wgpu::BindingResource::TextureView(&normal.view),
            wgpu::BindingResource::Sampler(&normal.sampler),
            wgpu::BindingResource::TextureView(&control.view),
            wgpu::BindingResource::Sampler(&control.sampler),
            wgpu::BindingResource::TextureView(&layers.view),
            wgpu::BindingResource::Sampler(&layers.sampler),
            wgpu::BindingResource::TextureView(&slopes.view),
            wgpu::BindingResource::Sampler(&slopes.sampler),
        ];
        let entries: Vec<wgpu::BindGroupEntry> = resources
            .into_iter()
            .enumerate()
            .map(|(binding, resource)| wgpu::BindGroupEntry {
                binding: binding as u32,
                resource,
            })
            .collect();
        let bind_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("material {} bind group", m.name)),
            layout: &self.layouts.material,
            entries: &entries,
        });
        GpuMaterial {
            bind_group,
            blended: m.base_color.w < 1.0,
            features: material_features(m),
        }
    }

    /// Records and submits one frame of `scene` at time `t` seconds into `target`: the
    /// captures (probe faces due under their refresh policy, mirror views not reusable),
    /// then the main pass in [`FRAME_ORDER`].
    pub fn render(&mut self, scene: &mut GpuScene, t: f32, target: &FrameTarget) -> Result<()> {
        let gpu = self.gpu.clone();
        let ctx = self.frame_context(scene, t, target);
        // Particles run their fixed steps up to this frame's time (from the start if t went
        // back), in their own submissions before the frame's; a time that would take more
        // steps than the limit is refused before any is run.
        for p in &scene.particles {
            p.check_advance(t)?;
        }
        for p in &mut scene.particles {
            let steps = p.system.steps_at(t);
            p.advance_to(&gpu, &self.particles, steps);
        }
        scene.main_view.write(&gpu, &ctx.frame);
        let objects: Vec<ObjectUniform> =
            ctx.models.iter().map(|m| ObjectUniform::new(*m)).collect();
        if !objects.is_empty() {
            gpu.queue
                .write_buffer(&scene.object_buffer, 0, bytemuck::cast_slice(&objects));
        }
        for (imp, quads) in scene
            .impostors
            .iter_mut()
            .zip(&mut scene.impostor_billboards)
        {
            let position = scene.data.objects[imp.object].position;
            imp.arrange(&gpu, &ctx, position, quads, &scene.object_buffer);
        }
        // Alpha-blended billboards: each group's instances back to front (depth is not
        // written), re-sorted when the eye moves.
        let eye = ctx.camera.position;
        for (g, desc) in scene
            .billboard_groups
            .iter_mut()
            .zip(&scene.data.billboards)
        {
            if g.blend && g.sorted_for != Some(eye) {
                g.set_centres(&gpu, &back_to_front(&desc.centres, eye));
                g.sorted_for = Some(eye);
            }
        }
        let light_count = light_features(&ctx.lights);
        self.prepare_pipelines(
            scene,
            (target.format, target.sample_count),
            PassKind::Main,
            light_count,
        );
        // Mirrored views (mirrors, probe faces) only where the scene has them.
        if !scene.mirrors.is_empty() || !scene.probes.is_empty() {
            self.prepare_pipelines(
                scene,
                (crate::gpu::COLOR_FORMAT, 1),
                PassKind::Mirrored,
                light_count,
            );
        }

        // Captures, each technique deciding what is due: probe faces under their refresh
        // policy, mirror views that may not be reused, impostors that turned too far.
        for p in &mut scene.probes {
            p.schedule(&gpu, &ctx);
        }
        let reflected = self.reflected_fingerprint(scene, &ctx);
        for mi in 0..scene.mirrors.len() {
            if scene.mirrors[mi].needs_resize(ctx.size) {
                self.resize_mirror(scene, mi, ctx.size);
            }
            scene.mirrors[mi].schedule(&gpu, &ctx, &reflected);
        }
        for (imp, quads) in scene.impostors.iter_mut().zip(&scene.impostor_billboards) {
            let model = &scene.data.objects[imp.object];
            let mesh = &scene.data.meshes[model.mesh];
            imp.schedule(&gpu, &ctx, (mesh, model.position), quads);
        }
        if scene.impostors.iter().any(|i| i.job().is_some()) {
            self.prepare_pipelines(
                scene,
                (crate::gpu::COLOR_FORMAT, 1),
                PassKind::Capture,
                light_count,
            );
        }
        let flare_visible = scene.flare.as_ref().is_some_and(|f| {
            let view_proj = ctx.projection * ctx.camera.view();
            self.flares
                .update(&gpu, f, view_proj, &ctx.lights, ctx.size)
        });
        let scene = &*scene;
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame encoder"),
            });
        let background = scene.data.background.extend(1.0);
        let jobs = scene
            .probes
            .iter()
            .flat_map(|p| p.jobs(background))
            .chain(scene.mirrors.iter().filter_map(|m| m.job(background)))
            .chain(scene.impostors.iter().filter_map(|i| i.job()));
        for job in jobs {
            self.record_capture(&mut encoder, scene, &job, light_count);
        }
        let spec = DrawSpec {
            frame_group: &scene.main_view.group,
            format: target.format,
            sample_count: target.sample_count,
            mirrored: false,
            exclude: None,
            clip: false,
            lights: light_count,
            capture: false,
            only: None,
            soft_depth: None,
            debug: self.debug_view.surface_code() << features::DEBUG_SHIFT,
            debug_cells: self.debug_view == DebugView::ParticleCells,
            billboard_debug: self.debug_view.billboard_debug(),
        };
        let flare = flare_visible.then_some(scene.flare.as_ref()).flatten();
        let forward = ctx.forward();
        for p in scene.particles.iter().filter(|p| p.system.visible) {
            p.record_sort(&gpu, &self.particles, &mut encoder, eye, forward);
        }
        self.particles
            .record_corners(&mut encoder, &scene.main_view.group, &scene.particles);
        // The main view is one pass, cut where a stage reads the depth written before it:
        // before Blended when soft particles sample it (that pass holds depth read-only), and
        // before LensFlare when a visible flare's visibility samples it.
        let soft = scene.has_soft_particles();
        let stage_at = |stage| FRAME_ORDER.iter().position(|s| *s == stage);
        let mut cuts = Vec::new();
        cuts.extend(stage_at(FrameStage::Blended).filter(|_| soft));
        cuts.extend(stage_at(FrameStage::LensFlare).filter(|_| flare.is_some()));
        let bounds: Vec<usize> = std::iter::once(0)
            .chain(cuts)
            .chain(std::iter::once(FRAME_ORDER.len()))
            .collect();
        let soft_depth = soft.then(|| {
            self.particles
                .depth_group(&gpu, target.depth, target.sample_count)
        });
        for (k, range) in bounds.windows(2).enumerate() {
            let stages = &FRAME_ORDER[range[0]..range[1]];
            let last = k + 2 == bounds.len();
            let reads_depth = soft && stages.first() == Some(&FrameStage::Blended);
            if let (Some(f), Some(FrameStage::LensFlare)) = (flare, stages.first()) {
                self.flares.record_visibility(
                    &gpu,
                    &mut encoder,
                    f,
                    target.depth,
                    target.sample_count,
                );
            }
            let access = match (reads_depth, last) {
                (true, _) => DepthAccess::ReadOnly,
                (false, true) => DepthAccess::Discard,
                (false, false) => DepthAccess::Store,
            };
            let background = (k == 0).then_some(scene.data.background);
            let mut pass = begin_scene_pass(&mut encoder, "main pass", target, background, access);
            let spec = DrawSpec {
                soft_depth: soft_depth.as_ref().filter(|_| reads_depth),
                ..spec
            };
            for &stage in stages {
                match (stage, flare) {
                    (FrameStage::LensFlare, Some(f)) => {
                        self.flares
                            .draw(&gpu, &mut pass, (target.format, target.sample_count), f)
                    }
                    _ => self.draw_stage(&mut pass, scene, stage, &spec),
                }
            }
        }
        gpu.queue.submit([encoder.finish()]);
        gpu.check_validation()
    }

    /// What every technique reads this frame: the camera, projection, lights and object
    /// transforms at `t`, and the main view's uniform.
    fn frame_context(&self, scene: &GpuScene, t: f32, target: &FrameTarget) -> FrameContext {
        let aspect = target.width as f32 / target.height as f32;
        let camera = scene.data.camera_at(t);
        let projection = camera.projection_matrix(aspect);
        let (ambient, lights) = (scene.data.ambient, scene.data.lights_at(t));
        let mut frame = FrameUniform::with_projection(&camera, projection, ambient, &lights);
        // zw: the projection's depth terms, so soft particles can linearise scene depth.
        frame.viewport = [
            target.width as f32,
            target.height as f32,
            projection.z_axis.z,
            projection.w_axis.z,
        ];
        frame.light_count[1] = u32::from(projection.w_axis.w == 1.0);
        let models = scene
            .data
            .objects
            .iter()
            .map(|o| o.model_matrix(t))
            .collect();
        FrameContext {
            t,
            camera,
            projection,
            ambient,
            lights,
            models,
            frame,
            size: (target.width, target.height),
        }
    }

    /// Everything but the camera that a reflected view (a mirror) shows, compared bit for
    /// bit between frames: object transforms, the lights as the GPU reads them (orbits), the
    /// ambient light, the debug view, the other captures made so far, and the time whenever
    /// the scene shows something that changes with time without a transform (particles),
    /// so that a reused image can never be told from a fresh one.
    fn reflected_fingerprint(&self, scene: &GpuScene, ctx: &FrameContext) -> Vec<u32> {
        let probe_generation: u64 = scene.probes.iter().map(|p| p.state.faces_rendered).sum();
        let impostor_generation: u64 = scene.impostors.iter().map(|i| i.state.captures).sum();
        let time = if scene.data.changes_with_time() {
            ctx.t
        } else {
            0.0
        };
        let mut values: Vec<f32> = ctx.models.iter().flat_map(|m| m.to_cols_array()).collect();
        values.push(probe_generation as f32);
        values.extend(ctx.ambient.to_array());
        values.push(self.debug_view as u32 as f32);
        values.push(impostor_generation as f32);
        values.push(time);
        let mut bits: Vec<u32> = values.iter().map(|v| v.to_bits()).collect();
        bits.extend(bytemuck::cast_slice::<_, u32>(&ctx.frame.lights));
        bits
    }

    /// Records one technique's capture: a pass into its target, each view drawn with the
    /// job's stages (skybox, surfaces, billboards, particles as the stages say), then the
    /// target's mip chain when it has one.
    fn record_capture(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        job: &CaptureJob,
        lights: u32,
    ) {
        let mut pass = begin_pass(
            encoder,
            job.label,
            (job.color, None),
            job.depth,
            Some(job.clear),
            DepthAccess::Discard,
        );
        for view in &job.views {
            if let Some([x, y, w, h]) = view.viewport {
                pass.set_viewport(x, y, w, h, 0.0, 1.0);
            }
            // Captures draw objects with their scene material: a mirror seen by a probe or
            // another mirror shows its own surface, not its reflection.
            let spec = DrawSpec {
                frame_group: view.frame_group,
                format: crate::gpu::COLOR_FORMAT,
                sample_count: 1,
                mirrored: job.mirrored,
                exclude: job.exclude,
                clip: job.clip,
                lights,
                capture: true,
                only: job.only,
                soft_depth: None,
                debug: 0,
                debug_cells: false,
                billboard_debug: BillboardDebug::Off,
            };
            for &stage in job.stages {
                self.draw_stage(&mut pass, scene, stage, &spec);
            }
        }
        drop(pass);
        if let Some(texture) = job.mips {
            self.mips.record(&self.gpu, encoder, texture);
        }
    }

    /// Recreates mirror `mi`'s target at the main view's size and rebinds its surface.
    fn resize_mirror(&self, scene: &mut GpuScene, mi: usize, size: (u32, u32)) {
        let object = &scene.data.objects[scene.mirrors[mi].object];
        let label = format!("mirror {}", object.name);
        let target = GpuMirror::target(&self.gpu, size, &label);
        let surface = mirror_material(
            &scene.data.materials[object.material],
            &scene.mirrors[mi].settings,
        );
        let env_cube = scene.environment.as_ref().unwrap_or(&self.black_cube);
        let group = self.material(
            &surface,
            &scene.textures,
            (&env_cube.view, &env_cube.sampler),
            (&target.sampled, &target.sampler),
            &detail_inputs(
                &scene.data,
                (&scene.layer_arrays, &scene.slope_maps),
                object.material,
            ),
        );
        let m = &mut scene.mirrors[mi];
        scene.materials[m.material] = group;
        m.set_target(target);
    }

    /// Builds the pipeline variants a pass will use (one per material feature set, opaque
    /// and blended, with and without the clip plane for mirrored views), before the pass
    /// borrows them.
    fn prepare_pipelines(
        &mut self,
        scene: &GpuScene,
        (format, sample_count): (wgpu::TextureFormat, u32),
        kind: PassKind,
        lights: u32,
    ) {
        let mirrored = kind == PassKind::Mirrored;
        // Debug views and soft particles belong to the main view only.
        let debug = if kind == PassKind::Main {
            self.debug_view
        } else {
            DebugView::None
        };
        let mut sets: Vec<(u32, bool)> = scene
            .materials
            .iter()
            .map(|m| (m.features, m.blended))
            .collect();
        sets.sort_unstable();
        sets.dedup();
        let clips: &[bool] = if mirrored { &[false, true] } else { &[false] };
        for (material, blended) in sets {
            for &clip in clips {
                self.pipeline(SurfacePipelineKey {
                    format,
                    sample_count,
                    mirrored,
                    blended,
                    features: pass_features(material, lights, clip)
                        | debug.surface_code() << features::DEBUG_SHIFT,
                });
            }
        }
        self.skybox.prepare(&self.gpu.device, format, sample_count);
        let groups: Vec<&GpuBillboards> = scene
            .billboard_groups
            .iter()
            .chain(&scene.impostor_billboards)
            .collect();
        self.billboards.prepare(
            &self.gpu.device,
            (format, sample_count),
            &groups,
            !scene.sprites.is_empty(),
            debug.billboard_debug(),
        );
        self.flares.prepare(&self.gpu.device, format, sample_count);
        self.particles.prepare(
            &self.gpu.device,
            (format, sample_count),
            &scene.particles,
            (
                kind == PassKind::Main && scene.has_soft_particles(),
                debug == DebugView::ParticleCells,
                kind == PassKind::Main,
            ),
        );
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
            FrameStage::Opaque | FrameStage::Blended => {
                let blended = stage == FrameStage::Blended;
                self.draw_surfaces(pass, scene, spec, blended);
                let target = (spec.format, spec.sample_count);
                self.billboards.draw_groups(
                    pass,
                    target,
                    spec.frame_group,
                    &scene.billboard_groups,
                    blended,
                    spec.billboard_debug,
                );
                if spec.only.is_none() {
                    self.billboards.draw_groups(
                        pass,
                        target,
                        spec.frame_group,
                        &scene.impostor_billboards,
                        blended,
                        spec.billboard_debug,
                    );
                }
                if blended && spec.only.is_none() {
                    self.particles.draw(
                        pass,
                        target,
                        spec.frame_group,
                        &scene.particles,
                        (spec.soft_depth, spec.debug_cells, !spec.capture),
                    );
                }
            }
            FrameStage::Overlay => {
                let target = (spec.format, spec.sample_count);
                self.billboards
                    .draw_sprites(pass, target, spec.frame_group, &scene.sprites);
            }
            // Captures record their own passes before the main one; the lens flare has no
            // technique yet and keeps its place in the order.
            FrameStage::Captures | FrameStage::LensFlare => {}
        }
    }

    fn draw_surfaces(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        scene: &GpuScene,
        spec: &DrawSpec,
        blended: bool,
    ) {
        pass.set_bind_group(0, spec.frame_group, &[]);
        pass.set_bind_group(1, &scene.object_group, &[]);
        let mut bound: Option<u32> = None;
        // The material object `i` draws with in this pass.
        let material_of = |i: usize| {
            if spec.capture {
                scene.data.objects[i].material
            } else {
                scene.object_materials[i]
            }
        };
        for (i, o) in scene.data.objects.iter().enumerate() {
            let shown = match spec.only {
                Some(only) => only == i,
                None => o.visible,
            };
            if spec.exclude == Some(i) || !shown {
                continue;
            }
            let instance = i as u32;
            let draw = MeshDraw {
                material: material_of(i),
                mesh: o.mesh,
                instances: instance..instance + 1,
            };
            self.draw_mesh(pass, scene, spec, blended, &mut bound, draw);
        }
        if spec.only.is_none() {
            // Impostor instances near the eye, as one instanced draw of the real mesh.
            for imp in scene.impostors.iter().filter(|imp| imp.near_count > 0) {
                let draw = MeshDraw {
                    material: material_of(imp.object),
                    mesh: scene.data.objects[imp.object].mesh,
                    instances: imp.near_base..imp.near_base + imp.near_count,
                };
                self.draw_mesh(pass, scene, spec, blended, &mut bound, draw);
            }
        }
    }

    /// Draws `draw` if its material belongs to this (opaque or blended) stage, binding the
    /// pipeline for its features unless `bound` already is.
    fn draw_mesh(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        scene: &GpuScene,
        spec: &DrawSpec,
        blended: bool,
        bound: &mut Option<u32>,
        draw: MeshDraw,
    ) {
        let material = &scene.materials[draw.material];
        if material.blended != blended {
            return;
        }
        let features = pass_features(material.features, spec.lights, spec.clip) | spec.debug;
        if *bound != Some(features) {
            let key = SurfacePipelineKey {
                format: spec.format,
                sample_count: spec.sample_count,
                mirrored: spec.mirrored,
                blended,
                features,
            };
            // prepare_pipelines builds every key a pass can ask for.
            let Some(pipeline) = crate::gpu::prepared(self.pipelines.get(&key), "surface") else {
                return;
            };
            pass.set_pipeline(pipeline);
            *bound = Some(features);
        }
        let mesh = &scene.meshes[draw.mesh];
        pass.set_bind_group(2, &material.bind_group, &[]);
        pass.set_vertex_buffer(0, mesh.vertices.slice(..));
        pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..mesh.index_count, 0, draw.instances);
    }

    /// Whether the main view draws particle quads computed once a frame by a compute pass
    /// (the default; other views always compute them in the vertex stage). Off, the main
    /// view does the same as the others: the images are the same, only the cost differs.
    pub fn set_precomputed_particle_quads(&mut self, on: bool) {
        self.particles.precomputed_corners = on;
    }

    /// Runs every particle system to `steps` fixed steps (from the start when it is
    /// already past them) without drawing; [`Renderer::render`] does the same for its time.
    pub fn step_particles(&self, scene: &mut GpuScene, steps: u64) -> Result<()> {
        for p in &mut scene.particles {
            p.advance_to(&self.gpu, &self.particles, steps);
        }
        self.gpu.check_validation()
    }

    /// Renders one frame offscreen and reads it back.
    pub fn render_image(
        &mut self,
        scene: &mut GpuScene,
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

/// Checks that every index in `data` points at something (scene files are checked when
/// parsed; this guards scenes built in code).
fn check_references(data: &SceneData) -> Result<()> {
    let textures = data.textures.len();
    for m in &data.materials {
        let d = &m.detail;
        let mut used: Vec<usize> = [
            m.texture,
            m.env_image,
            d.height_map,
            d.normal_map.map(|n| n.texture),
        ]
        .into_iter()
        .flatten()
        .collect();
        if let Some(sp) = d.splat {
            used.push(sp.control);
            used.extend(sp.layers);
        }
        if let Some(&bad) = used.iter().find(|&&i| i >= textures) {
            return Err(Error::InvalidArgument(format!(
                "material {} refers to texture {bad}, but the scene has {textures}",
                m.name
            )));
        }
    }
    let billboard_textures = data.billboards.iter().map(|b| b.texture);
    let sprite_textures = data.sprites.iter().map(|sp| sp.texture);
    if let Some(bad) = billboard_textures
        .chain(sprite_textures)
        .find(|&i| i >= textures)
    {
        return Err(Error::InvalidArgument(format!(
            "a billboard group or sprite refers to texture {bad}, but the scene has {textures}"
        )));
    }
    if let Some(p) = data.particles.iter().find(|p| p.texture >= textures) {
        return Err(Error::InvalidArgument(format!(
            "particle system {:?} refers to texture {}, but the scene has {textures}",
            p.name, p.texture
        )));
    }
    if let Some(g) = data
        .impostors
        .iter()
        .find(|g| g.object >= data.objects.len())
    {
        return Err(Error::InvalidArgument(format!(
            "an impostor group captures object {}, but the scene has {}",
            g.object,
            data.objects.len()
        )));
    }
    for o in &data.objects {
        if o.mesh >= data.meshes.len() || o.material >= data.materials.len() {
            return Err(Error::InvalidArgument(format!(
                "object {} refers to a mesh or material that does not exist",
                o.name
            )));
        }
    }
    Ok(())
}

/// The surface of a mirror: its scene material showing the reflection image.
fn mirror_material(base: &MaterialData, settings: &MirrorSettings) -> MaterialData {
    MaterialData {
        name: format!("{} (mirror)", base.name),
        environment: EnvMapping::Mirror,
        reflectivity: settings.reflectivity,
        env_image: None,
        ..base.clone()
    }
}

/// What a pass does with the depth attachment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DepthAccess {
    /// Written; dropped at the end of the pass.
    Discard,
    /// Written and stored: a later pass of the frame reads it.
    Store,
    /// Read-only (depth-tested, never written), so the pass may also sample it.
    ReadOnly,
}

/// Begins a pass on `color` (with its resolve target) and `depth`: cleared to `background`
/// and 1 when a background is given, else loaded.
fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    color: (&wgpu::TextureView, Option<&wgpu::TextureView>),
    depth: &wgpu::TextureView,
    background: Option<glam::Vec4>,
    depth_access: DepthAccess,
) -> wgpu::RenderPass<'e> {
    let (color_load, depth_load) = match background {
        Some(bg) => (
            wgpu::LoadOp::Clear(wgpu::Color {
                r: bg.x as f64,
                g: bg.y as f64,
                b: bg.z as f64,
                a: bg.w as f64,
            }),
            wgpu::LoadOp::Clear(1.0),
        ),
        None => (wgpu::LoadOp::Load, wgpu::LoadOp::Load),
    };
    let depth_ops = match depth_access {
        DepthAccess::ReadOnly => None,
        DepthAccess::Store | DepthAccess::Discard => Some(wgpu::Operations {
            load: depth_load,
            store: if depth_access == DepthAccess::Store {
                wgpu::StoreOp::Store
            } else {
                wgpu::StoreOp::Discard
            },
        }),
    };
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: color.0,
            depth_slice: None,
            resolve_target: color.1,
            ops: wgpu::Operations {
                load: color_load,
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth,
            depth_ops,
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// A main-view pass on `target` (see [`begin_pass`]).
fn begin_scene_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    target: &FrameTarget,
    background: Option<glam::Vec3>,
    depth_access: DepthAccess,
) -> wgpu::RenderPass<'e> {
    begin_pass(
        encoder,
        label,
        (target.color, target.resolve),
        target.depth,
        background.map(|b| b.extend(1.0)),
        depth_access,
    )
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
            // Compute: the particle quads of the main view (`ParticleRenderer::record_corners`).
            entries: &[uniform(
                0,
                wgpu::ShaderStages::VERTEX
                    | wgpu::ShaderStages::FRAGMENT
                    | wgpu::ShaderStages::COMPUTE,
            )],
        });
        let objects = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("objects layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                // The fragment stage reads the normal matrix (object-space normal maps).
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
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
                // The height map is read by the vertex stage too (displacement).
                wgpu::BindGroupLayoutEntry {
                    visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                    ..texture(7, wgpu::TextureViewDimension::D2)
                },
                wgpu::BindGroupLayoutEntry {
                    visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                    ..sampler(8)
                },
                texture(9, wgpu::TextureViewDimension::D2),
                sampler(10),
                texture(11, wgpu::TextureViewDimension::D2),
                sampler(12),
                texture(13, wgpu::TextureViewDimension::D2Array),
                sampler(14),
                texture(15, wgpu::TextureViewDimension::D2),
                sampler(16),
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
