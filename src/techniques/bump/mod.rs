//! Bump mapping (techniques.md §4): a height field `b(u, v)` over the surface perturbs the normal
//! per pixel, the geometry stays as it is (the silhouette does not change):
//!
//! `n' = normalize(n - b_v (n × p_u) + b_u (n × p_v))`
//!
//! with `p_u`, `p_v` the surface derivatives (tangent and bitangent of the mesh's tangent
//! frame) and `b_u`, `b_v` the height derivatives, taken by central differences in texel
//! space and scaled by a user `strength`: `b_u = strength·(h[x+1] - h[x-1])/2`.
//!
//! On the plane z = 0 with `n = ẑ`, `p_u = x̂`, `p_v = ŷ` this gives `n' ∝ (-b_u, -b_v, 1)`.
//! WGSL twin: `bump_normal` in `bump.wgsl`.
//!
//! Orientation: the slide's formula assumes `p_u × p_v` points along `n` (a right-handed
//! frame). Images are stored top row first, so with `v` running down the image most UV
//! layouts — mappa's plane grid and sphere among them — are left-handed, and the slide's
//! signs would turn bumps into dents. mappa multiplies `b_u`, `b_v` by the frame's
//! handedness `s = sign((p_u × p_v)·n)`: exactly the slide's formula for right-handed frames,
//! the same geometry for left-handed ones (in both cases `n' ∝ n - b_u·p̂_u - b_v·p̂_v` for an
//! orthonormal frame).
//!
//! Limits: the lighting changes, not the outline nor self-shadowing; strong bumps look
//! flat at grazing angles.

mod slope_map;

use glam::Vec3;

use crate::assets::Image;
use crate::gpu::TextureWrap;
pub use slope_map::{SLOPE_FORMAT, SLOPES_BINDING, SceneSlopeMaps, SlopeMapBuilder, SlopeMaps};

/// The slide's perturbed normal `normalize(n - b_v (n × p_u) + b_u (n × p_v))`, with
/// `b_u`, `b_v` times the frame's handedness `sign((p_u × p_v)·n)` (see the module docs).
pub fn bump_normal(n: Vec3, p_u: Vec3, p_v: Vec3, b_u: f32, b_v: f32) -> Vec3 {
    let s = if p_u.cross(p_v).dot(n) < 0.0 {
        -1.0
    } else {
        1.0
    };
    (n - s * b_v * n.cross(p_u) + s * b_u * n.cross(p_v)).normalize_or(n)
}

/// [`bump_normal`] for the orthonormal frame the renderer builds (`t`, `b = w (n × t)`,
/// `n`, `w = ±1`): there `n × p_u = w·b`, `n × p_v = -w·t` and the handedness sign is `w`,
/// so the slide's formula reduces to `normalize(n - b_u t - b_v b)`, the tangent-space
/// `(-b_u, -b_v, 1)`, for fewer operations a pixel.
pub fn bump_normal_orthonormal(n: Vec3, t: Vec3, b: Vec3, b_u: f32, b_v: f32) -> Vec3 {
    (n - b_u * t - b_v * b).normalize_or(n)
}

/// Height (red channel, linear) at texel `(x, y)`, wrapping around the edges.
pub fn height_at(height: &Image, x: i64, y: i64) -> f32 {
    let (w, h) = (height.width as i64, height.height as i64);
    height.texel_linear(x.rem_euclid(w) as u32, y.rem_euclid(h) as u32)[0]
}

/// Height at texel `(x, y)`, indices past an edge wrapped as a sampler with `wrap` does
/// for the texel next to the edge: repeat tiles, clamp and mirror reuse the edge texel.
pub fn height_at_wrapped(height: &Image, x: i64, y: i64, wrap: TextureWrap) -> f32 {
    match wrap {
        TextureWrap::Repeat => height_at(height, x, y),
        TextureWrap::Clamp | TextureWrap::Mirror => {
            let x = x.clamp(0, height.width as i64 - 1) as u32;
            let y = y.clamp(0, height.height as i64 - 1) as u32;
            height.texel_linear(x, y)[0]
        }
    }
}

/// `(b_u, b_v)` at texel `(x, y)`: central differences of the height field in texel
/// space (wrapping), times `strength`.
pub fn height_gradient(height: &Image, x: u32, y: u32, strength: f32) -> (f32, f32) {
    let [b_u, b_v] = height_slope(height, x, y, TextureWrap::Repeat);
    (b_u * strength, b_v * strength)
}

/// The central differences `((h[x+1] - h[x-1]) / 2, (h[y+1] - h[y-1]) / 2)` at texel
/// `(x, y)`, neighbours past an edge wrapped as `wrap` wraps them.
pub fn height_slope(height: &Image, x: u32, y: u32, wrap: TextureWrap) -> [f32; 2] {
    let (x, y) = (x as i64, y as i64);
    let h = |x, y| height_at_wrapped(height, x, y, wrap);
    [
        (h(x + 1, y) - h(x - 1, y)) * 0.5,
        (h(x, y + 1) - h(x, y - 1)) * 0.5,
    ]
}

/// The slope map of `height`: [`height_slope`] at every texel, row by row (what
/// [`SlopeMapBuilder`] makes on the GPU; WGSL twin `fs_slopes` in `slopes.wgsl`).
pub fn height_slopes(height: &Image, wrap: TextureWrap) -> Vec<[f32; 2]> {
    (0..height.height)
        .flat_map(|y| (0..height.width).map(move |x| height_slope(height, x, y, wrap)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assets::ColorSpace;

    #[test]
    fn plane_ramp_tilts_the_normal_as_the_slide_says() {
        let (b_u, b_v) = (0.3, -0.2);
        let n = bump_normal(Vec3::Z, Vec3::X, Vec3::Y, b_u, b_v);
        let expected = Vec3::new(-b_u, -b_v, 1.0).normalize();
        assert!((n - expected).length() < 1e-6, "{n} vs {expected}");
    }

    #[test]
    fn left_handed_frames_tilt_against_the_slope_too() {
        // mappa's XZ plane: n = +Y, u along +X, v along +Z ((x̂ × ẑ)·ŷ < 0). Height rising
        // along +X must tilt the normal towards -X, as on the right-handed plane.
        let n = bump_normal(Vec3::Y, Vec3::X, Vec3::Z, 0.3, 0.0);
        assert!(
            n.x < 0.0 && (n - Vec3::new(-0.3, 1.0, 0.0).normalize()).length() < 1e-6,
            "{n}"
        );
    }

    #[test]
    fn the_orthonormal_form_is_the_slide_formula_in_either_handedness() {
        let mut worst = 0.0f32;
        for k in 0..200 {
            let a = k as f32 * 0.37;
            let n = Vec3::new(a.sin(), (a * 1.7).cos(), (a * 0.3).sin() + 0.2).normalize();
            let guess = Vec3::new((a * 2.3).cos(), (a * 0.9).sin(), 0.5);
            let t = (guess - n * n.dot(guess)).normalize();
            for w in [1.0, -1.0] {
                let b = w * n.cross(t);
                let (b_u, b_v) = ((a * 1.3).sin() * 2.0, (a * 0.7).cos() * 2.0);
                let slide = bump_normal(n, t, b, b_u, b_v);
                let fast = bump_normal_orthonormal(n, t, b, b_u, b_v);
                worst = worst.max((slide - fast).length());
            }
        }
        assert!(worst < 1e-5, "{worst}");
        // A mistaken sign on either term would be far off.
        let (n, t, b) = (Vec3::Z, Vec3::X, -Vec3::Y);
        assert!(
            (bump_normal(n, t, b, 0.5, 0.5) - bump_normal_orthonormal(n, t, -b, 0.5, 0.5)).length()
                > 0.1
        );
    }

    #[test]
    fn constant_height_leaves_the_normal_alone() {
        let flat = Image::from_fn(8, 8, ColorSpace::Linear, |_, _| [0.4, 0.4, 0.4, 1.0]);
        let (b_u, b_v) = height_gradient(&flat, 3, 3, 10.0);
        assert_eq!((b_u, b_v), (0.0, 0.0));
        assert_eq!(bump_normal(Vec3::Y, Vec3::X, Vec3::Z, b_u, b_v), Vec3::Y);
    }

    #[test]
    fn central_differences_of_a_ramp() {
        // h = x / 16 along u: the difference over two texels is 2/16, halved.
        let ramp = Image::from_fn(16, 4, ColorSpace::Linear, |x, _| {
            let v = x as f32 / 16.0;
            [v, v, v, 1.0]
        });
        let (b_u, b_v) = height_gradient(&ramp, 5, 1, 2.0);
        assert!((b_u - 2.0 / 16.0).abs() < 0.01, "{b_u}");
        assert_eq!(b_v, 0.0);
    }
}
