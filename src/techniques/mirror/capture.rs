//! Planar mirrors as an object capture (`frame::capture`): one [`GpuMirror`] for every
//! object with a `mirror`, its reflected view drawn when it may not be reused, its object
//! drawn with [`mirror_surface`] and the reflection bound as its environment image.

use glam::Vec4;

use super::{GpuMirror, MirrorStats};
use crate::error::{Error, Result};
use crate::frame::capture::{CaptureScene, CaptureSurface, ObjectCapture};
use crate::frame::{CaptureJob, FrameContext};
use crate::gpu::{GpuContext, RgbaImage};
use crate::scene::{EnvMapping, MaterialData, MirrorSettings, SceneData};

/// The object capture of planar mirrors.
pub struct MirrorCaptures;

/// One scene's mirrors, in object order.
pub struct Mirrors {
    mirrors: Vec<GpuMirror>,
}

impl Mirrors {
    /// The mirror on `object`.
    pub fn mirror(&self, object: usize) -> Option<&GpuMirror> {
        self.mirrors.iter().find(|m| m.object == object)
    }

    /// Renders and reuses of the mirror on `object`.
    pub fn stats(&self, object: usize) -> Option<MirrorStats> {
        self.mirror(object).map(|m| m.stats)
    }

    /// Reads back the current image of the mirror on `object`.
    pub fn read_image(&self, gpu: &GpuContext, object: usize) -> Result<RgbaImage> {
        let m = self
            .mirror(object)
            .ok_or_else(|| Error::InvalidArgument(format!("object {object} is not a mirror")))?;
        let (w, h) = (m.target.shape.width, m.target.shape.height);
        crate::gpu::readback_texture(gpu, &m.target.texture, w, h)
    }
}

/// The surface of a mirror: its scene material showing the reflection image.
pub fn mirror_surface(base: &MaterialData, settings: &MirrorSettings) -> MaterialData {
    MaterialData {
        name: format!("{} (mirror)", base.name),
        environment: EnvMapping::Mirror,
        reflectivity: settings.reflectivity,
        env_image: None,
        ..base.clone()
    }
}

impl ObjectCapture for MirrorCaptures {
    type Part = Mirrors;

    fn id(&self) -> &'static str {
        "mirrors"
    }

    fn upload(&self, scene: &CaptureScene) -> Result<Option<Mirrors>> {
        let mirrors: Vec<GpuMirror> = scene
            .data
            .objects
            .iter()
            .enumerate()
            .filter_map(|(i, o)| {
                let settings = o.mirror?;
                let label = format!("mirror {}", o.name);
                Some(GpuMirror::new(
                    scene.gpu,
                    i,
                    settings,
                    scene.frame_layout,
                    &label,
                ))
            })
            .collect();
        Ok((!mirrors.is_empty()).then_some(Mirrors { mirrors }))
    }

    fn surfaces<'a>(&self, part: &'a Mirrors, data: &SceneData) -> Vec<CaptureSurface<'a>> {
        part.mirrors
            .iter()
            .filter_map(|m| {
                // `Renderer::prepare` refused a material index past the list already.
                let base = data.materials.get(data.objects.get(m.object)?.material)?;
                Some(CaptureSurface {
                    object: m.object,
                    material: mirror_surface(base, &m.settings),
                    env_cube: None,
                    env_image: Some((&m.target.sampled, &m.target.sampler)),
                    prefiltered: false,
                })
            })
            .collect()
    }

    fn schedule(
        &self,
        gpu: &GpuContext,
        part: &mut Mirrors,
        ctx: &FrameContext,
        reflected: &[u32],
    ) -> bool {
        let mut resized = false;
        for m in &mut part.mirrors {
            resized |= m.fit_to(gpu, ctx.size);
            m.schedule(gpu, ctx, reflected);
        }
        resized
    }

    fn jobs<'a>(&self, part: &'a Mirrors, background: Vec4) -> Vec<CaptureJob<'a>> {
        part.mirrors
            .iter()
            .filter_map(|m| m.job(background))
            .collect()
    }

    fn report(&self, part: &Mirrors, data: &SceneData) -> Vec<String> {
        part.mirrors
            .iter()
            .map(|m| {
                format!(
                    "mirror {:?}: {} renders, {} reuses",
                    data.objects.get(m.object).map_or("", |o| o.name.as_str()),
                    m.stats.renders,
                    m.stats.reuses
                )
            })
            .collect()
    }
}
