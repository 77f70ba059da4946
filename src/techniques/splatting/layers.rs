//! The splat layers on the GPU: a splatted material's four layer textures as one texture
//! array (one binding, one sampler, the layer picked by index in `surface_color`), made when
//! the scene is prepared. [`SplatLayers`] is the material input (`frame::material`) that
//! binds it in the material's group; a material without splatting binds a white array its
//! pipeline does not read.

use crate::error::Result;
use crate::frame::material::{MaterialInput, MaterialScene, sampled_entries};
use crate::gpu::{GpuContext, GpuTexture, SamplerOptions};
use crate::scene::SceneData;

/// The first of the layer array's two bindings in the material group (its view; the
/// sampler is the next), declared in `splatting.wgsl`.
pub const LAYERS_BINDING: u32 = 13;

/// Splat layer arrays as a material input.
pub struct SplatLayers {
    none: GpuTexture,
}

/// One scene's layer arrays, by material index (`None`: the material does not splat).
pub struct SceneSplatLayers {
    arrays: Vec<Option<GpuTexture>>,
}

impl SplatLayers {
    /// Makes the stand-in array.
    pub fn new(gpu: &GpuContext) -> Result<Self> {
        let white =
            crate::assets::Image::from_rgba8(1, 1, vec![255; 4], crate::assets::ColorSpace::Srgb);
        // Two layers: wgpu's GL backend takes a one-layer texture for a 2D one and logs an
        // error when it is bound as an array.
        let none = GpuTexture::new_array(
            gpu,
            &[&white, &white],
            &SamplerOptions::nearest_exact(),
            "no splat layers",
        )?;
        Ok(SplatLayers { none })
    }
}

impl MaterialInput for SplatLayers {
    type Part = SceneSplatLayers;

    fn id(&self) -> &'static str {
        "splatting"
    }

    fn layout_entries(&self) -> Vec<wgpu::BindGroupLayoutEntry> {
        use crate::gpu::layout::{texture_2d_array, texture_and_sampler};
        texture_and_sampler(
            LAYERS_BINDING,
            wgpu::ShaderStages::FRAGMENT,
            texture_2d_array(),
        )
    }

    fn upload(&self, scene: &MaterialScene) -> Result<SceneSplatLayers> {
        let textures = &scene.data.textures;
        let arrays = scene
            .data
            .materials
            .iter()
            .map(|m| {
                let Some(sp) = m.detail.splat else {
                    return Ok(None);
                };
                // `Renderer::prepare` refused an index past the textures already.
                let Some(layers) = sp
                    .layers
                    .iter()
                    .map(|&i| textures.get(i).map(|t| &t.image))
                    .collect::<Option<Vec<_>>>()
                else {
                    return Ok(None);
                };
                let sampler = textures[sp.layers[0]].sampler;
                let label = format!("{} splat layers", m.name);
                GpuTexture::new_array(scene.gpu, &layers, &sampler, &label).map(Some)
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(SceneSplatLayers { arrays })
    }

    fn entries<'a>(
        &'a self,
        part: &'a SceneSplatLayers,
        _data: &SceneData,
        material: usize,
    ) -> Vec<wgpu::BindGroupEntry<'a>> {
        let array = part
            .arrays
            .get(material)
            .and_then(Option::as_ref)
            .unwrap_or(&self.none);
        sampled_entries(LAYERS_BINDING, array.binding()).to_vec()
    }
}
