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

use glam::{Mat4, Vec3, Vec4};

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

/// Renders and reuses of one mirror.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MirrorStats {
    /// Mirror passes rendered.
    pub renders: u64,
    /// Frames that reused the previous image.
    pub reuses: u64,
}

/// The mirror's render target: colour (sampled by the mirror surface) and depth, at the
/// main view's size.
pub struct MirrorTarget {
    /// Colour texture.
    pub texture: wgpu::Texture,
    /// Its view (render target and sampled image).
    pub view: wgpu::TextureView,
    /// Depth view.
    pub depth_view: wgpu::TextureView,
    /// Linear, clamped sampler.
    pub sampler: wgpu::Sampler,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl MirrorTarget {
    /// Creates a `width`×`height` target.
    pub fn new(gpu: &crate::gpu::GpuContext, width: u32, height: u32, label: &str) -> Self {
        let texture =
            crate::gpu::capture_texture(gpu, &format!("{label} image"), (width, height, 1), 1);
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some(&format!("{label} image view")),
            ..Default::default()
        });
        let depth_view = crate::gpu::depth_view(gpu, width, height, 1, &format!("{label} depth"));
        let sampler = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some(&format!("{label} sampler")),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        MirrorTarget {
            texture,
            view,
            depth_view,
            sampler,
            width,
            height,
        }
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
