//! Objects' meshes: procedural ones from their parameters, and mesh files (glTF, OBJ)
//! with everything they hold: one part per material, the file's materials and images
//! turned into mappa's, and the warnings the file earns.

use std::path::{Path, PathBuf};

use glam::{Vec3, Vec4};
use toml::Spanned;

use super::budget::{Budget, ImageCache};
use super::desc::{MeshDesc, ObjectDesc};
use super::{
    EnvironmentData, Loads, Locator, MAX_LIGHTS, MAX_SCENE_BYTES, MaterialData, NormalMapData,
    NormalSpace, ObjectData, SceneData, TextureData,
};
use crate::assets::{
    AssetRoot, LoadedModel, Mesh, MeshSize, ModelPart, ModelTexture, load_gltf_within,
    load_obj_model,
};
use crate::error::{Error, Result};
use crate::math::{Camera, Light, Projection};
use crate::techniques::environment::{CubeImage, ProceduralSky};

/// What an object's `mesh` makes.
pub(super) enum MeshSource {
    /// One mesh, shaded with the object's material (or the default one).
    Single(Mesh),
    /// A file's parts with their own materials.
    Model(LoadedModel),
}

pub(super) fn build_mesh(
    o: &Spanned<ObjectDesc>,
    i: usize,
    loc: &Locator,
    loads: &mut Loads,
) -> Result<MeshSource> {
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
    let single = MeshSource::Single;
    Ok(match o.get_ref().mesh.get_ref() {
        MeshDesc::Plane { size, subdivisions } => {
            single(Mesh::plane(size[0], size[1], *subdivisions))
        }
        MeshDesc::Cube { size } => single(Mesh::cube(*size)),
        MeshDesc::Sphere {
            radius,
            segments,
            rings,
        } => single(Mesh::uv_sphere(*radius, *segments, *rings)),
        MeshDesc::Torus {
            major,
            minor,
            segments,
            sides,
        } => single(Mesh::torus(*major, *minor, *segments, *sides)),
        MeshDesc::Cylinder {
            radius,
            height,
            segments,
        } => single(Mesh::cylinder(*radius, *height, *segments)),
        MeshDesc::Tree { height, segments } => single(Mesh::tree(*height, *segments)),
        MeshDesc::Obj { path } | MeshDesc::Gltf { path } => {
            let (_, bytes) = file(path)?;
            let model = if matches!(o.get_ref().mesh.get_ref(), MeshDesc::Obj { .. }) {
                load_obj_model(&bytes, root, path, loads.limits())
            } else {
                load_gltf_within(&bytes, root, path, loads.limits())
            }
            .map_err(|e| err(e.to_string()))?;
            for part in &model.parts {
                loads
                    .charge_part(&field, part)
                    .map_err(|m| loc.error(span.clone(), m))?;
            }
            for (k, image) in model.images.iter().enumerate() {
                loads
                    .charge_texture(&format!("{field} image {k}"), image)
                    .map_err(|m| loc.error(span.clone(), m))?;
            }
            MeshSource::Model(model)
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

/// Adds a model's images (one texture per image and sampler) and materials to the scene
/// being built, and returns its parts with the index of each one's material in
/// `materials`. `owner` prefixes the names (`"helmet"` → `"helmet: Material_MR"`).
pub(super) fn add_model(
    model: LoadedModel,
    owner: &str,
    textures: &mut Vec<TextureData>,
    materials: &mut Vec<MaterialData>,
) -> Vec<ModelPart> {
    let LoadedModel {
        parts,
        materials: model_materials,
        images,
        ..
    } = model;
    // (image, sampler) → index into `textures`.
    let mut made: Vec<(ModelTexture, usize)> = Vec::new();
    // Each image moves into its first texture; another sampler of it copies that one.
    let mut images: Vec<Option<crate::assets::Image>> = images.into_iter().map(Some).collect();
    let mut texture = |t: ModelTexture, textures: &mut Vec<TextureData>| -> usize {
        // The texture is the image and its sampler; which UV set reads it is the
        // material's business.
        if let Some((_, i)) = made
            .iter()
            .find(|(m, _)| m.image == t.image && m.sampler == t.sampler)
        {
            return *i;
        }
        let image = match images.get_mut(t.image).and_then(Option::take) {
            Some(image) => image,
            None => made
                .iter()
                .find(|(m, _)| m.image == t.image)
                .map(|(_, i)| textures[*i].image.clone())
                // Every image index is a slot the loader filled: not reached.
                .unwrap_or_else(|| {
                    crate::assets::Image::from_rgba8(
                        1,
                        1,
                        vec![255; 4],
                        crate::assets::ColorSpace::Srgb,
                    )
                }),
        };
        textures.push(TextureData {
            name: format!("{owner} image {}", t.image),
            image,
            sampler: t.sampler,
        });
        made.push((t, textures.len() - 1));
        textures.len() - 1
    };
    let first = materials.len();
    for m in &model_materials {
        let (_, specular, shininess) = m.blinn_phong_terms();
        // glTF's metallic-roughness is shaded by its own BRDF (techniques.md §13), the
        // factors times the texture per pixel; a `.mtl`'s Blinn-Phong terms are used as they
        // are.
        let metallic_roughness = m.phong.is_none().then(|| super::MetallicRoughness {
            metallic: m.metallic,
            roughness: m.roughness,
            texture: m.metallic_roughness_texture.map(|t| texture(t, textures)),
        });
        let normal_map = m.normal.map(|(t, scale)| NormalMapData {
            texture: texture(t, textures),
            space: NormalSpace::Tangent,
            two_channel: false,
            scale,
            green_down: false,
        });
        let mut material = MaterialData {
            name: format!("{owner}: {}", m.name),
            base_color: Vec4::from(m.base_color),
            texture: m.base_color_texture.map(|t| texture(t, textures)),
            specular,
            shininess,
            unlit: m.unlit,
            emissive: Vec3::from(m.emissive),
            emissive_texture: m.emissive_texture.map(|t| texture(t, textures)),
            occlusion: m.occlusion.map(|(t, s)| (texture(t, textures), s)),
            alpha: m.alpha,
            double_sided: m.double_sided,
            metallic_roughness,
            pbr: metallic_roughness.is_some(),
            ..MaterialData::default()
        };
        material.detail.normal_map = normal_map;
        let set = |t: Option<ModelTexture>| t.map_or(0, |t| t.uv_set);
        material.uv_sets = [
            set(m.base_color_texture),
            set(m.normal.map(|n| n.0)),
            set(m.occlusion.map(|o| o.0)),
            set(m.emissive_texture),
            set(m.metallic_roughness_texture),
        ];
        // Each texture's KHR_texture_transform is its own (the material's stays identity).
        for (map, t) in material.map_uv.iter_mut().zip(&m.uv_transforms) {
            if let Some(t) = t {
                *map = crate::math::texture_transform_affine(
                    glam::Vec2::from(t.scale),
                    t.rotation,
                    glam::Vec2::from(t.offset),
                );
            }
        }
        if m.unlit {
            // KHR_materials_unlit: the base colour as it is.
            material.detail.normal_map = None;
            material.occlusion = None;
            material.metallic_roughness = None;
            material.pbr = false;
        }
        materials.push(material);
    }
    parts
        .into_iter()
        .map(|p| ModelPart {
            material: first + p.material,
            ..p
        })
        .collect()
}

/// Whether `path` names a mesh file that [`super::load_scene_file`] opens as a scene of its
/// own (by extension, case-insensitive: `.gltf`, `.glb`, `.obj`).
pub fn is_model_file(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| ["gltf", "glb", "obj"].contains(&e.to_ascii_lowercase().as_str()))
}

/// Side of the default sky's cube faces.
const DEFAULT_SKY_FACE: u32 = 128;

/// A glTF or OBJ file as a scene, as glTF viewers open one: every node of its default
/// scene with its own materials; the file's camera `camera` (its first when `None`), else a
/// camera that frames the bounds from the front (+Z, the glTF specification's front);
/// the file's `KHR_lights_punctual` lights, else a key and a fill light; the default sky
/// as the background. Paths inside the file are confined to its folder (with
/// `allow_outside_assets`, they may leave it).
pub fn load_model_file(
    path: &Path,
    allow_outside_assets: bool,
    camera: Option<usize>,
) -> Result<SceneData> {
    let bytes = crate::assets::read_regular_file(path)?;
    let root = super::folder_of(path, allow_outside_assets);
    let rel = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    load_model_bytes(&bytes, &root, &rel, camera)
}

/// [`load_model_file`] of a file's bytes, `rel` its path in `root` (the page's dropped
/// files, say).
pub fn load_model_bytes(
    bytes: &[u8],
    root: &AssetRoot,
    rel: &str,
    camera: Option<usize>,
) -> Result<SceneData> {
    let path = root.display_path(rel);
    let path = path.as_path();
    let rel = rel.to_string();
    let title = Path::new(&rel)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| rel.clone());
    let mut loads = Loads {
        root,
        budget: Budget::new(MAX_SCENE_BYTES),
        images: ImageCache::default(),
        triangles: 0,
    };
    let is_obj = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("obj"));
    let model = if is_obj {
        load_obj_model(bytes, root, &rel, loads.limits())?
    } else {
        load_gltf_within(bytes, root, &rel, loads.limits())?
    };
    let refuse = |m: String| Error::asset(path, m);
    for part in &model.parts {
        loads.charge_part("the mesh", part).map_err(refuse)?;
    }
    for (k, image) in model.images.iter().enumerate() {
        loads
            .charge_texture(&format!("image {k}"), image)
            .map_err(refuse)?;
    }
    let mut data = SceneData::empty(&title);
    data.warnings = model
        .warnings
        .iter()
        .map(|w| format!("{rel}: {w}"))
        .collect();
    data.camera = match (camera, model.cameras.len()) {
        (Some(n), count) if n >= count => {
            return Err(refuse(format!(
                "--camera {n}: the file has {count} camera(s){}",
                if count > 0 {
                    format!(", numbered 0..={}", count - 1)
                } else {
                    String::new()
                }
            )));
        }
        (n, count) if count > 0 => model.cameras[n.unwrap_or(0)].camera,
        _ => framing_camera(model.bounds().unwrap_or((Vec3::splat(-1.0), Vec3::ONE))),
    };
    if model.lights.len() > MAX_LIGHTS {
        data.warnings.push(format!(
            "{rel}: {} lights; mappa shades with the first {MAX_LIGHTS}",
            model.lights.len()
        ));
    }
    data.lights = if model.lights.is_empty() {
        default_lights(data.camera.position - data.camera.target)
    } else {
        model.lights.iter().take(MAX_LIGHTS).copied().collect()
    };
    data.ambient = Vec3::splat(0.12);
    let sky = ProceduralSky::default();
    data.background = sky.horizon;
    data.environment = Some(EnvironmentData {
        cube: CubeImage::from_sky(&sky, DEFAULT_SKY_FACE),
        skybox: true,
        // The sky lights the materials too (metals reflect it, prefiltered by their
        // roughness; techniques.md §13), in an HDR frame that Khronos PBR Neutral maps: the
        // tone mapper made for glTF's base colours (§14), so the sky and the two lights
        // together do not wash the model out.
        lighting: true,
        intensity: 1.0,
    });
    data.tone_mapping = crate::techniques::tonemap::ToneMapping {
        exposure: 0.0,
        mapper: crate::techniques::tonemap::ToneMapper::KhronosNeutral,
    };
    let parts = add_model(model, &title, &mut data.textures, &mut data.materials);
    for (k, part) in parts.into_iter().enumerate() {
        data.meshes.push(part.mesh);
        let name = if k == 0 {
            title.clone()
        } else {
            format!("{title}#{k}")
        };
        data.objects.push(ObjectData {
            instances: part.instances,
            ..ObjectData::at_origin(&name, data.meshes.len() - 1, part.material)
        });
    }
    data.check_memory().map_err(refuse)?;
    Ok(data)
}

/// A camera on the front (+Z) side of `bounds`, a little above, that shows all of it with a
/// 45° vertical field of view.
pub fn framing_camera((min, max): (Vec3, Vec3)) -> Camera {
    let centre = (min + max) * 0.5;
    let radius = ((max - min).length() * 0.5).max(1e-3);
    // The bounding sphere fits the 45° cone at radius / sin(22.5°).
    let distance = radius / (22.5f32).to_radians().sin() * 1.05;
    let position = centre + Vec3::new(0.0, 0.35, 1.0).normalize() * distance;
    Camera {
        position,
        target: centre,
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 45.0 },
        near: (distance - radius).max(distance * 1e-3),
        far: distance + radius * 2.0,
    }
}

/// A key light from the upper left of the view (`to_eye`: from what is looked at towards
/// the eye) and a dimmer fill from the right.
fn default_lights(to_eye: Vec3) -> Vec<Light> {
    let back = to_eye.normalize_or(Vec3::Z);
    let right = Vec3::Y.cross(back).normalize_or(Vec3::X);
    vec![
        Light::Directional {
            direction: -(back + Vec3::Y * 1.2 - right * 0.8).normalize(),
            color: Vec3::ONE,
            intensity: 0.9,
        },
        Light::Directional {
            direction: -(back * 0.5 + right).normalize(),
            color: Vec3::new(0.85, 0.9, 1.0),
            intensity: 0.35,
        },
    ]
}
