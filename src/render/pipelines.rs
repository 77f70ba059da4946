//! Surface pipeline variants, built on demand from a hashable key.

use super::VERTEX_LAYOUT;
use crate::gpu::DEPTH_FORMAT;

/// Face culling of a variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CullMode {
    /// Cull back faces (counter-clockwise front faces).
    Back,
    /// Cull front faces.
    Front,
    /// Draw both sides.
    None,
}

/// Everything that makes two surface pipelines differ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SurfacePipelineKey {
    /// Colour target format.
    pub format: wgpu::TextureFormat,
    /// MSAA samples.
    pub sample_count: u32,
    /// Culling.
    pub cull: CullMode,
    /// The view contains a reflection (mirror views, cube-map faces): screen-space winding
    /// is reversed, so front faces are the clockwise ones. Culling and the shader's
    /// `front_facing` then still mean what they mean in an ordinary view.
    pub mirrored: bool,
    /// Alpha blending with depth writes off (materials with alpha < 1).
    pub blended: bool,
}

pub(super) fn surface_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    shader: &wgpu::ShaderModule,
    key: SurfacePipelineKey,
) -> wgpu::RenderPipeline {
    let label = format!("surface pipeline {key:?}");
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(&label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module: shader,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(VERTEX_LAYOUT)],
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            front_face: if key.mirrored {
                wgpu::FrontFace::Cw
            } else {
                wgpu::FrontFace::Ccw
            },
            cull_mode: match key.cull {
                CullMode::Back => Some(wgpu::Face::Back),
                CullMode::Front => Some(wgpu::Face::Front),
                CullMode::None => None,
            },
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(!key.blended),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState {
            count: key.sample_count,
            ..Default::default()
        },
        fragment: Some(wgpu::FragmentState {
            module: shader,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: key.format,
                blend: key.blended.then_some(wgpu::BlendState::ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}
