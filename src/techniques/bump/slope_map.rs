//! The slope map of a height field, made on the GPU once when a scene is prepared
//! (`slopes.wgsl`): bump mapping and the normals of displaced surfaces read one texel of it
//! a pixel instead of four height texels.
//!
//! Texel `(x, y)` holds the central differences in texel space, `((h[x+1] - h[x-1]) / 2,
//! (h[y+1] - h[y-1]) / 2)` ([`super::height_slopes`] on the CPU), in `Rg16Float` (11
//! significant bits of each slope, whatever its size). Bilinear interpolation is linear,
//! so the map sampled bilinearly at `uv` equals the central differences of the bilinearly
//! filtered height at `uv ± one texel`, which the fragment shader computed before; with
//! nearest filtering both read the same texels. With clamp or mirror wrapping the two
//! differ only in the half texel along the edges.

use crate::error::Result;
use crate::gpu::layout::{bind_entries, layout_entry, uniform_buffer};
use crate::gpu::{GpuContext, GpuTexture, SamplerOptions, TextureWrap};
use wgpu::util::DeviceExt;

/// The format of slope maps.
pub const SLOPE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg16Float;

/// Builds slope maps: one full-screen pass a height map.
pub struct SlopeMapBuilder {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::RenderPipeline,
}

impl SlopeMapBuilder {
    /// Compiles the slope pass.
    pub fn new(gpu: &GpuContext) -> Self {
        let device = &gpu.device;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("height slopes layout"),
            entries: &[
                layout_entry(
                    0,
                    wgpu::ShaderStages::FRAGMENT,
                    wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                ),
                layout_entry(1, wgpu::ShaderStages::FRAGMENT, uniform_buffer(false)),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("height slopes pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let shader = crate::shaders::module(device, "height slopes shader", "slopes");
        let pipeline = crate::gpu::plain_pipeline(
            device,
            "height slopes pipeline",
            Some(&pipeline_layout),
            &shader,
            ("vs_slopes", "fs_slopes"),
            SLOPE_FORMAT,
        );
        SlopeMapBuilder { layout, pipeline }
    }

    /// The slope map of `height` (its level 0, one texel for each of its texels), sampled
    /// with the height map's filter and wrap and without mip levels (the shaders read
    /// level 0).
    pub fn build(
        &self,
        gpu: &GpuContext,
        height: &GpuTexture,
        sampler: &SamplerOptions,
        label: &str,
    ) -> Result<GpuTexture> {
        let device = &gpu.device;
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some(&format!("{label} slope map")),
            size: wgpu::Extent3d {
                depth_or_array_layers: 1,
                ..height.texture.size()
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: SLOPE_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some(&format!("{label} slope map view")),
            ..Default::default()
        });
        let level0 = height.texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some(&format!("{label} level 0 view")),
            base_mip_level: 0,
            mip_level_count: Some(1),
            ..Default::default()
        });
        let repeat = u32::from(sampler.wrap == TextureWrap::Repeat);
        let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{label} slope parameters")),
            contents: bytemuck::cast_slice(&[repeat, 0, 0, 0]),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("{label} slope bind group")),
            layout: &self.layout,
            entries: &bind_entries(&[
                (0, wgpu::BindingResource::TextureView(&level0)),
                (1, params.as_entire_binding()),
            ]),
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("height slopes encoder"),
        });
        {
            let mut pass = crate::gpu::begin_color_pass(&mut encoder, "height slopes pass", &view);
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &group, &[]);
            pass.draw(0..3, 0..1);
        }
        gpu.queue.submit([encoder.finish()]);
        let options = SamplerOptions {
            mipmaps: false,
            anisotropy: 1,
            ..*sampler
        };
        let sampler = device.create_sampler(&options.descriptor(&format!("{label} slope sampler")));
        gpu.check_validation()?;
        Ok(GpuTexture {
            texture,
            view,
            sampler,
        })
    }
}

/// The first of the slope map's two bindings in the material group (its view; the sampler
/// is the next), declared in `bump.wgsl`.
pub const SLOPES_BINDING: u32 = 15;

/// Slope maps as a material input (`frame::material`): the slope map of each height field
/// that a material bumps or displaces with, made when the scene is prepared, bound in the
/// group of every material whose height map has one; the others bind a 1×1 zero map.
pub struct SlopeMaps {
    builder: SlopeMapBuilder,
    zero: GpuTexture,
}

/// One scene's slope maps, by texture index (`None`: no material reads that texture's
/// slopes).
pub struct SceneSlopeMaps {
    maps: Vec<Option<GpuTexture>>,
}

impl SlopeMaps {
    /// Compiles the slope pass and makes the zero map.
    pub fn new(gpu: &GpuContext) -> Result<Self> {
        let builder = SlopeMapBuilder::new(gpu);
        let nearest = SamplerOptions::nearest_exact();
        let flat = crate::assets::Image::from_rgba8(
            1,
            1,
            vec![0, 0, 0, 255],
            crate::assets::ColorSpace::Linear,
        );
        let flat = GpuTexture::new(gpu, &flat, &nearest, "zero height map")?;
        let zero = builder.build(gpu, &flat, &nearest, "zero height map")?;
        Ok(SlopeMaps { builder, zero })
    }
}

impl crate::frame::material::MaterialInput for SlopeMaps {
    type Part = SceneSlopeMaps;

    fn id(&self) -> &'static str {
        "bump"
    }

    fn layout_entries(&self) -> Vec<wgpu::BindGroupLayoutEntry> {
        use crate::gpu::layout::{texture_2d, texture_and_sampler};
        texture_and_sampler(SLOPES_BINDING, wgpu::ShaderStages::FRAGMENT, texture_2d())
    }

    fn upload(&self, scene: &crate::frame::material::MaterialScene) -> Result<SceneSlopeMaps> {
        let mut maps: Vec<Option<GpuTexture>> = scene.data.textures.iter().map(|_| None).collect();
        for m in &scene.data.materials {
            let d = &m.detail;
            let Some(i) = d.height_map.filter(|_| d.bumps() || d.displaces()) else {
                continue;
            };
            let (Some(slot), Some(height), Some(t)) = (
                maps.get_mut(i),
                scene.textures.get(i),
                scene.data.textures.get(i),
            ) else {
                continue; // `Renderer::prepare` refused the index already
            };
            if slot.is_none() {
                let label = format!("texture {}", t.name);
                *slot = Some(self.builder.build(scene.gpu, height, &t.sampler, &label)?);
            }
        }
        Ok(SceneSlopeMaps { maps })
    }

    fn entries<'a>(
        &'a self,
        part: &'a SceneSlopeMaps,
        data: &crate::scene::SceneData,
        material: usize,
    ) -> Vec<wgpu::BindGroupEntry<'a>> {
        let map = data
            .materials
            .get(material)
            .and_then(|m| m.detail.height_map)
            .and_then(|i| part.maps.get(i))
            .and_then(Option::as_ref)
            .unwrap_or(&self.zero);
        crate::frame::material::sampled_entries(SLOPES_BINDING, map.binding()).to_vec()
    }
}
