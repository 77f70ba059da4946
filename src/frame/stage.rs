//! Draw stages as registered participants: a technique that draws into one
//! [`FrameStage`] of the main pass (and, if it says so, of the captures that draw that stage)
//! implements [`StageParticipant`] in its own folder and adds one line to
//! `techniques::registry::stage_participants`; the render core holds the list, uploads each
//! one's per-scene part with the scene, and calls it at its stage without naming it.
//!
//! A participant is two things with different lifetimes: the participant itself (its
//! shader and pipelines, one per target kind, made once per renderer) and its
//! [`StageParticipant::Part`] (what one scene needs: bind groups, buffers), made by
//! [`StageParticipant::upload`] for a scene that uses the technique and `None` otherwise, so
//! a scene without it builds none of its pipelines. The core keeps parts type-erased
//! ([`ErasedStage`]); the one downcast is here, and a part always reaches the participant
//! that made it.
//!
//! Limits: a participant draws whole-frame work at one stage with its own pipelines; it
//! cannot change how the scene's surfaces are shaded (that is a surface function under a
//! feature bit, see ARCHITECTURE.md) or ask for views of the scene (a [`super::CaptureJob`]).

use std::any::Any;

use super::{DebugView, FrameContext, FrameStage};
use crate::error::Result;
use crate::gpu::GpuContext;
use crate::gpu::GpuCubeTexture;
use crate::scene::SceneData;

/// What a participant is made from, once per renderer.
pub struct StageSetup<'a> {
    /// The GPU.
    pub gpu: &'a GpuContext,
    /// Group 0 of every scene pipeline: the frame uniform ([`super::FrameUniform`]).
    pub frame_layout: &'a wgpu::BindGroupLayout,
    /// Group 3 of the surface pipelines: what lights a surface beyond the frame uniform
    /// (the shadow maps, the environment's light).
    pub lighting_layout: &'a wgpu::BindGroupLayout,
    /// The renderer's index buffer of quad lists (shared with the card techniques).
    pub quads: &'a crate::gpu::QuadIndices,
}

/// What a participant's per-scene part is made from.
pub struct SceneInputs<'a> {
    /// The GPU.
    pub gpu: &'a GpuContext,
    /// The scene.
    pub data: &'a SceneData,
    /// The scene's environment cube on the GPU, when it has one.
    pub environment: Option<&'a GpuCubeTexture>,
    /// The scene's textures on the GPU (`SceneData::textures`, in its order).
    pub textures: &'a [crate::gpu::GpuTexture],
    /// The scene's group 3 ([`StageSetup::lighting_layout`]).
    pub lighting_group: &'a wgpu::BindGroup,
}

impl SceneInputs<'_> {
    /// The scene's texture `index` on the GPU and as loaded, or an error naming `user` (`a
    /// sprite`). `Renderer::prepare` has checked every index before any part is made, so
    /// this only keeps a participant's own indexing from panicking.
    pub fn texture(
        &self,
        index: usize,
        user: &str,
    ) -> Result<(&crate::gpu::GpuTexture, &crate::scene::TextureData)> {
        self.textures
            .get(index)
            .zip(self.data.textures.get(index))
            .ok_or_else(|| {
                crate::error::Error::InvalidArgument(format!(
                    "{user} refers to texture {index}, but the scene has {}",
                    self.textures.len()
                ))
            })
    }
}

/// The pass a participant draws into, and the view it draws for.
#[derive(Clone, Copy)]
pub struct StagePass<'a> {
    /// The view's frame bind group (group 0).
    pub frame_group: &'a wgpu::BindGroup,
    /// The colour attachment's format.
    pub format: wgpu::TextureFormat,
    /// Its samples per pixel.
    pub sample_count: u32,
    /// Whether this is the frame's own view (a capture's otherwise).
    pub main_view: bool,
    /// What the view shows ([`DebugView::None`] in captures).
    pub debug_view: DebugView,
    /// The depth the stages before this pass wrote, which the pass holds read-only: the
    /// main view's, for a participant that [`StageParticipant::samples_depth`].
    pub depth: Option<&'a wgpu::TextureView>,
}

/// The passes a participant's pipelines are prepared for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StageTarget {
    /// The colour attachment's format.
    pub format: wgpu::TextureFormat,
    /// Its samples per pixel.
    pub sample_count: u32,
    /// Whether they are the main view's (captures' otherwise).
    pub main_view: bool,
    /// What they show ([`DebugView::None`] in captures).
    pub debug_view: DebugView,
}

/// A value a participant keeps in a GPU buffer (its first 4 bytes, an `f32`) that tests and
/// the pixel probe read back: the probe copies it in the same submission as its records.
pub struct StageReading<'a> {
    /// Its name, unique among the participants (`"lens flare visibility"`).
    pub name: &'static str,
    /// The buffer whose first 4 bytes hold it (usage `COPY_SRC`).
    pub buffer: &'a wgpu::Buffer,
}

/// Where a participant draws, and what it is called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StagePlace {
    /// Its registry switch's id (`tests/registry.rs` holds each to a registry line).
    pub id: &'static str,
    /// The stage it draws in.
    pub stage: FrameStage,
    /// Whether captures that draw its stage (mirror views, probe faces) draw it too;
    /// otherwise it draws in the main view only.
    pub in_captures: bool,
}

/// A technique that draws at one stage of the frame (see the module's documentation).
pub trait StageParticipant: 'static {
    /// What one scene needs of it on the GPU.
    type Part: 'static;

    /// Where it draws.
    const PLACE: StagePlace;

    /// Removes from `data` what an adapter of `backend` cannot run, with one sentence why
    /// (`Renderer::fit_to_adapter` gathers them); `None` when it runs everywhere.
    fn fit_to_adapter(&self, _data: &mut SceneData, _backend: wgpu::Backend) -> Option<String> {
        None
    }

    /// The scene's part, or `None` when the scene does not use the technique.
    fn upload(&self, inputs: &SceneInputs) -> Result<Option<Self::Part>>;

    /// Builds (once) its pipelines for `part` on a target kind, before a pass of that kind
    /// is recorded: for the main view when it draws this frame, for captures when it draws
    /// in captures.
    fn prepare(&mut self, device: &wgpu::Device, part: &Self::Part, target: &StageTarget);

    /// Once a frame, before anything else of it: brings what the part simulates to time
    /// `t` (in submissions of its own); an error refuses the frame.
    fn advance(&self, _gpu: &GpuContext, _part: &mut Self::Part, _t: f32) -> Result<()> {
        Ok(())
    }

    /// Once a frame, after [`StageParticipant::advance`]: uploads what the frame changes and
    /// says whether the main view draws it this frame (`ctx.debug_view` says what the
    /// main view shows).
    fn update(&self, _gpu: &GpuContext, _part: &Self::Part, _ctx: &FrameContext) -> bool {
        true
    }

    /// Records compute work for the main view (whose frame bind group is `frame_group`)
    /// after the captures and before the main passes, in a frame the main view draws it.
    fn record_before_passes(
        &self,
        _gpu: &GpuContext,
        _encoder: &mut wgpu::CommandEncoder,
        _part: &Self::Part,
        (_frame_group, _ctx): (&wgpu::BindGroup, &FrameContext),
    ) {
    }

    /// Whether, drawing `part` in the main view, it samples the depth the stages before it
    /// wrote: the core then begins a pass at its stage that holds the depth read-only and
    /// hands it in [`StagePass::depth`]. Only for a participant at Blended or after,
    /// where nothing writes depth.
    fn samples_depth(&self, _part: &Self::Part) -> bool {
        false
    }

    /// Whether it reads the depth the stages before it wrote: the core then ends the main
    /// pass before its stage and calls [`StageParticipant::record_depth_read`] between.
    fn reads_depth(&self) -> bool {
        false
    }

    /// Records its reads of the main view's depth (`samples` per pixel), between passes.
    fn record_depth_read(
        &self,
        _gpu: &GpuContext,
        _encoder: &mut wgpu::CommandEncoder,
        _part: &Self::Part,
        (_depth, _samples): (&wgpu::TextureView, u32),
    ) {
    }

    /// Draws into `pass` (prepared for its target kind).
    fn draw(
        &self,
        gpu: &GpuContext,
        pass: &mut wgpu::RenderPass<'_>,
        part: &Self::Part,
        view: &StagePass,
    );

    /// The values it keeps on the GPU for reading back.
    fn readings<'a>(&self, _part: &'a Self::Part) -> Vec<StageReading<'a>> {
        Vec::new()
    }
}

/// A scene's part of a participant, as the core stores it.
pub type ErasedPart = Box<dyn Any>;

/// [`StageParticipant`] with its part type-erased, so the core can keep a list of them.
/// Every [`StageParticipant`] is one; a part of another type is ignored (it cannot occur:
/// the core hands each participant the parts it made).
pub trait ErasedStage {
    /// [`StageParticipant::PLACE`].
    fn place(&self) -> StagePlace;
    /// [`StageParticipant::fit_to_adapter`].
    fn fit_to_adapter(&self, data: &mut SceneData, backend: wgpu::Backend) -> Option<String>;
    /// [`StageParticipant::upload`].
    fn upload(&self, inputs: &SceneInputs) -> Result<Option<ErasedPart>>;
    /// [`StageParticipant::prepare`].
    fn prepare(&mut self, device: &wgpu::Device, part: &dyn Any, target: &StageTarget);
    /// [`StageParticipant::advance`].
    fn advance(&self, gpu: &GpuContext, part: &mut dyn Any, t: f32) -> Result<()>;
    /// [`StageParticipant::update`].
    fn update(&self, gpu: &GpuContext, part: &dyn Any, ctx: &FrameContext) -> bool;
    /// [`StageParticipant::record_before_passes`].
    fn record_before_passes(
        &self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        part: &dyn Any,
        view: (&wgpu::BindGroup, &FrameContext),
    );
    /// [`StageParticipant::samples_depth`].
    fn samples_depth(&self, part: &dyn Any) -> bool;
    /// [`StageParticipant::reads_depth`].
    fn reads_depth(&self) -> bool;
    /// [`StageParticipant::record_depth_read`].
    fn record_depth_read(
        &self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        part: &dyn Any,
        depth: (&wgpu::TextureView, u32),
    );
    /// [`StageParticipant::draw`].
    fn draw(
        &self,
        gpu: &GpuContext,
        pass: &mut wgpu::RenderPass<'_>,
        part: &dyn Any,
        view: &StagePass,
    );
    /// [`StageParticipant::readings`].
    fn readings<'a>(&self, part: &'a dyn Any) -> Vec<StageReading<'a>>;
    /// The participant itself, so code outside the core can reach one by its type
    /// (`Renderer::stage_participant`).
    fn as_any(&self) -> &dyn Any;
    /// [`ErasedStage::as_any`], mutable.
    fn as_any_mut(&mut self) -> &mut dyn Any;
}

impl<T: StageParticipant> ErasedStage for T {
    fn place(&self) -> StagePlace {
        T::PLACE
    }

    fn fit_to_adapter(&self, data: &mut SceneData, backend: wgpu::Backend) -> Option<String> {
        StageParticipant::fit_to_adapter(self, data, backend)
    }

    fn upload(&self, inputs: &SceneInputs) -> Result<Option<ErasedPart>> {
        Ok(StageParticipant::upload(self, inputs)?.map(|p| Box::new(p) as ErasedPart))
    }

    fn prepare(&mut self, device: &wgpu::Device, part: &dyn Any, target: &StageTarget) {
        if let Some(p) = part.downcast_ref::<T::Part>() {
            StageParticipant::prepare(self, device, p, target);
        }
    }

    fn advance(&self, gpu: &GpuContext, part: &mut dyn Any, t: f32) -> Result<()> {
        match part.downcast_mut::<T::Part>() {
            Some(p) => StageParticipant::advance(self, gpu, p, t),
            None => Ok(()),
        }
    }

    fn update(&self, gpu: &GpuContext, part: &dyn Any, ctx: &FrameContext) -> bool {
        part.downcast_ref::<T::Part>()
            .is_some_and(|p| StageParticipant::update(self, gpu, p, ctx))
    }

    fn record_before_passes(
        &self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        part: &dyn Any,
        view: (&wgpu::BindGroup, &FrameContext),
    ) {
        if let Some(p) = part.downcast_ref::<T::Part>() {
            StageParticipant::record_before_passes(self, gpu, encoder, p, view);
        }
    }

    fn samples_depth(&self, part: &dyn Any) -> bool {
        part.downcast_ref::<T::Part>()
            .is_some_and(|p| StageParticipant::samples_depth(self, p))
    }

    fn reads_depth(&self) -> bool {
        StageParticipant::reads_depth(self)
    }

    fn record_depth_read(
        &self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        part: &dyn Any,
        depth: (&wgpu::TextureView, u32),
    ) {
        if let Some(p) = part.downcast_ref::<T::Part>() {
            StageParticipant::record_depth_read(self, gpu, encoder, p, depth);
        }
    }

    fn draw(
        &self,
        gpu: &GpuContext,
        pass: &mut wgpu::RenderPass<'_>,
        part: &dyn Any,
        view: &StagePass,
    ) {
        if let Some(p) = part.downcast_ref::<T::Part>() {
            StageParticipant::draw(self, gpu, pass, p, view);
        }
    }

    fn readings<'a>(&self, part: &'a dyn Any) -> Vec<StageReading<'a>> {
        part.downcast_ref::<T::Part>()
            .map(|p| StageParticipant::readings(self, p))
            .unwrap_or_default()
    }

    fn as_any(&self) -> &dyn Any {
        self
    }

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}
