//! glTF 2.0 files (the `gltf` crate parses; mappa checks what the crate relies on and turns
//! the default scene into [`LoadedModel`] parts, materials, images, cameras and lights).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat3, Mat4, Vec3};
use gltf::accessor::{DataType, Dimensions};

use super::loaders::{LoadLimits, finish_mesh};
use super::model::{
    AlphaMode, LoadedModel, ModelCamera, ModelMaterial, ModelPart, ModelTexture, UvTransform,
};
use super::{AssetRoot, ColorSpace, Image, Mesh, Vertex, guard_parser};
use crate::error::{Error, Result};
use crate::gpu::{SamplerOptions, TextureFilter, TextureWrap};
use crate::math::{Camera, Light, Projection};

/// The extensions mappa reads. Any other in `extensionsRequired` refuses the file; any
/// other in `extensionsUsed` is one warning.
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    "EXT_mesh_gpu_instancing",
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_unlit",
    "KHR_mesh_quantization",
    "KHR_texture_transform",
];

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
/// the limits before any element is read; the images' decoded sizes, read from their
/// headers, are held to `limits.image_bytes` together before any is decoded.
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
        // EXT_mesh_gpu_instancing: every instance is the mesh once more.
        let copies = instancing_accessors(&node)
            .ok()
            .flatten()
            .and_then(|a| a.iter().flatten().next().copied())
            .and_then(|i| document.accessors().nth(i))
            .map_or(1, |a| a.count() as u64);
        for prim in node.mesh().iter().flat_map(|m| m.primitives()) {
            let count = |s| prim.get(&s).map_or(0, |a: gltf::Accessor| a.count() as u64);
            let v = count(gltf::Semantic::Positions);
            vertices = vertices.saturating_add(v.saturating_mul(copies));
            let i = prim.indices().map_or(v, |a| a.count() as u64);
            indices = indices.saturating_add(i.saturating_mul(copies));
        }
    }
    Some((vertices, indices))
}

/// Refuses `extensionsRequired` entries mappa cannot draw, by name, and lists each
/// `extensionsUsed` entry it ignores.
fn check_extensions(root: &gltf::json::Root) -> std::result::Result<Vec<String>, String> {
    if let Some(ext) = root
        .extensions_required
        .iter()
        .find(|e| !SUPPORTED_EXTENSIONS.contains(&e.as_str()))
    {
        return Err(format!(
            "extensionsRequired names {ext}, which mappa does not support (it reads {})",
            SUPPORTED_EXTENSIONS.join(", ")
        ));
    }
    Ok(root
        .extensions_used
        .iter()
        .filter(|e| !SUPPORTED_EXTENSIONS.contains(&e.as_str()))
        .map(|e| format!("extensionsUsed: {e} is not supported; what it adds is ignored"))
        .collect())
}

/// The primitives of one part while they are gathered.
#[derive(Default)]
struct PartBuilder {
    mesh: Mesh,
    instances: Vec<Mat4>,
}

/// What a part gathers: the primitives of one glTF material (`None`: the default
/// material), and, for an instanced node, that node and whether its instances mirror.
type PartKey = (Option<usize>, Option<(usize, bool)>);

/// The part gathering `key`, made when it is first used.
fn part_of(parts: &mut Vec<(PartKey, PartBuilder)>, key: PartKey) -> &mut PartBuilder {
    let i = match parts.iter().position(|(k, _)| *k == key) {
        Some(i) => i,
        None => {
            parts.push((key, PartBuilder::default()));
            parts.len() - 1
        }
    };
    &mut parts[i].1
}

/// The mirror that makes a mirroring instance transform `m` a turning one: `m · MIRROR`
/// has a positive determinant, and `MIRROR` applied to the mesh (winding and tangent
/// handedness reversed with it) gives back `m`'s image of it.
const MIRROR: Mat4 = Mat4::from_cols(
    glam::Vec4::NEG_X,
    glam::Vec4::Y,
    glam::Vec4::Z,
    glam::Vec4::W,
);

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
    let mut warnings = check_extensions(document.as_json()).map_err(err)?;
    let quantized = document
        .extensions_used()
        .any(|e| e == "KHR_mesh_quantization");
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
    if document.animations().next().is_some() {
        warnings.push(format!(
            "{} animation(s): not played; the scene is shown as it is at rest",
            document.animations().count()
        ));
    }

    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or_else(|| err("the glTF file has no scene".into()))?;
    // Parts in first-use order.
    let mut parts: Vec<(PartKey, PartBuilder)> = Vec::new();
    // Instances left out for a zero scale, by node.
    let mut flat_instances: Vec<usize> = Vec::new();
    let mut cameras = Vec::new();
    let mut lights = Vec::new();
    let mut skinned = false;
    // Nodes with meshes whose transform has a zero scale.
    let mut flattened: Vec<usize> = Vec::new();
    // Each primitive in its mesh's coordinates, finished (normals, tangents), by
    // (mesh, primitive).
    let mut finished: HashMap<(usize, usize), Mesh> = HashMap::new();
    let mut morphed = false;
    let mut ignored_attributes: Vec<String> = Vec::new();
    let mut reached = vec![false; document.nodes().len()];
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    stack.reverse();
    while let Some((node, parent_tf)) = stack.pop() {
        if std::mem::replace(&mut reached[node.index()], true) {
            return Err(err(format!(
                "node {} is reached twice in the node hierarchy (a cycle, or a child of two \
                 parents); expected the nodes to form trees",
                node.index()
            )));
        }
        let tf = parent_tf * Mat4::from_cols_array_2d(&node.transform().matrix());
        if !tf.is_finite() {
            return Err(err(format!(
                "node {}: its transform (with its parents') is not finite",
                node.index()
            )));
        }
        let children: Vec<_> = node.children().map(|c| (c, tf)).collect();
        stack.extend(children.into_iter().rev());
        skinned |= node.skin().is_some();
        let instances = instance_transforms(&node, &document, &buffers).map_err(|m| {
            err(format!(
                "node {}: EXT_mesh_gpu_instancing: {m}",
                node.index()
            ))
        })?;
        if let Some(c) = node.camera() {
            cameras.push(model_camera(&c, tf).map_err(err)?);
        }
        if let Some(l) = node.light() {
            // The extension's ranges (colour 0..=1, intensity >= 0), intensity held to
            // what the shading's f32 arithmetic stays finite with.
            let (color, intensity) = (l.color(), l.intensity());
            if !color.iter().all(|c| (0.0..=1.0).contains(c))
                || !(0.0..=MAX_LIGHT_INTENSITY).contains(&intensity)
            {
                return Err(err(format!(
                    "light {}: color {color:?} and intensity {intensity} are out of range; \
                     expected each colour component in 0..=1 and an intensity in \
                     0..={MAX_LIGHT_INTENSITY}",
                    l.index()
                )));
            }
            // The specification's range is above 0; a light of type directional ignores it.
            if let Some(range) = l.range()
                && !(range > 0.0 && range.is_finite())
            {
                return Err(err(format!(
                    "light {}: range {range} is out of range; expected a distance above 0",
                    l.index()
                )));
            }
            lights.push(model_light(&l, tf));
        }
        let Some(gmesh) = node.mesh() else { continue };
        // A zero scale (a way files hide a node) leaves no area to draw and no normal
        // matrix: the node's mesh is skipped, and said.
        if Mat3::from_mat4(tf).determinant().abs() < 1e-30 {
            flattened.push(node.index());
            continue;
        }
        for prim in gmesh.primitives() {
            let at = format!("mesh {} primitive {}", gmesh.index(), prim.index());
            morphed |= prim.morph_targets().next().is_some();
            for (semantic, _) in prim.attributes() {
                use gltf::Semantic::*;
                let ignored = match semantic {
                    Positions | Normals | Tangents | TexCoords(0 | 1) | Colors(0) => None,
                    Colors(n) => Some(format!("COLOR_{n}")),
                    TexCoords(n) => Some(format!("TEXCOORD_{n}")),
                    Joints(_) | Weights(_) => None,
                    #[allow(unreachable_patterns)]
                    other => Some(format!("{other:?}")),
                };
                if let Some(a) = ignored
                    && !ignored_attributes.contains(&a)
                {
                    ignored_attributes.push(a);
                }
            }
            // A mesh that several nodes instance is read and finished once.
            let mesh = match finished.entry((gmesh.index(), prim.index())) {
                std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
                std::collections::hash_map::Entry::Vacant(e) => {
                    let (mesh, normals, tangents) =
                        primitive_mesh(&prim, &buffers, &at, quantized).map_err(err)?;
                    let mesh = finish_mesh(mesh, name, normals, tangents)
                        .map_err(|e| err(format!("{at}: {}", message_of(&e, name))))?;
                    e.insert(mesh)
                }
            };
            let material = prim.material().index();
            let Some(list) = &instances else {
                append_transformed(&mut part_of(&mut parts, (material, None)).mesh, mesh, tf);
                continue;
            };
            // EXT_mesh_gpu_instancing: the mesh once (twice if some instances mirror),
            // drawn once per instance.
            let placed: Vec<Mat4> = list.iter().map(|i| tf * *i).collect();
            let det = |m: &Mat4| Mat3::from_mat4(*m).determinant();
            if placed.iter().any(|m| det(m).abs() < 1e-30)
                && !flat_instances.contains(&node.index())
            {
                flat_instances.push(node.index());
            }
            for mirrored in [false, true] {
                let chosen: Vec<Mat4> = placed
                    .iter()
                    .filter(|m| det(m).abs() >= 1e-30 && (det(m) < 0.0) == mirrored)
                    .map(|m| if mirrored { *m * MIRROR } else { *m })
                    .collect();
                if chosen.is_empty() {
                    continue;
                }
                let part = part_of(&mut parts, (material, Some((node.index(), mirrored))));
                let own = if mirrored { MIRROR } else { Mat4::IDENTITY };
                append_transformed(&mut part.mesh, mesh, own);
                part.instances = chosen;
            }
        }
    }
    if !flat_instances.is_empty() {
        warnings.push(format!(
            "nodes {flat_instances:?}: EXT_mesh_gpu_instancing instances with a zero scale \
             are not drawn"
        ));
    }
    if !flattened.is_empty() {
        if parts.is_empty() {
            return Err(err(format!(
                "unusable mesh: every mesh is under a node with a zero scale (nodes {:?}), so \
                 all of its triangles are degenerate; expected a node transform that keeps \
                 an area",
                flattened
            )));
        }
        warnings.push(format!(
            "nodes {flattened:?} have a zero scale: their meshes are not drawn"
        ));
    }
    if skinned {
        warnings.push("skins are not supported; skinned meshes are shown at rest".into());
    }
    if morphed {
        warnings.push("morph targets are not supported; meshes are shown without them".into());
    }
    if !ignored_attributes.is_empty() {
        warnings.push(format!(
            "vertex attributes {} are not read (mappa reads POSITION, NORMAL, TANGENT, \
             TEXCOORD_0, TEXCOORD_1 and COLOR_0)",
            ignored_attributes.join(", ")
        ));
    }

    // Materials, with the images they use decoded once each.
    let mut images = ImageSet {
        document: &document,
        buffers: &buffers,
        root,
        rel,
        name,
        remaining: limits.image_bytes,
        slots: Vec::new(),
        index: HashMap::new(),
        warnings: &mut warnings,
    };
    let mut materials = Vec::new();
    let mut model_parts = Vec::new();
    // Each glTF material once, however many parts use it.
    let mut made: Vec<Option<usize>> = Vec::new();
    for ((key, _), part) in parts {
        let material = match made.iter().position(|k| *k == key) {
            Some(i) => i,
            None => {
                materials.push(match key.and_then(|i| document.materials().nth(i)) {
                    Some(m) => model_material(&m, &mut images)?,
                    None => ModelMaterial::default(),
                });
                made.push(key);
                materials.len() - 1
            }
        };
        model_parts.push(ModelPart {
            mesh: part.mesh,
            material,
            instances: part.instances,
        });
    }
    let decoded = images.decode_all()?;
    Ok(LoadedModel {
        parts: model_parts,
        materials,
        images: decoded,
        cameras,
        lights,
        warnings,
    })
}

/// The accessor indices of a node's `EXT_mesh_gpu_instancing` attributes (TRANSLATION,
/// ROTATION, SCALE), `None` without the extension.
fn instancing_accessors(
    node: &gltf::Node,
) -> std::result::Result<Option<[Option<usize>; 3]>, String> {
    let Some(ext) = node
        .extensions()
        .and_then(|e| e.get("EXT_mesh_gpu_instancing"))
    else {
        return Ok(None);
    };
    let attributes = ext
        .get("attributes")
        .and_then(|a| a.as_object())
        .ok_or("expected an `attributes` object")?;
    let mut out = [None; 3];
    for (k, name) in ["TRANSLATION", "ROTATION", "SCALE"].iter().enumerate() {
        if let Some(v) = attributes.get(*name) {
            let index = v
                .as_u64()
                .ok_or_else(|| format!("{name} must be an accessor index"))?;
            out[k] = Some(usize::try_from(index).map_err(|_| format!("{name}: no such accessor"))?);
        }
    }
    if let Some(other) = attributes
        .keys()
        .find(|k| !["TRANSLATION", "ROTATION", "SCALE"].contains(&k.as_str()))
    {
        return Err(format!(
            "attribute {other} is not one the extension defines"
        ));
    }
    Ok(Some(out))
}

/// The instance transforms `T · R · S` of a node with `EXT_mesh_gpu_instancing` (each
/// attribute a float accessor, all of one count), `None` without it.
fn instance_transforms(
    node: &gltf::Node,
    document: &gltf::Document,
    buffers: &[Vec<u8>],
) -> std::result::Result<Option<Vec<Mat4>>, String> {
    let Some(indices) = instancing_accessors(node)? else {
        return Ok(None);
    };
    let dims = [Dimensions::Vec3, Dimensions::Vec4, Dimensions::Vec3];
    let mut columns: [Option<Vec<[f32; 4]>>; 3] = [None, None, None];
    let mut count = None;
    for (k, index) in indices.iter().enumerate() {
        let Some(i) = *index else { continue };
        let a = document
            .accessors()
            .nth(i)
            .ok_or_else(|| format!("accessor {i} does not exist"))?;
        check_accessor(&a, buffers, FLOAT_ONLY, dims[k])
            .map_err(|m| format!("accessor {i}: {m}"))?;
        if count.is_some_and(|c| c != a.count()) {
            return Err("its attributes have different counts".into());
        }
        count = Some(a.count());
        let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| &d[..]);
        let values: Vec<[f32; 4]> = if k == 1 {
            gltf::accessor::Iter::<[f32; 4]>::new(a, get)
                .ok_or("cannot be read")?
                .collect()
        } else {
            gltf::accessor::Iter::<[f32; 3]>::new(a, get)
                .ok_or("cannot be read")?
                .map(|[x, y, z]| [x, y, z, 0.0])
                .collect()
        };
        columns[k] = Some(values);
    }
    let Some(count) = count else {
        return Err("it names no attribute".into());
    };
    let at = |k: usize, i: usize, default: [f32; 4]| {
        columns[k]
            .as_ref()
            .and_then(|c| c.get(i))
            .copied()
            .unwrap_or(default)
    };
    let transforms: Vec<Mat4> = (0..count)
        .map(|i| {
            let t = at(0, i, [0.0; 4]);
            let r = at(1, i, [0.0, 0.0, 0.0, 1.0]);
            let s = at(2, i, [1.0, 1.0, 1.0, 0.0]);
            Mat4::from_scale_rotation_translation(
                Vec3::new(s[0], s[1], s[2]),
                glam::Quat::from_array(r).normalize(),
                Vec3::new(t[0], t[1], t[2]),
            )
        })
        .collect();
    if transforms.iter().any(|m| !m.is_finite()) {
        return Err("an instance transform is not finite".into());
    }
    Ok(Some(transforms))
}

/// An asset error's message without the file name it starts with.
fn message_of(e: &Error, name: &Path) -> String {
    match e {
        Error::Asset { message, .. } => message.clone(),
        other => {
            let text = other.to_string();
            let prefix = format!("{}: ", name.display());
            text.strip_prefix(&prefix).unwrap_or(&text).to_string()
        }
    }
}

/// Appends `mesh` to `part` with the node transform `tf` applied: positions by `tf`,
/// normals by its inverse transpose, tangents by its upper 3×3. A transform that mirrors
/// (negative determinant) reverses the triangles' winding, as the glTF specification
/// says, and the tangents' handedness with it, so the bitangent `w (n × t)` keeps
/// pointing where the file's frame did.
fn append_transformed(part: &mut Mesh, mesh: &Mesh, tf: Mat4) {
    let linear = Mat3::from_mat4(tf);
    let mirrored = linear.determinant() < 0.0;
    let normal_tf = linear.inverse().transpose();
    let mut moved = Mesh {
        extra: mesh.extra.clone(),
        ..Mesh::default()
    };
    moved.vertices.extend(mesh.vertices.iter().map(|v| {
        let t = linear * Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
        let w = if mirrored {
            -v.tangent[3]
        } else {
            v.tangent[3]
        };
        Vertex {
            position: tf.transform_point3(Vec3::from(v.position)).into(),
            normal: (normal_tf * Vec3::from(v.normal))
                .normalize_or(Vec3::Y)
                .into(),
            uv: v.uv,
            tangent: t.normalize_or(Vec3::X).extend(w).into(),
        }
    }));
    for tri in mesh.indices.chunks_exact(3) {
        let order = if mirrored {
            [tri[0], tri[2], tri[1]]
        } else {
            [tri[0], tri[1], tri[2]]
        };
        moved.indices.extend(order);
    }
    super::mesh::append_mesh(part, &moved);
}

/// One primitive's triangles in its mesh's own coordinates, and whether it carried its
/// normals and tangents.
fn primitive_mesh(
    prim: &gltf::Primitive,
    buffers: &[Vec<u8>],
    at: &str,
    quantized: bool,
) -> std::result::Result<(Mesh, bool, bool), String> {
    // KHR_mesh_quantization widens the component types of the vertex attributes.
    let (position_types, normal_types, texcoord_types) = if quantized {
        (QUANTIZED_POSITION, QUANTIZED_NORMAL, QUANTIZED_TEXCOORD)
    } else {
        (FLOAT_ONLY, FLOAT_ONLY, TEXCOORD_TYPES)
    };
    if prim.mode() != gltf::mesh::Mode::Triangles {
        return Err(format!(
            "{at}: mode {:?} is not supported (triangles only)",
            prim.mode()
        ));
    }
    let position = prim
        .get(&gltf::Semantic::Positions)
        .ok_or_else(|| format!("{at} has no POSITION attribute"))?;
    let checks = [
        (Some(position), "POSITION", position_types, Dimensions::Vec3),
        (
            prim.get(&gltf::Semantic::Normals),
            "NORMAL",
            normal_types,
            Dimensions::Vec3,
        ),
        (
            prim.get(&gltf::Semantic::Tangents),
            "TANGENT",
            normal_types,
            Dimensions::Vec4,
        ),
        (
            prim.get(&gltf::Semantic::TexCoords(0)),
            "TEXCOORD_0",
            texcoord_types,
            Dimensions::Vec2,
        ),
        (
            prim.get(&gltf::Semantic::TexCoords(1)),
            "TEXCOORD_1",
            texcoord_types,
            Dimensions::Vec2,
        ),
        (prim.indices(), "indices", INDEX_TYPES, Dimensions::Scalar),
    ];
    for (accessor, what, types, dims) in checks {
        if let Some(a) = accessor {
            check_accessor(&a, buffers, types, dims)
                .map_err(|m| format!("{at}: {what} accessor {}: {m}", a.index()))?;
        }
    }
    if let Some(a) = prim.get(&gltf::Semantic::Colors(0)) {
        let dims = if a.dimensions() == Dimensions::Vec3 {
            Dimensions::Vec3
        } else {
            Dimensions::Vec4
        };
        check_accessor(&a, buffers, TEXCOORD_TYPES, dims)
            .map_err(|m| format!("{at}: COLOR_0 accessor {}: {m}", a.index()))?;
    }
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
    let positions: Vec<[f32; 3]> = attribute(prim, gltf::Semantic::Positions, buffers)
        .ok_or_else(|| format!("{at}: POSITION cannot be read"))?;
    let normals: Option<Vec<[f32; 3]>> = attribute(prim, gltf::Semantic::Normals, buffers);
    let tangents: Option<Vec<[f32; 4]>> = attribute(prim, gltf::Semantic::Tangents, buffers);
    let uvs: Option<Vec<[f32; 2]>> = attribute(prim, gltf::Semantic::TexCoords(0), buffers);
    let has_normals = normals.as_ref().is_some_and(|n| n.len() == positions.len());
    let has_tangents = tangents
        .as_ref()
        .is_some_and(|t| t.len() == positions.len());
    let mut mesh = Mesh::default();
    for (i, p) in positions.iter().enumerate() {
        mesh.vertices.push(Vertex {
            position: *p,
            normal: element(&normals, i, [0.0, 1.0, 0.0]),
            uv: element(&uvs, i, [0.0, 0.0]),
            tangent: element(&tangents, i, [1.0, 0.0, 0.0, 1.0]),
        });
    }
    let colors: Option<Vec<[f32; 4]>> = reader.read_colors(0).map(|c| c.into_rgba_f32().collect());
    let uv1: Option<Vec<[f32; 2]>> = attribute(prim, gltf::Semantic::TexCoords(1), buffers);
    if colors.is_some() || uv1.is_some() {
        mesh.extra = mesh
            .vertices
            .iter()
            .enumerate()
            .map(|(i, v)| super::VertexExtra {
                color: element(&colors, i, [1.0; 4]),
                uv1: element(&uv1, i, v.uv),
            })
            .collect();
    }
    let count = positions.len() as u32;
    match reader.read_indices() {
        Some(idx) => {
            for i in idx.into_u32() {
                if i >= count {
                    return Err(format!(
                        "{at}: index {i} is out of range (the primitive has {count} vertices)"
                    ));
                }
                mesh.indices.push(i);
            }
        }
        None => mesh.indices.extend(0..count),
    }
    Ok((mesh, has_normals, has_tangents))
}

/// Element `i` of an attribute the primitive may lack, else `default`.
fn element<T: Copy>(values: &Option<Vec<T>>, i: usize, default: T) -> T {
    values
        .as_ref()
        .and_then(|v| v.get(i))
        .copied()
        .unwrap_or(default)
}

/// A camera node: glTF cameras look down their node's -Z with +Y up.
fn model_camera(c: &gltf::Camera, tf: Mat4) -> std::result::Result<ModelCamera, String> {
    let name = c
        .name()
        .map_or_else(|| format!("camera {}", c.index()), str::to_string);
    let position = tf.transform_point3(Vec3::ZERO);
    let forward = tf.transform_vector3(Vec3::NEG_Z).normalize_or(Vec3::NEG_Z);
    let up = tf.transform_vector3(Vec3::Y).normalize_or(Vec3::Y);
    let (projection, near, far) = match c.projection() {
        gltf::camera::Projection::Perspective(p) => {
            let near = p.znear();
            // An infinite projection (no zfar) gets the deepest range mappa accepts.
            let far = p.zfar().unwrap_or(near * 1.0e5);
            (
                Projection::Perspective {
                    fov_y_deg: p.yfov().to_degrees(),
                },
                near,
                far,
            )
        }
        gltf::camera::Projection::Orthographic(o) => (
            Projection::Orthographic {
                height: 2.0 * o.ymag(),
            },
            o.znear(),
            o.zfar(),
        ),
    };
    let fov_ok = match projection {
        Projection::Perspective { fov_y_deg } => fov_y_deg > 0.0 && fov_y_deg < 180.0,
        Projection::Orthographic { height } => height > 0.0,
    };
    let ratio_ok = near > 0.0 && far > near && far / near <= crate::scene::MAX_DEPTH_RATIO * 1.0001;
    if !fov_ok || !ratio_ok || !position.is_finite() {
        return Err(format!(
            "{name}: its projection is unusable (yfov in (0, π), 0 < znear < zfar, zfar / \
             znear at most {} expected)",
            crate::scene::MAX_DEPTH_RATIO
        ));
    }
    Ok(ModelCamera {
        name,
        camera: Camera {
            position,
            target: position + forward,
            up,
            projection,
            near,
            far,
        },
    })
}

/// The largest `KHR_lights_punctual` intensity accepted (a bright sun is about 1e5 lux).
const MAX_LIGHT_INTENSITY: f32 = 1.0e7;

/// A `KHR_lights_punctual` light at its node. Point and spot lights fall off with the
/// inverse square of distance, as the extension says, times its recommended window
/// `clamp(1 − (d/range)⁴, 0, 1)` where the light has a `range` (in world units: the node's
/// scale does not stretch it). The
/// intensity (lux, candela) is divided by π: mappa's lights add `π·f·E·(n·l)` (so that a
/// white Lambert surface is as bright under both shading models, techniques.md §13), which
/// with `E = I/π` is the specification's `f·I·(n·l)`.
fn model_light(l: &gltf::khr_lights_punctual::Light, tf: Mat4) -> Light {
    let color = Vec3::from(l.color());
    let intensity = l.intensity() / std::f32::consts::PI;
    let position = tf.transform_point3(Vec3::ZERO);
    // Checked positive and finite by the caller; none is infinite.
    let range = l.range().unwrap_or(f32::INFINITY);
    match l.kind() {
        gltf::khr_lights_punctual::Kind::Directional => Light::Directional {
            direction: tf.transform_vector3(Vec3::NEG_Z).normalize_or(Vec3::NEG_Y),
            color,
            intensity,
        },
        gltf::khr_lights_punctual::Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } => {
            // The extension's angles (radians, 0 <= inner < outer <= π/2), as degrees.
            let outer = outer_cone_angle.to_degrees().clamp(0.1, 90.0);
            let inner = inner_cone_angle.to_degrees().clamp(0.0, outer - 0.05);
            Light::Spot {
                position,
                direction: tf.transform_vector3(Vec3::NEG_Z).normalize_or(Vec3::NEG_Y),
                color,
                intensity,
                attenuation: Vec3::new(0.0, 0.0, 1.0),
                range,
                inner_deg: inner,
                outer_deg: outer,
            }
        }
        gltf::khr_lights_punctual::Kind::Point => Light::Point {
            position,
            color,
            intensity,
            attenuation: Vec3::new(0.0, 0.0, 1.0),
            range,
        },
    }
}

/// The images a file's materials use, each decoded once, within the file's share of
/// the budget.
struct ImageSet<'a> {
    document: &'a gltf::Document,
    buffers: &'a [Vec<u8>],
    root: &'a AssetRoot,
    rel: &'a str,
    name: &'a Path,
    remaining: u64,
    /// The images the materials use, as (glTF image index, colour space), in slot order:
    /// decoded together once every material is read ([`ImageSet::decode_all`]).
    slots: Vec<(usize, ColorSpace)>,
    /// (glTF image index, colour space) → slot.
    index: HashMap<(usize, ColorSpace), usize>,
    warnings: &'a mut Vec<String>,
}

impl ImageSet<'_> {
    /// The texture `info` names, its image decoded in `space`, sampled as its sampler says.
    fn texture(
        &mut self,
        texture: gltf::Texture,
        tex_coord: u32,
        space: ColorSpace,
        what: &str,
    ) -> Result<ModelTexture> {
        let uv_set = if tex_coord > 1 {
            self.warnings.push(format!(
                "{what} reads TEXCOORD_{tex_coord}, which mappa does not read; it is sampled \
                 with TEXCOORD_0"
            ));
            0
        } else {
            tex_coord
        };
        for ext in ["KHR_texture_basisu", "EXT_texture_webp", "MSFT_texture_dds"] {
            if texture.extensions().is_some_and(|e| e.contains_key(ext)) {
                return Err(Error::asset(
                    self.name,
                    format!(
                        "{what}: texture {} has an {ext} image, a format mappa cannot decode \
                         (PNG and JPEG are supported)",
                        texture.index()
                    ),
                ));
            }
        }
        let sampler = sampler_options(&texture.sampler());
        let key = (texture.source().index(), space);
        let slot = match self.index.get(&key) {
            Some(&slot) => slot,
            None => {
                self.slots.push(key);
                self.index.insert(key, self.slots.len() - 1);
                self.slots.len() - 1
            }
        };
        Ok(ModelTexture {
            image: slot,
            sampler,
            uv_set,
        })
    }

    /// Every slot's image: each glTF image read and held to the budget from its header in
    /// turn, then decoded once, the images side by side on the machine's threads (one
    /// decode serves both colour spaces: the texels are the same bytes).
    fn decode_all(&mut self) -> Result<Vec<Image>> {
        let mut files: Vec<usize> = self.slots.iter().map(|s| s.0).collect();
        files.sort_unstable();
        files.dedup();
        let mut jobs = Vec::new();
        for &i in &files {
            let image = self
                .document
                .images()
                .nth(i)
                .ok_or_else(|| Error::asset(self.name, format!("image {i} does not exist")))?;
            let (bytes, shown) = self.read(&image)?;
            let header = Image::read_header(&bytes, &shown, ColorSpace::Srgb)?;
            let cost = crate::scene::texture_bytes(header.decoded_bytes());
            if cost > self.remaining {
                return Err(Error::asset(&shown, header.over_limit(self.remaining)));
            }
            self.remaining -= cost;
            jobs.push((bytes, shown, header.decoded_bytes() + (16 << 20)));
        }
        let mut decoded: Vec<Option<Image>> =
            decode_side_by_side(jobs)?.into_iter().map(Some).collect();
        let mut out = Vec::with_capacity(self.slots.len());
        for (n, &(i, space)) in self.slots.iter().enumerate() {
            let k = files.binary_search(&i).unwrap_or_default();
            // The last slot of a file takes its image; earlier ones copy it.
            let later = self.slots[n + 1..].iter().any(|s| s.0 == i);
            let mut image = if later {
                decoded[k].clone()
            } else {
                decoded[k].take()
            }
            .ok_or_else(|| Error::asset(self.name, format!("image {i} was not decoded")))?;
            image.color_space = space;
            out.push(image);
        }
        Ok(out)
    }

    /// A glTF image's bytes (embedded in a buffer view, a data: URI, or a file next to the
    /// glTF file; PNG or JPEG) and the name errors give it.
    fn read(&self, image: &gltf::Image) -> Result<(Vec<u8>, PathBuf)> {
        let name = self.name;
        let label = format!("image {}", image.index());
        let json = self
            .document
            .as_json()
            .images
            .get(image.index())
            .ok_or_else(|| Error::asset(name, format!("{label} does not exist")))?;
        if let Some(mime) = &json.mime_type
            && !matches!(mime.0.as_str(), "image/png" | "image/jpeg")
        {
            return Err(Error::asset(
                name,
                format!(
                    "{label} is {}, which mappa cannot decode; expected image/png or image/jpeg",
                    mime.0
                ),
            ));
        }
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
                let data = self
                    .buffers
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
            gltf::image::Source::Uri { uri, .. } => self
                .root
                .read_uri(self.rel, uri)
                .map_err(|m| Error::asset(name, format!("{label}: {m}")))?,
        };
        let shown = PathBuf::from(format!("{} ({label})", name.display()));
        Ok((bytes, shown))
    }
}

/// Decodes `jobs` (bytes, name, allocation cap), in order: on several threads at once where
/// threads exist (each image is independent; two cores decode five 2048² JPEGs in about
/// half the time), one after the other in the browser.
fn decode_side_by_side(jobs: Vec<(Vec<u8>, PathBuf, u64)>) -> Result<Vec<Image>> {
    let decode = |(bytes, shown, cap): &(Vec<u8>, PathBuf, u64)| {
        Image::decode_within(bytes, shown, ColorSpace::Srgb, *cap)
    };
    #[cfg(not(target_arch = "wasm32"))]
    if jobs.len() > 1 {
        let threads = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(jobs.len());
        let next = std::sync::atomic::AtomicUsize::new(0);
        let mut results: Vec<Option<Result<Image>>> = (0..jobs.len()).map(|_| None).collect();
        let done = std::sync::Mutex::new(&mut results);
        std::thread::scope(|scope| {
            for _ in 0..threads {
                scope.spawn(|| {
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(job) = jobs.get(k) else { break };
                        // A decoder's panic is this image's error, not the thread's.
                        let result = super::guard_parser(&job.1, "image", || decode(job));
                        if let Ok(mut slots) = done.lock() {
                            slots[k] = Some(result);
                        }
                    }
                });
            }
        });
        return results
            .into_iter()
            .zip(&jobs)
            .map(|(r, job)| {
                r.unwrap_or_else(|| Err(Error::asset(&job.1, "the image was not decoded")))
            })
            .collect();
    }
    jobs.iter().map(decode).collect()
}

/// Decodes an image file's bytes (sRGB) once its header shows that it fits in `remaining`
/// bytes of the budget (as a texture costs: CPU and GPU copies with mips), which it then
/// takes from `remaining`.
pub(super) fn decode_counted(bytes: &[u8], shown: &Path, remaining: &mut u64) -> Result<Image> {
    let header = Image::read_header(bytes, shown, ColorSpace::Srgb)?;
    let cost = crate::scene::texture_bytes(header.decoded_bytes());
    if cost > *remaining {
        return Err(Error::asset(shown, header.over_limit(*remaining)));
    }
    *remaining -= cost;
    Image::decode_within(
        bytes,
        shown,
        ColorSpace::Srgb,
        header.decoded_bytes() + (16 << 20),
    )
}

/// A glTF sampler as mappa's: wrap per axis, magnification and minification filters, and
/// the mip filter (a minification filter without `MIPMAP` samples level 0 only). An
/// undefined filter is linear with trilinear mips, as viewers choose.
fn sampler_options(s: &gltf::texture::Sampler) -> SamplerOptions {
    use gltf::texture::{MagFilter, MinFilter, WrappingMode};
    let wrap = |m: WrappingMode| match m {
        WrappingMode::Repeat => TextureWrap::Repeat,
        WrappingMode::ClampToEdge => TextureWrap::Clamp,
        WrappingMode::MirroredRepeat => TextureWrap::Mirror,
    };
    let mag = match s.mag_filter() {
        Some(MagFilter::Nearest) => TextureFilter::Nearest,
        _ => TextureFilter::Linear,
    };
    use TextureFilter::{Linear, Nearest};
    let (min, mip, mipmaps) = match s.min_filter() {
        Some(MinFilter::Nearest) => (Nearest, Nearest, false),
        Some(MinFilter::Linear) => (Linear, Linear, false),
        Some(MinFilter::NearestMipmapNearest) => (Nearest, Nearest, true),
        Some(MinFilter::LinearMipmapNearest) => (Linear, Nearest, true),
        Some(MinFilter::NearestMipmapLinear) => (Nearest, Linear, true),
        Some(MinFilter::LinearMipmapLinear) | None => (Linear, Linear, true),
    };
    SamplerOptions {
        filter: mag,
        wrap: wrap(s.wrap_s()),
        wrap_v: Some(wrap(s.wrap_t())),
        minify: Some((min, mip)),
        mipmaps,
        anisotropy: 1,
    }
}

/// A glTF material, its textures decoded through `images`; every factor is held to the
/// range the specification gives it.
fn model_material(m: &gltf::Material, images: &mut ImageSet) -> Result<ModelMaterial> {
    let label = m.index().map_or_else(
        || "the default material".to_string(),
        |i| format!("material {i}"),
    );
    let name = m.name().map_or_else(|| label.clone(), str::to_string);
    let file = images.name;
    let bad = |field: &str, value: String, range: &str| {
        Error::asset(
            file,
            format!(
                "{label}: {field} {value} is out of range; the glTF specification expects {range}"
            ),
        )
    };
    let pbr = m.pbr_metallic_roughness();
    let factor = pbr.base_color_factor();
    if !factor.iter().all(|c| (0.0..=1.0).contains(c)) {
        return Err(bad(
            "baseColorFactor",
            format!("{factor:?}"),
            "each component in 0..=1",
        ));
    }
    let unit = |v: f32| (0.0..=1.0).contains(&v);
    let (metallic, roughness) = (pbr.metallic_factor(), pbr.roughness_factor());
    if !unit(metallic) || !unit(roughness) {
        return Err(bad(
            "metallicFactor / roughnessFactor",
            format!("{metallic} / {roughness}"),
            "each in 0..=1",
        ));
    }
    let emissive_factor = m.emissive_factor();
    if !emissive_factor.iter().all(|c| unit(*c)) {
        return Err(bad(
            "emissiveFactor",
            format!("{emissive_factor:?}"),
            "each component in 0..=1",
        ));
    }
    let strength = m.emissive_strength().unwrap_or(1.0);
    if !(strength.is_finite() && (0.0..=1.0e4).contains(&strength)) {
        return Err(bad(
            "emissiveStrength",
            strength.to_string(),
            "a number in 0..=10000",
        ));
    }
    // KHR_texture_transform of each texture, in the order of `MaterialData::uv_sets`.
    let infos = [
        (
            "baseColorTexture",
            pbr.base_color_texture()
                .and_then(|t| t.extensions().cloned()),
        ),
        (
            "normalTexture",
            m.normal_texture().and_then(|t| t.extensions().cloned()),
        ),
        (
            "occlusionTexture",
            m.occlusion_texture().and_then(|t| t.extensions().cloned()),
        ),
        (
            "emissiveTexture",
            m.emissive_texture().and_then(|t| t.extensions().cloned()),
        ),
        (
            "metallicRoughnessTexture",
            pbr.metallic_roughness_texture()
                .and_then(|t| t.extensions().cloned()),
        ),
    ];
    let mut uv_transforms = [None; 5];
    // texCoord overrides by texture (the extension's texCoord replaces the info's).
    let mut overrides: Vec<(&str, u32)> = Vec::new();
    for (k, (what, ext)) in infos.iter().enumerate() {
        let Some((t, tex_coord)) = texture_transform(ext.as_ref()).map_err(|e| {
            Error::asset(file, format!("{label} {what}: KHR_texture_transform: {e}"))
        })?
        else {
            continue;
        };
        if let Some(n) = tex_coord {
            if n > 1 {
                images.warnings.push(format!(
                    "{label} {what}: KHR_texture_transform's texCoord {n} is not read (mappa \
                     reads TEXCOORD_0 and TEXCOORD_1)"
                ));
            } else {
                overrides.push((what, n));
            }
        }
        uv_transforms[k] = Some(t);
    }
    let alpha = match m.alpha_mode() {
        gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
        gltf::material::AlphaMode::Blend => AlphaMode::Blend,
        gltf::material::AlphaMode::Mask => {
            let cutoff = m.alpha_cutoff().unwrap_or(0.5);
            if !(cutoff.is_finite() && cutoff >= 0.0) {
                return Err(bad("alphaCutoff", cutoff.to_string(), "a number >= 0"));
            }
            AlphaMode::Mask { cutoff }
        }
    };
    let base_color_texture = match pbr.base_color_texture() {
        Some(info) => Some(images.texture(
            info.texture(),
            info.tex_coord(),
            ColorSpace::Srgb,
            &format!("{label} baseColorTexture"),
        )?),
        None => None,
    };
    let metallic_roughness_texture = match pbr.metallic_roughness_texture() {
        Some(info) => Some(images.texture(
            info.texture(),
            info.tex_coord(),
            ColorSpace::Linear,
            &format!("{label} metallicRoughnessTexture"),
        )?),
        None => None,
    };
    let normal = match m.normal_texture() {
        Some(n) => {
            let scale = n.scale();
            if !(scale.is_finite() && scale.abs() <= 1.0e3) {
                return Err(bad(
                    "normalTexture.scale",
                    scale.to_string(),
                    "a finite number",
                ));
            }
            Some((
                images.texture(
                    n.texture(),
                    n.tex_coord(),
                    ColorSpace::Linear,
                    &format!("{label} normalTexture"),
                )?,
                scale,
            ))
        }
        None => None,
    };
    let occlusion = match m.occlusion_texture() {
        Some(o) => {
            let s = o.strength();
            if !unit(s) {
                return Err(bad("occlusionTexture.strength", s.to_string(), "0..=1"));
            }
            Some((
                images.texture(
                    o.texture(),
                    o.tex_coord(),
                    ColorSpace::Linear,
                    &format!("{label} occlusionTexture"),
                )?,
                s,
            ))
        }
        None => None,
    };
    let emissive_texture = match m.emissive_texture() {
        Some(info) => Some(images.texture(
            info.texture(),
            info.tex_coord(),
            ColorSpace::Srgb,
            &format!("{label} emissiveTexture"),
        )?),
        None => None,
    };
    for ext in m.extensions().into_iter().flat_map(|e| e.keys()) {
        if !SUPPORTED_EXTENSIONS.contains(&ext.as_str()) {
            images.warnings.push(format!(
                "{label}: {ext} is not supported; the material is drawn without it"
            ));
        }
    }
    let set = |what: &str, t: Option<ModelTexture>| {
        t.map(|mut t| {
            if let Some(&(_, n)) = overrides.iter().find(|(w, _)| *w == what) {
                t.uv_set = n;
            }
            t
        })
    };
    let base_color_texture = set("baseColorTexture", base_color_texture);
    let metallic_roughness_texture = set("metallicRoughnessTexture", metallic_roughness_texture);
    let emissive_texture = set("emissiveTexture", emissive_texture);
    let normal = normal.map(|(t, k)| (set("normalTexture", Some(t)).unwrap_or(t), k));
    let occlusion = occlusion.map(|(t, k)| (set("occlusionTexture", Some(t)).unwrap_or(t), k));
    Ok(ModelMaterial {
        name,
        base_color: factor,
        base_color_texture,
        metallic,
        roughness,
        metallic_roughness_texture,
        phong: None,
        normal,
        occlusion,
        emissive: emissive_factor.map(|c| c * strength),
        emissive_texture,
        alpha,
        double_sided: m.double_sided(),
        unlit: m.unlit(),
        uv_transforms,
    })
}

/// A texture info's `KHR_texture_transform`, each number finite and bounded, and its
/// `texCoord` override.
fn texture_transform(
    ext: Option<&serde_json::Map<String, serde_json::Value>>,
) -> std::result::Result<Option<(UvTransform, Option<u32>)>, String> {
    let Some(t) = ext.and_then(|e| e.get("KHR_texture_transform")) else {
        return Ok(None);
    };
    let number = |v: &serde_json::Value, what: &str| -> std::result::Result<f32, String> {
        v.as_f64()
            .filter(|x| x.is_finite() && x.abs() <= 1.0e4)
            .map(|x| x as f32)
            .ok_or_else(|| format!("{what} must be a number of magnitude at most 10000"))
    };
    let pair = |key: &str, default: [f32; 2]| -> std::result::Result<[f32; 2], String> {
        match t.get(key) {
            None => Ok(default),
            Some(serde_json::Value::Array(a)) if a.len() == 2 => {
                Ok([number(&a[0], key)?, number(&a[1], key)?])
            }
            Some(_) => Err(format!("{key} must be an array of 2 numbers")),
        }
    };
    let tex_coord = match t.get("texCoord") {
        None => None,
        Some(v) => Some(
            v.as_u64()
                .and_then(|n| u32::try_from(n).ok())
                .ok_or("texCoord must be a set number")?,
        ),
    };
    Ok(Some((
        UvTransform {
            offset: pair("offset", [0.0, 0.0])?,
            rotation: t
                .get("rotation")
                .map_or(Ok(0.0), |r| number(r, "rotation"))?,
            scale: pair("scale", [1.0, 1.0])?,
        },
        tex_coord,
    )))
}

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
        let path = path().to_string();
        // `check_extensions` decided extensionsRequired by mappa's list; the crate's
        // own is the extensions it types, a shorter one.
        if !path.starts_with("extensionsRequired") {
            first.get_or_insert_with(|| format!("{path}: {error}"));
        }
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

/// The component types `KHR_mesh_quantization` allows: positions also (un)normalised
/// 8- and 16-bit integers, normals and tangents normalised signed ones, texture
/// coordinates any 8- or 16-bit integer.
const QUANTIZED_POSITION: &[(DataType, bool)] = &[
    (DataType::F32, false),
    (DataType::I8, false),
    (DataType::I8, true),
    (DataType::U8, false),
    (DataType::U8, true),
    (DataType::I16, false),
    (DataType::I16, true),
    (DataType::U16, false),
    (DataType::U16, true),
];
const QUANTIZED_NORMAL: &[(DataType, bool)] = &[
    (DataType::F32, false),
    (DataType::I8, true),
    (DataType::I16, true),
];
const QUANTIZED_TEXCOORD: &[(DataType, bool)] = QUANTIZED_POSITION;

/// Integer elements as floats: normalised ones divided by the type's largest value and
/// held to −1 below, the others as they are.
fn integers<'s, T, const N: usize>(
    a: &gltf::Accessor<'s>,
    get: impl Clone + Fn(gltf::Buffer<'s>) -> Option<&'s [u8]>,
    normalized: bool,
    largest: f32,
) -> Option<Vec<[f32; N]>>
where
    T: Copy + Into<f32>,
    [T; N]: gltf::accessor::Item,
{
    let to_float = |c: T| {
        let c: f32 = c.into();
        if normalized {
            (c / largest).max(-1.0)
        } else {
            c
        }
    };
    Some(
        gltf::accessor::Iter::<[T; N]>::new(a.clone(), get)?
            .map(|v| v.map(to_float))
            .collect(),
    )
}

/// A primitive's attribute `semantic` as floats ([`read_floats`]), when it has one.
fn attribute<const N: usize>(
    prim: &gltf::Primitive,
    semantic: gltf::Semantic,
    buffers: &[Vec<u8>],
) -> Option<Vec<[f32; N]>>
where
    [f32; N]: gltf::accessor::Item,
    [i8; N]: gltf::accessor::Item,
    [u8; N]: gltf::accessor::Item,
    [i16; N]: gltf::accessor::Item,
    [u16; N]: gltf::accessor::Item,
{
    prim.get(&semantic).and_then(|a| read_floats(&a, buffers))
}

/// A checked accessor's elements as floats: normalised integers as the glTF specification
/// decodes them (`max(c / 127, −1)` for signed bytes, `c / 255` for unsigned ones, the
/// same with 32767 and 65535 for shorts), other integers as their value; sparse
/// substitutions applied. `None` when its data cannot be read.
fn read_floats<const N: usize>(a: &gltf::Accessor, buffers: &[Vec<u8>]) -> Option<Vec<[f32; N]>>
where
    [f32; N]: gltf::accessor::Item,
    [i8; N]: gltf::accessor::Item,
    [u8; N]: gltf::accessor::Item,
    [i16; N]: gltf::accessor::Item,
    [u16; N]: gltf::accessor::Item,
{
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| &d[..]);
    let norm = a.normalized();
    Some(match a.data_type() {
        DataType::F32 => gltf::accessor::Iter::<[f32; N]>::new(a.clone(), get)?.collect(),
        DataType::I8 => integers::<i8, N>(a, get, norm, 127.0)?,
        DataType::U8 => integers::<u8, N>(a, get, norm, 255.0)?,
        DataType::I16 => integers::<i16, N>(a, get, norm, 32767.0)?,
        DataType::U16 => integers::<u16, N>(a, get, norm, 65535.0)?,
        DataType::U32 => return None,
    })
}

/// Checks that an accessor's elements lie inside its buffer view and the view inside its
/// buffer, and that its type is one the specification allows for its use.
fn check_accessor(
    a: &gltf::Accessor,
    buffers: &[Vec<u8>],
    types: &[(DataType, bool)],
    dims: Dimensions,
) -> std::result::Result<(), String> {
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
    // The specification requires count >= 1 (the glTF crate's reader underflows on 0).
    if a.count() == 0 {
        return Err("count is 0; expected at least 1 element".into());
    }
    if let Some(sparse) = a.sparse() {
        check_sparse(&sparse, a, buffers)?;
    }
    let Some(view) = a.view() else {
        // Without a view the elements are zeros, then the sparse substitutions.
        return if a.sparse().is_some() {
            Ok(())
        } else {
            Err("has neither a bufferView nor sparse values".into())
        };
    };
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
    Ok(())
}

/// A sparse accessor's substitutions: 1..=count of them, their indices (unsigned
/// integers, each below the accessor's count, strictly increasing as the specification
/// says) and values inside their buffer views.
fn check_sparse(
    sparse: &gltf::accessor::sparse::Sparse,
    a: &gltf::Accessor,
    buffers: &[Vec<u8>],
) -> std::result::Result<(), String> {
    let count = sparse.count();
    if count == 0 || count > a.count() {
        return Err(format!(
            "sparse.count {count}: expected 1..={} (the accessor's count)",
            a.count()
        ));
    }
    let fits = |view: &gltf::buffer::View, offset: usize, bytes: Option<usize>, what: &str| {
        let buffer_len = buffers.get(view.buffer().index()).map_or(0, Vec::len);
        let view_ok = view
            .offset()
            .checked_add(view.length())
            .is_some_and(|end| end <= buffer_len);
        let data_ok = bytes
            .and_then(|b| b.checked_add(offset))
            .is_some_and(|end| end <= view.length());
        if view_ok && data_ok {
            Ok(())
        } else {
            Err(format!(
                "sparse {what}: {count} elements at offset {offset} do not fit bufferView {}",
                view.index()
            ))
        }
    };
    let indices = sparse.indices();
    let size = indices.index_type().size();
    fits(
        &indices.view(),
        indices.offset(),
        count.checked_mul(size),
        "indices",
    )?;
    let values = sparse.values();
    fits(
        &values.view(),
        values.offset(),
        count.checked_mul(a.size()),
        "values",
    )?;
    // Strictly increasing and in range.
    let view = indices.view();
    let data = buffers
        .get(view.buffer().index())
        .and_then(|b| b.get(view.offset() + indices.offset()..))
        .ok_or("sparse indices cannot be read")?;
    let mut last: Option<u64> = None;
    for k in 0..count {
        let bytes = &data[k * size..(k + 1) * size];
        let i = match size {
            1 => u64::from(bytes[0]),
            2 => u64::from(u16::from_le_bytes([bytes[0], bytes[1]])),
            _ => u64::from(u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]])),
        };
        if i >= a.count() as u64 || last.is_some_and(|l| i <= l) {
            return Err(format!(
                "sparse index {i} (number {k}) is out of order or past the accessor's {} \
                 elements; expected strictly increasing indices below it",
                a.count()
            ));
        }
        last = Some(i);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn garbage_is_not_a_gltf() {
        let root = AssetRoot::Embedded(&[]);
        let e = load_gltf(b"{ not json", &root, "x.gltf")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.gltf") && e.contains("glTF"), "{e}");
    }

    #[test]
    fn metallic_roughness_maps_onto_blinn_phong_at_its_ends() {
        let m = |metallic, roughness| ModelMaterial {
            base_color: [0.8, 0.4, 0.2, 1.0],
            metallic,
            roughness,
            ..ModelMaterial::default()
        };
        // A dielectric keeps its colour as albedo and reflects 4 %.
        let (albedo, ks, _) = m(0.0, 0.5).blinn_phong_terms();
        assert!((albedo - Vec3::new(0.8, 0.4, 0.2)).length() < 1e-6);
        assert!((ks - Vec3::splat(0.04)).length() < 1e-6);
        // A metal has no diffuse term and reflects its colour.
        let (albedo, ks, _) = m(1.0, 0.5).blinn_phong_terms();
        assert_eq!(albedo, Vec3::ZERO);
        assert!((ks - Vec3::new(0.8, 0.4, 0.2)).length() < 1e-6);
        // Smoother is shinier: roughness 0.5 gives α = 0.25, 2/α² − 2 = 30.
        let (_, _, s) = m(0.0, 0.5).blinn_phong_terms();
        assert!((s - 30.0).abs() < 1e-3, "{s}");
        assert!(m(0.0, 0.2).blinn_phong_terms().2 > s);
        assert_eq!(m(0.0, 1.0).blinn_phong_terms().2, 1.0);
        assert_eq!(m(0.0, 0.0).blinn_phong_terms().2, 2048.0);
    }
}
