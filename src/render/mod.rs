//! The renderer: GPU objects made from a [`SceneData`](crate::scene::SceneData), and the frame's pass order.
//!
//! Data flows one way: [`SceneData`](crate::scene::SceneData) → [`GpuScene`] (uploaded once) → [`Renderer::render`]
//! records the passes of [`FRAME_ORDER`] into any colour/depth views (an offscreen target in
//! tests and the CLI, a window surface in the viewer).

mod gpu_scene;
mod passes;
mod pipelines;
pub mod probe;
mod upload;
pub use crate::shaders;
mod uniforms;

use std::collections::HashMap;

pub use gpu_scene::{GpuMesh, GpuScene};
use passes::{DepthAccess, DrawSpec, PassKind, begin_scene_pass};
pub use pipelines::{
    DebugView, SurfacePipelineKey, features, light_features, material_features, pass_features,
};
pub use uniforms::{FrameUniform, LightUniform, MaterialUniform, ObjectUniform};

use crate::assets::{ColorSpace, Image, Vertex};
use crate::error::Result;
use crate::frame::cards::ErasedCards;
use crate::frame::lighting::{DepthJob, ErasedLighting, LightingInput};
use crate::frame::material::ErasedMaterialInput;
use crate::frame::output::FrameOutput;
use crate::frame::stage::{ErasedStage, StageParticipant, StageSetup};
use crate::frame::{CaptureJob, FrameContext};
pub use crate::frame::{FRAME_ORDER, FrameStage};
use crate::gpu::{
    GpuContext, GpuCubeTexture, GpuTexture, OffscreenTarget, RgbaImage, SamplerOptions,
};

/// Where a frame goes: views of a colour and a depth attachment plus their format/samples.
#[derive(Clone, Copy)]
pub struct FrameTarget<'a> {
    /// Colour view drawn into (multisampled under MSAA).
    pub color: &'a wgpu::TextureView,
    /// Resolve view under MSAA.
    pub resolve: Option<&'a wgpu::TextureView>,
    /// Depth view (same sample count as `color`).
    pub depth: &'a wgpu::TextureView,
    /// Colour format.
    pub format: wgpu::TextureFormat,
    /// Samples per pixel.
    pub sample_count: u32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl<'a> FrameTarget<'a> {
    /// The views of an offscreen target.
    pub fn offscreen(target: &'a OffscreenTarget) -> Self {
        let (color, resolve) = target.color_views();
        FrameTarget {
            color,
            resolve,
            depth: target.depth_view(),
            format: crate::gpu::COLOR_FORMAT,
            sample_count: target.sample_count,
            width: target.width,
            height: target.height,
        }
    }
}

/// Bind group layouts shared by every surface pipeline.
struct Layouts {
    frame: wgpu::BindGroupLayout,
    objects: wgpu::BindGroupLayout,
    material: wgpu::BindGroupLayout,
    /// Group 3: what lights a surface beyond the frame uniform, every lighting input's
    /// entries (`techniques::registry::lighting_inputs`).
    lighting: wgpu::BindGroupLayout,
}

/// Owns the shaders, layouts and pipeline variants; renders [`GpuScene`]s.
pub struct Renderer {
    gpu: GpuContext,
    layouts: Layouts,
    surface_shader: wgpu::ShaderModule,
    surface_layout: wgpu::PipelineLayout,
    /// The surface shader's layout without group 3, for the shadow maps' depth passes
    /// (which draw into the maps group 3 samples).
    caster_layout: wgpu::PipelineLayout,
    pipelines: HashMap<SurfacePipelineKey, wgpu::RenderPipeline>,
    /// The techniques that draw at a stage (`techniques::registry::stage_participants`);
    /// each scene holds their parts in the same order (`GpuScene::stage_parts`).
    stages: Vec<Box<dyn ErasedStage>>,
    /// Which participants the last frame's main view drew (`stages`' order).
    stages_drawn_last: Vec<bool>,
    /// The techniques that draw cards among the surfaces
    /// (`techniques::registry::card_techniques`: billboards, impostors); each scene holds
    /// their parts in the same order (`GpuScene::card_parts`).
    cards: Vec<Box<dyn ErasedCards>>,
    /// Mip chains of the captures that ask for them (impostors, probes' prefiltered light).
    mips: crate::gpu::MipGenerator,
    /// What the main view reaches its target through when it takes the frame
    /// (`techniques::registry::frame_output`).
    output: Box<dyn FrameOutput>,
    /// The techniques that add to group 3 (`techniques::registry::lighting_inputs`); each
    /// scene holds their parts in the same order (`GpuScene::lighting_parts`).
    lighting: Vec<Box<dyn ErasedLighting>>,
    debug_view: DebugView,
    white: GpuTexture,
    black_cube: GpuCubeTexture,
    /// Stand-ins bound when a material has no height map or normal map.
    zero_height: GpuTexture,
    flat_normal: GpuTexture,
    /// The techniques that capture the scene for objects
    /// (`techniques::registry::object_captures`: probes, mirrors); each scene holds their
    /// parts in the same order (`GpuScene::capture_parts`).
    captures: Vec<Box<dyn crate::frame::capture::ErasedCapture>>,
    /// The techniques that derive material bindings from the scene's textures
    /// (`techniques::registry::material_inputs`: splat layer arrays, slope maps); each
    /// scene holds their parts in the same order (`GpuScene::material_parts`).
    material_inputs: Vec<Box<dyn ErasedMaterialInput>>,
}

impl Renderer {
    /// Creates the shared GPU state.
    pub fn new(gpu: &GpuContext) -> Result<Self> {
        let lighting = crate::techniques::registry::lighting_inputs(gpu);
        let lighting_entries: Vec<wgpu::BindGroupLayoutEntry> =
            lighting.iter().flat_map(|l| l.layout_entries()).collect();
        let material_inputs = crate::techniques::registry::material_inputs(gpu)?;
        let material_entries: Vec<wgpu::BindGroupLayoutEntry> = material_inputs
            .iter()
            .flat_map(|m| m.layout_entries())
            .collect();
        let layouts = Layouts::new(&gpu.device, (&material_entries, &lighting_entries));
        let surface_shader = shaders::module(&gpu.device, "surface shader", "lit");
        // One index buffer draws the quad lists of the card techniques and participants.
        let quads = crate::gpu::QuadIndices::new(&gpu.device);
        let setup = StageSetup {
            gpu,
            frame_layout: &layouts.frame,
            lighting_layout: &layouts.lighting,
            quads: &quads,
        };
        let stages = crate::techniques::registry::stage_participants(&setup);
        let cards = crate::techniques::registry::card_techniques(&setup);
        let surface_layout = gpu
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("surface pipeline layout"),
                bind_group_layouts: &[
                    Some(&layouts.frame),
                    Some(&layouts.objects),
                    Some(&layouts.material),
                    Some(&layouts.lighting),
                ],
                immediate_size: 0,
            });
        let caster_layout = gpu
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("shadow caster pipeline layout"),
                bind_group_layouts: &[
                    Some(&layouts.frame),
                    Some(&layouts.objects),
                    Some(&layouts.material),
                ],
                immediate_size: 0,
            });
        let white_image = Image::from_rgba8(1, 1, vec![255; 4], ColorSpace::Srgb);
        let white = GpuTexture::new(
            gpu,
            &white_image,
            &SamplerOptions::nearest_exact(),
            "white texture",
        )?;
        let black = Image::from_rgba8(1, 1, vec![0, 0, 0, 255], ColorSpace::Srgb);
        let black_cube = GpuCubeTexture::new(
            gpu,
            &std::array::from_fn(|_| black.clone()),
            "black cube (no environment)",
        )?;
        let nearest = SamplerOptions::nearest_exact();
        let zero = Image::from_rgba8(1, 1, vec![0, 0, 0, 255], ColorSpace::Linear);
        let zero_height = GpuTexture::new(gpu, &zero, &nearest, "zero height map")?;
        let flat = Image::from_rgba8(1, 1, vec![128, 128, 255, 255], ColorSpace::Linear);
        let flat_normal = GpuTexture::new(gpu, &flat, &nearest, "flat normal map")?;
        gpu.check_validation()?;
        Ok(Renderer {
            gpu: gpu.clone(),
            layouts,
            surface_shader,
            surface_layout,
            caster_layout,
            pipelines: HashMap::new(),
            stages,
            stages_drawn_last: Vec::new(),
            cards,
            mips: crate::gpu::MipGenerator::new(gpu),
            lighting,
            output: crate::techniques::registry::frame_output(gpu),
            debug_view: DebugView::None,
            white,
            black_cube,
            zero_height,
            flat_normal,
            material_inputs,
            captures: crate::techniques::registry::object_captures(),
        })
    }

    /// One line per object capture of `scene`: probe face renders, mirror renders and reuses
    /// so far.
    pub fn capture_report(&self, scene: &GpuScene) -> Vec<String> {
        self.captures
            .iter()
            .zip(&scene.capture_parts)
            .filter_map(|(c, part)| Some(c.report(&**part.as_ref()?, &scene.data)))
            .flatten()
            .collect()
    }

    /// Lighting input `T` (`techniques::registry::lighting_inputs`), when it is registered:
    /// how a technique's own calls (a test of its table) reach it without the core naming
    /// it.
    pub fn lighting_input<T: LightingInput>(&self) -> Option<&T> {
        self.lighting
            .iter()
            .find_map(|l| l.as_any().downcast_ref::<T>())
    }

    /// The GPU context.
    pub fn gpu(&self) -> &GpuContext {
        &self.gpu
    }

    /// What the main view shows: the shaded scene or one technique's math.
    pub fn set_debug_view(&mut self, view: DebugView) {
        self.debug_view = view;
    }

    /// The keys of the surface pipelines built so far: the variants the frames and the
    /// probes drew with (`tests/explain.rs`: a frame builds none with
    /// `features::PIXEL_PROBE`).
    pub fn surface_pipeline_keys(&self) -> Vec<SurfacePipelineKey> {
        self.pipelines.keys().copied().collect()
    }

    fn pipeline(&mut self, key: SurfacePipelineKey) -> &wgpu::RenderPipeline {
        let Renderer {
            gpu,
            surface_shader,
            surface_layout,
            caster_layout,
            pipelines,
            ..
        } = self;
        let layout = if key.caster.is_some() {
            caster_layout
        } else {
            surface_layout
        };
        pipelines.entry(key).or_insert_with(|| {
            pipelines::surface_pipeline(&gpu.device, layout, surface_shader, key)
        })
    }

    /// Records and submits one frame of `scene` at time `t` seconds into `target`: the
    /// captures (probe faces due under their refresh policy, mirror views not reusable),
    /// then the main pass in [`FRAME_ORDER`].
    pub fn render(&mut self, scene: &mut GpuScene, t: f32, target: &FrameTarget) -> Result<()> {
        let gpu = self.gpu.clone();
        let mut ctx = self.frame_context(scene, t, target);
        // A frame the output takes (an HDR frame, techniques.md §14) draws into its
        // attachments, which it maps into `target` at the end.
        let taken = self.output.takes(&scene.data, self.debug_view).then(|| {
            let size = (target.width, target.height, target.sample_count);
            self.output.attachments(&gpu, size)
        });
        let taken_target = taken.as_ref().map(|a| FrameTarget {
            color: &a.color,
            resolve: a.resolve.as_ref(),
            format: a.format,
            ..*target
        });
        let output = target;
        let target = taken_target.as_ref().unwrap_or(output);
        scene.blended_order = blended_order(scene, &ctx);
        // What the participants simulate runs up to this frame's time (particles' fixed
        // steps), in their own submissions before the frame's.
        for (s, part) in self.stages.iter().zip(&mut scene.stage_parts) {
            if let Some(part) = part {
                s.advance(&gpu, &mut **part, t)?;
            }
        }
        scene.main_view.write(&gpu, &ctx.frame);
        let objects: Vec<ObjectUniform> = ctx
            .models
            .iter()
            .zip(&scene.data.objects)
            .map(|(m, o)| ObjectUniform::new(*m).receiving_shadows(o.receive_shadows))
            .collect();
        if !objects.is_empty() {
            gpu.queue
                .write_buffer(&scene.object_buffer, 0, bytemuck::cast_slice(&objects));
        }
        // Objects drawn once per instance: each instance placed by the object's transform,
        // written again only when that moved.
        for (((o, model), entries), written) in scene
            .data
            .objects
            .iter()
            .zip(&ctx.models)
            .zip(&scene.object_entries)
            .zip(&mut scene.instances_written_for)
        {
            if o.instances.is_empty() || *written == Some(*model) {
                continue;
            }
            *written = Some(*model);
            let placed: Vec<ObjectUniform> = o
                .instances
                .iter()
                .map(|i| ObjectUniform::new(*model * *i).receiving_shadows(o.receive_shadows))
                .collect();
            let offset = u64::from(entries.start) * std::mem::size_of::<ObjectUniform>() as u64;
            gpu.queue
                .write_buffer(&scene.object_buffer, offset, bytemuck::cast_slice(&placed));
        }
        // The cards arranged for the eye (an impostor's near instances written as real
        // meshes, blended billboards sorted back to front), their captures scheduled.
        for (c, part) in self.cards.iter().zip(&mut scene.card_parts) {
            if let Some(part) = part {
                c.arrange(&gpu, &mut **part, (&ctx, &scene.data), &scene.object_buffer);
            }
        }
        let meshes = self
            .cards_of(scene)
            .flat_map(|(c, p)| c.meshes(p))
            .collect();
        scene.card_meshes = meshes;
        ctx.card_generation = self.cards_of(scene).map(|(c, p)| c.generation(p)).sum();
        let ctx = ctx;
        // The stage participants that draw in the main view this frame.
        let drawn: Vec<bool> = self
            .stages
            .iter()
            .zip(&scene.stage_parts)
            .map(|(s, part)| part.as_ref().is_some_and(|p| s.update(&gpu, &**p, &ctx)))
            .collect();
        let in_captures = self.stages_in_captures(scene);
        let light_count = light_features(&ctx.lights);
        self.prepare_pipelines(
            scene,
            (target.format, target.sample_count),
            (PassKind::Main, &drawn),
            light_count,
        );
        // Mirrored views (the object captures': mirrors, probe faces) only where the scene
        // has them.
        if scene.capture_parts.iter().any(Option::is_some) {
            self.prepare_pipelines(
                scene,
                (crate::gpu::COLOR_FORMAT, 1),
                (PassKind::Mirrored, &in_captures),
                light_count,
            );
        }

        // Captures, each technique deciding what is due: probe faces under their refresh
        // policy, mirror views that may not be reused (impostors that turned too far were
        // decided with the cards). Each object capture in registry order, seeing what
        // those before it drew.
        for k in 0..self.captures.len() {
            if scene.capture_parts[k].is_none() {
                continue;
            }
            let reflected = self.reflected_fingerprint(scene, &ctx);
            let Some(part) = scene.capture_parts[k].as_mut() else {
                continue;
            };
            if self.captures[k].schedule(&gpu, &mut **part, &ctx, &reflected) {
                self.rebuild_capture_surfaces(scene, k);
            }
        }
        // The lighting inputs fit to the frame: shadow maps whose light, view or casters
        // changed since they were drawn become due.
        for (input, part) in self.lighting.iter().zip(&mut scene.lighting_parts) {
            input.schedule(&gpu, &mut **part, &ctx, &scene.data);
        }
        let scene = &*scene;
        // The card techniques' captures (an impostor's views of its object alone).
        let card_jobs: Vec<CaptureJob> =
            self.cards_of(scene).flat_map(|(c, p)| c.jobs(p)).collect();
        if !card_jobs.is_empty() {
            self.prepare_pipelines(
                scene,
                (crate::gpu::COLOR_FORMAT, 1),
                // A capture of one object draws no stage participant (`draw_stage`).
                (PassKind::Capture, &[]),
                light_count,
            );
        }
        let depth_jobs: Vec<DepthJob> = self
            .lighting
            .iter()
            .zip(&scene.lighting_parts)
            .flat_map(|(input, part)| input.depth_jobs(&**part))
            .collect();
        if !depth_jobs.is_empty() {
            self.prepare_caster_pipelines(scene, &depth_jobs);
        }
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame encoder"),
            });
        self.record_depth_jobs(&mut encoder, scene, &depth_jobs);
        // The cards' captures first (an impostor's view of its object, lit through the maps
        // just drawn), so that a probe or mirror shows them as captured this frame; a map
        // due this frame is then drawn again, its card casters cut out of those captures.
        let cards_captured = !card_jobs.is_empty();
        for job in card_jobs {
            self.record_capture(&mut encoder, scene, &job, (light_count, &in_captures));
        }
        if cards_captured {
            self.record_depth_jobs(&mut encoder, scene, &depth_jobs);
        }
        let background = scene.data.background.extend(1.0);
        let object_captures = self.captures.iter().zip(&scene.capture_parts);
        let jobs = object_captures
            .clone()
            .filter_map(|(c, part)| Some(c.jobs(&**part.as_ref()?, background)))
            .flatten();
        for job in jobs {
            self.record_capture(&mut encoder, scene, &job, (light_count, &in_captures));
        }
        // What follows the captures' passes (probes that light their object prefilter the
        // faces just drawn).
        for (c, part) in object_captures {
            if let Some(part) = part {
                c.record_after_jobs(&gpu, &self.mips, &mut encoder, &**part);
            }
        }
        let spec = DrawSpec {
            frame_group: &scene.main_view.group,
            format: target.format,
            sample_count: target.sample_count,
            mirrored: false,
            exclude: None,
            clip: false,
            lights: light_count,
            capture: false,
            only: None,
            depth_sampled: None,
            debug: self.debug_view.surface_features(),
            shadow_lights: scene.lighting_code,
            caster: None,
            probe: false,
            stages_drawn: &drawn,
        };
        for (i, part) in scene.stage_parts.iter().enumerate() {
            if let (true, Some(part)) = (drawn[i], part) {
                self.stages[i].record_before_passes(
                    &gpu,
                    &mut encoder,
                    &**part,
                    (&scene.main_view.group, &ctx),
                );
            }
        }
        // The main view is one pass, cut where a stage reads the depth written before it:
        // before the stage of a participant drawn this frame that samples it while it draws
        // (the pass that begins there holds depth read-only), and before the stage of one
        // that reads it between passes (its reads are recorded between the two).
        let depth_readers: Vec<usize> = (0..self.stages.len())
            .filter(|&i| drawn[i] && self.stages[i].reads_depth())
            .collect();
        let samplers_at: Vec<FrameStage> = (0..self.stages.len())
            .filter(|&i| {
                drawn[i]
                    && scene.stage_parts[i]
                        .as_ref()
                        .is_some_and(|p| self.stages[i].samples_depth(&**p))
            })
            .map(|i| self.stages[i].place().stage)
            .collect();
        let readers_at = |stage: FrameStage| {
            let stages = &self.stages;
            depth_readers
                .iter()
                .copied()
                .filter(move |&i| stages[i].place().stage == stage)
        };
        let cuts: Vec<usize> = FRAME_ORDER
            .iter()
            .enumerate()
            .skip(1)
            .filter(|&(_, &stage)| {
                samplers_at.contains(&stage) || readers_at(stage).next().is_some()
            })
            .map(|(k, _)| k)
            .collect();
        let bounds: Vec<usize> = std::iter::once(0)
            .chain(cuts)
            .chain(std::iter::once(FRAME_ORDER.len()))
            .collect();
        for (k, range) in bounds.windows(2).enumerate() {
            let stages = &FRAME_ORDER[range[0]..range[1]];
            let last = k + 2 == bounds.len();
            let reads_depth = stages.first().is_some_and(|s| samplers_at.contains(s));
            // A pass after the first begins at a cut: its first stage's readers read the
            // depth the passes before it wrote.
            if let (true, Some(&first)) = (k > 0, stages.first()) {
                for i in readers_at(first) {
                    if let Some(part) = &scene.stage_parts[i] {
                        self.stages[i].record_depth_read(
                            &gpu,
                            &mut encoder,
                            &**part,
                            (target.depth, target.sample_count),
                        );
                    }
                }
            }
            let access = match (reads_depth, last) {
                (true, _) => DepthAccess::ReadOnly,
                (false, true) => DepthAccess::Discard,
                (false, false) => DepthAccess::Store,
            };
            let background = (k == 0).then_some(scene.data.background);
            let mut pass = begin_scene_pass(&mut encoder, "main pass", target, background, access);
            let spec = DrawSpec {
                depth_sampled: reads_depth.then_some(target.depth),
                ..spec
            };
            for &stage in stages {
                self.draw_stage(&mut pass, scene, stage, &spec);
            }
        }
        if let Some(drawn) = &taken {
            let dest = match output.resolve {
                Some(resolve) => (resolve, output.format, 1),
                None => (output.color, output.format, output.sample_count),
            };
            self.output
                .record(&gpu, &mut encoder, &scene.data, drawn, dest);
        }
        self.stages_drawn_last = drawn;
        gpu.queue.submit([encoder.finish()]);
        gpu.check_validation()
    }

    /// What every technique reads this frame: the camera, projection, lights and object
    /// transforms at `t`, and the main view's uniform.
    fn frame_context(&self, scene: &GpuScene, t: f32, target: &FrameTarget) -> FrameContext {
        let aspect = target.width as f32 / target.height as f32;
        let camera = scene.data.camera_at(t);
        let projection = camera.projection_matrix(aspect);
        let (ambient, lights) = (scene.data.ambient, scene.data.lights_at(t));
        let mut frame = FrameUniform::with_projection(&camera, projection, ambient, &lights);
        // zw: the projection's depth terms, so soft particles can linearise scene depth.
        frame.viewport = [
            target.width as f32,
            target.height as f32,
            projection.z_axis.z,
            projection.w_axis.z,
        ];
        frame.light_count[1] = u32::from(projection.w_axis.w == 1.0);
        let models = scene
            .data
            .objects
            .iter()
            .map(|o| o.model_matrix(t))
            .collect();
        FrameContext {
            t,
            camera,
            projection,
            ambient,
            lights,
            models,
            frame,
            size: (target.width, target.height),
            debug_view: self.debug_view,
            card_generation: 0,
        }
    }

    /// Each card technique the scene uses, with its part of `scene`.
    fn cards_of<'r, 's>(
        &'r self,
        scene: &'s GpuScene,
    ) -> impl Iterator<Item = (&'r dyn ErasedCards, &'s dyn std::any::Any)> {
        self.cards
            .iter()
            .zip(&scene.card_parts)
            .filter_map(|(c, part)| Some((&**c, &**part.as_ref()?)))
    }

    /// Everything but the camera that a reflected view (a mirror) shows, compared bit for
    /// bit between frames: object transforms, the lights as the GPU reads them (orbits), the
    /// ambient light, the debug view, the other captures made so far (the cards' included),
    /// and the time whenever the scene shows something that changes with time without a
    /// transform (particles), so that a reused image can never be told from a fresh one.
    fn reflected_fingerprint(&self, scene: &GpuScene, ctx: &FrameContext) -> Vec<u32> {
        let capture_generation: u64 = self
            .captures
            .iter()
            .zip(&scene.capture_parts)
            .filter_map(|(c, part)| Some(c.generation(&**part.as_ref()?)))
            .sum();
        let time = if scene.data.changes_with_time() {
            ctx.t
        } else {
            0.0
        };
        let mut values: Vec<f32> = ctx.models.iter().flat_map(|m| m.to_cols_array()).collect();
        values.push(capture_generation as f32);
        values.extend(ctx.ambient.to_array());
        values.push(self.debug_view as u32 as f32);
        values.push(ctx.card_generation as f32);
        values.push(time);
        let mut bits: Vec<u32> = values.iter().map(|v| v.to_bits()).collect();
        bits.extend(bytemuck::cast_slice::<_, u32>(&ctx.frame.lights));
        bits
    }

    /// Stage participant `T` (`techniques::registry::stage_participants`), when it is
    /// registered: how a technique's own calls reach it without the core naming it.
    pub fn stage_participant<T: StageParticipant>(&self) -> Option<&T> {
        self.stage_entry::<T>().map(|(_, p)| p)
    }

    /// [`Renderer::stage_participant`], mutable (its settings).
    pub fn stage_participant_mut<T: StageParticipant>(&mut self) -> Option<&mut T> {
        self.stages
            .iter_mut()
            .find_map(|s| s.as_any_mut().downcast_mut::<T>())
    }

    /// Participant `T` and its place in the list (its part's in each scene's).
    fn stage_entry<T: StageParticipant>(&self) -> Option<(usize, &T)> {
        self.stages
            .iter()
            .enumerate()
            .find_map(|(i, s)| Some((i, s.as_any().downcast_ref::<T>()?)))
    }

    /// Participant `T` and its part of `scene`, when the scene uses it.
    pub fn stage_part<'s, T: StageParticipant>(
        &self,
        scene: &'s GpuScene,
    ) -> Option<(&T, &'s T::Part)> {
        let (i, participant) = self.stage_entry::<T>()?;
        let part = scene.stage_parts.get(i)?.as_ref()?;
        Some((participant, part.downcast_ref::<T::Part>()?))
    }

    /// [`Renderer::stage_part`] with the part mutable (to step what it simulates).
    pub fn stage_part_mut<'s, T: StageParticipant>(
        &self,
        scene: &'s mut GpuScene,
    ) -> Option<(&T, &'s mut T::Part)> {
        let (i, participant) = self.stage_entry::<T>()?;
        let part = scene.stage_parts.get_mut(i)?.as_mut()?;
        Some((participant, part.downcast_mut::<T::Part>()?))
    }

    /// Renders one frame offscreen and reads it back.
    pub fn render_image(
        &mut self,
        scene: &mut GpuScene,
        t: f32,
        width: u32,
        height: u32,
        msaa: bool,
    ) -> Result<RgbaImage> {
        let target = OffscreenTarget::new(&self.gpu, width, height, msaa)?;
        self.render(scene, t, &FrameTarget::offscreen(&target))?;
        target.read(&self.gpu)
    }
}

/// The visible objects whose material blends, sorted back to front: by the distance from
/// the main camera to the centre of each one's bounds at this frame (farthest first, ties
/// in scene order). Correct for objects that do not overlap in depth; one object's own
/// triangles keep their order.
fn blended_order(scene: &GpuScene, ctx: &FrameContext) -> Vec<usize> {
    let eye = ctx.camera.position;
    let mut order: Vec<(f32, usize)> = scene
        .data
        .objects
        .iter()
        .enumerate()
        .filter(|(i, o)| {
            // The material of the main view and of captures (they differ for probes and
            // mirrors); the draw itself skips the one that does not blend.
            let main = scene
                .object_materials
                .get(*i)
                .copied()
                .unwrap_or(o.material);
            [main, o.material]
                .iter()
                .any(|&m| scene.materials.get(m).is_some_and(|m| m.blended))
        })
        .map(|(i, o)| {
            let centre = scene
                .meshes
                .get(o.mesh)
                .map_or(glam::Vec3::ZERO, |m| m.centre);
            let world = ctx
                .models
                .get(i)
                .map_or(centre, |m| m.transform_point3(centre));
            (world.distance_squared(eye), i)
        })
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    order.into_iter().map(|(_, i)| i).collect()
}

impl Layouts {
    /// The layouts, group 2 with the material inputs' entries and group 3 the lighting
    /// inputs'.
    fn new(
        device: &wgpu::Device,
        (material_inputs, lighting): (&[wgpu::BindGroupLayoutEntry], &[wgpu::BindGroupLayoutEntry]),
    ) -> Self {
        let uniform = |binding, visibility| wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let texture = |binding, view_dimension| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: true },
                view_dimension,
                multisampled: false,
            },
            count: None,
        };
        let sampler = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        };
        let frame = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame layout"),
            // Compute: the particle quads of the main view (`ParticleRenderer::record_corners`).
            entries: &[uniform(
                0,
                wgpu::ShaderStages::VERTEX
                    | wgpu::ShaderStages::FRAGMENT
                    | wgpu::ShaderStages::COMPUTE,
            )],
        });
        let objects = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("objects layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                // The fragment stage reads the normal matrix (object-space normal maps).
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: true },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let material = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("material layout"),
            entries: &[
                uniform(0, wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT),
                texture(1, wgpu::TextureViewDimension::D2),
                sampler(2),
                texture(3, wgpu::TextureViewDimension::Cube),
                sampler(4),
                texture(5, wgpu::TextureViewDimension::D2),
                sampler(6),
                // The height map is read by the vertex stage too (displacement).
                wgpu::BindGroupLayoutEntry {
                    visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                    ..texture(7, wgpu::TextureViewDimension::D2)
                },
                wgpu::BindGroupLayoutEntry {
                    visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                    ..sampler(8)
                },
                texture(9, wgpu::TextureViewDimension::D2),
                sampler(10),
                texture(11, wgpu::TextureViewDimension::D2),
                sampler(12),
                texture(17, wgpu::TextureViewDimension::D2),
                sampler(18),
                texture(19, wgpu::TextureViewDimension::D2),
                sampler(20),
                texture(21, wgpu::TextureViewDimension::D2),
                sampler(22),
            ]
            .into_iter()
            // Bindings 13-16: the material inputs' (splat layers, slope maps).
            .chain(material_inputs.iter().cloned())
            .collect::<Vec<_>>(),
        });
        Layouts {
            frame,
            objects,
            material,
            lighting: device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("lighting layout (the lighting inputs' entries)"),
                entries: lighting,
            }),
        }
    }
}

/// The layout of the second vertex stream, [`crate::assets::VertexExtra`] (locations 4, 5).
pub const EXTRA_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: std::mem::size_of::<crate::assets::VertexExtra>() as u64,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &wgpu::vertex_attr_array![4 => Float32x4, 5 => Float32x2],
};

/// The vertex layout of [`Vertex`].
pub const VERTEX_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: std::mem::size_of::<Vertex>() as u64,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Float32x4],
};
