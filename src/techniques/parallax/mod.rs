//! Parallax occlusion mapping (techniques.md §11): the height field of bump mapping seen
//! with depth. Where bump mapping only tilts the normal, parallax occlusion mapping moves
//! the texture lookup to where the view ray would meet the height field if the surface were
//! carved `depth` deep below its polygon, so bricks hide the mortar behind them at grazing
//! angles. The polygon and its silhouette do not change.
//!
//! With `v = (v_t, v_b, v_n)` the unit direction towards the eye in the tangent frame
//! (`t = ∂p/∂u`, `b = ∂p/∂v`, `n`) and the carved depth `d(uv) = 1 − h(uv)` (`h` in 0..1,
//! white is high, as in Blender's and three.js's displacement maps), the ray entering at
//! `uv₀` reaches depth `s` (0..1) at
//!
//! `uv(s) = uv₀ − s · depth · (v_t, v_b) / v_n`
//!
//! A linear search steps `s` by `1/steps` until the ray is below the field (`s ≥ d(uv(s))`),
//! then `refine` halvings of the last step (a binary search) place the hit; the lookup
//! uses `uv(s_hit)`. The result is within `1/(steps · 2^refine)` of the ray's first
//! crossing that the linear search finds; a feature thinner than one step can be missed,
//! which is the technique's artefact ("slicing" at grazing angles). Rays that look along
//! or under the surface (`v_n ≤ 0`) keep `uv₀`. Self-shadowing is not done.
//!
//! Limits: texture coordinates are assumed to have the same scale along `u` and `v` as the
//! tangent frame (depth is in UV units); the outline stays the polygon's; the shading
//! normal comes from the bump map or normal map at the moved lookup, if the material has
//! one. WGSL twin: `parallax_occlusion_uv` in `parallax.wgsl`; `tests/parallax.rs` holds the
//! two together.

use glam::{Vec2, Vec3};
use serde::Deserialize;

/// Most linear-search steps a material may ask for.
pub const MAX_STEPS: u32 = 64;
/// Most binary refinement halvings a material may ask for.
pub const MAX_REFINE: u32 = 8;

/// A material's parallax occlusion mapping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParallaxSettings {
    /// How deep the height field is carved, in UV units (0.02–0.1 is typical).
    pub depth: f32,
    /// Linear-search steps (1..=[`MAX_STEPS`]).
    pub steps: u32,
    /// Binary refinement halvings after the linear search (0..=[`MAX_REFINE`]).
    pub refine: u32,
}

impl Default for ParallaxSettings {
    fn default() -> Self {
        ParallaxSettings {
            depth: 0.05,
            steps: 24,
            refine: 5,
        }
    }
}

/// `parallax = { depth, steps, refine }` in a material (needs its `height_map`); the
/// ranges are in `scene::ranges`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParallaxDesc {
    /// Carved depth in UV units.
    #[serde(default = "default_depth")]
    pub depth: f32,
    /// Linear-search steps.
    #[serde(default = "default_steps")]
    pub steps: u32,
    /// Binary refinement halvings.
    #[serde(default = "default_refine")]
    pub refine: u32,
}

fn default_depth() -> f32 {
    ParallaxSettings::default().depth
}
fn default_steps() -> u32 {
    ParallaxSettings::default().steps
}
fn default_refine() -> u32 {
    ParallaxSettings::default().refine
}

impl From<ParallaxDesc> for ParallaxSettings {
    fn from(d: ParallaxDesc) -> Self {
        ParallaxSettings {
            depth: d.depth,
            steps: d.steps,
            refine: d.refine,
        }
    }
}

/// The lookup `uv(s_hit)` for the ray entering at `uv0` towards the eye direction `view`
/// (tangent frame, unit), over the height field `height` (0..1, 1 = the polygon's level).
/// The loop bounds are the settings' (clamped to [`MAX_STEPS`] and [`MAX_REFINE`]).
pub fn parallax_occlusion_uv(
    height: impl Fn(Vec2) -> f32,
    uv0: Vec2,
    view: Vec3,
    settings: &ParallaxSettings,
) -> Vec2 {
    if view.z <= 0.0 {
        return uv0;
    }
    let shift = Vec2::new(view.x, view.y) * (settings.depth / view.z);
    let steps = settings.steps.clamp(1, MAX_STEPS);
    let layer = 1.0 / steps as f32;
    // Linear search: the first sample depth at or below the carved surface.
    let mut s = 0.0f32;
    let mut i = 0;
    while i < steps && s < 1.0 - height(uv0 - shift * s) {
        s += layer;
        i += 1;
    }
    // Binary refinement between the last sample above and the first one below.
    let (mut above, mut below) = ((s - layer).max(0.0), s);
    for _ in 0..settings.refine.min(MAX_REFINE) {
        let mid = 0.5 * (above + below);
        if mid < 1.0 - height(uv0 - shift * mid) {
            above = mid;
        } else {
            below = mid;
        }
    }
    uv0 - shift * below
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(steps: u32, refine: u32) -> ParallaxSettings {
        ParallaxSettings {
            depth: 0.1,
            steps,
            refine,
        }
    }

    #[test]
    fn a_field_at_the_polygon_s_level_moves_nothing() {
        let v = Vec3::new(0.6, -0.3, 0.74).normalize();
        let uv = Vec2::new(0.3, 0.7);
        assert_eq!(parallax_occlusion_uv(|_| 1.0, uv, v, &settings(16, 4)), uv);
    }

    #[test]
    fn a_flat_field_carved_d_deep_shifts_by_d_depth_v_over_v_n() {
        // Analytic: the ray meets the plane at depth d = 1 − h, uv₀ − d·depth·v_tb/v_n.
        let v = Vec3::new(0.5, 0.2, 0.4).normalize();
        let uv = Vec2::new(0.5, 0.5);
        for h in [0.0, 0.25, 0.6] {
            let got = parallax_occlusion_uv(|_| h, uv, v, &settings(16, 8));
            let want = uv - Vec2::new(v.x, v.y) * ((1.0 - h) * 0.1 / v.z);
            assert!(
                (got - want).length() < 0.1 / 16.0 / 256.0 * 2.0,
                "{h}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn refinement_approaches_the_true_crossing_of_a_sloped_field() {
        // h = 0.3 + 3(0.5 − u), rising along the ray: the crossing solves s = 1 − h(uv(s)).
        let v = Vec3::new(0.7, 0.0, 0.3).normalize();
        let field = |p: Vec2| (0.3 + (0.5 - p.x) * 3.0).clamp(0.0, 1.0);
        let uv = Vec2::new(0.5, 0.5);
        // Solve by bisection on a fine scale.
        let k = 0.1 * v.x / v.z;
        let (mut lo, mut hi) = (0.0f32, 1.0f32);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if mid < 1.0 - field(uv - Vec2::new(k * mid, 0.0)) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let exact = uv.x - k * hi;
        let coarse = parallax_occlusion_uv(field, uv, v, &settings(8, 0)).x;
        let fine = parallax_occlusion_uv(field, uv, v, &settings(8, 6)).x;
        assert!(
            (fine - exact).abs() < (coarse - exact).abs() / 8.0,
            "{coarse} {fine} {exact}"
        );
        assert!((fine - exact).abs() <= k / 8.0 / 64.0 + 1e-6);
    }

    #[test]
    fn the_wgsl_loop_bounds_are_the_rust_ones() {
        use crate::shaders::layout::constant;
        assert_eq!(constant("lit", "PARALLAX_MAX_STEPS"), f64::from(MAX_STEPS));
        assert_eq!(
            constant("lit", "PARALLAX_MAX_REFINE"),
            f64::from(MAX_REFINE)
        );
    }

    #[test]
    fn a_ray_along_the_surface_keeps_its_lookup() {
        let uv = Vec2::new(0.1, 0.2);
        assert_eq!(
            parallax_occlusion_uv(|_| 0.0, uv, Vec3::X, &settings(8, 2)),
            uv
        );
    }
}
