//! Cards among the surfaces, as registered card techniques: textured quads at many centres
//! (billboard groups, impostor groups' cards) that are depth-tested with the scene's
//! surfaces. A technique that draws such cards implements [`CardTechnique`] in its folder
//! and adds one line to `techniques::registry::card_techniques`; the render core uploads
//! each one's per-scene part with the scene and, without naming it, asks it once a frame
//! to arrange its cards for the eye, records the captures it asks for
//! ([`super::CaptureJob`]: an impostor's view of its object), and has it draw:
//!
//! - in the opaque stage (alpha-tested cards, depth written) and the blended stage
//!   (blended cards, back to front, depth not written) of the main view and of every
//!   capture that draws those stages, after the surfaces of that stage;
//! - into the shadow maps' depth passes ([`super::lighting::DepthJob`]), each card that
//!   casts as its cut-out shape;
//! - into the pixel probe's card passes ([`CardProbe`]), which find the nearest card
//!   fragment in front of the surfaces and read back its [`card_record`]s.
//!
//! A technique may also draw scene objects as real meshes at object-buffer entries it
//! reserves and writes each frame ([`CardMeshes`]: an impostor group's instances near the
//! eye); the core draws them with the object's mesh and material wherever it draws that
//! object's surfaces, shadow maps included.
//!
//! As elsewhere in `frame`, the technique is made once per renderer (its shader and
//! pipelines) and its [`CardTechnique::Part`] is one scene's (`None` for a scene without
//! it). Techniques draw in registry order; the probe tags and object-buffer entries of
//! each start after those of the techniques before it ([`CardSlots`]).
//!
//! Limits: a capture that draws one object only (`CaptureJob::only`) draws no cards;
//! cards are drawn with their own pipelines (group 0 is the frame uniform, group 1 the
//! technique's), never with the surface shader.

use std::any::Any;
use std::ops::Range;

use super::stage::{SceneInputs, StageTarget};
use super::{CaptureJob, FrameContext};
use crate::error::Result;
use crate::gpu::GpuContext;
use crate::scene::SceneData;

/// The target format of [`CardProbe::Record`] passes.
pub const CARD_RECORD_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;
/// The target format of [`CardProbe::Count`] passes (blendable everywhere).
pub const CARD_COUNT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// The records of the nearest card fragment, one a [`CardProbe::Record`] pass (the frame
/// uniform's `light_count.z` names which; `billboard.wgsl`'s `fs_billboard_probe`).
pub mod card_record {
    /// The group's tag (its technique's first tag, [`super::CardSlots::first_tag`], plus
    /// its place among that technique's groups), the instance (in the order the GPU holds
    /// them), the quad, the atlas view.
    pub const IDS: usize = 0;
    /// The card's uv (xy), the window depth (z), 1 where a card covers the pixel (w).
    pub const UV: usize = 1;
    /// The texture's filtered sample, before the group's tint.
    pub const TEXEL: usize = 2;
    /// The instance's centre (xyz).
    pub const CENTRE: usize = 3;
    /// The fragment's world position (xyz).
    pub const WORLD: usize = 4;
    /// How many there are.
    pub const COUNT: usize = 5;
}

/// What a pixel-probe card pass writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CardProbe {
    /// One record of the nearest fragment that covers the pixel ([`CARD_RECORD_FORMAT`];
    /// the record the frame uniform's `light_count.z` names), depth-tested with
    /// `LessEqual` and written, so each record pass finds the same fragment again.
    Record,
    /// 1 for each fragment in front of the depth ([`CARD_COUNT_FORMAT`], added up; depth
    /// not written).
    Count,
}

/// The pass a technique's cards are drawn into (and its pipelines prepared for).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CardPass {
    /// A colour pass's opaque stage (`blended: false`: the alpha-tested cards, writing
    /// depth) or its blended stage (the blended cards), in the main view or a capture.
    Stage {
        /// The pass's target kind and debug view ([`super::DebugView::None`] in captures).
        target: StageTarget,
        /// Which stage.
        blended: bool,
    },
    /// A shadow map's depth pass: every card that casts, its cut-out shape.
    Casters,
    /// One of the pixel probe's card passes, depth-tested against the surfaces' depth.
    Probe(CardProbe),
}

/// Where a technique's probe tags and object-buffer entries start (those of the techniques
/// before it in registry order, and the scene's objects, come first).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CardSlots {
    /// Its first group's tag in the probe's records ([`card_record::IDS`]).
    pub first_tag: u32,
    /// The first object-buffer entry it may write ([`CardMeshes`]).
    pub first_entry: u32,
}

/// How many probe tags and object-buffer entries a part uses from its [`CardSlots`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CardCounts {
    /// Tags: one per group.
    pub tags: u32,
    /// Object-buffer entries reserved for [`CardMeshes`].
    pub entries: u32,
}

/// A scene object drawn as its real mesh at object-buffer entries a technique wrote this
/// frame (within those it reserved).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CardMeshes {
    /// The object (its mesh, its material, whether it casts shadows).
    pub object: usize,
    /// The entries, one instance each.
    pub entries: Range<u32>,
}

/// A technique that draws cards among the surfaces (see the module's documentation).
pub trait CardTechnique: 'static {
    /// One scene's cards on the GPU.
    type Part: 'static;

    /// Its registry switch's id (`tests/registry.rs` holds each to a registry line).
    fn id(&self) -> &'static str;

    /// The scene's part, or `None` when the scene has none of its cards. Its groups' tags
    /// and its reserved entries start at `slots`.
    fn upload(&self, inputs: &SceneInputs, slots: CardSlots) -> Result<Option<Self::Part>>;

    /// How many tags and entries `part` uses.
    fn counts(&self, part: &Self::Part) -> CardCounts;

    /// Once a frame, before any capture is scheduled: arranges the cards for the main
    /// view's eye (which instances are cards and which real meshes, written into
    /// `objects` at the entries it reserved; blended cards sorted back to front) and
    /// decides which of its captures are due.
    fn arrange(
        &self,
        gpu: &GpuContext,
        part: &mut Self::Part,
        frame: (&FrameContext, &SceneData),
        objects: &wgpu::Buffer,
    );

    /// The scene objects it draws as real meshes this frame.
    fn meshes(&self, _part: &Self::Part) -> Vec<CardMeshes> {
        Vec::new()
    }

    /// The captures due this frame (recorded before the object captures', so a mirror or
    /// a probe shows them as made this frame).
    fn jobs<'a>(&self, _part: &'a Self::Part) -> Vec<CaptureJob<'a>> {
        Vec::new()
    }

    /// A count that grows whenever its captured images change (reflected views watch it).
    fn generation(&self, _part: &Self::Part) -> u64 {
        0
    }

    /// Builds (once) the pipelines `part` needs for passes of the kind `pass`, before one
    /// is recorded.
    fn prepare(&mut self, device: &wgpu::Device, part: &Self::Part, pass: &CardPass);

    /// Draws `part`'s cards of `pass` (prepared for it) from the view `frame_group`.
    fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        part: &Self::Part,
        frame_group: &wgpu::BindGroup,
        how: &CardPass,
    );
}

/// [`CardTechnique`] with its part type-erased, so the core can keep a list of them. A part
/// of another type does nothing (it cannot occur: the core hands each technique the part it
/// made).
pub trait ErasedCards {
    /// [`CardTechnique::id`].
    fn id(&self) -> &'static str;
    /// [`CardTechnique::upload`].
    fn upload(&self, inputs: &SceneInputs, slots: CardSlots) -> Result<Option<Box<dyn Any>>>;
    /// [`CardTechnique::counts`].
    fn counts(&self, part: &dyn Any) -> CardCounts;
    /// [`CardTechnique::arrange`].
    fn arrange(
        &self,
        gpu: &GpuContext,
        part: &mut dyn Any,
        frame: (&FrameContext, &SceneData),
        objects: &wgpu::Buffer,
    );
    /// [`CardTechnique::meshes`].
    fn meshes(&self, part: &dyn Any) -> Vec<CardMeshes>;
    /// [`CardTechnique::jobs`].
    fn jobs<'a>(&self, part: &'a dyn Any) -> Vec<CaptureJob<'a>>;
    /// [`CardTechnique::generation`].
    fn generation(&self, part: &dyn Any) -> u64;
    /// [`CardTechnique::prepare`].
    fn prepare(&mut self, device: &wgpu::Device, part: &dyn Any, pass: &CardPass);
    /// [`CardTechnique::draw`].
    fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        part: &dyn Any,
        frame_group: &wgpu::BindGroup,
        how: &CardPass,
    );
}

impl<T: CardTechnique> ErasedCards for T {
    fn id(&self) -> &'static str {
        CardTechnique::id(self)
    }

    fn upload(&self, inputs: &SceneInputs, slots: CardSlots) -> Result<Option<Box<dyn Any>>> {
        Ok(CardTechnique::upload(self, inputs, slots)?.map(|p| Box::new(p) as Box<dyn Any>))
    }

    fn counts(&self, part: &dyn Any) -> CardCounts {
        part.downcast_ref::<T::Part>()
            .map(|p| CardTechnique::counts(self, p))
            .unwrap_or_default()
    }

    fn arrange(
        &self,
        gpu: &GpuContext,
        part: &mut dyn Any,
        frame: (&FrameContext, &SceneData),
        objects: &wgpu::Buffer,
    ) {
        if let Some(p) = part.downcast_mut::<T::Part>() {
            CardTechnique::arrange(self, gpu, p, frame, objects);
        }
    }

    fn meshes(&self, part: &dyn Any) -> Vec<CardMeshes> {
        part.downcast_ref::<T::Part>()
            .map(|p| CardTechnique::meshes(self, p))
            .unwrap_or_default()
    }

    fn jobs<'a>(&self, part: &'a dyn Any) -> Vec<CaptureJob<'a>> {
        part.downcast_ref::<T::Part>()
            .map(|p| CardTechnique::jobs(self, p))
            .unwrap_or_default()
    }

    fn generation(&self, part: &dyn Any) -> u64 {
        part.downcast_ref::<T::Part>()
            .map_or(0, |p| CardTechnique::generation(self, p))
    }

    fn prepare(&mut self, device: &wgpu::Device, part: &dyn Any, pass: &CardPass) {
        if let Some(p) = part.downcast_ref::<T::Part>() {
            CardTechnique::prepare(self, device, p, pass);
        }
    }

    fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        part: &dyn Any,
        frame_group: &wgpu::BindGroup,
        how: &CardPass,
    ) {
        if let Some(p) = part.downcast_ref::<T::Part>() {
            CardTechnique::draw(self, pass, p, frame_group, how);
        }
    }
}
