//! The vocabulary the render core and the techniques share: the frame's stages, the
//! per-view frame uniform, the [`FrameContext`] every technique reads once a frame, and the
//! [`CaptureJob`]s through which techniques ask the core to draw the scene from another
//! viewpoint, and the kinds of registered technique the core calls without naming them:
//! [`stage::StageParticipant`]s (they draw at a stage of the frame),
//! [`capture::ObjectCapture`]s (they capture the scene for objects),
//! [`cards::CardTechnique`]s (cards among the surfaces), [`lighting::LightingInput`]s and
//! [`material::MaterialInput`]s (what surfaces read in groups 3 and 2), and the
//! [`output::FrameOutput`] through which the main view reaches its target. Neither side
//! imports the other for these, so the techniques never import the render core.

pub mod capture;
pub mod cards;
pub mod lighting;
pub mod material;
pub mod output;
pub mod stage;

use glam::{Mat4, Vec3, Vec4};

use crate::gpu::GpuContext;
use crate::math::{Camera, Light};
use crate::scene::MAX_LIGHTS;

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

/// The frame's pass order. Techniques plug into one of these stages.
pub const FRAME_ORDER: [FrameStage; 6] = [
    FrameStage::Captures,
    FrameStage::Skybox,
    FrameStage::Opaque,
    FrameStage::Blended,
    FrameStage::LensFlare,
    FrameStage::Overlay,
];

/// One light as the shader reads it.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LightUniform {
    /// xyz unit direction the light travels (w = 0; normalised here, once, so the shader
    /// does not per pixel) or position (w = 1).
    pub position: [f32; 4],
    /// rgb colour × intensity; w: `1/range` of a point or spot light (0: no range).
    pub color: [f32; 4],
    /// Attenuation coefficients (point and spot lights); w: the cosine of a spot light's
    /// inner angle (-1 otherwise).
    pub attenuation: [f32; 4],
    /// A spot light's unit axis, w: the cosine of its outer angle (-2 otherwise, so
    /// `math::spot_cone` is 1 everywhere).
    pub spot: [f32; 4],
}

impl From<&Light> for LightUniform {
    fn from(l: &Light) -> Self {
        match *l {
            Light::Directional {
                direction,
                color,
                intensity,
            } => LightUniform {
                position: direction.normalize_or_zero().extend(0.0).into(),
                color: (color * intensity).extend(1.0).into(),
                attenuation: [1.0, 0.0, 0.0, -1.0],
                spot: [0.0, 0.0, 0.0, -2.0],
            },
            Light::Point {
                position,
                color,
                intensity,
                attenuation,
                range,
            } => LightUniform {
                position: position.extend(1.0).into(),
                color: (color * intensity).extend(range.recip()).into(),
                attenuation: attenuation.extend(-1.0).into(),
                spot: [0.0, 0.0, 0.0, -2.0],
            },
            Light::Spot {
                position,
                direction,
                color,
                intensity,
                attenuation,
                range,
                inner_deg,
                outer_deg,
            } => LightUniform {
                position: position.extend(1.0).into(),
                color: (color * intensity).extend(range.recip()).into(),
                attenuation: attenuation.extend(inner_deg.to_radians().cos()).into(),
                spot: direction
                    .normalize_or(Vec3::NEG_Y)
                    .extend(outer_deg.to_radians().cos())
                    .into(),
            },
        }
    }
}

/// Per-frame data (group 0).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FrameUniform {
    /// World → clip.
    pub view_proj: [[f32; 4]; 4],
    /// World → view.
    pub view: [[f32; 4]; 4],
    /// Projection × view rotation only (the skybox's camera at the origin).
    pub sky_view_proj: [[f32; 4]; 4],
    /// Eye position (w unused).
    pub camera_pos: [f32; 4],
    /// Ambient light.
    pub ambient: [f32; 4],
    /// World-space clip plane `(n, d)`: fragments with `n·p + d < 0` are discarded.
    pub clip_plane: [f32; 4],
    /// xy: target size in pixels (sprites); zw: projection terms `P[2][2]`, `P[3][2]` (soft
    /// particles linearise depth with them).
    pub viewport: [f32; 4],
    /// x = number of lights used; y = 1 for an orthographic projection.
    pub light_count: [u32; 4],
    /// The lights.
    pub lights: [LightUniform; MAX_LIGHTS],
}

impl FrameUniform {
    /// Fills the uniform for `camera` with `projection`; lights past [`MAX_LIGHTS`] are
    /// ignored (scene validation rejects them earlier).
    pub fn with_projection(
        camera: &Camera,
        projection: Mat4,
        ambient: Vec3,
        lights: &[Light],
    ) -> Self {
        Self::from_matrices(camera.position, camera.view(), projection, ambient, lights)
    }

    /// From an eye position and explicit view and projection matrices (cube faces, mirror
    /// views: their views may include a reflection). The sky sees the view's 3×3 part only.
    pub fn from_matrices(
        eye: Vec3,
        view: Mat4,
        projection: Mat4,
        ambient: Vec3,
        lights: &[Light],
    ) -> Self {
        let mut packed = [LightUniform::default(); MAX_LIGHTS];
        for (slot, l) in packed.iter_mut().zip(lights) {
            *slot = LightUniform::from(l);
        }
        let rotation = Mat4::from_mat3(glam::Mat3::from_mat4(view));
        FrameUniform {
            view_proj: (projection * view).to_cols_array_2d(),
            view: view.to_cols_array_2d(),
            sky_view_proj: (projection * rotation).to_cols_array_2d(),
            camera_pos: eye.extend(1.0).into(),
            ambient: ambient.extend(0.0).into(),
            clip_plane: [0.0, 0.0, 0.0, 1.0],
            viewport: [1.0, 1.0, 0.0, 0.0],
            light_count: [lights.len().min(MAX_LIGHTS) as u32, 0, 0, 0],
            lights: packed,
        }
    }
}

/// One viewpoint's frame uniform (the main camera, a cube face, a mirror view).
pub struct SceneView {
    /// The uniform buffer.
    pub buffer: wgpu::Buffer,
    /// Its bind group (group 0 of every scene pipeline).
    pub group: wgpu::BindGroup,
}

impl SceneView {
    /// A uniform buffer and bind group labelled after `label`, in the frame layout.
    pub fn new(gpu: &GpuContext, layout: &wgpu::BindGroupLayout, label: &str) -> Self {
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

    /// Uploads this view's uniform.
    pub fn write(&self, gpu: &GpuContext, u: &FrameUniform) {
        gpu.queue
            .write_buffer(&self.buffer, 0, bytemuck::bytes_of(u));
    }
}

/// Per-object transform (group 1, storage array indexed by instance).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ObjectUniform {
    /// Object → world.
    pub model: [[f32; 4]; 4],
    /// Inverse transpose of the model's 3×3, for normals.
    pub normal: [[f32; 4]; 4],
}

impl ObjectUniform {
    /// From a model matrix.
    pub fn new(model: Mat4) -> Self {
        let n = glam::Mat3::from_mat4(model).inverse().transpose();
        ObjectUniform {
            model: model.to_cols_array_2d(),
            normal: Mat4::from_mat3(n).to_cols_array_2d(),
        }
    }

    /// The same, with whether the object's surfaces look up the shadow maps (kept in the
    /// normal matrix's unused `[0][3]`; the shader's `receives_shadows`).
    pub fn receiving_shadows(mut self, receive: bool) -> Self {
        self.normal[0][3] = if receive { 1.0 } else { 0.0 };
        self
    }
}

/// What the main view shows instead of the shaded scene: the math behind a technique
/// (its methods, the pipeline bits and labels, are the render core's: `render::pipelines`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum DebugView {
    /// The shaded scene.
    #[default]
    None,
    /// World-space shading normals, `n · 0.5 + 0.5`.
    WorldNormals,
    /// Shading normals in the surface's tangent frame (flat = (0.5, 0.5, 1)).
    TangentNormals,
    /// The cube face the reflected view ray indexes, one colour per face (+x red, −x dark
    /// red, +y green, −y dark green, +z blue, −z dark blue).
    CubeFace,
    /// The sphere-map coordinates of the reflected ray, `(u, v, 0)`.
    SphereMapUv,
    /// Splat weights of layers 0–2 as RGB (layer 3 adds grey).
    SplatWeights,
    /// Particles coloured by the grid cell they are in.
    ParticleCells,
    /// Billboards showing their basis: `right` on the left half, `up` on the right.
    BillboardBases,
    /// Impostors of an octahedral atlas coloured by the cell each one shows:
    /// `((column + 0.5) / cells, (row + 0.5) / cells, 1)`.
    ImpostorCells,
    /// What reaches each surface from lights 0, 1 and 2 through their shadow maps, as red,
    /// green and blue (1: lit, 0: in shadow; a light without shadows is 1).
    ShadowMask,
    /// The texels of the first shadow-casting light's map on the surfaces, as a checker
    /// (large squares: the map is too coarse there), tinted by cascade (red, green, blue,
    /// yellow) or cube face.
    ShadowTexels,
    /// The first shadow-casting light's depth maps over the whole frame, one tile per map
    /// (cascades in order, or cube faces), stored depth as grey (black at the light).
    ShadowMap,
    /// Physically based surfaces' roughness as grey (others black).
    Roughness,
    /// Physically based surfaces' metallic as grey (others black).
    Metallic,
    /// The diffuse part of the light around physically based surfaces alone,
    /// `ao·c_diff·A(n)` (techniques.md §13).
    DiffuseLight,
    /// The specular part of the light around them alone, `ao·S·L_pre(r, ρ)`.
    SpecularLight,
    /// The split-sum table's `(A, B)` at each pixel's `(n·v, roughness)`, as red and green.
    BrdfTable,
}

/// What a frame is drawn for, computed once by the renderer and read by every technique.
pub struct FrameContext {
    /// Time in seconds.
    pub t: f32,
    /// The camera at `t`.
    pub camera: Camera,
    /// Its projection for the target's aspect.
    pub projection: Mat4,
    /// Ambient light.
    pub ambient: Vec3,
    /// The lights at `t`.
    pub lights: Vec<Light>,
    /// Every object's model matrix at `t`.
    pub models: Vec<Mat4>,
    /// The main view's uniform as uploaded.
    pub frame: FrameUniform,
    /// The main target's size in pixels.
    pub size: (u32, u32),
    /// What the main view shows.
    pub debug_view: DebugView,
    /// The card techniques' generations together (`cards::CardTechnique::generation`): a
    /// count that grows whenever what their cards or real-mesh copies show changes. Set
    /// once the cards are arranged, before any capture or lighting input is scheduled;
    /// what a reflected view or a shadow map shows of the cards changes with it.
    pub card_generation: u64,
}

impl FrameContext {
    /// The unit view direction of the main camera (−Z when it has none).
    pub fn forward(&self) -> Vec3 {
        (self.camera.target - self.camera.position).normalize_or(Vec3::NEG_Z)
    }
}

/// One viewpoint of a [`CaptureJob`]: its frame uniform and, for atlases, the viewport of
/// the target it draws into (`x, y, width, height` in pixels).
pub struct CaptureView<'a> {
    /// The view's frame bind group.
    pub frame_group: &'a wgpu::BindGroup,
    /// Where in the target it draws (the whole target when `None`).
    pub viewport: Option<[f32; 4]>,
}

/// A pass a technique asks the render core to record before the main view: the scene drawn
/// into `color` and `depth` from one or more viewpoints. Probe faces, mirror views and
/// impostor captures are all expressed this way; the core knows none of them.
pub struct CaptureJob<'a> {
    /// The pass's label.
    pub label: &'static str,
    /// The colour attachment (a [`crate::gpu::COLOR_FORMAT`] capture, one sample).
    pub color: &'a wgpu::TextureView,
    /// The depth attachment.
    pub depth: &'a wgpu::TextureView,
    /// The clear colour.
    pub clear: Vec4,
    /// The viewpoints, drawn in order into the one pass.
    pub views: Vec<CaptureView<'a>>,
    /// The stages drawn for each view.
    pub stages: &'static [FrameStage],
    /// The view is a reflection (front faces swap, `SurfacePipelineKey::mirrored`).
    pub mirrored: bool,
    /// Discard what lies behind the frame's clip plane (mirror views).
    pub clip: bool,
    /// An object left out (the one that carries the capture).
    pub exclude: Option<usize>,
    /// Draw only this object, and no cards (impostor captures); otherwise every visible
    /// one.
    pub only: Option<usize>,
    /// A texture whose mip chain is rebuilt after the pass (impostor atlases).
    pub mips: Option<&'a wgpu::Texture>,
}

/// The stages a reflected capture (probe face, mirror view) draws.
pub const CAPTURE_STAGES: [FrameStage; 3] =
    [FrameStage::Skybox, FrameStage::Opaque, FrameStage::Blended];
