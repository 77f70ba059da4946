//! The scene's billboard groups as a card technique (`frame::cards`): one
//! [`GpuBillboards`] per group of `SceneData::billboards`, showing its scene texture, tagged
//! in the pixel probe by its place among them. Each frame a blended group's instances are
//! sorted back to front when the eye moved (blending without depth writes is right only
//! when what is behind is drawn first); alpha-tested groups write depth and need no order.

use super::{BillboardRenderer, BillboardTexture, GpuBillboards, back_to_front};
use crate::error::Result;
use crate::frame::FrameContext;
use crate::frame::cards::{CardCounts, CardPass, CardSlots, CardTechnique};
use crate::frame::stage::{SceneInputs, StageSetup};
use crate::gpu::GpuContext;
use crate::scene::SceneData;

/// The billboards' shader and pipelines (`techniques::registry::card_techniques`).
pub struct BillboardCards {
    renderer: BillboardRenderer,
}

impl BillboardCards {
    /// Creates the shader and layouts.
    pub fn new(setup: &StageSetup) -> Self {
        BillboardCards {
            renderer: BillboardRenderer::new(setup.gpu, setup.frame_layout, setup.quads.clone()),
        }
    }
}

/// One scene's billboard groups on the GPU, in `SceneData::billboards`' order.
pub struct Billboards {
    /// The groups.
    pub groups: Vec<GpuBillboards>,
}

impl CardTechnique for BillboardCards {
    type Part = Billboards;

    fn id(&self) -> &'static str {
        "billboards"
    }

    fn upload(&self, inputs: &SceneInputs, slots: CardSlots) -> Result<Option<Billboards>> {
        if inputs.data.billboards.is_empty() {
            return Ok(None);
        }
        let groups = inputs
            .data
            .billboards
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let (t, _) = inputs.texture(g.texture, "a billboard group")?;
                let texture = BillboardTexture {
                    view: &t.view,
                    sampler: &t.sampler,
                    atlas: None,
                };
                let label = format!("billboards {i}");
                let tag = slots.first_tag + i as u32;
                Ok(self.renderer.group(inputs.gpu, g, texture, (&label, tag)))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Some(Billboards { groups }))
    }

    fn counts(&self, part: &Billboards) -> CardCounts {
        CardCounts {
            tags: part.groups.len() as u32,
            entries: 0,
        }
    }

    fn arrange(
        &self,
        gpu: &GpuContext,
        part: &mut Billboards,
        (ctx, data): (&FrameContext, &SceneData),
        _objects: &wgpu::Buffer,
    ) {
        let eye = ctx.camera.position;
        for (g, desc) in part.groups.iter_mut().zip(&data.billboards) {
            if g.blend && g.sorted_for != Some(eye) {
                g.set_centres(gpu, &back_to_front(&desc.centres, eye));
                g.sorted_for = Some(eye);
            }
        }
    }

    fn prepare(&mut self, device: &wgpu::Device, part: &Billboards, pass: &CardPass) {
        self.renderer.prepare(device, &part.groups, pass);
    }

    fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        part: &Billboards,
        frame_group: &wgpu::BindGroup,
        how: &CardPass,
    ) {
        self.renderer.draw(pass, frame_group, &part.groups, how);
    }
}
