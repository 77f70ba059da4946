//! Mesh file loaders: Wavefront OBJ (tobj), and what every mesh file loader shares
//! ([`LoadLimits`], [`finish_mesh`]); glTF 2.0 is in `gltf_file.rs`.

use std::path::Path;

use glam::Vec3;

use super::model::{AlphaMode, LoadedModel, ModelMaterial, ModelPart, ModelTexture};
use super::{AssetRoot, ColorSpace, Mesh, Vertex, guard_parser};
use crate::error::{Error, Result};
use crate::gpu::SamplerOptions;

/// What one mesh file may make: checked from what the file declares (glTF accessor counts
/// times the nodes that instance them, OBJ face lines) before its elements are read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoadLimits {
    /// Vertices, all primitives and instances together.
    pub vertices: u64,
    /// Indices (three a triangle), likewise.
    pub indices: u64,
    /// Bytes the file's images may take once decoded, together.
    pub image_bytes: u64,
}

impl Default for LoadLimits {
    /// A file on its own: the scene's limits ([`crate::scene::MAX_SCENE_TRIANGLES`],
    /// [`super::image::MAX_DECODE_BYTES`]).
    fn default() -> Self {
        let indices = 3 * crate::scene::MAX_SCENE_TRIANGLES;
        LoadLimits {
            vertices: indices,
            indices,
            image_bytes: super::image::MAX_DECODE_BYTES,
        }
    }
}

impl LoadLimits {
    /// Refuses `vertices` and `indices` past the limits, naming what was counted.
    pub(super) fn check(
        &self,
        vertices: u64,
        indices: u64,
        counted: &str,
    ) -> std::result::Result<(), String> {
        if vertices > self.vertices || indices > self.indices {
            return Err(format!(
                "{counted} declare {vertices} vertices and {} triangles; the limit left for \
                 this file is {} vertices and {} triangles",
                indices / 3,
                self.vertices,
                self.indices / 3
            ));
        }
        Ok(())
    }
}

/// Validates a loaded mesh, drops its degenerate triangles (refusing a mesh that has no
/// other), and computes what the file did not carry: smooth normals, MikkTSpace tangents.
pub(super) fn finish_mesh(
    mut mesh: Mesh,
    name: &Path,
    has_normals: bool,
    has_tangents: bool,
) -> Result<Mesh> {
    mesh.validate()
        .map_err(|e| Error::asset(name, format!("unusable mesh: {e}")))?;
    let dropped = mesh.drop_degenerate_triangles();
    if mesh.indices.is_empty() {
        return Err(Error::asset(
            name,
            format!(
                "unusable mesh: all of its {dropped} triangles are degenerate (zero area or a \
                 repeated vertex); expected at least one triangle with an area"
            ),
        ));
    }
    if !has_normals {
        mesh.compute_smooth_normals();
    }
    if !has_tangents {
        mesh.generate_tangents();
    }
    Ok(mesh)
}

/// Parses an OBJ file's geometry only (all its objects merged into one mesh, its
/// `mtllib` not read: [`load_obj_model`] reads the materials too, and is what scenes
/// use). Missing normals are computed, tangents are generated with MikkTSpace, and `v` is
/// flipped to mappa's top-down convention.
pub fn load_obj(bytes: &[u8], name: &Path) -> Result<Mesh> {
    load_obj_within(bytes, name, LoadLimits::default())
}

/// [`load_obj`] within `limits`: the face lines are counted (a face of `n` corners is
/// `n - 2` triangles) and refused past the limits before the file is parsed.
pub fn load_obj_within(bytes: &[u8], name: &Path, limits: LoadLimits) -> Result<Mesh> {
    count_obj_faces(bytes, name, limits)?;
    guard_parser(name, "OBJ", || obj_mesh(bytes, name))
}

/// An OBJ file with its `.mtl` materials (every `mtllib` read beside the OBJ and every
/// texture beside its `.mtl`, through `root`'s folder rule): one part per material, faces
/// without one drawn white. The `.mtl` maps onto glTF's material model as three.js's
/// MTLLoader reads it: `Kd` (sRGB) × `map_Kd` is the base colour, `d` (or `1 − Tr`) its
/// alpha (blended below 1), `Ks` (sRGB) and `Ns` the Blinn-Phong specular terms, `Ke` the
/// emissive colour, `map_Bump` / `bump` / `norm` a tangent-space normal map (what Blender
/// writes there). Other statements are warned about by name.
pub fn load_obj_model(
    bytes: &[u8],
    root: &AssetRoot,
    rel: &str,
    limits: LoadLimits,
) -> Result<LoadedModel> {
    let name = root.display_path(rel);
    count_obj_faces(bytes, &name, limits)?;
    guard_parser(&name, "OBJ", || obj_model(bytes, root, rel, &name, limits))
}

/// Refuses an OBJ whose face lines (a face of `n` corners is `n - 2` triangles) pass
/// `limits`, before it is parsed.
fn count_obj_faces(bytes: &[u8], name: &Path, limits: LoadLimits) -> Result<()> {
    let triangles: u64 = bytes
        .split(|&b| b == b'\n')
        .filter_map(|line| {
            let line = line.trim_ascii_start();
            let rest = line.strip_prefix(b"f")?;
            rest.first().is_some_and(u8::is_ascii_whitespace).then(|| {
                rest.split(u8::is_ascii_whitespace)
                    .filter(|t| !t.is_empty())
                    .count()
            })
        })
        .map(|corners| corners.saturating_sub(2) as u64)
        .sum();
    limits
        .check(3 * triangles, 3 * triangles, "its face lines")
        .map_err(|m| Error::asset(name, m))
}

fn obj_model(
    bytes: &[u8],
    root: &AssetRoot,
    rel: &str,
    name: &Path,
    limits: LoadLimits,
) -> Result<LoadedModel> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    // The first .mtl that cannot be read: the file is refused with it.
    let failure: std::cell::RefCell<Option<String>> = Default::default();
    let mtl_files: std::cell::RefCell<Vec<String>> = Default::default();
    let (models, materials) =
        tobj::load_obj_buf(&mut std::io::BufReader::new(bytes), &options, |mtl| {
            let path = mtl.to_string_lossy().into_owned();
            match root.read_beside(rel, &path) {
                Ok(text) => {
                    let folder = Path::new(rel).parent().unwrap_or(Path::new(""));
                    let mtl_rel = folder.join(path.replace('\\', "/"));
                    mtl_files
                        .borrow_mut()
                        .push(mtl_rel.to_string_lossy().into_owned());
                    tobj::load_mtl_buf(&mut std::io::BufReader::new(&text[..]))
                }
                Err(m) => {
                    failure.borrow_mut().get_or_insert(format!("mtllib {m}"));
                    Err(tobj::LoadError::OpenFileFailed)
                }
            }
        })
        .map_err(|e| Error::asset(name, format!("not a valid OBJ file: {e}")))?;
    if let Some(m) = failure.into_inner() {
        return Err(Error::asset(name, m));
    }
    let materials = materials.map_err(|e| Error::asset(name, format!("its .mtl: {e}")))?;
    // Textures name files beside the .mtl that names them (the first one's folder).
    let mtl_rel = mtl_files
        .into_inner()
        .first()
        .cloned()
        .unwrap_or_else(|| rel.to_string());
    let mut model = LoadedModel::default();
    let mut remaining = limits.image_bytes;
    let mut images: Vec<(String, ColorSpace, usize)> = Vec::new();
    let mut texture = |file: &str,
                       space: ColorSpace,
                       what: &str,
                       model: &mut LoadedModel|
     -> Result<ModelTexture> {
        // Options (`-bm 0.5`, `-s 2 2`) come before the file name, which is the last word.
        let words: Vec<&str> = file.split_whitespace().collect();
        let Some(path) = words.last() else {
            return Err(Error::asset(name, format!("{what}: no file name")));
        };
        if words.len() > 1 {
            model.warnings.push(format!(
                "{what}: the options {:?} are not read",
                words[..words.len() - 1].join(" ")
            ));
        }
        if let Some(&(_, _, i)) = images.iter().find(|(p, s, _)| p == path && *s == space) {
            return Ok(ModelTexture {
                image: i,
                sampler: SamplerOptions::default(),
                uv_set: 0,
            });
        }
        let bytes = root
            .read_beside(&mtl_rel, path)
            .map_err(|m| Error::asset(name, format!("{what}: {m}")))?;
        let shown = root.display_path(&mtl_rel).with_file_name(path);
        let mut image = super::gltf_file::decode_counted(&bytes, &shown, &mut remaining)?;
        image.color_space = space;
        model.images.push(image);
        images.push((path.to_string(), space, model.images.len() - 1));
        Ok(ModelTexture {
            image: model.images.len() - 1,
            sampler: SamplerOptions::default(),
            uv_set: 0,
        })
    };
    let srgb = |c: [f32; 3]| c.map(super::srgb_to_linear);
    for m in &materials {
        let what = format!("material {:?}", m.name);
        let diffuse = srgb(m.diffuse.unwrap_or([1.0; 3]));
        let alpha = m
            .dissolve
            .or_else(|| {
                m.unknown_param
                    .get("Tr")
                    .and_then(|t| t.trim().parse::<f32>().ok())
                    .map(|t| 1.0 - t)
            })
            .unwrap_or(1.0);
        let finite = diffuse.iter().chain(&[alpha]).all(|v| v.is_finite());
        if !finite || !(0.0..=1.0).contains(&alpha) {
            return Err(Error::asset(
                name,
                format!("{what}: Kd and d must be finite, d in 0..=1"),
            ));
        }
        let base_color_texture = match &m.diffuse_texture {
            Some(t) => Some(texture(
                t,
                ColorSpace::Srgb,
                &format!("{what} map_Kd"),
                &mut model,
            )?),
            None => None,
        };
        let normal_file = m
            .normal_texture
            .clone()
            .or_else(|| m.unknown_param.get("norm").cloned());
        let normal = match normal_file {
            Some(t) => Some((
                texture(
                    &t,
                    ColorSpace::Linear,
                    &format!("{what} normal map"),
                    &mut model,
                )?,
                1.0,
            )),
            None => None,
        };
        let specular = Vec3::from(srgb(m.specular.unwrap_or([0.0; 3])));
        let shininess = m.shininess.unwrap_or(32.0);
        let emissive = srgb(m.emissive.unwrap_or([0.0; 3]));
        if !specular.is_finite()
            || !shininess.is_finite()
            || !emissive.iter().all(|v| v.is_finite())
        {
            return Err(Error::asset(
                name,
                format!("{what}: Ks, Ns and Ke must be finite"),
            ));
        }
        let mut ignored: Vec<&str> = [
            (m.ambient.is_some(), "Ka"),
            (m.ambient_texture.is_some(), "map_Ka"),
            (m.specular_texture.is_some(), "map_Ks"),
            (m.shininess_texture.is_some(), "map_Ns"),
            (m.dissolve_texture.is_some(), "map_d"),
            (m.optical_density.is_some(), "Ni"),
            (m.illumination_model.is_some(), "illum"),
        ]
        .into_iter()
        .filter_map(|(present, key)| present.then_some(key))
        .collect();
        let mut unknown: Vec<&str> = m
            .unknown_param
            .keys()
            .map(String::as_str)
            .filter(|k| !["Tr", "norm"].contains(k))
            .collect();
        unknown.sort_unstable();
        ignored.extend(unknown);
        if !ignored.is_empty() {
            model
                .warnings
                .push(format!("{what}: {} not read", ignored.join(", ")));
        }
        model.materials.push(ModelMaterial {
            name: m.name.clone(),
            base_color: [diffuse[0], diffuse[1], diffuse[2], alpha],
            base_color_texture,
            phong: Some((specular, shininess)),
            normal,
            emissive,
            alpha: if alpha < 1.0 {
                AlphaMode::Blend
            } else {
                AlphaMode::Opaque
            },
            ..ModelMaterial::plain_white()
        });
    }
    // Parts by material, in first-use order; faces without one share the default.
    let mut parts: Vec<(Option<usize>, Mesh, bool)> = Vec::new();
    for m in &models {
        let key = m.mesh.material_id.filter(|&i| i < materials.len());
        let (mesh, has_normals) = obj_part(&m.mesh);
        match parts.iter_mut().find(|(k, _, _)| *k == key) {
            Some((_, part, normals)) => {
                super::mesh::append_mesh(part, &mesh);
                *normals &= has_normals;
            }
            None => parts.push((key, mesh, has_normals)),
        }
    }
    for (key, mesh, has_normals) in parts {
        let mesh = finish_mesh(mesh, name, has_normals, false)?;
        let material = match key {
            Some(i) => i,
            None => {
                model.materials.push(ModelMaterial::plain_white());
                model.materials.len() - 1
            }
        };
        model.parts.push(ModelPart::single(mesh, material));
    }
    if model.parts.is_empty() {
        return Err(Error::asset(
            name,
            "unusable mesh: the mesh has no triangles",
        ));
    }
    Ok(model)
}

/// One tobj mesh as mappa's (v flipped to mappa's top-down convention), and whether it had
/// its normals.
fn obj_part(m: &tobj::Mesh) -> (Mesh, bool) {
    let count = m.positions.len() / 3;
    let has_normals = m.normals.len() == count * 3;
    let mut mesh = Mesh::default();
    for i in 0..count {
        let normal = if has_normals {
            [m.normals[3 * i], m.normals[3 * i + 1], m.normals[3 * i + 2]]
        } else {
            [0.0, 1.0, 0.0]
        };
        let uv = if m.texcoords.len() == count * 2 {
            [m.texcoords[2 * i], 1.0 - m.texcoords[2 * i + 1]]
        } else {
            [0.0, 0.0]
        };
        mesh.vertices.push(Vertex {
            position: [
                m.positions[3 * i],
                m.positions[3 * i + 1],
                m.positions[3 * i + 2],
            ],
            normal,
            uv,
            tangent: [1.0, 0.0, 0.0, 1.0],
        });
    }
    mesh.indices.extend(&m.indices);
    (mesh, has_normals)
}

fn obj_mesh(bytes: &[u8], name: &Path) -> Result<Mesh> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, _materials) =
        tobj::load_obj_buf(&mut std::io::BufReader::new(bytes), &options, |_| {
            Err(tobj::LoadError::OpenFileFailed)
        })
        .map_err(|e| Error::asset(name, format!("not a valid OBJ file: {e}")))?;
    let mut mesh = Mesh::default();
    let mut has_normals = true;
    for model in &models {
        let (part, normals) = obj_part(&model.mesh);
        super::mesh::append_mesh(&mut mesh, &part);
        has_normals &= normals;
    }
    finish_mesh(mesh, name, has_normals, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    const QUAD_OBJ: &str =
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n";

    #[test]
    fn obj_quad_is_triangulated_with_computed_normals_and_flipped_v() {
        let m = load_obj(QUAD_OBJ.as_bytes(), Path::new("quad.obj")).unwrap();
        assert_eq!(m.triangle_count(), 2);
        for v in &m.vertices {
            assert!((glam::Vec3::from(v.normal) - glam::Vec3::Z).length() < 1e-6);
        }
        let bottom_left = m
            .vertices
            .iter()
            .find(|v| v.position == [0.0, 0.0, 0.0])
            .unwrap();
        assert_eq!(bottom_left.uv, [0.0, 1.0]);
    }

    #[test]
    fn obj_with_bad_index_is_an_error_naming_the_file() {
        let e = load_obj(b"v 0 0 0\nf 1 2 3\n", Path::new("broken.obj"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("broken.obj:"), "{e}");
    }
}
