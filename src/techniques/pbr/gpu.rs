//! The GPU side of physically based shading, in the surfaces' lighting group (group 3,
//! beside the shadow maps' bindings 0–2): the environment's diffuse light
//! ([`super::irradiance::Irradiance`]) as a uniform (binding 3), and the split-sum table
//! ([`super::split_sum`]) that a compute pass fills once per renderer (bindings 4, 5).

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

/// Group 3's entries: the environment light, the split-sum table and its sampler.
pub fn lighting_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    use crate::gpu::layout::{filtering_sampler, layout_entry, texture_2d, uniform_buffer};
    let fragment = wgpu::ShaderStages::FRAGMENT;
    vec![
        layout_entry(ENVIRONMENT_LIGHT_BINDING, fragment, uniform_buffer(false)),
        layout_entry(ENVIRONMENT_LIGHT_BINDING + 1, fragment, texture_2d()),
        layout_entry(ENVIRONMENT_LIGHT_BINDING + 2, fragment, filtering_sampler()),
    ]
}

/// The split-sum table on the GPU: `TABLE_SIDE`² texels of `(A, B)` (RGBA16F, n·v
/// across, roughness down), filled by `brdf_table.wgsl` when it is made.
pub struct BrdfTable {
    /// Read back by the tests (native only).
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    sampler: wgpu::Sampler,
}

impl BrdfTable {
    /// Makes the table and submits the compute pass that fills it.
    pub fn new(gpu: &GpuContext) -> Self {
        let device = &gpu.device;
        let side = super::split_sum::TABLE_SIDE;
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("split-sum table"),
            size: wgpu::Extent3d {
                width: side,
                height: side,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba16Float,
            usage: wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("split-sum table view"),
            ..Default::default()
        });
        let shader = crate::shaders::module(device, "split-sum table shader", "brdf_table");
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("split-sum table pipeline"),
            layout: None,
            module: &shader,
            entry_point: Some("cs_brdf_table"),
            compilation_options: Default::default(),
            cache: None,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("split-sum table bind group"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            }],
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("split-sum table encoder"),
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("split-sum table pass"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &group, &[]);
            pass.dispatch_workgroups(side.div_ceil(8), side.div_ceil(8), 1);
        }
        gpu.queue.submit([encoder.finish()]);
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("split-sum table sampler"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        BrdfTable {
            texture,
            view,
            sampler,
        }
    }

    /// Its entries in group 3.
    pub fn entries(&self) -> [wgpu::BindGroupEntry<'_>; 2] {
        [
            wgpu::BindGroupEntry {
                binding: ENVIRONMENT_LIGHT_BINDING + 1,
                resource: wgpu::BindingResource::TextureView(&self.view),
            },
            wgpu::BindGroupEntry {
                binding: ENVIRONMENT_LIGHT_BINDING + 2,
                resource: wgpu::BindingResource::Sampler(&self.sampler),
            },
        ]
    }

    /// Reads the table back, row by row: `(A, B)` per texel (tests).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn read_back(&self, gpu: &GpuContext) -> crate::error::Result<Vec<[f32; 2]>> {
        let side = super::split_sum::TABLE_SIDE;
        // 8 bytes a texel: 32 texels make the 256-byte rows a copy needs.
        let row = side * 8;
        let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("split-sum table readback"),
            size: u64::from(row * side),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("split-sum table readback encoder"),
            });
        encoder.copy_texture_to_buffer(
            self.texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(side),
                },
            },
            wgpu::Extent3d {
                width: side,
                height: side,
                depth_or_array_layers: 1,
            },
        );
        gpu.queue.submit([encoder.finish()]);
        let bytes = crate::gpu::map_read(gpu, &buffer)?;
        let halves: &[half::f16] = bytemuck::cast_slice(&bytes);
        Ok(halves
            .chunks_exact(4)
            .map(|t| [t[0].to_f32(), t[1].to_f32()])
            .collect())
    }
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
