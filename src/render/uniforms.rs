//! `#[repr(C)]` uniform structs shared with `lit.wgsl` and `frame.wgsl` (sizes checked
//! against naga's layout of the WGSL structs).

use glam::Vec4;

pub use crate::frame::{FrameUniform, LightUniform, ObjectUniform};
use crate::scene::MaterialData;

/// Material constants (group 2).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct MaterialUniform {
    /// Linear RGBA.
    pub base_color: [f32; 4],
    /// rgb k_s, a shininess.
    pub specular: [f32; 4],
    /// xy UV scale, z unlit flag.
    pub params: [f32; 4],
    /// x environment mode ([`crate::scene::EnvMapping`] as a number), y reflectivity.
    pub env: [f32; 4],
    /// x bump strength, y displacement scale, z displacement bias.
    pub detail: [f32; 4],
    /// Tiling of the four splat layers.
    pub splat_tiling: [f32; 4],
    /// xy: size of one height-map texel in UV units (central differences).
    pub texel: [f32; 4],
    /// Parallax occlusion mapping: x depth (UV units), y steps, z refinement halvings.
    pub parallax: [f32; 4],
    /// rgb emitted light (linear), a the alpha cutoff of masked materials.
    pub emissive: [f32; 4],
    /// x, y: factors of the decoded normal map's x and y (glTF's scale; y negated for
    /// green-down maps); z: occlusion strength.
    pub maps: [f32; 4],
    /// x metallic, y roughness factors (metallic-roughness materials).
    pub metallic_roughness: [f32; 4],
    /// The UV rotation's cos and sin, and the UV offset (`math::texture_transform`).
    pub uv_transform: [f32; 4],
    /// The UV set (0 or 1) of the base colour, normal, occlusion and emissive maps (the
    /// metallic-roughness map's is `metallic_roughness[2]`).
    pub uv_sets: [f32; 4],
    /// Each map's own UV transform (`MaterialData::map_uv`: base colour, normal, occlusion,
    /// emissive, metallic-roughness), two entries a map: the matrix's columns, then the
    /// offset.
    pub map_uv: [[f32; 4]; 10],
}

impl MaterialUniform {
    /// The uniform of `m`; `height_size` is its height map's size in texels. Which
    /// features are on is the pipeline's business (`render::material_features`).
    pub fn new(m: &MaterialData, height_size: Option<(u32, u32)>) -> Self {
        let d = &m.detail;
        let (scale, bias) = d.displacement.unwrap_or((0.0, 0.0));
        let tiling = d.splat.map_or([1.0; 4], |sp| sp.tiling);
        let (w, h) = height_size.unwrap_or((1, 1));
        MaterialUniform {
            detail: [d.bump_strength, scale, bias, 0.0],
            splat_tiling: tiling,
            texel: [1.0 / w.max(1) as f32, 1.0 / h.max(1) as f32, 0.0, 0.0],
            parallax: d.parallax.map_or([0.0; 4], |p| {
                [p.depth, p.steps as f32, p.refine as f32, 0.0]
            }),
            ..MaterialUniform::from(m)
        }
    }
}

impl From<&MaterialData> for MaterialUniform {
    /// The uniform without surface detail.
    fn from(m: &MaterialData) -> Self {
        MaterialUniform {
            base_color: m.base_color.into(),
            specular: m.specular.extend(m.shininess).into(),
            params: Vec4::new(
                m.uv_scale.x,
                m.uv_scale.y,
                if m.unlit { 1.0 } else { 0.0 },
                0.0,
            )
            .into(),
            env: [m.environment.shader_mode() as f32, m.reflectivity, 0.0, 0.0],
            detail: [0.0; 4],
            splat_tiling: [1.0; 4],
            texel: [1.0, 1.0, 0.0, 0.0],
            parallax: [0.0; 4],
            emissive: m
                .emissive
                .extend(match m.alpha {
                    crate::scene::AlphaMode::Mask { cutoff } => cutoff,
                    _ => 0.0,
                })
                .into(),
            maps: {
                let (scale, green) = m.detail.normal_map.map_or((1.0, 1.0), |n| {
                    (n.scale, if n.green_down { -1.0 } else { 1.0 })
                });
                [scale, scale * green, m.occlusion.map_or(0.0, |o| o.1), 0.0]
            },
            metallic_roughness: m.metallic_roughness.map_or([0.0; 4], |mr| {
                [mr.metallic, mr.roughness, m.uv_sets[4] as f32, 0.0]
            }),
            uv_transform: {
                let (sin, cos) = m.uv_rotation.sin_cos();
                [cos, sin, m.uv_offset.x, m.uv_offset.y]
            },
            uv_sets: [0, 1, 2, 3].map(|k| m.uv_sets[k] as f32),
            map_uv: std::array::from_fn(|i| {
                let a = m.map_uv[i / 2];
                if i % 2 == 0 {
                    [
                        a.matrix2.x_axis.x,
                        a.matrix2.x_axis.y,
                        a.matrix2.y_axis.x,
                        a.matrix2.y_axis.y,
                    ]
                } else {
                    [a.translation.x, a.translation.y, 0.0, 0.0]
                }
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Light;
    use glam::Vec3;

    #[test]
    fn directional_lights_reach_the_shader_with_unit_directions() {
        // lit.wgsl uses the direction as is (no per-pixel normalize).
        let light = Light::Directional {
            direction: Vec3::new(-3.0, -4.0, 0.0),
            color: Vec3::ONE,
            intensity: 1.0,
        };
        let u = LightUniform::from(&light);
        assert_eq!(u.position, [-0.6, -0.8, 0.0, 0.0]);
        let point = Light::Point {
            position: Vec3::new(2.0, 3.0, 4.0),
            color: Vec3::ONE,
            intensity: 1.0,
            attenuation: Vec3::new(1.0, 0.0, 0.0),
            range: f32::INFINITY,
        };
        assert_eq!(LightUniform::from(&point).position, [2.0, 3.0, 4.0, 1.0]);
    }
}

#[cfg(test)]
mod layout_tests {
    use super::*;

    #[test]
    fn uniform_sizes_match_naga_layouts_of_the_wgsl_structs() {
        crate::shaders::layout::assert_sizes(
            "lit",
            &[
                ("Light", std::mem::size_of::<LightUniform>()),
                ("Frame", std::mem::size_of::<FrameUniform>()),
                ("Object", std::mem::size_of::<ObjectUniform>()),
                ("Material", std::mem::size_of::<MaterialUniform>()),
            ],
        );
    }
}
