//! Billboard pipelines and per-group GPU objects (sprites' are in `sprites.rs`).

use std::collections::HashMap;

use glam::{Vec2, Vec3, Vec4};
use wgpu::util::DeviceExt;

use super::BillboardMode;
use crate::frame::DebugView;
use crate::frame::cards::{CARD_COUNT_FORMAT, CARD_RECORD_FORMAT, CardPass, CardProbe};
use crate::gpu::layout::{
    filtering_sampler, layout_entry, storage_buffer, texture_2d, uniform_buffer,
};
use crate::gpu::{GpuContext, QuadIndices};
use crate::shaders;
use crate::techniques::impostor::{AtlasLayout, ImpostorAtlas};

/// Instanced billboards sharing one texture and one mode.
#[derive(Debug, Clone, PartialEq)]
pub struct BillboardGroup {
    /// Index into the scene's textures (its alpha is used).
    pub texture: usize,
    /// Orientation.
    pub mode: BillboardMode,
    /// World up for the world-oriented modes; the axis of axial ones.
    pub axis: Vec3,
    /// Width and height in world units.
    pub size: Vec2,
    /// Offset of the quad's centre from the instance position, in units of `size`
    /// (`(0, 0.5)` stands a tree on its position).
    pub anchor: Vec2,
    /// Alpha test: fragments with alpha below it are discarded (0 = off).
    pub cutoff: f32,
    /// Alpha blending (drawn after the opaque surfaces, no depth writes); otherwise the
    /// alpha-tested quads write depth like opaque surfaces.
    pub blend: bool,
    /// Quads per instance for [`BillboardMode::CrossedAxial`]: 2 (crossed at 90°) or 3
    /// (plus one across the axis).
    pub quads: u32,
    /// Colour multiplier.
    pub tint: Vec4,
    /// Instance positions.
    pub centres: Vec<Vec3>,
    /// Whether the cards cast their cut-out into shadow maps (techniques.md §12).
    pub cast_shadows: bool,
}

/// A 2D image drawn 1:1 to pixels over the frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sprite {
    /// Index into the scene's textures.
    pub texture: usize,
    /// Top-left pixel.
    pub position: Vec2,
    /// Whole-number magnification (1 = one texel per pixel).
    pub scale: u32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct BillboardParams {
    axis_mode: [f32; 4],
    size: [f32; 4],
    anchor: [f32; 4],
    tint: [f32; 4],
}

/// The image a billboard group shows: a scene texture or an impostor capture.
#[derive(Clone, Copy)]
pub struct BillboardTexture<'a> {
    /// Every mip level.
    pub view: &'a wgpu::TextureView,
    /// Its sampler.
    pub sampler: &'a wgpu::Sampler,
    /// An octahedral impostor atlas the texture holds: `atlas.cells²` views, each instance
    /// showing the one nearest to its direction to the eye (on a quad facing that view's
    /// direction).
    pub atlas: Option<ImpostorAtlas>,
}

/// One billboard group on the GPU.
pub struct GpuBillboards {
    group: wgpu::BindGroup,
    centres: wgpu::Buffer,
    /// The card part each view covers (see [`GpuBillboards::set_card_rects`]).
    card_rects: wgpu::Buffer,
    count: u32,
    quads: u32,
    mode: u32,
    /// An impostor atlas the texture holds (each instance shows its nearest cell).
    atlas: Option<ImpostorAtlas>,
    /// Alpha-blended (drawn in the Blended stage) or alpha-tested (Opaque stage).
    pub blend: bool,
    /// Whether it is drawn into shadow maps.
    pub cast_shadows: bool,
    /// The eye position the instances were last ordered for (blended groups).
    pub sorted_for: Option<Vec3>,
}

impl GpuBillboards {
    /// Trims the cards: `rects[view]` is the part `[x0, y0, x1, y1]` of the card (fractions,
    /// y up) the image of view `view` covers (one view, or one per atlas cell, row by row;
    /// extra entries are dropped). Outside it the image is transparent, so nothing changes
    /// on screen but fewer pixels are rasterised.
    pub fn set_card_rects(&self, gpu: &GpuContext, rects: &[[f32; 4]]) {
        let capacity = (self.card_rects.size() / 16) as usize;
        let rects = &rects[..rects.len().min(capacity)];
        if !rects.is_empty() {
            gpu.queue
                .write_buffer(&self.card_rects, 0, bytemuck::cast_slice(rects));
        }
    }

    /// The pipeline this group draws with under the debug view `debug`.
    fn key(
        &self,
        (format, samples): (wgpu::TextureFormat, u32),
        debug: BillboardDebug,
    ) -> PipelineKey {
        let kind = if self.blend {
            PipelineKind::Blend(self.mode)
        } else {
            PipelineKind::AlphaTest(self.mode)
        };
        let debug = match (debug, self.atlas) {
            (BillboardDebug::AtlasCells, None) => BillboardDebug::Off,
            (d, _) => d,
        };
        PipelineKey {
            format,
            samples,
            kind,
            debug,
            quad_list: self.quads == 1,
            atlas: self.atlas,
        }
    }

    /// The pipeline this group draws a pass of the kind `pass` with, `None` when such a
    /// pass does not show it (a stage of the other blending, a shadow map it does not
    /// cast into).
    fn key_for(&self, pass: &CardPass) -> Option<PipelineKey> {
        match *pass {
            CardPass::Stage { target, blended } => (self.blend == blended).then(|| {
                self.key(
                    (target.format, target.sample_count),
                    BillboardDebug::of(target.debug_view),
                )
            }),
            CardPass::Casters => self.cast_shadows.then(|| PipelineKey {
                kind: PipelineKind::Caster(self.mode),
                ..self.key((crate::gpu::COLOR_FORMAT, 1), BillboardDebug::Off)
            }),
            CardPass::Probe(output) => {
                let format = match output {
                    CardProbe::Record => CARD_RECORD_FORMAT,
                    CardProbe::Count => CARD_COUNT_FORMAT,
                };
                Some(PipelineKey {
                    kind: PipelineKind::Probe(self.mode, self.blend, output),
                    ..self.key((format, 1), BillboardDebug::Off)
                })
            }
        }
    }

    /// Replaces the instances with `centres` (at most as many as the group was made with;
    /// extra ones are dropped).
    pub fn set_centres(&mut self, gpu: &GpuContext, centres: &[Vec3]) {
        let capacity = (self.centres.size() / 16) as usize;
        let packed: Vec<[f32; 4]> = centres
            .iter()
            .take(capacity)
            .map(|c| c.extend(1.0).to_array())
            .collect();
        if !packed.is_empty() {
            gpu.queue
                .write_buffer(&self.centres, 0, bytemuck::cast_slice(&packed));
        }
        self.count = packed.len() as u32;
    }
}

/// Shader, layouts and pipelines for billboards.
pub struct BillboardRenderer {
    shader: wgpu::ShaderModule,
    billboard_layout: wgpu::BindGroupLayout,
    billboard_pipeline_layout: wgpu::PipelineLayout,
    pipelines: HashMap<PipelineKey, wgpu::RenderPipeline>,
    quads: QuadIndices,
}

/// What a billboard pipeline draws; billboards are specialised by mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum PipelineKind {
    AlphaTest(u32),
    Blend(u32),
    /// Depth only, into a shadow map (`vs_billboard_caster`, `fs_billboard_caster`).
    Caster(u32),
    /// The pixel probe's records of the nearest covering fragment (`fs_billboard_probe`;
    /// blended or not), or its count of covering fragments.
    Probe(u32, bool, CardProbe),
}

/// The debug views billboards take part in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum BillboardDebug {
    /// Shaded normally.
    #[default]
    Off,
    /// The basis as colours (`render::DebugView::BillboardBases`).
    Bases,
    /// Impostor atlas groups coloured by the cell each instance shows
    /// (`render::DebugView::ImpostorCells`); other groups are shaded normally.
    AtlasCells,
}

impl BillboardDebug {
    /// What billboards and impostors show under the debug view `view`.
    pub fn of(view: DebugView) -> Self {
        match view {
            DebugView::BillboardBases => BillboardDebug::Bases,
            DebugView::ImpostorCells => BillboardDebug::AtlasCells,
            _ => BillboardDebug::Off,
        }
    }
}

/// Everything a billboard pipeline is specialised by: the target, the kind, the
/// debug view, whether the quads are one indexed quad list (single-quad groups,
/// [`QuadIndices`]) or instances of 6-vertex lists (crossed groups), and the impostor atlas
/// shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct PipelineKey {
    format: wgpu::TextureFormat,
    samples: u32,
    kind: PipelineKind,
    debug: BillboardDebug,
    quad_list: bool,
    atlas: Option<ImpostorAtlas>,
}

fn texture_entries() -> [wgpu::BindGroupLayoutEntry; 2] {
    [
        layout_entry(2, wgpu::ShaderStages::FRAGMENT, texture_2d()),
        layout_entry(3, wgpu::ShaderStages::FRAGMENT, filtering_sampler()),
    ]
}

impl BillboardRenderer {
    /// Creates the shader and layouts; `frame_layout` is the renderer's group 0, `quads` the
    /// renderer's shared quad-list index buffer.
    pub fn new(gpu: &GpuContext, frame_layout: &wgpu::BindGroupLayout, quads: QuadIndices) -> Self {
        let device = &gpu.device;
        let both = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
        let [tex, samp] = texture_entries();
        let billboard_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("billboard layout"),
            entries: &[
                layout_entry(0, wgpu::ShaderStages::VERTEX, storage_buffer(true)),
                layout_entry(1, both, uniform_buffer(false)),
                tex,
                samp,
                layout_entry(5, wgpu::ShaderStages::VERTEX, storage_buffer(true)),
            ],
        });
        let pipeline_layout = |label, layout| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: &[Some(frame_layout), Some(layout)],
                immediate_size: 0,
            })
        };
        BillboardRenderer {
            shader: shaders::module(device, "billboard shader", "billboard"),
            billboard_pipeline_layout: pipeline_layout(
                "billboard pipeline layout",
                &billboard_layout,
            ),
            billboard_layout,
            pipelines: HashMap::new(),
            quads,
        }
    }

    /// Builds (once) the pipelines `groups` need for passes of the kind `pass`.
    pub fn prepare(&mut self, device: &wgpu::Device, groups: &[GpuBillboards], pass: &CardPass) {
        let wanted: Vec<PipelineKey> = groups.iter().filter_map(|g| g.key_for(pass)).collect();
        self.build_missing(device, wanted);
    }

    /// Builds the pipelines of `keys` not built yet.
    fn build_missing(
        &mut self,
        device: &wgpu::Device,
        keys: impl IntoIterator<Item = PipelineKey>,
    ) {
        for key in keys {
            if !self.pipelines.contains_key(&key) {
                let pipeline = self.build(device, key);
                self.pipelines.insert(key, pipeline);
            }
        }
    }

    fn build(&self, device: &wgpu::Device, key: PipelineKey) -> wgpu::RenderPipeline {
        let PipelineKey {
            format,
            samples,
            kind,
            debug,
            quad_list,
            atlas,
        } = key;
        let (vs, fs) = match (kind, debug) {
            (PipelineKind::Caster(_), _) => ("vs_billboard_caster", "fs_billboard_caster"),
            (PipelineKind::Probe(_, _, CardProbe::Record), _) => {
                ("vs_billboard_probe", "fs_billboard_probe")
            }
            (PipelineKind::Probe(_, _, CardProbe::Count), _) => {
                ("vs_billboard_probe", "fs_billboard_count")
            }
            (_, BillboardDebug::Off) => ("vs_billboard", "fs_billboard"),
            (_, BillboardDebug::Bases) => ("vs_billboard_bases", "fs_billboard_bases"),
            (_, BillboardDebug::AtlasCells) => ("vs_impostor_cells", "fs_impostor_cells"),
        };
        let layout = &self.billboard_pipeline_layout;
        let (depth_write, depth_compare, mode) = match kind {
            PipelineKind::AlphaTest(m) => (true, wgpu::CompareFunction::Less, m),
            PipelineKind::Blend(m) => (false, wgpu::CompareFunction::Less, m),
            PipelineKind::Caster(m) => (true, wgpu::CompareFunction::Less, m),
            // Each record pass finds again the fragment at the depth the first one left.
            PipelineKind::Probe(m, _, CardProbe::Record) => {
                (true, wgpu::CompareFunction::LessEqual, m)
            }
            PipelineKind::Probe(m, _, CardProbe::Count) => (false, wgpu::CompareFunction::Less, m),
        };
        let caster = matches!(kind, PipelineKind::Caster(_));
        let blend = match kind {
            PipelineKind::Blend(_) => Some(wgpu::BlendState::ALPHA_BLENDING),
            PipelineKind::Probe(_, _, CardProbe::Count) => {
                let add = wgpu::BlendComponent {
                    src_factor: wgpu::BlendFactor::One,
                    dst_factor: wgpu::BlendFactor::One,
                    operation: wgpu::BlendOperation::Add,
                };
                Some(wgpu::BlendState {
                    color: add,
                    alpha: add,
                })
            }
            _ => None,
        };
        let blended = matches!(kind, PipelineKind::Probe(_, true, _));
        let colour = [Some(wgpu::ColorTargetState {
            format,
            blend,
            write_mask: wgpu::ColorWrites::ALL,
        })];
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        let constants = [
            ("BILLBOARD_MODE", mode as f64),
            ("QUAD_LIST", flag(quad_list)),
            ("ATLAS_CELLS", atlas.map_or(0.0, |a| a.cells as f64)),
            (
                "ATLAS_HEMISPHERE",
                flag(atlas.is_none_or(|a| a.layout == AtlasLayout::Hemisphere)),
            ),
            ("BLENDED", flag(blended)),
        ];
        let options = wgpu::PipelineCompilationOptions {
            constants: &constants,
            zero_initialize_workgroup_memory: false,
        };
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(&format!(
                "{kind:?} pipeline (quad list {quad_list}, {debug:?} view, atlas {atlas:?})"
            )),
            layout: Some(layout),
            vertex: wgpu::VertexState {
                module: &self.shader,
                entry_point: Some(vs),
                compilation_options: options.clone(),
                buffers: &[],
            },
            // Quads are seen from both sides (mirrored views included).
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                ..Default::default()
            },
            depth_stencil: crate::gpu::depth_state(depth_write, depth_compare),
            multisample: crate::gpu::multisample(samples),
            fragment: Some(wgpu::FragmentState {
                module: &self.shader,
                entry_point: Some(fs),
                compilation_options: options,
                targets: if caster { &[] } else { &colour },
            }),
            multiview_mask: None,
            cache: None,
        })
    }

    /// Uploads a billboard group showing `texture` (a scene texture or an impostor capture),
    /// labelled `label`; its `tag` is what the pixel probe's records call it (the scene's
    /// billboard groups are 0.., its impostor groups follow).
    pub fn group(
        &self,
        gpu: &GpuContext,
        g: &BillboardGroup,
        texture: BillboardTexture<'_>,
        (label, tag): (&str, u32),
    ) -> GpuBillboards {
        let centres: Vec<[f32; 4]> = if g.centres.is_empty() {
            vec![[0.0; 4]]
        } else {
            g.centres.iter().map(|c| c.extend(1.0).to_array()).collect()
        };
        let quads = if g.mode == BillboardMode::CrossedAxial {
            g.quads.clamp(2, 3)
        } else {
            1
        };
        let params = BillboardParams {
            axis_mode: g.axis.normalize_or(Vec3::Y).extend(0.0).to_array(),
            size: [g.size.x, g.size.y, g.cutoff, quads as f32],
            anchor: [g.anchor.x, g.anchor.y, tag as f32, 0.0],
            tint: g.tint.to_array(),
        };
        let device = &gpu.device;
        let centres = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{label} centres")),
            contents: bytemuck::cast_slice(&centres),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        });
        let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{label} parameters")),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let views = texture.atlas.map_or(1, |a| (a.cells * a.cells).max(1)) as usize;
        let card_rects = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{label} card rectangles")),
            contents: bytemuck::cast_slice(&vec![[0.0f32, 0.0, 1.0, 1.0]; views]),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("{label} bind group")),
            layout: &self.billboard_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: centres.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(texture.view),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::Sampler(texture.sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: card_rects.as_entire_binding(),
                },
            ],
        });
        GpuBillboards {
            group,
            centres,
            card_rects,
            count: g.centres.len() as u32,
            quads,
            mode: g.mode.shader_mode(),
            atlas: texture.atlas,
            blend: g.blend,
            cast_shadows: g.cast_shadows,
            sorted_for: None,
        }
    }

    /// Draws the cards of `groups` that a pass of the kind `how` shows (call
    /// [`BillboardRenderer::prepare`] first): in a stage, the groups of that stage under its
    /// debug view; into a shadow map, every group that casts, alpha-tested or blended, as
    /// its cut-out shape (techniques.md §12); into the pixel probe, every group, each
    /// fragment saying which group it is of by the tag the group was made with.
    pub fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        frame_group: &wgpu::BindGroup,
        groups: &[GpuBillboards],
        how: &CardPass,
    ) {
        self.draw_keyed(pass, frame_group, groups.iter(), |g| g.key_for(how));
    }

    /// Draws each of `groups` that has instances with the pipeline `key_of` gives it, if it
    /// gives one (prepared beforehand; one missing is reported by [`crate::gpu::prepared`]
    /// and skipped), binding a pipeline only when it changes.
    fn draw_keyed<'g>(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        frame_group: &wgpu::BindGroup,
        groups: impl Iterator<Item = &'g GpuBillboards>,
        key_of: impl Fn(&GpuBillboards) -> Option<PipelineKey>,
    ) {
        let mut bound = None;
        for g in groups.filter(|g| g.count > 0) {
            let Some(key) = key_of(g) else {
                continue;
            };
            if bound != Some(key) {
                let Some(pipeline) = crate::gpu::prepared(self.pipelines.get(&key), "billboard")
                else {
                    continue;
                };
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, frame_group, &[]);
                bound = Some(key);
            }
            pass.set_bind_group(1, &g.group, &[]);
            if key.quad_list {
                self.quads.draw(pass, g.count);
            } else {
                pass.draw(0..6 * g.quads, 0..g.count);
            }
        }
    }
}

#[cfg(test)]
mod layout_tests {
    use super::*;

    #[test]
    fn uniform_sizes_match_naga_layouts_of_the_wgsl_structs() {
        crate::shaders::layout::assert_sizes(
            "billboard",
            &[("BillboardParams", std::mem::size_of::<BillboardParams>())],
        );
    }
}
