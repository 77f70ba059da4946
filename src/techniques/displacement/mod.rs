//! Displacement mapping (techniques.md §6): the vertex shader moves each vertex along its normal,
//! `P_new = P_old + h·N` with `h = scale·height(u, v) + bias` (height sampled with an
//! explicit level of detail, as vertex shaders must). The stored mesh is never changed;
//! the silhouette shows the deformation; the mesh must be dense enough to carry the
//! detail (its subdivision level is a parameter of the plane grid and the sphere).
//!
//! Lighting uses normals recomputed from the same height field: for `S = P + hN`,
//! `S_u × S_v ≈ |P_u × P_v| N - h_v (N × P_u) + h_u (N × P_v)`, i.e. the bump formula with
//! `b = (h_u, h_v)/|P_u × P_v|` and the true surface derivatives `P_u`, `P_v` (taken per
//! pixel from screen-space derivatives of the undisplaced position and the UVs); the
//! frame's handedness is handled as in [`bump_normal`].
//! WGSL twin in `displacement.wgsl`.

use glam::Vec3;

use crate::techniques::bump::bump_normal;

/// `P_new = P_old + (scale·height + bias)·N`.
pub fn displace(p: Vec3, n: Vec3, height: f32, scale: f32, bias: f32) -> Vec3 {
    p + (scale * height + bias) * n
}

/// The normal of the displaced surface: `bump_normal(n, p_u, p_v, h_u/|p_u × p_v|, h_v/|p_u × p_v|)`
/// with `h_u`, `h_v` the derivatives of `h` per unit of `u`, `v`.
pub fn displaced_normal(n: Vec3, p_u: Vec3, p_v: Vec3, h_u: f32, h_v: f32) -> Vec3 {
    let area = p_u.cross(p_v).length().max(1e-12);
    bump_normal(n, p_u, p_v, h_u / area, h_v / area)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn displaced_plane_normal_matches_the_surface_it_makes() {
        // Plane z = 0 with P(u, v) = (2u, 3v, 0) displaced by h = 0.5 u along z: the surface
        // is z = 0.25 x, whose normal is (-0.25, 0, 1) normalised.
        let n = displaced_normal(
            Vec3::Z,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 3.0, 0.0),
            0.5,
            0.0,
        );
        let expected = Vec3::new(-0.25, 0.0, 1.0).normalize();
        assert!((n - expected).length() < 1e-6, "{n}");
        assert_eq!(
            displace(Vec3::ONE, Vec3::Z, 0.5, 2.0, -0.25),
            Vec3::new(1.0, 1.0, 1.75)
        );
    }
}
