//! Normal mapping (techniques.md §5): the perturbed normal is precomputed and stored in a texture's
//! channels, `N = normalize(2·texel - 1)` (so `N_new = N_old + D` is baked in).
//!
//! - Tangent space: the texel is expressed in the TBN frame (tangent `T` along `+u`,
//!   bitangent `B = w (n × T)` up the image, i.e. along `-v` of mappa's and glTF's
//!   top-down texture coordinates, normal `n`: the glTF specification's frame, in which
//!   green is "up", the OpenGL convention) and re-oriented by it:
//!   `N = normalize(T·x + B·y + n·z)`. Reusable across meshes; tangents come from the mesh
//!   (glTF) or MikkTSpace. Two-channel maps drop `z` and rebuild it as `sqrt(1 - x² - y²)`.
//! - Object space: the texel is the normal in the object's frame, transformed by the
//!   normal matrix. Simple, but tied to one mesh.
//!
//! [`bake_normal_map`] derives a tangent-space map from a height field with the bump-mapping
//! formula, so a baked map and bump mapping with the same field agree.
//! WGSL twins in `normal_map.wgsl`.

use glam::Vec3;

use crate::assets::{ColorSpace, Image};
use crate::techniques::bump::{bump_normal, height_gradient};

/// `normalize(2·texel - 1)` for a three-channel map.
pub fn decode_normal(texel: [f32; 3]) -> Vec3 {
    (Vec3::from(texel) * 2.0 - Vec3::ONE).normalize_or(Vec3::Z)
}

/// A two-channel map: `x, y = 2·texel - 1`, `z = sqrt(1 - x² - y²)`.
pub fn decode_normal_two_channel(texel: [f32; 2]) -> Vec3 {
    let x = texel[0] * 2.0 - 1.0;
    let y = texel[1] * 2.0 - 1.0;
    Vec3::new(x, y, (1.0 - x * x - y * y).max(0.0).sqrt()).normalize_or(Vec3::Z)
}

/// `(n + 1)/2`, the encoding of a unit normal in a colour texel.
pub fn encode_normal(n: Vec3) -> [f32; 3] {
    ((n.normalize_or(Vec3::Z) + Vec3::ONE) * 0.5).to_array()
}

/// Re-orients a tangent-space normal by the TBN frame.
pub fn tangent_to_world(t: Vec3, tangent: Vec3, bitangent: Vec3, n: Vec3) -> Vec3 {
    (tangent * t.x + bitangent * t.y + n * t.z).normalize_or(n)
}

/// A tangent-space normal map of `height` (red channel), green up the image: per texel
/// `n' = bump_normal(ẑ, x̂, -ŷ, b_u, b_v) = normalize(-b_u, b_v, 1)` with the same central
/// differences and `strength` as bump mapping (`b_v` is the slope down the image, `+v`,
/// which is `-y` of the map's frame). Linear (data) texels.
pub fn bake_normal_map(height: &Image, strength: f32) -> Image {
    Image::from_fn(height.width, height.height, ColorSpace::Linear, |x, y| {
        let (b_u, b_v) = height_gradient(height, x, y, strength);
        let n = bump_normal(Vec3::Z, Vec3::X, -Vec3::Y, b_u, b_v);
        let e = encode_normal(n);
        [e[0], e[1], e[2], 1.0]
    })
}

/// An object-space normal map for mappa's UV sphere ([`crate::assets::Mesh::uv_sphere`]):
/// the tangent-space map baked from `height` is turned into the object frame of the
/// sphere at each texel (`T = ∂P/∂u`, `B = -∂P/∂v`, up the image, `n`, normalised), so on that sphere it
/// looks like the tangent-space map, and on any other mesh it is wrong (object-space maps
/// are tied to one mesh).
pub fn sphere_object_space_map(height: &Image, strength: f32) -> Image {
    let tangent_map = bake_normal_map(height, strength);
    let (w, h) = (height.width, height.height);
    Image::from_fn(w, h, ColorSpace::Linear, |x, y| {
        let (u, v) = ((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
        let (phi, theta) = (u * std::f32::consts::TAU, v * std::f32::consts::PI);
        let n = Vec3::new(
            theta.sin() * phi.sin(),
            theta.cos(),
            theta.sin() * phi.cos(),
        );
        let t = Vec3::new(phi.cos(), 0.0, -phi.sin());
        // Up the image: against ∂P/∂v.
        let b = -Vec3::new(
            theta.cos() * phi.sin(),
            -theta.sin(),
            theta.cos() * phi.cos(),
        );
        let texel = tangent_map.texel_linear(x, y);
        let local = decode_normal([texel[0], texel[1], texel[2]]);
        let e = encode_normal(tangent_to_world(local, t, b, n));
        [e[0], e[1], e[2], 1.0]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_texel_is_the_unperturbed_normal() {
        assert!((decode_normal([0.5, 0.5, 1.0]) - Vec3::Z).length() < 1e-6);
        assert!((decode_normal_two_channel([0.5, 0.5]) - Vec3::Z).length() < 1e-6);
        let n = tangent_to_world(Vec3::Z, Vec3::X, Vec3::Z, Vec3::Y);
        assert_eq!(n, Vec3::Y);
    }

    #[test]
    fn two_channel_rebuilds_z() {
        let n = Vec3::new(0.3, -0.4, 0.866).normalize();
        let e = encode_normal(n);
        let back = decode_normal_two_channel([e[0], e[1]]);
        assert!((back - n).length() < 1e-5, "{back} vs {n}");
    }

    #[test]
    fn baked_map_of_a_ramp_tilts_against_the_slope() {
        let ramp = Image::from_fn(16, 16, ColorSpace::Linear, |x, _| {
            let v = x as f32 / 16.0;
            [v, v, v, 1.0]
        });
        let map = bake_normal_map(&ramp, 4.0);
        let t = map.texel_linear(7, 7);
        let n = decode_normal([t[0], t[1], t[2]]);
        let expected = Vec3::new(-4.0 / 16.0, 0.0, 1.0).normalize();
        assert!((n - expected).length() < 0.01, "{n} vs {expected}");
    }

    #[test]
    fn baked_map_of_a_ramp_down_the_image_has_green_up() {
        // Height rising down the image (+v): the normal tilts up the image, which is
        // +green in the glTF (OpenGL) convention.
        let ramp = Image::from_fn(16, 16, ColorSpace::Linear, |_, y| {
            let v = y as f32 / 16.0;
            [v, v, v, 1.0]
        });
        let map = bake_normal_map(&ramp, 4.0);
        let t = map.texel_linear(7, 7);
        assert!(t[1] > 0.55, "green {} should be above 0.5", t[1]);
        let n = decode_normal([t[0], t[1], t[2]]);
        let expected = Vec3::new(0.0, 4.0 / 16.0, 1.0).normalize();
        assert!((n - expected).length() < 0.01, "{n} vs {expected}");
    }
}
