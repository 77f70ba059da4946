//! The frame's output as a registered technique: a [`FrameOutput`] that takes a frame has
//! the main passes draw into attachments of its own and then writes the caller's target
//! from them (tone mapping: the scene drawn in half floats, mapped into the 8-bit target).
//! `techniques::registry::frame_output` names the one there is; the render core asks it
//! whether it takes each frame and never names it.
//!
//! Limits: one output a frame, after every stage of the main view; captures (mirror views,
//! probe faces, impostors) draw into their own targets and are not passed through it.

use super::DebugView;
use crate::gpu::GpuContext;
use crate::scene::SceneData;

/// The views a frame's passes draw into instead of the target's colour: a multisampled one
/// under MSAA and the one-sample view it resolves to, which the output reads.
#[derive(Clone)]
pub struct OutputAttachments {
    /// Drawn into.
    pub color: wgpu::TextureView,
    /// Resolved into under MSAA (then [`OutputAttachments::color`] is multisampled).
    pub resolve: Option<wgpu::TextureView>,
    /// Their format (the main passes' pipelines are built for it).
    pub format: wgpu::TextureFormat,
}

impl OutputAttachments {
    /// The one-sample view holding the frame once its passes end.
    pub fn resolved(&self) -> &wgpu::TextureView {
        self.resolve.as_ref().unwrap_or(&self.color)
    }
}

/// A technique through which the main view reaches its target (see the module's
/// documentation).
pub trait FrameOutput {
    /// Its registry switch's id (`tests/registry.rs` holds it to a registry line).
    fn id(&self) -> &'static str;

    /// Whether it takes a frame of `data` while the main view shows `debug_view`; when it
    /// does not, the passes draw into the target directly.
    fn takes(&self, data: &SceneData, debug_view: DebugView) -> bool;

    /// The attachments of a frame of `(width, height, samples)` that it takes.
    fn attachments(&mut self, gpu: &GpuContext, size: (u32, u32, u32)) -> OutputAttachments;

    /// Records the writing of `dest` (a view, its format and samples, which it covers)
    /// from `drawn`, the attachments this frame's passes drew into, as `data` says.
    fn record(
        &mut self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        data: &SceneData,
        drawn: &OutputAttachments,
        dest: (&wgpu::TextureView, wgpu::TextureFormat, u32),
    );
}
