//! The TOML scene format, as serde types. Field-by-field documentation: docs/scene-format.md.
//!
//! Every table rejects unknown fields. Colours are linear RGB(A); angles are degrees.

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::techniques::shadows::ShadowDesc;
use toml::Spanned;

use crate::gpu::{TextureFilter, TextureWrap};

fn one() -> f32 {
    1.0
}
fn ones3() -> [f32; 3] {
    [1.0; 3]
}
fn ones4() -> [f32; 4] {
    [1.0; 4]
}
fn yes() -> bool {
    true
}

/// The whole file.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Title, description and global settings.
    #[serde(default)]
    pub scene: SceneMeta,
    /// The camera.
    #[serde(default)]
    pub camera: CameraDesc,
    /// Lights (at most 8).
    #[serde(default)]
    pub lights: Vec<Spanned<LightDesc>>,
    /// The environment cube map (and skybox).
    #[serde(default)]
    pub environment: Option<EnvironmentDesc>,
    /// Named textures.
    #[serde(default)]
    pub textures: BTreeMap<String, Spanned<TextureDesc>>,
    /// Named materials.
    #[serde(default)]
    pub materials: BTreeMap<String, Spanned<MaterialDesc>>,
    /// The objects.
    #[serde(default)]
    pub objects: Vec<Spanned<ObjectDesc>>,
    /// Instanced billboard groups.
    #[serde(default)]
    pub billboards: Vec<Spanned<BillboardDesc>>,
    /// 2D sprites over the frame.
    #[serde(default)]
    pub sprites: Vec<Spanned<SpriteDesc>>,
    /// A lens flare for one light.
    #[serde(default)]
    pub lens_flare: Option<Spanned<LensFlareDesc>>,
    /// Impostor groups.
    #[serde(default)]
    pub impostors: Vec<Spanned<ImpostorDesc>>,
    /// Particle systems (a preset, or emitters and forces given in full).
    #[serde(default)]
    pub particles: Vec<Spanned<ParticlesDesc>>,
}

/// `[[particles]]`: a preset and/or explicit settings (those given override the preset's).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticlesDesc {
    /// `"fire"`, `"smoke"`, `"fountain"`, `"explosion"` or `"snow"`.
    #[serde(default)]
    pub preset: Option<crate::techniques::particles::presets::Preset>,
    /// Name (messages, labels).
    #[serde(default)]
    pub name: Option<String>,
    /// Moves every emitter (and the attractor) by this offset.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub position: [f32; 3],
    /// Scales the system in space (positions, speeds, accelerations, sizes).
    #[serde(default = "one")]
    pub scale: f32,
    /// Multiplies rates, bursts and capacity.
    #[serde(default = "one")]
    pub amount: f32,
    /// Random seed (systems of one preset get seed, seed + 1, ...).
    #[serde(default)]
    pub seed: Option<u32>,
    /// Slots.
    #[serde(default)]
    pub capacity: Option<u32>,
    /// Fixed time step, seconds.
    #[serde(default)]
    pub time_step: Option<f32>,
    /// `"additive"` or `"alpha"`.
    #[serde(default)]
    pub blend: Option<crate::techniques::particles::ParticleBlend>,
    /// `"soft_disc"`, `"flame"`, `"smoke"` or the name of a texture.
    #[serde(default)]
    pub sprite: Option<Spanned<String>>,
    /// Colour over life: `[t, r, g, b, a]` stops.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::option_vec_of_arrays")]
    pub color: Option<Vec<[f32; 5]>>,
    /// Size over life: `[t, size]` stops.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::option_vec_of_arrays")]
    pub size: Option<Vec<[f32; 2]>>,
    /// Rotation rate, degrees per second.
    #[serde(default)]
    pub spin: Option<f32>,
    /// Soft-particle fade distance (0 = off).
    #[serde(default)]
    pub soft: Option<f32>,
    /// Constant acceleration.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::option_array")]
    pub gravity: Option<[f32; 3]>,
    /// Drag towards the wind's velocity, 1/s.
    #[serde(default)]
    pub drag: Option<f32>,
    /// The air's velocity.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::option_array")]
    pub wind: Option<[f32; 3]>,
    /// `{ position, strength }`.
    #[serde(default)]
    pub attractor: Option<AttractorDesc>,
    /// `{ strength, frequency, speed }` (strength 0 turns a preset's off).
    #[serde(default)]
    pub turbulence: Option<TurbulenceDesc>,
    /// `{ radius, strength }` separation between neighbours (strength 0 turns it off).
    #[serde(default)]
    pub neighbours: Option<NeighbourDesc>,
    /// Drawn (false: simulated only).
    #[serde(default)]
    pub visible: Option<bool>,
    /// Emitters (replace the preset's first system's).
    #[serde(default)]
    pub emitters: Option<Vec<EmitterDesc>>,
}

/// `attractor = { position, strength }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttractorDesc {
    /// Where it pulls to.
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub position: [f32; 3],
    /// Strength (negative pushes).
    pub strength: f32,
}

/// `turbulence = { strength, frequency, speed }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurbulenceDesc {
    /// Acceleration scale.
    pub strength: f32,
    /// Spatial frequency, 1/m.
    #[serde(default = "one")]
    pub frequency: f32,
    /// Time scale of the field.
    #[serde(default = "one")]
    pub speed: f32,
}

/// `neighbours = { radius, strength }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NeighbourDesc {
    /// Interaction radius.
    pub radius: f32,
    /// Separation strength.
    pub strength: f32,
}

/// `[[particles.emitters]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmitterDesc {
    /// `"point"`, `"sphere"`, `"cone"`, `"box"` or `"disc"`.
    #[serde(default)]
    pub shape: crate::techniques::particles::EmitterShape,
    /// Centre (apex of a cone), relative to the system's position.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub position: [f32; 3],
    /// Main direction of the initial velocity (disc normal, cone axis).
    #[serde(default = "default_up")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub direction: [f32; 3],
    /// Half-angle of the velocity cone, degrees (180 = every direction).
    #[serde(default = "default_emitter_angle")]
    pub angle: f32,
    /// Radius of a sphere, cone or disc.
    #[serde(default)]
    pub radius: f32,
    /// Half extents of a box.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub half_size: [f32; 3],
    /// Initial speed `[min, max]`.
    #[serde(default = "ones2")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub speed: [f32; 2],
    /// Lifetime `[min, max]`, seconds.
    #[serde(default = "ones2")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub lifetime: [f32; 2],
    /// Particles per second.
    #[serde(default)]
    pub rate: f32,
    /// `{ time, count }` bursts.
    #[serde(default)]
    pub bursts: Vec<BurstDesc>,
}

/// `{ time, count }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BurstDesc {
    /// Seconds from the start.
    #[serde(default)]
    pub time: f32,
    /// Particles.
    pub count: u32,
}

fn default_blades() -> u32 {
    12
}
fn default_emitter_angle() -> f32 {
    180.0
}
fn ones2() -> [f32; 2] {
    [1.0; 2]
}

/// `[lens_flare]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LensFlareDesc {
    /// Index into `[[lights]]` (0 = the first).
    pub light: usize,
    /// Overall multiplier.
    #[serde(default = "one")]
    pub intensity: f32,
    /// The elements (default: a glow and six ghosts).
    #[serde(default)]
    pub elements: Option<Vec<FlareElementDesc>>,
}

/// `{ t, size, shape, color }` of a flare element.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlareElementDesc {
    /// Position along light → centre (0 at the light, 1 at the centre).
    pub t: f32,
    /// Radius, fraction of the screen height.
    pub size: f32,
    /// `"glow"`, `"disc"`, `"ring"` or `"hexagon"`.
    #[serde(default)]
    pub shape: crate::techniques::lens_flare::FlareShape,
    /// Linear colour.
    #[serde(default = "ones3")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub color: [f32; 3],
}

/// Alpha handling of billboards.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum AlphaDesc {
    /// Alpha test: discard below `cutoff`, write depth.
    #[default]
    Test,
    /// Alpha blending after the opaque surfaces.
    Blend,
}

/// `[[billboards]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BillboardDesc {
    /// Texture name (its alpha is used; without alpha it is opaque).
    pub texture: Spanned<String>,
    /// `"screen_aligned"`, `"view_plane"`, `"viewpoint"`, `"axial"` or `"crossed_axial"`.
    #[serde(default)]
    pub mode: crate::techniques::billboard::BillboardMode,
    /// World up / the axis of axial billboards.
    #[serde(default = "default_up")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub axis: [f32; 3],
    /// Width and height.
    #[serde(default = "default_billboard_size")]
    #[serde(deserialize_with = "crate::scene::exact::spanned_array")]
    pub size: Spanned<[f32; 2]>,
    /// Quad centre offset from the position, in units of size.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub anchor: [f32; 2],
    /// `"test"` or `"blend"`.
    #[serde(default)]
    pub alpha: AlphaDesc,
    /// Alpha-test threshold.
    #[serde(default = "default_cutoff")]
    pub cutoff: f32,
    /// Quads of a crossed axial billboard (2 or 3).
    #[serde(default = "default_quads")]
    pub quads: u32,
    /// Colour multiplier.
    #[serde(default = "ones4")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub tint: [f32; 4],
    /// Explicit positions.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::vec_of_arrays")]
    pub positions: Vec<[f32; 3]>,
    /// Random positions in a box.
    #[serde(default)]
    pub scatter: Option<ScatterDesc>,
    /// Positions on a regular grid over a rectangle, row by row.
    #[serde(default)]
    pub grid: Option<GridDesc>,
    /// Whether the cards cast shadows.
    #[serde(default = "yes")]
    pub cast_shadows: bool,
}

/// `[[impostors]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImpostorDesc {
    /// Name of the object to capture (it is then drawn only through its impostors).
    pub object: String,
    /// View-direction change (degrees) that triggers a new capture.
    #[serde(default = "default_max_angle")]
    pub max_angle: f32,
    /// Distance ratio that triggers a new capture.
    #[serde(default = "default_distance_ratio")]
    pub max_distance_ratio: f32,
    /// Capture side in texels (of each atlas cell).
    #[serde(default = "default_impostor_resolution")]
    pub resolution: u32,
    /// Cells per side of an octahedral atlas captured once (0 = one view, re-captured).
    #[serde(default)]
    pub atlas: u32,
    /// Directions the atlas covers: `hemisphere` (from above, the default) or `sphere`.
    #[serde(default)]
    pub atlas_layout: crate::techniques::impostor::AtlasLayout,
    /// Instances nearer than this to the eye are drawn as the real mesh (0 = never).
    #[serde(default)]
    pub near_distance: f32,
    /// Explicit positions.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::vec_of_arrays")]
    pub positions: Vec<[f32; 3]>,
    /// Random positions in a box.
    #[serde(default)]
    pub scatter: Option<ScatterDesc>,
    /// Positions on a regular grid, row by row.
    #[serde(default)]
    pub grid: Option<GridDesc>,
}

fn default_max_angle() -> f32 {
    10.0
}
fn default_distance_ratio() -> f32 {
    1.5
}
fn default_impostor_resolution() -> u32 {
    256
}

/// `grid = { count, min, max }`: `count` positions on a ⌈√count⌉-wide grid spanning the box
/// from `min` to `max` (x across, then y, z follows y).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridDesc {
    /// Number of instances.
    pub count: u32,
    /// First corner.
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub min: [f32; 3],
    /// Opposite corner.
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub max: [f32; 3],
}

fn default_billboard_size() -> Spanned<[f32; 2]> {
    Spanned::new(0..0, [1.0, 1.0])
}
fn default_cutoff() -> f32 {
    0.5
}
fn default_quads() -> u32 {
    2
}

/// `scatter = { count, min, max, seed }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScatterDesc {
    /// Number of instances.
    pub count: u32,
    /// Box corner.
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub min: [f32; 3],
    /// Opposite corner.
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub max: [f32; 3],
    /// Random seed.
    #[serde(default)]
    pub seed: u32,
}

/// `[[sprites]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpriteDesc {
    /// Texture name.
    pub texture: Spanned<String>,
    /// Top-left pixel.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub position: [f32; 2],
    /// Whole-number magnification.
    #[serde(default = "default_scale")]
    pub scale: u32,
}

fn default_scale() -> u32 {
    1
}

/// `[scene]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneMeta {
    /// Shown in the gallery.
    #[serde(default)]
    pub title: Option<String>,
    /// One line shown under the image in the gallery.
    #[serde(default)]
    pub description: String,
    /// The formula the scene demonstrates (gallery caption).
    #[serde(default)]
    pub formula: String,
    /// Clear colour, linear RGB.
    #[serde(default = "default_background")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub background: [f32; 3],
    /// Ambient light, linear RGB.
    #[serde(default = "default_ambient")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub ambient: [f32; 3],
    /// Time (seconds) the gallery and `mappa render` show by default (particle scenes
    /// need some simulated time to fill up).
    #[serde(default)]
    pub preview_time: f32,
    /// Exposure of the HDR frame, stops (techniques.md §14).
    #[serde(default)]
    pub exposure: f32,
    /// Tone mapper of the HDR frame.
    #[serde(default)]
    pub tonemap: crate::techniques::tonemap::ToneMapper,
}

fn default_background() -> [f32; 3] {
    [0.02, 0.02, 0.03]
}
fn default_ambient() -> [f32; 3] {
    [0.08, 0.08, 0.1]
}

impl Default for SceneMeta {
    fn default() -> Self {
        SceneMeta {
            title: None,
            description: String::new(),
            formula: String::new(),
            background: default_background(),
            ambient: default_ambient(),
            preview_time: 0.0,
            exposure: 0.0,
            tonemap: Default::default(),
        }
    }
}

/// Projection kind.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum ProjectionKind {
    /// Perspective (uses `fov_y`).
    #[default]
    Perspective,
    /// Orthographic (uses `ortho_height`).
    Orthographic,
}

/// `[camera]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    /// Eye position.
    #[serde(default = "default_eye")]
    #[serde(deserialize_with = "crate::scene::exact::spanned_array")]
    pub position: Spanned<[f32; 3]>,
    /// Point looked at.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub target: [f32; 3],
    /// Up direction.
    #[serde(default = "default_up")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub up: [f32; 3],
    /// Projection.
    #[serde(default)]
    pub projection: ProjectionKind,
    /// Vertical field of view, degrees (perspective).
    #[serde(default = "default_fov")]
    pub fov_y: Spanned<f32>,
    /// Visible height in world units (orthographic).
    #[serde(default = "default_ortho")]
    pub ortho_height: Spanned<f32>,
    /// Near plane.
    #[serde(default = "default_near")]
    pub near: Spanned<f32>,
    /// Far plane.
    #[serde(default = "default_far")]
    pub far: Spanned<f32>,
    /// Orbit about the target's vertical axis, degrees per second (animations).
    #[serde(default)]
    pub orbit_speed: f32,
}

fn default_eye() -> Spanned<[f32; 3]> {
    Spanned::new(0..0, [0.0, 2.0, 6.0])
}
fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn default_fov() -> Spanned<f32> {
    Spanned::new(0..0, 45.0)
}
fn default_ortho() -> Spanned<f32> {
    Spanned::new(0..0, 4.0)
}
fn default_near() -> Spanned<f32> {
    Spanned::new(0..0, 0.1)
}
fn default_far() -> Spanned<f32> {
    Spanned::new(0..0, 100.0)
}

impl Default for CameraDesc {
    fn default() -> Self {
        CameraDesc {
            position: default_eye(),
            target: [0.0; 3],
            up: default_up(),
            projection: ProjectionKind::Perspective,
            fov_y: default_fov(),
            ortho_height: default_ortho(),
            near: default_near(),
            far: default_far(),
            orbit_speed: 0.0,
        }
    }
}

/// `[[lights]]`.
#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum LightDesc {
    /// Parallel light.
    Directional {
        /// Direction the light travels.
        #[serde(deserialize_with = "crate::scene::exact::array")]
        direction: [f32; 3],
        /// Linear RGB.
        #[serde(default = "ones3")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        color: [f32; 3],
        /// Multiplier.
        #[serde(default = "one")]
        intensity: f32,
        /// Orbit about the world's vertical axis, degrees per second (animations).
        #[serde(default)]
        orbit: f32,
        /// Shadow maps (techniques.md §12).
        #[serde(default)]
        shadows: Option<ShadowDesc>,
    },
    /// Point light.
    Point {
        /// Position.
        #[serde(deserialize_with = "crate::scene::exact::array")]
        position: [f32; 3],
        /// Linear RGB.
        #[serde(default = "ones3")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        color: [f32; 3],
        /// Multiplier.
        #[serde(default = "one")]
        intensity: f32,
        /// Constant, linear, quadratic attenuation.
        #[serde(default = "default_attenuation")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        attenuation: [f32; 3],
        /// Distance where the light ends (glTF's `range`): the falloff times
        /// `clamp(1 − (d/range)⁴, 0, 1)`; none by default.
        #[serde(default)]
        range: Option<f32>,
        /// Orbit about the world's vertical axis, degrees per second (animations).
        #[serde(default)]
        orbit: f32,
        /// Shadow maps (techniques.md §12).
        #[serde(default)]
        shadows: Option<ShadowDesc>,
    },
    /// Spot light: a point light limited to a cone.
    Spot {
        /// Position.
        #[serde(deserialize_with = "crate::scene::exact::array")]
        position: [f32; 3],
        /// The cone's axis (the way the light shines).
        #[serde(deserialize_with = "crate::scene::exact::array")]
        direction: [f32; 3],
        /// Half-angle of the fully lit cone, degrees.
        #[serde(default = "default_inner_angle")]
        inner_angle: f32,
        /// Half-angle where the light ends, degrees.
        #[serde(default = "default_outer_angle")]
        outer_angle: f32,
        /// Linear RGB.
        #[serde(default = "ones3")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        color: [f32; 3],
        /// Multiplier.
        #[serde(default = "one")]
        intensity: f32,
        /// Constant, linear, quadratic attenuation.
        #[serde(default = "default_attenuation")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        attenuation: [f32; 3],
        /// Distance where the light ends (glTF's `range`): the falloff times
        /// `clamp(1 − (d/range)⁴, 0, 1)`; none by default.
        #[serde(default)]
        range: Option<f32>,
        /// Orbit about the world's vertical axis, degrees per second (animations).
        #[serde(default)]
        orbit: f32,
        /// Shadow maps (techniques.md §12).
        #[serde(default)]
        shadows: Option<ShadowDesc>,
    },
}

fn default_inner_angle() -> f32 {
    20.0
}

fn default_outer_angle() -> f32 {
    30.0
}

fn default_attenuation() -> [f32; 3] {
    [1.0, 0.0, 0.02]
}

/// Colour space of a texture file.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum ColorSpaceDesc {
    /// Colour (decoded from sRGB when sampled).
    #[default]
    Srgb,
    /// Data (heights, normals, weights): sampled as stored.
    Linear,
}

/// `[textures.NAME]`: exactly one of `path` and `procedural`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureDesc {
    /// PNG, JPEG or HDR file, relative to the scene file.
    #[serde(default)]
    pub path: Option<Spanned<String>>,
    /// A generated texture.
    #[serde(default)]
    pub procedural: Option<Spanned<ProceduralDesc>>,
    /// `"srgb"` (colour, default) or `"linear"` (data).
    #[serde(default)]
    pub color_space: ColorSpaceDesc,
    /// `"linear"` (default) or `"nearest"`.
    #[serde(default)]
    pub filter: TextureFilter,
    /// `"repeat"` (default), `"clamp"` or `"mirror"`.
    #[serde(default)]
    pub wrap: TextureWrap,
    /// Wrap mode along v when it differs from `wrap` (glTF's `wrapT`).
    #[serde(default)]
    pub wrap_v: Option<TextureWrap>,
    /// Minification filter when it differs from `filter` (glTF's `minFilter`).
    #[serde(default)]
    pub min_filter: Option<TextureFilter>,
    /// Filter between mip levels when it differs from `filter`.
    #[serde(default)]
    pub mip_filter: Option<TextureFilter>,
    /// Generate mipmaps (default true).
    #[serde(default = "yes")]
    pub mipmaps: bool,
    /// Anisotropic filtering 1..=16 (default 1).
    #[serde(default = "default_aniso")]
    pub anisotropy: Spanned<u16>,
}

fn default_aniso() -> Spanned<u16> {
    Spanned::new(0..0, 1)
}

/// `procedural = { kind = "...", ... }`.
#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ProceduralDesc {
    /// Checkerboard.
    Checker {
        /// Side in texels.
        #[serde(default = "default_tex_size")]
        size: u32,
        /// Squares per side.
        #[serde(default = "default_cells")]
        cells: u32,
        /// First colour.
        #[serde(default = "ones3")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        a: [f32; 3],
        /// Second colour.
        #[serde(default)]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        b: [f32; 3],
    },
    /// Running-bond bricks.
    Bricks {
        /// Side in texels.
        #[serde(default = "default_tex_size")]
        size: u32,
        /// Brick rows.
        #[serde(default = "default_cells")]
        rows: u32,
        /// Brick colour.
        #[serde(default = "default_brick")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        brick: [f32; 3],
        /// Mortar colour.
        #[serde(default = "default_mortar")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        mortar: [f32; 3],
        /// Mortar width, fraction of a row.
        #[serde(default = "default_mortar_width")]
        mortar_width: f32,
    },
    /// The scene's `[environment]` baked into a 2D sphere map (for sphere mapping).
    Environment {
        /// Side in texels.
        #[serde(default = "default_tex_size")]
        size: u32,
        /// `"sphere"` (the slide's lat-long map) or `"matcap"` (view-space disc).
        #[serde(default)]
        layout: SphereLayoutDesc,
    },
    /// Height field of running-bond bricks (linear): bricks 1 with bevelled edges,
    /// mortar 0.
    BricksHeight {
        /// Side in texels.
        #[serde(default = "default_tex_size")]
        size: u32,
        /// Brick rows.
        #[serde(default = "default_cells")]
        rows: u32,
        /// Mortar width, fraction of a row.
        #[serde(default = "default_mortar_width")]
        mortar_width: f32,
    },
    /// Fractal noise height field (linear), for terrains and rock.
    FbmHeight {
        /// Side in texels.
        #[serde(default = "default_tex_size")]
        size: u32,
        /// Cells of the coarsest octave.
        #[serde(default = "default_fbm_cells")]
        cells: u32,
        /// Octaves.
        #[serde(default = "default_octaves")]
        octaves: u32,
        /// Seed.
        #[serde(default)]
        seed: u32,
    },
    /// A tangent-space normal map baked from another (height) texture.
    NormalFromHeight {
        /// The height texture's name.
        height: String,
        /// Bump strength of the bake.
        #[serde(default = "one")]
        strength: f32,
    },
    /// An object-space normal map for the UV sphere, baked from a height texture.
    SphereObjectNormals {
        /// The height texture's name.
        height: String,
        /// Bump strength of the bake.
        #[serde(default = "one")]
        strength: f32,
    },
    /// A splat control map (sand, grass, rock, snow) from a height texture and its slope.
    SplatControl {
        /// The height texture's name.
        height: String,
        /// World size the height map spans.
        #[serde(default = "default_extent")]
        extent: f32,
        /// World height of height value 1.
        #[serde(default = "one")]
        height_scale: f32,
    },
    /// A stylised tree with a transparent background (for billboards and impostors).
    Tree {
        /// Side in texels.
        #[serde(default = "default_tex_size")]
        size: u32,
        /// Random seed (leaf clumps).
        #[serde(default)]
        seed: u32,
    },
    /// A tuft of grass blades with a transparent background (axial billboards).
    Grass {
        /// Side in texels.
        #[serde(default = "default_tex_size")]
        size: u32,
        /// Number of blades.
        #[serde(default = "default_blades")]
        blades: u32,
        /// Random seed.
        #[serde(default)]
        seed: u32,
    },
    /// A white disc whose alpha falls off towards the rim (particles, glows).
    SoftDisc {
        /// Side in texels.
        #[serde(default = "default_tex_size")]
        size: u32,
    },
    /// Fractal value noise between two colours.
    Noise {
        /// Side in texels.
        #[serde(default = "default_tex_size")]
        size: u32,
        /// Cells of the coarsest octave.
        #[serde(default = "default_cells")]
        cells: u32,
        /// Random seed.
        #[serde(default)]
        seed: u32,
        /// Colour at 0.
        #[serde(default)]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        a: [f32; 3],
        /// Colour at 1.
        #[serde(default = "ones3")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        b: [f32; 3],
    },
}

/// Layout of a baked sphere map.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum SphereLayoutDesc {
    /// The slide's formula.
    #[default]
    Sphere,
    /// View-space matcap.
    Matcap,
}

fn default_fbm_cells() -> u32 {
    4
}
fn default_octaves() -> u32 {
    5
}
fn default_extent() -> f32 {
    10.0
}

fn default_tex_size() -> u32 {
    256
}
fn default_cells() -> u32 {
    8
}
fn default_brick() -> [f32; 3] {
    [0.45, 0.12, 0.06]
}
fn default_mortar() -> [f32; 3] {
    [0.6, 0.6, 0.55]
}
fn default_mortar_width() -> f32 {
    0.08
}

/// `[materials.NAME]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialDesc {
    /// Linear RGBA, multiplied with the texture.
    #[serde(default = "ones4")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub base_color: [f32; 4],
    /// Name of a texture in `[textures]`.
    #[serde(default)]
    pub texture: Option<Spanned<String>>,
    /// Specular reflectance.
    #[serde(default = "default_specular")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub specular: [f32; 3],
    /// Specular exponent.
    #[serde(default = "default_shininess")]
    pub shininess: Spanned<f32>,
    /// No lighting: output texture × colour.
    #[serde(default)]
    pub unlit: bool,
    /// Texture coordinate scale (tiling).
    #[serde(default = "default_uv_scale")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub uv_scale: [f32; 2],
    /// Environment reflection: `"none"`, `"cube"`, `"sphere"` or `"matcap"`.
    #[serde(default = "default_env_mapping")]
    pub environment: Spanned<EnvMappingDesc>,
    /// Reflection mix 0..=1 (default 1 when `environment` is set).
    #[serde(default = "default_reflectivity")]
    pub reflectivity: Spanned<f32>,
    /// Texture holding the sphere map / matcap image.
    #[serde(default)]
    pub env_image: Option<Spanned<String>>,
    /// Height field (a linear texture, red channel) for `bump` and `displacement`.
    #[serde(default)]
    pub height_map: Option<Spanned<String>>,
    /// Bump-mapping strength (0 = off); needs `height_map`.
    #[serde(default = "default_bump")]
    pub bump: Spanned<f32>,
    /// Displacement `h = scale·height + bias` along the normal; needs `height_map`.
    #[serde(default)]
    pub displacement: Option<Spanned<DisplacementDesc>>,
    /// Normal map (a linear texture).
    #[serde(default)]
    pub normal_map: Option<Spanned<String>>,
    /// `"tangent"` (default) or `"object"`.
    #[serde(default)]
    pub normal_space: NormalSpaceDesc,
    /// 3 (default) or 2 (z rebuilt from x and y).
    #[serde(default = "default_channels")]
    pub normal_channels: Spanned<u32>,
    /// Texture splatting: four layers mixed by a control map.
    #[serde(default)]
    pub splat: Option<Spanned<SplatDesc>>,
    /// Parallax occlusion mapping of the `height_map`.
    #[serde(default)]
    pub parallax: Option<Spanned<crate::techniques::parallax::ParallaxDesc>>,
    /// Texture coordinate offset, after `uv_scale` and `uv_rotation`.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub uv_offset: [f32; 2],
    /// Texture coordinate rotation, degrees (glTF's `KHR_texture_transform`).
    #[serde(default)]
    pub uv_rotation: f32,
    /// Multiplies the normal map's x and y (glTF's `normalTexture.scale`); needs
    /// `normal_map`.
    #[serde(default = "default_normal_scale")]
    pub normal_scale: Spanned<f32>,
    /// `"opengl"` (default: green up the image, as glTF and Blender) or `"directx"`
    /// (green down); needs a tangent-space `normal_map`.
    #[serde(default)]
    pub normal_map_convention: Option<Spanned<NormalConventionDesc>>,
    /// Emitted light, linear RGB, added to the shaded colour.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub emissive: [f32; 3],
    /// Texture (sRGB) multiplying `emissive`.
    #[serde(default)]
    pub emissive_map: Option<Spanned<String>>,
    /// Ambient-occlusion texture (red channel, a linear texture), on the ambient and
    /// environment terms.
    #[serde(default)]
    pub occlusion_map: Option<Spanned<String>>,
    /// How much of the occlusion applies, 0..=1 (default 1); needs `occlusion_map`.
    #[serde(default = "default_occlusion_strength")]
    pub occlusion_strength: Spanned<f32>,
    /// `"opaque"`, `"mask"` or `"blend"` (default: `"blend"` when `base_color`'s alpha
    /// is below 1, else `"opaque"`).
    #[serde(default)]
    pub alpha: Option<Spanned<MaterialAlphaDesc>>,
    /// The alpha below which `alpha = "mask"` drops a fragment (default 0.5).
    #[serde(default)]
    pub alpha_cutoff: Option<Spanned<f32>>,
    /// Draw both sides (no culling; back faces shade with their normal reversed).
    #[serde(default)]
    pub double_sided: bool,
    /// `"phong"` (default: Blinn-Phong with `specular` and `shininess`) or `"pbr"`
    /// (glTF's metallic-roughness BRDF).
    #[serde(default)]
    pub shading: Option<Spanned<ShadingDesc>>,
    /// Metallic, 0..=1 (default 0).
    #[serde(default)]
    pub metallic: Option<Spanned<f32>>,
    /// Perceptual roughness, 0..=1 (default 0.5).
    #[serde(default)]
    pub roughness: Option<Spanned<f32>>,
    /// Texture (linear) whose blue channel multiplies `metallic` and green `roughness`.
    #[serde(default)]
    pub metallic_roughness_map: Option<Spanned<String>>,
}

/// A material's `shading`.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ShadingDesc {
    /// The lecture's Blinn-Phong model.
    Phong,
    /// glTF's metallic-roughness model (techniques.md §13).
    Pbr,
}

fn default_normal_scale() -> Spanned<f32> {
    Spanned::new(0..0, 1.0)
}

fn default_occlusion_strength() -> Spanned<f32> {
    Spanned::new(0..0, 1.0)
}

/// Which way a normal map's green channel points.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum NormalConventionDesc {
    /// Up the image (glTF, Blender, OpenGL).
    Opengl,
    /// Down the image (DirectX, Unreal, 3ds Max).
    Directx,
}

/// A material's `alpha` (glTF's `alphaMode`).
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum MaterialAlphaDesc {
    /// Alpha ignored.
    Opaque,
    /// Alpha-tested against `alpha_cutoff`.
    Mask,
    /// Alpha-blended.
    Blend,
}

fn default_bump() -> Spanned<f32> {
    Spanned::new(0..0, 0.0)
}

fn default_channels() -> Spanned<u32> {
    Spanned::new(0..0, 3)
}

/// `displacement = { scale, bias }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisplacementDesc {
    /// World units per unit of height.
    #[serde(default = "one")]
    pub scale: f32,
    /// Offset added to every displacement.
    #[serde(default)]
    pub bias: f32,
}

/// Space of a normal map.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum NormalSpaceDesc {
    /// Tangent space (TBN).
    #[default]
    Tangent,
    /// Object space.
    Object,
}

/// `splat = { control, layers, tiling, height_blend }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SplatDesc {
    /// Control (weights) texture, sampled with the mesh's own UVs.
    pub control: Spanned<String>,
    /// Exactly four colour textures of one size.
    pub layers: Spanned<Vec<String>>,
    /// UV tiling of each layer.
    #[serde(default = "default_tiling")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub tiling: [f32; 4],
    /// Height-based blending (layer alpha = height).
    #[serde(default)]
    pub height_blend: bool,
}

fn default_tiling() -> [f32; 4] {
    [1.0; 4]
}

fn default_env_mapping() -> Spanned<EnvMappingDesc> {
    Spanned::new(0..0, EnvMappingDesc::None)
}

fn default_reflectivity() -> Spanned<f32> {
    Spanned::new(0..0, 1.0)
}

/// `environment = "..."` of a material.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum EnvMappingDesc {
    /// No reflection.
    #[default]
    None,
    /// Cube map.
    Cube,
    /// The slide's sphere map.
    Sphere,
    /// View-space sphere map.
    Matcap,
}

/// `[environment]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentDesc {
    /// Where the cube map comes from.
    pub source: Spanned<EnvSourceDesc>,
    /// Draw it as the background (default true).
    #[serde(default = "yes")]
    pub skybox: bool,
    /// Light `pbr` surfaces with it (default true).
    #[serde(default = "yes")]
    pub lighting: bool,
    /// Factor of that light (default 1).
    #[serde(default = "one")]
    pub intensity: f32,
    /// Degrees the whole environment is turned about +Y when it loads (default 0).
    #[serde(default)]
    pub rotation: f32,
}

/// `source = { kind = "...", ... }`.
#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum EnvSourceDesc {
    /// Procedural sky.
    Sky {
        /// Face size in texels.
        #[serde(default = "default_face_size")]
        size: u32,
        /// Colour straight up.
        #[serde(default = "default_zenith")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        zenith: [f32; 3],
        /// Colour at the horizon.
        #[serde(default = "default_horizon")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        horizon: [f32; 3],
        /// Colour below the horizon.
        #[serde(default = "default_ground")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        ground: [f32; 3],
        /// Direction towards the sun.
        #[serde(default = "default_sun_dir")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        sun_direction: [f32; 3],
        /// Sun colour.
        #[serde(default = "default_sun_color")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        sun_color: [f32; 3],
        /// Sun angular radius, degrees.
        #[serde(default = "default_sun_size")]
        sun_size: f32,
        /// Cloud cover 0..1.
        #[serde(default = "default_clouds")]
        clouds: f32,
        /// Cloud noise seed.
        #[serde(default = "default_sky_seed")]
        seed: u32,
    },
    /// Six images: +x, -x, +y, -y, +z, -z.
    Faces {
        /// The six paths.
        paths: Vec<String>,
    },
    /// A horizontal (4:3) or vertical (3:4) cross image.
    Cross {
        /// The path.
        path: String,
    },
    /// A 2:1 lat-long image.
    Equirect {
        /// The path.
        path: String,
        /// Face size of the resampled cube.
        #[serde(default = "default_face_size")]
        size: u32,
    },
}

fn default_face_size() -> u32 {
    256
}
fn default_zenith() -> [f32; 3] {
    [0.10, 0.25, 0.65]
}
fn default_horizon() -> [f32; 3] {
    [0.65, 0.75, 0.90]
}
fn default_ground() -> [f32; 3] {
    [0.18, 0.16, 0.14]
}
fn default_sun_dir() -> [f32; 3] {
    [0.4, 0.5, -0.75]
}
fn default_sun_color() -> [f32; 3] {
    [1.0, 0.92, 0.75]
}
fn default_sun_size() -> f32 {
    2.5
}
fn default_clouds() -> f32 {
    0.4
}
fn default_sky_seed() -> u32 {
    1
}

pub(super) fn default_specular() -> [f32; 3] {
    [0.3; 3]
}
fn default_shininess() -> Spanned<f32> {
    Spanned::new(0..0, 32.0)
}
fn default_uv_scale() -> [f32; 2] {
    [1.0, 1.0]
}

/// `[[objects]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectDesc {
    /// Optional name (messages, viewer).
    #[serde(default)]
    pub name: Option<String>,
    /// The geometry.
    pub mesh: Spanned<MeshDesc>,
    /// Name of a material in `[materials]`; default: the glTF's own material, else white.
    #[serde(default)]
    pub material: Option<Spanned<String>>,
    /// Translation.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub position: [f32; 3],
    /// Rotation, Euler angles in degrees applied X, then Y, then Z.
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub rotation: [f32; 3],
    /// Scale per axis.
    #[serde(default = "ones3")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub scale: [f32; 3],
    /// Spin, degrees per second about X, Y, Z (animations).
    #[serde(default)]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub spin: [f32; 3],
    /// Orbit about the world's vertical axis through the origin, degrees per second.
    #[serde(default)]
    pub orbit: f32,
    /// Make this object a dynamic cube-map probe (its material must use `environment = "cube"`).
    #[serde(default)]
    pub probe: Option<Spanned<ProbeDesc>>,
    /// Make this object a planar mirror.
    #[serde(default)]
    pub mirror: Option<Spanned<MirrorDesc>>,
    /// Drawn into the lights' shadow maps.
    #[serde(default = "yes")]
    pub cast_shadows: bool,
    /// Darkened by the lights' shadow maps.
    #[serde(default = "yes")]
    pub receive_shadows: bool,
}

/// `probe = { ... }` of an object.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeDesc {
    /// `"every_frame"`, `"every_n_frames"`, `"one_face_per_frame"` or `"on_demand"`.
    #[serde(default)]
    pub refresh: crate::techniques::dynamic_cube::RefreshPolicy,
    /// N of `"every_n_frames"`.
    #[serde(default = "default_every")]
    pub every: u32,
    /// Face side in texels.
    #[serde(default = "default_probe_size")]
    pub size: u32,
}

fn default_every() -> u32 {
    1
}
fn default_probe_size() -> u32 {
    128
}

/// `mirror = { ... }` of an object.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MirrorDesc {
    /// The mirror's normal in object space (default +Y, the plane mesh's normal).
    #[serde(default = "default_mirror_normal")]
    #[serde(deserialize_with = "crate::scene::exact::array")]
    pub normal: [f32; 3],
    /// Mix of the reflection over the object's own shading.
    #[serde(default = "one")]
    pub reflectivity: f32,
    /// Eye movement (world units) below which the previous image is reused.
    #[serde(default = "default_reuse_distance")]
    pub reuse_distance: f32,
    /// View-direction change (degrees) below which the previous image is reused.
    #[serde(default = "default_reuse_angle")]
    pub reuse_angle: f32,
}

fn default_mirror_normal() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn default_reuse_distance() -> f32 {
    0.01
}
fn default_reuse_angle() -> f32 {
    0.5
}

/// `mesh = { kind = "...", ... }`.
#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum MeshDesc {
    /// XZ grid.
    Plane {
        /// Size along X and Z.
        #[serde(default = "default_plane_size")]
        #[serde(deserialize_with = "crate::scene::exact::array")]
        size: [f32; 2],
        /// Quads per side.
        #[serde(default = "default_subdiv")]
        subdivisions: u32,
    },
    /// Cube.
    Cube {
        /// Side.
        #[serde(default = "one")]
        size: f32,
    },
    /// UV sphere.
    Sphere {
        /// Radius.
        #[serde(default = "one")]
        radius: f32,
        /// Segments around Y.
        #[serde(default = "default_segments")]
        segments: u32,
        /// Rings pole to pole.
        #[serde(default = "default_rings")]
        rings: u32,
    },
    /// Torus around Y.
    Torus {
        /// Ring radius.
        #[serde(default = "one")]
        major: f32,
        /// Tube radius.
        #[serde(default = "default_minor")]
        minor: f32,
        /// Segments around the ring.
        #[serde(default = "default_segments")]
        segments: u32,
        /// Segments around the tube.
        #[serde(default = "default_rings")]
        sides: u32,
    },
    /// Capped cylinder along Y.
    Cylinder {
        /// Radius.
        #[serde(default = "default_minor_radius")]
        radius: f32,
        /// Height.
        #[serde(default = "one")]
        height: f32,
        /// Segments around Y.
        #[serde(default = "default_segments")]
        segments: u32,
    },
    /// A low-poly tree (trunk and canopy) standing on its origin.
    Tree {
        /// Height.
        #[serde(default = "default_tree_height")]
        height: f32,
        /// Segments around the trunk and canopy.
        #[serde(default = "default_tree_segments")]
        segments: u32,
    },
    /// Wavefront OBJ file.
    Obj {
        /// Path relative to the scene file.
        path: String,
    },
    /// glTF 2.0 file (.gltf or .glb).
    Gltf {
        /// Path relative to the scene file.
        path: String,
    },
}

fn default_tree_height() -> f32 {
    2.0
}
fn default_tree_segments() -> u32 {
    12
}

fn default_plane_size() -> [f32; 2] {
    [10.0, 10.0]
}
fn default_subdiv() -> u32 {
    1
}
fn default_segments() -> u32 {
    32
}
fn default_rings() -> u32 {
    16
}
fn default_minor() -> f32 {
    0.3
}
fn default_minor_radius() -> f32 {
    0.5
}
