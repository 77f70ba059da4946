//! The CPU reference of a billboard or impostor card at a probed pixel (techniques.md §7
//! and §8), from what the billboard probe read back (`billboard.wgsl`'s
//! `fs_billboard_probe`): the card's basis from its centre and the camera, where the pixel
//! ray meets it, the uv there (beside the GPU's), the texel × tint, the alpha test or the
//! blend over what lies behind, and for an impostor which capture it shows.

use glam::{Mat4, UVec2, Vec2, Vec3, Vec4, Vec4Swizzles};

use super::Step;
use super::chain::{v3, v4};
use crate::frame::cards::card_record;
use crate::render::GpuScene;
use crate::render::probe::{PixelProbe, ProbedCard};
use crate::techniques::billboard::cards::Billboards;
use crate::techniques::billboard::{
    Basis, BillboardGroup, BillboardMode, BillboardView, billboard_basis, keep_normal,
};
use crate::techniques::impostor::GpuImpostor;
use crate::techniques::impostor::cards::Impostors;

/// What the card chain found.
pub struct CardPrediction {
    /// Which group and instance.
    pub covered: super::Covered,
    /// The colour the frame holds after the card is drawn (linear, alpha).
    pub color: Vec4,
    pub steps: Vec<Step>,
    /// The card's basis at the point (`r`, `u′`, `n`).
    pub vectors: Vec<(String, Vec3)>,
    /// The fragment's world position and window depth.
    pub position: (Vec3, f32),
    /// The uv the CPU finds where the pixel ray meets the card, beside the GPU's.
    pub uv: (Option<Vec2>, Vec2),
    /// An impostor atlas cell: the CPU's (nearest to the direction to the eye) and the
    /// GPU's.
    pub cell: Option<(UVec2, UVec2)>,
    /// A blended card over other billboard layers, which the chain does not explain.
    pub layers_behind: bool,
}

/// The camera as `billboard_basis.wgsl`'s `camera_axes` reads it from the view matrix.
pub(super) fn camera_view(probe: &PixelProbe) -> BillboardView {
    let v = Mat4::from_cols_array_2d(&probe.frame.view);
    let row = |r: usize| Vec3::new(v.col(0)[r], v.col(1)[r], v.col(2)[r]);
    BillboardView {
        eye: Vec4::from_array(probe.frame.camera_pos).xyz(),
        forward: -row(2),
        up: row(1),
    }
}

/// The formula of a mode's basis, as techniques.md §7 writes it.
fn basis_formula(mode: BillboardMode, atlas: bool) -> &'static str {
    if atlas {
        return "n = the captured direction of the atlas cell shown, u = world y; r = normalize(u × n), u′ = n × r";
    }
    match mode {
        BillboardMode::ScreenAligned => {
            "n = −forward (towards the viewer), u = camera up; r = normalize(u × n), u′ = n × r"
        }
        BillboardMode::ViewPlane => {
            "n = −forward (towards the viewer), u = the group's up; r = normalize(u × n), u′ = n × r"
        }
        BillboardMode::Viewpoint => {
            "n = normalize(eye − centre), u = the group's up; r = normalize(u × n), u′ = n × r"
        }
        BillboardMode::Axial => {
            "u = the axis (kept), n = normalize(e − (e·u)u) with e = eye − centre; r = u × n"
        }
        BillboardMode::CrossedAxial => {
            "axial (u kept, n = normalize(e − (e·u)u), r = u × n); quad 1 is (n, u, −r), quad 2 (r, n, −u)"
        }
    }
}

/// The cards a probe's card tag names: a billboard group of the scene, or impostor group
/// `k`'s cards with its impostor.
pub(super) fn cards_of_tag(
    scene: &GpuScene,
    tag: usize,
) -> Option<(&BillboardGroup, Option<(usize, &GpuImpostor)>)> {
    let (part, k) = scene.card_part_of_tag(tag)?;
    if part.is::<Billboards>() {
        return Some((scene.data.billboards.get(k)?, None));
    }
    let impostors = part.downcast_ref::<Impostors>()?;
    Some((
        impostors.card_groups.get(k)?,
        Some((k, impostors.groups.get(k)?)),
    ))
}

/// The instance of `centres` at `centre` (the GPU holds them in its own order: blended
/// groups sorted back to front, impostors' far ones only).
fn instance_at(centres: impl Iterator<Item = Vec3>, centre: Vec3) -> usize {
    centres
        .enumerate()
        .min_by(|a, b| a.1.distance(centre).total_cmp(&b.1.distance(centre)))
        .map_or(0, |(i, _)| i)
}

/// Explains the card `card` of `probe` drawn over `behind` (the linear colour the chain
/// predicts for what lies behind it: a surface, the sky or the background).
pub fn predict(
    probe: &PixelProbe,
    card: &ProbedCard,
    scene: &GpuScene,
    behind: Vec4,
) -> Option<CardPrediction> {
    let (group, impostor) = cards_of_tag(scene, card.tag)?;
    let r = |k| card.get(k);
    let ids = r(card_record::IDS);
    let centre = r(card_record::CENTRE).xyz();
    let gpu_uv = r(card_record::UV).xy();
    let depth = r(card_record::UV).z;
    let world = r(card_record::WORLD).xyz();
    let texel = r(card_record::TEXEL);
    let quad = ids.z as u32;
    let view = camera_view(probe);
    let atlas = impostor.and_then(|(_, imp)| imp.settings.atlas);
    let mut steps = Vec::new();

    // The basis: the mode's, turned for a crossed group's other quads, or the atlas cell's.
    let axis = group.axis.normalize_or(Vec3::Y);
    let mut basis = billboard_basis(group.mode, centre, &view, axis);
    let mut cell = None;
    if let Some(atlas) = atlas {
        let cells = atlas.cells.max(1);
        let shown = ids.w as u32;
        let gpu_cell = UVec2::new(shown % cells, shown / cells);
        let to_eye = (view.eye - centre).normalize_or(-view.forward);
        let cpu_cell = atlas.cell_of(to_eye);
        let captured = atlas.cell_direction(gpu_cell);
        basis = keep_normal(captured, Vec3::Y, Vec3::Z);
        cell = Some((cpu_cell, gpu_cell));
    } else if group.mode == BillboardMode::CrossedAxial && group.quads > 1 {
        basis = match quad {
            1 => Basis {
                right: basis.normal,
                up: basis.up,
                normal: -basis.right,
            },
            2 => Basis {
                right: basis.right,
                up: basis.normal,
                normal: -basis.up,
            },
            _ => basis,
        };
    }
    steps.push(Step::new(
        "7",
        "Billboard basis",
        basis_formula(group.mode, atlas.is_some()),
        vec![
            ("mode".into(), format!("{:?}", group.mode)),
            ("centre".into(), v3(centre)),
            ("quad".into(), quad.to_string()),
            ("r".into(), v3(basis.right)),
            ("u′".into(), v3(basis.up)),
            ("n".into(), v3(basis.normal)),
        ],
    ));

    // Where the pixel ray meets the card's plane, and its uv there.
    let size = group.size.max(Vec2::splat(1e-6));
    let lift = group.anchor * size;
    let origin = centre + axis * lift.y + basis.right * lift.x;
    let (ro, rd) = pixel_ray(probe, (0.0, 0.0));
    let facing = rd.dot(basis.normal);
    let cpu = (facing.abs() > 1e-6).then(|| {
        let t = (origin - ro).dot(basis.normal) / facing;
        let p = ro + rd * t;
        let local = Vec2::new((p - origin).dot(basis.right), (p - origin).dot(basis.up));
        let c = local / size + Vec2::splat(0.5);
        let mut uv = Vec2::new(c.x, 1.0 - c.y);
        if let (Some(atlas), Some((_, gpu_cell))) = (atlas, cell) {
            uv = (gpu_cell.as_vec2() + uv) / atlas.cells.max(1) as f32;
        }
        (p, uv)
    });
    let tint = group.tint;
    let colour = texel * tint;
    let mut values = vec![
        (
            "p (the pixel ray on the card, CPU)".into(),
            cpu.map_or("parallel to the card".into(), |(p, _)| v3(p)),
        ),
        ("p (the GPU's fragment)".into(), v3(world)),
        (
            "uv (CPU)".into(),
            cpu.map_or("-".into(), |(_, uv)| format!("({:.4}, {:.4})", uv.x, uv.y)),
        ),
        (
            "uv (GPU)".into(),
            format!("({:.4}, {:.4})", gpu_uv.x, gpu_uv.y),
        ),
        ("texel (GPU's sample)".into(), v4(texel)),
        ("tint".into(), v4(tint)),
        ("c = texel·tint".into(), v4(colour)),
    ];
    if group.cutoff > 0.0 {
        values.push((
            "alpha test".into(),
            format!("{:.4} ≥ cutoff {:.4}: kept", colour.w, group.cutoff),
        ));
    }
    steps.push(Step::new(
        "7",
        "Billboard texel",
        "p = the pixel ray ∩ the card's plane; c = ((p − o)·r, (p − o)·u′)/size + ½, uv = (c_x, 1 − c_y); colour = texture(uv)·tint, discarded where alpha < cutoff",
        values,
    ));

    let covered = match impostor {
        Some((k, imp)) => {
            steps.push(impostor_step(imp, (view.eye, centre), cell));
            let object = imp.object;
            let positions = imp.positions.iter().map(|p| *p + imp.offset);
            super::Covered::Impostor {
                group: k,
                object,
                name: scene
                    .data
                    .objects
                    .get(object)
                    .map_or_else(String::new, |o| o.name.clone()),
                instance: instance_at(positions, centre),
            }
        }
        None => super::Covered::Billboard {
            group: card.tag,
            instance: instance_at(group.centres.iter().copied(), centre),
        },
    };

    // Drawn: alpha-tested cards write their colour, blended ones blend it over what is
    // behind (wgpu's ALPHA_BLENDING).
    let mut layers_behind = false;
    let color = if group.blend {
        let a = colour.w;
        let out = (colour.xyz() * a + behind.xyz() * (1.0 - a)).extend(a + behind.w * (1.0 - a));
        layers_behind = card.layers > 1;
        steps.push(Step::new(
            "7",
            "Alpha blending over what lies behind",
            "c_out = α·c + (1 − α)·c_behind (drawn back to front, no depth writes)",
            vec![
                ("α".into(), format!("{a:.4}")),
                ("c_behind".into(), v4(behind)),
                ("c_out".into(), v4(out)),
                (
                    "billboard layers at the pixel".into(),
                    card.layers.to_string(),
                ),
            ],
        ));
        out
    } else {
        colour
    };
    Some(CardPrediction {
        covered,
        color,
        steps,
        vectors: vec![
            ("r (card)".into(), basis.right),
            ("u′ (card)".into(), basis.up),
            ("n (card)".into(), basis.normal),
        ],
        position: (world, depth),
        uv: (cpu.map(|(_, uv)| uv), gpu_uv),
        cell,
        layers_behind,
    })
}

/// The ray through the probed pixel's centre moved by `offset` pixels (x right, y down),
/// by the frame's own view-projection.
pub(super) fn pixel_ray(probe: &PixelProbe, offset: (f32, f32)) -> (Vec3, Vec3) {
    let inv = Mat4::from_cols_array_2d(&probe.frame.view_proj).inverse();
    let (w, h) = (probe.size.0.max(1) as f32, probe.size.1.max(1) as f32);
    let ndc_x = (probe.pixel.0 as f32 + 0.5 + offset.0) / w * 2.0 - 1.0;
    let ndc_y = 1.0 - (probe.pixel.1 as f32 + 0.5 + offset.1) / h * 2.0;
    let near = inv.project_point3(Vec3::new(ndc_x, ndc_y, 0.0));
    let far = inv.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
    (near, (far - near).normalize_or(Vec3::NEG_Z))
}

/// §8: which capture an impostor card shows, and how far the view has turned from it.
fn impostor_step(
    imp: &GpuImpostor,
    (eye, centre): (Vec3, Vec3),
    cell: Option<(UVec2, UVec2)>,
) -> Step {
    let d = (eye - centre).normalize_or(Vec3::Z);
    let angle = |a: Vec3| a.dot(d).clamp(-1.0, 1.0).acos().to_degrees();
    match (imp.settings.atlas, cell) {
        (Some(atlas), Some((cpu, gpu))) => {
            let captured = atlas.cell_direction(gpu);
            Step::new(
                "8",
                "Impostor (octahedral atlas)",
                "the cell nearest the direction to the eye: cell = ⌊octahedral(d)·cells⌋; the card shows that cell's capture",
                vec![
                    ("d (to the eye)".into(), v3(d)),
                    ("cell (CPU)".into(), format!("({}, {})", cpu.x, cpu.y)),
                    ("cell (GPU)".into(), format!("({}, {})", gpu.x, gpu.y)),
                    ("captured direction".into(), v3(captured)),
                    ("angle to d".into(), format!("{:.2}°", angle(captured))),
                    ("cells".into(), format!("{0}×{0}", atlas.cells)),
                ],
            )
        }
        _ => {
            let mut values = vec![("d (this card's, to the eye)".into(), v3(d))];
            if let Some((dir, distance)) = imp.state.captured {
                // The capture is due by the group's centre, not each card's.
                let group = eye - imp.centre;
                let now = group.length();
                let turned = dir
                    .dot(group.normalize_or(dir))
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees();
                let ratio = (now / distance.max(1e-6)).max(distance / now.max(1e-6));
                values.push(("captured from (the group's centre)".into(), v3(dir)));
                values.push((
                    "this card's angle to it".into(),
                    format!("{:.2}°", angle(dir)),
                ));
                values.push((
                    "the group's angle to it".into(),
                    format!(
                        "{turned:.2}° (a new capture past {:.1}°)",
                        imp.settings.max_angle_deg
                    ),
                ));
                values.push((
                    "distance ratio max(D/D₀, D₀/D)".into(),
                    format!(
                        "{ratio:.3} (a new capture past {:.2})",
                        imp.settings.max_distance_ratio
                    ),
                ));
            }
            values.push(("captures so far".into(), imp.state.captures.to_string()));
            Step::new(
                "8",
                "Impostor (one capture)",
                "every card shows the capture taken along the last direction to the eye; a new one is taken when the view turns past the angle or the distance changes past the ratio",
                values,
            )
        }
    }
}
