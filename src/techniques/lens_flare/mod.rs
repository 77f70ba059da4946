//! Lens flares (techniques.md §9): the glare of light reflecting inside the camera's lens. A glow at
//! the light's screen position `L` and ghosts (discs, rings, hexagons) lie on the line from
//! `L` through the screen centre `C`:
//!
//! `P_i = L + t_i (C - L)`
//!
//! drawn additively, scaled by the light's visibility — the fraction of depth-tested samples
//! around `L` that see the light (an occluder removes the flare, a partial one dims it) —
//! and faded near the screen edges. A light behind the camera gives no flare.
//!
//! Positions are in normalised device coordinates (`C = (0, 0)`, y up). Sizes are fractions
//! of the screen height. WGSL twin: `flare_centre`, `edge_fade`, the quad radius and the
//! shapes of `fs_flare` (`element_radius`, `element_alpha`) in `lens_flare.wgsl`;
//! the visibility samples run in a compute pass over the frame's depth buffer.

mod gpu;

pub use gpu::{FlareRenderer, GpuFlare, VISIBILITY_READING};

use glam::{Mat4, Vec2, Vec3};
use serde::Deserialize;

use crate::math::{Light, smoothstep};

/// The shape of a flare element.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FlareShape {
    /// A soft radial glow (the light itself).
    #[default]
    Glow,
    /// A soft-edged disc.
    Disc,
    /// An annulus.
    Ring,
    /// A regular hexagon (the aperture's blades).
    Hexagon,
}

impl FlareShape {
    /// The number the WGSL switches on.
    pub fn shader_shape(self) -> u32 {
        match self {
            FlareShape::Glow => 0,
            FlareShape::Disc => 1,
            FlareShape::Ring => 2,
            FlareShape::Hexagon => 3,
        }
    }
}

/// One element of a flare.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlareElement {
    /// Position parameter along `L → C` (0 = at the light, 1 = at the centre).
    pub t: f32,
    /// Radius as a fraction of the screen height.
    pub size: f32,
    /// Shape.
    pub shape: FlareShape,
    /// Linear colour (added).
    pub color: Vec3,
}

/// A lens flare attached to one light.
#[derive(Debug, Clone, PartialEq)]
pub struct LensFlare {
    /// Index of the scene light.
    pub light: usize,
    /// Overall multiplier.
    pub intensity: f32,
    /// The elements.
    pub elements: Vec<FlareElement>,
}

/// The default flare: a glow and six ghosts.
pub fn default_elements() -> Vec<FlareElement> {
    let e = |t, size, shape, c: [f32; 3]| FlareElement {
        t,
        size,
        shape,
        color: Vec3::from(c),
    };
    vec![
        e(0.0, 0.35, FlareShape::Glow, [1.0, 0.9, 0.7]),
        e(0.35, 0.05, FlareShape::Disc, [0.3, 0.2, 0.1]),
        e(0.6, 0.09, FlareShape::Hexagon, [0.15, 0.25, 0.3]),
        e(0.9, 0.04, FlareShape::Disc, [0.25, 0.3, 0.15]),
        e(1.25, 0.12, FlareShape::Ring, [0.2, 0.1, 0.25]),
        e(1.5, 0.06, FlareShape::Hexagon, [0.3, 0.15, 0.1]),
        e(1.9, 0.18, FlareShape::Ring, [0.1, 0.2, 0.3]),
    ]
}

/// Where `light` appears on screen: NDC position and depth, or `None` when it is behind
/// the camera. A directional light sits at infinity opposite its direction.
pub fn light_screen_position(view_proj: Mat4, light: &Light) -> Option<(Vec2, f32)> {
    let clip = match *light {
        Light::Directional { direction, .. } => view_proj * (-direction).extend(0.0),
        Light::Point { position, .. } | Light::Spot { position, .. } => {
            view_proj * position.extend(1.0)
        }
    };
    if clip.w <= 1e-6 {
        return None;
    }
    let ndc = clip.truncate() / clip.w;
    Some((Vec2::new(ndc.x, ndc.y), ndc.z.min(1.0)))
}

/// `P_i = L + t_i (C - L)` with `C` the screen centre (NDC origin).
pub fn flare_centre(light: Vec2, t: f32) -> Vec2 {
    light + t * (Vec2::ZERO - light)
}

/// 1 well inside the screen, falling linearly to 0 at the edge over `margin` (NDC units);
/// 0 outside.
pub fn edge_fade(light: Vec2, margin: f32) -> f32 {
    let d = 1.0 - light.abs().max_element();
    (d / margin).clamp(0.0, 1.0)
}

/// The radius of an element's quad in NDC: `2·size` of the screen height vertically,
/// divided by the aspect `width / height` horizontally (round shapes on any screen).
pub fn element_radius(size: f32, aspect: f32) -> Vec2 {
    2.0 * size * Vec2::new(1.0 / aspect.max(1e-6), 1.0)
}

/// An element's coverage at `local` (the quad's own coordinates, −1..1 across): the glow
/// `(1 − r)³`, a disc soft from 0.8 to 1, a ring from 0.7–0.8 to 0.9–1, a hexagon whose
/// edges soften from 0.85 to 0.95 (`lens_flare.wgsl`'s `fs_flare`).
pub fn element_alpha(shape: FlareShape, local: Vec2) -> f32 {
    let r = local.length();
    match shape {
        FlareShape::Glow => (1.0 - r).max(0.0).powi(3),
        FlareShape::Disc => 1.0 - smoothstep(0.8, 1.0, r),
        FlareShape::Ring => smoothstep(0.7, 0.8, r) * (1.0 - smoothstep(0.9, 1.0, r)),
        FlareShape::Hexagon => {
            let p = local.abs();
            let hex = (p.x * 0.866_025_4 + p.y * 0.5).max(p.y);
            1.0 - smoothstep(0.85, 0.95, hex)
        }
    }
}

/// The edge margin mappa uses.
pub const EDGE_MARGIN: f32 = 0.2;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_centres_are_collinear_with_the_light_and_the_centre() {
        let l = Vec2::new(0.6, -0.35);
        for e in default_elements() {
            let p = flare_centre(l, e.t);
            assert!(
                p.perp_dot(l).abs() < 1e-6,
                "{p} is off the line through {l} and the centre"
            );
        }
        assert_eq!(flare_centre(l, 0.0), l);
        assert_eq!(flare_centre(l, 1.0), Vec2::ZERO);
        assert!(
            (flare_centre(l, 2.0) + l).length() < 1e-6,
            "t = 2 mirrors the light"
        );
    }

    #[test]
    fn lights_behind_the_camera_have_no_screen_position() {
        let cam = crate::math::Camera::default();
        let vp = cam.view_projection(1.0);
        let ahead = Light::Point {
            position: Vec3::ZERO,
            color: Vec3::ONE,
            intensity: 1.0,
            attenuation: Vec3::X,
            range: f32::INFINITY,
        };
        let behind = Light::Point {
            position: cam.position * 2.0,
            color: Vec3::ONE,
            intensity: 1.0,
            attenuation: Vec3::X,
            range: f32::INFINITY,
        };
        assert!(light_screen_position(vp, &ahead).is_some());
        assert!(light_screen_position(vp, &behind).is_none());
        // A sun shining towards the camera is in front of it.
        let sun = Light::Directional {
            direction: (cam.position - cam.target).normalize(),
            color: Vec3::ONE,
            intensity: 1.0,
        };
        let (p, depth) = light_screen_position(vp, &sun).unwrap();
        assert!(
            p.length() < 1e-4 && (depth - 1.0).abs() < 1e-4,
            "{p} {depth}"
        );
    }

    #[test]
    fn edges_fade_the_flare() {
        assert_eq!(edge_fade(Vec2::ZERO, 0.2), 1.0);
        assert!((edge_fade(Vec2::new(0.9, 0.0), 0.2) - 0.5).abs() < 1e-6);
        assert_eq!(edge_fade(Vec2::new(1.1, 0.0), 0.2), 0.0);
    }
}
