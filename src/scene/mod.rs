//! Scene files: parse (TOML), validate, resolve and load assets into a [`SceneData`].
//!
//! Errors carry the scene file, the line and column of the offending value, the field and
//! what was expected. Asset paths resolve relative to the scene file's folder and may not
//! leave it unless the caller allows it.

mod budget;
pub mod desc;
pub(crate) mod exact;
mod loads;
mod locate;
mod materials;
mod models;
mod objects;
mod particles;
pub mod ranges;

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::{EulerRot, Mat4, Quat, Vec2, Vec3, Vec4};
use toml::Spanned;

use crate::assets::{AssetRoot, ColorSpace, Image, LoadLimits, Mesh, MeshSize, procedural};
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
use crate::techniques::particles::ParticleSystem;
pub use crate::techniques::shadows::ShadowSettings;
pub use crate::techniques::tonemap::ToneMapping;
use budget::{Budget, ImageCache};
pub use budget::{MAX_SCENE_TRIANGLES, size_text, texture_bytes};
use desc::{
    ColorSpaceDesc, EnvSourceDesc, EnvironmentDesc, LightDesc, ProceduralDesc, ProjectionKind,
    SceneFile, SphereLayoutDesc, TextureDesc,
};
use loads::{Loads, build_environment, build_textures};
use locate::{Locator, field_at, narrow_to_field, plain_types};
use materials::build_material;
pub use materials::{
    AlphaMode, EnvMapping, MaterialData, MetallicRoughness, NormalMapData, NormalSpace, SplatData,
    SurfaceDetail,
};
pub use models::{framing_camera, is_model_file, load_model_bytes, load_model_file};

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

/// The scene's environment: a cube map, optionally drawn as the skybox.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvironmentData {
    /// The six faces.
    pub cube: CubeImage,
    /// Draw it as the background (techniques.md §3).
    pub skybox: bool,
    /// Its diffuse light reaches `pbr` surfaces (techniques.md §13) in place of the
    /// scene's uniform `ambient`.
    pub lighting: bool,
    /// The factor of that light (not of the skybox or of §2's reflections).
    pub intensity: f32,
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
    /// Where each of its instances is, in the object's coordinates (glTF's
    /// `EXT_mesh_gpu_instancing`, each with a positive determinant): drawn once per
    /// instance, in one instanced draw, at `model_matrix(t) · instance`. Empty: drawn once.
    pub instances: Vec<Mat4>,
    /// Drawn into the lights' shadow maps (techniques.md §12).
    pub cast_shadows: bool,
    /// Darkened by the lights' shadow maps.
    pub receive_shadows: bool,
}

impl ObjectData {
    /// Mesh `mesh` with material `material` at the origin: identity transform, no spin or
    /// orbit, drawn, neither a probe nor a mirror.
    pub fn at_origin(name: &str, mesh: usize, material: usize) -> Self {
        ObjectData {
            name: name.to_string(),
            mesh,
            material,
            position: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            scale: Vec3::ONE,
            spin: Vec3::ZERO,
            orbit: 0.0,
            probe: None,
            mirror: None,
            visible: true,
            instances: Vec::new(),
            cast_shadows: true,
            receive_shadows: true,
        }
    }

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

    /// Where the object is drawn at time `t`: its model matrix, or that matrix times each of
    /// its instances' (one draw per instance).
    pub fn placements(&self, t: f32) -> Vec<Mat4> {
        let model = self.model_matrix(t);
        if self.instances.is_empty() {
            vec![model]
        } else {
            self.instances.iter().map(|m| model * *m).collect()
        }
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
    /// Each light's shadow maps (techniques.md §12), `None`: it casts none (missing
    /// entries too).
    pub light_shadows: Vec<Option<ShadowSettings>>,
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
    /// Exposure and tone mapper of the frame (techniques.md §14).
    pub tone_mapping: ToneMapping,
    /// What the scene's files say that mappa does not draw, one line each (the CLI prints
    /// them on stderr, the viewer and the page in their panel).
    pub warnings: Vec<String>,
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

    /// Whether a light of the scene casts shadows (has a `shadows` table).
    pub fn casts_shadows(&self) -> bool {
        self.light_shadows.iter().any(Option::is_some)
    }

    /// The memory the scene will take once prepared (CPU copies and GPU resources, roughly:
    /// every texture with its mip chain, meshes, billboard and impostor instances, impostor
    /// captures, probe cubes, particle slots with their sort and quad buffers, shadow maps),
    /// by kind.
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
            .map(|m| {
                let size = MeshSize::of(m);
                budget::mesh_bytes(size.vertices, size.indices)
            })
            .sum::<u64>()
            + self
                .objects
                .iter()
                .map(|o| o.instances.len() as u64 * BYTES_PER_OBJECT)
                .sum::<u64>();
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
            (
                "shadow maps",
                crate::techniques::shadows::gpu::shadow_map_bytes(self),
            ),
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
                // Positions and directions turn; colour, intensity and cone stay.
                let mut turned = *l;
                match &mut turned {
                    Light::Directional { direction, .. } => *direction = r * *direction,
                    Light::Point { position, .. } => *position = r * *position,
                    Light::Spot {
                        position,
                        direction,
                        ..
                    } => {
                        *position = r * *position;
                        *direction = r * *direction;
                    }
                }
                turned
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
        self.objects.push(ObjectData::at_origin(
            name,
            self.meshes.len() - 1,
            self.materials.len() - 1,
        ));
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
            light_shadows: Vec::new(),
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
            tone_mapping: ToneMapping::default(),
            warnings: Vec::new(),
        }
    }
}

/// The most memory a scene may need ([`SceneData::memory_estimate`]).
pub const MAX_SCENE_BYTES: u64 = 2 << 30;
/// Estimated bytes per billboard or impostor instance (CPU position, GPU storage, sort keys
/// and indices).
const BYTES_PER_INSTANCE: u64 = 128;
/// Bytes per instance of a mesh (`ObjectData::instances`: its CPU transform and its GPU
/// object entry).
const BYTES_PER_OBJECT: u64 = 192;
/// Estimated bytes per particle slot (state, precomputed quad, sort keys, grid).
const BYTES_PER_PARTICLE: u64 = 192;

/// Largest `camera.far / camera.near` accepted.
pub const MAX_DEPTH_RATIO: f32 = 1.0e6;

/// Reads, validates and loads a scene file. Asset paths resolve in its folder; with
/// `allow_outside_assets` they may leave it.
///
/// A glTF or OBJ file ([`is_model_file`]) is a scene of its own ([`load_model_file`]).
pub fn load_scene_file(path: &Path, allow_outside_assets: bool) -> Result<SceneData> {
    if is_model_file(path) {
        return load_model_file(path, allow_outside_assets, None);
    }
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
    load_scene_str(text, path, &folder_of(path, allow_outside_assets))
}

/// The folder a scene or model file's assets resolve in: the file's own (`.` for a bare
/// name); with `allow_outside_assets` they may leave it.
fn folder_of(path: &Path, allow_outside_assets: bool) -> AssetRoot {
    let folder = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    AssetRoot::Dir {
        root: folder,
        allow_outside: allow_outside_assets,
    }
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
    check_instance_total(&billboards, &impostors, loc)?;
    let environment = environment
        .map(|e| build_environment(&e, loc, &mut loads))
        .transpose()?;
    let camera_data = build_camera(&camera, loc)?;
    let (lights, (light_orbits, light_shadows)) = build_lights(&lights, loc)?;
    let light_count = lights.len();

    let (texture_names, mut texture_data) =
        build_textures(&textures, environment.as_ref(), loc, &mut loads)?;

    let mut material_names = vec![String::new()];
    let mut material_data = vec![MaterialData::default()];
    for (name, m) in &materials {
        material_data.push(build_material(name, m, &texture_names, &texture_data, loc)?);
        material_names.push(name.clone());
    }

    let objects::Objects {
        meshes,
        objects: mut object_data,
        warnings,
        multi_part,
    } = objects::build_objects(
        &objects,
        loc,
        &mut loads,
        &mut texture_data,
        &mut material_data,
        &material_names,
    )?;

    let impostors = impostors
        .iter()
        .enumerate()
        .map(|(i, g)| build_impostors(g, i, &mut object_data, &multi_part, loc))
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
        light_shadows,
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
        tone_mapping: ToneMapping {
            exposure: scene.exposure,
            mapper: scene.tonemap,
        },
        warnings,
    };
    data.check_time(data.preview_time)
        .map_err(|m| loc.error(0..0, format!("scene.preview_time: {m}")))?;
    data.check_memory().map_err(|m| loc.error(0..0, m))?;
    Ok(data)
}

/// Holds the billboards' and impostors' instance counts (each in range) together to the
/// memory limit before any position is generated (the full estimate follows once
/// everything is built).
fn check_instance_total(
    billboards: &[Spanned<desc::BillboardDesc>],
    impostors: &[Spanned<desc::ImpostorDesc>],
    loc: &Locator,
) -> Result<()> {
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
    Ok(())
}

/// Each light's orbit speed about the world Y axis and its shadows.
type LightExtras = (Vec<f32>, Vec<Option<ShadowSettings>>);

/// The scene's lights, each one's orbit speed and its shadows.
fn build_lights(lights: &[Spanned<LightDesc>], loc: &Locator) -> Result<(Vec<Light>, LightExtras)> {
    if lights.len() > MAX_LIGHTS {
        return Err(loc.error(
            lights[MAX_LIGHTS].span(),
            format!(
                "lights: at most {MAX_LIGHTS} are supported, found {}",
                lights.len()
            ),
        ));
    }
    let (light_orbits, light_shadows): LightExtras = lights
        .iter()
        .map(|l| match *l.get_ref() {
            LightDesc::Directional { orbit, shadows, .. }
            | LightDesc::Point { orbit, shadows, .. }
            | LightDesc::Spot { orbit, shadows, .. } => (orbit, shadows.map(ShadowSettings::from)),
        })
        .unzip();
    let built = lights
        .iter()
        .enumerate()
        .map(|(i, l)| build_light(l, i, loc))
        .collect::<Result<Vec<_>>>()?;
    Ok((built, (light_orbits, light_shadows)))
}

fn build_impostors(
    g: &Spanned<desc::ImpostorDesc>,
    i: usize,
    objects: &mut [ObjectData],
    multi_part: &[String],
    loc: &Locator,
) -> Result<ImpostorGroup> {
    let d = g.get_ref();
    let err = |m: String| loc.error(g.span(), format!("impostors[{i}]: {m}"));
    if multi_part.contains(&d.object) {
        return Err(err(format!(
            "object: {:?} has several parts (its mesh file's materials or instances); an \
             impostor captures one: name one `material` for a file without instances",
            d.object
        )));
    }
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
        cast_shadows: d.cast_shadows,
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
            range,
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
                range: range.unwrap_or(f32::INFINITY),
            }
        }
        LightDesc::Spot {
            position,
            direction,
            color,
            intensity,
            attenuation,
            range,
            inner_angle,
            outer_angle,
            ..
        } => {
            let all = [
                position.as_slice(),
                &direction,
                &color,
                &[intensity, inner_angle, outer_angle],
                &attenuation,
            ]
            .concat();
            check_finite(loc, l.span(), &format!("lights[{i}]"), &all)?;
            if attenuation.iter().any(|&a| a < 0.0) || attenuation.iter().all(|&a| a == 0.0) {
                return Err(bad(
                    "attenuation: expected three coefficients >= 0, not all zero",
                ));
            }
            let d = Vec3::from(direction);
            if d.length() < 1e-6 {
                return Err(bad("direction: expected a non-zero vector"));
            }
            if inner_angle >= outer_angle {
                return Err(bad(&format!(
                    "inner_angle {inner_angle} must be smaller than outer_angle {outer_angle}"
                )));
            }
            Light::Spot {
                position: Vec3::from(position),
                direction: d.normalize(),
                color: Vec3::from(color),
                intensity,
                attenuation: Vec3::from(attenuation),
                range: range.unwrap_or(f32::INFINITY),
                inner_deg: inner_angle,
                outer_deg: outer_angle,
            }
        }
    })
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
