//! `#[repr(C)]` uniform structs shared with `lit.wgsl` and `frame.wgsl` (sizes checked
//! against naga's layout of the WGSL structs).

use glam::{Mat4, Vec3, Vec4};

use crate::math::{Camera, Light};
use crate::scene::{MAX_LIGHTS, MaterialData};

/// One light as the shader reads it.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LightUniform {
    /// xyz unit direction the light travels (w = 0; normalised here, once, so the shader
    /// does not per pixel) or position (w = 1).
    pub position: [f32; 4],
    /// rgb colour × intensity.
    pub color: [f32; 4],
    /// Attenuation coefficients (point lights).
    pub attenuation: [f32; 4],
}

impl From<&Light> for LightUniform {
    fn from(l: &Light) -> Self {
        match *l {
            Light::Directional {
                direction,
                color,
                intensity,
            } => LightUniform {
                position: direction.normalize_or_zero().extend(0.0).into(),
                color: (color * intensity).extend(1.0).into(),
                attenuation: [1.0, 0.0, 0.0, 0.0],
            },
            Light::Point {
                position,
                color,
                intensity,
                attenuation,
            } => LightUniform {
                position: position.extend(1.0).into(),
                color: (color * intensity).extend(1.0).into(),
                attenuation: attenuation.extend(0.0).into(),
            },
        }
    }
}

/// Per-frame data (group 0).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FrameUniform {
    /// World → clip.
    pub view_proj: [[f32; 4]; 4],
    /// World → view.
    pub view: [[f32; 4]; 4],
    /// Projection × view rotation only (the skybox's camera at the origin).
    pub sky_view_proj: [[f32; 4]; 4],
    /// Eye position (w unused).
    pub camera_pos: [f32; 4],
    /// Ambient light.
    pub ambient: [f32; 4],
    /// World-space clip plane `(n, d)`: fragments with `n·p + d < 0` are discarded.
    pub clip_plane: [f32; 4],
    /// xy: target size in pixels (sprites); zw: projection terms `P[2][2]`, `P[3][2]` (soft
    /// particles linearise depth with them).
    pub viewport: [f32; 4],
    /// x = number of lights used; y = 1 for an orthographic projection.
    pub light_count: [u32; 4],
    /// The lights.
    pub lights: [LightUniform; MAX_LIGHTS],
}

impl FrameUniform {
    /// Fills the uniform for `camera` with `projection`; lights past [`MAX_LIGHTS`] are
    /// ignored (scene validation rejects them earlier).
    pub fn with_projection(
        camera: &Camera,
        projection: Mat4,
        ambient: Vec3,
        lights: &[Light],
    ) -> Self {
        Self::from_matrices(camera.position, camera.view(), projection, ambient, lights)
    }

    /// From an eye position and explicit view and projection matrices (cube faces, mirror
    /// views: their views may include a reflection). The sky sees the view's 3×3 part only.
    pub fn from_matrices(
        eye: Vec3,
        view: Mat4,
        projection: Mat4,
        ambient: Vec3,
        lights: &[Light],
    ) -> Self {
        let mut packed = [LightUniform::default(); MAX_LIGHTS];
        for (slot, l) in packed.iter_mut().zip(lights) {
            *slot = LightUniform::from(l);
        }
        let rotation = Mat4::from_mat3(glam::Mat3::from_mat4(view));
        FrameUniform {
            view_proj: (projection * view).to_cols_array_2d(),
            view: view.to_cols_array_2d(),
            sky_view_proj: (projection * rotation).to_cols_array_2d(),
            camera_pos: eye.extend(1.0).into(),
            ambient: ambient.extend(0.0).into(),
            clip_plane: [0.0, 0.0, 0.0, 1.0],
            viewport: [1.0, 1.0, 0.0, 0.0],
            light_count: [lights.len().min(MAX_LIGHTS) as u32, 0, 0, 0],
            lights: packed,
        }
    }
}

/// Per-object transform (group 1, storage array indexed by instance).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ObjectUniform {
    /// Object → world.
    pub model: [[f32; 4]; 4],
    /// Inverse transpose of the model's 3×3, for normals.
    pub normal: [[f32; 4]; 4],
}

impl ObjectUniform {
    /// From a model matrix.
    pub fn new(model: Mat4) -> Self {
        let n = glam::Mat3::from_mat4(model).inverse().transpose();
        ObjectUniform {
            model: model.to_cols_array_2d(),
            normal: Mat4::from_mat3(n).to_cols_array_2d(),
        }
    }
}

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
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
