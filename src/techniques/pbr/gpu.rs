//! The GPU side of physically based shading, in the surfaces' lighting group (group 3,
//! beside the shadow maps' bindings 0–2): the environment's diffuse light
//! ([`super::irradiance::Irradiance`]) as a uniform (binding 3), and the split-sum table
//! ([`super::split_sum`]) that a compute pass fills once per renderer (bindings 4, 5),
//! and the environment's specular light ([`super::prefilter`]), a cube prefiltered per
//! roughness by one render pass per face and level when a scene loads (bindings 6, 7).
//! [`PbrLighting`] is the lighting input (`frame::lighting`) that gives the render core
//! these bindings: the table is its own, made once per renderer; the environment's light is
//! each scene's part.

use crate::frame::lighting::{LightingInput, LightingScene};
use crate::gpu::GpuContext;
use crate::scene::SceneData;

use super::irradiance::Irradiance;
use super::prefilter;
use crate::gpu::GpuCubeTexture;

/// The binding of the environment light in group 3 (after the shadow maps' 0–2).
pub const ENVIRONMENT_LIGHT_BINDING: u32 = 3;

/// `EnvironmentLight` in `pbr.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct EnvironmentLightUniform {
    /// [`Irradiance::coefficients`], one per entry (w unused).
    pub sh: [[f32; 4]; 9],
    /// x: 1 when the scene's environment lights `pbr` surfaces (its irradiance replaces
    /// the uniform ambient); y: its intensity (a factor of the coefficients already, and
    /// of the prefiltered radiance in the shader).
    pub info: [f32; 4],
}

impl EnvironmentLightUniform {
    /// The uniform of `data`'s environment (none: zeros).
    pub fn of(data: &SceneData) -> Self {
        match data.environment.as_ref().filter(|e| e.lighting) {
            Some(env) => {
                let e = Irradiance::from_cube(&env.cube);
                EnvironmentLightUniform {
                    sh: e
                        .coefficients
                        .map(|c| (c * env.intensity).extend(0.0).to_array()),
                    info: [1.0, env.intensity, 0.0, 0.0],
                }
            }
            None => EnvironmentLightUniform::default(),
        }
    }
}

/// Group 3's entries: the environment light, the split-sum table and its sampler, the
/// prefiltered cube and its sampler.
pub fn lighting_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    use crate::gpu::layout::{
        filtering_sampler, layout_entry, texture_2d, texture_cube, uniform_buffer,
    };
    let fragment = wgpu::ShaderStages::FRAGMENT;
    vec![
        layout_entry(ENVIRONMENT_LIGHT_BINDING, fragment, uniform_buffer(false)),
        layout_entry(ENVIRONMENT_LIGHT_BINDING + 1, fragment, texture_2d()),
        layout_entry(ENVIRONMENT_LIGHT_BINDING + 2, fragment, filtering_sampler()),
        layout_entry(ENVIRONMENT_LIGHT_BINDING + 3, fragment, texture_cube()),
        layout_entry(ENVIRONMENT_LIGHT_BINDING + 4, fragment, filtering_sampler()),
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
        let layers = read_rgba16f(gpu, &self.texture, 0, side, 1)?;
        Ok(layers.concat().into_iter().map(|t| [t[0], t[1]]).collect())
    }
}

/// A scene's environment light on the GPU: its harmonics and its prefiltered cube.
pub struct GpuEnvironmentLight {
    buffer: wgpu::Buffer,
    /// The specular light (black and unread without an environment that lights).
    pub prefiltered: PrefilteredCube,
}

impl GpuEnvironmentLight {
    /// Projects `data`'s environment, uploads it, and prefilters `cube` (its environment on
    /// the GPU) when the environment lights.
    pub fn new(gpu: &GpuContext, data: &SceneData, cube: Option<&GpuCubeTexture>) -> Self {
        use wgpu::util::DeviceExt;
        let buffer = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("environment light (irradiance harmonics)"),
                contents: bytemuck::bytes_of(&EnvironmentLightUniform::of(data)),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let lights = data.environment.as_ref().is_some_and(|e| e.lighting);
        let prefiltered = match cube.filter(|_| lights) {
            Some(cube) => PrefilteredCube::new(gpu, cube),
            None => PrefilteredCube::black(gpu),
        };
        GpuEnvironmentLight {
            buffer,
            prefiltered,
        }
    }

    /// Its entries in group 3.
    pub fn entries(&self) -> [wgpu::BindGroupEntry<'_>; 3] {
        let [cube, sampler] = self.prefiltered.entries();
        [
            wgpu::BindGroupEntry {
                binding: ENVIRONMENT_LIGHT_BINDING,
                resource: self.buffer.as_entire_binding(),
            },
            cube,
            sampler,
        ]
    }
}

/// Physically based shading as a lighting input: the split-sum table (made when the
/// renderer is) and each scene's [`GpuEnvironmentLight`], group 3's bindings 3–7.
pub struct PbrLighting {
    table: BrdfTable,
}

impl PbrLighting {
    /// Makes the split-sum table ([`BrdfTable::new`]).
    pub fn new(gpu: &GpuContext) -> Self {
        PbrLighting {
            table: BrdfTable::new(gpu),
        }
    }

    /// The split-sum table every scene's physically based surfaces read.
    pub fn brdf_table(&self) -> &BrdfTable {
        &self.table
    }
}

impl LightingInput for PbrLighting {
    type Part = GpuEnvironmentLight;

    fn id(&self) -> &'static str {
        "pbr"
    }

    fn layout_entries(&self) -> Vec<wgpu::BindGroupLayoutEntry> {
        lighting_entries()
    }

    fn upload(&self, scene: &LightingScene) -> crate::error::Result<GpuEnvironmentLight> {
        Ok(GpuEnvironmentLight::new(
            scene.gpu,
            scene.data,
            scene.environment,
        ))
    }

    fn entries<'a>(&'a self, part: &'a GpuEnvironmentLight) -> Vec<wgpu::BindGroupEntry<'a>> {
        [part.entries().as_slice(), &self.table.entries()].concat()
    }
}

/// `PrefilterPass` in `prefilter.wgsl`: one face of one level.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PrefilterPassUniform {
    /// 0..6, +X −X +Y −Y +Z −Z.
    pub face: u32,
    /// The level's face side.
    pub side: u32,
    /// The source cube's face side.
    pub source_side: f32,
    /// The level's roughness.
    pub roughness: f32,
}

/// The environment convolved with the GGX lobe of each roughness step
/// ([`prefilter::LEVELS`] mip levels of RGBA16F), drawn when it is made.
pub struct PrefilteredCube {
    /// Read back by the tests (native only).
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    sampler: wgpu::Sampler,
}

impl PrefilteredCube {
    fn texture(gpu: &GpuContext, side: u32, levels: u32) -> (wgpu::Texture, wgpu::TextureView) {
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("prefiltered environment cube"),
            size: wgpu::Extent3d {
                width: side,
                height: side,
                depth_or_array_layers: 6,
            },
            mip_level_count: levels,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba16Float,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("prefiltered environment cube view"),
            dimension: Some(wgpu::TextureViewDimension::Cube),
            ..Default::default()
        });
        (texture, view)
    }

    fn sampler(gpu: &GpuContext) -> wgpu::Sampler {
        gpu.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("prefiltered environment sampler"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        })
    }

    /// A one-texel black cube, for scenes whose environment does not light (the shader
    /// reads the ambient instead).
    pub fn black(gpu: &GpuContext) -> Self {
        let (texture, view) = Self::texture(gpu, 1, 1);
        // A new texture's contents are zero: nothing to upload.
        PrefilteredCube {
            texture,
            view,
            sampler: Self::sampler(gpu),
        }
    }

    /// Prefilters `source` (trilinear, with its mip chain): a pass per face and level,
    /// drawn now.
    pub fn new(gpu: &GpuContext, source: &GpuCubeTexture) -> Self {
        let base = prefilter::base_side(source.size);
        let (texture, view) = Self::texture(gpu, base, prefilter::LEVELS);
        let passes =
            PrefilterPasses::new(gpu, (&source.view, &source.sampler, source.size), &texture);
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("prefilter encoder"),
            });
        passes.record(&mut encoder);
        gpu.queue.submit([encoder.finish()]);
        PrefilteredCube {
            texture,
            view,
            sampler: Self::sampler(gpu),
        }
    }

    /// A cube of level-0 side `base` prefiltered from a cube drawn at run time (a dynamic
    /// probe's `source`, `source_side`² faces with a mip chain), and the passes that
    /// prefilter it again whenever the source's faces are redrawn.
    pub fn of_dynamic(
        gpu: &GpuContext,
        (source, sampler, source_side): (&wgpu::TextureView, &wgpu::Sampler, u32),
        base: u32,
    ) -> (Self, PrefilterPasses) {
        let (texture, view) = Self::texture(gpu, base, prefilter::LEVELS);
        let passes = PrefilterPasses::new(gpu, (source, sampler, source_side), &texture);
        let cube = PrefilteredCube {
            texture,
            view,
            sampler: Self::sampler(gpu),
        };
        (cube, passes)
    }

    /// The cube view (every level) and its trilinear sampler.
    pub fn binding(&self) -> (&wgpu::TextureView, &wgpu::Sampler) {
        (&self.view, &self.sampler)
    }

    /// Its face side at level 0.
    pub fn side(&self) -> u32 {
        self.texture.width()
    }

    /// Its entries in group 3 (the cube and its trilinear sampler).
    pub fn entries(&self) -> [wgpu::BindGroupEntry<'_>; 2] {
        [
            wgpu::BindGroupEntry {
                binding: ENVIRONMENT_LIGHT_BINDING + 3,
                resource: wgpu::BindingResource::TextureView(&self.view),
            },
            wgpu::BindGroupEntry {
                binding: ENVIRONMENT_LIGHT_BINDING + 4,
                resource: wgpu::BindingResource::Sampler(&self.sampler),
            },
        ]
    }

    /// Reads level `level` back: per face, its texels row by row as linear RGB (tests).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn read_back(
        &self,
        gpu: &GpuContext,
        level: u32,
    ) -> crate::error::Result<Vec<Vec<glam::Vec3>>> {
        let side = prefilter::level_side(self.side(), level);
        let faces = read_rgba16f(gpu, &self.texture, level, side, 6)?;
        Ok(faces
            .into_iter()
            .map(|face| {
                face.into_iter()
                    .map(|t| glam::Vec3::new(t[0], t[1], t[2]))
                    .collect()
            })
            .collect())
    }
}

/// Reads `layers` layers of mip level `level` (`side`² texels) of an RGBA16F texture back:
/// per layer, its texels row by row (tests).
#[cfg(not(target_arch = "wasm32"))]
fn read_rgba16f(
    gpu: &GpuContext,
    texture: &wgpu::Texture,
    level: u32,
    side: u32,
    layers: u32,
) -> crate::error::Result<Vec<Vec<[f32; 4]>>> {
    // 8 bytes a texel, rows padded to the 256 bytes a copy needs.
    let row = (side * 8).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("rgba16f texture readback"),
        size: u64::from(row * side * layers),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("rgba16f texture readback encoder"),
        });
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: level,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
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
            depth_or_array_layers: layers,
        },
    );
    gpu.queue.submit([encoder.finish()]);
    let bytes = crate::gpu::map_read(gpu, &buffer)?;
    Ok(bytes
        .chunks_exact((row * side) as usize)
        .map(|layer| {
            layer
                .chunks_exact(row as usize)
                .flat_map(|r| {
                    let halves: &[half::f16] = bytemuck::cast_slice(&r[..(side * 8) as usize]);
                    halves
                        .chunks_exact(4)
                        .map(|t| [t[0].to_f32(), t[1].to_f32(), t[2].to_f32(), t[3].to_f32()])
                        .collect::<Vec<_>>()
                })
                .collect()
        })
        .collect())
}

/// The passes that draw every level and face of a [`PrefilteredCube`] from one source:
/// made once, recorded whenever the source changes.
pub struct PrefilterPasses {
    pipeline: wgpu::RenderPipeline,
    /// One (uniform offset, source) bind group and one target view per pass.
    passes: Vec<(wgpu::BindGroup, wgpu::TextureView)>,
}

impl PrefilterPasses {
    fn new(
        gpu: &GpuContext,
        (source, sampler, source_side): (&wgpu::TextureView, &wgpu::Sampler, u32),
        texture: &wgpu::Texture,
    ) -> Self {
        use crate::gpu::layout::{filtering_sampler, layout_entry, texture_cube, uniform_buffer};
        let device = &gpu.device;
        let base = texture.width();
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("prefilter layout"),
            entries: &[
                layout_entry(0, fragment, uniform_buffer(false)),
                layout_entry(1, fragment, texture_cube()),
                layout_entry(2, fragment, filtering_sampler()),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("prefilter pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let shader = crate::shaders::module(device, "prefilter shader", "prefilter");
        let pipeline = crate::gpu::plain_pipeline(
            device,
            "prefilter pipeline",
            Some(&pipeline_layout),
            &shader,
            ("vs_fullscreen_triangle", "fs_prefilter"),
            wgpu::TextureFormat::Rgba16Float,
        );
        // One uniform per pass, each at an offset the device can bind.
        let stride = u64::from(device.limits().min_uniform_buffer_offset_alignment)
            .max(std::mem::size_of::<PrefilterPassUniform>() as u64);
        let levels: Vec<(u32, u32, PrefilterPassUniform)> = (0..prefilter::LEVELS)
            .flat_map(|level| {
                (0..6).map(move |face| {
                    let uniform = PrefilterPassUniform {
                        face,
                        side: prefilter::level_side(base, level),
                        source_side: source_side as f32,
                        roughness: prefilter::level_roughness(level),
                    };
                    (level, face, uniform)
                })
            })
            .collect();
        let mut bytes = vec![0u8; stride as usize * levels.len()];
        for (i, (_, _, uniform)) in levels.iter().enumerate() {
            let at = i * stride as usize;
            bytes[at..at + std::mem::size_of::<PrefilterPassUniform>()]
                .copy_from_slice(bytemuck::bytes_of(uniform));
        }
        use wgpu::util::DeviceExt;
        let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("prefilter passes"),
            contents: &bytes,
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let passes = levels
            .iter()
            .enumerate()
            .map(|(i, (level, face, _))| {
                let uniform = wgpu::BufferBinding {
                    buffer: &buffer,
                    offset: i as u64 * stride,
                    size: wgpu::BufferSize::new(std::mem::size_of::<PrefilterPassUniform>() as u64),
                };
                let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("prefilter bind group"),
                    layout: &layout,
                    entries: &crate::gpu::layout::bind_entries(&[
                        (0, wgpu::BindingResource::Buffer(uniform)),
                        (1, wgpu::BindingResource::TextureView(source)),
                        (2, wgpu::BindingResource::Sampler(sampler)),
                    ]),
                });
                let target = texture.create_view(&wgpu::TextureViewDescriptor {
                    label: Some("prefiltered level face"),
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_mip_level: *level,
                    mip_level_count: Some(1),
                    base_array_layer: *face,
                    array_layer_count: Some(1),
                    ..Default::default()
                });
                (group, target)
            })
            .collect();
        PrefilterPasses { pipeline, passes }
    }

    /// Records every pass (level by level, face by face).
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder) {
        for (group, target) in &self.passes {
            let mut pass = crate::gpu::begin_color_pass(encoder, "prefilter pass", target);
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, group, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::EnvironmentData;
    use crate::techniques::environment::CubeImage;

    #[test]
    fn the_uniforms_are_their_wgsl_twins_size() {
        crate::shaders::layout::assert_sizes(
            "prefilter",
            &[("PrefilterPass", std::mem::size_of::<PrefilterPassUniform>())],
        );
    }

    #[test]
    fn an_environment_lights_only_when_it_says_so() {
        let mut data = SceneData::empty("sky");
        assert_eq!(EnvironmentLightUniform::of(&data).info[0], 0.0);
        data.environment = Some(EnvironmentData {
            cube: CubeImage::debug(8),
            skybox: true,
            lighting: true,
            intensity: 1.0,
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
