//! Physically based shading (techniques.md §13): glTF's metallic-roughness model, beside
//! the lecture's Blinn-Phong. A surface of base colour `b`, metallic `m` and roughness `r`
//! reflects light arriving from `l` towards `v` (unit vectors, `h = normalize(l + v)`) by
//! the BRDF of the glTF 2.0 specification's Appendix B:
//!
//! `f = (1 − F)·c_diff/π + F·D·V`,  `c_diff = b·(1 − m)`,  `F0 = mix(0.04, b, m)`
//!
//! - `D = α² / (π·((n·h)²·(α² − 1) + 1)²)`, `α = r²`: the GGX (Trowbridge-Reitz)
//!   distribution of microfacet normals, normalised so that `∫ D·(n·h) dω_h = 1`;
//! - `V = 0.5 / (n·l·√((n·v)²(1 − α²) + α²) + n·v·√((n·l)²(1 − α²) + α²))`: the
//!   height-correlated Smith masking-shadowing `G₂ = 1/(1 + Λ(v) + Λ(l))` divided by
//!   `4·(n·l)(n·v)` (Heitz 2014);
//! - `F = F0 + (1 − F0)·(1 − v·h)⁵`: Schlick's Fresnel, dielectrics reflecting 4 % at
//!   normal incidence and metals their base colour.
//!
//! A light of radiance `E` (mappa's `color · intensity · attenuation`) adds
//! `π·f·E·(n·l)`: the factor π makes a white Lambert surface facing the light as bright as
//! Blinn-Phong's diffuse term, so a scene keeps its lights under both models (glTF's
//! `KHR_lights_punctual` intensities are divided by π on import, which gives the
//! specification's `f·I·(n·l)`).
//!
//! The light around the surface is the scene's environment map, read twice
//! ([`surrounding_light`], [`prefilter`]): its irradiance `A(n) = E(n)/π` lights the
//! diffuse part, and the environment prefiltered by the lobe of the surface's roughness,
//! `L_pre(r, ρ)` along the mirrored view `r`, lights the specular part, scaled by the
//! split-sum table's albedo `S` ([`split_sum`], with the multiple-scattering compensation):
//! `c = ao·(c_diff·A(n) + S·L_pre(r, ρ)) + Σ π·f·E·(n·l)`. Without an environment (or with
//! `lighting = false`) both are the scene's uniform `ambient`.
//!
//! Limits: no HDR frame yet (highlights and bright skies clip at 1); the prefiltered lobe
//! is Karis's isotropic one (`n = v`), so grazing reflections stay round; a dynamic cube
//! (`env-dynamic`) is not prefiltered. WGSL twin: `pbr.wgsl`, `pbr_light.wgsl`.

pub mod gpu;
pub mod irradiance;
pub mod prefilter;
pub mod split_sum;

use std::f32::consts::PI;

use glam::Vec3;

use crate::math::{Light, light_incidence};

/// Normal-incidence reflectance of dielectrics (index of refraction 1.5).
pub const DIELECTRIC_F0: f32 = 0.04;

/// The smallest `α` shaded (`r` below about 0.045 shades as that): a point light's
/// highlight on a perfect mirror would be a single direction.
pub const MIN_ALPHA: f32 = 0.002;

/// A metallic-roughness surface at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PbrSurface {
    /// Base colour, linear.
    pub base: Vec3,
    /// 0 dielectric .. 1 metal.
    pub metallic: f32,
    /// Perceptual roughness, 0..1 (`α = roughness²`).
    pub roughness: f32,
}

impl PbrSurface {
    /// `α = roughness²`, at least [`MIN_ALPHA`].
    pub fn alpha(&self) -> f32 {
        let r = self.roughness.clamp(0.0, 1.0);
        (r * r).max(MIN_ALPHA)
    }

    /// The diffuse colour `c_diff = base·(1 − metallic)`.
    pub fn diffuse(&self) -> Vec3 {
        self.base * (1.0 - self.metallic.clamp(0.0, 1.0))
    }

    /// Reflectance at normal incidence, `F0 = mix(0.04, base, metallic)`.
    pub fn f0(&self) -> Vec3 {
        Vec3::splat(DIELECTRIC_F0).lerp(self.base, self.metallic.clamp(0.0, 1.0))
    }
}

/// GGX's distribution of microfacet normals at `n·h` for roughness `α`. WGSL twin:
/// `ggx_distribution`.
pub fn ggx_distribution(n_h: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let d = n_h * n_h * (a2 - 1.0) + 1.0;
    a2 / (PI * d * d)
}

/// The height-correlated Smith visibility `V = G₂ / (4·(n·l)(n·v))` for GGX. WGSL twin:
/// `smith_visibility`.
pub fn smith_visibility(n_v: f32, n_l: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let towards_v = n_l * (n_v * n_v * (1.0 - a2) + a2).sqrt();
    let towards_l = n_v * (n_l * n_l * (1.0 - a2) + a2).sqrt();
    let sum = towards_v + towards_l;
    if sum > 0.0 { 0.5 / sum } else { 0.0 }
}

/// Schlick's Fresnel, `F0 + (1 − F0)(1 − v·h)⁵`. WGSL twin: `schlick_fresnel`.
pub fn schlick_fresnel(f0: Vec3, v_h: f32) -> Vec3 {
    let k = (1.0 - v_h.clamp(0.0, 1.0)).powi(5);
    f0 + (Vec3::ONE - f0) * k
}

/// The BRDF `f(l, v)` of `s` with unit normal `n` (zero where `l` or `v` is below the
/// surface). WGSL twin: `pbr_brdf`.
pub fn brdf(n: Vec3, v: Vec3, l: Vec3, s: &PbrSurface) -> Vec3 {
    let (n_l, n_v) = (n.dot(l), n.dot(v));
    if n_l <= 0.0 || n_v <= 0.0 {
        return Vec3::ZERO;
    }
    let h = (l + v).normalize_or_zero();
    let alpha = s.alpha();
    let f = schlick_fresnel(s.f0(), v.dot(h));
    let specular =
        f * (ggx_distribution(n.dot(h).max(0.0), alpha) * smith_visibility(n_v, n_l, alpha));
    (Vec3::ONE - f) * s.diffuse() / PI + specular
}

/// The directional albedo `∫ f·(n·l) dω_l` of `s` seen from `n·v = n_v` (normal +z), by
/// the midpoint rule over `steps × 2·steps` cells of the hemisphere in (cos θ, φ): how
/// much of a uniform white environment the surface reflects.
pub fn directional_albedo(s: &PbrSurface, n_v: f32, steps: usize) -> Vec3 {
    let n_v = n_v.clamp(1e-4, 1.0);
    let v = Vec3::new((1.0 - n_v * n_v).sqrt(), 0.0, n_v);
    let d_mu = 1.0 / steps as f32;
    let d_phi = PI / steps as f32;
    let mut sum = Vec3::ZERO;
    for i in 0..steps {
        let mu = (i as f32 + 0.5) * d_mu;
        let sin = (1.0 - mu * mu).sqrt();
        for j in 0..2 * steps {
            let phi = (j as f32 + 0.5) * d_phi;
            let l = Vec3::new(sin * phi.cos(), sin * phi.sin(), mu);
            sum += brdf(Vec3::Z, v, l, s) * mu * d_mu * d_phi;
        }
    }
    sum
}

/// What a white Lambert surface facing `d` reflects of the light around it: the
/// environment's `E(d)/π`, or without one the scene's `ambient` (a uniform environment).
/// WGSL twin: `surrounding_light` in `pbr.wgsl`.
pub fn surrounding_light(
    d: Vec3,
    ambient: Vec3,
    environment: Option<&irradiance::Irradiance>,
) -> Vec3 {
    environment.map_or(ambient, |e| e.at(d))
}

/// The CPU twin of a scene's environment light: its irradiance harmonics and its
/// prefiltered radiance.
pub struct EnvironmentReference {
    /// The diffuse light, `E(n)/π`.
    pub irradiance: irradiance::Irradiance,
    /// The specular light, `L_pre(r, ρ)`.
    pub radiance: prefilter::PrefilterReference,
    /// The factor of both (`[environment] intensity`).
    pub intensity: f32,
}

impl EnvironmentReference {
    /// The light of `cube`, its prefiltered radiance integrated over faces of `side`²
    /// texels ([`prefilter::PrefilterReference::new`]).
    pub fn new(cube: &crate::techniques::environment::CubeImage, side: u32) -> Self {
        EnvironmentReference {
            irradiance: irradiance::Irradiance::from_cube(cube),
            radiance: prefilter::PrefilterReference::new(cube, side),
            intensity: 1.0,
        }
    }
}

/// The colour of point `p` (unit normal `n`) seen from `eye`: the light around it,
/// `c_diff·A(n) + S·L_pre(r, ρ)` times `ao` (the module's formula: [`surrounding_light`]
/// `A`, `L_pre` the environment's prefiltered radiance, both `ambient` without an
/// environment; `r` the mirrored view, `S` [`split_sum::specular_albedo`] with the
/// compensation), plus `π·f·E·(n·l)` per light. WGSL twin: `shade_pbr` in
/// `render/lit.wgsl`.
#[allow(clippy::too_many_arguments)]
pub fn shade_pbr(
    n: Vec3,
    p: Vec3,
    eye: Vec3,
    lights: &[Light],
    ambient: Vec3,
    environment: Option<&EnvironmentReference>,
    ao: f32,
    s: &PbrSurface,
) -> Vec3 {
    let v = (eye - p).normalize_or_zero();
    let r = 2.0 * n.dot(v) * n - v;
    let intensity = environment.map_or(1.0, |e| e.intensity);
    let diffuse_light =
        surrounding_light(n, ambient, environment.map(|e| &e.irradiance)) * intensity;
    let specular_light =
        environment.map_or(ambient, |e| e.radiance.at(r, s.roughness) * e.intensity);
    let table = split_sum::split_sum(n.dot(v), s.roughness, split_sum::TABLE_SAMPLES);
    let specular = split_sum::specular_albedo(s.f0(), table, true);
    let mut c = ao * (s.diffuse() * diffuse_light + specular * specular_light);
    for light in lights {
        let (l, radiance) = light_incidence(light, p);
        let n_l = n.dot(l);
        if n_l > 0.0 {
            c += PI * brdf(n, v, l, s) * radiance * n_l;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Directions over the hemisphere around +z, with their solid angles (a midpoint rule
    /// in (cos θ, φ)).
    fn hemisphere(steps: usize) -> impl Iterator<Item = (Vec3, f32)> {
        let d_mu = 1.0 / steps as f32;
        let d_phi = 2.0 * PI / (2 * steps) as f32;
        (0..steps).flat_map(move |i| {
            let mu = (i as f32 + 0.5) * d_mu;
            let sin = (1.0 - mu * mu).sqrt();
            (0..2 * steps).map(move |j| {
                let phi = (j as f32 + 0.5) * d_phi;
                (
                    Vec3::new(sin * phi.cos(), sin * phi.sin(), mu),
                    d_mu * d_phi,
                )
            })
        })
    }

    #[test]
    fn ggx_is_a_distribution_of_projected_area_one() {
        // ∫ D(h)·(n·h) dω_h = 1: the microfacets' projected area is the macro-surface's.
        for alpha in [0.2, 0.5, 1.0] {
            let total: f32 = hemisphere(400)
                .map(|(h, dw)| ggx_distribution(h.z, alpha) * h.z * dw)
                .sum();
            assert!((total - 1.0).abs() < 0.01, "α {alpha}: {total}");
        }
    }

    #[test]
    fn the_visibility_is_heitzs_height_correlated_smith_term() {
        // Λ(μ) = (−1 + √(1 + α²(1/μ² − 1)))/2 and G₂ = 1/(1 + Λ(v) + Λ(l)) (Heitz 2014, eq.
        // 99 with GGX's Λ); V = G₂ / (4 (n·l)(n·v)).
        let lambda =
            |mu: f32, a: f32| (-1.0 + (1.0 + a * a * (1.0 / (mu * mu) - 1.0)).sqrt()) / 2.0;
        for alpha in [0.05, 0.3, 0.8, 1.0] {
            for (n_v, n_l) in [(1.0, 1.0), (0.9, 0.2), (0.3, 0.7), (0.05, 0.95)] {
                let g2 = 1.0 / (1.0 + lambda(n_v, alpha) + lambda(n_l, alpha));
                let expected = g2 / (4.0 * n_l * n_v);
                let v = smith_visibility(n_v, n_l, alpha);
                assert!(
                    (v / expected - 1.0).abs() < 1e-4,
                    "α {alpha}, {n_v}, {n_l}: {v} vs {expected}"
                );
            }
        }
    }

    #[test]
    fn fresnel_goes_from_f0_at_normal_incidence_to_one_at_grazing() {
        let f0 = Vec3::new(0.04, 0.5, 0.9);
        assert!((schlick_fresnel(f0, 1.0) - f0).abs().max_element() < 1e-6);
        assert!((schlick_fresnel(f0, 0.0) - Vec3::ONE).abs().max_element() < 1e-6);
    }

    #[test]
    fn a_metal_has_no_diffuse_and_the_brdf_conserves_energy() {
        let metal = PbrSurface {
            base: Vec3::ONE,
            metallic: 1.0,
            roughness: 0.5,
        };
        assert_eq!(metal.diffuse(), Vec3::ZERO);
        // The directional albedo ∫ f·(n·l) dω_l of a white surface stays at most 1, for
        // every roughness and view, and single scattering loses energy as roughness grows.
        for n_v in [1.0, 0.6, 0.3] {
            let mut last = f32::INFINITY;
            for roughness in [0.3f32, 0.5, 0.8, 1.0] {
                let s = PbrSurface {
                    base: Vec3::ONE,
                    metallic: 1.0,
                    roughness,
                };
                let albedo = directional_albedo(&s, n_v, 300).x;
                assert!(albedo <= 1.0 + 1e-2, "n·v {n_v}, r {roughness}: {albedo}");
                assert!(
                    albedo <= last + 1e-3,
                    "n·v {n_v}, r {roughness}: {albedo} after {last}"
                );
                last = albedo;
            }
            assert!(last < 0.9, "n·v {n_v}: a rough metal loses energy: {last}");
        }
        // A white dielectric's diffuse and specular together stay within 1 too.
        let plastic = PbrSurface {
            base: Vec3::ONE,
            metallic: 0.0,
            roughness: 0.5,
        };
        let albedo = directional_albedo(&plastic, 0.7, 300).x;
        assert!(albedo <= 1.0 + 1e-2 && albedo > 0.9, "{albedo}");
    }
}
