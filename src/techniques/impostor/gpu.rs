//! An impostor's capture on the GPU.

use crate::gpu::{GpuContext, capture_texture, cell_mip_levels, depth_view};

/// Where an impostor group's views are rendered: `cells × cells` square cells of `cell`
/// texels (one cell without an atlas), with a mip chain (made by `gpu::MipGenerator` after
/// each capture) that stops before the box filter would mix two cells, so far impostors
/// are filtered instead of aliasing and read less memory.
pub struct ImpostorTarget {
    /// Colour texture, all levels.
    pub texture: wgpu::Texture,
    /// Level 0, the render attachment of the capture.
    pub attachment: wgpu::TextureView,
    /// Every level, sampled by the billboards.
    pub view: wgpu::TextureView,
    /// Depth for the capture.
    pub depth_view: wgpu::TextureView,
    /// Trilinear, clamped (bilinear in the nearest level alone was about 10 % cheaper on
    /// lavapipe but showed a seam across a field of impostors where the level changes).
    pub sampler: wgpu::Sampler,
    /// Side of one cell in texels.
    pub cell: u32,
    /// Cells per side.
    pub cells: u32,
}

impl ImpostorTarget {
    /// Creates the target of `cells × cells` cells of `cell` texels.
    pub fn new(gpu: &GpuContext, cell: u32, cells: u32, label: &str) -> Self {
        let side = cell * cells;
        let texture = capture_texture(
            gpu,
            &format!("{label} capture"),
            (side, side, 1),
            cell_mip_levels(cell),
        );
        let attachment = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some(&format!("{label} capture level 0")),
            mip_level_count: Some(1),
            ..Default::default()
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some(&format!("{label} capture view")),
            ..Default::default()
        });
        let sampler = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some(&format!("{label} capture sampler")),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        ImpostorTarget {
            depth_view: depth_view(gpu, side, side, 1, &format!("{label} capture depth")),
            texture,
            attachment,
            view,
            sampler,
            cell,
            cells,
        }
    }

    /// Side of the whole texture in texels.
    pub fn side(&self) -> u32 {
        self.cell * self.cells
    }
}
