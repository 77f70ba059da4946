//! `mappa bench`: per-scene frame times beside floor passes measured in the same run.
//!
//! A frame time is wall-clock from encoding to the GPU going idle, so it includes
//! submission and synchronisation; the floors pay the same costs, which is why figures are
//! read as ratios to them (BENCHMARKS.md).

use std::time::Instant;

use serde::Serialize;

use crate::assets::procedural;
use crate::error::{Error, Result};
use crate::gpu::{GpuContext, GpuTexture, OffscreenTarget, SamplerOptions};
use crate::render::{FrameTarget, GpuScene, Renderer};
use crate::scene::SceneData;
use crate::techniques::particles::gpu::ParticleRenderer;

/// What to measure and how.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Timed frames per entry.
    pub frames: usize,
    /// Rounds the timed frames are split into: each round times every floor and then every
    /// scene in turn, so that the machine's slow drift (minutes) reaches floors and scenes
    /// alike and their ratios hold.
    pub rounds: usize,
    /// Untimed frames before timing.
    pub warmup: usize,
    /// Target width.
    pub width: u32,
    /// Target height.
    pub height: u32,
    /// Render scenes with 4× MSAA.
    pub msaa: bool,
    /// Write scenes' shaded (linear) values into a `Rgba8Unorm` target, without the sRGB
    /// encode of every pixel: the work of a peer whose framebuffer is not sRGB (glmark2
    /// writes its lighting unconverted). The images are not for viewing; needs `msaa` off.
    pub linear_output: bool,
    /// Quads drawn by the instanced-quad floor.
    pub quads: u32,
    /// Elements touched by the compute floor.
    pub compute_elements: u32,
    /// Particle-slot counts of the particle compute floors (32 bytes a slot).
    pub particle_floors: Vec<u32>,
}

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions {
            frames: 60,
            rounds: 5,
            warmup: 5,
            width: 800,
            height: 600,
            msaa: false,
            linear_output: false,
            quads: 100_000,
            compute_elements: 1 << 20,
            particle_floors: vec![100_000, 1_000_000],
        }
    }
}

/// Whether an entry is a floor pass or a scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EntryKind {
    /// A minimal pass (lower bound).
    Floor,
    /// A scene.
    Scene,
}

/// One row of results.
#[derive(Debug, Clone, Serialize)]
pub struct BenchEntry {
    /// Floor or scene.
    pub kind: EntryKind,
    /// What was measured.
    pub name: String,
    /// Median frame time, milliseconds.
    pub median_ms: f64,
    /// 95th percentile frame time, milliseconds.
    pub p95_ms: f64,
    /// Median divided by the median of the first floor (clear + full-screen triangle).
    pub ratio_to_clear: f64,
    /// For a scene, the milliseconds `Renderer::prepare` took until the GPU was idle: its
    /// uploads and the work done once per scene (mip chains, the environment's
    /// prefiltering).
    pub prepare_ms: Option<f64>,
}

/// A whole run.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Adapter description.
    pub adapter: String,
    /// Target width.
    pub width: u32,
    /// Target height.
    pub height: u32,
    /// Timed frames per entry.
    pub frames: usize,
    /// Rounds they were split into.
    pub rounds: usize,
    /// Scenes wrote linear values, no sRGB encode ([`BenchOptions::linear_output`]).
    pub linear_output: bool,
    /// Rows, floors first.
    pub entries: Vec<BenchEntry>,
}

/// Median and 95th percentile (nearest rank) of `samples`, in the samples' unit.
pub fn median_p95(samples: &mut [f64]) -> (f64, f64) {
    if samples.is_empty() {
        return (0.0, 0.0);
    }
    samples.sort_by(f64::total_cmp);
    let n = samples.len();
    let median = if n % 2 == 1 {
        samples[n / 2]
    } else {
        0.5 * (samples[n / 2 - 1] + samples[n / 2])
    };
    let rank = ((0.95 * n as f64).ceil() as usize).clamp(1, n);
    (median, samples[rank - 1])
}

/// Runs `warmup` untimed frames, then times `count` frames, numbering them on from `*next`;
/// appends the times (ms) to `samples`.
fn time_frames(
    warmup: usize,
    count: usize,
    next: &mut usize,
    samples: &mut Vec<f64>,
    mut frame: impl FnMut(usize) -> Result<()>,
) -> Result<()> {
    for _ in 0..warmup {
        frame(*next)?;
        *next += 1;
    }
    for _ in 0..count {
        let start = Instant::now();
        frame(*next)?;
        *next += 1;
        samples.push(start.elapsed().as_secs_f64() * 1000.0);
    }
    Ok(())
}

/// Timed frames of round `round` of `rounds`: `frames` split as evenly as whole frames allow.
fn frames_in_round(frames: usize, rounds: usize, round: usize) -> usize {
    frames / rounds + usize::from(round < frames % rounds)
}

/// A scene and the variants that measure what its techniques cost: with probes, the same
/// scene refreshing one face per frame and with the probes off (one view); with mirrors,
/// the same scene with the mirrors off; with displacement, the same meshes undisplaced;
/// with physically based materials, the same ones through their Blinn-Phong stand-in;
/// with a tone mapper, the same frame drawn straight into the sRGB target; with impostors, every instance as a real mesh; with shadows, the same scene without
/// them, and both with nothing moving (the maps reused after the first frame).
pub fn with_variants(name: &str, data: SceneData) -> Vec<(String, SceneData)> {
    use crate::techniques::dynamic_cube::RefreshPolicy;
    use crate::viewer::controls::{Controls, apply, switch};
    // The registry's switches, as the viewer's panel turns them (one mechanism turns a
    // technique off).
    let uses = |id: &str| switch(id).is_some_and(|s| s.present_in(&data));
    let off = |id: &str| {
        let mut c = Controls::default();
        if let Some(s) = switch(id) {
            c.set(s, false);
        }
        apply(&data, &c)
    };
    let mut out = Vec::new();
    if uses("probes") {
        let one_face = Controls {
            probe_refresh: Some(RefreshPolicy::OneFacePerFrame),
            ..Controls::default()
        };
        out.push((
            format!("{name} (probes: one face per frame)"),
            apply(&data, &one_face),
        ));
        out.push((format!("{name} (probes off)"), off("probes")));
    }
    if uses("mirrors") {
        out.push((format!("{name} (mirror off)"), off("mirrors")));
    }
    if uses("displacement") {
        out.push((format!("{name} (displacement off)"), off("displacement")));
    }
    if uses("pbr") {
        // The same materials through their Blinn-Phong stand-in.
        out.push((format!("{name} (pbr off)"), off("pbr")));
    }
    if uses("tone-mapping") {
        // Drawn straight into the sRGB target: the HDR frame and its pass are the difference.
        out.push((format!("{name} (tone mapping off)"), off("tone-mapping")));
    }
    if uses("shadows") {
        out.push((format!("{name} (shadows off)"), off("shadows")));
        // Nothing moves: the maps are drawn at the first frame and reused after it.
        let mut still = data.clone();
        still.camera_orbit_speed = 0.0;
        still.light_orbits.iter_mut().for_each(|o| *o = 0.0);
        for o in &mut still.objects {
            o.spin = glam::Vec3::ZERO;
            o.orbit = 0.0;
        }
        let mut still_off = still.clone();
        crate::techniques::registry::switch("shadows")
            .expect("a shadows switch")
            .turn_off(&mut still_off);
        out.push((format!("{name} (still)"), still));
        out.push((format!("{name} (still, shadows off)"), still_off));
    }
    if !data.impostors.is_empty() {
        // Every impostor instance as a real copy of its model.
        let mut real = data.clone();
        for g in &data.impostors {
            let model = data.objects[g.object].clone();
            real.objects
                .extend(g.centres.iter().map(|c| crate::scene::ObjectData {
                    position: *c,
                    visible: true,
                    ..model.clone()
                }));
        }
        real.impostors.clear();
        out.push((format!("{name} (real meshes)"), real));
    }
    out.insert(0, (name.to_string(), data));
    out
}

/// What one row of the report times.
enum RowWork {
    Floor(FloorKind),
    /// Scene `k`, rendered at frame `i` / 60 s.
    Scene(usize),
    /// Scene `k`'s particle systems, one fixed step per frame, nothing drawn.
    ParticleUpdate(usize),
}

/// One row being measured: what it times, its frames so far and its samples.
struct Row {
    kind: EntryKind,
    name: String,
    work: RowWork,
    next_frame: usize,
    samples: Vec<f64>,
    prepare_ms: Option<f64>,
}

impl Row {
    fn new(kind: EntryKind, name: String, work: RowWork) -> Self {
        Row {
            kind,
            name,
            work,
            next_frame: 0,
            samples: Vec::new(),
            prepare_ms: None,
        }
    }
}

/// Runs the floors and every scene in `opts.rounds` rounds and returns the report.
pub fn run(
    gpu: &GpuContext,
    scenes: Vec<(String, SceneData)>,
    opts: &BenchOptions,
) -> Result<BenchReport> {
    if opts.linear_output && opts.msaa {
        return Err(Error::InvalidArgument(
            "bench: linear output and MSAA do not go together".into(),
        ));
    }
    let target = OffscreenTarget::new(gpu, opts.width, opts.height, false)?;
    let floors = Floors::new(gpu, opts)?;
    let mut rows: Vec<Row> = FloorKind::all(opts)
        .into_iter()
        .map(|f| Row::new(EntryKind::Floor, f.label(opts), RowWork::Floor(f)))
        .collect();
    let mut renderer = Renderer::new(gpu)?;
    let scene_target = OffscreenTarget::new(gpu, opts.width, opts.height, opts.msaa)?;
    // The target's texture also has an Rgba8Unorm view format.
    let linear_view = opts.linear_output.then(|| {
        scene_target
            .color
            .create_view(&wgpu::TextureViewDescriptor {
                label: Some("bench linear colour view"),
                format: Some(wgpu::TextureFormat::Rgba8Unorm),
                ..Default::default()
            })
    });
    let frame_target = || match &linear_view {
        Some(view) => FrameTarget {
            color: view,
            format: wgpu::TextureFormat::Rgba8Unorm,
            ..FrameTarget::offscreen(&scene_target)
        },
        None => FrameTarget::offscreen(&scene_target),
    };
    // Every scene stays prepared for the whole run; the update-only rows step a copy of
    // their scene of their own, so that neither row moves the other's simulation.
    let mut prepared = Vec::new();
    for (name, data) in scenes {
        let particles = !data.particles.is_empty();
        let copy = particles.then(|| data.clone());
        let k = prepared.len();
        let start = Instant::now();
        prepared.push(renderer.prepare(data)?);
        gpu.wait_idle()?;
        let mut row = Row::new(EntryKind::Scene, name.clone(), RowWork::Scene(k));
        row.prepare_ms = Some(start.elapsed().as_secs_f64() * 1000.0);
        rows.push(row);
        if let Some(copy) = copy {
            let mut updated = renderer.prepare(copy)?;
            step_particles(&renderer, &mut updated, 0)?;
            let k = prepared.len();
            prepared.push(updated);
            rows.push(Row::new(
                EntryKind::Scene,
                format!("{name}: particle update only"),
                RowWork::ParticleUpdate(k),
            ));
        }
    }
    let rounds = opts.rounds.clamp(1, opts.frames.max(1));
    for round in 0..rounds {
        let warmup = if round == 0 { opts.warmup } else { 0 };
        let count = frames_in_round(opts.frames.max(1), rounds, round);
        for row in &mut rows {
            let (next, samples) = (&mut row.next_frame, &mut row.samples);
            match row.work {
                RowWork::Floor(floor) => time_frames(warmup, count, next, samples, |_| {
                    floors.run(gpu, floor, &target)
                })?,
                RowWork::Scene(k) => time_frames(warmup, count, next, samples, |i| {
                    renderer.render(&mut prepared[k], i as f32 / 60.0, &frame_target())?;
                    gpu.wait_idle()
                })?,
                RowWork::ParticleUpdate(k) => time_frames(warmup, count, next, samples, |i| {
                    step_particles(&renderer, &mut prepared[k], i as u64 + 1)?;
                    gpu.wait_idle()
                })?,
            }
        }
    }
    let mut entries: Vec<BenchEntry> = rows
        .into_iter()
        .map(|mut row| {
            let (median_ms, p95_ms) = median_p95(&mut row.samples);
            BenchEntry {
                kind: row.kind,
                name: row.name,
                median_ms,
                p95_ms,
                ratio_to_clear: 0.0,
                prepare_ms: row.prepare_ms,
            }
        })
        .collect();
    let base = entries.first().map_or(1.0, |e| e.median_ms.max(1e-9));
    for e in &mut entries {
        e.ratio_to_clear = e.median_ms / base;
    }
    Ok(BenchReport {
        adapter: gpu.summary().to_string(),
        width: opts.width,
        height: opts.height,
        frames: opts.frames,
        rounds,
        linear_output: opts.linear_output,
        entries,
    })
}

impl BenchReport {
    /// The report as an aligned text table.
    pub fn table(&self) -> String {
        let mut s = format!(
            "mappa bench: {}\n{}x{}, {} timed frames per row in {} rounds (median / p95, ms; prepare: the scene's load on the GPU, ms){}\n\n",
            self.adapter,
            self.width,
            self.height,
            self.frames,
            self.rounds,
            if self.linear_output {
                ", scenes written linear (no sRGB encode)"
            } else {
                ""
            }
        );
        let width = self
            .entries
            .iter()
            .map(|e| e.name.len())
            .max()
            .unwrap_or(4)
            .max(4);
        s += &format!(
            "{:<6} {:<width$} {:>10} {:>10} {:>9} {:>9}\n",
            "kind", "name", "median", "p95", "x clear", "prepare"
        );
        for e in &self.entries {
            let kind = match e.kind {
                EntryKind::Floor => "floor",
                EntryKind::Scene => "scene",
            };
            let prepare = e.prepare_ms.map_or(String::new(), |ms| format!("{ms:.1}"));
            s += &format!(
                "{:<6} {:<width$} {:>10.3} {:>10.3} {:>9.2} {:>9}\n",
                kind, e.name, e.median_ms, e.p95_ms, e.ratio_to_clear, prepare
            );
        }
        s
    }
}

/// Runs `scene`'s particle systems to `steps` fixed steps, nothing drawn.
fn step_particles(renderer: &Renderer, scene: &mut GpuScene, steps: u64) -> Result<()> {
    match renderer.stage_part_mut::<ParticleRenderer>(scene) {
        Some((particles, systems)) => systems.step_to(renderer.gpu(), particles, steps),
        None => Ok(()),
    }
}

#[derive(Debug, Clone, Copy)]
enum FloorKind {
    ClearTriangle,
    TexturedTriangle,
    /// A full-screen triangle taking this many (1 or 4) bilinear depth comparisons per
    /// pixel in a 2048² map: the least a shadow lookup reads (hard: one, PCF: four).
    DepthComparisons(u32),
    InstancedQuads,
    Compute,
    /// The minimal compute pass over this many 32-byte particle slots.
    ParticleSlots(u32),
}

impl FloorKind {
    /// The floors of a run, the clear first (ratios are to it).
    fn all(opts: &BenchOptions) -> Vec<FloorKind> {
        let mut kinds = vec![
            FloorKind::ClearTriangle,
            FloorKind::TexturedTriangle,
            FloorKind::DepthComparisons(1),
            FloorKind::DepthComparisons(4),
            FloorKind::InstancedQuads,
            FloorKind::Compute,
        ];
        kinds.extend(
            opts.particle_floors
                .iter()
                .map(|&n| FloorKind::ParticleSlots(n.clamp(64, MAX_FLOOR_SLOTS))),
        );
        kinds
    }

    fn label(self, opts: &BenchOptions) -> String {
        match self {
            FloorKind::ClearTriangle => "clear + full-screen triangle".into(),
            FloorKind::TexturedTriangle => "textured full-screen triangle".into(),
            FloorKind::DepthComparisons(1) => {
                format!("full-screen triangle, 1 depth comparison a pixel ({COMPARED_MAP_SIDE}²)")
            }
            FloorKind::DepthComparisons(n) => {
                format!(
                    "full-screen triangle, {n} depth comparisons a pixel ({COMPARED_MAP_SIDE}²)"
                )
            }
            FloorKind::InstancedQuads => format!("{} instanced quads", opts.quads),
            FloorKind::Compute => format!("compute pass over {} floats", opts.compute_elements),
            FloorKind::ParticleSlots(n) => format!("compute pass over {n} particle slots (32 B)"),
        }
    }
}

/// Side of the depth map the comparison floors read (the size of `bench-shadows`' maps).
const COMPARED_MAP_SIDE: u32 = 2048;

/// Largest particle floor (one dispatch of 64-thread groups).
const MAX_FLOOR_SLOTS: u32 = 64 * 65535;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct QuadGrid {
    side: u32,
    count: u32,
    quad_size: f32,
    _pad: u32,
}

/// The floor passes' GPU objects.
struct Floors {
    solid: wgpu::RenderPipeline,
    textured: wgpu::RenderPipeline,
    texture_group: wgpu::BindGroup,
    one_comparison: wgpu::RenderPipeline,
    four_comparisons: wgpu::RenderPipeline,
    comparison_group: wgpu::BindGroup,
    quads: wgpu::RenderPipeline,
    quad_group: wgpu::BindGroup,
    quad_count: u32,
    compute: wgpu::ComputePipeline,
    compute_group: wgpu::BindGroup,
    compute_elements: u32,
    slots: wgpu::ComputePipeline,
    slots_group: wgpu::BindGroup,
    _texture: GpuTexture,
}

impl Floors {
    fn new(gpu: &GpuContext, opts: &BenchOptions) -> Result<Self> {
        use wgpu::util::DeviceExt;
        let device = &gpu.device;
        let shader = crate::shaders::module(device, "bench floor shader", "floor");
        let render = |label: &str, vs: &str, fs: &str| {
            crate::gpu::plain_color_pipeline(device, label, None, &shader, (vs, fs))
        };
        let solid = render("floor: solid triangle", "vs_fullscreen", "fs_solid");
        let textured = render("floor: textured triangle", "vs_fullscreen", "fs_textured");
        let quads = render("floor: instanced quads", "vs_quad", "fs_solid");
        let image = procedural::noise(512, 8, 1, [0.1, 0.2, 0.3], [0.9, 0.8, 0.6]);
        let texture = GpuTexture::new(gpu, &image, &SamplerOptions::default(), "floor texture")?;
        let texture_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("floor texture bind group"),
            layout: &textured.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&texture.view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&texture.sampler),
                },
            ],
        });
        let (comparison_layout, comparison_group) = compared_depth_map(gpu);
        let comparisons = |label: &str, fs: &str| {
            crate::gpu::plain_color_pipeline(
                device,
                label,
                Some(&comparison_layout),
                &shader,
                ("vs_fullscreen", fs),
            )
        };
        let one_comparison = comparisons("floor: one depth comparison", "fs_one_comparison");
        let four_comparisons = comparisons("floor: four depth comparisons", "fs_four_comparisons");
        let quad_count = opts.quads.max(1);
        let side = (quad_count as f64).sqrt().ceil() as u32;
        let grid = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("floor quad grid"),
            contents: bytemuck::bytes_of(&QuadGrid {
                side,
                count: quad_count,
                quad_size: 0.8,
                _pad: 0,
            }),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let quad_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("floor quad bind group"),
            layout: &quads.get_bind_group_layout(0),
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: grid.as_entire_binding(),
            }],
        });
        let compute = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("floor: compute"),
            layout: None,
            module: &shader,
            entry_point: Some("cs_main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let compute_elements = opts.compute_elements.clamp(64, 64 * 65535);
        let values = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("floor compute values"),
            size: compute_elements as u64 * 4,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let compute_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("floor compute bind group"),
            layout: &compute.get_bind_group_layout(0),
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: values.as_entire_binding(),
            }],
        });
        let slots = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("floor: particle slots"),
            layout: None,
            module: &shader,
            entry_point: Some("cs_slots"),
            compilation_options: Default::default(),
            cache: None,
        });
        let most_slots = opts
            .particle_floors
            .iter()
            .copied()
            .max()
            .unwrap_or(64)
            .clamp(64, MAX_FLOOR_SLOTS);
        let slot_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("floor particle slots"),
            size: most_slots as u64 * 32,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let slots_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("floor particle slots bind group"),
            layout: &slots.get_bind_group_layout(0),
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: slot_buffer.as_entire_binding(),
            }],
        });
        gpu.check_validation()?;
        Ok(Floors {
            slots,
            slots_group,
            solid,
            textured,
            texture_group,
            one_comparison,
            four_comparisons,
            comparison_group,
            quads,
            quad_group,
            quad_count,
            compute,
            compute_group,
            compute_elements,
            _texture: texture,
        })
    }

    fn run(&self, gpu: &GpuContext, kind: FloorKind, target: &OffscreenTarget) -> Result<()> {
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("floor encoder"),
            });
        let compute = match kind {
            FloorKind::Compute => Some((&self.compute, &self.compute_group, self.compute_elements)),
            FloorKind::ParticleSlots(n) => Some((&self.slots, &self.slots_group, n)),
            _ => None,
        };
        if let Some((pipeline, group, threads)) = compute {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("floor compute pass"),
                timestamp_writes: None,
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, group, &[]);
            pass.dispatch_workgroups(threads.div_ceil(64), 1, 1);
        } else {
            let mut pass = crate::gpu::begin_color_pass(
                &mut encoder,
                "floor render pass",
                target.resolved_view(),
            );
            match kind {
                FloorKind::ClearTriangle => {
                    pass.set_pipeline(&self.solid);
                    pass.draw(0..3, 0..1);
                }
                FloorKind::TexturedTriangle => {
                    pass.set_pipeline(&self.textured);
                    pass.set_bind_group(0, &self.texture_group, &[]);
                    pass.draw(0..3, 0..1);
                }
                FloorKind::DepthComparisons(n) => {
                    let pipeline = if n == 1 {
                        &self.one_comparison
                    } else {
                        &self.four_comparisons
                    };
                    pass.set_pipeline(pipeline);
                    pass.set_bind_group(0, &self.comparison_group, &[]);
                    pass.draw(0..3, 0..1);
                }
                FloorKind::InstancedQuads => {
                    pass.set_pipeline(&self.quads);
                    pass.set_bind_group(0, &self.quad_group, &[]);
                    pass.draw(0..6, 0..self.quad_count);
                }
                FloorKind::Compute | FloorKind::ParticleSlots(_) => {}
            }
        }
        gpu.queue.submit([encoder.finish()]);
        gpu.wait_idle()?;
        gpu.check_validation()
    }
}

/// The comparison floors' pipeline layout and bind group: a depth map
/// ([`COMPARED_MAP_SIDE`]², cleared to 0.5 by a pass of its own) and a bilinear `LessEqual`
/// comparison sampler, as the shadow maps are sampled.
fn compared_depth_map(gpu: &GpuContext) -> (wgpu::PipelineLayout, wgpu::BindGroup) {
    use crate::gpu::layout::{bind_entries, layout_entry};
    let device = &gpu.device;
    let fragment = wgpu::ShaderStages::FRAGMENT;
    let depth_map = wgpu::BindingType::Texture {
        sample_type: wgpu::TextureSampleType::Depth,
        view_dimension: wgpu::TextureViewDimension::D2,
        multisampled: false,
    };
    let comparison = wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison);
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("floor comparison bind group layout"),
        entries: &[
            layout_entry(0, fragment, depth_map),
            layout_entry(1, fragment, comparison),
        ],
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("floor comparison pipeline layout"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let side = COMPARED_MAP_SIDE;
    let view = crate::gpu::depth_view(gpu, side, side, 1, "floor compared depth map");
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("floor compared depth map clear"),
    });
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("floor compared depth map clear pass"),
        color_attachments: &[],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: &view,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(0.5),
                store: wgpu::StoreOp::Store,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    });
    gpu.queue.submit([encoder.finish()]);
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("floor comparison sampler"),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        compare: Some(wgpu::CompareFunction::LessEqual),
        ..Default::default()
    });
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("floor comparison bind group"),
        layout: &layout,
        entries: &bind_entries(&[
            (0, wgpu::BindingResource::TextureView(&view)),
            (1, wgpu::BindingResource::Sampler(&sampler)),
        ]),
    });
    (pipeline_layout, group)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_floor_grid_uniform_has_naga_s_size() {
        crate::shaders::layout::assert_sizes(
            "floor",
            &[("QuadGrid", std::mem::size_of::<QuadGrid>())],
        );
    }

    #[test]
    fn off_variants_are_the_viewer_switches_turned_off() {
        let load = |n| crate::scenes::load_builtin(n).unwrap();
        let variants = with_variants("mirror", load("mirror"));
        let (_, off) = variants
            .iter()
            .find(|(n, _)| n == "mirror (mirror off)")
            .unwrap();
        assert!(off.objects.iter().all(|o| o.mirror.is_none()));
        let variants = with_variants("env-dynamic", load("env-dynamic"));
        let names: Vec<&str> = variants.iter().map(|(n, _)| n.as_str()).collect();
        assert!(
            names.contains(&"env-dynamic (probes: one face per frame)"),
            "{names:?}"
        );
        let (_, off) = variants
            .iter()
            .find(|(n, _)| n == "env-dynamic (probes off)")
            .unwrap();
        assert!(off.objects.iter().all(|o| o.probe.is_none()));
        let variants = with_variants("b", load("bump-normal-displace"));
        let (_, off) = variants
            .iter()
            .find(|(n, _)| n == "b (displacement off)")
            .unwrap();
        assert!(
            off.materials
                .iter()
                .all(|m| m.detail.displacement.is_none())
        );
        let variants = with_variants("pbr", load("pbr"));
        let (_, off) = variants
            .iter()
            .find(|(n, _)| n == "pbr (tone mapping off)")
            .unwrap();
        assert!(off.tone_mapping.is_identity());
        // The Blinn-Phong stand-in keeps the frame's tone mapping: it measures the BRDF.
        let (_, phong) = variants.iter().find(|(n, _)| n == "pbr (pbr off)").unwrap();
        assert!(!phong.tone_mapping.is_identity());
    }

    #[test]
    fn rounds_split_the_frames_evenly_and_completely() {
        for (frames, rounds) in [(60, 5), (7, 3), (3, 5), (1, 1), (100, 7)] {
            let split: Vec<usize> = (0..rounds)
                .map(|r| frames_in_round(frames, rounds, r))
                .collect();
            assert_eq!(split.iter().sum::<usize>(), frames, "{frames} in {rounds}");
            assert!(split.iter().max().unwrap() - split.iter().min().unwrap() <= 1);
        }
    }

    #[test]
    fn median_and_p95_by_nearest_rank() {
        let mut v: Vec<f64> = (1..=100).map(f64::from).collect();
        v.reverse();
        assert_eq!(median_p95(&mut v), (50.5, 95.0));
        assert_eq!(median_p95(&mut [3.0, 1.0, 2.0]), (2.0, 3.0));
    }
}
