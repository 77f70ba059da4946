//! How an adapter converts between the linear values a shader (or the blend unit) works with
//! and the bytes of an 8-bit sRGB target ([`super::COLOR_FORMAT`]).
//!
//! Graphics APIs let these conversions be approximate: the rules Direct3D 10 set, which
//! drivers follow, allow the encode (linear → sRGB byte) an error of 0.6 of a step,
//! rounding included, and require the decode (byte → linear) to map back to the same byte.
//! One conversion is invisible; a pixel that dozens of faint blended fragments reach (each
//! read back, blended and written again) adds the error of every one, a few steps in all.
//! To predict such a pixel, the CPU converts as the adapter does.

use super::GpuContext;

/// The conversions of an 8-bit sRGB target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SrgbStore {
    /// The sRGB transfer function (IEC 61966-2-1), rounded to the nearest byte.
    #[default]
    Exact,
    /// Mesa's llvmpipe (Vulkan's lavapipe and llvmpipe under GL), whose shader compiler
    /// (gallivm) builds both directions from cheap approximations, as its source documents:
    /// encode `y = 255·(0.675·1.0622·x^0.375 + 0.325·1.0622·x^0.5 − 0.0620)` above
    /// `x = 0.0031308` (`255·12.92·x` below), rounded to the nearest integer (ties to even);
    /// decode of byte `s` the cubic `0.0023 + 0.0030·u + 0.6935·u² + 0.3012·u³`, `u = s/255`,
    /// and `s/(12.6·255)` up to `s = 15`. (Its reciprocal square roots are the CPU's
    /// estimates; exact roots stand in for them here.)
    Llvmpipe,
}

impl SrgbStore {
    /// The conversions of `gpu`'s targets: llvmpipe's where its adapter is llvmpipe.
    pub fn of(gpu: &GpuContext) -> Self {
        let info = gpu.adapter.get_info();
        if info.name.to_lowercase().contains("llvmpipe") {
            SrgbStore::Llvmpipe
        } else {
            SrgbStore::Exact
        }
    }

    /// What the explanation calls it.
    pub fn name(self) -> &'static str {
        match self {
            SrgbStore::Exact => "the sRGB transfer function",
            SrgbStore::Llvmpipe => "llvmpipe's approximate sRGB conversion",
        }
    }

    /// The encode before rounding, in steps (0..255).
    fn encode_steps(self, linear: f32) -> f32 {
        let x = if linear.is_nan() {
            0.0
        } else {
            linear.clamp(0.0, 1.0)
        };
        match self {
            SrgbStore::Exact => crate::assets::linear_to_srgb(x) * 255.0,
            SrgbStore::Llvmpipe if x <= 0.003_130_8 => x * (12.92 * 255.0),
            SrgbStore::Llvmpipe => {
                let a = 0.675 * 1.0622 * 255.0;
                let b = 0.325 * 1.0622 * 255.0;
                let c = -0.0620 * 255.0;
                a * x.powf(0.375) + b * x.sqrt() + c
            }
        }
    }

    /// The byte a linear value is stored as.
    pub fn encode(self, linear: f32) -> u8 {
        let steps = self.encode_steps(linear);
        let rounded = match self {
            SrgbStore::Exact => steps.round(),
            SrgbStore::Llvmpipe => steps.round_ties_even(),
        };
        rounded.clamp(0.0, 255.0) as u8
    }

    /// The linear value a stored byte is read back as (by blending).
    pub fn decode(self, byte: u8) -> f32 {
        let s = f32::from(byte);
        match self {
            SrgbStore::Exact => crate::assets::srgb_to_linear(s / 255.0),
            SrgbStore::Llvmpipe if byte <= 15 => s / (12.6 * 255.0),
            SrgbStore::Llvmpipe => {
                let u = s / 255.0;
                0.0023 + u * (0.0030 + u * (0.6935 + u * 0.3012))
            }
        }
    }

    /// A linear value as the target stores it and blending reads it back.
    pub fn store(self, linear: f32) -> f32 {
        self.decode(self.encode(linear))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BOTH: [SrgbStore; 2] = [SrgbStore::Exact, SrgbStore::Llvmpipe];

    #[test]
    fn every_byte_read_back_is_stored_as_itself() {
        // The rule the approximations must keep: a byte decoded and encoded again is that
        // byte, by its own encode and by the exact one.
        for store in BOTH {
            for byte in 0..=255u8 {
                let linear = store.decode(byte);
                assert_eq!(store.encode(linear), byte, "{store:?} byte {byte}");
                assert_eq!(
                    SrgbStore::Exact.encode(linear),
                    byte,
                    "{store:?} byte {byte}"
                );
            }
        }
    }

    #[test]
    fn llvmpipe_s_encode_is_within_its_tolerance_of_the_transfer_function() {
        // Mesa's source states ±0.17 of a step before rounding, inside the 0.6 allowed.
        let mut worst = 0.0f32;
        for k in 0..=100_000 {
            let x = k as f32 / 100_000.0;
            let error = SrgbStore::Llvmpipe.encode_steps(x) - SrgbStore::Exact.encode_steps(x);
            worst = worst.max(error.abs());
            let bytes = SrgbStore::Llvmpipe
                .encode(x)
                .abs_diff(SrgbStore::Exact.encode(x));
            assert!(bytes <= 1, "x = {x}: {bytes} steps apart");
        }
        assert!(worst <= 0.2, "worst encode error {worst} steps");
        // It is an approximation: some values round to the neighbouring byte.
        assert!(
            worst > 0.05,
            "worst encode error {worst}: not llvmpipe's curve"
        );
    }

    #[test]
    fn out_of_range_values_clamp_and_nan_is_zero() {
        for store in BOTH {
            assert_eq!(store.encode(-1.0), 0);
            assert_eq!(store.encode(2.0), 255);
            assert_eq!(store.encode(f32::NAN), 0);
            assert_eq!(store.encode(1.0), 255);
        }
    }
}
