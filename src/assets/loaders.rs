//! Mesh file loaders: Wavefront OBJ (tobj) and glTF 2.0 (gltf).

use std::path::{Path, PathBuf};

use super::{AssetRoot, ColorSpace, Image, Mesh, Vertex, guard_parser};
use crate::error::{Error, Result};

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
    fn check(&self, vertices: u64, indices: u64, counted: &str) -> std::result::Result<(), String> {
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

fn finish_mesh(mut mesh: Mesh, name: &Path, has_normals: bool, has_tangents: bool) -> Result<Mesh> {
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

/// Parses an OBJ file's bytes (all its objects merged into one mesh; `.mtl` files are
/// ignored: materials come from the scene). Missing normals are computed, tangents are
/// generated with MikkTSpace, and `v` is flipped to mappa's top-down convention.
pub fn load_obj(bytes: &[u8], name: &Path) -> Result<Mesh> {
    load_obj_within(bytes, name, LoadLimits::default())
}

/// [`load_obj`] within `limits`: the face lines are counted (a face of `n` corners is
/// `n - 2` triangles) and refused past the limits before the file is parsed.
pub fn load_obj_within(bytes: &[u8], name: &Path, limits: LoadLimits) -> Result<Mesh> {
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
        .map_err(|m| Error::asset(name, m))?;
    guard_parser(name, "OBJ", || obj_mesh(bytes, name))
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

/// Parses a glTF 2.0 file (`.gltf` with its buffers, or `.glb`). Every buffer and image URI
/// is read through [`AssetRoot::read_uri`] (so it obeys the scene's folder rule); `rel` is
/// the file's path relative to `root`. Accessors are checked against their views and
/// buffers and their component types against the glTF specification before any is read;
/// the node graph must be a forest (a node reached twice is an error, so cycles end).
pub fn load_gltf(bytes: &[u8], root: &AssetRoot, rel: &str) -> Result<LoadedModel> {
    load_gltf_within(bytes, root, rel, LoadLimits::default())
}

/// [`load_gltf`] within `limits`: the vertex and index counts of every primitive times the
/// nodes that instance it are summed from the accessors' declared counts and refused past
/// the limits before any element is read; images decode within `limits.image_bytes`.
pub fn load_gltf_within(
    bytes: &[u8],
    root: &AssetRoot,
    rel: &str,
    limits: LoadLimits,
) -> Result<LoadedModel> {
    let name = root.display_path(rel);
    guard_parser(&name, "glTF", || {
        gltf_model(bytes, root, rel, &name, limits)
    })
}

/// The vertex and index counts the default scene's node trees declare: each node with a
/// mesh counts that mesh's primitives once more. `None` when a node is reached twice (the
/// walk itself reports that).
fn declared_gltf_size(document: &gltf::Document) -> Option<(u64, u64)> {
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())?;
    let mut reached = vec![false; document.nodes().len()];
    let mut stack: Vec<gltf::Node> = scene.nodes().collect();
    let (mut vertices, mut indices) = (0u64, 0u64);
    while let Some(node) = stack.pop() {
        if std::mem::replace(reached.get_mut(node.index())?, true) {
            return None;
        }
        stack.extend(node.children());
        for prim in node.mesh().iter().flat_map(|m| m.primitives()) {
            let count = |s| prim.get(&s).map_or(0, |a: gltf::Accessor| a.count() as u64);
            let v = count(gltf::Semantic::Positions);
            vertices = vertices.saturating_add(v);
            indices = indices.saturating_add(prim.indices().map_or(v, |a| a.count() as u64));
        }
    }
    Some((vertices, indices))
}

fn gltf_model(
    bytes: &[u8],
    root: &AssetRoot,
    rel: &str,
    name: &Path,
    limits: LoadLimits,
) -> Result<LoadedModel> {
    let err = |m: String| Error::asset(name, m);
    let gltf::Gltf { document, mut blob } = gltf::Gltf::from_slice_without_validation(bytes)
        .map_err(|e| err(format!("not a valid glTF 2.0 file: {e}")))?;
    validate_gltf(document.as_json())
        .map_err(|m| err(format!("not a valid glTF 2.0 file: {m}")))?;
    if let Some((vertices, indices)) = declared_gltf_size(&document) {
        limits
            .check(
                vertices,
                indices,
                "its accessors, times the nodes that use them,",
            )
            .map_err(err)?;
    }
    let mut buffers: Vec<Vec<u8>> = Vec::new();
    for b in document.buffers() {
        let data = match b.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                err(format!(
                    "buffer {} names the GLB binary chunk, which the file does not have",
                    b.index()
                ))
            })?,
            gltf::buffer::Source::Uri(uri) => root
                .read_uri(rel, uri)
                .map_err(|m| err(format!("buffer {}: {m}", b.index())))?,
        };
        if data.len() < b.length() {
            return Err(err(format!(
                "buffer {} holds {} bytes, fewer than its byteLength {}",
                b.index(),
                data.len(),
                b.length()
            )));
        }
        buffers.push(data);
    }

    let mut mesh = Mesh::default();
    let mut has_normals = true;
    let mut has_tangents = true;
    let mut material = None;
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or_else(|| err("the glTF file has no scene".into()))?;
    let mut reached = vec![false; document.nodes().len()];
    let mut stack: Vec<(gltf::Node, glam::Mat4)> =
        scene.nodes().map(|n| (n, glam::Mat4::IDENTITY)).collect();
    while let Some((node, parent_tf)) = stack.pop() {
        if std::mem::replace(&mut reached[node.index()], true) {
            return Err(err(format!(
                "node {} is reached twice in the node hierarchy (a cycle, or a child of two \
                 parents); expected the nodes to form trees",
                node.index()
            )));
        }
        let tf = parent_tf * glam::Mat4::from_cols_array_2d(&node.transform().matrix());
        let normal_tf = glam::Mat3::from_mat4(tf).inverse().transpose();
        for child in node.children() {
            stack.push((child, tf));
        }
        let Some(gmesh) = node.mesh() else { continue };
        for prim in gmesh.primitives() {
            let at = format!("mesh {} primitive {}", gmesh.index(), prim.index());
            if prim.mode() != gltf::mesh::Mode::Triangles {
                return Err(err(format!(
                    "{at}: mode {:?} is not supported (triangles only)",
                    prim.mode()
                )));
            }
            let position = prim
                .get(&gltf::Semantic::Positions)
                .ok_or_else(|| err(format!("{at} has no POSITION attribute")))?;
            let checks = [
                (
                    Some(position),
                    "POSITION",
                    FLOAT_ONLY,
                    gltf::accessor::Dimensions::Vec3,
                ),
                (
                    prim.get(&gltf::Semantic::Normals),
                    "NORMAL",
                    FLOAT_ONLY,
                    gltf::accessor::Dimensions::Vec3,
                ),
                (
                    prim.get(&gltf::Semantic::Tangents),
                    "TANGENT",
                    FLOAT_ONLY,
                    gltf::accessor::Dimensions::Vec4,
                ),
                (
                    prim.get(&gltf::Semantic::TexCoords(0)),
                    "TEXCOORD_0",
                    TEXCOORD_TYPES,
                    gltf::accessor::Dimensions::Vec2,
                ),
                (
                    prim.indices(),
                    "indices",
                    INDEX_TYPES,
                    gltf::accessor::Dimensions::Scalar,
                ),
            ];
            for (accessor, what, types, dims) in checks {
                if let Some(a) = accessor {
                    check_accessor(&a, &buffers, types, dims)
                        .map_err(|m| err(format!("{at}: {what} accessor {}: {m}", a.index())))?;
                }
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
            let positions: Vec<[f32; 3]> = reader
                .read_positions()
                .ok_or_else(|| err(format!("{at}: POSITION cannot be read")))?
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
            let count = positions.len() as u32;
            match reader.read_indices() {
                Some(idx) => {
                    for i in idx.into_u32() {
                        if i >= count {
                            return Err(err(format!(
                                "{at}: index {i} is out of range (the primitive has {count} vertices)"
                            )));
                        }
                        mesh.indices.push(base + i);
                    }
                }
                None => mesh.indices.extend(base..base + count),
            }
            material.get_or_insert(prim.material());
        }
    }
    let mesh = finish_mesh(mesh, name, has_normals, has_tangents)?;
    let (base_color, base_color_texture) = match material {
        Some(m) => {
            let pbr = m.pbr_metallic_roughness();
            let texture = match pbr.base_color_texture() {
                Some(info) => Some(gltf_image(
                    &document,
                    &info.texture().source(),
                    &buffers,
                    root,
                    rel,
                    name,
                    limits.image_bytes,
                )?),
                None => None,
            };
            let factor = pbr.base_color_factor();
            // glTF 2.0: each component of baseColorFactor is in [0, 1].
            if !factor.iter().all(|c| (0.0..=1.0).contains(c)) {
                return Err(err(format!(
                    "material {}: baseColorFactor {factor:?} is out of range; the glTF \
                     specification expects each component in 0..=1",
                    m.index().map_or("(default)".to_string(), |i| i.to_string())
                )));
            }
            (factor, texture)
        }
        None => ([1.0; 4], None),
    };
    Ok(LoadedModel {
        mesh,
        base_color,
        base_color_texture,
    })
}

use gltf::accessor::{DataType, Dimensions};

/// The glTF crate's validation, after the one check it relies on without making it:
/// `gltf-json` reads each primitive's POSITION accessor by index before it checks that the
/// index exists (a panic on `"POSITION": 99`).
fn validate_gltf(root: &gltf::json::Root) -> std::result::Result<(), String> {
    use gltf::json::validation::Validate;
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for index in prim.attributes.values() {
                if index.value() >= root.accessors.len() {
                    return Err(format!(
                        "meshes[{m}].primitives[{p}] names accessor {}, but the file has {}",
                        index.value(),
                        root.accessors.len()
                    ));
                }
            }
        }
    }
    let mut first = None;
    root.validate(root, gltf::json::Path::new, &mut |path, error| {
        first.get_or_insert_with(|| format!("{}: {error}", path()));
    });
    first.map_or(Ok(()), Err)
}

/// Component types the glTF 2.0 specification allows per attribute (without extensions):
/// positions, normals and tangents are floats; texture coordinates floats or normalised
/// unsigned bytes/shorts; indices unsigned integers.
const FLOAT_ONLY: &[(DataType, bool)] = &[(DataType::F32, false)];
const TEXCOORD_TYPES: &[(DataType, bool)] = &[
    (DataType::F32, false),
    (DataType::U8, true),
    (DataType::U16, true),
];
const INDEX_TYPES: &[(DataType, bool)] = &[
    (DataType::U8, false),
    (DataType::U16, false),
    (DataType::U32, false),
];

/// Checks that an accessor's elements lie inside its buffer view and the view inside its
/// buffer, and that its type is one the specification allows for its use.
fn check_accessor(
    a: &gltf::Accessor,
    buffers: &[Vec<u8>],
    types: &[(DataType, bool)],
    dims: Dimensions,
) -> std::result::Result<(), String> {
    if a.sparse().is_some() {
        return Err("sparse accessors are not supported".into());
    }
    if !types.contains(&(a.data_type(), a.normalized())) || a.dimensions() != dims {
        return Err(format!(
            "{:?} {:?}{} is not allowed here; expected {dims:?} of {}",
            a.dimensions(),
            a.data_type(),
            if a.normalized() { " (normalized)" } else { "" },
            types
                .iter()
                .map(|(t, n)| format!("{t:?}{}", if *n { " normalized" } else { "" }))
                .collect::<Vec<_>>()
                .join(" or ")
        ));
    }
    let view = a
        .view()
        .ok_or("has no bufferView (all-zero accessors are not supported)")?;
    let buffer_len = buffers.get(view.buffer().index()).map_or(0, Vec::len);
    let view_end = view.offset().checked_add(view.length());
    if view_end.is_none_or(|end| end > buffer_len) {
        return Err(format!(
            "its bufferView {} (offset {}, byteLength {}) does not fit its buffer of {buffer_len} bytes",
            view.index(),
            view.offset(),
            view.length()
        ));
    }
    let element = a.size();
    let stride = view.stride().unwrap_or(element);
    if stride < element {
        return Err(format!(
            "byteStride {stride} is smaller than its {element}-byte elements"
        ));
    }
    // The specification requires count >= 1 (the glTF crate's reader underflows on 0).
    if a.count() == 0 {
        return Err("count is 0; expected at least 1 element".into());
    }
    {
        let end = (a.count() - 1)
            .checked_mul(stride)
            .and_then(|n| n.checked_add(a.offset()))
            .and_then(|n| n.checked_add(element));
        if end.is_none_or(|end| end > view.length()) {
            return Err(format!(
                "{} elements of {element} bytes (stride {stride}, offset {}) do not fit its \
                 bufferView {} of {} bytes",
                a.count(),
                a.offset(),
                view.index(),
                view.length()
            ));
        }
    }
    Ok(())
}

/// Decodes the image a glTF texture names: embedded in a buffer view, a data: URI, or a
/// file next to the glTF file.
fn gltf_image(
    document: &gltf::Document,
    image: &gltf::Image,
    buffers: &[Vec<u8>],
    root: &AssetRoot,
    rel: &str,
    name: &Path,
    max_bytes: u64,
) -> Result<Image> {
    let label = format!("image {}", image.index());
    // `Image::source` unwraps these two, which the file may lack.
    let json = document
        .as_json()
        .images
        .get(image.index())
        .ok_or_else(|| Error::asset(name, format!("{label} does not exist")))?;
    if json.buffer_view.is_some() && json.mime_type.is_none() {
        return Err(Error::asset(
            name,
            format!(
                "{label} is in a bufferView but has no mimeType; expected image/png or image/jpeg"
            ),
        ));
    }
    if json.buffer_view.is_none() && json.uri.is_none() {
        return Err(Error::asset(
            name,
            format!("{label} has neither a bufferView nor a uri"),
        ));
    }
    let bytes = match image.source() {
        gltf::image::Source::View { view, .. } => {
            let data = buffers
                .get(view.buffer().index())
                .map_or(&[][..], |d| &d[..]);
            let range = view.offset()..view.offset().saturating_add(view.length());
            data.get(range)
                .ok_or_else(|| {
                    Error::asset(
                        name,
                        format!(
                            "{label}: its bufferView {} does not fit its buffer",
                            view.index()
                        ),
                    )
                })?
                .to_vec()
        }
        gltf::image::Source::Uri { uri, .. } => root
            .read_uri(rel, uri)
            .map_err(|m| Error::asset(name, format!("{label}: {m}")))?,
    };
    let shown = PathBuf::from(format!("{} ({label})", name.display()));
    Image::decode_within(&bytes, &shown, ColorSpace::Srgb, max_bytes)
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
