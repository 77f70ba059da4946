//! Particle systems as a stage participant (`frame::stage`): the render core calls these
//! hooks without naming particles. Each frame the systems run their fixed steps up to the
//! frame's time ([`StageParticipant::advance`], before anything else of the frame), the
//! alpha-blended ones are sorted for the main view's eye and the main view's quads
//! computed ([`StageParticipant::record_before_passes`]), and the visible ones draw at
//! [`FrameStage::Blended`], after the scene's blended surfaces and billboards, in the main
//! view and in captures. Soft particles sample the main view's depth
//! ([`StageParticipant::samples_depth`]): the core then begins a pass at Blended that
//! holds it read-only.
//!
//! Limits: the probe's passes do not draw particles (`explain` reads their slots instead,
//! [`ParticleSystems::submit_reads`]); soft particles fade only in the main view.

use super::gpu::{GpuParticles, ParticleRenderer};
use crate::error::Result;
use crate::frame::stage::{SceneInputs, StageParticipant, StagePass, StagePlace, StageTarget};
use crate::frame::{DebugView, FrameContext, FrameStage};
use crate::gpu::GpuContext;
use crate::scene::SceneData;

/// A scene's particle systems on the GPU, in `SceneData::particles` order.
pub struct ParticleSystems {
    /// The systems.
    pub systems: Vec<GpuParticles>,
}

impl ParticleSystems {
    /// Whether a visible system fades near the scene (it samples the main view's depth).
    fn has_soft(&self) -> bool {
        self.systems
            .iter()
            .any(|p| p.system.visible && p.system.soft > 0.0)
    }
}

impl StageParticipant for ParticleRenderer {
    type Part = ParticleSystems;

    const PLACE: StagePlace = StagePlace {
        id: "particles",
        stage: FrameStage::Blended,
        in_captures: true,
    };

    /// On wgpu's GL backend soft particles are drawn hard: they read the depth buffer in
    /// their fragment shader (`textureLoad` of a depth texture), which that backend cannot.
    fn fit_to_adapter(&self, data: &mut SceneData, backend: wgpu::Backend) -> Option<String> {
        if backend != wgpu::Backend::Gl {
            return None;
        }
        let mut soft = false;
        for p in &mut data.particles {
            soft |= std::mem::take(&mut p.soft) > 0.0;
        }
        soft.then(|| {
            "soft particles read the depth buffer in their fragment shader (textureLoad \
             of a depth texture), which wgpu's GL backend cannot do, so they are drawn hard"
                .to_string()
        })
    }

    /// Every system, visible or not (a hidden one is still simulated); none for a scene
    /// without particles.
    fn upload(&self, inputs: &SceneInputs) -> Result<Option<ParticleSystems>> {
        let data = inputs.data;
        if data.particles.is_empty() {
            return Ok(None);
        }
        let systems = data
            .particles
            .iter()
            .map(|p| {
                let user = format!("particle system {:?}", p.name);
                let (t, _) = inputs.texture(p.texture, &user)?;
                GpuParticles::new(inputs.gpu, self, p, t.binding())
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Some(ParticleSystems { systems }))
    }

    fn prepare(&mut self, device: &wgpu::Device, part: &ParticleSystems, target: &StageTarget) {
        let visible: Vec<&GpuParticles> =
            part.systems.iter().filter(|s| s.system.visible).collect();
        self.prepare_draws(
            device,
            (target.format, target.sample_count),
            &visible,
            (
                target.main_view && part.has_soft(),
                target.debug_view == DebugView::ParticleCells,
                target.main_view,
            ),
        );
    }

    /// A time that would take more steps than the limit is refused before any system is
    /// run; from the start again when `t` went back.
    fn advance(&self, gpu: &GpuContext, part: &mut ParticleSystems, t: f32) -> Result<()> {
        for p in &part.systems {
            p.check_advance(t)?;
        }
        for p in &mut part.systems {
            let steps = p.system.steps_at(t);
            p.advance_to(gpu, self, steps);
        }
        Ok(())
    }

    fn update(&self, _gpu: &GpuContext, part: &ParticleSystems, _ctx: &FrameContext) -> bool {
        part.systems.iter().any(|s| s.system.visible)
    }

    fn record_before_passes(
        &self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        part: &ParticleSystems,
        (frame_group, ctx): (&wgpu::BindGroup, &FrameContext),
    ) {
        let (eye, forward) = (ctx.camera.position, ctx.forward());
        for p in part.systems.iter().filter(|p| p.system.visible) {
            p.record_sort(gpu, self, encoder, eye, forward);
        }
        self.record_corners(encoder, frame_group, &part.systems);
    }

    fn samples_depth(&self, part: &ParticleSystems) -> bool {
        part.has_soft()
    }

    fn draw(
        &self,
        gpu: &GpuContext,
        pass: &mut wgpu::RenderPass<'_>,
        part: &ParticleSystems,
        view: &StagePass,
    ) {
        let soft = view
            .depth
            .filter(|_| view.main_view)
            .map(|depth| self.depth_group(gpu, depth, view.sample_count));
        self.draw_systems(
            pass,
            (view.format, view.sample_count),
            view.frame_group,
            &part.systems,
            (
                soft.as_ref(),
                view.debug_view == DebugView::ParticleCells,
                view.main_view,
            ),
        );
    }
}
