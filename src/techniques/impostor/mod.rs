//! Impostors (techniques.md §8): a billboard made on the fly. The object is rendered into an RGBA
//! texture with a transparent background by a camera fitted to its bounding sphere, and
//! that texture is drawn on viewpoint-oriented billboards; every instance of the object
//! shares the one capture.
//!
//! The capture is redone when the direction from the instances' centre to the eye turns by
//! more than `max_angle_deg` from the captured one, or the distance changes by more than the
//! ratio `max_distance_ratio` (either way); captures are counted.
//!
//! Instances nearer to the eye than `near_distance` are drawn as the real mesh instead (one
//! instanced draw), the others as impostors: geometry where it shows, billboards far away.
//! Far ones are drawn front to back ([`split_near_far`]) on cards trimmed to the object's
//! silhouette in the view they show ([`silhouette_rect`]), so hidden and empty parts of the
//! cards cost little fragment work; the captures have a mip chain (trilinear filtering).
//!
//! Limits: an impostor is right only from (near) its capture direction — parallax and the
//! silhouette go wrong as the view turns, hence the re-capture; best for static, distant
//! objects. The capture is orthographic, matching the flat billboard.
//!
//! **Octahedral atlas** (beyond a fixed ring of views): with [`ImpostorAtlas`] the object is
//! captured once from `cells × cells` directions laid out on an octahedral map, all in one
//! texture, and each instance picks, in the vertex shader, the cell whose direction is
//! nearest to its own direction to the eye. Instances seen from different sides then show
//! different views without any re-capture. The octahedral map of a unit direction `d`
//! (y up) is `p = (d.x, d.z) / (|d.x| + |d.y| + |d.z|)`; for the whole sphere the lower
//! half folds out over the corners, `p ← (1 − |p.yx|) · sign(p)` when `d.y < 0`; the
//! hemisphere layout (objects seen from above only) keeps `d.y ≥ 0` and turns the diamond
//! `|p.x| + |p.y| ≤ 1` by 45° to fill the square: `(p.x + p.y, p.x − p.y)`. Limits: the
//! view jumps from one cell to the next as the direction crosses a cell border (blending
//! the nearest cells would cost three texture taps a fragment), and the angle between a view
//! and the cell shown reaches about 135° / cells with the hemisphere layout (17° at 8 cells)
//! and 230° / cells with the whole sphere.
//!
//! WGSL twins: `octahedral.wgsl` (encode, decode, cell) and the atlas path of
//! `billboard.wgsl`.

pub mod cards;
mod gpu;

pub use gpu::{GpuImpostor, ImpostorParts};

use glam::{Mat4, UVec2, Vec2, Vec3};
use serde::Deserialize;

use crate::assets::Mesh;
use crate::math::{Camera, Projection};

/// When an impostor is re-captured, and at what resolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpostorSettings {
    /// Largest view-direction change (degrees) that keeps the capture.
    pub max_angle_deg: f32,
    /// Largest distance ratio (≥ 1) that keeps the capture.
    pub max_distance_ratio: f32,
    /// Capture side in texels (of each cell, with an atlas).
    pub resolution: u32,
    /// Capture many directions once, into an octahedral atlas, instead of one re-captured
    /// view.
    pub atlas: Option<ImpostorAtlas>,
}

impl Default for ImpostorSettings {
    fn default() -> Self {
        ImpostorSettings {
            max_angle_deg: 10.0,
            max_distance_ratio: 1.5,
            resolution: 256,
            atlas: None,
        }
    }
}

/// The most cells per side of an octahedral atlas (`atlas` in a scene).
pub const MAX_ATLAS_CELLS: u32 = 16;

/// The largest side (texels) of an impostor capture: `cells × resolution` of an atlas.
pub const MAX_ATLAS_SIDE: u32 = 8192;

/// Which view directions an octahedral atlas covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AtlasLayout {
    /// Only directions from above the horizon (`d.y ≥ 0`): twice the cells there.
    #[default]
    Hemisphere,
    /// Every direction.
    Sphere,
}

/// An octahedral impostor atlas: `cells × cells` captures, one per direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ImpostorAtlas {
    /// Cells per side.
    pub cells: u32,
    /// Directions covered.
    pub layout: AtlasLayout,
}

fn sign_not_zero(v: Vec2) -> Vec2 {
    Vec2::new(
        if v.x >= 0.0 { 1.0 } else { -1.0 },
        if v.y >= 0.0 { 1.0 } else { -1.0 },
    )
}

/// The octahedral map of a direction: a point of `[0, 1]²` (see the module docs). With
/// [`AtlasLayout::Hemisphere`] directions below the horizon map to the horizon.
pub fn octahedral_encode(d: Vec3, layout: AtlasLayout) -> Vec2 {
    match layout {
        AtlasLayout::Hemisphere => {
            let h = Vec3::new(d.x, d.y.max(0.0), d.z);
            let p = Vec2::new(h.x, h.z) / (h.x.abs() + h.y + h.z.abs()).max(1e-12);
            Vec2::new(p.x + p.y, p.x - p.y) * 0.5 + Vec2::splat(0.5)
        }
        AtlasLayout::Sphere => {
            let mut p = Vec2::new(d.x, d.z) / (d.x.abs() + d.y.abs() + d.z.abs()).max(1e-12);
            if d.y < 0.0 {
                p = (Vec2::ONE - Vec2::new(p.y.abs(), p.x.abs())) * sign_not_zero(p);
            }
            p * 0.5 + Vec2::splat(0.5)
        }
    }
}

/// The unit direction at a point of the octahedral map (inverse of [`octahedral_encode`]).
pub fn octahedral_decode(uv: Vec2, layout: AtlasLayout) -> Vec3 {
    let f = uv * 2.0 - Vec2::ONE;
    match layout {
        AtlasLayout::Hemisphere => {
            let p = Vec2::new(f.x + f.y, f.x - f.y) * 0.5;
            Vec3::new(p.x, 1.0 - p.x.abs() - p.y.abs(), p.y).normalize()
        }
        AtlasLayout::Sphere => {
            let y = 1.0 - f.x.abs() - f.y.abs();
            let p = if y < 0.0 {
                (Vec2::ONE - Vec2::new(f.y.abs(), f.x.abs())) * sign_not_zero(f)
            } else {
                f
            };
            Vec3::new(p.x, y, p.y).normalize()
        }
    }
}

impl ImpostorAtlas {
    /// The cell (column, row) a view direction falls in.
    pub fn cell_of(&self, direction: Vec3) -> UVec2 {
        let n = self.cells.max(1);
        let uv = octahedral_encode(direction, self.layout).clamp(Vec2::ZERO, Vec2::ONE);
        (uv * n as f32).as_uvec2().min(UVec2::splat(n - 1))
    }

    /// The direction a cell was captured from (its centre on the map).
    pub fn cell_direction(&self, cell: UVec2) -> Vec3 {
        let n = self.cells.max(1) as f32;
        octahedral_decode((cell.as_vec2() + Vec2::splat(0.5)) / n, self.layout)
    }

    /// Every cell, row by row.
    pub fn cells(&self) -> impl Iterator<Item = UVec2> + use<> {
        let n = self.cells.max(1);
        (0..n * n).map(move |k| UVec2::new(k % n, k / n))
    }
}

/// Instances of one object drawn as impostors.
#[derive(Debug, Clone, PartialEq)]
pub struct ImpostorGroup {
    /// The object captured (index into the scene's objects; it is not drawn itself).
    pub object: usize,
    /// Where instances stand (each shows the object moved from its own position to here).
    pub centres: Vec<Vec3>,
    /// Re-capture policy.
    pub settings: ImpostorSettings,
    /// Instances nearer to the eye than this are drawn as the real mesh (0 = never).
    pub near_distance: f32,
}

/// Splits instance positions into those nearer than `near_distance` to `eye` (drawn as the
/// real mesh) and the rest (impostors), the latter sorted front to back (nearest first), so
/// that overlapping alpha-tested quads are mostly rejected by the depth test before their
/// texture is sampled.
pub fn split_near_far(centres: &[Vec3], eye: Vec3, near_distance: f32) -> (Vec<Vec3>, Vec<Vec3>) {
    let (near, mut far): (Vec<Vec3>, Vec<Vec3>) = centres
        .iter()
        .partition(|c| c.distance(eye) < near_distance);
    far.sort_by(|a, b| a.distance_squared(eye).total_cmp(&b.distance_squared(eye)));
    (near, far)
}

/// The bounding sphere of `mesh` under `model` (centre of the bounds, farthest vertex).
pub fn bounding_sphere(mesh: &Mesh, model: Mat4) -> (Vec3, f32) {
    let (lo, hi) = mesh.bounds();
    let centre = model.transform_point3((lo + hi) * 0.5);
    let radius = mesh
        .vertices
        .iter()
        .map(|v| {
            model
                .transform_point3(Vec3::from(v.position))
                .distance(centre)
        })
        .fold(0.0f32, f32::max)
        .max(1e-4);
    (centre, radius)
}

/// An orthographic camera looking at the sphere from `direction` (unit, from the centre
/// towards the eye) that frames it exactly: height `2r`, eye at `3r`.
pub fn capture_camera(centre: Vec3, radius: f32, direction: Vec3) -> Camera {
    let dir = direction.normalize_or(Vec3::Z);
    let up = if dir.cross(Vec3::Y).length_squared() < 1e-6 {
        Vec3::Z
    } else {
        Vec3::Y
    };
    Camera {
        position: centre + dir * (3.0 * radius),
        target: centre,
        up,
        projection: Projection::Orthographic {
            height: 2.0 * radius,
        },
        near: radius,
        far: 5.0 * radius,
    }
}

/// The part of an impostor card the object covers when captured from `direction` by
/// [`capture_camera`]: `[x0, y0, x1, y1]` as fractions of the card (the square of side `2r`
/// around the sphere's centre; x along the camera's right, y up), widened by `margin` (a
/// fraction of the card) and clamped to it. The card is drawn trimmed to this rectangle: the
/// rest of the square is transparent, and not rasterising it saves fragment work (a standing
/// tree fills about 57 % of its square). The rectangle bounds the projected vertices, so it
/// holds the silhouette whatever the mesh's shape.
pub fn silhouette_rect(
    mesh: &Mesh,
    model: Mat4,
    (centre, radius): (Vec3, f32),
    direction: Vec3,
    margin: f32,
) -> [f32; 4] {
    let view = capture_camera(centre, radius, direction).view();
    let to_view = view * model;
    let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    for v in &mesh.vertices {
        let q = to_view.transform_point3(Vec3::from(v.position));
        lo = lo.min(Vec2::new(q.x, q.y));
        hi = hi.max(Vec2::new(q.x, q.y));
    }
    if lo.x > hi.x {
        return [0.0, 0.0, 1.0, 1.0];
    }
    let card = |p: Vec2| p / (2.0 * radius.max(1e-6)) + Vec2::splat(0.5);
    let lo = (card(lo) - Vec2::splat(margin)).clamp(Vec2::ZERO, Vec2::ONE);
    let hi = (card(hi) + Vec2::splat(margin)).clamp(Vec2::ZERO, Vec2::ONE);
    [lo.x, lo.y, hi.x, hi.y]
}

/// Capture bookkeeping of one group.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ImpostorState {
    /// Direction and distance of the current capture.
    pub captured: Option<(Vec3, f32)>,
    /// Captures made so far.
    pub captures: u64,
    /// How many times the instances drawn as the real mesh changed (the first split
    /// included).
    pub switches: u64,
}

impl ImpostorState {
    /// Whether the view `(direction, distance)` needs a new capture under `settings`. An
    /// atlas is captured once: it holds every direction, and its orthographic views do not
    /// depend on the distance.
    pub fn needs_capture(
        &self,
        direction: Vec3,
        distance: f32,
        settings: &ImpostorSettings,
    ) -> bool {
        let Some((d, r)) = self.captured else {
            return true;
        };
        if settings.atlas.is_some() {
            return false;
        }
        let angle = d.dot(direction).clamp(-1.0, 1.0).acos().to_degrees();
        let ratio = (distance / r.max(1e-6)).max(r / distance.max(1e-6));
        angle > settings.max_angle_deg || ratio > settings.max_distance_ratio
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_capture_camera_frames_the_bounding_sphere() {
        let mesh = Mesh::uv_sphere(2.0, 16, 8);
        let (c, r) = bounding_sphere(&mesh, Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0)));
        assert!((c - Vec3::new(1.0, 2.0, 3.0)).length() < 1e-4 && (r - 2.0).abs() < 1e-3);
        let cam = capture_camera(c, r, Vec3::X);
        let vp = cam.view_projection(1.0);
        // The sphere's rim touches the image edges.
        let edge = vp.project_point3(c + Vec3::Y * r);
        assert!((edge.y - 1.0).abs() < 1e-4, "{edge}");
        let side = vp.project_point3(c + Vec3::Z * r);
        assert!((side.x.abs() - 1.0).abs() < 1e-4, "{side}");
    }

    #[test]
    fn silhouette_rects_bound_the_object_on_its_card() {
        // A sphere fills its card from every side.
        let sphere = Mesh::uv_sphere(1.0, 32, 16);
        let bounds = bounding_sphere(&sphere, Mat4::IDENTITY);
        for d in [Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, -1.0).normalize()] {
            let r = silhouette_rect(&sphere, Mat4::IDENTITY, bounds, d, 0.0);
            assert!(
                r.iter()
                    .zip([0.0, 0.0, 1.0, 1.0])
                    .all(|(a, b)| (a - b).abs() < 0.01),
                "{r:?}"
            );
        }
        // A tall thin cylinder: narrow from the side, a small square from above.
        let stick = Mesh::cylinder(0.1, 2.0, 16);
        let bounds = bounding_sphere(&stick, Mat4::IDENTITY);
        let side = silhouette_rect(&stick, Mat4::IDENTITY, bounds, Vec3::Z, 0.0);
        let w = side[2] - side[0];
        assert!(
            (w - 0.2 / (2.0 * bounds.1)).abs() < 0.01 && side[3] - side[1] > 0.98,
            "{side:?}"
        );
        let top = silhouette_rect(&stick, Mat4::IDENTITY, bounds, Vec3::Y, 0.0);
        assert!(top[2] - top[0] < 0.11 && top[3] - top[1] < 0.11, "{top:?}");
        // The margin widens it, within the card.
        let m = silhouette_rect(&stick, Mat4::IDENTITY, bounds, Vec3::Z, 0.05);
        assert!((m[0] - (side[0] - 0.05)).abs() < 1e-5 && m[3] == 1.0);
        // The y axis points up: a tree (trunk at the bottom) leans no way but up.
        let tree = Mesh::tree(2.0, 12);
        let bounds = bounding_sphere(&tree, Mat4::IDENTITY);
        let r = silhouette_rect(&tree, Mat4::IDENTITY, bounds, Vec3::Z, 0.0);
        assert!(
            r[0] > 0.15 && r[2] < 0.85,
            "a tree is narrower than its square: {r:?}"
        );
    }

    #[test]
    fn near_instances_become_real_meshes_and_far_ones_are_sorted_front_to_back() {
        let c = [
            Vec3::ZERO,
            Vec3::new(5.0, 0.0, 0.0),
            Vec3::new(20.0, 0.0, 0.0),
        ];
        let (near, far) = split_near_far(&c, Vec3::ZERO, 6.0);
        assert_eq!((near.len(), far.len()), (2, 1));
        let (near, far) = split_near_far(&c, Vec3::ZERO, 0.0);
        assert_eq!((near.len(), far.len()), (0, 3));
        // Far ones come nearest first, whatever the input order.
        let eye = Vec3::new(30.0, 0.0, 0.0);
        let (_, far) = split_near_far(&c, eye, 0.0);
        assert_eq!(far, vec![c[2], c[1], c[0]]);
    }

    #[test]
    fn recapture_on_angle_or_distance() {
        let s = ImpostorSettings {
            max_angle_deg: 10.0,
            max_distance_ratio: 1.5,
            resolution: 64,
            atlas: None,
        };
        let mut st = ImpostorState::default();
        assert!(st.needs_capture(Vec3::Z, 10.0, &s));
        st.captured = Some((Vec3::Z, 10.0));
        let turned = |deg: f32| {
            let a = deg.to_radians();
            Vec3::new(a.sin(), 0.0, a.cos())
        };
        assert!(!st.needs_capture(turned(5.0), 10.0, &s));
        assert!(st.needs_capture(turned(15.0), 10.0, &s));
        assert!(!st.needs_capture(Vec3::Z, 14.0, &s));
        assert!(st.needs_capture(Vec3::Z, 16.0, &s));
        assert!(st.needs_capture(Vec3::Z, 6.0, &s));
    }

    fn random_directions(n: usize) -> Vec<Vec3> {
        let mut state = 0x2545_f491_u32;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as f32 / u32::MAX as f32 * 2.0 - 1.0
        };
        (0..n)
            .map(|_| Vec3::new(next(), next(), next()))
            .filter(|v| v.length() > 0.1 && v.length() <= 1.0)
            .map(Vec3::normalize)
            .collect()
    }

    #[test]
    fn octahedral_decode_inverts_encode_over_each_layouts_directions() {
        for layout in [AtlasLayout::Sphere, AtlasLayout::Hemisphere] {
            for d in random_directions(4000) {
                let d = if layout == AtlasLayout::Hemisphere {
                    Vec3::new(d.x, d.y.abs(), d.z)
                } else {
                    d
                };
                let uv = octahedral_encode(d, layout);
                assert!(
                    uv.cmpge(Vec2::ZERO).all() && uv.cmple(Vec2::ONE).all(),
                    "{uv}"
                );
                let back = octahedral_decode(uv, layout);
                assert!(back.distance(d) < 1e-5, "{layout:?}: {d} -> {uv} -> {back}");
            }
        }
        // The poles and the horizon land where the layouts put them.
        let c = octahedral_encode(Vec3::Y, AtlasLayout::Sphere);
        assert!(c.distance(Vec2::splat(0.5)) < 1e-6);
        let down = octahedral_encode(-Vec3::Y, AtlasLayout::Sphere);
        assert!(
            (down - Vec2::splat(0.5))
                .abs()
                .cmpge(Vec2::splat(0.5 - 1e-6))
                .all()
        );
        let up = octahedral_encode(Vec3::Y, AtlasLayout::Hemisphere);
        assert!(up.distance(Vec2::splat(0.5)) < 1e-6);
        // The hemisphere's horizon is the square's border: no cell is wasted below it.
        let side = octahedral_encode(Vec3::X, AtlasLayout::Hemisphere);
        assert!(side.distance(Vec2::ONE) < 1e-6, "{side}");
    }

    #[test]
    fn each_direction_falls_in_a_cell_whose_view_is_near_it() {
        for layout in [AtlasLayout::Sphere, AtlasLayout::Hemisphere] {
            let mut worst_by_size = Vec::new();
            for cells in [4, 8, 16] {
                let atlas = ImpostorAtlas { cells, layout };
                // A cell's centre direction maps back into that cell.
                for cell in atlas.cells() {
                    assert_eq!(atlas.cell_of(atlas.cell_direction(cell)), cell);
                }
                let mut worst = 0.0f32;
                for d in random_directions(4000) {
                    let d = if layout == AtlasLayout::Hemisphere {
                        Vec3::new(d.x, d.y.abs(), d.z)
                    } else {
                        d
                    };
                    let c = atlas.cell_direction(atlas.cell_of(d));
                    worst = worst.max(c.dot(d).clamp(-1.0, 1.0).acos().to_degrees());
                }
                worst_by_size.push(worst);
            }
            // Finer atlases are closer: the error halves (about) with each doubling; measured
            // about 135° / cells for the hemisphere (16.7° at 8) and 230° / cells for the
            // whole sphere (28.6° at 8).
            assert!(
                worst_by_size[1] < worst_by_size[0] * 0.7
                    && worst_by_size[2] < worst_by_size[1] * 0.7,
                "{layout:?} {worst_by_size:?}"
            );
            let limit = if layout == AtlasLayout::Hemisphere {
                18.0
            } else {
                30.0
            };
            assert!(worst_by_size[1] < limit, "{layout:?} {worst_by_size:?}");
        }
    }
}
