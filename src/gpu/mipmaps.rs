//! Mip chains made on the GPU for textures rendered at run time (impostor captures), with
//! an alpha-weighted 2×2 box filter (`mipmap.wgsl`).

use super::GpuContext;
use crate::gpu::layout::{layout_entry, texture_2d};

/// The alpha-weighted 2×2 box filter of one texel, as the GPU computes it:
/// `rgb = Σ a·rgb / Σ a`, `a = Σ a / 4` (transparent texels add no colour).
pub fn downsample_alpha_weighted(texels: [[f32; 4]; 4]) -> [f32; 4] {
    let mut sum = [0.0f32; 4];
    for t in texels {
        for c in 0..3 {
            sum[c] += t[c] * t[3];
        }
        sum[3] += t[3];
    }
    if sum[3] <= 0.0 {
        return [0.0; 4];
    }
    [
        sum[0] / sum[3],
        sum[1] / sum[3],
        sum[2] / sum[3],
        sum[3] * 0.25,
    ]
}

/// The number of mip levels that keep each of `cells × cells` square cells of `cell`
/// texels exact (the box filter never mixes two cells) and at least 4 texels wide.
pub fn cell_mip_levels(cell: u32) -> u32 {
    let mut levels = 1;
    let mut side = cell;
    while side.is_multiple_of(2) && side / 2 >= 4 {
        side /= 2;
        levels += 1;
    }
    levels
}

/// Fills mip levels 1.. of [`COLOR_FORMAT`](super::COLOR_FORMAT) textures from their level 0.
pub struct MipGenerator {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::RenderPipeline,
}

impl MipGenerator {
    /// Builds the downsampling pipeline.
    pub fn new(gpu: &GpuContext) -> Self {
        let device = &gpu.device;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("mip source layout"),
            entries: &[layout_entry(0, wgpu::ShaderStages::FRAGMENT, texture_2d())],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("mip pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let shader = crate::shaders::module(device, "mip shader", "mipmap");
        let pipeline = super::plain_color_pipeline(
            device,
            "mip downsample pipeline",
            Some(&pipeline_layout),
            &shader,
            ("vs_fullscreen_triangle", "fs_mip"),
        );
        MipGenerator { layout, pipeline }
    }

    /// Whether this adapter can downsample each layer of a layered texture: wgpu's GL
    /// backend cannot bind one layer of a layered texture as a sampled 2D view (a cube's
    /// faces; a single-layer atlas is fine).
    pub fn mips_layers(gpu: &GpuContext) -> bool {
        gpu.adapter.get_info().backend != wgpu::Backend::Gl
    }

    /// Records one pass per level `1..texture.mip_level_count()` of each array layer (the
    /// six faces of a probe's cube, or one atlas), each reading the level above it.
    pub fn record(
        &self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
    ) {
        for layer in 0..texture.depth_or_array_layers() {
            self.record_layer(gpu, encoder, texture, layer);
        }
    }

    fn record_layer(
        &self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
        layer: u32,
    ) {
        let level_view = |level: u32| {
            texture.create_view(&wgpu::TextureViewDescriptor {
                label: Some("mip level view"),
                dimension: Some(wgpu::TextureViewDimension::D2),
                base_mip_level: level,
                mip_level_count: Some(1),
                base_array_layer: layer,
                array_layer_count: Some(1),
                ..Default::default()
            })
        };
        for level in 1..texture.mip_level_count() {
            let source = level_view(level - 1);
            let group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("mip source bind group"),
                layout: &self.layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&source),
                }],
            });
            let target = level_view(level);
            let mut pass = super::begin_color_pass(encoder, "mip downsample pass", &target);
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &group, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transparent_texels_add_no_colour_and_alpha_is_the_mean() {
        let red = [1.0, 0.0, 0.0, 1.0];
        let clear = [0.0, 0.0, 0.0, 0.0];
        assert_eq!(
            downsample_alpha_weighted([red, clear, clear, clear]),
            [1.0, 0.0, 0.0, 0.25]
        );
        let half_blue = [0.0, 0.0, 1.0, 0.5];
        let m = downsample_alpha_weighted([red, half_blue, red, half_blue]);
        assert!((m[0] - 2.0 / 3.0).abs() < 1e-6 && (m[2] - 1.0 / 3.0).abs() < 1e-6);
        assert!((m[3] - 0.75).abs() < 1e-6);
        assert_eq!(downsample_alpha_weighted([clear; 4]), [0.0; 4]);
    }

    #[test]
    fn cell_levels_stop_where_a_cell_would_be_odd_or_under_4_texels() {
        assert_eq!(cell_mip_levels(256), 7); // 256 .. 4
        assert_eq!(cell_mip_levels(96), 5); // 96, 48, 24, 12, 6
        assert_eq!(cell_mip_levels(100), 3); // 100, 50, 25 (odd)
        assert_eq!(cell_mip_levels(8), 2); // 8, 4
    }
}
