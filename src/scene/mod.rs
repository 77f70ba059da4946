//! Scene files: parse (TOML), validate, resolve and load assets into a [`SceneData`].
//!
//! Errors carry the scene file, the line and column of the offending value, the field and
//! what was expected. Asset paths resolve relative to the scene file's folder and may not
//! leave it unless the caller allows it.

mod budget;
pub mod desc;
pub(crate) mod exact;
mod particles;
pub mod ranges;

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::{EulerRot, Mat4, Quat, Vec2, Vec3, Vec4};
use toml::Spanned;

use crate::assets::{
    AssetRoot, ColorSpace, Image, LoadLimits, Mesh, MeshSize, load_gltf_within, load_obj_within,
    procedural,
};
use crate::error::{Error, Result};
use crate::gpu::SamplerOptions;
use crate::math::{Camera, Light, Projection, turned_degrees};
use crate::techniques::billboard::{BillboardGroup, BillboardMode, Sprite};
use crate::techniques::dynamic_cube::ProbeSettings;
use crate::techniques::environment::{
    CubeImage, CubeSource, ProceduralSky, SphereLayout, sphere_map_from_cube,
};
use crate::techniques::impostor::{ImpostorAtlas, ImpostorGroup, ImpostorSettings, MAX_ATLAS_SIDE};
use crate::techniques::lens_flare::{FlareElement, LensFlare, default_elements};
pub use crate::techniques::mirror::MirrorSettings;
use crate::techniques::mirror::ReusePolicy;
use crate::techniques::particles::ParticleSystem;
use budget::{Budget, ImageCache};
pub use budget::{MAX_SCENE_TRIANGLES, size_text};
use desc::{
    ColorSpaceDesc, EnvMappingDesc, EnvSourceDesc, EnvironmentDesc, LightDesc, MaterialDesc,
    MeshDesc, ObjectDesc, ProceduralDesc, ProjectionKind, SceneFile, SphereLayoutDesc, TextureDesc,
};

/// Most lights a scene may have (the shader's fixed array).
pub const MAX_LIGHTS: usize = 8;
/// Largest procedural texture side.
pub const MAX_PROCEDURAL_SIDE: u32 = 4096;
/// Largest grid subdivision / segment count of a procedural mesh.
pub const MAX_SUBDIVISIONS: u32 = 2048;

/// A texture ready for upload.
#[derive(Debug, Clone)]
pub struct TextureData {
    /// Name in the scene.
    pub name: String,
    /// Texels.
    pub image: Image,
    /// Sampling.
    pub sampler: SamplerOptions,
}

/// Which environment a material reflects (techniques.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum EnvMapping {
    /// No reflection.
    #[default]
    None,
    /// The scene's cube map (or the object's dynamic probe) along `r`.
    Cube,
    /// A sphere-map image indexed with the slide's formula (world frame, pole on +Z).
    Sphere,
    /// A view-space sphere map ("matcap").
    Matcap,
    /// A planar mirror's reflection image at projective screen coordinates.
    Mirror,
}

impl EnvMapping {
    /// The mode number `lit.wgsl` switches on.
    pub fn shader_mode(self) -> u32 {
        match self {
            EnvMapping::None => 0,
            EnvMapping::Cube => 1,
            EnvMapping::Sphere => 2,
            EnvMapping::Matcap => 3,
            EnvMapping::Mirror => 4,
        }
    }
}

/// The scene's environment: a cube map, optionally drawn as the skybox.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvironmentData {
    /// The six faces.
    pub cube: CubeImage,
    /// Draw it as the background (techniques.md §3).
    pub skybox: bool,
}

/// Space of a normal map (techniques.md §5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NormalSpace {
    /// Re-oriented by the mesh's TBN frame.
    Tangent,
    /// In the object's frame.
    Object,
}

/// A normal map on a material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalMapData {
    /// Index into [`SceneData::textures`].
    pub texture: usize,
    /// Tangent or object space.
    pub space: NormalSpace,
    /// Two channels (z rebuilt) instead of three.
    pub two_channel: bool,
}

/// Texture splatting on a material (techniques.md §1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplatData {
    /// Control texture index.
    pub control: usize,
    /// The four layer texture indices (same size).
    pub layers: [usize; 4],
    /// Tiling of each layer.
    pub tiling: [f32; 4],
    /// Height-based blending with layer alpha as height.
    pub height_blend: bool,
}

/// Surface detail of a material: one height field for bump mapping and displacement, a
/// normal map, splatting (techniques.md §1, 4, 5, 6).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SurfaceDetail {
    /// Height field texture index (red channel, linear).
    pub height_map: Option<usize>,
    /// Bump-mapping strength; 0 = off.
    pub bump_strength: f32,
    /// Displacement `(scale, bias)`; `None` = off.
    pub displacement: Option<(f32, f32)>,
    /// Normal map.
    pub normal_map: Option<NormalMapData>,
    /// Splatting.
    pub splat: Option<SplatData>,
    /// Parallax occlusion mapping of the height map; `None` = off.
    pub parallax: Option<crate::techniques::parallax::ParallaxSettings>,
}

/// A material ready for upload.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialData {
    /// Name in the scene.
    pub name: String,
    /// Linear RGBA multiplied with the texture.
    pub base_color: Vec4,
    /// Index into [`SceneData::textures`]; `None` = white.
    pub texture: Option<usize>,
    /// Specular reflectance.
    pub specular: Vec3,
    /// Specular exponent.
    pub shininess: f32,
    /// No lighting.
    pub unlit: bool,
    /// UV tiling.
    pub uv_scale: Vec2,
    /// Environment reflection.
    pub environment: EnvMapping,
    /// Mix factor `k` of the reflection: `c = mix(lit, environment, k)`.
    pub reflectivity: f32,
    /// Index into [`SceneData::textures`] of the sphere map / matcap image.
    pub env_image: Option<usize>,
    /// Bump, normal, displacement and splatting.
    pub detail: SurfaceDetail,
}

impl Default for MaterialData {
    fn default() -> Self {
        MaterialData {
            name: "default".into(),
            base_color: Vec4::ONE,
            texture: None,
            specular: Vec3::splat(0.3),
            shininess: 32.0,
            unlit: false,
            uv_scale: Vec2::ONE,
            environment: EnvMapping::None,
            reflectivity: 0.0,
            env_image: None,
            detail: SurfaceDetail::default(),
        }
    }
}

/// An object: a mesh, a material and a placement.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectData {
    /// Name (given or generated).
    pub name: String,
    /// Index into [`SceneData::meshes`].
    pub mesh: usize,
    /// Index into [`SceneData::materials`].
    pub material: usize,
    /// Translation.
    pub position: Vec3,
    /// Rotation.
    pub rotation: Quat,
    /// Scale.
    pub scale: Vec3,
    /// Spin in degrees per second about X, Y, Z.
    pub spin: Vec3,
    /// Orbit about the world Y axis through the origin, degrees per second.
    pub orbit: f32,
    /// A dynamic cube map rendered from this object's centre (techniques.md §2c).
    pub probe: Option<ProbeSettings>,
    /// This object is a planar mirror (techniques.md §2d).
    pub mirror: Option<MirrorSettings>,
    /// Drawn directly (models of impostors are not: only their captures show).
    pub visible: bool,
}

impl ObjectData {
    /// Model matrix at time `t` seconds.
    pub fn model_matrix(&self, t: f32) -> Mat4 {
        let s = self.spin.to_array().map(|rate| turned_degrees(rate, t));
        let s = Vec3::from(s);
        let spin = Quat::from_euler(
            EulerRot::XYZ,
            s.x.to_radians(),
            s.y.to_radians(),
            s.z.to_radians(),
        );
        let orbit = Mat4::from_rotation_y(turned_degrees(self.orbit, t).to_radians());
        orbit
            * Mat4::from_scale_rotation_translation(self.scale, self.rotation * spin, self.position)
    }
}

/// A scene with every asset loaded: what the renderer uploads.
#[derive(Debug, Clone)]
pub struct SceneData {
    /// Title.
    pub title: String,
    /// One-line explanation.
    pub description: String,
    /// The formula shown with it.
    pub formula: String,
    /// Clear colour (linear).
    pub background: Vec3,
    /// Ambient light (linear).
    pub ambient: Vec3,
    /// The camera at t = 0.
    pub camera: Camera,
    /// Camera orbit speed, degrees per second.
    pub camera_orbit_speed: f32,
    /// Lights at t = 0.
    pub lights: Vec<Light>,
    /// Orbit speed of each light about the world Y axis, degrees per second (missing
    /// entries are 0).
    pub light_orbits: Vec<f32>,
    /// Environment cube map and skybox.
    pub environment: Option<EnvironmentData>,
    /// Textures.
    pub textures: Vec<TextureData>,
    /// Materials; index 0 is always the default white material.
    pub materials: Vec<MaterialData>,
    /// Meshes.
    pub meshes: Vec<Mesh>,
    /// Objects.
    pub objects: Vec<ObjectData>,
    /// Instanced billboard groups (techniques.md §7).
    pub billboards: Vec<BillboardGroup>,
    /// Sprites over the frame (techniques.md §7).
    pub sprites: Vec<Sprite>,
    /// A lens flare (techniques.md §9).
    pub lens_flare: Option<LensFlare>,
    /// Impostor groups (techniques.md §8).
    pub impostors: Vec<ImpostorGroup>,
    /// Particle systems (techniques.md §10).
    pub particles: Vec<ParticleSystem>,
    /// The time the gallery and `mappa render` show by default, seconds.
    pub preview_time: f32,
}

impl SceneData {
    /// Checks that the scene can be shown at time `t` (seconds): `t` finite and >= 0, and
    /// every particle system's simulation from the start to `t` within
    /// [`crate::techniques::particles::MAX_SIMULATION_STEPS`].
    pub fn check_time(&self, t: f32) -> std::result::Result<(), String> {
        crate::techniques::particles::check_seconds(t)?;
        self.particles.iter().try_for_each(|p| p.check_steps(0, t))
    }

    /// Whether frames at different times differ with the camera, the lights and every
    /// object's transform kept: true when the scene has a particle system (simulated
    /// over time). Captures that are reused while the view stays (mirrors) re-render
    /// whenever this holds and the time changed.
    pub fn changes_with_time(&self) -> bool {
        self.particles.iter().any(|p| p.visible)
    }

    /// The memory the scene will take once prepared (CPU copies and GPU resources, roughly:
    /// every texture with its mip chain, meshes, billboard and impostor instances, impostor
    /// captures, probe cubes, particle slots with their sort and quad buffers), by kind.
    pub fn memory_estimate(&self) -> Vec<(&'static str, u64)> {
        let mip = |bytes: u64| bytes + bytes / 3;
        let textures: u64 = self
            .textures
            .iter()
            .map(|t| budget::texture_bytes(t.image.byte_len()))
            .sum();
        let environment = self.environment.as_ref().map_or(0, |e| {
            e.cube
                .faces
                .iter()
                .map(|f| budget::texture_bytes(f.byte_len()))
                .sum::<u64>()
        });
        let meshes: u64 = self
            .meshes
            .iter()
            .map(|m| budget::mesh_bytes(m.vertices.len() as u64, m.indices.len() as u64))
            .sum();
        let billboards: u64 = self
            .billboards
            .iter()
            .map(|b| b.centres.len() as u64 * BYTES_PER_INSTANCE)
            .sum();
        let impostors: u64 = self
            .impostors
            .iter()
            .map(|g| {
                let cells = g.settings.atlas.map_or(1, |a| u64::from(a.cells));
                let side = cells * u64::from(g.settings.resolution);
                g.centres.len() as u64 * BYTES_PER_INSTANCE + mip(side * side * 8)
            })
            .sum();
        let probes: u64 = self
            .objects
            .iter()
            .filter_map(|o| o.probe.as_ref())
            .map(|p| mip(u64::from(p.size).pow(2) * 6 * 8))
            .sum();
        let particles: u64 = self
            .particles
            .iter()
            .map(|p| u64::from(p.capacity) * BYTES_PER_PARTICLE)
            .sum();
        vec![
            ("textures", textures + environment),
            ("meshes", meshes),
            ("billboards", billboards),
            ("impostors", impostors),
            ("probes", probes),
            ("particles", particles),
        ]
    }

    /// Refuses a scene whose [`SceneData::memory_estimate`] passes [`MAX_SCENE_BYTES`]
    /// (each item can be in range while all of them together are more than a machine has).
    pub fn check_memory(&self) -> std::result::Result<(), String> {
        let parts = self.memory_estimate();
        let total: u64 = parts.iter().map(|(_, b)| b).sum();
        if total <= MAX_SCENE_BYTES {
            return Ok(());
        }
        let mib = |b: u64| b.div_ceil(1 << 20);
        let detail: Vec<String> = parts
            .iter()
            .filter(|(_, b)| *b > 0)
            .map(|(what, b)| format!("{what} {} MiB", mib(*b)))
            .collect();
        Err(format!(
            "the scene needs about {} MiB of memory ({}); mappa's limit is {} MiB",
            mib(total),
            detail.join(", "),
            mib(MAX_SCENE_BYTES)
        ))
    }

    /// The camera at time `t` seconds.
    pub fn camera_at(&self, t: f32) -> Camera {
        self.camera
            .orbited(turned_degrees(self.camera_orbit_speed, t))
    }

    /// The lights at time `t` seconds (orbiting ones turned about the world Y axis).
    pub fn lights_at(&self, t: f32) -> Vec<Light> {
        self.lights
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let speed = self.light_orbits.get(i).copied().unwrap_or(0.0);
                let r = Quat::from_rotation_y(turned_degrees(speed, t).to_radians());
                match *l {
                    Light::Directional {
                        direction,
                        color,
                        intensity,
                    } => Light::Directional {
                        direction: r * direction,
                        color,
                        intensity,
                    },
                    Light::Point {
                        position,
                        color,
                        intensity,
                        attenuation,
                    } => Light::Point {
                        position: r * position,
                        color,
                        intensity,
                        attenuation,
                    },
                }
            })
            .collect()
    }

    /// Adds `mesh` with its own `material` as a new object at the origin (identity
    /// transform, no spin) and returns it for placing.
    pub fn push_object(
        &mut self,
        name: &str,
        mesh: Mesh,
        material: MaterialData,
    ) -> &mut ObjectData {
        self.meshes.push(mesh);
        self.materials.push(material);
        self.objects.push(ObjectData {
            name: name.to_string(),
            mesh: self.meshes.len() - 1,
            material: self.materials.len() - 1,
            position: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            scale: Vec3::ONE,
            spin: Vec3::ZERO,
            orbit: 0.0,
            probe: None,
            mirror: None,
            visible: true,
        });
        let last = self.objects.len() - 1;
        &mut self.objects[last]
    }

    /// An empty scene with the default camera (for programmatic use).
    pub fn empty(title: &str) -> Self {
        SceneData {
            title: title.into(),
            description: String::new(),
            formula: String::new(),
            background: Vec3::ZERO,
            ambient: Vec3::ZERO,
            camera: Camera::default(),
            camera_orbit_speed: 0.0,
            lights: Vec::new(),
            light_orbits: Vec::new(),
            environment: None,
            textures: Vec::new(),
            materials: vec![MaterialData::default()],
            meshes: Vec::new(),
            objects: Vec::new(),
            billboards: Vec::new(),
            sprites: Vec::new(),
            lens_flare: None,
            impostors: Vec::new(),
            particles: Vec::new(),
            preview_time: 0.0,
        }
    }
}

/// The most memory a scene may need ([`SceneData::memory_estimate`]).
pub const MAX_SCENE_BYTES: u64 = 2 << 30;
/// Estimated bytes per billboard or impostor instance (CPU position, GPU storage, sort keys
/// and indices).
const BYTES_PER_INSTANCE: u64 = 128;
/// Estimated bytes per particle slot (state, precomputed quad, sort keys, grid).
const BYTES_PER_PARTICLE: u64 = 192;

/// Largest `camera.far / camera.near` accepted.
pub const MAX_DEPTH_RATIO: f32 = 1.0e6;

/// Turns a byte span into a located [`Error::Scene`].
struct Locator<'a> {
    file: &'a Path,
    text: &'a str,
}

impl Locator<'_> {
    fn error(&self, span: Range<usize>, message: impl Into<String>) -> Error {
        let offset = span.start.min(self.text.len());
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        Error::Scene {
            file: self.file.to_path_buf(),
            line,
            column,
            message: message.into(),
        }
    }
}

/// Reads, validates and loads a scene file. Asset paths resolve in its folder; with
/// `allow_outside_assets` they may leave it.
pub fn load_scene_file(path: &Path, allow_outside_assets: bool) -> Result<SceneData> {
    let bytes = crate::assets::read_regular_file(path)?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        let valid = &bytes[..e.valid_up_to()];
        let text = std::str::from_utf8(valid).unwrap_or_default();
        Locator { file: path, text }.error(
            text.len()..text.len(),
            format!(
                "the file is not UTF-8 text (invalid byte at offset {}); expected a TOML \
                 scene in UTF-8",
                e.valid_up_to()
            ),
        )
    })?;
    let folder = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    let root = AssetRoot::Dir {
        root: folder,
        allow_outside: allow_outside_assets,
    };
    load_scene_str(text, path, &root)
}

/// Parses and loads scene text. `file` names it in errors; `root` resolves its assets.
/// Every number is held to its range ([`ranges::FIELD_RANGES`]) before anything is built.
pub fn load_scene_str(text: &str, file: &Path, root: &AssetRoot) -> Result<SceneData> {
    let loc = Locator { file, text };
    // Numbers first: a value out of its range is named with the range (`seed =
    // 4294967296`: 0..=4294967295) before serde's type errors, which know only the type.
    let doc = toml::de::DeTable::parse(text)
        .map_err(|e| loc.error(e.span().unwrap_or(0..0), e.message().trim().to_string()))?;
    ranges::check_numbers(&doc).map_err(|e| loc.error(e.span, e.message))?;
    let parsed: SceneFile = toml::from_str(text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        let message = plain_types(e.message().trim());
        let span = narrow_to_field(text, span, &message);
        match field_at(text, span.start) {
            Some(field) => loc.error(span, format!("{field}: {message}")),
            None => loc.error(span, message),
        }
    })?;
    build(parsed, &loc, root)
}

/// Names Rust types in serde's messages the way a scene author knows them.
fn plain_types(message: &str) -> String {
    message
        .replace("expected f32", "expected a number")
        .replace("expected u32", "expected a whole number in 0..=4294967295")
        .replace("expected u16", "expected a whole number in 0..=65535")
        .replace("expected a boolean", "expected true or false")
        .replace("expected a sequence", "expected an array")
}

/// The dotted name of the field whose key or value starts at byte `offset`
/// (`camera.fov_y`, `objects[2].mesh.rings`), found from the table headers above it and the
/// keys on its line; an offset on a header line names that header's table.
fn field_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let mut table: Option<String> = None;
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    // The index of the last table of each array of tables, by its name.
    let mut last_index: std::collections::HashMap<String, usize> = Default::default();
    let mut line_start = 0;
    for line in text.split_inclusive('\n') {
        let start = line_start;
        line_start += line.len();
        let holds_offset = offset < line_start || line_start == text.len();
        let t = line.trim();
        if let Some(name) = t
            .strip_prefix("[[")
            .and_then(|r| r.split_once("]]"))
            .map(|(n, _)| n.trim())
        {
            // `[[particles.emitters]]` belongs to the last `[[particles]]`: named
            // `particles[2].emitters[0]`, counted afresh under each parent.
            let name = within_parent(name, &last_index);
            let n = counts.entry(name.clone()).or_insert(0);
            table = Some(format!("{name}[{n}]"));
            last_index.insert(name, *n);
            *n += 1;
        } else if let Some(name) = t
            .strip_prefix('[')
            .and_then(|r| r.split_once(']'))
            .map(|(n, _)| n.trim())
        {
            table = Some(within_parent(name, &last_index));
        } else if holds_offset {
            // The line holding `offset`: the keys open before it (`key = `, inline tables
            // on the way) and, when the offset is at a key itself, that key.
            let upto = &text[start..offset];
            let rest = &text[offset..start + line.len()];
            let at_key = rest.split_once('=').map(|(k, _)| k.trim()).filter(|k| {
                !k.is_empty()
                    && k.chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            });
            let key = match (open_keys(upto), at_key) {
                (Some(open), Some(k)) => Some(format!("{open}.{k}")),
                (None, Some(k)) => Some(k.to_string()),
                (open, None) => open,
            };
            return match (table, key) {
                (Some(t), Some(k)) => Some(format!("{t}.{k}")),
                (t, k) => t.or(k),
            };
        }
        if holds_offset {
            return table;
        }
    }
    table
}

/// The `key = value` pairs of one line starting at byte `at` of the text, as spans of the
/// key and of the value (trimmed): the line's own pair and, when its value is an inline
/// table `{ a = 1, b = [2, 3] }`, each pair inside it (commas inside brackets kept).
fn key_values(line: &str, at: usize) -> Vec<(Range<usize>, Range<usize>)> {
    let trimmed = |from: usize, to: usize| {
        let piece = &line[from..to];
        let lead = piece.len() - piece.trim_start().len();
        at + from + lead..at + from + lead + piece.trim().len()
    };
    let Some(eq) = line.find('=') else {
        return Vec::new();
    };
    let mut pairs = vec![(trimmed(0, eq), trimmed(eq + 1, line.len()))];
    let value = &line[eq + 1..];
    if let (Some(open), Some(close)) = (value.find('{'), value.rfind('}')) {
        let (inner_from, inner_to) = (eq + 1 + open + 1, eq + 1 + close);
        let mut depth = 0i32;
        let mut piece_from = inner_from;
        for (k, c) in line[inner_from..inner_to].char_indices() {
            let k = inner_from + k;
            match c {
                '[' | '{' => depth += 1,
                ']' | '}' => depth -= 1,
                ',' if depth == 0 => {
                    if let Some(e) = line[piece_from..k].find('=') {
                        pairs.push((
                            trimmed(piece_from, piece_from + e),
                            trimmed(piece_from + e + 1, k),
                        ));
                    }
                    piece_from = k + 1;
                }
                _ => {}
            }
        }
        if let Some(e) = line[piece_from..inner_to].find('=') {
            pairs.push((
                trimmed(piece_from, piece_from + e),
                trimmed(piece_from + e + 1, inner_to),
            ));
        }
    }
    pairs
}

/// The line [`narrow_to_field`] looks for.
enum Wanted {
    /// `key = ...`.
    Key(String),
    /// `... = value`, the value as written.
    Value(String),
    /// `... = [a, b, ...]` of this many elements.
    ArrayOf(usize),
}

impl Wanted {
    fn matches(&self, key: &str, value: &str) -> bool {
        match self {
            Wanted::Key(k) => key == k,
            Wanted::Value(v) => value == v || value.trim_matches('\'') == v.trim_matches('"'),
            Wanted::ArrayOf(n) => value
                .strip_prefix('[')
                .and_then(|v| v.strip_suffix(']'))
                .is_some_and(|items| {
                    items.split(',').filter(|i| !i.trim().is_empty()).count() == *n
                }),
        }
    }
}

/// A header's dotted `name` with each prefix that is an array of tables given the index of
/// its last table: `particles.emitters` after two `[[particles]]` is `particles[1].emitters`.
fn within_parent(name: &str, last_index: &std::collections::HashMap<String, usize>) -> String {
    let mut resolved = String::new();
    let parts: Vec<&str> = name.split('.').map(str::trim).collect();
    for (k, part) in parts.iter().enumerate() {
        if k > 0 {
            resolved.push('.');
        }
        resolved.push_str(part);
        if k + 1 < parts.len()
            && let Some(i) = last_index.get(&resolved)
        {
            resolved = format!("{resolved}[{i}]");
        }
    }
    resolved
}

/// The dotted key whose value is open at the end of `line_start` (a line cut at an offset):
/// `a = 1` gives `a`; `mesh = { kind = "x", rings = ` gives `mesh.rings` (inline tables are
/// followed to any depth; commas inside arrays and strings do not end a pair).
fn open_keys(line_start: &str) -> Option<String> {
    let mut keys: Vec<String> = Vec::new();
    let mut pending = String::new();
    let (mut brackets, mut in_string) = (0u32, false);
    for c in line_start.chars() {
        match c {
            '"' => in_string = !in_string,
            _ if in_string => {}
            '[' => brackets += 1,
            ']' => brackets = brackets.saturating_sub(1),
            _ if brackets > 0 => {}
            '=' => keys.push(std::mem::take(&mut pending).trim().to_string()),
            ',' | '}' => {
                keys.pop();
                pending.clear();
            }
            '{' => pending.clear(),
            c => pending.push(c),
        }
    }
    (!keys.is_empty() && keys.iter().all(|k| !k.is_empty())).then(|| keys.join("."))
}

/// Serde reports an error inside an internally tagged table (`[[lights]]`, meshes,
/// sources, emitters: their `kind` picks the variant) at the whole table, having buffered
/// it without positions (the span is the table's header, or the inline table). This finds
/// the offending line between the span's start and the next table header from the
/// message: the key of an unknown field (its key's span is returned), the one `key = value`
/// whose value is the one the message quotes, or the one array of the length it names (the
/// value's span); `span` itself when no single line matches.
fn narrow_to_field(text: &str, span: Range<usize>, message: &str) -> Range<usize> {
    // Only a span that is a whole table (its header, or an inline table) is narrowed: serde
    // places errors in plain tables itself.
    let whole_table = text
        .get(span.clone())
        .is_some_and(|t| t.starts_with('[') || t.starts_with('{'));
    if !whole_table {
        return span;
    }
    // The table's lines: from the line of the reported span to the next table header.
    let start = text[..span.start.min(text.len())]
        .rfind('\n')
        .map_or(0, |k| k + 1);
    let body_end = text[span.end.min(text.len())..]
        .find("\n[")
        .map_or(text.len(), |k| span.end + k);
    let Some(inside) = text.get(start..body_end) else {
        return span;
    };
    let quoted = |m: &str| {
        let (_, rest) = m.split_once('`')?;
        rest.split_once('`').map(|(q, _)| q.to_string())
    };
    let wanted = if let Some(rest) = message.strip_prefix("unknown field ") {
        match quoted(rest) {
            Some(key) => Wanted::Key(key),
            None => return span,
        }
    } else if let Some(rest) = message.strip_prefix("invalid type: ") {
        // `string "x"`, ``integer `5` ``, ``floating point `1.5` ``, ``boolean `true` ``.
        match rest.strip_prefix("string ") {
            Some(s) => Wanted::Value(s.split(", expected").next().unwrap_or("").to_string()),
            None => match quoted(rest) {
                Some(v) => Wanted::Value(v),
                None => return span,
            },
        }
    } else if let Some(rest) = message.strip_prefix("invalid length ") {
        // `invalid length 4, expected an array of 3 numbers`: the array of 4 elements.
        match rest.split(',').next().and_then(|n| n.parse().ok()) {
            Some(n) => Wanted::ArrayOf(n),
            None => return span,
        }
    } else {
        return span;
    };
    let mut found = None;
    let mut at = start;
    for whole_line in inside.split_inclusive('\n') {
        let line = whole_line.split('#').next().unwrap_or("");
        for (key, value) in key_values(line, at) {
            if wanted.matches(&text[key.clone()], &text[value.clone()]) {
                if found.is_some() {
                    return span;
                }
                // An unknown field is shown at its key, a wrong value at the value.
                found = Some(if matches!(wanted, Wanted::Key(_)) {
                    key
                } else {
                    value
                });
            }
        }
        at += whole_line.len();
    }
    found.unwrap_or(span)
}

fn check_finite(loc: &Locator, span: Range<usize>, what: &str, values: &[f32]) -> Result<()> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(loc.error(span, format!("{what}: expected finite numbers")))
    }
}

fn build(file: SceneFile, loc: &Locator, root: &AssetRoot) -> Result<SceneData> {
    let mut loads = Loads {
        root,
        budget: Budget::new(MAX_SCENE_BYTES),
        images: ImageCache::default(),
        triangles: 0,
    };
    let SceneFile {
        scene,
        camera,
        lights,
        environment,
        textures,
        materials,
        objects,
        billboards,
        sprites,
        lens_flare,
        impostors,
        particles,
    } = file;
    // Instance counts are each in range; their total is held to the memory limit before
    // any position is generated (the full estimate follows once everything is built).
    let count = |positions: usize, scatter: Option<u32>, grid: Option<u32>| {
        positions as u64 + u64::from(scatter.unwrap_or(0)) + u64::from(grid.unwrap_or(0))
    };
    let instances: u64 = billboards
        .iter()
        .map(|b| b.get_ref())
        .map(|b| {
            count(
                b.positions.len(),
                b.scatter.as_ref().map(|s| s.count),
                b.grid.as_ref().map(|g| g.count),
            )
        })
        .chain(impostors.iter().map(|g| g.get_ref()).map(|g| {
            count(
                g.positions.len(),
                g.scatter.as_ref().map(|s| s.count),
                g.grid.as_ref().map(|g| g.count),
            )
        }))
        .sum();
    if instances * BYTES_PER_INSTANCE > MAX_SCENE_BYTES {
        return Err(loc.error(
            0..0,
            format!(
                "billboards and impostors: {instances} instances in all need about {} MiB; \
                 mappa's limit for a scene is {} MiB",
                (instances * BYTES_PER_INSTANCE) >> 20,
                MAX_SCENE_BYTES >> 20
            ),
        ));
    }
    let environment = environment
        .map(|e| build_environment(&e, loc, &mut loads))
        .transpose()?;
    let camera_data = build_camera(&camera, loc)?;
    if lights.len() > MAX_LIGHTS {
        return Err(loc.error(
            lights[MAX_LIGHTS].span(),
            format!(
                "lights: at most {MAX_LIGHTS} are supported, found {}",
                lights.len()
            ),
        ));
    }
    let light_orbits = lights
        .iter()
        .map(|l| match *l.get_ref() {
            LightDesc::Directional { orbit, .. } | LightDesc::Point { orbit, .. } => orbit,
        })
        .collect::<Vec<_>>();
    let lights = lights
        .iter()
        .enumerate()
        .map(|(i, l)| build_light(l, i, loc))
        .collect::<Result<Vec<_>>>()?;
    let light_count = lights.len();

    // Textures derived from other textures (normal maps baked from heights, splat control
    // maps) are built after the plain ones they read.
    let derived_from: BTreeMap<&str, &str> = textures
        .iter()
        .filter_map(
            |(name, t)| match t.get_ref().procedural.as_ref()?.get_ref() {
                ProceduralDesc::NormalFromHeight { height, .. }
                | ProceduralDesc::SphereObjectNormals { height, .. }
                | ProceduralDesc::SplatControl { height, .. } => {
                    Some((name.as_str(), height.as_str()))
                }
                _ => None,
            },
        )
        .collect();
    let mut texture_names = Vec::new();
    let mut texture_data: Vec<TextureData> = Vec::new();
    for pass in [false, true] {
        for (name, t) in textures
            .iter()
            .filter(|(name, _)| derived_from.contains_key(name.as_str()) == pass)
        {
            let sources = TextureSources {
                environment: environment.as_ref(),
                names: &texture_names,
                built: &texture_data,
                derived_from: &derived_from,
            };
            let built = build_texture(name, t, loc, &mut loads, &sources)?;
            texture_data.push(built);
            texture_names.push(name.clone());
        }
    }

    let mut material_names = vec![String::new()];
    let mut material_data = vec![MaterialData::default()];
    for (name, m) in &materials {
        material_data.push(build_material(name, m, &texture_names, &texture_data, loc)?);
        material_names.push(name.clone());
    }

    let mut meshes = Vec::new();
    let mut object_data = Vec::new();
    for (i, o) in objects.iter().enumerate() {
        let name = o
            .get_ref()
            .name
            .clone()
            .unwrap_or_else(|| format!("object{i}"));
        let (mesh, gltf_material) = build_mesh(o, i, loc, &mut loads)?;
        let material = match (&o.get_ref().material, gltf_material) {
            (Some(m), _) => material_names
                .iter()
                .position(|n| n == m.get_ref())
                .filter(|&k| k > 0)
                .ok_or_else(|| {
                    loc.error(
                        m.span(),
                        format!(
                            "objects[{i}].material: no material named {:?}; defined: {}",
                            m.get_ref(),
                            list(&material_names[1..])
                        ),
                    )
                })?,
            (None, Some((color, image))) => {
                let texture = image.map(|image| {
                    texture_data.push(TextureData {
                        name: format!("{name} base colour"),
                        image,
                        sampler: SamplerOptions::default(),
                    });
                    texture_data.len() - 1
                });
                material_data.push(MaterialData {
                    name: format!("{name} (glTF)"),
                    base_color: Vec4::from(color),
                    texture,
                    ..MaterialData::default()
                });
                material_data.len() - 1
            }
            (None, None) => 0,
        };
        meshes.push(mesh);
        let d = o.get_ref();
        check_finite(
            loc,
            o.span(),
            &format!("objects[{i}] transform"),
            &[
                d.position.as_slice(),
                &d.rotation,
                &d.scale,
                &d.spin,
                &[d.orbit],
            ]
            .concat(),
        )?;
        let r = d.rotation.map(f32::to_radians);
        let probe = match &d.probe {
            Some(p) => Some(build_probe(p, i, loc, &material_data[material])?),
            None => None,
        };
        let mirror = match &d.mirror {
            Some(m) => Some(build_mirror(m, i, loc)?),
            None => None,
        };
        if let (Some(_), Some(m)) = (&probe, &d.mirror) {
            return Err(loc.error(
                m.span(),
                format!("objects[{i}]: an object cannot be both a probe and a mirror"),
            ));
        }
        object_data.push(ObjectData {
            name,
            mesh: meshes.len() - 1,
            material,
            position: Vec3::from(d.position),
            rotation: Quat::from_euler(EulerRot::XYZ, r[0], r[1], r[2]),
            scale: Vec3::from(d.scale),
            spin: Vec3::from(d.spin),
            orbit: d.orbit,
            probe,
            mirror,
            visible: true,
        });
    }

    let impostors = impostors
        .iter()
        .enumerate()
        .map(|(i, g)| build_impostors(g, i, &mut object_data, loc))
        .collect::<Result<Vec<_>>>()?;
    let mut particle_systems = Vec::new();
    for (i, p) in particles.iter().enumerate() {
        let built = particles::build_particles(p, i, &texture_names, &mut texture_data, loc)?;
        particle_systems.extend(built);
    }
    if !(scene.preview_time.is_finite() && scene.preview_time >= 0.0) {
        return Err(loc.error(
            0..0,
            format!(
                "scene.preview_time: expected seconds >= 0, got {}",
                scene.preview_time
            ),
        ));
    }
    let data = SceneData {
        title: scene.title.unwrap_or_else(|| {
            loc.file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        }),
        description: scene.description,
        formula: scene.formula,
        background: Vec3::from(scene.background),
        ambient: Vec3::from(scene.ambient),
        camera: camera_data,
        camera_orbit_speed: camera.orbit_speed,
        lights,
        light_orbits,
        environment,
        textures: texture_data,
        materials: material_data,
        meshes,
        objects: object_data,
        billboards: billboards
            .iter()
            .enumerate()
            .map(|(i, b)| build_billboards(b, i, &texture_names, loc))
            .collect::<Result<Vec<_>>>()?,
        sprites: sprites
            .iter()
            .enumerate()
            .map(|(i, sp)| build_sprite(sp, i, &texture_names, loc))
            .collect::<Result<Vec<_>>>()?,
        lens_flare: lens_flare
            .map(|f| build_lens_flare(&f, light_count, loc))
            .transpose()?,
        impostors,
        particles: particle_systems,
        preview_time: scene.preview_time,
    };
    data.check_time(data.preview_time)
        .map_err(|m| loc.error(0..0, format!("scene.preview_time: {m}")))?;
    data.check_memory().map_err(|m| loc.error(0..0, m))?;
    Ok(data)
}

fn build_impostors(
    g: &Spanned<desc::ImpostorDesc>,
    i: usize,
    objects: &mut [ObjectData],
    loc: &Locator,
) -> Result<ImpostorGroup> {
    let d = g.get_ref();
    let err = |m: String| loc.error(g.span(), format!("impostors[{i}]: {m}"));
    let object = objects
        .iter()
        .position(|o| o.name == d.object)
        .ok_or_else(|| {
            let names: Vec<String> = objects.iter().map(|o| o.name.clone()).collect();
            err(format!(
                "object: no object named {:?}; defined: {}",
                d.object,
                list(&names)
            ))
        })?;
    if objects[object].probe.is_some() || objects[object].mirror.is_some() {
        return Err(err(
            "object: a probe or mirror cannot be an impostor model".into()
        ));
    }
    // `atlas` is 0 or 2..=MAX_ATLAS_CELLS (`ranges`); what remains is the product's limit.
    let atlas = match d.atlas {
        0 => None,
        cells if cells * d.resolution <= MAX_ATLAS_SIDE => Some(ImpostorAtlas {
            cells,
            layout: d.atlas_layout,
        }),
        cells => {
            return Err(err(format!(
                "atlas: {cells} cells of {res}² texels make a {side}-texel atlas, over the \
                 {MAX_ATLAS_SIDE} allowed; lower resolution to {} or fewer",
                MAX_ATLAS_SIDE / cells,
                res = d.resolution,
                side = cells * d.resolution,
            )));
        }
    };
    let place = Placement {
        positions: &d.positions,
        scatter: d.scatter.as_ref(),
        grid: d.grid.as_ref(),
    };
    let centres = placements(&place, &format!("impostors[{i}]"), g.span(), loc)?;
    objects[object].visible = false;
    Ok(ImpostorGroup {
        object,
        centres,
        settings: ImpostorSettings {
            max_angle_deg: d.max_angle,
            max_distance_ratio: d.max_distance_ratio,
            resolution: d.resolution,
            atlas,
        },
        near_distance: d.near_distance,
    })
}

fn build_lens_flare(
    f: &Spanned<desc::LensFlareDesc>,
    lights: usize,
    loc: &Locator,
) -> Result<LensFlare> {
    let d = f.get_ref();
    if d.light >= lights {
        return Err(loc.error(
            f.span(),
            format!(
                "lens_flare.light: the flare needs a light; index {} but the scene has {lights} light(s)",
                d.light
            ),
        ));
    }
    let elements = match &d.elements {
        Some(list) => {
            let mut out = Vec::new();
            for (k, e) in list.iter().enumerate() {
                check_finite(
                    loc,
                    f.span(),
                    &format!("lens_flare.elements[{k}]"),
                    &[[e.t, e.size].as_slice(), &e.color].concat(),
                )?;
                out.push(FlareElement {
                    t: e.t,
                    size: e.size,
                    shape: e.shape,
                    color: Vec3::from(e.color),
                });
            }
            if out.is_empty() {
                return Err(loc.error(
                    f.span(),
                    "lens_flare.elements: expected at least one element",
                ));
            }
            out
        }
        None => default_elements(),
    };
    Ok(LensFlare {
        light: d.light,
        intensity: d.intensity,
        elements,
    })
}

/// Most billboard instances in one group.
pub const MAX_BILLBOARDS: u32 = 4_000_000;

fn texture_index(
    t: &Spanned<String>,
    field: &str,
    names: &[String],
    loc: &Locator,
) -> Result<usize> {
    names.iter().position(|n| n == t.get_ref()).ok_or_else(|| {
        loc.error(
            t.span(),
            format!(
                "{field}: no texture named {:?}; defined: {}",
                t.get_ref(),
                list(names)
            ),
        )
    })
}

fn build_billboards(
    b: &Spanned<desc::BillboardDesc>,
    i: usize,
    names: &[String],
    loc: &Locator,
) -> Result<BillboardGroup> {
    let d = b.get_ref();
    let err = |m: String| loc.error(b.span(), format!("billboards[{i}]: {m}"));
    let texture = texture_index(&d.texture, &format!("billboards[{i}].texture"), names, loc)?;
    check_finite(
        loc,
        b.span(),
        &format!("billboards[{i}]"),
        &[d.axis.as_slice(), &d.anchor, &d.tint, &[d.cutoff]].concat(),
    )?;
    if Vec3::from(d.axis).length() < 1e-6 {
        return Err(err("axis: expected a non-zero vector".into()));
    }
    let place = Placement {
        positions: &d.positions,
        scatter: d.scatter.as_ref(),
        grid: d.grid.as_ref(),
    };
    let centres = placements(&place, &format!("billboards[{i}]"), b.span(), loc)?;
    Ok(BillboardGroup {
        texture,
        mode: d.mode,
        axis: Vec3::from(d.axis).normalize(),
        size: Vec2::from(*d.size.get_ref()),
        anchor: Vec2::from(d.anchor),
        cutoff: if d.alpha == desc::AlphaDesc::Test {
            d.cutoff.clamp(0.0, 1.0)
        } else {
            0.0
        },
        blend: d.alpha == desc::AlphaDesc::Blend,
        quads: if d.mode == BillboardMode::CrossedAxial {
            d.quads
        } else {
            1
        },
        tint: Vec4::from(d.tint),
        centres,
    })
}

/// The `positions`, `scatter` and `grid` fields of an instanced group.
struct Placement<'a> {
    positions: &'a [[f32; 3]],
    scatter: Option<&'a desc::ScatterDesc>,
    grid: Option<&'a desc::GridDesc>,
}

/// Instance positions from `positions`, `scatter` and `grid` together.
fn placements(p: &Placement, field: &str, span: Range<usize>, loc: &Locator) -> Result<Vec<Vec3>> {
    // Counts and corners are held to their ranges (`ranges::FIELD_RANGES`) at parse time.
    let mut centres: Vec<Vec3> = p.positions.iter().map(|q| Vec3::from(*q)).collect();
    if let Some(sc) = p.scatter {
        let (lo, hi) = (Vec3::from(sc.min), Vec3::from(sc.max));
        centres.extend((0..sc.count).map(|k| {
            let r = |axis: u32| procedural::hash2(k as i32, axis as i32, sc.seed);
            lo + (hi - lo) * Vec3::new(r(0), r(1), r(2))
        }));
    }
    if let Some(g) = p.grid {
        let (lo, hi) = (Vec3::from(g.min), Vec3::from(g.max));
        let side = (g.count as f64).sqrt().ceil() as u32;
        centres.extend((0..g.count).map(|k| {
            let (col, row) = (k % side, k / side);
            let t = |c: u32| (c as f32 + 0.5) / side as f32;
            Vec3::new(
                lo.x + (hi.x - lo.x) * t(col),
                lo.y + (hi.y - lo.y) * t(row),
                lo.z + (hi.z - lo.z) * t(row),
            )
        }));
    }
    if centres.is_empty() {
        return Err(loc.error(
            span,
            format!("{field}: expected `positions`, `scatter` or `grid`"),
        ));
    }
    check_finite(
        loc,
        span,
        &format!("{field}.positions"),
        &centres
            .iter()
            .flat_map(|c| c.to_array())
            .collect::<Vec<_>>(),
    )?;
    Ok(centres)
}

fn build_sprite(
    s: &Spanned<desc::SpriteDesc>,
    i: usize,
    names: &[String],
    loc: &Locator,
) -> Result<Sprite> {
    let d = s.get_ref();
    let texture = texture_index(&d.texture, &format!("sprites[{i}].texture"), names, loc)?;
    check_finite(
        loc,
        s.span(),
        &format!("sprites[{i}].position"),
        &d.position,
    )?;
    Ok(Sprite {
        texture,
        position: Vec2::from(d.position),
        scale: d.scale,
    })
}

fn build_probe(
    p: &Spanned<desc::ProbeDesc>,
    i: usize,
    loc: &Locator,
    material: &MaterialData,
) -> Result<ProbeSettings> {
    let d = p.get_ref();
    let err = |m: String| loc.error(p.span(), format!("objects[{i}].probe: {m}"));
    if material.environment != EnvMapping::Cube {
        return Err(err(format!(
            "the object's material ({}) must have environment = \"cube\" to show its probe",
            material.name
        )));
    }
    Ok(ProbeSettings {
        refresh: d.refresh,
        every: d.every,
        size: d.size,
    })
}

fn build_mirror(m: &Spanned<desc::MirrorDesc>, i: usize, loc: &Locator) -> Result<MirrorSettings> {
    let d = m.get_ref();
    let err = |msg: &str| loc.error(m.span(), format!("objects[{i}].mirror: {msg}"));
    check_finite(
        loc,
        m.span(),
        &format!("objects[{i}].mirror"),
        &[
            d.normal.as_slice(),
            &[d.reflectivity, d.reuse_distance, d.reuse_angle],
        ]
        .concat(),
    )?;
    let normal = Vec3::from(d.normal);
    if normal.length() < 1e-6 {
        return Err(err("normal: expected a non-zero vector"));
    }
    Ok(MirrorSettings {
        normal: normal.normalize(),
        reflectivity: d.reflectivity,
        reuse: ReusePolicy {
            max_distance: d.reuse_distance,
            max_angle_deg: d.reuse_angle,
        },
    })
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        "(none)".into()
    } else {
        names.join(", ")
    }
}

fn build_camera(c: &desc::CameraDesc, loc: &Locator) -> Result<Camera> {
    let position = Vec3::from(*c.position.get_ref());
    let target = Vec3::from(c.target);
    check_finite(
        loc,
        c.position.span(),
        "camera",
        &[c.position.get_ref().as_slice(), &c.target, &c.up].concat(),
    )?;
    if (position - target).length() < 1e-6 {
        return Err(loc.error(
            c.position.span(),
            "camera.position: must differ from camera.target",
        ));
    }
    let up = Vec3::from(c.up);
    if up.cross(target - position).length() < 1e-6 * (target - position).length() {
        return Err(loc.error(
            c.position.span(),
            "camera.up: must be non-zero and not parallel to the view direction",
        ));
    }
    // Each end's own range is in `ranges`; what remains is how they relate. A depth range
    // wider than MAX_DEPTH_RATIO leaves a 32-bit float depth buffer no precision to sort by.
    let near = *c.near.get_ref();
    let far = *c.far.get_ref();
    if !(far > near && far / near <= MAX_DEPTH_RATIO) {
        return Err(loc.error(
            c.far.span(),
            format!(
                "camera.far: expected a number greater than near ({near}) and at most \
                 {MAX_DEPTH_RATIO:e} times it, got {far}"
            ),
        ));
    }
    let projection = match c.projection {
        ProjectionKind::Perspective => Projection::Perspective {
            fov_y_deg: *c.fov_y.get_ref(),
        },
        ProjectionKind::Orthographic => Projection::Orthographic {
            height: *c.ortho_height.get_ref(),
        },
    };
    Ok(Camera {
        position,
        target,
        up,
        projection,
        near,
        far,
    })
}

fn build_light(l: &Spanned<LightDesc>, i: usize, loc: &Locator) -> Result<Light> {
    let bad = |m: &str| loc.error(l.span(), format!("lights[{i}]: {m}"));
    Ok(match *l.get_ref() {
        LightDesc::Directional {
            direction,
            color,
            intensity,
            ..
        } => {
            let all = [direction.as_slice(), &color, &[intensity]].concat();
            check_finite(loc, l.span(), &format!("lights[{i}]"), &all)?;
            let d = Vec3::from(direction);
            if d.length() < 1e-6 {
                return Err(bad("direction: expected a non-zero vector"));
            }
            Light::Directional {
                direction: d.normalize(),
                color: Vec3::from(color),
                intensity,
            }
        }
        LightDesc::Point {
            position,
            color,
            intensity,
            attenuation,
            ..
        } => {
            let all = [position.as_slice(), &color, &[intensity], &attenuation].concat();
            check_finite(loc, l.span(), &format!("lights[{i}]"), &all)?;
            if attenuation.iter().any(|&a| a < 0.0) || attenuation.iter().all(|&a| a == 0.0) {
                return Err(bad(
                    "attenuation: expected three coefficients >= 0, not all zero",
                ));
            }
            Light::Point {
                position: Vec3::from(position),
                color: Vec3::from(color),
                intensity,
                attenuation: Vec3::from(attenuation),
            }
        }
    })
}

/// What a procedural texture may be built from.
struct TextureSources<'a> {
    environment: Option<&'a EnvironmentData>,
    names: &'a [String],
    built: &'a [TextureData],
    /// Every texture made from another one: its name and the name it reads.
    derived_from: &'a BTreeMap<&'a str, &'a str>,
}

impl TextureSources<'_> {
    fn image(&self, name: &str) -> Option<&Image> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| &self.built[i].image)
    }
}

fn build_texture(
    name: &str,
    t: &Spanned<TextureDesc>,
    loc: &Locator,
    loads: &mut Loads,
    sources: &TextureSources,
) -> Result<TextureData> {
    let d = t.get_ref();
    let sampler = SamplerOptions {
        filter: d.filter,
        wrap: d.wrap,
        mipmaps: d.mipmaps,
        anisotropy: *d.anisotropy.get_ref(),
    };
    sampler
        .validate()
        .map_err(|m| loc.error(d.anisotropy.span(), format!("textures.{name}: {m}")))?;
    let color_space = match d.color_space {
        ColorSpaceDesc::Srgb => ColorSpace::Srgb,
        ColorSpaceDesc::Linear => ColorSpace::Linear,
    };
    let image = match (&d.path, &d.procedural) {
        (Some(path), None) => read_image(
            loads,
            loc,
            path.span(),
            &format!("textures.{name}.path"),
            path.get_ref(),
            color_space,
            ImageUse::Texture,
        )?,
        (None, Some(p)) => {
            let image = build_procedural(name, p, loc, sources)?;
            // Procedural sides are at most MAX_PROCEDURAL_SIDE: charged once built, the
            // budget is passed by at most one such texture.
            loads
                .charge_texture(&format!("textures.{name}.procedural"), &image)
                .map_err(|m| loc.error(p.span(), m))?;
            image
        }
        _ => {
            return Err(loc.error(
                t.span(),
                format!("textures.{name}: expected exactly one of `path` and `procedural`"),
            ));
        }
    };
    Ok(TextureData {
        name: name.to_string(),
        image,
        sampler,
    })
}

fn build_procedural(
    name: &str,
    p: &Spanned<ProceduralDesc>,
    loc: &Locator,
    sources: &TextureSources,
) -> Result<Image> {
    let source = |height: &str| {
        sources.image(height).ok_or_else(|| {
            let field = format!("textures.{name}.procedural.height");
            let message = if sources.derived_from.contains_key(height) {
                // Follow the chain of derived textures from here: a cycle comes back to a
                // name already seen, otherwise it ends at a texture made from another.
                let mut chain = vec![name, height];
                while let Some(&next) = sources.derived_from.get(chain[chain.len() - 1]) {
                    let seen = chain.contains(&next);
                    chain.push(next);
                    if seen {
                        break;
                    }
                }
                let shown = chain
                    .iter()
                    .map(|n| format!("{n:?}"))
                    .collect::<Vec<_>>()
                    .join(" -> ");
                let last = chain[chain.len() - 1];
                if chain[..chain.len() - 1].contains(&last) {
                    format!("{field}: the textures form a cycle ({shown}); expected a texture loaded from a file or a plain procedural kind")
                } else {
                    format!("{field}: {height:?} is itself made from another texture ({shown}); expected a texture loaded from a file or a plain procedural kind")
                }
            } else {
                format!(
                    "{field}: no plain texture named {height:?}; defined: {}",
                    list(sources.names)
                )
            };
            loc.error(p.span(), message)
        })
    };
    let size = match *p.get_ref() {
        ProceduralDesc::Checker { size, .. }
        | ProceduralDesc::Bricks { size, .. }
        | ProceduralDesc::BricksHeight { size, .. }
        | ProceduralDesc::FbmHeight { size, .. }
        | ProceduralDesc::Environment { size, .. }
        | ProceduralDesc::Tree { size, .. }
        | ProceduralDesc::Grass { size, .. }
        | ProceduralDesc::SoftDisc { size }
        | ProceduralDesc::Noise { size, .. } => size,
        ProceduralDesc::NormalFromHeight { ref height, .. }
        | ProceduralDesc::SphereObjectNormals { ref height, .. }
        | ProceduralDesc::SplatControl { ref height, .. } => source(height)?.width,
    };
    if !(1..=MAX_PROCEDURAL_SIDE).contains(&size) {
        return Err(loc.error(
            p.span(),
            format!(
                "textures.{name}.procedural.size: expected 1..={MAX_PROCEDURAL_SIDE}, got {size}"
            ),
        ));
    }
    Ok(match *p.get_ref() {
        ProceduralDesc::Checker { size, cells, a, b } => procedural::checker(size, cells, a, b),
        ProceduralDesc::Bricks {
            size,
            rows,
            brick,
            mortar,
            mortar_width,
        } => procedural::bricks(size, rows.min(size), brick, mortar, mortar_width),
        ProceduralDesc::Noise {
            size,
            cells,
            seed,
            a,
            b,
        } => procedural::noise(size, cells.clamp(1, size), seed, a, b),
        ProceduralDesc::Tree { size, seed } => procedural::tree(size, seed),
        ProceduralDesc::Grass { size, blades, seed } => procedural::grass(size, blades, seed),
        ProceduralDesc::SoftDisc { size } => procedural::soft_disc(size),
        ProceduralDesc::BricksHeight {
            size,
            rows,
            mortar_width,
        } => procedural::bricks_height(size, rows.min(size), mortar_width),
        ProceduralDesc::FbmHeight {
            size,
            cells,
            octaves,
            seed,
        } => procedural::fbm_height(size, cells.clamp(1, size), octaves.clamp(1, 12), seed),
        ProceduralDesc::NormalFromHeight {
            ref height,
            strength,
        } => crate::techniques::normal_map::bake_normal_map(source(height)?, strength),
        ProceduralDesc::SphereObjectNormals {
            ref height,
            strength,
        } => crate::techniques::normal_map::sphere_object_space_map(source(height)?, strength),
        ProceduralDesc::SplatControl {
            ref height,
            extent,
            height_scale,
        } => crate::techniques::splatting::control_from_terrain(
            source(height)?,
            extent,
            height_scale,
        ),
        ProceduralDesc::Environment { size, layout } => {
            let env = sources.environment.ok_or_else(|| {
                loc.error(
                    p.span(),
                    format!("textures.{name}.procedural: kind \"environment\" needs an [environment] table"),
                )
            })?;
            let layout = match layout {
                SphereLayoutDesc::Sphere => SphereLayout::Lecture,
                SphereLayoutDesc::Matcap => SphereLayout::Matcap,
            };
            sphere_map_from_cube(&env.cube, size, layout)
        }
    })
}

fn build_material(
    name: &str,
    m: &Spanned<MaterialDesc>,
    texture_names: &[String],
    textures: &[TextureData],
    loc: &Locator,
) -> Result<MaterialData> {
    let d = m.get_ref();
    let texture_ref = |t: &Spanned<String>, field: &str| {
        texture_index(t, &format!("materials.{name}.{field}"), texture_names, loc)
    };
    let texture = d
        .texture
        .as_ref()
        .map(|t| texture_ref(t, "texture"))
        .transpose()?;
    let env_image = d
        .env_image
        .as_ref()
        .map(|t| texture_ref(t, "env_image"))
        .transpose()?;
    let environment = match d.environment.get_ref() {
        EnvMappingDesc::None => EnvMapping::None,
        EnvMappingDesc::Cube => EnvMapping::Cube,
        EnvMappingDesc::Sphere => EnvMapping::Sphere,
        EnvMappingDesc::Matcap => EnvMapping::Matcap,
    };
    if matches!(environment, EnvMapping::Sphere | EnvMapping::Matcap) && env_image.is_none() {
        return Err(loc.error(
            d.environment.span(),
            format!("materials.{name}.environment: sphere and matcap mapping need `env_image`, a texture name"),
        ));
    }
    let height_map = d
        .height_map
        .as_ref()
        .map(|t| texture_ref(t, "height_map"))
        .transpose()?;
    let bump_strength = *d.bump.get_ref();
    if !bump_strength.is_finite() {
        return Err(loc.error(
            d.bump.span(),
            format!("materials.{name}.bump: expected a finite number"),
        ));
    }
    if bump_strength != 0.0 && height_map.is_none() {
        return Err(loc.error(
            d.bump.span(),
            format!("materials.{name}.bump: needs `height_map`"),
        ));
    }
    let displacement = match &d.displacement {
        Some(disp) => {
            let dd = disp.get_ref();
            check_finite(
                loc,
                disp.span(),
                &format!("materials.{name}.displacement"),
                &[dd.scale, dd.bias],
            )?;
            if height_map.is_none() {
                return Err(loc.error(
                    disp.span(),
                    format!("materials.{name}.displacement: needs `height_map`"),
                ));
            }
            Some((dd.scale, dd.bias))
        }
        None => None,
    };
    let parallax = match &d.parallax {
        Some(p) if height_map.is_none() => {
            return Err(loc.error(
                p.span(),
                format!("materials.{name}.parallax: needs `height_map`"),
            ));
        }
        Some(p) => Some(crate::techniques::parallax::ParallaxSettings::from(
            *p.get_ref(),
        )),
        None => None,
    };
    let channels = *d.normal_channels.get_ref();
    let normal_map = match &d.normal_map {
        Some(t) => Some(NormalMapData {
            texture: texture_ref(t, "normal_map")?,
            space: match d.normal_space {
                desc::NormalSpaceDesc::Tangent => NormalSpace::Tangent,
                desc::NormalSpaceDesc::Object => NormalSpace::Object,
            },
            two_channel: channels == 2,
        }),
        None => None,
    };
    let splat = match &d.splat {
        Some(sp) => {
            let sd = sp.get_ref();
            let control = texture_ref(&sd.control, "splat.control")?;
            if sd.layers.get_ref().len() != 4 {
                return Err(loc.error(
                    sd.layers.span(),
                    format!(
                        "materials.{name}.splat.layers: expected exactly 4 texture names, got {}",
                        sd.layers.get_ref().len()
                    ),
                ));
            }
            let mut layers = [0usize; 4];
            for (k, layer) in sd.layers.get_ref().iter().enumerate() {
                layers[k] = texture_names.iter().position(|n| n == layer).ok_or_else(|| {
                    loc.error(
                        sd.layers.span(),
                        format!(
                            "materials.{name}.splat.layers[{k}]: no texture named {layer:?}; defined: {}",
                            list(texture_names)
                        ),
                    )
                })?;
            }
            let first = &textures[layers[0]].image;
            for (k, &l) in layers.iter().enumerate() {
                let img = &textures[l].image;
                let same_kind = std::mem::discriminant(&img.pixels)
                    == std::mem::discriminant(&first.pixels)
                    && img.color_space == first.color_space;
                if (img.width, img.height) != (first.width, first.height) || !same_kind {
                    return Err(loc.error(
                        sd.layers.span(),
                        format!(
                            "materials.{name}.splat.layers: layers must share one size and pixel type; \
                             {} is {}x{} but {} is {}x{}",
                            sd.layers.get_ref()[0],
                            first.width,
                            first.height,
                            sd.layers.get_ref()[k],
                            img.width,
                            img.height
                        ),
                    ));
                }
            }
            check_finite(
                loc,
                sp.span(),
                &format!("materials.{name}.splat.tiling"),
                &sd.tiling,
            )?;
            Some(SplatData {
                control,
                layers,
                tiling: sd.tiling,
                height_blend: sd.height_blend,
            })
        }
        None => None,
    };
    let reflectivity = *d.reflectivity.get_ref();
    let shininess = *d.shininess.get_ref();
    unused_material_fields(name, d, loc)?;
    check_finite(
        loc,
        m.span(),
        &format!("materials.{name}"),
        &[d.base_color.as_slice(), &d.specular, &d.uv_scale].concat(),
    )?;
    Ok(MaterialData {
        name: name.to_string(),
        base_color: Vec4::from(d.base_color),
        texture,
        specular: Vec3::from(d.specular),
        shininess,
        unlit: d.unlit,
        uv_scale: Vec2::from(d.uv_scale),
        environment,
        reflectivity: if environment == EnvMapping::None {
            0.0
        } else {
            reflectivity
        },
        env_image,
        detail: SurfaceDetail {
            height_map,
            bump_strength,
            displacement,
            normal_map,
            splat,
            parallax,
        },
    })
}

/// Refuses fields that a material's other fields make meaningless, so that nothing a scene
/// says is silently ignored. (Fields with defaults count as given when the file names them:
/// their span is not empty.)
fn unused_material_fields(name: &str, d: &MaterialDesc, loc: &Locator) -> Result<()> {
    let given = |span: &Range<usize>| !span.is_empty();
    let env = *d.environment.get_ref();
    let field = |f: &str| format!("materials.{name}.{f}");
    if let Some(t) = &d.env_image
        && !matches!(env, EnvMappingDesc::Sphere | EnvMappingDesc::Matcap)
    {
        return Err(loc.error(
            t.span(),
            format!(
                "{}: only environment = \"sphere\" or \"matcap\" reads it; set one or remove it",
                field("env_image")
            ),
        ));
    }
    if given(&d.reflectivity.span()) && env == EnvMappingDesc::None {
        return Err(loc.error(
            d.reflectivity.span(),
            format!(
                "{}: mixes in a reflection, but the material has no `environment`",
                field("reflectivity")
            ),
        ));
    }
    if given(&d.normal_channels.span()) && d.normal_map.is_none() {
        return Err(loc.error(
            d.normal_channels.span(),
            format!(
                "{}: describes a `normal_map`, which the material does not have",
                field("normal_channels")
            ),
        ));
    }
    if let Some(h) = &d.height_map
        && *d.bump.get_ref() == 0.0
        && d.displacement.is_none()
        && d.parallax.is_none()
    {
        return Err(loc.error(
            h.span(),
            format!(
                "{}: read only by `bump` (non-zero), `displacement` or `parallax`; the material has none",
                field("height_map")
            ),
        ));
    }
    if d.unlit {
        if given(&d.shininess.span()) {
            return Err(loc.error(
                d.shininess.span(),
                format!(
                    "{}: unlit materials have no specular lighting",
                    field("shininess")
                ),
            ));
        }
        let detail = d.normal_map.is_some() || *d.bump.get_ref() != 0.0;
        if detail && env == EnvMappingDesc::None {
            return Err(loc.error(
                d.normal_map.as_ref().map_or(d.bump.span(), |n| n.span()),
                format!(
                    "materials.{name}: `bump` and `normal_map` change the normal, which an unlit \
                     material without an `environment` never reads"
                ),
            ));
        }
    }
    Ok(())
}

/// What a decoded image becomes, for its charge to the budget.
#[derive(Clone, Copy)]
enum ImageUse {
    /// A texture or a cube face: a CPU and a GPU copy with mips.
    Texture,
    /// A source converted into something else (an equirect image made into cube faces,
    /// which are charged on their own): the decoded image and the decoder's output.
    Source,
}

/// The scene's folder, its budget and the images decoded so far, for one load.
struct Loads<'a> {
    root: &'a AssetRoot,
    budget: Budget,
    images: ImageCache,
    /// Triangles of the meshes charged so far.
    triangles: u64,
}

/// Reads and decodes the image `rel`, errors placed at `span` under `field`. Its header is
/// read first and its decoded size charged to the budget, so an image the scene cannot hold
/// is refused before a texel is decoded; a file decoded earlier in this load is shared.
fn read_image(
    loads: &mut Loads,
    loc: &Locator,
    span: Range<usize>,
    field: &str,
    rel: &str,
    color_space: ColorSpace,
    usage: ImageUse,
) -> Result<Image> {
    let root = loads.root;
    let at = |m: String| loc.error(span.clone(), m);
    let real = root.resolve(rel).map_err(|m| at(format!("{field}: {m}")))?;
    let charge = |header_bytes: u64| match usage {
        ImageUse::Texture => budget::texture_bytes(header_bytes),
        // While it is converted, the decoder's own (three-channel) output stands beside the
        // RGBA image: up to 3/4 more.
        ImageUse::Source => header_bytes + header_bytes * 3 / 4,
    };
    if let Some(image) = loads.images.get(&real, color_space) {
        let image = image.clone();
        loads
            .budget
            .charge(field, charge(image.byte_len()))
            .map_err(at)?;
        return Ok(image);
    }
    let bytes = root
        .read_resolved(rel, &real)
        .map_err(|e| at(format!("{field}: cannot read image: {e}")))?;
    let name = root.display_path(rel);
    let header =
        Image::read_header(&bytes, &name, color_space).map_err(|e| at(format!("{field}: {e}")))?;
    let decoded = header.decoded_bytes();
    if decoded > loads.budget.remaining() {
        return Err(at(format!(
            "{field}: {}",
            header.over_limit(loads.budget.remaining())
        )));
    }
    loads.budget.charge(field, charge(decoded)).map_err(|m| {
        at(format!(
            "{m}; the {:?} image is {}x{}, {} once decoded",
            header.format,
            header.width,
            header.height,
            budget::size_text(decoded)
        ))
    })?;
    // The decoder's own buffers: the decoded image and its rows, never what the header
    // does not declare.
    let image = Image::decode_within(&bytes, &name, color_space, decoded + (16 << 20))
        .map_err(|e| at(format!("{field}: {e}")))?;
    loads.images.insert(real, color_space, image.clone());
    Ok(image)
}

fn build_environment(
    e: &EnvironmentDesc,
    loc: &Locator,
    loads: &mut Loads,
) -> Result<EnvironmentData> {
    let span = e.source.span();
    let source = match e.source.get_ref() {
        EnvSourceDesc::Sky {
            size,
            zenith,
            horizon,
            ground,
            sun_direction,
            sun_color,
            sun_size,
            clouds,
            seed,
        } => {
            if Vec3::from(*sun_direction).length() < 1e-6 {
                return Err(loc.error(
                    span,
                    "environment.source.sun_direction: expected a non-zero vector",
                ));
            }
            CubeSource::Sky {
                sky: ProceduralSky {
                    zenith: Vec3::from(*zenith),
                    horizon: Vec3::from(*horizon),
                    ground: Vec3::from(*ground),
                    sun_direction: Vec3::from(*sun_direction),
                    sun_color: Vec3::from(*sun_color),
                    sun_size_deg: *sun_size,
                    clouds: clouds.clamp(0.0, 1.0),
                    seed: *seed,
                },
                face_size: *size,
            }
        }
        EnvSourceDesc::Faces { paths } => {
            // The count is checked before any face is read: 100 paths are not decoded.
            if paths.len() != 6 {
                return Err(loc.error(
                    span,
                    format!(
                        "environment.source.paths: expected 6 images (+x, -x, +y, -y, +z, -z), \
                         found {}",
                        paths.len()
                    ),
                ));
            }
            let mut images = Vec::new();
            for (i, p) in paths.iter().enumerate() {
                let field = format!("environment.source.paths[{i}]");
                images.push(read_image(
                    loads,
                    loc,
                    span.clone(),
                    &field,
                    p,
                    ColorSpace::Srgb,
                    ImageUse::Texture,
                )?);
            }
            let faces: [Image; 6] = images.try_into().map_err(|_| {
                loc.error(span.clone(), "environment.source.paths: expected 6 images")
            })?;
            CubeSource::Faces(Box::new(faces))
        }
        EnvSourceDesc::Cross { path } => CubeSource::Cross(read_image(
            loads,
            loc,
            span.clone(),
            "environment.source.path",
            path,
            ColorSpace::Srgb,
            ImageUse::Texture,
        )?),
        EnvSourceDesc::Equirect { path, size } => {
            let field = "environment.source.path";
            let image = read_image(
                loads,
                loc,
                span.clone(),
                field,
                path,
                ColorSpace::Srgb,
                ImageUse::Source,
            )?;
            let texel = if matches!(image.pixels, crate::assets::Pixels::RgbaF32(_)) {
                16
            } else {
                4
            };
            loads
                .budget
                .charge(
                    "environment.source.size",
                    budget::texture_bytes(6 * u64::from(*size).pow(2) * texel),
                )
                .map_err(|m| loc.error(span.clone(), m))?;
            CubeSource::Equirect {
                image,
                face_size: *size,
            }
        }
    };
    let cube = source
        .build()
        .map_err(|m| loc.error(span, format!("environment.source: {m}")))?;
    Ok(EnvironmentData {
        cube,
        skybox: e.skybox,
    })
}

type GltfMaterial = Option<([f32; 4], Option<Image>)>;

fn build_mesh(
    o: &Spanned<ObjectDesc>,
    i: usize,
    loc: &Locator,
    loads: &mut Loads,
) -> Result<(Mesh, GltfMaterial)> {
    let root = loads.root;
    let span = o.get_ref().mesh.span();
    let field = format!("objects[{i}].mesh");
    let err = |m: String| loc.error(span.clone(), format!("{field}: {m}"));
    // A procedural mesh is charged from its parameters before it is built.
    if let Some(size) = declared_size(o.get_ref().mesh.get_ref()) {
        loads
            .charge_mesh(&field, size)
            .map_err(|m| loc.error(span.clone(), m))?;
    }
    let file = |path: &str| -> Result<(PathBuf, Vec<u8>)> {
        let real = root.resolve(path).map_err(|m| err(format!("path: {m}")))?;
        let bytes = root
            .read_resolved(path, &real)
            .map_err(|e| err(format!("path: cannot read mesh: {e}")))?;
        Ok((root.display_path(path), bytes))
    };
    Ok(match o.get_ref().mesh.get_ref() {
        MeshDesc::Plane { size, subdivisions } => {
            (Mesh::plane(size[0], size[1], *subdivisions), None)
        }
        MeshDesc::Cube { size } => (Mesh::cube(*size), None),
        MeshDesc::Sphere {
            radius,
            segments,
            rings,
        } => (Mesh::uv_sphere(*radius, *segments, *rings), None),
        MeshDesc::Torus {
            major,
            minor,
            segments,
            sides,
        } => (Mesh::torus(*major, *minor, *segments, *sides), None),
        MeshDesc::Cylinder {
            radius,
            height,
            segments,
        } => (Mesh::cylinder(*radius, *height, *segments), None),
        MeshDesc::Tree { height, segments } => (Mesh::tree(*height, *segments), None),
        MeshDesc::Obj { path } => {
            let (full, bytes) = file(path)?;
            let mesh =
                load_obj_within(&bytes, &full, loads.limits()).map_err(|e| err(e.to_string()))?;
            loads
                .charge_mesh(&field, MeshSize::of(&mesh))
                .map_err(|m| loc.error(span.clone(), m))?;
            (mesh, None)
        }
        MeshDesc::Gltf { path } => {
            let (_, bytes) = file(path)?;
            let model = load_gltf_within(&bytes, root, path, loads.limits())
                .map_err(|e| err(e.to_string()))?;
            loads
                .charge_mesh(&field, MeshSize::of(&model.mesh))
                .map_err(|m| loc.error(span.clone(), m))?;
            if let Some(image) = &model.base_color_texture {
                loads
                    .charge_texture(&format!("{field} base colour texture"), image)
                    .map_err(|m| loc.error(span.clone(), m))?;
            }
            (
                model.mesh,
                Some((model.base_color, model.base_color_texture)),
            )
        }
    })
}

/// The vertex and index counts of a procedural mesh, from its parameters; `None` for files.
fn declared_size(mesh: &MeshDesc) -> Option<MeshSize> {
    Some(match *mesh {
        MeshDesc::Plane { subdivisions, .. } => MeshSize::plane(subdivisions),
        MeshDesc::Cube { .. } => MeshSize::cube(),
        MeshDesc::Sphere {
            segments, rings, ..
        } => MeshSize::uv_sphere(segments, rings),
        MeshDesc::Torus {
            segments, sides, ..
        } => MeshSize::torus(segments, sides),
        MeshDesc::Cylinder { segments, .. } => MeshSize::cylinder(segments),
        MeshDesc::Tree { segments, .. } => MeshSize::tree(segments),
        MeshDesc::Obj { .. } | MeshDesc::Gltf { .. } => return None,
    })
}

impl Loads<'_> {
    /// Charges a mesh's memory to the budget and its triangles to the scene's triangle
    /// limit ([`MAX_SCENE_TRIANGLES`]), the work every frame draws.
    fn charge_mesh(&mut self, field: &str, size: MeshSize) -> std::result::Result<(), String> {
        let triangles = self.triangles + size.triangles();
        if triangles > MAX_SCENE_TRIANGLES {
            let so_far = if self.triangles > 0 {
                format!(" ({triangles} with the meshes before it)")
            } else {
                String::new()
            };
            return Err(format!(
                "{field}: {} triangles{so_far}; mappa draws at most {MAX_SCENE_TRIANGLES} \
                 triangles a frame (lower the mesh's segments, rings, sides or subdivisions, \
                 or use a smaller file)",
                size.triangles()
            ));
        }
        self.budget
            .charge(field, budget::mesh_bytes(size.vertices, size.indices))?;
        self.triangles = triangles;
        Ok(())
    }

    /// Charges a decoded texture (its CPU and GPU copies with mips) to the budget.
    fn charge_texture(&mut self, field: &str, image: &Image) -> std::result::Result<(), String> {
        self.budget
            .charge(field, budget::texture_bytes(image.byte_len()))
    }

    /// What a mesh file may still make: the triangles left under [`MAX_SCENE_TRIANGLES`]
    /// and the bytes left in the budget.
    fn limits(&self) -> LoadLimits {
        let indices = 3 * (MAX_SCENE_TRIANGLES - self.triangles);
        LoadLimits {
            vertices: indices.min(self.budget.remaining() / 96),
            indices,
            image_bytes: self.budget.remaining(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_names_come_from_headers_and_keys() {
        let text = "[camera]\nfov_y = \"x\"\n[[objects]]\n[[objects]]\nmesh = { kind = 1 }\n";
        let at = |needle: &str| field_at(text, text.find(needle).unwrap());
        assert_eq!(at("\"x\"").as_deref(), Some("camera.fov_y"));
        assert_eq!(at("{ kind").as_deref(), Some("objects[1].mesh"));
        assert_eq!(field_at("a = [1,\n", 6).as_deref(), Some("a"));
        let inline = "[[objects]]\nmesh = { kind = \"x\", s = { a = [1, 2], b = 3 } }\n";
        let at = |needle: &str| field_at(inline, inline.find(needle).unwrap());
        assert_eq!(at("\"x\"").as_deref(), Some("objects[0].mesh.kind"));
        assert_eq!(at("[1, 2]").as_deref(), Some("objects[0].mesh.s.a"));
        assert_eq!(at("3 }").as_deref(), Some("objects[0].mesh.s.b"));
        assert_eq!(at("kind").as_deref(), Some("objects[0].mesh.kind"));
        assert_eq!(at("mesh").as_deref(), Some("objects[0].mesh"));
    }

    #[test]
    fn error_positions_are_one_based_lines_and_columns() {
        let loc = Locator {
            file: Path::new("s.toml"),
            text: "ab\ncd\nef",
        };
        let Error::Scene { line, column, .. } = loc.error(4..5, "m") else {
            panic!("scene error expected")
        };
        assert_eq!((line, column), (2, 2));
    }
}
