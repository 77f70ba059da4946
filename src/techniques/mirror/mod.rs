//! Planar mirrors (techniques.md §2d): the scene is rendered from the viewer mirrored in the mirror's
//! plane into a texture, which the mirror's surface shows at projective texture coordinates
//! taken from the main camera.
//!
//! For the plane `n·x + d = 0` (unit `n`) the reflection is `R = I - 2nnᵀ` with translation
//! `-2dn` ([`reflection_matrix`]); the mirrored view is `V·R`. `R` has determinant -1, so
//! triangle winding flips: the mirror pass uses pipelines whose front faces are clockwise
//! (culling and the shader's `front_facing` keep their meaning). Geometry behind the plane
//! must not appear: the mirror pass discards fragments with `n·p + d < 0` (a clip plane,
//! with `n` facing the viewer).
//!
//! The extra pass is costly, so the texture is reused while the scene does not change and the
//! viewpoint moved less than configurable thresholds ([`ReusePolicy`]); renders and reuses are
//! counted.
//!
//! Limits: one bounce (mirrors do not see each other's reflections), and the reflection
//! texture has the main view's resolution.

pub mod capture;

use glam::{Mat4, Vec3, Vec4};

use crate::frame::{
    CAPTURE_STAGES, CaptureJob, CaptureView, FrameContext, FrameUniform, SceneView,
};
use crate::gpu::{CaptureShape, CaptureTarget, GpuContext};

/// `R = I - 2nnᵀ` with translation `-2dn`: the reflection in the plane `n·x + d = 0`
/// (`n` normalised here).
pub fn reflection_matrix(n: Vec3, d: f32) -> Mat4 {
    let len = n.length();
    let (n, d) = (n / len, d / len);
    Mat4::from_cols(
        Vec4::new(
            1.0 - 2.0 * n.x * n.x,
            -2.0 * n.x * n.y,
            -2.0 * n.x * n.z,
            0.0,
        ),
        Vec4::new(
            -2.0 * n.y * n.x,
            1.0 - 2.0 * n.y * n.y,
            -2.0 * n.y * n.z,
            0.0,
        ),
        Vec4::new(
            -2.0 * n.z * n.x,
            -2.0 * n.z * n.y,
            1.0 - 2.0 * n.z * n.z,
            0.0,
        ),
        (-2.0 * d * n).extend(1.0),
    )
}

/// When the previous mirror image may be reused instead of re-rendered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReusePolicy {
    /// Largest eye movement (world units) that keeps the old image.
    pub max_distance: f32,
    /// Largest change of view direction (degrees) that keeps the old image.
    pub max_angle_deg: f32,
}

impl Default for ReusePolicy {
    fn default() -> Self {
        ReusePolicy {
            max_distance: 0.01,
            max_angle_deg: 0.5,
        }
    }
}

/// What the mirror image was made from.
#[derive(Debug, Clone, PartialEq)]
pub struct CaptureKey {
    /// Eye position.
    pub eye: Vec3,
    /// Unit view direction.
    pub forward: Vec3,
    /// A fingerprint of everything else that changes the image (object transforms, plane,
    /// target size, lights, time when the scene changes with it), compared bit for bit;
    /// any difference forces a re-render.
    pub scene: Vec<u32>,
}

impl ReusePolicy {
    /// Whether an image captured with `old` may stand for `new`.
    pub fn can_reuse(&self, old: &CaptureKey, new: &CaptureKey) -> bool {
        old.scene == new.scene
            && old.eye.distance(new.eye) <= self.max_distance
            && old
                .forward
                .dot(new.forward)
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees()
                <= self.max_angle_deg
    }
}

/// A planar mirror on an object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MirrorSettings {
    /// Normal in object space; the plane passes through the object's origin.
    pub normal: Vec3,
    /// Mix of the reflection over the object's shading.
    pub reflectivity: f32,
    /// When the previous image is reused.
    pub reuse: ReusePolicy,
}

impl MirrorSettings {
    /// The world plane `(n, d)` (unit `n`, `n·x + d = 0`) for the object's model matrix.
    pub fn world_plane(&self, model: Mat4) -> (Vec3, f32) {
        let n = (glam::Mat3::from_mat4(model).inverse().transpose() * self.normal)
            .normalize_or(Vec3::Y);
        let p = model.transform_point3(Vec3::ZERO);
        (n, -n.dot(p))
    }
}

/// Renders and reuses of one mirror.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MirrorStats {
    /// Mirror passes rendered.
    pub renders: u64,
    /// Frames that reused the previous image.
    pub reuses: u64,
}

/// A planar mirror on the GPU: the object, its settings, the target its reflected view is
/// drawn into (the main view's size), that view's frame uniform, and the reuse bookkeeping.
pub struct GpuMirror {
    /// The object that is the mirror.
    pub object: usize,
    /// Its settings.
    pub settings: MirrorSettings,
    /// The reflected view's target.
    pub target: CaptureTarget,
    /// The reflected view's frame uniform.
    pub view: SceneView,
    /// Its targets' label.
    label: String,
    /// What the current image was made from.
    pub last: Option<CaptureKey>,
    /// Renders and reuses so far.
    pub stats: MirrorStats,
    /// Whether this frame re-renders the image ([`GpuMirror::schedule`]).
    due: bool,
}

impl GpuMirror {
    /// A mirror whose target is 1×1 until the first frame sizes it.
    pub fn new(
        gpu: &GpuContext,
        object: usize,
        settings: MirrorSettings,
        frame_layout: &wgpu::BindGroupLayout,
        label: &str,
    ) -> Self {
        GpuMirror {
            object,
            settings,
            target: Self::target(gpu, (1, 1), label),
            view: SceneView::new(gpu, frame_layout, label),
            label: label.to_string(),
            last: None,
            stats: MirrorStats::default(),
            due: false,
        }
    }

    /// A reflection target of `size` pixels.
    pub fn target(gpu: &GpuContext, (width, height): (u32, u32), label: &str) -> CaptureTarget {
        let shape = CaptureShape {
            width,
            height,
            layers: 1,
            cube: false,
            mips: 1,
        };
        CaptureTarget::new(gpu, shape, label)
    }

    /// Whether the target has another size than the main view's.
    pub fn needs_resize(&self, size: (u32, u32)) -> bool {
        (self.target.shape.width, self.target.shape.height) != size
    }

    /// Makes the target again at `size` (the main view's) when it has another size, so the
    /// next image renders; returns whether it did (the surface must bind the new one).
    pub fn fit_to(&mut self, gpu: &GpuContext, size: (u32, u32)) -> bool {
        if !self.needs_resize(size) {
            return false;
        }
        self.target = Self::target(gpu, size, &self.label);
        self.last = None;
        true
    }

    /// Decides whether this frame re-renders the image or reuses the last one, and uploads
    /// the reflected camera when it renders. `scene` is the fingerprint of everything
    /// besides the camera the image depends on (transforms, lights, ambient light, debug
    /// view, other captures, time when the scene changes with it); the camera is judged
    /// by the reuse thresholds.
    pub fn schedule(&mut self, gpu: &GpuContext, ctx: &FrameContext, scene: &[u32]) {
        let camera = &ctx.camera;
        let (mut n, mut d) = self.settings.world_plane(ctx.models[self.object]);
        if n.dot(camera.position) + d < 0.0 {
            (n, d) = (-n, -d); // face the viewer: what is behind the mirror is clipped
        }
        let own = [n.x, n.y, n.z, d, ctx.size.0 as f32, ctx.size.1 as f32];
        let mut fingerprint: Vec<u32> = own.iter().map(|v| v.to_bits()).collect();
        fingerprint.extend_from_slice(scene);
        let key = CaptureKey {
            eye: camera.position,
            forward: (camera.target - camera.position).normalize_or_zero(),
            scene: fingerprint,
        };
        self.due = !self
            .last
            .as_ref()
            .is_some_and(|old| self.settings.reuse.can_reuse(old, &key));
        if !self.due {
            self.stats.reuses += 1;
            return;
        }
        self.stats.renders += 1;
        self.last = Some(key);
        let reflect = reflection_matrix(n, d);
        let eye = reflect.transform_point3(camera.position);
        let mut u = FrameUniform::from_matrices(
            eye,
            camera.view() * reflect,
            ctx.projection,
            ctx.ambient,
            &ctx.lights,
        );
        u.clip_plane = [n.x, n.y, n.z, d];
        self.view.write(gpu, &u);
    }

    /// The reflected view's pass when this frame renders one.
    pub fn job(&self, background: Vec4) -> Option<CaptureJob<'_>> {
        self.due.then(|| CaptureJob {
            label: "mirror pass",
            color: self.target.attachment(),
            depth: &self.target.depth_view,
            clear: background,
            views: vec![CaptureView {
                frame_group: &self.view.group,
                viewport: None,
            }],
            stages: &CAPTURE_STAGES,
            mirrored: true,
            clip: true,
            exclude: Some(self.object),
            only: None,
            mips: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflection_mirrors_points_and_is_an_involution() {
        // Plane y = 1: n = +Y, d = -1.
        let r = reflection_matrix(Vec3::Y, -1.0);
        assert!(
            (r.transform_point3(Vec3::new(2.0, 3.0, -1.0)) - Vec3::new(2.0, -1.0, -1.0)).length()
                < 1e-6
        );
        assert!(
            (r.transform_point3(Vec3::new(5.0, 1.0, 7.0)) - Vec3::new(5.0, 1.0, 7.0)).length()
                < 1e-6
        );
        assert!((r * r).abs_diff_eq(Mat4::IDENTITY, 1e-6));
        assert!((r.determinant() + 1.0).abs() < 1e-6);
        // Any plane: the midpoint of p and R(p) lies on the plane, the segment is along n.
        let n = Vec3::new(1.0, 2.0, -0.5).normalize();
        let r = reflection_matrix(n * 3.0, 0.7 * 3.0);
        let p = Vec3::new(0.3, -1.2, 2.0);
        let q = r.transform_point3(p);
        assert!((n.dot((p + q) * 0.5) + 0.7).abs() < 1e-5);
        assert!((q - p).normalize().cross(n).length() < 1e-5);
    }

    #[test]
    fn reuse_needs_a_static_scene_and_a_small_move() {
        let policy = ReusePolicy {
            max_distance: 0.1,
            max_angle_deg: 2.0,
        };
        let key = |x: f32, fx: f32, s: f32| CaptureKey {
            eye: Vec3::new(x, 0.0, 5.0),
            forward: Vec3::new(fx, 0.0, -1.0).normalize(),
            scene: vec![s.to_bits()],
        };
        assert!(policy.can_reuse(&key(0.0, 0.0, 1.0), &key(0.05, 0.0, 1.0)));
        assert!(
            !policy.can_reuse(&key(0.0, 0.0, 1.0), &key(0.5, 0.0, 1.0)),
            "moved"
        );
        assert!(
            !policy.can_reuse(&key(0.0, 0.0, 1.0), &key(0.0, 0.1, 1.0)),
            "turned"
        );
        assert!(
            !policy.can_reuse(&key(0.0, 0.0, 1.0), &key(0.0, 0.0, 2.0)),
            "scene changed"
        );
    }
}
