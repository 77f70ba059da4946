//! The render target of every capture (mirror images, dynamic cube maps, impostor
//! atlases): a [`super::COLOR_FORMAT`] texture drawn into at run time and then sampled,
//! with its depth buffer and sampler, built in one place.

use super::{GpuContext, capture_texture, depth_view};

/// What a capture target holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CaptureShape {
    /// Width and height of one layer, texels.
    pub width: u32,
    /// Height, texels.
    pub height: u32,
    /// Layers: 1, or 6 for a cube.
    pub layers: u32,
    /// Sampled as a cube (6 layers).
    pub cube: bool,
    /// Mip levels (the chain is rebuilt after each capture when > 1).
    pub mips: u32,
}

/// Colour (one attachment per layer, level 0), depth shared by the layers, the view the
/// materials sample (a cube, or every level) and a linear clamped sampler (trilinear when
/// there are levels).
pub struct CaptureTarget {
    /// The colour texture.
    pub texture: wgpu::Texture,
    /// One render attachment per layer (level 0).
    pub attachments: Vec<wgpu::TextureView>,
    /// The view sampled by materials or billboards.
    pub sampled: wgpu::TextureView,
    /// Depth for the capture passes (cleared per pass).
    pub depth_view: wgpu::TextureView,
    /// Linear, clamped.
    pub sampler: wgpu::Sampler,
    /// Its shape.
    pub shape: CaptureShape,
}

impl CaptureTarget {
    /// Creates a target of `shape`, its resources labelled after `label`.
    pub fn new(gpu: &GpuContext, shape: CaptureShape, label: &str) -> Self {
        let (w, h) = (shape.width.max(1), shape.height.max(1));
        let texture = capture_texture(
            gpu,
            &format!("{label} image"),
            (w, h, shape.layers),
            shape.mips,
        );
        let attachments = (0..shape.layers)
            .map(|layer| {
                texture.create_view(&wgpu::TextureViewDescriptor {
                    label: Some(&format!("{label} layer {layer}")),
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_array_layer: layer,
                    array_layer_count: Some(1),
                    mip_level_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        let sampled = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some(&format!("{label} sampled view")),
            dimension: Some(if shape.cube {
                wgpu::TextureViewDimension::Cube
            } else {
                wgpu::TextureViewDimension::D2
            }),
            ..Default::default()
        });
        let sampler = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some(&format!("{label} sampler")),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: if shape.mips > 1 {
                wgpu::MipmapFilterMode::Linear
            } else {
                wgpu::MipmapFilterMode::Nearest
            },
            ..Default::default()
        });
        CaptureTarget {
            depth_view: depth_view(gpu, w, h, 1, &format!("{label} depth")),
            texture,
            attachments,
            sampled,
            sampler,
            shape: CaptureShape {
                width: w,
                height: h,
                ..shape
            },
        }
    }

    /// Its layer-0, level-0 attachment.
    pub fn attachment(&self) -> &wgpu::TextureView {
        &self.attachments[0]
    }
}
