//! HDR frame and tone mapping (techniques.md §14): the scene is drawn into a half-float
//! target, so a sky or a highlight brighter than 1 keeps its value, and one full-screen
//! pass maps each pixel's linear radiance `L` to a displayable linear colour before the
//! sRGB target encodes it:
//!
//! `c = T(2^EV · L)`, clamped to `[0, 1]`
//!
//! with the exposure `EV` (stops; `+1` doubles the light) and one tone mapper `T`:
//!
//! - `none`: the identity, clipping at 1 (mappa's frame before HDR, and the default of
//!   scene files, so the lecture's Blinn-Phong scenes look as they always did);
//! - `aces`: Stephen Hill's fit of the ACES reference rendering and sRGB output transforms
//!   (`M_out · RRT_ODT(M_in · L/0.6)`, three.js's `ACESFilmicToneMapping` and the glTF
//!   sample viewer's "ACES Hill exposure boost": the `1/0.6` keeps mid-grey where
//!   Narkowicz's fit puts it);
//! - `khronos-neutral`: the Khronos PBR Neutral tone mapper, made for glTF product
//!   images: below a peak of 0.76 a colour keeps its hue and value except for an offset of
//!   at most 0.04 (the 4 % Fresnel of dielectrics), so a base colour lit by white light of
//!   1 shows as itself; above it the peak is compressed towards 1 and desaturated towards
//!   white. Default of glTF files opened on their own;
//! - `agx`: Troy Sobotka's AgX with Benjamin Wrensch's polynomial sigmoid: an inset matrix
//!   (bright saturated colours go towards white instead of skewing hue), a log2 encoding of
//!   16.5 stops around mid-grey 0.18 (10 below, 6.5 above), the sigmoid, the outset matrix
//!   and the display's 2.2 power undone.
//!
//! A scene whose exposure is 0 and tone mapper `none` skips the pass and draws straight
//! into the sRGB target, as before: it costs nothing. Debug views are never tone mapped
//! (they show values, not light).
//!
//! Limits: captures (mirror images, probe faces, impostor atlases) stay 8-bit, so what a
//! mirror reflects clips at 1 before the frame maps it; sprites are drawn inside the HDR
//! frame and mapped with it. WGSL twin: `tonemap.wgsl`.

pub mod gpu;

use glam::{Mat3, Vec3};
use serde::Deserialize;

/// The most stops of exposure either way (`2^±16`: a sky of 1e4 brought to 0.15, a dim
/// room of 1e-4 to 6.5).
pub const MAX_EXPOSURE: f32 = 16.0;

/// The curve that maps HDR radiance to the display's `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ToneMapper {
    /// The identity, clipped at 1.
    #[default]
    None,
    /// Stephen Hill's ACES fit (with the 1/0.6 exposure boost).
    Aces,
    /// Khronos PBR Neutral.
    KhronosNeutral,
    /// AgX (Wrensch's minimal polynomial).
    Agx,
}

impl ToneMapper {
    /// Every mapper, in the order of the scene format's list.
    pub const ALL: [ToneMapper; 4] = [
        ToneMapper::None,
        ToneMapper::Aces,
        ToneMapper::KhronosNeutral,
        ToneMapper::Agx,
    ];

    /// Its name in scene files.
    pub fn name(self) -> &'static str {
        match self {
            ToneMapper::None => "none",
            ToneMapper::Aces => "aces",
            ToneMapper::KhronosNeutral => "khronos-neutral",
            ToneMapper::Agx => "agx",
        }
    }

    /// Its code in `tonemap.wgsl` (`TONE_*`).
    pub fn code(self) -> u32 {
        self as u32
    }
}

/// A frame's exposure and tone mapper (`[scene] exposure`, `tonemap`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ToneMapping {
    /// Stops, `-MAX_EXPOSURE..=MAX_EXPOSURE`.
    pub exposure: f32,
    /// The curve.
    pub mapper: ToneMapper,
}

impl ToneMapping {
    /// Whether the frame is drawn straight into the sRGB target (no HDR pass).
    pub fn is_identity(&self) -> bool {
        self.mapper == ToneMapper::None && self.exposure == 0.0
    }

    /// The linear factor `2^EV`.
    pub fn scale(&self) -> f32 {
        self.exposure.clamp(-MAX_EXPOSURE, MAX_EXPOSURE).exp2()
    }

    /// The display colour (linear, `[0, 1]`) of linear radiance `radiance`.
    pub fn map(&self, radiance: Vec3) -> Vec3 {
        let l = (radiance * self.scale()).max(Vec3::ZERO);
        let c = match self.mapper {
            ToneMapper::None => l,
            ToneMapper::Aces => aces(l),
            ToneMapper::KhronosNeutral => khronos_neutral(l),
            ToneMapper::Agx => agx(l),
        };
        c.clamp(Vec3::ZERO, Vec3::ONE)
    }
}

/// A matrix from its rows.
fn rows(r0: [f32; 3], r1: [f32; 3], r2: [f32; 3]) -> Mat3 {
    Mat3::from_cols(Vec3::from(r0), Vec3::from(r1), Vec3::from(r2)).transpose()
}

/// Hill's input matrix: linear sRGB → ACES AP1 with the RRT's saturation (rows sum to 1).
pub fn aces_input() -> Mat3 {
    rows(
        [0.59719, 0.35458, 0.04823],
        [0.07600, 0.90834, 0.01566],
        [0.02840, 0.13383, 0.83777],
    )
}

/// Hill's output matrix: the ODT's saturation, AP1 → linear sRGB (rows sum to 1).
pub fn aces_output() -> Mat3 {
    rows(
        [1.60475, -0.53108, -0.07367],
        [-0.10208, 1.10813, -0.00605],
        [-0.00327, -0.07276, 1.07602],
    )
}

/// Hill's rational fit of the RRT and the sRGB ODT, per channel.
pub fn aces_rrt_odt(v: Vec3) -> Vec3 {
    let a = v * (v + 0.0245786) - 0.000090537;
    let b = v * (0.983729 * v + 0.432951) + 0.238081;
    a / b
}

/// `aces`: `M_out · RRT_ODT(M_in · L / 0.6)`.
pub fn aces(l: Vec3) -> Vec3 {
    aces_output() * aces_rrt_odt(aces_input() * (l / 0.6))
}

/// Khronos PBR Neutral's peak where compression starts (0.8 minus the 0.04 offset).
pub const NEUTRAL_START: f32 = 0.76;
/// Khronos PBR Neutral's desaturation of compressed colours.
pub const NEUTRAL_DESATURATION: f32 = 0.15;

/// `khronos-neutral`: subtract the offset `o` (`x − 6.25x²` for the smallest channel
/// `x < 0.08`, else 0.04); a peak `p` above [`NEUTRAL_START`] becomes
/// `p′ = 1 − d²/(p + d − s)` (`d = 1 − s`), the colour scaled by `p′/p` and mixed
/// towards `p′` (white) by `g = 1 − 1/(0.15(p − p′) + 1)`.
pub fn khronos_neutral(l: Vec3) -> Vec3 {
    let x = l.min_element();
    let offset = if x < 0.08 { x - 6.25 * x * x } else { 0.04 };
    let c = l - offset;
    let peak = c.max_element();
    if peak < NEUTRAL_START {
        return c;
    }
    let d = 1.0 - NEUTRAL_START;
    let new_peak = 1.0 - d * d / (peak + d - NEUTRAL_START);
    let c = c * (new_peak / peak);
    let g = 1.0 - 1.0 / (NEUTRAL_DESATURATION * (peak - new_peak) + 1.0);
    c.lerp(Vec3::splat(new_peak), g)
}

/// AgX's log2 range: 10 stops below mid-grey 0.18 …
pub const AGX_MIN_EV: f32 = -12.47393;
/// … and 6.5 above.
pub const AGX_MAX_EV: f32 = 4.026069;

/// AgX's inset matrix (Sobotka's "AgX Log (Kraken)" transform, rows; the published
/// digits, more than an f32 holds, so they read as the source does).
#[allow(clippy::excessive_precision)]
pub fn agx_inset() -> Mat3 {
    rows(
        [0.842479062253094, 0.0784335999999992, 0.0792237451477643],
        [0.0423282422610123, 0.878468636469772, 0.0791661274605434],
        [0.0423756549057051, 0.0784336, 0.879142973793104],
    )
}

/// The inverse of [`agx_inset`] (rows, published digits).
#[allow(clippy::excessive_precision)]
pub fn agx_outset() -> Mat3 {
    rows(
        [1.19687900512017, -0.0980208811401368, -0.0990297440797205],
        [-0.0528968517574562, 1.15190312990417, -0.0989611768448433],
        [-0.0529716355144438, -0.0980434501171241, 1.15107367264116],
    )
}

/// AgX's log encoding of one channel: `(clamp(log2 x, min, max) − min)/(max − min)`.
pub fn agx_log(x: f32) -> f32 {
    (x.max(1e-10).log2().clamp(AGX_MIN_EV, AGX_MAX_EV) - AGX_MIN_EV) / (AGX_MAX_EV - AGX_MIN_EV)
}

/// Wrensch's sixth-order fit of AgX's default contrast sigmoid on `[0, 1]`.
pub fn agx_sigmoid(x: f32) -> f32 {
    let (x2, x4) = (x * x, x * x * x * x);
    15.5 * x4 * x2 - 40.14 * x4 * x + 31.96 * x4 - 6.868 * x2 * x + 0.4298 * x2 + 0.1191 * x
        - 0.00232
}

/// `agx`: inset, log encoding, sigmoid, outset, then the display's 2.2 power undone so the
/// sRGB target can encode it.
pub fn agx(l: Vec3) -> Vec3 {
    let v = agx_inset() * l;
    let s = Vec3::new(
        agx_sigmoid(agx_log(v.x)),
        agx_sigmoid(agx_log(v.y)),
        agx_sigmoid(agx_log(v.z)),
    );
    (agx_outset() * s).max(Vec3::ZERO).powf(2.2)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mapping(mapper: ToneMapper) -> ToneMapping {
        ToneMapping {
            exposure: 0.0,
            mapper,
        }
    }

    /// Greys from 1e-3 to 1e3, a third of a stop apart.
    fn greys() -> impl Iterator<Item = f32> {
        (-30..=30).map(|k| 10f32.powf(k as f32 / 10.0))
    }

    #[test]
    fn every_mapper_keeps_a_grey_grey_and_is_monotone() {
        // A transposed matrix tints greys: the columns of every matrix here sum to
        // anything but 1.
        for mapper in ToneMapper::ALL {
            let mut last = -1.0;
            for g in greys() {
                let c = mapping(mapper).map(Vec3::splat(g));
                let spread = c.max_element() - c.min_element();
                assert!(spread < 2e-3, "{mapper:?} tints grey {g}: {c}");
                assert!(
                    c.x >= last - 1e-6,
                    "{mapper:?} falls at {g}: {} < {last}",
                    c.x
                );
                last = c.x;
            }
            let black = mapping(mapper).map(Vec3::ZERO);
            assert!(black.max_element() < 2e-3, "{mapper:?}: black is {black}");
        }
    }

    #[test]
    fn the_filmic_mappers_bring_any_brightness_under_one_and_keep_it_apart() {
        // `none` clips everything above 1 to the same white; the others keep 4 and 16
        // apart and reach white only far above.
        let none = mapping(ToneMapper::None);
        assert_eq!(none.map(Vec3::splat(4.0)), none.map(Vec3::splat(16.0)));
        for mapper in [
            ToneMapper::Aces,
            ToneMapper::KhronosNeutral,
            ToneMapper::Agx,
        ] {
            let t = mapping(mapper);
            let (a, b) = (t.map(Vec3::splat(4.0)).x, t.map(Vec3::splat(16.0)).x);
            assert!(a < b && b <= 1.0, "{mapper:?}: 4 -> {a}, 16 -> {b}");
            assert!(b - a > 0.01, "{mapper:?}: 4 and 16 merge ({a}, {b})");
        }
    }

    #[test]
    fn khronos_neutral_shows_a_base_colour_lit_by_white_light_as_itself() {
        // The mapper's stated design: a dielectric of base colour b under light 1 returns
        // b plus its 4 % Fresnel, and the offset takes exactly that away while the peak
        // stays under 0.76 and the smallest channel at least 0.08.
        for b in [
            Vec3::new(0.5, 0.3, 0.1),
            Vec3::new(0.04, 0.7, 0.2),
            Vec3::splat(0.7),
            Vec3::new(0.2, 0.2, 0.71),
        ] {
            let c = khronos_neutral(b + 0.04);
            assert!((c - b).abs().max_element() < 1e-6, "{b} -> {c}");
        }
        // Far above, colours desaturate towards white.
        let bright = khronos_neutral(Vec3::new(200.0, 100.0, 50.0));
        assert!(bright.min_element() > 0.9, "{bright}");
    }

    #[test]
    fn agx_encodes_mid_grey_ten_stops_above_its_floor() {
        // Sobotka's AgX Log covers log2(0.18) − 10 to log2(0.18) + 6.5.
        assert!((AGX_MIN_EV - (0.18f32.log2() - 10.0)).abs() < 1e-4);
        assert!((AGX_MAX_EV - (0.18f32.log2() + 6.5)).abs() < 1e-4);
        assert!((agx_log(0.18) - 10.0 / 16.5).abs() < 1e-5);
        // The polynomial runs from 0 to 1 over the encoding.
        assert!(agx_sigmoid(0.0).abs() < 0.003 && (agx_sigmoid(1.0) - 1.0).abs() < 0.003);
        // The outset undoes the inset.
        let identity = agx_outset() * agx_inset();
        assert!(identity.abs_diff_eq(Mat3::IDENTITY, 1e-6), "{identity}");
    }

    #[test]
    fn hills_aces_fit_agrees_with_narkowiczs_independent_fit_on_greys() {
        // Two fits of the same ACES transforms, one per channel in AP1 (Hill) and one of
        // its luminance (Narkowicz, x(2.51x + 0.03)/(x(2.43x + 0.59) + 0.14)): they agree
        // within 0.07 from black to white (worst 0.064, at 0.32); without the 1/0.6 they differ
        // by 0.16 at mid-grey (0.11 against 0.27).
        let narkowicz = |x: f32| (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14);
        for g in greys() {
            let hill = mapping(ToneMapper::Aces).map(Vec3::splat(g)).x;
            let fit = narkowicz(g).clamp(0.0, 1.0);
            assert!(
                (hill - fit).abs() < 0.07,
                "grey {g}: Hill {hill}, Narkowicz {fit}"
            );
        }
    }

    #[test]
    fn one_stop_of_exposure_doubles_the_light() {
        let up = ToneMapping {
            exposure: 1.0,
            mapper: ToneMapper::None,
        };
        assert_eq!(up.map(Vec3::new(0.1, 0.2, 0.4)), Vec3::new(0.2, 0.4, 0.8));
        assert_eq!(up.map(Vec3::splat(0.6)), Vec3::ONE);
        let down = ToneMapping {
            exposure: -2.0,
            mapper: ToneMapper::Agx,
        };
        let same = mapping(ToneMapper::Agx).map(Vec3::splat(0.25));
        assert_eq!(down.map(Vec3::ONE), same);
        assert!(!down.is_identity() && mapping(ToneMapper::None).is_identity());
    }
}
