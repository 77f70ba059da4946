//! How many blended surfaces lie along a pixel's ray in front of the opaque stage's depth,
//! counted on the scene's triangles (as the frame draws them: back faces culled unless
//! the material is double-sided). The probe keeps the nearest blended fragment only; more
//! layers than one mean the explanation leaves the others out.

use glam::{Mat4, Vec3};

use crate::render::GpuScene;
use crate::render::probe::PixelProbe;

/// The blended layers the ray through `probe`'s pixel meets in front of window depth
/// `opaque_depth`, by the frame's own view-projection.
pub(super) fn blended_layers_in_front(
    scene: &GpuScene,
    t: f32,
    probe: &PixelProbe,
    opaque_depth: f32,
) -> usize {
    let data = &scene.data;
    let (o, d) = super::cards::pixel_ray(probe, (0.0, 0.0));
    let view_proj = Mat4::from_cols_array_2d(&probe.frame.view_proj);
    let in_front = |p: Vec3| {
        let clip = view_proj * p.extend(1.0);
        clip.w > 0.0 && clip.z / clip.w < opaque_depth
    };
    let mut layers = 0;
    for object in data.objects.iter().filter(|o| o.visible) {
        let Some(material) = data.materials.get(object.material).filter(|m| m.blended()) else {
            continue;
        };
        let Some(mesh) = data.meshes.get(object.mesh) else {
            continue;
        };
        for m in object.placements(t) {
            let p: Vec<Vec3> = mesh
                .vertices
                .iter()
                .map(|v| m.transform_point3(Vec3::from(v.position)))
                .collect();
            for tri in mesh.indices.chunks_exact(3) {
                let Some([a, b, c]) = tri
                    .iter()
                    .map(|&i| p.get(i as usize).copied())
                    .collect::<Option<Vec<_>>>()
                    .and_then(|v| <[Vec3; 3]>::try_from(v).ok())
                else {
                    continue;
                };
                // Counter-clockwise as the eye sees it: a front face.
                let front = (b - a).cross(c - a).dot(o - a) > 0.0;
                if !front && !material.double_sided {
                    continue;
                }
                if let Some(s) = crate::math::ray_triangle(o, d, [a, b, c])
                    && in_front(o + d * s)
                {
                    layers += 1;
                }
            }
        }
    }
    layers
}
