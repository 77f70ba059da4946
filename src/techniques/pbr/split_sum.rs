//! The split-sum table of image-based lighting (techniques.md §13): a surface's specular
//! reflection of an environment is split (Karis 2013) into the environment filtered by the
//! lobe and the lobe's directional albedo, `∫ f·(n·l) dω_l = F0·A + B`, which depends on
//! `n·v` and roughness only:
//!
//! `A = ∫ (1 − F_c)·D·V·4(n·l)(v·h)/(n·h) …`, `B = ∫ F_c·…` with `F_c = (1 − v·h)⁵`,
//!
//! estimated by importance-sampling GGX's distribution of half vectors with a Hammersley
//! sequence: each sample `h` gives `l = 2(v·h)h − v` and the weight
//! `G₂·(v·h) / ((n·h)(n·v))` (the BRDF times `n·l` over the sample's density). The table
//! also gives the energy single scattering loses, `1 − (A + B)` with `F0 = 1`, which the
//! multiple-scattering compensation gives back (Fdez-Agüera 2019):
//! `specular = (F0·A + B)·(1 + F0·(1/(A + B) − 1))`.
//!
//! WGSL twin: `brdf_table.wgsl` (a compute pass at startup fills the table's texture).

use std::f32::consts::PI;

use glam::Vec3;

use super::{MIN_ALPHA, smith_visibility};

/// Texels a side of the table (n·v across, roughness down).
pub const TABLE_SIDE: u32 = 32;

/// Samples per texel.
pub const TABLE_SAMPLES: u32 = 512;

/// The `i`-th of `n` points of the Hammersley set in the unit square.
pub fn hammersley(i: u32, n: u32) -> (f32, f32) {
    (
        i as f32 / n as f32,
        i.reverse_bits() as f32 * 2.328_306_4e-10,
    )
}

/// GGX's half vector (around +z) for the point `(u1, u2)` of the unit square, distributed
/// with density `D(h)·(n·h)`.
pub fn ggx_half_vector(u1: f32, u2: f32, alpha: f32) -> Vec3 {
    let a2 = alpha * alpha;
    let cos2 = ((1.0 - u2) / (1.0 + (a2 - 1.0) * u2)).clamp(0.0, 1.0);
    let (cos, sin) = (cos2.sqrt(), (1.0 - cos2).sqrt());
    let phi = 2.0 * PI * u1;
    Vec3::new(sin * phi.cos(), sin * phi.sin(), cos)
}

/// `(A, B)` at `n·v` and perceptual `roughness`, from `samples` half vectors.
pub fn split_sum(n_v: f32, roughness: f32, samples: u32) -> (f32, f32) {
    let n_v = n_v.clamp(1e-4, 1.0);
    let r = roughness.clamp(0.0, 1.0);
    let alpha = (r * r).max(MIN_ALPHA);
    let v = Vec3::new((1.0 - n_v * n_v).sqrt(), 0.0, n_v);
    let (mut a, mut b) = (0.0f32, 0.0f32);
    for i in 0..samples {
        let (u1, u2) = hammersley(i, samples);
        let h = ggx_half_vector(u1, u2, alpha);
        let v_h = v.dot(h);
        let l = 2.0 * v_h * h - v;
        let (n_l, n_h) = (l.z, h.z);
        if n_l <= 0.0 || v_h <= 0.0 {
            continue;
        }
        // f·(n·l)/pdf with pdf = D·(n·h)/(4·(v·h)) and f = D·V·F:
        // V·F·4·(v·h)·(n·l)/(n·h).
        let weight = smith_visibility(n_v, n_l, alpha) * 4.0 * v_h * n_l / n_h;
        let fc = (1.0 - v_h).powi(5);
        a += (1.0 - fc) * weight;
        b += fc * weight;
    }
    (a / samples as f32, b / samples as f32)
}

/// The table's texel `(x, y)`: `n·v` and roughness at its centre.
pub fn table_coordinates(x: u32, y: u32) -> (f32, f32) {
    let at = |c: u32| (c as f32 + 0.5) / TABLE_SIDE as f32;
    (at(x), at(y))
}

/// The specular part of the light around a surface, per unit of that light: the lobe's
/// albedo `F0·A + B`, and with `compensate` the energy single scattering loses given back,
/// times `1 + F0·(1/(A + B) − 1)`.
pub fn specular_albedo(f0: Vec3, (a, b): (f32, f32), compensate: bool) -> Vec3 {
    let single = f0 * a + Vec3::splat(b);
    if !compensate {
        return single;
    }
    let e = (a + b).max(1e-4);
    single * (Vec3::ONE + f0 * (1.0 / e - 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::techniques::pbr::{PbrSurface, directional_albedo};

    #[test]
    fn a_smooth_surface_reflects_everything_and_head_on_nothing_is_grazing() {
        // Roughness 0 is a mirror: A + B = 1 at every angle; head-on, F_c = 0, so B = 0.
        for n_v in [0.2, 0.5, 1.0] {
            let (a, b) = split_sum(n_v, 0.0, TABLE_SAMPLES);
            assert!((a + b - 1.0).abs() < 0.01, "n·v {n_v}: {a} + {b}");
        }
        let (a, b) = split_sum(1.0, 0.0, TABLE_SAMPLES);
        assert!((a - 1.0).abs() < 0.01 && b.abs() < 0.01, "{a}, {b}");
    }

    #[test]
    fn the_table_is_the_lobes_albedo_integrated_another_way() {
        // Importance sampling against the midpoint rule over the hemisphere: F0 = 1 gives
        // A + B, F0 = 0 gives B (a black metal: no diffuse, Fresnel's grazing part alone).
        for roughness in [0.4f32, 0.7, 1.0] {
            for n_v in [0.9f32, 0.5] {
                let (a, b) = split_sum(n_v, roughness, 4096);
                let white = PbrSurface {
                    base: Vec3::ONE,
                    metallic: 1.0,
                    roughness,
                };
                let black = PbrSurface {
                    base: Vec3::ZERO,
                    metallic: 1.0,
                    roughness,
                };
                let one = directional_albedo(&white, n_v, 400).x;
                let zero = directional_albedo(&black, n_v, 400).x;
                assert!(
                    (a + b - one).abs() < 0.01,
                    "r {roughness}, n·v {n_v}: {} vs {one}",
                    a + b
                );
                assert!(
                    (b - zero).abs() < 0.01,
                    "r {roughness}, n·v {n_v}: {b} vs {zero}"
                );
            }
        }
    }

    #[test]
    fn compensation_gives_a_white_metal_all_its_energy_back() {
        for roughness in [0.2, 0.6, 1.0] {
            let ab = split_sum(0.7, roughness, TABLE_SAMPLES);
            let single = specular_albedo(Vec3::ONE, ab, false).x;
            let full = specular_albedo(Vec3::ONE, ab, true).x;
            assert!((full - 1.0).abs() < 1e-4, "r {roughness}: {full}");
            assert!(single <= 1.0 + 1e-3);
        }
    }
}
