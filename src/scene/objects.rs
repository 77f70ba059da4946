//! The scene's objects: each one's mesh (procedural, or a mesh file's parts with their own
//! materials and instances), placement, and whether it is a probe or a mirror.

use glam::{EulerRot, Quat, Vec3};
use toml::Spanned;

use super::desc::{self, MeshDesc, ObjectDesc};
use super::{
    EnvMapping, Loads, Locator, MaterialData, MirrorSettings, ObjectData, TextureData,
    check_finite, list, models,
};
use crate::error::Result;
use crate::techniques::dynamic_cube::ProbeSettings;
use crate::techniques::mirror::ReusePolicy;

/// What the `[[objects]]` tables make.
pub(super) struct Objects {
    /// One mesh per object.
    pub(super) meshes: Vec<crate::assets::Mesh>,
    pub(super) objects: Vec<ObjectData>,
    /// The mesh files' warnings, each naming its file.
    pub(super) warnings: Vec<String>,
    /// Objects whose mesh file made several parts or instances (not one surface).
    pub(super) multi_part: Vec<String>,
}

/// Builds every object, adding the materials and textures its mesh file brings.
pub(super) fn build_objects(
    objects: &[Spanned<ObjectDesc>],
    loc: &Locator,
    loads: &mut Loads,
    texture_data: &mut Vec<TextureData>,
    material_data: &mut Vec<MaterialData>,
    material_names: &[String],
) -> Result<Objects> {
    let mut out = Objects {
        meshes: Vec::new(),
        objects: Vec::new(),
        warnings: Vec::new(),
        multi_part: Vec::new(),
    };
    for (i, o) in objects.iter().enumerate() {
        let name = o
            .get_ref()
            .name
            .clone()
            .unwrap_or_else(|| format!("object{i}"));
        let d = o.get_ref();
        let named = match &d.material {
            Some(m) => Some(
                material_names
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
            ),
            None => None,
        };
        // A mesh file brings its own materials, one part each; a material the object
        // names replaces them all.
        let parts = match models::build_mesh(o, i, loc, loads)? {
            models::MeshSource::Single(mesh) => {
                vec![crate::assets::ModelPart::single(mesh, named.unwrap_or(0))]
            }
            models::MeshSource::Model(model) => {
                let file = match d.mesh.get_ref() {
                    MeshDesc::Gltf { path } | MeshDesc::Obj { path } => path.clone(),
                    _ => String::new(),
                };
                out.warnings
                    .extend(model.warnings.iter().map(|w| format!("{file}: {w}")));
                let parts = models::add_model(model, &name, texture_data, material_data);
                match named {
                    Some(m) => parts
                        .into_iter()
                        .map(|p| crate::assets::ModelPart { material: m, ..p })
                        .collect(),
                    None => parts,
                }
            }
        };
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
        // Several parts, or one drawn many times, are not one surface.
        let several = parts.len() > 1 || parts.iter().any(|p| !p.instances.is_empty());
        if several
            && let Some(span) = d
                .probe
                .as_ref()
                .map(|p| p.span())
                .or(d.mirror.as_ref().map(|m| m.span()))
        {
            return Err(loc.error(
                span,
                format!(
                    "objects[{i}]: its mesh file has {} parts (one per material, or instanced \
                     by EXT_mesh_gpu_instancing); a probe or mirror is one surface: name one \
                     `material` for a file without instances",
                    parts.iter().map(|p| p.draws()).sum::<u64>()
                ),
            ));
        }
        let r = d.rotation.map(f32::to_radians);
        for (k, part) in parts.into_iter().enumerate() {
            let material = part.material;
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
            out.meshes.push(part.mesh);
            out.objects.push(ObjectData {
                // Parts after the first are `name#1`, `name#2`, ...
                name: if k == 0 {
                    name.clone()
                } else {
                    format!("{name}#{k}")
                },
                mesh: out.meshes.len() - 1,
                material,
                position: Vec3::from(d.position),
                rotation: Quat::from_euler(EulerRot::XYZ, r[0], r[1], r[2]),
                scale: Vec3::from(d.scale),
                spin: Vec3::from(d.spin),
                orbit: d.orbit,
                probe,
                mirror,
                visible: true,
                instances: part.instances,
                cast_shadows: d.cast_shadows,
                receive_shadows: d.receive_shadows,
            });
        }
        if several {
            out.multi_part.push(name);
        }
    }

    Ok(out)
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
