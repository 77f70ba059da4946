//! The GPU side of physically based shading: the environment's diffuse light
//! ([`super::irradiance::Irradiance`]) as a uniform in the surfaces' lighting group
//! (group 3, binding [`ENVIRONMENT_LIGHT_BINDING`]), beside the shadow maps.

use crate::gpu::GpuContext;
use crate::scene::SceneData;

use super::irradiance::Irradiance;

/// The binding of the environment light in group 3 (after the shadow maps' 0–2).
pub const ENVIRONMENT_LIGHT_BINDING: u32 = 3;

/// `EnvironmentLight` in `pbr.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct EnvironmentLightUniform {
    /// [`Irradiance::coefficients`], one per entry (w unused).
    pub sh: [[f32; 4]; 9],
    /// x: 1 when the scene's environment lights `pbr` surfaces (its irradiance replaces
    /// the uniform ambient).
    pub info: [f32; 4],
}

impl EnvironmentLightUniform {
    /// The uniform of `data`'s environment (none: zeros).
    pub fn of(data: &SceneData) -> Self {
        match data.environment.as_ref().filter(|e| e.lighting) {
            Some(env) => {
                let e = Irradiance::from_cube(&env.cube);
                EnvironmentLightUniform {
                    sh: e.coefficients.map(|c| c.extend(0.0).to_array()),
                    info: [1.0, 0.0, 0.0, 0.0],
                }
            }
            None => EnvironmentLightUniform::default(),
        }
    }
}

/// Group 3's entry for the environment light.
pub fn lighting_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    vec![wgpu::BindGroupLayoutEntry {
        binding: ENVIRONMENT_LIGHT_BINDING,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }]
}

/// A scene's environment light on the GPU.
pub struct GpuEnvironmentLight {
    buffer: wgpu::Buffer,
}

impl GpuEnvironmentLight {
    /// Projects `data`'s environment and uploads it.
    pub fn new(gpu: &GpuContext, data: &SceneData) -> Self {
        use wgpu::util::DeviceExt;
        let buffer = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("environment light (irradiance harmonics)"),
                contents: bytemuck::bytes_of(&EnvironmentLightUniform::of(data)),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        GpuEnvironmentLight { buffer }
    }

    /// Its entry in group 3.
    pub fn entry(&self) -> wgpu::BindGroupEntry<'_> {
        wgpu::BindGroupEntry {
            binding: ENVIRONMENT_LIGHT_BINDING,
            resource: self.buffer.as_entire_binding(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::EnvironmentData;
    use crate::techniques::environment::CubeImage;

    #[test]
    fn an_environment_lights_only_when_it_says_so() {
        let mut data = SceneData::empty("sky");
        assert_eq!(EnvironmentLightUniform::of(&data).info[0], 0.0);
        data.environment = Some(EnvironmentData {
            cube: CubeImage::debug(8),
            skybox: true,
            lighting: true,
        });
        let lit = EnvironmentLightUniform::of(&data);
        assert_eq!(lit.info[0], 1.0);
        assert!(lit.sh[0][..3].iter().any(|&c| c > 0.0));
        if let Some(e) = &mut data.environment {
            e.lighting = false;
        }
        assert_eq!(EnvironmentLightUniform::of(&data).info[0], 0.0);
    }
}
