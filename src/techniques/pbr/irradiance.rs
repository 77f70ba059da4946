//! Diffuse light from the scene's environment (techniques.md §13): the irradiance a
//! Lambert surface receives from the whole cube map, `E(n) = ∫ L(ω)·max(n·ω, 0) dω`, kept
//! as nine spherical-harmonic coefficients (Ramamoorthi and Hanrahan 2001). The radiance
//! `L` is projected on the real harmonics `Y_lm` of bands 0–2 (each cube texel weighted by
//! its solid angle), then convolved with the clamped cosine, which scales band `l` by
//! `Â_0 = π`, `Â_1 = 2π/3`, `Â_2 = π/4`; the coefficients are stored divided by π, so
//! `Σ c_lm·Y_lm(n)` is the radiance a white Lambert surface reflects, `E(n)/π`.
//!
//! Bands 0–2 hold a cosine-convolved signal to within a few percent (the clamped cosine has
//! almost nothing above band 2); a sharp light in the map (a small sun) shows as a soft
//! lobe. WGSL twin: `environment_irradiance` in `pbr.wgsl`.

use glam::{Vec2, Vec3};

use crate::techniques::environment::{CubeFace, CubeImage, cube_face_direction};

/// The most texels a face side is read at (larger faces are read every k-th texel, each
/// standing for k² texels), so the projection's cost is bounded whatever the map's size.
pub const MAX_SAMPLED_SIDE: u32 = 128;

/// The nine real spherical harmonics of bands 0–2 at unit direction `d`, in the order
/// `Y00, Y1−1, Y10, Y11, Y2−2, Y2−1, Y20, Y21, Y22`. WGSL twin: `sh9`.
pub fn sh9(d: Vec3) -> [f32; 9] {
    let (x, y, z) = (d.x, d.y, d.z);
    [
        0.282_095,
        0.488_603 * y,
        0.488_603 * z,
        0.488_603 * x,
        1.092_548 * x * y,
        1.092_548 * y * z,
        0.315_392 * (3.0 * z * z - 1.0),
        1.092_548 * x * z,
        0.546_274 * (x * x - y * y),
    ]
}

/// The clamped cosine's scale of band `l`, over π: 1, 2/3, 1/4.
const BAND_SCALE: [f32; 9] = [
    1.0,
    2.0 / 3.0,
    2.0 / 3.0,
    2.0 / 3.0,
    0.25,
    0.25,
    0.25,
    0.25,
    0.25,
];

/// An environment's diffuse light: `E(n)/π` as nine coefficients per colour channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Irradiance {
    /// `Â_l/π · L_lm`, in [`sh9`]'s order.
    pub coefficients: [Vec3; 9],
}

impl Irradiance {
    /// The light of a uniform environment of radiance `l`.
    pub fn uniform(l: Vec3) -> Self {
        Irradiance::from_radiance(|_| l, 16)
    }

    /// Projects a cube map (its linear texels, each weighted by its solid angle).
    pub fn from_cube(cube: &CubeImage) -> Self {
        let side = cube.size.max(1);
        let step = side.div_ceil(MAX_SAMPLED_SIDE).max(1);
        let mut sum = [Vec3::ZERO; 9];
        for (face, image) in CubeFace::ALL.iter().zip(&cube.faces) {
            for y in (0..side.min(image.height)).step_by(step as usize) {
                for x in (0..side.min(image.width)).step_by(step as usize) {
                    let centre = |c: u32| (c as f32 + 0.5 * step as f32) / side as f32;
                    let d = cube_face_direction(*face, Vec2::new(centre(x), centre(y)));
                    let t = image.texel_linear(x, y);
                    let weight = texel_solid_angle(d, side) * (step * step) as f32;
                    let basis = sh9(d);
                    for k in 0..9 {
                        sum[k] += Vec3::new(t[0], t[1], t[2]) * (basis[k] * weight);
                    }
                }
            }
        }
        Irradiance {
            coefficients: std::array::from_fn(|k| sum[k] * BAND_SCALE[k]),
        }
    }

    /// Projects radiance given as a function of direction, sampled on a cube of
    /// `side`² texels a face (tests, analytic environments).
    pub fn from_radiance(radiance: impl Fn(Vec3) -> Vec3, side: u32) -> Self {
        let mut sum = [Vec3::ZERO; 9];
        for face in CubeFace::ALL {
            for y in 0..side {
                for x in 0..side {
                    let uv = Vec2::new(x as f32 + 0.5, y as f32 + 0.5) / side as f32;
                    let d = cube_face_direction(face, uv);
                    let weight = texel_solid_angle(d, side);
                    let basis = sh9(d);
                    let l = radiance(d);
                    for k in 0..9 {
                        sum[k] += l * (basis[k] * weight);
                    }
                }
            }
        }
        Irradiance {
            coefficients: std::array::from_fn(|k| sum[k] * BAND_SCALE[k]),
        }
    }

    /// `E(n)/π` at unit normal `n`: what a white Lambert surface reflects (at least 0).
    pub fn at(&self, n: Vec3) -> Vec3 {
        let basis = sh9(n);
        let c = (0..9).fold(Vec3::ZERO, |c, k| c + self.coefficients[k] * basis[k]);
        c.max(Vec3::ZERO)
    }
}

/// The solid angle of the texel of a `side`² cube face whose centre is in unit direction
/// `d`: `(2/side)² / |q|³` with `q = d / max|d_i|` its point on the unit cube.
pub(crate) fn texel_solid_angle(d: Vec3, side: u32) -> f32 {
    let m = d.abs().max_element();
    let s = 2.0 / side as f32;
    s * s * m * m * m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_texels_cover_the_sphere() {
        let total: f32 = CubeFace::ALL
            .iter()
            .flat_map(|&f| {
                (0..64 * 64).map(move |i| {
                    let uv = Vec2::new((i % 64) as f32 + 0.5, (i / 64) as f32 + 0.5) / 64.0;
                    texel_solid_angle(cube_face_direction(f, uv), 64)
                })
            })
            .sum();
        assert!(
            (total / (4.0 * std::f32::consts::PI) - 1.0).abs() < 1e-3,
            "{total}"
        );
    }

    #[test]
    fn a_uniform_environment_lights_a_lambert_surface_with_its_own_radiance() {
        let l = Vec3::new(0.2, 0.5, 1.0);
        let e = Irradiance::uniform(l);
        for n in [Vec3::X, Vec3::NEG_Y, Vec3::new(0.3, -0.5, 0.8).normalize()] {
            assert!((e.at(n) - l).abs().max_element() < 1e-3, "{n}: {}", e.at(n));
        }
    }

    #[test]
    fn half_a_white_sky_gives_half_on_its_boundary() {
        // White where d.x > 0, black elsewhere: a normal in the boundary plane sees half.
        let e = Irradiance::from_radiance(|d| Vec3::splat(f32::from(d.x > 0.0)), 64);
        for n in [Vec3::Y, Vec3::Z, Vec3::new(0.0, 0.6, -0.8)] {
            assert!((e.at(n).x - 0.5).abs() < 0.01, "{n}: {}", e.at(n));
        }
    }

    #[test]
    fn the_harmonics_hold_the_cosine_integral_of_a_sky() {
        // A sky brighter towards +y: E(n)/π by brute force over the cube, against the nine
        // coefficients, within 3 % of the sky's brightest.
        let sky = |d: Vec3| Vec3::new(0.2, 0.3, 0.4) + Vec3::new(0.8, 0.7, 0.5) * d.y.max(0.0);
        let e = Irradiance::from_radiance(sky, 48);
        for n in [
            Vec3::Y,
            Vec3::NEG_Y,
            Vec3::X,
            Vec3::new(0.4, 0.7, -0.6).normalize(),
        ] {
            let mut direct = Vec3::ZERO;
            for face in CubeFace::ALL {
                for i in 0..96 * 96 {
                    let uv = Vec2::new((i % 96) as f32 + 0.5, (i / 96) as f32 + 0.5) / 96.0;
                    let d = cube_face_direction(face, uv);
                    direct += sky(d) * n.dot(d).max(0.0) * texel_solid_angle(d, 96);
                }
            }
            let direct = direct / std::f32::consts::PI;
            assert!(
                (e.at(n) - direct).abs().max_element() < 0.03,
                "{n}: {} vs {direct}",
                e.at(n)
            );
        }
    }
}
