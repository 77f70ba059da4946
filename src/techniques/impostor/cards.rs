//! The scene's impostor groups as a card technique (`frame::cards`): each group's capture
//! ([`GpuImpostor`]) and its cards, a billboard group of viewpoint-oriented quads of side
//! `2r` that show the capture. Once a frame the instances near the eye become real meshes
//! (at object-buffer entries reserved for them), the rest stay cards, and a capture is
//! scheduled when the view turned or moved too far; the capture pass draws only the object.

use super::{GpuImpostor, ImpostorAtlas, ImpostorParts, MAX_ATLAS_SIDE, bounding_sphere};
use crate::error::{Error, Result};
use crate::frame::cards::{CardCounts, CardMeshes, CardPass, CardSlots, CardTechnique};
use crate::frame::stage::{SceneInputs, StageSetup};
use crate::frame::{CaptureJob, FrameContext};
use crate::gpu::{GpuContext, RgbaImage};
use crate::scene::SceneData;
use crate::techniques::billboard::{
    BillboardGroup, BillboardMode, BillboardRenderer, BillboardTexture, GpuBillboards,
};

/// The impostors' cards' shader and pipelines, and the layout of their capture views
/// (`techniques::registry::card_techniques`).
pub struct ImpostorCards {
    renderer: BillboardRenderer,
    frame_layout: wgpu::BindGroupLayout,
}

impl ImpostorCards {
    /// Creates the shader and layouts.
    pub fn new(setup: &StageSetup) -> Self {
        ImpostorCards {
            renderer: BillboardRenderer::new(setup.gpu, setup.frame_layout, setup.quads.clone()),
            frame_layout: setup.frame_layout.clone(),
        }
    }
}

/// One scene's impostor groups on the GPU, in `SceneData::impostors`' order.
pub struct Impostors {
    /// Each group's capture and near/far split.
    pub groups: Vec<GpuImpostor>,
    /// Each group's cards on the GPU (the far instances this frame).
    pub cards: Vec<GpuBillboards>,
    /// What each group's cards are, as a billboard group (their centres: every instance).
    pub card_groups: Vec<BillboardGroup>,
    /// The object-buffer entries reserved for the groups' near instances, together.
    entries: u32,
}

impl Impostors {
    /// Captures made so far by group `group`.
    pub fn captures(&self, group: usize) -> Option<u64> {
        self.groups.get(group).map(|i| i.state.captures)
    }

    /// Reads back the current capture of group `group`.
    pub fn read(&self, gpu: &GpuContext, group: usize) -> Result<RgbaImage> {
        self.read_level(gpu, group, 0)?
            .ok_or_else(|| Error::Device("an impostor capture without level 0".into()))
    }

    /// Reads back mip level `level` of group `group`'s capture (`None` past its last
    /// level).
    pub fn read_level(
        &self,
        gpu: &GpuContext,
        group: usize,
        level: u32,
    ) -> Result<Option<RgbaImage>> {
        let i = self
            .groups
            .get(group)
            .ok_or_else(|| Error::InvalidArgument(format!("no impostor group {group}")))?;
        if level >= i.target.texture.mip_level_count() {
            return Ok(None);
        }
        let side = (i.side() >> level).max(1);
        crate::gpu::readback_texture_level(gpu, &i.target.texture, (level, 0), side, side).map(Some)
    }
}

impl CardTechnique for ImpostorCards {
    type Part = Impostors;

    fn id(&self) -> &'static str {
        "impostors"
    }

    fn upload(&self, inputs: &SceneInputs, slots: CardSlots) -> Result<Option<Impostors>> {
        let (gpu, data) = (inputs.gpu, inputs.data);
        if data.impostors.is_empty() {
            return Ok(None);
        }
        let mut part = Impostors {
            groups: Vec::new(),
            cards: Vec::new(),
            card_groups: Vec::new(),
            entries: 0,
        };
        // Room for each group's near instances, drawn as real meshes.
        let mut next_entry = slots.first_entry;
        for (k, g) in data.impostors.iter().enumerate() {
            let o = data.objects.get(g.object).ok_or_else(|| {
                Error::InvalidArgument(format!("impostor group {k} copies no object"))
            })?;
            let mesh = data.meshes.get(o.mesh).ok_or_else(|| {
                Error::InvalidArgument(format!("impostor group {k}'s object has no mesh"))
            })?;
            let (centre, radius) = bounding_sphere(mesh, o.model_matrix(0.0));
            let offset = centre - o.position;
            let label = format!("impostor {k} ({})", o.name);
            // At most MAX_ATLAS_SIDE texels a side (what scene files may ask for), whatever
            // the caller built (the viewer's atlas control, say).
            let mut settings = g.settings;
            settings.atlas = settings.atlas.map(|a| ImpostorAtlas {
                cells: a.cells.clamp(2, 16),
                ..a
            });
            let cells = settings.atlas.map_or(1, |a| a.cells);
            let side = gpu.max_texture_side().min(MAX_ATLAS_SIDE);
            let cell = settings.resolution.clamp(8, (side / cells).max(8));
            let mut imp = GpuImpostor::new(
                gpu,
                ImpostorParts {
                    object: g.object,
                    settings,
                    cell,
                    cells,
                    offset,
                    radius,
                    positions: g.centres.clone(),
                    near_distance: g.near_distance,
                },
                &self.frame_layout,
                &label,
            );
            imp.near_base = next_entry;
            if imp.near_distance > 0.0 {
                next_entry += imp.positions.len() as u32;
            }
            let quads = BillboardGroup {
                texture: 0,
                mode: BillboardMode::Viewpoint,
                axis: glam::Vec3::Y,
                size: glam::Vec2::splat(2.0 * radius),
                anchor: glam::Vec2::ZERO,
                cutoff: 0.5,
                blend: false,
                quads: 1,
                tint: glam::Vec4::ONE,
                centres: g.centres.iter().map(|c| *c + offset).collect(),
                // The cards stand for the model: they cast when it does.
                cast_shadows: o.cast_shadows,
            };
            let texture = BillboardTexture {
                view: &imp.target.sampled,
                sampler: &imp.target.sampler,
                atlas: settings.atlas,
            };
            let tag = slots.first_tag + k as u32;
            part.cards
                .push(self.renderer.group(gpu, &quads, texture, (&label, tag)));
            part.card_groups.push(quads);
            part.groups.push(imp);
        }
        part.entries = next_entry - slots.first_entry;
        Ok(Some(part))
    }

    fn counts(&self, part: &Impostors) -> CardCounts {
        CardCounts {
            tags: part.groups.len() as u32,
            entries: part.entries,
        }
    }

    fn arrange(
        &self,
        gpu: &GpuContext,
        part: &mut Impostors,
        (ctx, data): (&FrameContext, &SceneData),
        objects: &wgpu::Buffer,
    ) {
        for (imp, cards) in part.groups.iter_mut().zip(&mut part.cards) {
            let Some(model) = data.objects.get(imp.object) else {
                continue;
            };
            imp.arrange(
                gpu,
                ctx,
                (model.position, model.receive_shadows),
                cards,
                objects,
            );
            if let Some(mesh) = data.meshes.get(model.mesh) {
                imp.schedule(gpu, ctx, (mesh, model.position), cards);
            }
        }
    }

    fn meshes(&self, part: &Impostors) -> Vec<CardMeshes> {
        part.groups
            .iter()
            .filter(|imp| imp.near_count > 0)
            .map(|imp| CardMeshes {
                object: imp.object,
                entries: imp.near_base..imp.near_base + imp.near_count,
            })
            .collect()
    }

    fn jobs<'a>(&self, part: &'a Impostors) -> Vec<CaptureJob<'a>> {
        part.groups.iter().filter_map(GpuImpostor::job).collect()
    }

    /// Captures, and changes of which instances are real meshes: both change what the
    /// cards and copies show (and cast).
    fn generation(&self, part: &Impostors) -> u64 {
        part.groups
            .iter()
            .map(|i| i.state.captures + i.state.switches)
            .sum()
    }

    fn prepare(&mut self, device: &wgpu::Device, part: &Impostors, pass: &CardPass) {
        self.renderer.prepare(device, &part.cards, pass);
    }

    fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        part: &Impostors,
        frame_group: &wgpu::BindGroup,
        how: &CardPass,
    ) {
        self.renderer.draw(pass, frame_group, &part.cards, how);
    }
}
