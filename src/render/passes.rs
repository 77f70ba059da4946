//! How the render core draws the scene into a pass: the draw specification of a view, the
//! pipeline variants a pass needs, the stages (surfaces and the card techniques' cards; the
//! stage participants at theirs, after them), and the recording of the captures techniques
//! ask for.

use super::pipelines::CasterDepth;
use super::{
    DebugView, FrameStage, FrameTarget, GpuScene, Renderer, SurfacePipelineKey, features,
    pass_features,
};
use crate::frame::CaptureJob;
use crate::frame::cards::CardPass;
use crate::frame::lighting::DepthJob;
use crate::frame::stage::{StagePass, StageTarget};

/// One mesh draw: which material and mesh, and which object-buffer entries (instances).
pub(super) struct MeshDraw {
    pub(super) material: usize,
    pub(super) mesh: usize,
    pub(super) instances: std::ops::Range<u32>,
}

/// Which passes a set of pipelines is prepared for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum PassKind {
    /// The frame's own view (debug views and depth-sampling participants apply).
    Main,
    /// Probe faces and mirror views (reflected winding, clip plane).
    Mirrored,
    /// Captures of one object (the card techniques': impostors).
    Capture,
}

/// How one pass draws the scene.
#[derive(Clone, Copy)]
pub(super) struct DrawSpec<'a> {
    pub(super) frame_group: &'a wgpu::BindGroup,
    pub(super) format: wgpu::TextureFormat,
    pub(super) sample_count: u32,
    /// The view contains a reflection (see [`SurfacePipelineKey::mirrored`]).
    pub(super) mirrored: bool,
    /// An object left out (the probe's or the mirror's own).
    pub(super) exclude: Option<usize>,
    /// Discard fragments behind the frame's clip plane (mirror views).
    pub(super) clip: bool,
    /// The lights' feature bits (count and kinds: pipeline constants).
    pub(super) lights: u32,
    /// A capture pass: objects draw with their scene material (a mirror seen by a probe
    /// or another mirror shows its own surface, not its reflection).
    pub(super) capture: bool,
    /// Draw only this object, and no cards (impostor captures); otherwise every visible
    /// one.
    pub(super) only: Option<usize>,
    /// The depth the passes before wrote, held read-only by this one, for the stage
    /// participants that sample it (`StageParticipant::samples_depth`; main view only).
    pub(super) depth_sampled: Option<&'a wgpu::TextureView>,
    /// Debug-view bits added to every surface pipeline's features (main view only).
    pub(super) debug: u64,
    /// The shadow lookups of every surface pipeline (`SurfacePipelineKey::shadow_lights`).
    pub(super) shadow_lights: u32,
    /// A shadow map's depth pass (only casters, depth only), and what its map stores: the
    /// rasterised depth ([`CasterDepth::Raster`]: casters that cut nothing draw with no
    /// fragment stage) or the depth the casters' fragment stage writes.
    pub(super) caster: Option<CasterDepth>,
    /// A pixel probe's pass (`super::probe`): the opaque surfaces, with
    /// `features::PIXEL_PROBE`, into the records' RGBA32Uint target.
    pub(super) probe: bool,
    /// Which stage participants (`Renderer::stages`) draw in this pass: in the main view
    /// those whose `update` said so this frame, in captures those with a part that draw
    /// in captures; empty for passes that draw no stage.
    pub(super) stages_drawn: &'a [bool],
}

impl Renderer {
    /// Records one technique's capture: a pass into its target, each view drawn with the
    /// job's stages (skybox, surfaces, cards, participants as the stages say), then the
    /// target's mip chain when it has one; `stages_drawn`: the stage participants captures
    /// draw (`Renderer::stages_in_captures`).
    pub(super) fn record_capture(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        job: &CaptureJob,
        (lights, stages_drawn): (u32, &[bool]),
    ) {
        let mut pass = begin_pass(
            encoder,
            job.label,
            (job.color, None),
            job.depth,
            Some(job.clear),
            DepthAccess::Discard,
        );
        for view in &job.views {
            if let Some([x, y, w, h]) = view.viewport {
                pass.set_viewport(x, y, w, h, 0.0, 1.0);
            }
            // Captures draw objects with their scene material: a mirror seen by a probe or
            // another mirror shows its own surface, not its reflection.
            let spec = DrawSpec {
                frame_group: view.frame_group,
                format: crate::gpu::COLOR_FORMAT,
                sample_count: 1,
                mirrored: job.mirrored,
                exclude: job.exclude,
                clip: job.clip,
                lights,
                capture: true,
                only: job.only,
                depth_sampled: None,
                debug: 0,
                shadow_lights: scene.lighting_code,
                caster: None,
                probe: false,
                stages_drawn,
            };
            for &stage in job.stages {
                self.draw_stage(&mut pass, scene, stage, &spec);
            }
        }
        drop(pass);
        if let Some(texture) = job.mips {
            self.mips.record(&self.gpu, encoder, texture);
        }
    }

    /// Records the depth views the lighting inputs found due this frame
    /// (`frame::lighting::DepthJob`; the shadow maps): one depth-only pass a view, cleared to
    /// the far plane, with the casters drawn from its eye.
    pub(super) fn record_depth_jobs(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        jobs: &[DepthJob],
    ) {
        for job in jobs {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(&job.label),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: job.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let size = job.size as f32;
            pass.set_viewport(0.0, 0.0, size, size, 0.0, 1.0);
            let spec = DrawSpec {
                frame_group: job.frame_group,
                format: crate::gpu::COLOR_FORMAT,
                sample_count: 1,
                mirrored: false,
                exclude: None,
                clip: false,
                lights: 0,
                capture: true,
                only: None,
                depth_sampled: None,
                debug: 0,
                shadow_lights: 0,
                caster: Some(job_caster_depth(job)),
                probe: false,
                stages_drawn: &[],
            };
            self.draw_surfaces(&mut pass, scene, &spec, false);
            self.draw_cards(&mut pass, scene, job.frame_group, &CardPass::Casters);
        }
    }

    /// Draws every card technique's cards of the kind `how` into `pass`.
    pub(super) fn draw_cards(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        scene: &GpuScene,
        frame_group: &wgpu::BindGroup,
        how: &CardPass,
    ) {
        for (c, part) in self.cards_of(scene) {
            c.draw(pass, part, frame_group, how);
        }
    }

    /// Builds the pipelines every card technique's part needs for passes of the kind
    /// `pass`.
    pub(super) fn prepare_cards(&mut self, scene: &GpuScene, pass: &CardPass) {
        for (c, part) in self.cards.iter_mut().zip(&scene.card_parts) {
            if let Some(part) = part {
                c.prepare(&self.gpu.device, &**part, pass);
            }
        }
    }

    /// Builds the shadow casters' pipelines `jobs` draw with (one per material's caster
    /// features and way of writing the depth).
    pub(super) fn prepare_caster_pipelines(&mut self, scene: &GpuScene, jobs: &[DepthJob]) {
        let mut keys: Vec<SurfacePipelineKey> = Vec::new();
        for m in &scene.materials {
            let features = super::pipelines::caster_features(m.features, m.blended);
            for job in jobs {
                let key = caster_key(features, job_caster_depth(job));
                if !keys.contains(&key) {
                    keys.push(key);
                }
            }
        }
        // A slope bias is part of a rasterising caster's pipeline, so the viewer's slider
        // makes one for each value it passes: only those of this frame's jobs are kept.
        self.pipelines.retain(|k, _| {
            !matches!(k.caster, Some(CasterDepth::Raster { .. })) || keys.contains(k)
        });
        for key in keys {
            self.pipeline(key);
        }
        self.prepare_cards(scene, &CardPass::Casters);
    }

    /// Builds the pipeline variants a pass will use (one per material feature set, opaque
    /// and blended, with and without the clip plane for mirrored views), before the pass
    /// borrows them, and the pipelines of the stage participants `stages_drawn` says they
    /// draw.
    pub(super) fn prepare_pipelines(
        &mut self,
        scene: &GpuScene,
        (format, sample_count): (wgpu::TextureFormat, u32),
        (kind, stages_drawn): (PassKind, &[bool]),
        lights: u32,
    ) {
        let mirrored = kind == PassKind::Mirrored;
        // Debug views and soft particles belong to the main view only.
        let debug = if kind == PassKind::Main {
            self.debug_view
        } else {
            DebugView::None
        };
        let sets = material_feature_sets(scene);
        let clips: &[bool] = if mirrored { &[false, true] } else { &[false] };
        let shadow_lights = scene.lighting_code;
        let shadows = shadow_bit(shadow_lights);
        for (material, blended) in sets {
            for &clip in clips {
                self.pipeline(SurfacePipelineKey {
                    format,
                    sample_count,
                    mirrored,
                    blended,
                    features: pass_features(material, lights, clip)
                        | shadows
                        | debug.surface_features(),
                    caster: None,
                    shadow_lights,
                });
            }
        }
        // Only the participants these passes draw (`stages_drawn`, see
        // `DrawSpec::stages_drawn`): none for a scene that does not use it (the lens flare's
        // visibility pass cannot be built at all on some backends), and a debug view's
        // only while it is shown.
        let target = StageTarget {
            format,
            sample_count,
            main_view: kind == PassKind::Main,
            debug_view: debug,
        };
        for ((stage, part), &drawn) in self
            .stages
            .iter_mut()
            .zip(&scene.stage_parts)
            .zip(stages_drawn)
        {
            if let (true, Some(part)) = (drawn, part) {
                stage.prepare(&self.gpu.device, &**part, &target);
            }
        }
        // The cards' pipelines of both stages on this target kind; a capture of one object
        // draws no cards (`draw_stage`).
        if kind != PassKind::Capture {
            for blended in [false, true] {
                self.prepare_cards(scene, &CardPass::Stage { target, blended });
            }
        }
    }

    /// Draws one stage of the frame into `pass`.
    pub(super) fn draw_stage(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        scene: &GpuScene,
        stage: FrameStage,
        spec: &DrawSpec,
    ) {
        match stage {
            FrameStage::Opaque | FrameStage::Blended => {
                let blended = stage == FrameStage::Blended;
                self.draw_surfaces(pass, scene, spec, blended);
                // A capture of one object draws no cards.
                if spec.only.is_none() {
                    let target = StageTarget {
                        format: spec.format,
                        sample_count: spec.sample_count,
                        main_view: !spec.capture,
                        debug_view: self.view_debug(spec),
                    };
                    let how = CardPass::Stage { target, blended };
                    self.draw_cards(pass, scene, spec.frame_group, &how);
                }
            }
            // Captures record their own passes before the main one; the others draw only
            // participants.
            FrameStage::Captures
            | FrameStage::Skybox
            | FrameStage::LensFlare
            | FrameStage::Overlay => {}
        }
        // The participants draw after the core's own work at their stage (over the blended
        // surfaces and cards at Blended); an impostor capture of one object draws none.
        if spec.only.is_some() {
            return;
        }
        let view = StagePass {
            frame_group: spec.frame_group,
            format: spec.format,
            sample_count: spec.sample_count,
            main_view: !spec.capture,
            debug_view: self.view_debug(spec),
            depth: spec.depth_sampled,
        };
        for ((participant, part), &drawn) in self
            .stages
            .iter()
            .zip(&scene.stage_parts)
            .zip(spec.stages_drawn)
        {
            if let (true, Some(part)) = (drawn && participant.place().stage == stage, part) {
                participant.draw(&self.gpu, pass, &**part, &view);
            }
        }
    }

    /// What the view `spec` draws for shows: the renderer's debug view in the main view,
    /// the shaded scene in captures.
    fn view_debug(&self, spec: &DrawSpec) -> DebugView {
        if spec.capture {
            DebugView::None
        } else {
            self.debug_view
        }
    }

    /// Which stage participants a capture draws: those the scene uses that draw in
    /// captures.
    pub(super) fn stages_in_captures(&self, scene: &GpuScene) -> Vec<bool> {
        self.stages
            .iter()
            .zip(&scene.stage_parts)
            .map(|(s, part)| part.is_some() && s.place().in_captures)
            .collect()
    }

    pub(super) fn draw_surfaces(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        scene: &GpuScene,
        spec: &DrawSpec,
        blended: bool,
    ) {
        pass.set_bind_group(0, spec.frame_group, &[]);
        pass.set_bind_group(1, &scene.object_group, &[]);
        if spec.caster.is_none() {
            pass.set_bind_group(3, &scene.lighting_group, &[]);
        }
        let mut bound: Option<u64> = None;
        // The material object `i` draws with in this pass.
        let material_of = |i: usize| {
            if spec.capture {
                scene.data.objects[i].material
            } else {
                scene.object_materials[i]
            }
        };
        // Blended surfaces back to front; opaque ones in scene order.
        let all: Vec<usize>;
        let order: &[usize] = if blended {
            &scene.blended_order
        } else {
            all = (0..scene.data.objects.len()).collect();
            &all
        };
        for &i in order {
            let o = &scene.data.objects[i];
            let shown = match spec.only {
                Some(only) => only == i,
                None => o.visible,
            };
            if spec.exclude == Some(i) || !shown || (spec.caster.is_some() && !o.cast_shadows) {
                continue;
            }
            let draw = MeshDraw {
                material: material_of(i),
                mesh: o.mesh,
                instances: scene.object_entries[i].clone(),
            };
            self.draw_mesh(pass, scene, spec, blended, &mut bound, draw);
        }
        if spec.only.is_some() {
            return;
        }
        // The objects the card techniques draw as real meshes (an impostor's instances near
        // the eye), one instanced draw each; shadow casters when their object casts.
        for m in &scene.card_meshes {
            let Some(o) = scene.data.objects.get(m.object) else {
                continue;
            };
            if spec.caster.is_some() && !o.cast_shadows {
                continue;
            }
            let draw = MeshDraw {
                material: material_of(m.object),
                mesh: o.mesh,
                instances: m.entries.clone(),
            };
            self.draw_mesh(pass, scene, spec, blended, &mut bound, draw);
        }
    }

    /// Draws `draw` if its material belongs to this (opaque or blended) stage, binding the
    /// pipeline for its features unless `bound` already is.
    fn draw_mesh(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        scene: &GpuScene,
        spec: &DrawSpec,
        blended: bool,
        bound: &mut Option<u64>,
        draw: MeshDraw,
    ) {
        let material = &scene.materials[draw.material];
        let mesh = &scene.meshes[draw.mesh];
        if let Some(depth) = spec.caster {
            // Every caster, opaque or blended, in one depth pass.
            let features = super::pipelines::caster_features(material.features, material.blended);
            let key = caster_key(features, depth);
            let Some(pipeline) = crate::gpu::prepared(self.pipelines.get(&key), "caster") else {
                return;
            };
            pass.set_pipeline(pipeline);
            *bound = None;
            pass.set_bind_group(2, &material.bind_group, &[]);
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..mesh.index_count, 0, draw.instances);
            return;
        }
        if material.blended != blended {
            return;
        }
        let extra = extra_stream(mesh, material.features);
        let extra_bit = if extra.is_some() {
            features::VERTEX_EXTRA
        } else {
            0
        };
        let probe_bit = if spec.probe { features::PIXEL_PROBE } else { 0 };
        let features = pass_features(material.features | extra_bit, spec.lights, spec.clip)
            | shadow_bit(spec.shadow_lights)
            | spec.debug
            | probe_bit;
        if *bound != Some(features) {
            let key = SurfacePipelineKey {
                format: spec.format,
                sample_count: spec.sample_count,
                mirrored: spec.mirrored,
                blended,
                features,
                caster: None,
                shadow_lights: spec.shadow_lights,
            };
            // prepare_pipelines builds every key a pass can ask for.
            let Some(pipeline) = crate::gpu::prepared(self.pipelines.get(&key), "surface") else {
                return;
            };
            pass.set_pipeline(pipeline);
            *bound = Some(features);
        }
        pass.set_bind_group(2, &material.bind_group, &[]);
        pass.set_vertex_buffer(0, mesh.vertices.slice(..));
        if let Some(extra) = extra {
            pass.set_vertex_buffer(1, extra.slice(..));
        }
        pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..mesh.index_count, 0, draw.instances);
    }
}

/// Every material's features and whether it blends, and the same with the second vertex
/// stream where some mesh has one (the surface pipelines a pass may ask for), deduplicated.
pub(super) fn material_feature_sets(scene: &GpuScene) -> Vec<(u64, bool)> {
    let any_extra = scene.meshes.iter().any(|m| m.extra.is_some());
    let mut sets: Vec<(u64, bool)> = scene
        .materials
        .iter()
        .flat_map(|m| {
            let with = any_extra && m.features & u64::from(features::NORMAL_OBJECT) == 0;
            [
                Some((m.features, m.blended)),
                with.then_some((m.features | features::VERTEX_EXTRA, m.blended)),
            ]
        })
        .flatten()
        .collect();
    sets.sort_unstable();
    sets.dedup();
    sets
}

/// The second vertex stream a draw of `mesh` binds with a material whose features are
/// `material`: the mesh's, if it has one, but for object-space normal maps, which do
/// without it.
pub(super) fn extra_stream(mesh: &super::GpuMesh, material: u64) -> Option<&wgpu::Buffer> {
    mesh.extra
        .as_ref()
        .filter(|_| material & u64::from(features::NORMAL_OBJECT) == 0)
}

/// What a pass does with the depth attachment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum DepthAccess {
    /// Written; dropped at the end of the pass.
    Discard,
    /// Written and stored: a later pass of the frame reads it.
    Store,
    /// Read-only (depth-tested, never written), so the pass may also sample it.
    ReadOnly,
}

/// Begins a pass on `color` (with its resolve target) and `depth`: cleared to `background`
/// and 1 when a background is given, else loaded.
pub(super) fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    color: (&wgpu::TextureView, Option<&wgpu::TextureView>),
    depth: &wgpu::TextureView,
    background: Option<glam::Vec4>,
    depth_access: DepthAccess,
) -> wgpu::RenderPass<'e> {
    let (color_load, depth_load) = match background {
        Some(bg) => (
            wgpu::LoadOp::Clear(wgpu::Color {
                r: bg.x as f64,
                g: bg.y as f64,
                b: bg.z as f64,
                a: bg.w as f64,
            }),
            wgpu::LoadOp::Clear(1.0),
        ),
        None => (wgpu::LoadOp::Load, wgpu::LoadOp::Load),
    };
    let depth_ops = match depth_access {
        DepthAccess::ReadOnly => None,
        DepthAccess::Store | DepthAccess::Discard => Some(wgpu::Operations {
            load: depth_load,
            store: if depth_access == DepthAccess::Store {
                wgpu::StoreOp::Store
            } else {
                wgpu::StoreOp::Discard
            },
        }),
    };
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: color.0,
            depth_slice: None,
            resolve_target: color.1,
            ops: wgpu::Operations {
                load: color_load,
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth,
            depth_ops,
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// A main-view pass on `target` (see [`begin_pass`]).
pub(super) fn begin_scene_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    target: &FrameTarget,
    background: Option<glam::Vec3>,
    depth_access: DepthAccess,
) -> wgpu::RenderPass<'e> {
    begin_pass(
        encoder,
        label,
        (target.color, target.resolve),
        target.depth,
        background.map(|b| b.extend(1.0)),
        depth_access,
    )
}

/// The key of a shadow caster's pipeline with `features`
/// ([`super::pipelines::caster_features`]) in a pass whose map allows `depth`
/// ([`CasterDepth::of`]).
fn caster_key(features: u64, depth: CasterDepth) -> SurfacePipelineKey {
    SurfacePipelineKey {
        format: crate::gpu::COLOR_FORMAT,
        sample_count: 1,
        mirrored: false,
        blended: false,
        features,
        caster: Some(CasterDepth::of(features, depth)),
        shadow_lights: 0,
    }
}

/// How the casters of `job` may write its map's depth: rasterised, biased by the
/// rasteriser (casters that cut keep their fragment stage, [`CasterDepth::of`]).
fn job_caster_depth(job: &DepthJob) -> CasterDepth {
    CasterDepth::Raster {
        slope_bits: job.slope_bias.to_bits(),
    }
}

/// `features::SHADOWS` when the pass's lights look anything up in shadow maps.
pub(super) fn shadow_bit(shadow_lights: u32) -> u64 {
    if shadow_lights != 0 {
        features::SHADOWS
    } else {
        0
    }
}
