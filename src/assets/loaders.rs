//! Mesh file loaders: Wavefront OBJ (tobj) and glTF 2.0 (gltf).

use std::path::Path;

use super::{AssetRoot, ColorSpace, Image, Mesh, Vertex};
use crate::error::{Error, Result};

/// Largest vertex count accepted from a file.
const MAX_FILE_VERTICES: usize = 16 << 20;

fn finish_mesh(mut mesh: Mesh, name: &Path, has_normals: bool, has_tangents: bool) -> Result<Mesh> {
    if mesh.vertices.len() > MAX_FILE_VERTICES {
        return Err(Error::asset(
            name,
            format!(
                "{} vertices is more than the {MAX_FILE_VERTICES} mappa accepts",
                mesh.vertices.len()
            ),
        ));
    }
    mesh.validate()
        .map_err(|e| Error::asset(name, format!("unusable mesh: {e}")))?;
    if !has_normals {
        mesh.compute_smooth_normals();
    }
    if !has_tangents {
        mesh.generate_tangents();
    }
    Ok(mesh)
}

/// Parses an OBJ file's bytes (all its objects merged into one mesh; `.mtl` files are
/// ignored: materials come from the scene). Missing normals are computed, tangents are
/// generated with MikkTSpace, and `v` is flipped to mappa's top-down convention.
pub fn load_obj(bytes: &[u8], name: &Path) -> Result<Mesh> {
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
        let m = &model.mesh;
        let count = m.positions.len() / 3;
        has_normals &= m.normals.len() == count * 3;
        let base = mesh.vertices.len() as u32;
        for i in 0..count {
            let normal = if m.normals.len() == count * 3 {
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
        mesh.indices.extend(m.indices.iter().map(|i| base + i));
    }
    finish_mesh(mesh, name, has_normals, false)
}

/// A glTF file's geometry (every mesh of the default scene, node transforms applied, merged)
/// and its first material's base colour.
#[derive(Debug, Clone)]
pub struct LoadedModel {
    /// The merged mesh.
    pub mesh: Mesh,
    /// `baseColorFactor` (linear RGBA).
    pub base_color: [f32; 4],
    /// `baseColorTexture`, when the material has one.
    pub base_color_texture: Option<Image>,
}

fn gltf_image(data: &gltf::image::Data, name: &Path) -> Result<Image> {
    use gltf::image::Format;
    let rgba: Vec<u8> = match data.format {
        Format::R8G8B8A8 => data.pixels.clone(),
        Format::R8G8B8 => data
            .pixels
            .chunks_exact(3)
            .flat_map(|c| [c[0], c[1], c[2], 255])
            .collect(),
        Format::R8 => data.pixels.iter().flat_map(|&v| [v, v, v, 255]).collect(),
        Format::R8G8 => data
            .pixels
            .chunks_exact(2)
            .flat_map(|c| [c[0], c[0], c[0], c[1]])
            .collect(),
        other => {
            return Err(Error::asset(
                name,
                format!("base colour texture format {other:?} is not supported (8-bit only)"),
            ));
        }
    };
    if rgba.len() != (data.width * data.height * 4) as usize {
        return Err(Error::asset(name, "base colour texture has the wrong size"));
    }
    Ok(Image::from_rgba8(
        data.width,
        data.height,
        rgba,
        ColorSpace::Srgb,
    ))
}

/// Parses a glTF 2.0 file (`.gltf` with its buffers, or `.glb`). External buffer and image
/// URIs resolve through `root` (so they obey the same folder rule as the scene's own paths);
/// `rel` is the file's path relative to `root`.
pub fn load_gltf(bytes: &[u8], root: &AssetRoot, rel: &str) -> Result<LoadedModel> {
    let name = root.display_path(rel);
    let bad = |e: gltf::Error| Error::asset(&name, format!("not a valid glTF 2.0 file: {e}"));
    let gltf = gltf::Gltf::from_slice(bytes).map_err(bad)?;
    let parent = Path::new(rel).parent().unwrap_or(Path::new(""));
    let mut uris = Vec::new();
    for b in gltf.document.buffers() {
        if let gltf::buffer::Source::Uri(uri) = b.source() {
            uris.push(uri.to_string());
        }
    }
    for img in gltf.document.images() {
        if let gltf::image::Source::Uri { uri, .. } = img.source() {
            uris.push(uri.to_string());
        }
    }
    for uri in uris.iter().filter(|u| !u.starts_with("data:")) {
        let inner = parent.join(uri);
        let inner = inner.to_string_lossy();
        root.resolve(&inner)
            .map_err(|m| Error::asset(&name, format!("external reference {uri:?}: {m}")))?;
        if root.dir().is_none() {
            return Err(Error::asset(
                &name,
                "built-in glTF files must be self-contained (.glb or data: URIs)",
            ));
        }
    }
    let base = root.dir().map(|d| d.join(parent));
    let gltf::Gltf { document, blob } = gltf;
    let buffers = gltf::import_buffers(&document, base.as_deref(), blob).map_err(bad)?;
    let images = gltf::import_images(&document, base.as_deref(), &buffers).map_err(bad)?;

    let mut mesh = Mesh::default();
    let mut has_normals = true;
    let mut has_tangents = true;
    let mut material = None;
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or_else(|| Error::asset(&name, "the glTF file has no scene"))?;
    let mut stack: Vec<(gltf::Node, glam::Mat4)> =
        scene.nodes().map(|n| (n, glam::Mat4::IDENTITY)).collect();
    while let Some((node, parent_tf)) = stack.pop() {
        let tf = parent_tf * glam::Mat4::from_cols_array_2d(&node.transform().matrix());
        let normal_tf = glam::Mat3::from_mat4(tf).inverse().transpose();
        for child in node.children() {
            stack.push((child, tf));
        }
        let Some(gmesh) = node.mesh() else { continue };
        for prim in gmesh.primitives() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                return Err(Error::asset(
                    &name,
                    format!(
                        "primitive mode {:?} is not supported (triangles only)",
                        prim.mode()
                    ),
                ));
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let positions: Vec<[f32; 3]> = reader
                .read_positions()
                .ok_or_else(|| Error::asset(&name, "a primitive has no POSITION attribute"))?
                .collect();
            let normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(|n| n.collect());
            let tangents: Option<Vec<[f32; 4]>> = reader.read_tangents().map(|t| t.collect());
            let uvs: Option<Vec<[f32; 2]>> =
                reader.read_tex_coords(0).map(|t| t.into_f32().collect());
            has_normals &= normals.as_ref().is_some_and(|n| n.len() == positions.len());
            has_tangents &= tangents
                .as_ref()
                .is_some_and(|t| t.len() == positions.len());
            let base = mesh.vertices.len() as u32;
            for (i, p) in positions.iter().enumerate() {
                let n = normals
                    .as_ref()
                    .and_then(|n| n.get(i))
                    .copied()
                    .unwrap_or([0.0, 1.0, 0.0]);
                let t = tangents
                    .as_ref()
                    .and_then(|t| t.get(i))
                    .copied()
                    .unwrap_or([1.0, 0.0, 0.0, 1.0]);
                let t3 = glam::Mat3::from_mat4(tf) * glam::Vec3::new(t[0], t[1], t[2]);
                mesh.vertices.push(Vertex {
                    position: tf.transform_point3(glam::Vec3::from(*p)).into(),
                    normal: (normal_tf * glam::Vec3::from(n))
                        .normalize_or(glam::Vec3::Y)
                        .into(),
                    uv: uvs
                        .as_ref()
                        .and_then(|u| u.get(i))
                        .copied()
                        .unwrap_or([0.0, 0.0]),
                    tangent: t3.normalize_or(glam::Vec3::X).extend(t[3]).into(),
                });
            }
            match reader.read_indices() {
                Some(idx) => mesh.indices.extend(idx.into_u32().map(|i| base + i)),
                None => mesh.indices.extend(base..base + positions.len() as u32),
            }
            material.get_or_insert(prim.material());
        }
    }
    let mesh = finish_mesh(mesh, &name, has_normals, has_tangents)?;
    let (base_color, base_color_texture) = match material {
        Some(m) => {
            let pbr = m.pbr_metallic_roughness();
            let texture = match pbr.base_color_texture() {
                Some(info) => {
                    let index = info.texture().source().index();
                    let data = images
                        .get(index)
                        .ok_or_else(|| Error::asset(&name, "base colour image is missing"))?;
                    Some(gltf_image(data, &name)?)
                }
                None => None,
            };
            (pbr.base_color_factor(), texture)
        }
        None => ([1.0; 4], None),
    };
    Ok(LoadedModel {
        mesh,
        base_color,
        base_color_texture,
    })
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

    #[test]
    fn garbage_is_not_a_gltf() {
        let root = AssetRoot::Embedded(&[]);
        let e = load_gltf(b"{ not json", &root, "x.gltf")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.gltf") && e.contains("glTF"), "{e}");
    }
}
