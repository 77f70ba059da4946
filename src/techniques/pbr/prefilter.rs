//! The environment's specular light (techniques.md §13): the cube map convolved with the
//! GGX lobe, one mip level per roughness step, so a rough surface reflects its
//! surroundings blurred. This is the lecture's environment map (§2) seen through a rough
//! mirror, and the first half of Karis's split sum (the second is [`super::split_sum`]'s
//! table): with the lobe's axis at the mirrored view `r`, and `n = v = r` inside it,
//!
//! `L_pre(r, ρ) = ∫ L(l)·D(h)·(r·l) dω_l / ∫ D(h)·(r·l) dω_l`,  `h = normalize(r + l)`
//!
//! (the density of `l = reflect(−r, h)` for GGX-sampled `h` is `D(h)/4` when `n = v`, so
//! importance sampling `h` and weighting by `r·l` estimates it). Level `k` of
//! [`LEVELS`] holds roughness `ρ_k = k/(LEVELS − 1)`, at a face side halved per level;
//! a surface of roughness `ρ` reads level `ρ·(LEVELS − 1)`, the two nearest levels mixed.
//! Level 0 is the environment itself (a mirror).
//!
//! On the GPU (`prefilter.wgsl`, a pass per face and level at load) each texel takes
//! [`SAMPLES`] half vectors of the Hammersley set and reads the source cube at the mip
//! level whose texel matches the sample's share of the lobe (Křivánek and Colbert's
//! filtered importance sampling: `lod = ½·log₂(Ω_s/Ω_p)`, `Ω_s = 1/(N·pdf)`,
//! `Ω_p = 4π/(6·W²)`), which keeps 64 samples free of speckles (their paper's extra +1
//! blurs every level about 8 % wider than the lobe; mappa leaves it out). The CPU reference here
//! integrates the same lobe another way, by quadrature over every texel of the cube,
//! which the tests hold the GPU's levels to.
//!
//! Limits: the convolution assumes `n = v` (Karis's isotropic approximation): at grazing
//! views the real lobe stretches, the prefiltered one stays round. A dynamic cube
//! (`env-dynamic`) is not prefiltered: a `pbr` surface reflects the scene's static
//! environment.

use glam::{Vec2, Vec3};

use super::{MIN_ALPHA, ggx_distribution};
use crate::techniques::environment::{CubeFace, CubeImage, cube_face_direction};

/// Levels of the prefiltered cube: roughness 0, 0.2, … 1.
pub const LEVELS: u32 = 6;

/// Half vectors a texel of a level above 0 takes.
pub const SAMPLES: u32 = 64;

/// The largest face side of level 0 (a larger environment is read at its mip level that
/// fits), and the smallest (so that level 5 keeps one texel a face).
pub const MAX_SIDE: u32 = 256;
const MIN_SIDE: u32 = 32;

/// The roughness level `k` holds.
pub fn level_roughness(level: u32) -> f32 {
    level as f32 / (LEVELS - 1) as f32
}

/// The face side of level 0 for an environment of face side `source`: the source's,
/// within `MIN_SIDE..=MAX_SIDE`.
pub fn base_side(source: u32) -> u32 {
    source.clamp(MIN_SIDE, MAX_SIDE)
}

/// The face side of level `level` for a level 0 of `base`.
pub fn level_side(base: u32, level: u32) -> u32 {
    (base >> level).max(1)
}

/// The CPU reference: an environment's texels (averaged down to a face side chosen for
/// the roughness of interest), with their directions and solid angles.
pub struct PrefilterReference {
    source: CubeImage,
    texels: Vec<(Vec3, f32, Vec3)>,
}

impl PrefilterReference {
    /// The reference of `cube`, its quadrature over faces of `side`² texels (each the mean
    /// of the source's bilinear samples within it). The lobe must span a few texels:
    /// `side = 32` resolves roughness 0.4 and above, 64 roughness 0.2.
    pub fn new(cube: &CubeImage, side: u32) -> Self {
        let side = side.max(1);
        let per = cube.size.div_ceil(side).max(1);
        let mut texels = Vec::with_capacity((6 * side * side) as usize);
        for face in CubeFace::ALL {
            for y in 0..side {
                for x in 0..side {
                    let mut sum = Vec3::ZERO;
                    for j in 0..per {
                        for i in 0..per {
                            let uv = Vec2::new(
                                x as f32 + (i as f32 + 0.5) / per as f32,
                                y as f32 + (j as f32 + 0.5) / per as f32,
                            ) / side as f32;
                            let t = cube.faces[face as usize].sample_bilinear(uv, false);
                            sum += Vec3::new(t[0], t[1], t[2]);
                        }
                    }
                    let uv = Vec2::new(x as f32 + 0.5, y as f32 + 0.5) / side as f32;
                    let d = cube_face_direction(face, uv);
                    let weight = super::irradiance::texel_solid_angle(d, side);
                    texels.push((d, weight, sum / (per * per) as f32));
                }
            }
        }
        PrefilterReference {
            source: cube.clone(),
            texels,
        }
    }

    /// `L_pre(r, ρ)` by quadrature (the module's integral); roughness 0 is the source
    /// itself along `r`.
    pub fn convolved(&self, r: Vec3, roughness: f32) -> Vec3 {
        let rho = roughness.clamp(0.0, 1.0);
        if rho == 0.0 {
            let t = self.source.sample(r);
            return Vec3::new(t[0], t[1], t[2]);
        }
        let alpha = (rho * rho).max(MIN_ALPHA);
        let r = r.normalize_or(Vec3::Z);
        let (mut sum, mut total) = (Vec3::ZERO, 0.0f32);
        for &(l, dw, radiance) in &self.texels {
            let r_l = r.dot(l);
            if r_l <= 0.0 {
                continue;
            }
            let h = (r + l).normalize();
            let w = ggx_distribution(r.dot(h), alpha) * r_l * dw;
            sum += radiance * w;
            total += w;
        }
        if total > 0.0 { sum / total } else { Vec3::ZERO }
    }

    /// What a surface of `roughness` reads along `r` from the prefiltered cube: the two
    /// levels around `ρ·(LEVELS − 1)`, mixed. WGSL twin: `surrounding_specular` in
    /// `pbr_light.wgsl`.
    pub fn at(&self, r: Vec3, roughness: f32) -> Vec3 {
        let lod = roughness.clamp(0.0, 1.0) * (LEVELS - 1) as f32;
        let below = lod.floor() as u32;
        let above = (below + 1).min(LEVELS - 1);
        let t = lod - below as f32;
        let low = self.convolved(r, level_roughness(below));
        if t == 0.0 {
            return low;
        }
        low.lerp(self.convolved(r, level_roughness(above)), t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assets::{ColorSpace, Image};

    /// A cube of `side`² faces whose texels are `radiance` (0..1) of their direction.
    fn cube_of(side: u32, radiance: impl Fn(Vec3) -> Vec3) -> CubeImage {
        let faces = CubeFace::ALL.map(|face| {
            Image::from_fn(side, side, ColorSpace::Linear, |x, y| {
                let uv = Vec2::new(x as f32 + 0.5, y as f32 + 0.5) / side as f32;
                radiance(cube_face_direction(face, uv))
                    .extend(1.0)
                    .to_array()
            })
        });
        CubeImage::from_faces(faces).expect("cube")
    }

    #[test]
    fn a_uniform_environment_stays_uniform_at_every_roughness() {
        let l = Vec3::new(0.2, 0.6, 1.0);
        let reference = PrefilterReference::new(&cube_of(16, |_| l), 16);
        for rho in [0.0, 0.2, 0.5, 1.0] {
            for r in [Vec3::X, Vec3::new(0.3, -0.7, 0.2).normalize()] {
                let got = reference.convolved(r, rho);
                assert!((got - l).abs().max_element() < 3e-3, "ρ {rho}, {r}: {got}");
            }
        }
    }

    #[test]
    fn half_a_white_sky_reflects_half_on_its_boundary_and_blurs_with_roughness() {
        let reference =
            PrefilterReference::new(&cube_of(64, |d| Vec3::splat(f32::from(d.y > 0.0))), 64);
        // On the boundary the lobe is cut in half by symmetry, at every roughness.
        for rho in [0.3, 0.6, 1.0] {
            let got = reference.convolved(Vec3::X, rho).x;
            assert!((got - 0.5).abs() < 0.01, "ρ {rho}: {got}");
        }
        // 10° into the white half: the rougher the lobe, the more black it gathers.
        let inside = Vec3::new(1.0, 10f32.to_radians().tan(), 0.0).normalize();
        let mut last = 1.0;
        for rho in [0.2, 0.4, 0.6, 0.8, 1.0] {
            let got = reference.convolved(inside, rho).x;
            assert!(got < last && got > 0.5, "ρ {rho}: {got} after {last}");
            last = got;
        }
    }

    #[test]
    fn the_levels_halve_down_to_one_texel() {
        assert_eq!(base_side(16), 32);
        assert_eq!(base_side(1024), 256);
        assert_eq!(level_side(32, LEVELS - 1), 1);
        assert_eq!(level_roughness(LEVELS - 1), 1.0);
    }
}
