//! Material bindings a surface technique derives from the scene's textures, as registered
//! material inputs: the splat layers of a splatted material as one texture array, the slope
//! map of a height field that bump mapping and displacement read. A technique whose surface
//! function needs a texture made from the scene's (not one of the scene's own) implements
//! [`MaterialInput`] in its folder and adds one line to `techniques::registry::material_inputs`;
//! the render core adds its layout entries to group 2 (the material bind group), makes its
//! per-scene part once the scene's textures are on the GPU, and binds, in every material's
//! group, the entries the input gives for that material, without naming it.
//!
//! The input itself holds what every scene shares (the pass that derives the maps, the
//! stand-ins a material without the technique binds); its [`MaterialInput::Part`] holds
//! one scene's derived textures. Every scene has a part, and every material binds the
//! input's entries: a material that does not use the technique gets its stand-ins, which
//! its pipeline's feature bits leave unread.
//!
//! Limits: an input's bindings are textures and samplers derived once, when the scene is
//! prepared; the functions that read them are the surface shader's imports (the material's
//! uniform and feature bits are the core's, see ARCHITECTURE.md, "The technique interface").

use std::any::Any;

use crate::error::Result;
use crate::gpu::{GpuContext, GpuTexture};
use crate::scene::SceneData;

/// What an input's per-scene part is made from.
pub struct MaterialScene<'a> {
    /// The GPU.
    pub gpu: &'a GpuContext,
    /// The scene.
    pub data: &'a SceneData,
    /// The scene's textures on the GPU (`SceneData::textures`, in its order).
    pub textures: &'a [GpuTexture],
}

/// A technique that derives material bindings (see the module's documentation).
pub trait MaterialInput: 'static {
    /// The textures it derived for one scene.
    type Part: 'static;

    /// Its registry switch's id (`tests/registry.rs` holds each to a registry line).
    fn id(&self) -> &'static str;

    /// Its entries in group 2's layout; bindings are unique in the group (the core's layout
    /// fails validation otherwise).
    fn layout_entries(&self) -> Vec<wgpu::BindGroupLayoutEntry>;

    /// The scene's part: what its materials need derived (nothing when none uses it).
    fn upload(&self, scene: &MaterialScene) -> Result<Self::Part>;

    /// Its entries in the group of the scene's material `material` (its index in
    /// `SceneData::materials`; the probes' and mirrors' materials are made from their
    /// object's): the derived textures, or the stand-ins.
    fn entries<'a>(
        &'a self,
        part: &'a Self::Part,
        data: &SceneData,
        material: usize,
    ) -> Vec<wgpu::BindGroupEntry<'a>>;
}

/// [`MaterialInput`] with its part type-erased, so the core can keep a list of them. A part
/// of another type gives no entries (it cannot occur: the core hands each input the part it
/// made).
pub trait ErasedMaterialInput {
    /// [`MaterialInput::id`].
    fn id(&self) -> &'static str;
    /// [`MaterialInput::layout_entries`].
    fn layout_entries(&self) -> Vec<wgpu::BindGroupLayoutEntry>;
    /// [`MaterialInput::upload`].
    fn upload(&self, scene: &MaterialScene) -> Result<Box<dyn Any>>;
    /// [`MaterialInput::entries`].
    fn entries<'a>(
        &'a self,
        part: &'a dyn Any,
        data: &SceneData,
        material: usize,
    ) -> Vec<wgpu::BindGroupEntry<'a>>;
}

impl<T: MaterialInput> ErasedMaterialInput for T {
    fn id(&self) -> &'static str {
        MaterialInput::id(self)
    }

    fn layout_entries(&self) -> Vec<wgpu::BindGroupLayoutEntry> {
        MaterialInput::layout_entries(self)
    }

    fn upload(&self, scene: &MaterialScene) -> Result<Box<dyn Any>> {
        Ok(Box::new(MaterialInput::upload(self, scene)?))
    }

    fn entries<'a>(
        &'a self,
        part: &'a dyn Any,
        data: &SceneData,
        material: usize,
    ) -> Vec<wgpu::BindGroupEntry<'a>> {
        part.downcast_ref::<T::Part>()
            .map(|p| MaterialInput::entries(self, p, data, material))
            .unwrap_or_default()
    }
}

/// A texture view and its sampler, as a material binds them.
pub type Sampled<'a> = (&'a wgpu::TextureView, &'a wgpu::Sampler);

/// The two entries that bind `(view, sampler)`: the view at `binding`, the sampler at
/// `binding + 1`.
pub fn sampled_entries(
    binding: u32,
    (view, sampler): Sampled<'_>,
) -> [wgpu::BindGroupEntry<'_>; 2] {
    [
        wgpu::BindGroupEntry {
            binding,
            resource: wgpu::BindingResource::TextureView(view),
        },
        wgpu::BindGroupEntry {
            binding: binding + 1,
            resource: wgpu::BindingResource::Sampler(sampler),
        },
    ]
}
