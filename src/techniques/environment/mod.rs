//! Environment mapping (techniques.md §2): reflections emulated by indexing a map "at infinity" with
//! the reflected direction `r = reflect(-v, n) = 2(n·v)n - v`.
//!
//! Limits (the lecture's): every reflected ray is assumed to start from one point, so
//! there is no parallax and the lighting is fixed; objects do not reflect themselves.
//!
//! Two cube-face conventions live here:
//! - [`cube_face_uv_lecture`] is exactly the slide: the largest |component| picks the face,
//!   the other two components *in axis order* are divided by it and mapped with `(x+1)/2`.
//!   Its example `(-3.2, 5.1, -8.4)` → face -Z, `(0.31, 0.80)` is a unit test.
//! - [`cube_face_uv`] is the Vulkan/wgpu table the GPU samples with: the same face choice,
//!   but each face has its own `(sc, tc)` axes and signs so that `v` runs down the image
//!   as seen from the centre of the cube (e.g. on -Z, `sc = -x`, `tc = -y`). The two agree on
//!   the face, and differ in orientation: on -Z the lecture's `u` is the table's `1 - u` and
//!   its `v` is the table's `1 - v`.
//!
//! Sphere mapping has the slide's formula [`sphere_map_uv_lecture`] (a lat-long lookup with
//! the pole on +Z) and the classic view-space "matcap" [`matcap_uv`].

mod sources;

pub use sources::{CubeImage, CubeSource, ProceduralSky, debug_face_blue, equirect_uv};

use std::f32::consts::PI;

use glam::{Vec2, Vec3};

/// A cube map face, in wgpu/Vulkan layer order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CubeFace {
    /// +X (layer 0).
    PosX,
    /// -X (layer 1).
    NegX,
    /// +Y (layer 2).
    PosY,
    /// -Y (layer 3).
    NegY,
    /// +Z (layer 4).
    PosZ,
    /// -Z (layer 5).
    NegZ,
}

impl CubeFace {
    /// All faces in layer order.
    pub const ALL: [CubeFace; 6] = [
        CubeFace::PosX,
        CubeFace::NegX,
        CubeFace::PosY,
        CubeFace::NegY,
        CubeFace::PosZ,
        CubeFace::NegZ,
    ];

    /// The array layer of this face.
    pub fn layer(self) -> u32 {
        self as u32
    }

    /// The face with the given layer (0..6).
    pub fn from_layer(layer: u32) -> Option<CubeFace> {
        CubeFace::ALL.get(layer as usize).copied()
    }

    /// The outward axis of the face.
    pub fn axis(self) -> Vec3 {
        match self {
            CubeFace::PosX => Vec3::X,
            CubeFace::NegX => Vec3::NEG_X,
            CubeFace::PosY => Vec3::Y,
            CubeFace::NegY => Vec3::NEG_Y,
            CubeFace::PosZ => Vec3::Z,
            CubeFace::NegZ => Vec3::NEG_Z,
        }
    }

    /// Short name (`+x`, `-y`, ...).
    pub fn name(self) -> &'static str {
        ["+x", "-x", "+y", "-y", "+z", "-z"][self as usize]
    }

    /// The Vulkan table's `(sc, tc)` axes of this face: `u = (d·sc/|ma| + 1)/2`,
    /// `v = (d·tc/|ma| + 1)/2`.
    pub fn sc_tc(self) -> (Vec3, Vec3) {
        match self {
            CubeFace::PosX => (Vec3::NEG_Z, Vec3::NEG_Y),
            CubeFace::NegX => (Vec3::Z, Vec3::NEG_Y),
            CubeFace::PosY => (Vec3::X, Vec3::Z),
            CubeFace::NegY => (Vec3::X, Vec3::NEG_Z),
            CubeFace::PosZ => (Vec3::X, Vec3::NEG_Y),
            CubeFace::NegZ => (Vec3::NEG_X, Vec3::NEG_Y),
        }
    }
}

fn major_face(d: Vec3) -> (CubeFace, f32) {
    let a = d.abs();
    if a.x >= a.y && a.x >= a.z {
        (
            if d.x >= 0.0 {
                CubeFace::PosX
            } else {
                CubeFace::NegX
            },
            a.x,
        )
    } else if a.y >= a.z {
        (
            if d.y >= 0.0 {
                CubeFace::PosY
            } else {
                CubeFace::NegY
            },
            a.y,
        )
    } else {
        (
            if d.z >= 0.0 {
                CubeFace::PosZ
            } else {
                CubeFace::NegZ
            },
            a.z,
        )
    }
}

/// The slide's cube-map lookup: the largest |component| of `d` and its sign pick the face;
/// the other two components, in axis order, divided by that |component|, give `[-1, 1]`
/// coordinates mapped to `[0, 1]` by `(x + 1)/2`.
pub fn cube_face_uv_lecture(d: Vec3) -> (CubeFace, Vec2) {
    let (face, m) = major_face(d);
    let m = m.max(f32::MIN_POSITIVE);
    let (a, b) = match face {
        CubeFace::PosX | CubeFace::NegX => (d.y, d.z),
        CubeFace::PosY | CubeFace::NegY => (d.x, d.z),
        CubeFace::PosZ | CubeFace::NegZ => (d.x, d.y),
    };
    (face, Vec2::new((a / m + 1.0) * 0.5, (b / m + 1.0) * 0.5))
}

/// The Vulkan/wgpu cube lookup (the table the GPU uses): face by the largest |component|,
/// then `u = (sc/|ma| + 1)/2`, `v = (tc/|ma| + 1)/2` with the face's [`CubeFace::sc_tc`].
pub fn cube_face_uv(d: Vec3) -> (CubeFace, Vec2) {
    let (face, m) = major_face(d);
    let m = m.max(f32::MIN_POSITIVE);
    let (sc, tc) = face.sc_tc();
    (
        face,
        Vec2::new((d.dot(sc) / m + 1.0) * 0.5, (d.dot(tc) / m + 1.0) * 0.5),
    )
}

/// The inverse of [`cube_face_uv`]: the unit direction through `uv` of `face`.
pub fn cube_face_direction(face: CubeFace, uv: Vec2) -> Vec3 {
    let (sc, tc) = face.sc_tc();
    (face.axis() + sc * (2.0 * uv.x - 1.0) + tc * (2.0 * uv.y - 1.0)).normalize()
}

/// `r = reflect(-v, n) = 2(n·v)n - v`, with `v` the unit vector from the surface to the eye.
pub fn reflect_view(v: Vec3, n: Vec3) -> Vec3 {
    2.0 * n.dot(v) * n - v
}

/// The slide's sphere-map lookup of a unit direction `r` expressed in the map's frame (pole
/// on +Z): `u = atan2(r_y, r_x)/(2π) + ½`, `v = arccos(r_z)/π`.
///
/// Non-planar and distorting, as the slide warns: texels crowd at the poles and one
/// meridian is a seam. WGSL twin: `sphere_map_uv_lecture` in `environment.wgsl`.
pub fn sphere_map_uv_lecture(r: Vec3) -> Vec2 {
    let r = r.normalize_or(Vec3::Z);
    Vec2::new(
        r.y.atan2(r.x) / (2.0 * PI) + 0.5,
        r.z.clamp(-1.0, 1.0).acos() / PI,
    )
}

/// The classic view-space sphere map ("matcap"): for `r` in view space (camera looking down
/// -Z), `m = 2·sqrt(r_x² + r_y² + (r_z + 1)²)`, `(s, t) = (r_x/m + ½, r_y/m + ½)`.
/// Returned with `v = 1 - t`, since images are stored top row first.
/// WGSL twin: `matcap_uv` in `environment.wgsl`.
pub fn matcap_uv(r_view: Vec3) -> Vec2 {
    let m = 2.0 * (r_view.x * r_view.x + r_view.y * r_view.y + (r_view.z + 1.0).powi(2)).sqrt();
    let m = m.max(1e-6);
    Vec2::new(r_view.x / m + 0.5, 1.0 - (r_view.y / m + 0.5))
}

/// The inverse of [`sphere_map_uv_lecture`]: `φ = 2π(u - ½)`, `θ = πv`,
/// `r = (sinθ cosφ, sinθ sinφ, cosθ)`.
pub fn sphere_map_direction_lecture(uv: Vec2) -> Vec3 {
    let phi = 2.0 * PI * (uv.x - 0.5);
    let theta = PI * uv.y;
    Vec3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

/// The inverse of [`matcap_uv`] inside the unit disc: the view-space reflection seen at
/// `uv` on a sphere photographed from +Z; `None` outside the disc.
pub fn matcap_direction(uv: Vec2) -> Option<Vec3> {
    let x = 2.0 * uv.x - 1.0;
    let y = 2.0 * (1.0 - uv.y) - 1.0;
    let rr = x * x + y * y;
    if rr > 1.0 {
        return None;
    }
    let n = Vec3::new(x, y, (1.0 - rr).sqrt());
    Some(reflect_view(Vec3::Z, n))
}

/// How a 2D environment image is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SphereLayout {
    /// The slide's lat-long sphere map (pole on +Z).
    Lecture,
    /// A view-space matcap for a camera with the identity rotation (looking down -Z).
    Matcap,
}

/// Bakes `cube` into a `size`×`size` sphere-map image of `layout` (linear colour as
/// sRGB bytes), sampling the cube along each texel's direction. Outside a matcap's disc the
/// texel is black.
pub fn sphere_map_from_cube(
    cube: &CubeImage,
    size: u32,
    layout: SphereLayout,
) -> crate::assets::Image {
    crate::assets::Image::from_fn(size, size, crate::assets::ColorSpace::Srgb, |x, y| {
        let uv = Vec2::new(
            (x as f32 + 0.5) / size as f32,
            (y as f32 + 0.5) / size as f32,
        );
        let d = match layout {
            SphereLayout::Lecture => Some(sphere_map_direction_lecture(uv)),
            SphereLayout::Matcap => matcap_direction(uv),
        };
        match d {
            Some(d) => cube.sample(d),
            None => [0.0, 0.0, 0.0, 1.0],
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slide_example() {
        let (face, uv) = cube_face_uv_lecture(Vec3::new(-3.2, 5.1, -8.4));
        assert_eq!(face, CubeFace::NegZ);
        assert!((uv.x - 0.31).abs() < 0.005, "{uv}");
        assert!((uv.y - 0.80).abs() < 0.005, "{uv}");
        // The Vulkan table picks the same face, with both axes mirrored on -Z.
        let (face, vk) = cube_face_uv(Vec3::new(-3.2, 5.1, -8.4));
        assert_eq!(face, CubeFace::NegZ);
        assert!((vk - (Vec2::ONE - uv)).abs().max_element() < 1e-6, "{vk}");
    }

    #[test]
    fn face_centres_and_corners() {
        for face in CubeFace::ALL {
            let (f, uv) = cube_face_uv(face.axis());
            assert_eq!(f, face);
            assert!((uv - Vec2::splat(0.5)).length() < 1e-6);
            let (sc, tc) = face.sc_tc();
            // u grows along sc, v along tc.
            let (_, right) = cube_face_uv(face.axis() + sc * 0.5);
            let (_, down) = cube_face_uv(face.axis() + tc * 0.5);
            assert!(
                (right - Vec2::new(0.75, 0.5)).length() < 1e-6,
                "{face:?} {right}"
            );
            assert!(
                (down - Vec2::new(0.5, 0.75)).length() < 1e-6,
                "{face:?} {down}"
            );
        }
    }

    #[test]
    fn vulkan_table_matches_the_spec_for_every_face() {
        // Spot checks against the Vulkan specification's table (sc, tc, ma).
        let cases = [
            (
                Vec3::new(1.0, 0.5, 0.25),
                CubeFace::PosX,
                Vec2::new((-0.25 + 1.0) / 2.0, (-0.5 + 1.0) / 2.0),
            ),
            (
                Vec3::new(-1.0, 0.5, 0.25),
                CubeFace::NegX,
                Vec2::new((0.25 + 1.0) / 2.0, (-0.5 + 1.0) / 2.0),
            ),
            (
                Vec3::new(0.5, 1.0, 0.25),
                CubeFace::PosY,
                Vec2::new((0.5 + 1.0) / 2.0, (0.25 + 1.0) / 2.0),
            ),
            (
                Vec3::new(0.5, -1.0, 0.25),
                CubeFace::NegY,
                Vec2::new((0.5 + 1.0) / 2.0, (-0.25 + 1.0) / 2.0),
            ),
            (
                Vec3::new(0.5, 0.25, 1.0),
                CubeFace::PosZ,
                Vec2::new((0.5 + 1.0) / 2.0, (-0.25 + 1.0) / 2.0),
            ),
            (
                Vec3::new(0.5, 0.25, -1.0),
                CubeFace::NegZ,
                Vec2::new((-0.5 + 1.0) / 2.0, (-0.25 + 1.0) / 2.0),
            ),
        ];
        for (d, face, uv) in cases {
            let (f, got) = cube_face_uv(d);
            assert_eq!(f, face);
            assert!((got - uv).length() < 1e-6, "{d}: {got} vs {uv}");
        }
    }

    #[test]
    fn direction_is_the_inverse_of_the_lookup() {
        for face in CubeFace::ALL {
            for (u, v) in [(0.1, 0.2), (0.5, 0.5), (0.9, 0.3), (0.7, 0.95)] {
                let d = cube_face_direction(face, Vec2::new(u, v));
                let (f, uv) = cube_face_uv(d);
                assert_eq!(f, face);
                assert!((uv - Vec2::new(u, v)).length() < 1e-5);
            }
        }
    }

    #[test]
    fn sphere_map_at_poles_equator_and_axes() {
        let at = |x, y, z| sphere_map_uv_lecture(Vec3::new(x, y, z));
        assert!((at(0.0, 0.0, 1.0).y - 0.0).abs() < 1e-6, "north pole v = 0");
        assert!(
            (at(0.0, 0.0, -1.0).y - 1.0).abs() < 1e-6,
            "south pole v = 1"
        );
        assert!(
            (at(1.0, 0.0, 0.0) - Vec2::new(0.5, 0.5)).length() < 1e-6,
            "+X"
        );
        assert!(
            (at(0.0, 1.0, 0.0) - Vec2::new(0.75, 0.5)).length() < 1e-6,
            "+Y"
        );
        assert!(
            (at(0.0, -1.0, 0.0) - Vec2::new(0.25, 0.5)).length() < 1e-6,
            "-Y"
        );
        let neg_x = at(-1.0, 0.0, 0.0);
        assert!(
            (neg_x.x - 1.0).abs() < 1e-6 || neg_x.x.abs() < 1e-6,
            "-X is on the seam"
        );
        assert!((neg_x.y - 0.5).abs() < 1e-6);
    }

    #[test]
    fn matcap_maps_the_view_sphere_to_the_unit_disc() {
        // Looking straight back at the viewer (r = +Z view) hits the centre.
        assert!((matcap_uv(Vec3::Z) - Vec2::splat(0.5)).length() < 1e-6);
        // r = +X (grazing) lands at radius 1/(2·sqrt2) from the centre towards +u.
        let uv = matcap_uv(Vec3::X);
        assert!((uv - Vec2::new(0.5 + 1.0 / (2.0 * 2f32.sqrt()), 0.5)).length() < 1e-6);
        // Up in view space is up in the image (smaller v).
        assert!(matcap_uv(Vec3::Y).y < 0.5);
    }

    #[test]
    fn inverse_sphere_mappings_round_trip() {
        for (u, v) in [(0.2, 0.3), (0.5, 0.5), (0.8, 0.9), (0.6, 0.1)] {
            let uv = Vec2::new(u, v);
            let back = sphere_map_uv_lecture(sphere_map_direction_lecture(uv));
            assert!((back - uv).length() < 1e-5, "{uv} -> {back}");
            let m = matcap_direction(uv * 0.5 + 0.25).unwrap();
            assert!((matcap_uv(m) - (uv * 0.5 + 0.25)).length() < 1e-5);
        }
        assert!(matcap_direction(Vec2::new(0.01, 0.01)).is_none());
    }

    #[test]
    fn reflection_keeps_the_angle_to_the_normal() {
        let n = Vec3::Y;
        let v = Vec3::new(1.0, 1.0, 0.0).normalize();
        let r = reflect_view(v, n);
        assert!((r - Vec3::new(-1.0, 1.0, 0.0).normalize()).length() < 1e-6);
    }
}
