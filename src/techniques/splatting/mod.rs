//! Multitexturing by texture splatting (techniques.md §1): several textures combined in one pass,
//! mixed by a separate control ("splat") map whose channels — alpha included — are the
//! weights of four layers:
//!
//! `c = Σ_k w_k · layer_k(uv · tiling_k)`, `w = control(uv_control) / Σ control`
//!
//! The layers live in one texture array, each with its own tiling; the control map has its
//! own UVs (the mesh's 0..1). A control texel of pure channel k gives exactly layer k; one
//! whose channels are all zero gives layer 0. Optional height-based blending uses each
//! layer's alpha as a height: `w'_k = max(w_k + h_k - (max_j(w_j + h_j) - depth), 0)`,
//! renormalised, so the layer standing highest wins sharply.
//! WGSL twin: `splat_weights` in `splatting.wgsl`.
//!
//! [`control_from_terrain`] makes a control map from a height field and its slope: sand low,
//! grass in between, rock on steep slopes, snow high up.

pub mod layers;

use glam::Vec4;

use crate::assets::{ColorSpace, Image};
use crate::math::smoothstep;
use crate::techniques::bump::height_gradient;

/// Softness of height-based blending.
pub const HEIGHT_BLEND_DEPTH: f32 = 0.2;

/// Normalised weights of a control texel; all-zero selects layer 0. With `heights`
/// (layer alphas), the height-based blend above.
pub fn splat_weights(control: [f32; 4], heights: Option<[f32; 4]>) -> [f32; 4] {
    let c = Vec4::from(control).max(Vec4::ZERO);
    let sum = c.element_sum();
    let mut w = if sum <= 1e-6 { Vec4::X } else { c / sum };
    if let Some(h) = heights {
        let lifted = w + Vec4::from(h);
        let top = lifted.max_element() - HEIGHT_BLEND_DEPTH;
        let present = Vec4::select(w.cmpgt(Vec4::ZERO), Vec4::ONE, Vec4::ZERO);
        let sharp = (lifted - Vec4::splat(top)).max(Vec4::ZERO) * present;
        let s = sharp.element_sum();
        if s > 1e-6 {
            w = sharp / s;
        }
    }
    w.to_array()
}

/// `Σ w_k · layer_k` (linear colours).
pub fn splat_color(layers: [Vec4; 4], weights: [f32; 4]) -> Vec4 {
    layers.iter().zip(weights).map(|(l, w)| *l * w).sum()
}

/// A control map (linear RGBA = sand, grass, rock, snow) for a terrain whose height map
/// `height` (0..1) spans `extent` world units and is displaced by `height_scale`.
pub fn control_from_terrain(height: &Image, extent: f32, height_scale: f32) -> Image {
    let texel_world = extent / height.width.max(1) as f32;
    Image::from_fn(height.width, height.height, ColorSpace::Linear, |x, y| {
        let h = height.texel_linear(x, y)[0];
        let (du, dv) = height_gradient(height, x, y, height_scale / texel_world);
        let slope = (du * du + dv * dv).sqrt(); // rise over run
        let snow = smoothstep(0.68, 0.78, h);
        let sand = 1.0 - smoothstep(0.18, 0.28, h);
        let rock = smoothstep(0.5, 0.9, slope) * (1.0 - snow);
        let grass = ((1.0 - sand - snow) * (1.0 - rock)).max(0.0);
        let sum = (sand + grass + rock + snow).max(1e-6);
        [sand / sum, grass / sum, rock / sum, snow / sum]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pure_channels_select_one_layer_and_sums_are_normalised() {
        assert_eq!(
            splat_weights([0.0, 0.0, 1.0, 0.0], None),
            [0.0, 0.0, 1.0, 0.0]
        );
        assert_eq!(
            splat_weights([0.0, 0.0, 0.0, 1.0], None),
            [0.0, 0.0, 0.0, 1.0]
        );
        assert_eq!(
            splat_weights([0.2, 0.2, 0.0, 0.0], None),
            [0.5, 0.5, 0.0, 0.0]
        );
        assert_eq!(splat_weights([0.0; 4], None), [1.0, 0.0, 0.0, 0.0]);
        let w = splat_weights([0.3, 0.9, 0.6, 0.2], None);
        assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn height_blend_lets_the_highest_layer_win() {
        let w = splat_weights([0.5, 0.5, 0.0, 0.0], Some([0.9, 0.1, 0.0, 0.0]));
        assert_eq!(w, [1.0, 0.0, 0.0, 0.0]);
        // Equal heights keep the plain mix.
        let w = splat_weights([0.5, 0.5, 0.0, 0.0], Some([0.3, 0.3, 0.3, 0.3]));
        assert!((w[0] - 0.5).abs() < 1e-6 && (w[1] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn terrain_control_puts_sand_low_snow_high_rock_on_slopes() {
        let hill = Image::from_fn(64, 64, ColorSpace::Linear, |x, _| {
            let v = x as f32 / 63.0;
            [v, v, v, 1.0]
        });
        let flat_low = Image::from_fn(8, 8, ColorSpace::Linear, |_, _| [0.05, 0.0, 0.0, 1.0]);
        let c = control_from_terrain(&flat_low, 10.0, 1.0).texel_linear(3, 3);
        assert!(c[0] > 0.99, "sand {c:?}");
        let steep = control_from_terrain(&hill, 1.0, 10.0).texel_linear(32, 32);
        assert!(steep[2] > 0.9, "rock {steep:?}");
        let gentle = control_from_terrain(&hill, 1000.0, 1.0);
        assert!(gentle.texel_linear(63, 5)[3] > 0.9, "snow");
        assert!(gentle.texel_linear(32, 5)[1] > 0.9, "grass");
    }
}
