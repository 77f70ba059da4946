//! Particle systems on the GPU: the simulation's compute pipelines (grid build, neighbour
//! rule, update), the back-to-front bitonic sort, and the billboard draw.

use std::collections::HashMap;

use glam::Vec3;
use wgpu::util::DeviceExt;

use super::{
    ATTRACTOR_SOFTENING, MAX_EMITTERS, MAX_STOPS, NEIGHBOUR_SCALE, Particle, ParticleBlend,
    ParticleSystem, emission_at,
};
use crate::error::{Error, Result};
use crate::gpu::layout::{
    bind_entries, filtering_sampler, layout_entry, storage_buffer, texture_2d, uniform_buffer,
};
use crate::gpu::{GpuContext, QuadIndices};
use crate::shaders;

/// Steps recorded per submission (their parameters share one uniform buffer).
const STEP_BATCH: u64 = 64;
/// Stride of dynamic-offset uniform records.
const RECORD_STRIDE: u64 = 256;
/// Threads per workgroup of the per-particle kernels.
const WORKGROUP: u32 = 64;
/// Buckets summed by one thread of the grid's prefix sum (`SCAN_CHUNK` in simulate.wgsl).
const SCAN_CHUNK: u32 = 64;

#[repr(C)]
#[derive(Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct EmitterParams {
    position: [f32; 4],
    e1: [f32; 4],
    e2: [f32; 4],
    axis: [f32; 4],
    half_size: [f32; 4],
    ranges: [f32; 4],
    strata: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct SimParams {
    gravity: [f32; 4],
    wind: [f32; 4],
    attractor: [f32; 4],
    turbulence: [f32; 4],
    neighbours: [f32; 4],
    counts: [u32; 4],
    shapes: [u32; 4],
    emitters: [EmitterParams; MAX_EMITTERS],
}

#[repr(C)]
#[derive(Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct StepParams {
    step: u32,
    cursor: u32,
    total: u32,
    _pad: u32,
    first: [u32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct SortView {
    eye: [f32; 4],
    forward: [f32; 4],
    counts: [u32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ParticleLook {
    color_t: [f32; 4],
    colors: [[f32; 4]; MAX_STOPS],
    size_t: [f32; 4],
    sizes: [f32; 4],
    misc: [f32; 4],
    debug: [f32; 4],
}

/// The hash table size of the neighbour grid: four times the capacity rounded up to a power of two,
/// within [1024, 2²¹] (one dispatch of 64-thread groups clears it).
fn table_size(capacity: u32) -> u32 {
    // Four buckets a particle keeps hash collisions (far cells sharing a bucket) rare.
    capacity
        .saturating_mul(4)
        .next_power_of_two()
        .clamp(1024, 1 << 21)
}

fn sim_params(s: &ParticleSystem) -> SimParams {
    let mut emitters = [EmitterParams::default(); MAX_EMITTERS];
    let mut shapes = [0u32; 4];
    for (k, e) in s.emitters.iter().take(MAX_EMITTERS).enumerate() {
        let (e1, e2, axis) = e.frame();
        emitters[k] = EmitterParams {
            position: e.position.extend(e.radius).to_array(),
            e1: e1.extend(e.angle.to_radians().cos()).to_array(),
            e2: e2.extend(0.0).to_array(),
            axis: axis.extend(0.0).to_array(),
            half_size: e.half_size.extend(0.0).to_array(),
            ranges: [e.speed[0], e.speed[1], e.lifetime[0], e.lifetime[1]],
            strata: e.stratum_extents().extend(0.0).to_array(),
        };
        shapes[k] = e.shape.code();
    }
    let f = &s.forces;
    let (attractor, strength) = f
        .attractor
        .map_or((Vec3::ZERO, 0.0), |a| (a.position, a.strength));
    let turbulence = f
        .turbulence
        .map_or([0.0, 1.0, 0.0, ATTRACTOR_SOFTENING], |t| {
            [t.strength, t.frequency, t.speed, ATTRACTOR_SOFTENING]
        });
    let neighbours = s.neighbours.map_or([1.0, 0.0, 0.0, NEIGHBOUR_SCALE], |n| {
        [n.radius, n.strength, 1.0, NEIGHBOUR_SCALE]
    });
    SimParams {
        gravity: f.gravity.extend(f.drag).to_array(),
        wind: f.wind.extend(s.time_step).to_array(),
        attractor: attractor.extend(strength).to_array(),
        turbulence,
        neighbours,
        counts: [
            s.capacity,
            s.emitters.len().min(MAX_EMITTERS) as u32,
            s.seed,
            table_size(s.capacity),
        ],
        shapes,
        emitters,
    }
}

/// Four gradient stops (unused ones repeat the last).
fn padded_stops<T: Copy>(stops: &[(f32, T)], fallback: T) -> [(f32, T); MAX_STOPS] {
    let last = stops.last().copied().unwrap_or((0.0, fallback));
    std::array::from_fn(|k| {
        stops
            .get(k)
            .copied()
            .unwrap_or((1.0f32.max(last.0), last.1))
    })
}

fn look(s: &ParticleSystem) -> ParticleLook {
    let colors = padded_stops(&s.color, glam::Vec4::ONE);
    let sizes = padded_stops(&s.size, 0.1);
    ParticleLook {
        color_t: colors.map(|c| c.0),
        colors: colors.map(|c| c.1.to_array()),
        size_t: sizes.map(|c| c.0),
        sizes: sizes.map(|c| c.1),
        misc: [s.spin, 0.0, s.soft, 0.0],
        debug: [s.neighbours.map_or(0.5, |n| n.radius), 0.0, 0.0, 0.0],
    }
}

/// The (k, j) stages of a bitonic sort of `n` (a power of two) elements.
fn bitonic_stages(n: u32) -> Vec<(u32, u32)> {
    let mut stages = Vec::new();
    let mut k = 2;
    while k <= n {
        let mut j = k / 2;
        while j >= 1 {
            stages.push((k, j));
            j /= 2;
        }
        k *= 2;
    }
    stages
}

fn groups(threads: u32) -> u32 {
    threads.div_ceil(WORKGROUP).max(1)
}

/// The optional forces of a system: the key of its update pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct ForceSet {
    attractor: bool,
    turbulence: bool,
    neighbours: bool,
}

impl ForceSet {
    fn of(s: &ParticleSystem) -> Self {
        ForceSet {
            attractor: s.forces.attractor.is_some(),
            turbulence: s.forces.turbulence.is_some(),
            neighbours: s.neighbours.is_some(),
        }
    }

    /// The pipeline constants of simulate.wgsl.
    fn constants(self) -> [(&'static str, f64); 3] {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        [
            ("HAS_ATTRACTOR", flag(self.attractor)),
            ("HAS_TURBULENCE", flag(self.turbulence)),
            ("HAS_NEIGHBOURS", flag(self.neighbours)),
        ]
    }
}

/// A pipeline variant of the particle draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct DrawKey {
    format: wgpu::TextureFormat,
    samples: u32,
    blend: ParticleBlend,
    soft: bool,
    /// The soft disc computed in the shader (`SPRITE_DISC`).
    disc: bool,
    /// The particle-cells debug view (`DEBUG_CELLS`).
    cells: bool,
    /// The quads come from `cs_particle_corners` (`vs_particle_corners`), not from the
    /// vertex stage's own arithmetic (`vs_particle`).
    corners: bool,
}

impl DrawKey {
    fn of(
        s: &ParticleSystem,
        target: (wgpu::TextureFormat, u32),
        soft: bool,
        cells: bool,
        corners: bool,
    ) -> Self {
        DrawKey {
            format: target.0,
            samples: target.1,
            blend: s.blend,
            soft: soft && s.soft > 0.0,
            disc: s.disc,
            cells,
            corners: corners && !cells,
        }
    }
}

/// Shaders, layouts and pipelines shared by every particle system.
pub struct ParticleRenderer {
    sim_layout: wgpu::BindGroupLayout,
    sort_layout: wgpu::BindGroupLayout,
    draw_layout: wgpu::BindGroupLayout,
    depth_layout: wgpu::BindGroupLayout,
    depth_ms_layout: wgpu::BindGroupLayout,
    clear_grid: wgpu::ComputePipeline,
    count: wgpu::ComputePipeline,
    scan_chunks: wgpu::ComputePipeline,
    scan_totals: wgpu::ComputePipeline,
    scan_finish: wgpu::ComputePipeline,
    scatter: wgpu::ComputePipeline,
    neighbours: wgpu::ComputePipeline,
    /// The update specialised by force set (`ForceSet::constants`), built on first use.
    updates: std::sync::Mutex<HashMap<ForceSet, wgpu::ComputePipeline>>,
    sim_pipeline_layout: wgpu::PipelineLayout,
    sim_shader: wgpu::ShaderModule,
    spawn: wgpu::ComputePipeline,
    sort_keys: wgpu::ComputePipeline,
    sort_step: wgpu::ComputePipeline,
    corners_layout: wgpu::BindGroupLayout,
    corners: wgpu::ComputePipeline,
    /// Whether the main view draws the quads `cs_particle_corners` computed once a frame
    /// (default) rather than computing them in the vertex stage, as other views do.
    pub precomputed_corners: bool,
    draw_shader: wgpu::ShaderModule,
    draw_pipeline_layout: wgpu::PipelineLayout,
    soft_pipeline_layout: wgpu::PipelineLayout,
    soft_ms_pipeline_layout: wgpu::PipelineLayout,
    draws: HashMap<DrawKey, wgpu::RenderPipeline>,
    quads: QuadIndices,
}

fn depth_entry(multisampled: bool) -> wgpu::BindGroupLayoutEntry {
    layout_entry(
        0,
        wgpu::ShaderStages::FRAGMENT,
        wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Depth,
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled,
        },
    )
}

fn storage(
    binding: u32,
    read_only: bool,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayoutEntry {
    layout_entry(binding, visibility, storage_buffer(read_only))
}

fn uniform(
    binding: u32,
    dynamic: bool,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayoutEntry {
    layout_entry(binding, visibility, uniform_buffer(dynamic))
}

impl ParticleRenderer {
    /// Compiles the simulation, sort and draw shaders; `frame_layout` is the renderer's
    /// group 0, `quads` the renderer's shared quad-list index buffer.
    pub fn new(gpu: &GpuContext, frame_layout: &wgpu::BindGroupLayout, quads: QuadIndices) -> Self {
        let device = &gpu.device;
        let cs = wgpu::ShaderStages::COMPUTE;
        let sim_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("particle simulation layout"),
            entries: &[
                storage(0, false, cs),
                uniform(1, false, cs),
                uniform(2, true, cs),
                storage(3, false, cs),
                storage(4, false, cs),
                storage(5, false, cs),
                storage(6, false, cs),
                storage(7, false, cs),
                storage(8, false, cs),
            ],
        });
        let sort_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("particle sort layout"),
            entries: &[
                storage(0, true, cs),
                storage(1, false, cs),
                storage(2, false, cs),
                uniform(3, false, cs),
                uniform(4, true, cs),
            ],
        });
        let vs = wgpu::ShaderStages::VERTEX;
        let draw_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("particle draw layout"),
            entries: &[
                storage(0, true, vs),
                storage(1, true, vs),
                uniform(2, false, vs | wgpu::ShaderStages::FRAGMENT),
                layout_entry(3, wgpu::ShaderStages::FRAGMENT, texture_2d()),
                layout_entry(4, wgpu::ShaderStages::FRAGMENT, filtering_sampler()),
                storage(5, true, vs),
                storage(6, true, vs),
            ],
        });
        // cs_particle_corners reads a system's slots and look, writes its quads.
        let corners_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("particle corners layout"),
            entries: &[
                storage(0, true, cs),
                uniform(2, false, cs),
                storage(7, false, cs),
                storage(8, false, cs),
            ],
        });
        let depth_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("soft particle depth layout"),
            entries: &[depth_entry(false)],
        });
        let depth_ms_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("soft particle multisampled depth layout"),
            entries: &[depth_entry(true)],
        });
        let empty_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("particle empty layout"),
            entries: &[],
        });
        let sim_shader = shaders::module(device, "particle simulation shader", "simulate");
        let sort_shader = shaders::module(device, "particle sort shader", "sort");
        let draw_shader = shaders::module(device, "particle draw shader", "particle");
        let layout = |label: &str, groups: &[Option<&wgpu::BindGroupLayout>]| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: groups,
                immediate_size: 0,
            })
        };
        let sim_pipeline_layout =
            layout("particle simulation pipeline layout", &[Some(&sim_layout)]);
        let corners_pipeline_layout = layout(
            "particle corners pipeline layout",
            &[Some(frame_layout), Some(&corners_layout)],
        );
        let sort_pipeline_layout = layout("particle sort pipeline layout", &[Some(&sort_layout)]);
        let compute =
            |label: &str, pl: &wgpu::PipelineLayout, module: &wgpu::ShaderModule, entry: &str| {
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(label),
                    layout: Some(pl),
                    module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    cache: None,
                })
            };
        let sim = |entry: &str| {
            compute(
                &format!("particle {entry}"),
                &sim_pipeline_layout,
                &sim_shader,
                entry,
            )
        };
        let sort = |entry: &str| {
            compute(
                &format!("particle {entry}"),
                &sort_pipeline_layout,
                &sort_shader,
                entry,
            )
        };
        ParticleRenderer {
            clear_grid: sim("cs_clear_grid"),
            count: sim("cs_count"),
            scan_chunks: sim("cs_scan_chunks"),
            scan_totals: sim("cs_scan_totals"),
            scan_finish: sim("cs_scan_finish"),
            scatter: sim("cs_scatter"),
            neighbours: sim("cs_neighbours"),
            spawn: sim("cs_spawn"),
            updates: Default::default(),
            sort_keys: sort("cs_sort_keys"),
            sort_step: sort("cs_sort_step"),
            corners: compute(
                "particle cs_particle_corners",
                &corners_pipeline_layout,
                &draw_shader,
                "cs_particle_corners",
            ),
            corners_layout,
            precomputed_corners: true,
            draw_pipeline_layout: layout(
                "particle draw pipeline layout",
                &[Some(frame_layout), Some(&draw_layout)],
            ),
            soft_pipeline_layout: layout(
                "soft particle pipeline layout",
                &[Some(frame_layout), Some(&draw_layout), Some(&depth_layout)],
            ),
            soft_ms_pipeline_layout: layout(
                "soft particle multisampled pipeline layout",
                &[
                    Some(frame_layout),
                    Some(&draw_layout),
                    Some(&empty_layout),
                    Some(&depth_ms_layout),
                ],
            ),
            draw_shader,
            sim_layout,
            sort_layout,
            draw_layout,
            depth_layout,
            depth_ms_layout,
            draws: HashMap::new(),
            quads,
            sim_pipeline_layout,
            sim_shader,
        }
    }

    /// The update pipeline for a system's forces (built the first time it is asked for).
    fn update_pipeline(
        &self,
        device: &wgpu::Device,
        system: &ParticleSystem,
    ) -> wgpu::ComputePipeline {
        let set = ForceSet::of(system);
        let mut updates = self
            .updates
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        updates
            .entry(set)
            .or_insert_with(|| {
                let constants = set.constants();
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(&format!("particle update {set:?}")),
                    layout: Some(&self.sim_pipeline_layout),
                    module: &self.sim_shader,
                    entry_point: Some("cs_update"),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        zero_initialize_workgroup_memory: false,
                    },
                    cache: None,
                })
            })
            .clone()
    }

    /// Builds (once) the draw pipelines `systems` need on a target: plain, and soft for the
    /// systems with a fade distance when `soft`; `cells` for the particle-cells debug view;
    /// `main_view`: also those that draw precomputed quads.
    pub fn prepare_draws(
        &mut self,
        device: &wgpu::Device,
        target: (wgpu::TextureFormat, u32),
        systems: &[&GpuParticles],
        (soft, cells, main_view): (bool, bool, bool),
    ) {
        for s in systems {
            for soft in [false, soft] {
                for corners in [false, main_view && s.corners.is_some()] {
                    let key = DrawKey::of(&s.system, target, soft, cells, corners);
                    if !self.draws.contains_key(&key) {
                        let pipeline = self.draw_pipeline(device, key);
                        self.draws.insert(key, pipeline);
                    }
                }
            }
        }
    }

    /// Records `cs_particle_corners` for the visible systems that can draw precomputed
    /// quads, for the view whose frame uniform `frame_group` binds (the main view), when
    /// [`ParticleRenderer::precomputed_corners`] is on.
    pub fn record_corners(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        frame_group: &wgpu::BindGroup,
        systems: &[GpuParticles],
    ) {
        let mut jobs = systems
            .iter()
            .filter(|s| s.system.visible)
            .filter_map(|s| Some((s.corners.as_ref()?, s.system.capacity)))
            .peekable();
        if !self.precomputed_corners || jobs.peek().is_none() {
            return;
        }
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("particle corners pass"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.corners);
        pass.set_bind_group(0, frame_group, &[]);
        for (corners, capacity) in jobs {
            pass.set_bind_group(1, &corners.group, &[]);
            pass.dispatch_workgroups(groups(capacity), 1, 1);
        }
    }

    fn draw_pipeline(&self, device: &wgpu::Device, key: DrawKey) -> wgpu::RenderPipeline {
        let (layout, fs) = match (key.soft, key.samples > 1) {
            (false, _) => (&self.draw_pipeline_layout, "fs_particle"),
            (true, false) => (&self.soft_pipeline_layout, "fs_particle_soft"),
            (true, true) => (&self.soft_ms_pipeline_layout, "fs_particle_soft_ms"),
        };
        let blend = match key.blend {
            // dst + α·src; the target's alpha is kept.
            ParticleBlend::Additive => wgpu::BlendState {
                color: wgpu::BlendComponent {
                    src_factor: wgpu::BlendFactor::SrcAlpha,
                    dst_factor: wgpu::BlendFactor::One,
                    operation: wgpu::BlendOperation::Add,
                },
                alpha: wgpu::BlendComponent {
                    src_factor: wgpu::BlendFactor::Zero,
                    dst_factor: wgpu::BlendFactor::One,
                    operation: wgpu::BlendOperation::Add,
                },
            },
            ParticleBlend::Alpha => wgpu::BlendState::ALPHA_BLENDING,
        };
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        let constants = [
            ("SORTED", flag(key.blend == ParticleBlend::Alpha)),
            ("SPRITE_DISC", flag(key.disc)),
            ("DEBUG_CELLS", flag(key.cells)),
        ];
        let options = wgpu::PipelineCompilationOptions {
            constants: &constants,
            zero_initialize_workgroup_memory: false,
        };
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(&format!("particle draw pipeline {key:?}")),
            layout: Some(layout),
            vertex: wgpu::VertexState {
                module: &self.draw_shader,
                entry_point: Some(if key.corners {
                    "vs_particle_corners"
                } else {
                    "vs_particle"
                }),
                compilation_options: options.clone(),
                buffers: &[],
            },
            // One quad a slot, in an indexed list (`QuadIndices`).
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                ..Default::default()
            },
            depth_stencil: crate::gpu::depth_state(false, wgpu::CompareFunction::Less),
            multisample: crate::gpu::multisample(key.samples),
            fragment: Some(wgpu::FragmentState {
                module: &self.draw_shader,
                entry_point: Some(fs),
                compilation_options: options,
                targets: &[Some(wgpu::ColorTargetState {
                    format: key.format,
                    blend: Some(blend),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
    }

    /// A bind group of the scene depth for soft particles (`depth` must not be the pass's
    /// writable depth attachment: the pass that samples it holds it read-only).
    pub fn depth_group(
        &self,
        gpu: &GpuContext,
        depth: &wgpu::TextureView,
        samples: u32,
    ) -> SoftDepth {
        let layout = if samples > 1 {
            &self.depth_ms_layout
        } else {
            &self.depth_layout
        };
        let group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("soft particle depth bind group"),
            layout,
            entries: &bind_entries(&[(0, wgpu::BindingResource::TextureView(depth))]),
        });
        SoftDepth {
            group,
            multisampled: samples > 1,
        }
    }

    /// Draws the visible `systems` (call [`ParticleRenderer::prepare_draws`] first); with
    /// `soft`, systems with a fade distance sample the scene depth; `cells`: the debug
    /// view; `main_view`: the view [`ParticleRenderer::record_corners`] computed the quads
    /// for.
    pub fn draw_systems(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        target: (wgpu::TextureFormat, u32),
        frame_group: &wgpu::BindGroup,
        systems: &[GpuParticles],
        (soft, cells, main_view): (Option<&SoftDepth>, bool, bool),
    ) {
        for s in systems.iter().filter(|s| s.system.visible) {
            let soft_here = soft.filter(|_| s.system.soft > 0.0);
            let corners = main_view && self.precomputed_corners && s.corners.is_some();
            let key = DrawKey::of(&s.system, target, soft_here.is_some(), cells, corners);
            // prepare() builds every key.
            let Some(pipeline) = crate::gpu::prepared(self.draws.get(&key), "particle draw") else {
                continue;
            };
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, frame_group, &[]);
            pass.set_bind_group(1, &s.draw_group, &[]);
            if let Some(d) = soft_here {
                pass.set_bind_group(if d.multisampled { 3 } else { 2 }, &d.group, &[]);
            }
            self.quads.draw(pass, s.system.capacity);
        }
    }
}

/// The scene depth bound for soft particles.
pub struct SoftDepth {
    group: wgpu::BindGroup,
    multisampled: bool,
}

/// A system's quads as `cs_particle_corners` writes them: four clip positions and one
/// colour a slot (80 bytes), bound for the compute pass in `group`.
struct CornerBuffers {
    clips: wgpu::Buffer,
    colors: wgpu::Buffer,
    group: wgpu::BindGroup,
}

/// Bytes of precomputed quad a slot: four `vec4f` clip positions.
const CORNER_CLIP_BYTES: u64 = 64;

/// The sort's buffers (alpha-blended systems).
struct SortBuffers {
    view: wgpu::Buffer,
    group: wgpu::BindGroup,
    order: wgpu::Buffer,
    padded: u32,
    stages: usize,
}

/// One particle system on the GPU: its slots, grid, sort and draw bindings, and the step
/// it has reached.
pub struct GpuParticles {
    /// The settings it was made from.
    pub system: ParticleSystem,
    particles: wgpu::Buffer,
    steps: wgpu::Buffer,
    sim_group: wgpu::BindGroup,
    draw_group: wgpu::BindGroup,
    sort: Option<SortBuffers>,
    /// Precomputed quads, for systems whose corner buffer fits one storage binding (up to
    /// 2M slots at lavapipe's 128 MiB); larger systems compute them in the vertex stage.
    corners: Option<CornerBuffers>,
    /// The update specialised for this system's forces.
    update: wgpu::ComputePipeline,
    step: u64,
}

impl GpuParticles {
    /// Allocates the system's buffers (every slot empty) and binds `texture` as its sprite.
    pub fn new(
        gpu: &GpuContext,
        renderer: &ParticleRenderer,
        system: &ParticleSystem,
        texture: (&wgpu::TextureView, &wgpu::Sampler),
    ) -> Result<Self> {
        system
            .validate()
            .map_err(|e| Error::InvalidArgument(format!("particles {:?}: {e}", system.name)))?;
        let device = &gpu.device;
        let update = renderer.update_pipeline(device, system);
        let label = &system.name;
        let n = system.capacity as u64;
        let buffer = |what: &str, size: u64, usage: wgpu::BufferUsages| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(&format!("particles {label}: {what}")),
                size: size.max(16),
                usage,
                mapped_at_creation: false,
            })
        };
        let rw = wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST;
        let particles = buffer("slots", n * std::mem::size_of::<Particle>() as u64, rw);
        // The grid exists only with a neighbour rule; otherwise small stand-ins are bound.
        let grid_n = if system.neighbours.is_some() { n } else { 1 };
        let table = if system.neighbours.is_some() {
            table_size(system.capacity) as u64
        } else {
            1
        };
        let cells = buffer("grid cells", grid_n * 4, rw);
        let ranks = buffer("grid ranks", grid_n * 4, rw);
        let counts = buffer("grid counts", table * 4, rw);
        // Bucket starts, then one total per chunk of 64 buckets (the scan's middle level).
        let offsets = buffer(
            "grid offsets",
            (table + table / SCAN_CHUNK as u64 + 1) * 4,
            rw,
        );
        let sorted = buffer("grid order", grid_n * 16, rw);
        let accel = buffer("neighbour accelerations", grid_n * 16, rw);
        let sim_uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("particles {label}: parameters")),
            contents: bytemuck::bytes_of(&sim_params(system)),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let steps = buffer(
            "step records",
            STEP_BATCH * RECORD_STRIDE,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        let step_binding = wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer: &steps,
            offset: 0,
            size: wgpu::BufferSize::new(std::mem::size_of::<StepParams>() as u64),
        });
        let sim_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("particles {label}: simulation bind group")),
            layout: &renderer.sim_layout,
            entries: &bind_entries(&[
                (0, particles.as_entire_binding()),
                (1, sim_uniform.as_entire_binding()),
                (2, step_binding),
                (3, cells.as_entire_binding()),
                (4, ranks.as_entire_binding()),
                (5, counts.as_entire_binding()),
                (6, offsets.as_entire_binding()),
                (7, sorted.as_entire_binding()),
                (8, accel.as_entire_binding()),
            ]),
        });
        let sort = (system.blend == ParticleBlend::Alpha).then(|| {
            let padded = system.capacity.next_power_of_two().max(2);
            let stages = bitonic_stages(padded);
            let mut records = vec![0u8; stages.len().max(1) * RECORD_STRIDE as usize];
            for (i, (k, j)) in stages.iter().enumerate() {
                let at = i * RECORD_STRIDE as usize;
                records[at..at + 8].copy_from_slice(bytemuck::cast_slice(&[*k, *j]));
            }
            let sort_steps = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("particles {label}: sort stages")),
                contents: &records,
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let keys = buffer("sort keys", padded as u64 * 4, rw);
            let order = buffer("back-to-front order", padded as u64 * 4, rw);
            let view = buffer(
                "sort view",
                std::mem::size_of::<SortView>() as u64,
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            );
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(&format!("particles {label}: sort bind group")),
                layout: &renderer.sort_layout,
                entries: &bind_entries(&[
                    (0, particles.as_entire_binding()),
                    (1, keys.as_entire_binding()),
                    (2, order.as_entire_binding()),
                    (3, view.as_entire_binding()),
                    (
                        4,
                        wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                            buffer: &sort_steps,
                            offset: 0,
                            size: wgpu::BufferSize::new(16),
                        }),
                    ),
                ]),
            });
            SortBuffers {
                view,
                group,
                order,
                padded,
                stages: stages.len(),
            }
        });
        let look_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("particles {label}: look")),
            contents: bytemuck::bytes_of(&look(system)),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let order_binding = match &sort {
            Some(s) => s.order.as_entire_binding(),
            None => cells.as_entire_binding(), // not read: the slots are drawn in order
        };
        let binding_limit = device.limits().max_storage_buffer_binding_size;
        let corners = (n * CORNER_CLIP_BYTES <= binding_limit).then(|| {
            let clips = buffer("quad corners", n * CORNER_CLIP_BYTES, rw);
            let colors = buffer("quad colours", n * 16, rw);
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(&format!("particles {label}: corners bind group")),
                layout: &renderer.corners_layout,
                entries: &bind_entries(&[
                    (0, particles.as_entire_binding()),
                    (2, look_buffer.as_entire_binding()),
                    (7, clips.as_entire_binding()),
                    (8, colors.as_entire_binding()),
                ]),
            });
            CornerBuffers {
                clips,
                colors,
                group,
            }
        });
        // Without precomputed quads the corner bindings are not read: stand-ins.
        let (corner_binding, color_binding) = match &corners {
            Some(c) => (c.clips.as_entire_binding(), c.colors.as_entire_binding()),
            None => (accel.as_entire_binding(), accel.as_entire_binding()),
        };
        let draw_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("particles {label}: draw bind group")),
            layout: &renderer.draw_layout,
            entries: &bind_entries(&[
                (0, particles.as_entire_binding()),
                (1, order_binding),
                (2, look_buffer.as_entire_binding()),
                (3, wgpu::BindingResource::TextureView(texture.0)),
                (4, wgpu::BindingResource::Sampler(texture.1)),
                (5, corner_binding),
                (6, color_binding),
            ]),
        });
        Ok(GpuParticles {
            corners,
            system: system.clone(),
            particles,
            steps,
            sim_group,
            draw_group,
            sort,
            update,
            step: 0,
        })
    }

    /// Checks that [`GpuParticles::advance_to`] the step of time `t` stays within
    /// [`super::MAX_SIMULATION_STEPS`] from where the simulation is.
    pub fn check_advance(&self, t: f32) -> crate::Result<()> {
        self.system
            .check_steps(self.step, t)
            .map_err(crate::Error::InvalidArgument)
    }

    /// Runs the simulation to `target` steps: from where it is, or from the start when
    /// `target` is behind (the result depends only on the seed and the step).
    pub fn advance_to(&mut self, gpu: &GpuContext, renderer: &ParticleRenderer, target: u64) {
        let update = &self.update;
        if target < self.step {
            let mut encoder = gpu
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("particle reset encoder"),
                });
            encoder.clear_buffer(&self.particles, 0, None);
            gpu.queue.submit([encoder.finish()]);
            self.step = 0;
        }
        while self.step < target {
            let batch = (target - self.step).min(STEP_BATCH);
            let mut records = vec![0u8; (batch * RECORD_STRIDE) as usize];
            let mut totals = Vec::with_capacity(batch as usize);
            for b in 0..batch {
                let step = self.step + b;
                let e = emission_at(&self.system, step);
                totals.push(e.total);
                let record = StepParams {
                    step: step as u32,
                    cursor: e.cursor,
                    total: e.total,
                    _pad: 0,
                    first: e.first,
                };
                let at = (b * RECORD_STRIDE) as usize;
                records[at..at + std::mem::size_of::<StepParams>()]
                    .copy_from_slice(bytemuck::bytes_of(&record));
            }
            gpu.queue.write_buffer(&self.steps, 0, &records);
            let mut encoder = gpu
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("particle simulation encoder"),
                });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("particle simulation pass"),
                    timestamp_writes: None,
                });
                let n = groups(self.system.capacity);
                let table = table_size(self.system.capacity);
                let (table_groups, chunks) = (groups(table), groups(table / SCAN_CHUNK));
                for b in 0..batch {
                    pass.set_bind_group(0, &self.sim_group, &[(b * RECORD_STRIDE) as u32]);
                    if self.system.neighbours.is_some() {
                        for (pipeline, count) in [
                            (&renderer.clear_grid, table_groups),
                            (&renderer.count, n),
                            (&renderer.scan_chunks, chunks),
                            (&renderer.scan_totals, 1),
                            (&renderer.scan_finish, chunks),
                            (&renderer.scatter, n),
                            (&renderer.neighbours, n),
                        ] {
                            pass.set_pipeline(pipeline);
                            pass.dispatch_workgroups(count, 1, 1);
                        }
                    }
                    pass.set_pipeline(update);
                    pass.dispatch_workgroups(n, 1, 1);
                    if totals[b as usize] > 0 {
                        pass.set_pipeline(&renderer.spawn);
                        pass.dispatch_workgroups(groups(totals[b as usize]), 1, 1);
                    }
                }
            }
            gpu.queue.submit([encoder.finish()]);
            self.step += batch;
        }
    }

    /// Records the back-to-front sort for an eye looking along `forward` (alpha-blended
    /// systems; others have nothing to sort).
    pub fn record_sort(
        &self,
        gpu: &GpuContext,
        renderer: &ParticleRenderer,
        encoder: &mut wgpu::CommandEncoder,
        eye: Vec3,
        forward: Vec3,
    ) {
        let Some(sort) = &self.sort else {
            return;
        };
        let view = SortView {
            eye: eye.extend(0.0).to_array(),
            forward: forward.normalize_or(Vec3::NEG_Z).extend(0.0).to_array(),
            counts: [self.system.capacity, sort.padded, 0, 0],
        };
        gpu.queue
            .write_buffer(&sort.view, 0, bytemuck::bytes_of(&view));
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("particle sort pass"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&renderer.sort_keys);
        pass.set_bind_group(0, &sort.group, &[0]);
        pass.dispatch_workgroups(groups(sort.padded), 1, 1);
        pass.set_pipeline(&renderer.sort_step);
        for stage in 0..sort.stages {
            pass.set_bind_group(0, &sort.group, &[(stage as u64 * RECORD_STRIDE) as u32]);
            pass.dispatch_workgroups(groups(sort.padded / 2), 1, 1);
        }
    }

    /// Reads every slot back.
    pub fn read_particles(&self, gpu: &GpuContext) -> Result<Vec<Particle>> {
        let size = self.system.capacity as u64 * std::mem::size_of::<Particle>() as u64;
        let bytes = crate::gpu::read_buffer(gpu, &self.particles, size)?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }

    /// Copies the slots and the last back-to-front order (alpha-blended systems) into
    /// mappable buffers in `encoder`: what [`GpuParticles::read_particles`] and
    /// [`GpuParticles::read_order`] read, for a caller that maps them later (the page maps
    /// asynchronously). Returns the buffers and how many bytes of each hold the state.
    pub fn copy_state(
        &self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
    ) -> ((wgpu::Buffer, u64), Option<(wgpu::Buffer, u64)>) {
        let size = self.system.capacity as u64 * std::mem::size_of::<Particle>() as u64;
        let slots = crate::gpu::staging_copy(
            gpu,
            encoder,
            (&self.particles, size),
            "particle slots readback",
        );
        let order = self.sort.as_ref().map(|sort| {
            let size = sort.padded as u64 * 4;
            let buffer = crate::gpu::staging_copy(
                gpu,
                encoder,
                (&sort.order, size),
                "particle order readback",
            );
            (buffer, size)
        });
        ((slots, size), order)
    }

    /// Reads the last back-to-front order (slot indices; the padding and dead slots last),
    /// for alpha-blended systems.
    pub fn read_order(&self, gpu: &GpuContext) -> Result<Option<Vec<u32>>> {
        let Some(sort) = &self.sort else {
            return Ok(None);
        };
        let bytes = crate::gpu::read_buffer(gpu, &sort.order, sort.padded as u64 * 4)?;
        Ok(Some(bytemuck::pod_collect_to_vec(&bytes)))
    }

    /// Reads the last precomputed quads back: four clip positions a slot (slot-major) and
    /// one colour a slot; `None` for systems that compute them in the vertex stage.
    pub fn read_corners(&self, gpu: &GpuContext) -> Result<Option<QuadCorners>> {
        let Some(c) = &self.corners else {
            return Ok(None);
        };
        let n = self.system.capacity as u64;
        let clips = crate::gpu::read_buffer(gpu, &c.clips, n * CORNER_CLIP_BYTES)?;
        let colors = crate::gpu::read_buffer(gpu, &c.colors, n * 16)?;
        Ok(Some(QuadCorners {
            clips: bytemuck::pod_collect_to_vec(&clips),
            colors: bytemuck::pod_collect_to_vec(&colors),
        }))
    }
}

/// Precomputed particle quads read back ([`GpuParticles::read_corners`]).
#[derive(Clone, Debug)]
pub struct QuadCorners {
    /// Clip positions, four a slot in `strip_corner` order: (0,0), (1,0), (0,1), (1,1).
    pub clips: Vec<[f32; 4]>,
    /// Colours, one a slot.
    pub colors: Vec<[f32; 4]>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bitonic_stages_cover_every_block_and_distance() {
        assert_eq!(bitonic_stages(4), vec![(2, 1), (4, 2), (4, 1)]);
        assert_eq!(bitonic_stages(1 << 10).len(), 55);
    }

    #[test]
    fn uniform_layouts_match_the_wgsl_sizes() {
        use crate::shaders::layout::assert_sizes;
        use std::mem::size_of;
        assert_sizes(
            "simulate",
            &[
                ("EmitterParams", size_of::<EmitterParams>()),
                ("SimParams", size_of::<SimParams>()),
                ("StepParams", size_of::<StepParams>()),
                ("Particle", size_of::<Particle>()),
            ],
        );
        assert_sizes("sort", &[("SortView", size_of::<SortView>())]);
        assert_sizes("particle", &[("ParticleLook", size_of::<ParticleLook>())]);
    }
}
