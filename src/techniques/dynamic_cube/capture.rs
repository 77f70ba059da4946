//! Dynamic cube maps as an object capture (`frame::capture`): one [`GpuProbe`] for every
//! object with a `probe`, its faces drawn as its refresh policy says, its object drawn with
//! the probe's cube bound as its environment (a physically based object: the cube
//! prefiltered per roughness, which it reads its specular light from).

use glam::Vec4;

use super::{GpuProbe, ProbeState};
use crate::error::Result;
use crate::frame::CaptureJob;
use crate::frame::FrameContext;
use crate::frame::capture::{CaptureScene, CaptureSurface, ObjectCapture};
use crate::gpu::GpuContext;
use crate::scene::SceneData;

/// The object capture of dynamic cube maps.
pub struct ProbeCaptures;

/// One scene's probes, in object order.
pub struct Probes {
    probes: Vec<GpuProbe>,
}

impl Probes {
    /// The probe on `object`.
    pub fn probe(&self, object: usize) -> Option<&GpuProbe> {
        self.probes.iter().find(|p| p.object == object)
    }

    /// The refresh bookkeeping of the probe on `object`.
    pub fn state(&self, object: usize) -> Option<&ProbeState> {
        self.probe(object).map(|p| &p.state)
    }

    /// Asks the probe on `object` to refresh at the next frame (on-demand policy).
    pub fn request_refresh(&mut self, object: usize) {
        if let Some(p) = self.probes.iter_mut().find(|p| p.object == object) {
            p.state.request();
        }
    }
}

impl ObjectCapture for ProbeCaptures {
    type Part = Probes;

    fn id(&self) -> &'static str {
        "probes"
    }

    fn upload(&self, scene: &CaptureScene) -> Result<Option<Probes>> {
        let data = scene.data;
        let probes: Vec<GpuProbe> = data
            .objects
            .iter()
            .enumerate()
            .filter_map(|(i, o)| {
                let settings = o.probe?;
                // `Renderer::prepare` refused a material index past the list already.
                let lights = data.materials.get(o.material)?.pbr;
                let label = format!("probe {}", o.name);
                Some(GpuProbe::new(
                    scene.gpu,
                    i,
                    settings,
                    scene.frame_layout,
                    (&label, lights),
                ))
            })
            .collect();
        Ok((!probes.is_empty()).then_some(Probes { probes }))
    }

    fn surfaces<'a>(&self, part: &'a Probes, data: &SceneData) -> Vec<CaptureSurface<'a>> {
        part.probes
            .iter()
            .filter_map(|p| {
                let material = data.materials.get(data.objects.get(p.object)?.material)?;
                // A physically based object reads its specular light from the probe's
                // prefiltered cube, bound in place of the material's cube.
                let cube = p
                    .light()
                    .map_or((&p.target.sampled, &p.target.sampler), |l| l.binding());
                Some(CaptureSurface {
                    object: p.object,
                    material: material.clone(),
                    env_cube: Some(cube),
                    env_image: None,
                    prefiltered: p.light().is_some(),
                })
            })
            .collect()
    }

    fn schedule(
        &self,
        gpu: &GpuContext,
        part: &mut Probes,
        ctx: &FrameContext,
        _reflected: &[u32],
    ) -> bool {
        for p in &mut part.probes {
            p.schedule(gpu, ctx);
        }
        false
    }

    fn jobs<'a>(&self, part: &'a Probes, background: Vec4) -> Vec<CaptureJob<'a>> {
        part.probes
            .iter()
            .flat_map(|p| p.jobs(background))
            .collect()
    }

    fn record_after_jobs(
        &self,
        gpu: &GpuContext,
        mips: &crate::gpu::MipGenerator,
        encoder: &mut wgpu::CommandEncoder,
        part: &Probes,
    ) {
        // Probes that light their object prefilter the faces just drawn.
        for p in &part.probes {
            p.record_light(gpu, mips, encoder);
        }
    }

    fn generation(&self, part: &Probes) -> u64 {
        part.probes.iter().map(|p| p.state.faces_rendered).sum()
    }

    fn report(&self, part: &Probes, data: &SceneData) -> Vec<String> {
        part.probes
            .iter()
            .map(|p| {
                format!(
                    "probe {:?}: {} face renders in {} frames ({:?})",
                    data.objects.get(p.object).map_or("", |o| o.name.as_str()),
                    p.state.faces_rendered,
                    p.state.frame,
                    p.settings.refresh
                )
            })
            .collect()
    }
}
