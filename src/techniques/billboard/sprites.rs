//! Sprites (techniques.md §7): screen-aligned images mapped 1:1 to pixels, drawn last
//! ([`FrameStage::Overlay`]), alpha-blended, depth ignored. A sprite at top-left pixel
//! `p` with a `w`×`h` texture and whole-number `scale` covers `[p, p + scale (w, h))`; the
//! vertex stage turns those pixels into clip space with the frame's viewport
//! (`vs_sprite` in `billboard.wgsl`), so one texel covers `scale²` pixels.
//!
//! Limits: drawn in the main view only (captures and mirrors show no HUD); no rotation.

use wgpu::util::DeviceExt;

use super::Sprite;
use crate::error::Result;
use crate::frame::FrameStage;
use crate::frame::stage::{
    SceneInputs, StageParticipant, StagePass, StagePlace, StageSetup, StageTarget,
};
use crate::gpu::layout::{filtering_sampler, layout_entry, texture_2d, uniform_buffer};
use crate::gpu::{GpuContext, OverFramePipelines};
use crate::shaders;

/// One sprite on the GPU: its texture and its rectangle in pixels.
pub struct GpuSprite {
    group: wgpu::BindGroup,
}

/// The sprites' shader, layout and pipelines (one per target kind).
pub struct SpriteRenderer {
    layout: wgpu::BindGroupLayout,
    /// Over everything, alpha-blended: depth neither tested nor written.
    pipelines: OverFramePipelines,
}

impl SpriteRenderer {
    /// Creates the shader and layouts.
    pub fn new(setup: &StageSetup) -> Self {
        let device = &setup.gpu.device;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sprite layout"),
            entries: &[
                layout_entry(2, wgpu::ShaderStages::FRAGMENT, texture_2d()),
                layout_entry(3, wgpu::ShaderStages::FRAGMENT, filtering_sampler()),
                layout_entry(4, wgpu::ShaderStages::VERTEX, uniform_buffer(false)),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sprite pipeline layout"),
            bind_group_layouts: &[Some(setup.frame_layout), Some(&layout)],
            immediate_size: 0,
        });
        SpriteRenderer {
            layout,
            pipelines: OverFramePipelines::new(
                "sprite pipeline",
                Some(pipeline_layout),
                shaders::module(device, "sprite shader", "billboard"),
                ("vs_sprite", "fs_sprite"),
                Some(wgpu::BlendState::ALPHA_BLENDING),
            ),
        }
    }

    /// Uploads sprite `s` showing `texture` (`size`: its texels).
    fn sprite(
        &self,
        gpu: &GpuContext,
        s: &Sprite,
        texture: &crate::gpu::GpuTexture,
        size: (u32, u32),
    ) -> GpuSprite {
        let scale = s.scale.max(1) as f32;
        let rect = [
            s.position.x,
            s.position.y,
            size.0 as f32 * scale,
            size.1 as f32 * scale,
        ];
        let buffer = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("sprite rectangle"),
                contents: bytemuck::cast_slice(&rect),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sprite bind group"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&texture.view),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::Sampler(&texture.sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: buffer.as_entire_binding(),
                },
            ],
        });
        GpuSprite { group }
    }
}

/// The scene's sprites at [`FrameStage::Overlay`], in the main view.
impl StageParticipant for SpriteRenderer {
    type Part = Vec<GpuSprite>;

    const PLACE: StagePlace = StagePlace {
        id: "sprites",
        stage: FrameStage::Overlay,
        in_captures: false,
    };

    fn upload(&self, inputs: &SceneInputs) -> Result<Option<Vec<GpuSprite>>> {
        let data = inputs.data;
        if data.sprites.is_empty() {
            return Ok(None);
        }
        let sprites = data
            .sprites
            .iter()
            .map(|sp| {
                let (texture, loaded) = inputs.texture(sp.texture, "a sprite")?;
                let image = &loaded.image;
                Ok(self.sprite(inputs.gpu, sp, texture, (image.width, image.height)))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Some(sprites))
    }

    fn prepare(&mut self, device: &wgpu::Device, _part: &Self::Part, target: &StageTarget) {
        let target = (target.format, target.sample_count);
        self.pipelines.prepare(device, target);
    }

    fn draw(
        &self,
        _gpu: &GpuContext,
        pass: &mut wgpu::RenderPass<'_>,
        sprites: &Vec<GpuSprite>,
        view: &StagePass,
    ) {
        let Some(pipeline) = self.pipelines.get((view.format, view.sample_count)) else {
            return;
        };
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, view.frame_group, &[]);
        for s in sprites {
            pass.set_bind_group(1, &s.group, &[]);
            pass.draw(0..6, 0..1);
        }
    }
}
