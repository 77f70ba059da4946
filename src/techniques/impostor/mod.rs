//! Impostors (SPEC §8): a billboard made on the fly. The object is rendered into an RGBA
//! texture with a transparent background by a camera fitted to its bounding sphere, and
//! that texture is drawn on viewpoint-oriented billboards; every instance of the object
//! shares the one capture.
//!
//! The capture is redone when the direction from the instances' centre to the eye turns by
//! more than `max_angle_deg` from the captured one, or the distance changes by more than the
//! ratio `max_distance_ratio` (either way); captures are counted.
//!
//! Instances nearer to the eye than `near_distance` are drawn as the real mesh instead (one
//! instanced draw), the others as impostors: geometry where it shows, billboards far away.
//!
//! Limits: an impostor is right only from (near) its capture direction — parallax and the
//! silhouette go wrong as the view turns, hence the re-capture; best for static, distant
//! objects. The capture is orthographic, matching the flat billboard.

use glam::{Mat4, Vec3};

use crate::assets::Mesh;
use crate::math::{Camera, Projection};

/// When an impostor is re-captured, and at what resolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpostorSettings {
    /// Largest view-direction change (degrees) that keeps the capture.
    pub max_angle_deg: f32,
    /// Largest distance ratio (≥ 1) that keeps the capture.
    pub max_distance_ratio: f32,
    /// Capture side in texels.
    pub resolution: u32,
}

impl Default for ImpostorSettings {
    fn default() -> Self {
        ImpostorSettings {
            max_angle_deg: 10.0,
            max_distance_ratio: 1.5,
            resolution: 256,
        }
    }
}

/// Instances of one object drawn as impostors.
#[derive(Debug, Clone, PartialEq)]
pub struct ImpostorGroup {
    /// The object captured (index into the scene's objects; it is not drawn itself).
    pub object: usize,
    /// Where instances stand (each shows the object moved from its own position to here).
    pub centres: Vec<Vec3>,
    /// Re-capture policy.
    pub settings: ImpostorSettings,
    /// Instances nearer to the eye than this are drawn as the real mesh (0 = never).
    pub near_distance: f32,
}

/// Splits instance positions into those nearer than `near_distance` to `eye` (drawn as the
/// real mesh) and the rest (impostors).
pub fn split_near_far(centres: &[Vec3], eye: Vec3, near_distance: f32) -> (Vec<Vec3>, Vec<Vec3>) {
    centres
        .iter()
        .partition(|c| c.distance(eye) < near_distance)
}

/// The bounding sphere of `mesh` under `model` (centre of the bounds, farthest vertex).
pub fn bounding_sphere(mesh: &Mesh, model: Mat4) -> (Vec3, f32) {
    let (lo, hi) = mesh.bounds();
    let centre = model.transform_point3((lo + hi) * 0.5);
    let radius = mesh
        .vertices
        .iter()
        .map(|v| {
            model
                .transform_point3(Vec3::from(v.position))
                .distance(centre)
        })
        .fold(0.0f32, f32::max)
        .max(1e-4);
    (centre, radius)
}

/// An orthographic camera looking at the sphere from `direction` (unit, from the centre
/// towards the eye) that frames it exactly: height `2r`, eye at `3r`.
pub fn capture_camera(centre: Vec3, radius: f32, direction: Vec3) -> Camera {
    let dir = direction.normalize_or(Vec3::Z);
    let up = if dir.cross(Vec3::Y).length_squared() < 1e-6 {
        Vec3::Z
    } else {
        Vec3::Y
    };
    Camera {
        position: centre + dir * (3.0 * radius),
        target: centre,
        up,
        projection: Projection::Orthographic {
            height: 2.0 * radius,
        },
        near: radius,
        far: 5.0 * radius,
    }
}

/// Capture bookkeeping of one group.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ImpostorState {
    /// Direction and distance of the current capture.
    pub captured: Option<(Vec3, f32)>,
    /// Captures made so far.
    pub captures: u64,
}

impl ImpostorState {
    /// Whether the view `(direction, distance)` needs a new capture under `settings`.
    pub fn needs_capture(
        &self,
        direction: Vec3,
        distance: f32,
        settings: &ImpostorSettings,
    ) -> bool {
        let Some((d, r)) = self.captured else {
            return true;
        };
        let angle = d.dot(direction).clamp(-1.0, 1.0).acos().to_degrees();
        let ratio = (distance / r.max(1e-6)).max(r / distance.max(1e-6));
        angle > settings.max_angle_deg || ratio > settings.max_distance_ratio
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_capture_camera_frames_the_bounding_sphere() {
        let mesh = Mesh::uv_sphere(2.0, 16, 8);
        let (c, r) = bounding_sphere(&mesh, Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0)));
        assert!((c - Vec3::new(1.0, 2.0, 3.0)).length() < 1e-4 && (r - 2.0).abs() < 1e-3);
        let cam = capture_camera(c, r, Vec3::X);
        let vp = cam.view_projection(1.0);
        // The sphere's rim touches the image edges.
        let edge = vp.project_point3(c + Vec3::Y * r);
        assert!((edge.y - 1.0).abs() < 1e-4, "{edge}");
        let side = vp.project_point3(c + Vec3::Z * r);
        assert!((side.x.abs() - 1.0).abs() < 1e-4, "{side}");
    }

    #[test]
    fn near_instances_become_real_meshes() {
        let c = [
            Vec3::ZERO,
            Vec3::new(5.0, 0.0, 0.0),
            Vec3::new(20.0, 0.0, 0.0),
        ];
        let (near, far) = split_near_far(&c, Vec3::ZERO, 6.0);
        assert_eq!((near.len(), far.len()), (2, 1));
        let (near, far) = split_near_far(&c, Vec3::ZERO, 0.0);
        assert_eq!((near.len(), far.len()), (0, 3));
    }

    #[test]
    fn recapture_on_angle_or_distance() {
        let s = ImpostorSettings {
            max_angle_deg: 10.0,
            max_distance_ratio: 1.5,
            resolution: 64,
        };
        let mut st = ImpostorState::default();
        assert!(st.needs_capture(Vec3::Z, 10.0, &s));
        st.captured = Some((Vec3::Z, 10.0));
        let turned = |deg: f32| {
            let a = deg.to_radians();
            Vec3::new(a.sin(), 0.0, a.cos())
        };
        assert!(!st.needs_capture(turned(5.0), 10.0, &s));
        assert!(st.needs_capture(turned(15.0), 10.0, &s));
        assert!(!st.needs_capture(Vec3::Z, 14.0, &s));
        assert!(st.needs_capture(Vec3::Z, 16.0, &s));
        assert!(st.needs_capture(Vec3::Z, 6.0, &s));
    }
}
