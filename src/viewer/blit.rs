//! Draws the viewer's 3D views into the window with one texture sample a pixel
//! (`blit.wgsl`), under egui's panel, instead of as egui images.
//!
//! Measured on lavapipe (BENCHMARKS.md, viewer): egui's fragment shader, which runs both its
//! hardware and its manual filtering path under a uniform branch and dithers, took about
//! 55 ms for a 970×704 view, more than the basics scene itself (32 ms).

use crate::gpu::layout::{bind_entries, filtering_sampler, layout_entry, texture_2d};

/// The copy pipeline for one surface format, and its sampler.
pub struct ViewBlit {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
}

impl ViewBlit {
    /// The pipeline writing into `format` (the window surface's).
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let shader = crate::shaders::module(device, "viewer blit shader", "blit");
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewer blit layout"),
            entries: &[
                layout_entry(0, fragment, texture_2d()),
                layout_entry(1, fragment, filtering_sampler()),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("viewer blit pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("viewer blit pipeline"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_blit"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_blit"),
                compilation_options: Default::default(),
                targets: &[Some(format.into())],
            }),
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("viewer blit sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        ViewBlit {
            pipeline,
            layout,
            sampler,
        }
    }

    /// The bind group of one view's image (its non-sRGB view of the sRGB bytes).
    pub fn bind(&self, device: &wgpu::Device, image: &wgpu::TextureView) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewer blit group"),
            layout: &self.layout,
            entries: &bind_entries(&[
                (0, wgpu::BindingResource::TextureView(image)),
                (1, wgpu::BindingResource::Sampler(&self.sampler)),
            ]),
        })
    }

    /// Draws `image` over the window rectangle `rect` (pixels: x, y, width, height).
    pub fn draw(&self, pass: &mut wgpu::RenderPass, image: &wgpu::BindGroup, rect: [f32; 4]) {
        pass.set_viewport(rect[0], rect[1], rect[2], rect[3], 0.0, 1.0);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, image, &[]);
        pass.draw(0..3, 0..1);
    }
}
