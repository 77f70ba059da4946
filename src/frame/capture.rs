//! Captures of the scene made on behalf of objects, as registered object captures: a
//! dynamic cube map's six faces around its object, a planar mirror's reflected view. A
//! technique that draws the scene from other viewpoints for an object and shows the image
//! on that object's surface implements [`ObjectCapture`] in its folder and adds one line to
//! `techniques::registry::object_captures`; the render core makes each capture's per-scene
//! part with the scene, draws the objects it names with the surfaces it describes
//! ([`CaptureSurface`]: the scene material, changed as the technique says, with its image
//! bound in place of the environment's), asks it once a frame what is due, and records the
//! [`super::CaptureJob`]s it returns before the main view, without naming it.
//!
//! As elsewhere in `frame`, the capture itself is made once per renderer and its
//! [`ObjectCapture::Part`] holds one scene's targets, views and bookkeeping (`None` for a
//! scene without the technique). Captures are scheduled and recorded in registry order, so
//! a later one sees the images an earlier one drew this frame (a mirror shows a probe's
//! object as refreshed); the fingerprint a reflected view is reused by counts each
//! capture's [`ObjectCapture::generation`].
//!
//! Limits: one surface per object and capture; what a capture draws is the core's own
//! stages ([`super::CaptureJob::stages`]); captures of a group of instances (impostors) are
//! not object captures but a card technique's (`super::cards`).

use std::any::Any;

use glam::Vec4;

use super::material::Sampled;
use super::{CaptureJob, FrameContext};
use crate::error::Result;
use crate::gpu::GpuContext;
use crate::scene::{MaterialData, SceneData};

/// What a capture's per-scene part is made from.
pub struct CaptureScene<'a> {
    /// The GPU.
    pub gpu: &'a GpuContext,
    /// The scene.
    pub data: &'a SceneData,
    /// Group 0 of every scene pipeline (a capture's views have this layout).
    pub frame_layout: &'a wgpu::BindGroupLayout,
}

/// How a capture's object is drawn in the main view (captures draw it with its scene
/// material).
pub struct CaptureSurface<'a> {
    /// The object.
    pub object: usize,
    /// The material it is drawn with: its scene material as the technique changes it.
    pub material: MaterialData,
    /// Bound in place of the scene's environment cube (material bindings 3, 4).
    pub env_cube: Option<Sampled<'a>>,
    /// Bound in place of the material's environment image (bindings 5, 6).
    pub env_image: Option<Sampled<'a>>,
    /// `env_cube` is a prefiltered cube the surface reads its specular light from (the
    /// pipeline's `PROBE_LIGHT` bit).
    pub prefiltered: bool,
}

/// A technique that captures the scene for objects (see the module's documentation).
pub trait ObjectCapture: 'static {
    /// One scene's captures of this kind.
    type Part: 'static;

    /// Its registry switch's id (`tests/registry.rs` holds each to a registry line).
    fn id(&self) -> &'static str;

    /// The scene's part, or `None` when no object of the scene asks for the technique.
    fn upload(&self, scene: &CaptureScene) -> Result<Option<Self::Part>>;

    /// How its objects are drawn in the main view; called when the part is made and again
    /// whenever [`ObjectCapture::schedule`] says they changed.
    fn surfaces<'a>(&self, part: &'a Self::Part, data: &SceneData) -> Vec<CaptureSurface<'a>>;

    /// Once a frame, in registry order: decides what is due and uploads its views.
    /// `reflected` is the fingerprint of everything but the camera that a reflected view
    /// shows (the captures before it this frame included). Returns whether its surfaces
    /// changed (a target remade at the frame's size), so that the core makes them again.
    fn schedule(
        &self,
        gpu: &GpuContext,
        part: &mut Self::Part,
        ctx: &FrameContext,
        reflected: &[u32],
    ) -> bool;

    /// The passes due this frame, cleared to `background`.
    fn jobs<'a>(&self, part: &'a Self::Part, background: Vec4) -> Vec<CaptureJob<'a>>;

    /// Records what follows its passes in the same frame (a probe's prefiltered light).
    fn record_after_jobs(
        &self,
        _gpu: &GpuContext,
        _mips: &crate::gpu::MipGenerator,
        _encoder: &mut wgpu::CommandEncoder,
        _part: &Self::Part,
    ) {
    }

    /// A count that grows whenever its images change, which other reflected views watch;
    /// 0 for a capture whose images only follow the rest of the fingerprint (a mirror:
    /// counting it would make two mirrors redraw each other every frame).
    fn generation(&self, _part: &Self::Part) -> u64 {
        0
    }

    /// One line per capture: what it drew and reused so far (`mappa render` prints them).
    fn report(&self, part: &Self::Part, data: &SceneData) -> Vec<String>;
}

/// [`ObjectCapture`] with its part type-erased, so the core can keep a list of them. A part
/// of another type does nothing (it cannot occur: the core hands each capture the part it
/// made).
pub trait ErasedCapture {
    /// [`ObjectCapture::id`].
    fn id(&self) -> &'static str;
    /// [`ObjectCapture::upload`].
    fn upload(&self, scene: &CaptureScene) -> Result<Option<Box<dyn Any>>>;
    /// [`ObjectCapture::surfaces`].
    fn surfaces<'a>(&self, part: &'a dyn Any, data: &SceneData) -> Vec<CaptureSurface<'a>>;
    /// [`ObjectCapture::schedule`].
    fn schedule(
        &self,
        gpu: &GpuContext,
        part: &mut dyn Any,
        ctx: &FrameContext,
        reflected: &[u32],
    ) -> bool;
    /// [`ObjectCapture::jobs`].
    fn jobs<'a>(&self, part: &'a dyn Any, background: Vec4) -> Vec<CaptureJob<'a>>;
    /// [`ObjectCapture::record_after_jobs`].
    fn record_after_jobs(
        &self,
        gpu: &GpuContext,
        mips: &crate::gpu::MipGenerator,
        encoder: &mut wgpu::CommandEncoder,
        part: &dyn Any,
    );
    /// [`ObjectCapture::generation`].
    fn generation(&self, part: &dyn Any) -> u64;
    /// [`ObjectCapture::report`].
    fn report(&self, part: &dyn Any, data: &SceneData) -> Vec<String>;
}

impl<T: ObjectCapture> ErasedCapture for T {
    fn id(&self) -> &'static str {
        ObjectCapture::id(self)
    }

    fn upload(&self, scene: &CaptureScene) -> Result<Option<Box<dyn Any>>> {
        Ok(ObjectCapture::upload(self, scene)?.map(|p| Box::new(p) as Box<dyn Any>))
    }

    fn surfaces<'a>(&self, part: &'a dyn Any, data: &SceneData) -> Vec<CaptureSurface<'a>> {
        part.downcast_ref::<T::Part>()
            .map(|p| ObjectCapture::surfaces(self, p, data))
            .unwrap_or_default()
    }

    fn schedule(
        &self,
        gpu: &GpuContext,
        part: &mut dyn Any,
        ctx: &FrameContext,
        reflected: &[u32],
    ) -> bool {
        part.downcast_mut::<T::Part>()
            .is_some_and(|p| ObjectCapture::schedule(self, gpu, p, ctx, reflected))
    }

    fn jobs<'a>(&self, part: &'a dyn Any, background: Vec4) -> Vec<CaptureJob<'a>> {
        part.downcast_ref::<T::Part>()
            .map(|p| ObjectCapture::jobs(self, p, background))
            .unwrap_or_default()
    }

    fn record_after_jobs(
        &self,
        gpu: &GpuContext,
        mips: &crate::gpu::MipGenerator,
        encoder: &mut wgpu::CommandEncoder,
        part: &dyn Any,
    ) {
        if let Some(p) = part.downcast_ref::<T::Part>() {
            ObjectCapture::record_after_jobs(self, gpu, mips, encoder, p);
        }
    }

    fn generation(&self, part: &dyn Any) -> u64 {
        part.downcast_ref::<T::Part>()
            .map_or(0, |p| ObjectCapture::generation(self, p))
    }

    fn report(&self, part: &dyn Any, data: &SceneData) -> Vec<String> {
        part.downcast_ref::<T::Part>()
            .map(|p| ObjectCapture::report(self, p, data))
            .unwrap_or_default()
    }
}
