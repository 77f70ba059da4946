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
