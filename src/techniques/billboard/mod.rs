//! Billboards (techniques.md §7): textured quads oriented by a desired normal `n` and an up
//! direction `u`; one of the two is kept and the other made perpendicular.
//!
//! With `n` kept: `r = normalize(u × n)`, `u' = n × r`. With the up kept (axial):
//! `n' = normalize(n - (n·u)u)`, `r = normalize(u × n')`. The slide writes `r = n × u`;
//! with `n` pointing at the viewer that basis is turned by 180° (`r` to the screen's left),
//! so mappa uses `u × n`, which keeps `r` pointing to screen right and `u'` up, and the
//! basis `(r, u', n)` right-handed.
//!
//! Modes:
//! - screen-aligned: `n` = towards the viewer along the view axis, `u` = camera up (like a
//!   sprite, but in the 3D scene: it rolls with the camera);
//! - view-plane aligned (world-oriented): `n` as above, `u` = world up (particles);
//! - viewpoint oriented: `n` = from the centre to the eye, `u` = world up (impostors;
//!   perspective-correct, but neighbours are not parallel);
//! - axial: turns about a fixed axis (default world up) to face the viewer as much as it
//!   can (trees, beams); seen along the axis it thins like a playing card, which crossed
//!   axial billboards mitigate: two quads at 90° about the axis, and with `quads = 3` a
//!   third across the axis, the one still visible when the group is seen from above.
//!
//! WGSL twin: `billboard_basis` in `billboard.wgsl`.

pub mod cards;
mod gpu;
mod sprites;

pub use gpu::{
    BillboardDebug, BillboardGroup, BillboardRenderer, BillboardTexture, GpuBillboards, Sprite,
};
pub use sprites::{GpuSprite, SpriteRenderer};

use glam::Vec3;
use serde::Deserialize;

/// Instance positions ordered back to front from `eye` (farthest first), the order
/// alpha-blended billboards of one group are drawn in: blending without depth writes is
/// right only when what is behind is drawn first.
pub fn back_to_front(centres: &[Vec3], eye: Vec3) -> Vec<Vec3> {
    let mut sorted = centres.to_vec();
    sorted.sort_by(|a, b| b.distance_squared(eye).total_cmp(&a.distance_squared(eye)));
    sorted
}

/// How a billboard is oriented.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BillboardMode {
    /// Facing the view plane, camera up.
    #[default]
    ScreenAligned,
    /// Facing the view plane, world up.
    ViewPlane,
    /// Facing the eye, world up.
    Viewpoint,
    /// Turning about the axis towards the eye.
    Axial,
    /// Several axial quads at fixed angles about the axis.
    CrossedAxial,
}

impl BillboardMode {
    /// The number the WGSL switches on.
    pub fn shader_mode(self) -> u32 {
        match self {
            BillboardMode::ScreenAligned => 0,
            BillboardMode::ViewPlane => 1,
            BillboardMode::Viewpoint => 2,
            BillboardMode::Axial | BillboardMode::CrossedAxial => 3,
        }
    }
}

/// What a billboard's basis depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BillboardView {
    /// Eye position.
    pub eye: Vec3,
    /// Unit viewing direction (towards the scene).
    pub forward: Vec3,
    /// Unit camera up (in the view plane).
    pub up: Vec3,
}

/// A right-handed orthonormal basis: `right × up = normal`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Basis {
    /// Screen right.
    pub right: Vec3,
    /// Up.
    pub up: Vec3,
    /// Towards the viewer.
    pub normal: Vec3,
}

/// The basis that keeps the normal `n` and makes `u` perpendicular to it:
/// `r = normalize(u × n)` (`fallback_up` where `u ∥ n`), `u′ = n × r`.
pub fn keep_normal(n: Vec3, u: Vec3, fallback_up: Vec3) -> Basis {
    let mut r = u.cross(n);
    if r.length_squared() < 1e-12 {
        r = fallback_up.cross(n);
    }
    let r = r.normalize_or(Vec3::X);
    Basis {
        right: r,
        up: n.cross(r),
        normal: n,
    }
}

/// The basis of a billboard at `centre` seen from `view` (`axis` is the world up, or the
/// axis of axial billboards).
pub fn billboard_basis(
    mode: BillboardMode,
    centre: Vec3,
    view: &BillboardView,
    axis: Vec3,
) -> Basis {
    let towards_viewer = -view.forward;
    match mode {
        BillboardMode::ScreenAligned => keep_normal(towards_viewer, view.up, axis),
        BillboardMode::ViewPlane => keep_normal(towards_viewer, axis, view.up),
        BillboardMode::Viewpoint => {
            let n = (view.eye - centre).normalize_or(towards_viewer);
            keep_normal(n, axis, view.up)
        }
        BillboardMode::Axial | BillboardMode::CrossedAxial => {
            let u = axis.normalize_or(Vec3::Y);
            let to_eye = view.eye - centre;
            let mut n = to_eye - to_eye.dot(u) * u;
            if n.length_squared() < 1e-12 {
                // Seen exactly along the axis: face the view direction's projection.
                n = towards_viewer - towards_viewer.dot(u) * u;
            }
            let n = n.normalize_or(u.any_orthonormal_vector());
            Basis {
                right: u.cross(n),
                up: u,
                normal: n,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blended_instances_are_ordered_farthest_first() {
        let c = [
            Vec3::ZERO,
            Vec3::new(0.0, 0.0, -5.0),
            Vec3::new(0.0, 0.0, 2.0),
        ];
        let eye = Vec3::new(0.0, 0.0, 10.0);
        assert_eq!(back_to_front(&c, eye), vec![c[1], c[0], c[2]]);
        let behind = Vec3::new(0.0, 0.0, -10.0);
        assert_eq!(back_to_front(&c, behind), vec![c[2], c[0], c[1]]);
    }

    fn random_views() -> Vec<(BillboardView, Vec3)> {
        let mut seed = 12345u32;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed as f32 / u32::MAX as f32 * 2.0 - 1.0
        };
        (0..200)
            .map(|_| {
                let forward = Vec3::new(next(), next(), next()).normalize_or(Vec3::NEG_Z);
                let up = Vec3::new(next(), next(), next())
                    .reject_from(forward)
                    .normalize_or(Vec3::Y);
                let eye = Vec3::new(next(), next(), next()) * 10.0;
                let centre = Vec3::new(next(), next(), next()) * 5.0;
                (BillboardView { eye, forward, up }, centre)
            })
            .collect()
    }

    #[test]
    fn every_mode_gives_an_orthonormal_right_handed_basis() {
        for (view, centre) in random_views() {
            for mode in [
                BillboardMode::ScreenAligned,
                BillboardMode::ViewPlane,
                BillboardMode::Viewpoint,
                BillboardMode::Axial,
            ] {
                let b = billboard_basis(mode, centre, &view, Vec3::Y);
                for v in [b.right, b.up, b.normal] {
                    assert!((v.length() - 1.0).abs() < 1e-4, "{mode:?} {b:?}");
                }
                assert!(b.right.dot(b.up).abs() < 1e-4 && b.up.dot(b.normal).abs() < 1e-4);
                assert!(
                    (b.right.cross(b.up) - b.normal).length() < 1e-4,
                    "{mode:?}: left-handed"
                );
            }
        }
    }

    #[test]
    fn each_mode_keeps_what_it_promises() {
        for (view, centre) in random_views() {
            let s = billboard_basis(BillboardMode::ScreenAligned, centre, &view, Vec3::Y);
            assert!((s.normal + view.forward).length() < 1e-5 && (s.up - view.up).length() < 1e-4);
            let v = billboard_basis(BillboardMode::Viewpoint, centre, &view, Vec3::Y);
            assert!(
                (v.normal - (view.eye - centre).normalize()).length() < 1e-5,
                "faces the eye"
            );
            let a = billboard_basis(BillboardMode::Axial, centre, &view, Vec3::Y);
            assert_eq!(a.up, Vec3::Y, "axial up stays the axis");
            let to_eye = view.eye - centre;
            assert!(a.normal.dot(to_eye) >= -1e-4, "axial faces the viewer side");
        }
    }

    #[test]
    fn right_points_to_screen_right_unlike_the_slide() {
        let view = BillboardView {
            eye: Vec3::new(0.0, 0.0, 5.0),
            forward: Vec3::NEG_Z,
            up: Vec3::Y,
        };
        let b = billboard_basis(BillboardMode::ScreenAligned, Vec3::ZERO, &view, Vec3::Y);
        assert!((b.right - Vec3::X).length() < 1e-6);
        // The slide's r = n × u would point to screen left.
        assert!((b.normal.cross(view.up) + Vec3::X).length() < 1e-6);
    }
}
