//! Group 3 of the surface pipelines as registered lighting inputs: what lights a surface
//! beyond the frame uniform (the shadow maps, the environment's light). A technique that
//! gives lit surfaces something to read implements [`LightingInput`] in its own folder and
//! adds one line to `techniques::registry::lighting_inputs`; the render core builds group 3's
//! layout from every input's entries, uploads each input's per-scene part with the scene,
//! binds their entries together as one group, and records the depth-only views of the
//! casters an input asks for ([`DepthJob`]) before the frame's captures, without naming
//! any of them.
//!
//! As with the stage participants (`super::stage`), an input is the renderer-wide object
//! (what every scene shares: a table computed once) and its [`LightingInput::Part`] is one
//! scene's (its maps, its uniforms). Unlike a participant's, every scene has a part: group 3
//! binds every input's entries, so a scene without the technique gets stand-ins (a 1×1 map,
//! a black cube) that the surface pipelines do not read, because the lighting code
//! ([`LightingInput::lighting_code`]) and the material features leave the lookups out.
//!
//! Limits: an input adds bindings to group 3 and depth views of the casters (drawn with the
//! surface shader's caster pipelines, then the card techniques' casters, `super::cards`); the
//! functions that read its bindings are the surface shader's imports (see ARCHITECTURE.md,
//! "The technique interface"), and a capture of colour is a [`super::CaptureJob`].

use std::any::Any;

use super::FrameContext;
use crate::error::Result;
use crate::gpu::GpuContext;
use crate::gpu::GpuCubeTexture;
use crate::scene::SceneData;

/// What an input's per-scene part is made from.
pub struct LightingScene<'a> {
    /// The GPU.
    pub gpu: &'a GpuContext,
    /// The scene.
    pub data: &'a SceneData,
    /// The scene's environment cube on the GPU, when it has one.
    pub environment: Option<&'a GpuCubeTexture>,
    /// Group 0 of every scene pipeline (a [`DepthJob`]'s frame group has this layout).
    pub frame_layout: &'a wgpu::BindGroupLayout,
}

/// A depth-only view of the scene's casters that an input asks the core to draw this frame:
/// cleared to the far plane, the casters drawn from `frame_group`'s view into the square
/// `size`² at the corner of `depth`.
pub struct DepthJob<'a> {
    /// Pass label.
    pub label: String,
    /// The layer drawn into.
    pub depth: &'a wgpu::TextureView,
    /// The view of the scene (group 0).
    pub frame_group: &'a wgpu::BindGroup,
    /// The side of the square drawn into (the viewport starts at the layer's corner).
    pub size: u32,
    /// The slope bias `slope` of the map, which stores the rasterised depth plus
    /// `slope · max(|∂z/∂x|, |∂z/∂y|)`: casters that cut nothing are drawn with no fragment
    /// stage and the rasteriser adds it (`wgpu::DepthBiasState`); the others' fragment stage
    /// adds the same from `frame_group`'s uniform.
    pub slope_bias: f32,
}

/// The lighting code of the surface pipelines (`SHADOW_LIGHTS` in the surface shader): four
/// bits a light, light `i` at bit `4i`. Light `i`'s map kind is [`code_kind`], its filter
/// [`code_filter`]; an input sets its lights' bits in [`LightingInput::lighting_code`],
/// and pipelines are specialised by the whole code, so a light that looks nothing up costs
/// nothing.
pub fn light_code(light: usize, kind: u32, filter: u32) -> u32 {
    ((kind & 3) | (filter & 3) << 2) << (4 * light)
}

/// Light `i`'s map kind in a lighting code: 0 none, 1 directional, 2 spot, 3 point (WGSL
/// twin: `shadow_kind`).
pub fn code_kind(code: u32, i: usize) -> u32 {
    (code >> (4 * i)) & 3
}

/// Light `i`'s filter in a lighting code: 0 hard, 1 PCF, 2 PCSS (WGSL twin:
/// `shadow_filter`).
pub fn code_filter(code: u32, i: usize) -> u32 {
    (code >> (4 * i + 2)) & 3
}

/// A technique that adds to what lit surfaces read (see the module's documentation).
pub trait LightingInput: 'static {
    /// What one scene needs of it on the GPU.
    type Part: 'static;

    /// Its registry switch's id (`tests/registry.rs` holds each to a registry line).
    fn id(&self) -> &'static str;

    /// Its entries in group 3's layout; bindings are unique among the inputs (the core's
    /// layout fails validation otherwise).
    fn layout_entries(&self) -> Vec<wgpu::BindGroupLayoutEntry>;

    /// The scene's part (stand-ins when the scene does not use the technique).
    fn upload(&self, scene: &LightingScene) -> Result<Self::Part>;

    /// Its entries in the scene's group 3, one per [`LightingInput::layout_entries`].
    fn entries<'a>(&'a self, part: &'a Self::Part) -> Vec<wgpu::BindGroupEntry<'a>>;

    /// Its bits of the surface pipelines' lighting code ([`light_code`]).
    fn lighting_code(&self, _part: &Self::Part) -> u32 {
        0
    }

    /// Once a frame, before the captures: fits the part to the frame (`ctx`'s camera,
    /// lights and transforms), writes its uniforms, and keeps the depth views due this
    /// frame for [`LightingInput::depth_jobs`].
    fn schedule(
        &self,
        _gpu: &GpuContext,
        _part: &mut Self::Part,
        _ctx: &FrameContext,
        _data: &SceneData,
    ) {
    }

    /// The depth views of the casters the last [`LightingInput::schedule`] found due.
    fn depth_jobs<'a>(&self, _part: &'a Self::Part) -> Vec<DepthJob<'a>> {
        Vec::new()
    }
}

/// [`LightingInput`] with its part type-erased, so the core can keep a list of them. A part
/// of another type gives nothing (it cannot occur: the core hands each input the part it
/// made).
pub trait ErasedLighting {
    /// [`LightingInput::id`].
    fn id(&self) -> &'static str;
    /// [`LightingInput::layout_entries`].
    fn layout_entries(&self) -> Vec<wgpu::BindGroupLayoutEntry>;
    /// [`LightingInput::upload`].
    fn upload(&self, scene: &LightingScene) -> Result<Box<dyn Any>>;
    /// [`LightingInput::entries`].
    fn entries<'a>(&'a self, part: &'a dyn Any) -> Vec<wgpu::BindGroupEntry<'a>>;
    /// [`LightingInput::lighting_code`].
    fn lighting_code(&self, part: &dyn Any) -> u32;
    /// [`LightingInput::schedule`].
    fn schedule(&self, gpu: &GpuContext, part: &mut dyn Any, ctx: &FrameContext, data: &SceneData);
    /// [`LightingInput::depth_jobs`].
    fn depth_jobs<'a>(&self, part: &'a dyn Any) -> Vec<DepthJob<'a>>;
    /// The input itself, so code outside the core can reach one by its type
    /// (`Renderer::lighting_input`).
    fn as_any(&self) -> &dyn Any;
}

impl<T: LightingInput> ErasedLighting for T {
    fn id(&self) -> &'static str {
        LightingInput::id(self)
    }

    fn layout_entries(&self) -> Vec<wgpu::BindGroupLayoutEntry> {
        LightingInput::layout_entries(self)
    }

    fn upload(&self, scene: &LightingScene) -> Result<Box<dyn Any>> {
        Ok(Box::new(LightingInput::upload(self, scene)?))
    }

    fn entries<'a>(&'a self, part: &'a dyn Any) -> Vec<wgpu::BindGroupEntry<'a>> {
        part.downcast_ref::<T::Part>()
            .map(|p| LightingInput::entries(self, p))
            .unwrap_or_default()
    }

    fn lighting_code(&self, part: &dyn Any) -> u32 {
        part.downcast_ref::<T::Part>()
            .map_or(0, |p| LightingInput::lighting_code(self, p))
    }

    fn schedule(&self, gpu: &GpuContext, part: &mut dyn Any, ctx: &FrameContext, data: &SceneData) {
        if let Some(p) = part.downcast_mut::<T::Part>() {
            LightingInput::schedule(self, gpu, p, ctx, data);
        }
    }

    fn depth_jobs<'a>(&self, part: &'a dyn Any) -> Vec<DepthJob<'a>> {
        part.downcast_ref::<T::Part>()
            .map(|p| LightingInput::depth_jobs(self, p))
            .unwrap_or_default()
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_light_code_reads_back_each_lights_kind_and_filter() {
        let code = light_code(0, 1, 1) | light_code(2, 3, 2) | light_code(3, 2, 0);
        let read: Vec<(u32, u32)> = (0..4)
            .map(|i| (code_kind(code, i), code_filter(code, i)))
            .collect();
        assert_eq!(read, [(1, 1), (0, 0), (3, 2), (2, 0)]);
    }
}
