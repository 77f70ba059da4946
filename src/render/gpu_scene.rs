//! The scene on the GPU: meshes, materials (bind groups per feature set), textures and
//! every technique's GPU state, uploaded once by [`Renderer::prepare`] (`upload.rs`).

use wgpu::util::DeviceExt;

use super::{MaterialUniform, Renderer};
use crate::assets::Mesh;
use crate::error::{Error, Result};
use crate::frame::SceneView;
use crate::frame::stage::{ErasedPart, StageReading};
use crate::gpu::{GpuContext, GpuCubeTexture, GpuTexture};
use crate::scene::SceneData;

/// A mesh on the GPU.
pub struct GpuMesh {
    pub(super) vertices: wgpu::Buffer,
    pub(super) indices: wgpu::Buffer,
    pub(super) index_count: u32,
    /// The centre of its bounds (blended draws are sorted by its distance to the eye).
    pub(super) centre: glam::Vec3,
    /// The second vertex stream (`COLOR_0`, `TEXCOORD_1`), for meshes that have one.
    pub(super) extra: Option<wgpu::Buffer>,
}

impl GpuMesh {
    /// Uploads `mesh` (which must pass [`Mesh::validate`]).
    pub fn new(gpu: &GpuContext, mesh: &Mesh, label: &str) -> Result<Self> {
        mesh.validate()
            .map_err(|e| Error::InvalidArgument(format!("mesh {label}: {e}")))?;
        let vertices = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("{label} vertices")),
                contents: bytemuck::cast_slice(&mesh.vertices),
                usage: wgpu::BufferUsages::VERTEX,
            });
        let indices = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("{label} indices")),
                contents: bytemuck::cast_slice(&mesh.indices),
                usage: wgpu::BufferUsages::INDEX,
            });
        let (lo, hi) = mesh.bounds();
        let extra = (!mesh.extra.is_empty()).then(|| {
            gpu.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(&format!("{label} colours and second UVs")),
                    contents: bytemuck::cast_slice(&mesh.extra),
                    usage: wgpu::BufferUsages::VERTEX,
                })
        });
        Ok(GpuMesh {
            extra,
            vertices,
            indices,
            index_count: mesh.indices.len() as u32,
            centre: (lo + hi) * 0.5,
        })
    }
}

pub(super) struct GpuMaterial {
    pub(super) bind_group: wgpu::BindGroup,
    pub(super) blended: bool,
    /// Its shader features (lights and clipping are added per pass).
    pub(super) features: u64,
    /// Its uniform as uploaded (a pixel probe's CPU chain reads what the shader read).
    pub(super) uniform: MaterialUniform,
}

/// A scene uploaded to the GPU.
pub struct GpuScene {
    /// The CPU description it was made from (animation reads it every frame).
    pub data: SceneData,
    pub(super) meshes: Vec<GpuMesh>,
    pub(super) materials: Vec<GpuMaterial>,
    pub(super) textures: Vec<GpuTexture>,
    /// Each material input's part (`Renderer::material_inputs`' order): the splat layer
    /// arrays, the slope maps.
    pub(super) material_parts: Vec<Box<dyn std::any::Any>>,
    pub(super) environment: Option<GpuCubeTexture>,
    /// Each stage participant's part (`Renderer::stages`, in its order), `None` where the
    /// scene does not use it.
    pub(super) stage_parts: Vec<Option<ErasedPart>>,
    pub(super) main_view: SceneView,
    pub(super) object_buffer: wgpu::Buffer,
    pub(super) object_group: wgpu::BindGroup,
    /// The material bind group each object draws with in the main view (probes and
    /// mirrors get their own; captures use `ObjectData::material`).
    pub(super) object_materials: Vec<usize>,
    /// The object-buffer entries each object draws: its own, or its instances'
    /// (`ObjectData::instances`, after the entries the card techniques reserve).
    pub(super) object_entries: Vec<std::ops::Range<u32>>,
    /// The model matrix each instanced object's entries were last written for (they are
    /// rewritten only when it changes).
    pub(super) instances_written_for: Vec<Option<glam::Mat4>>,
    /// Each lighting input's part (`Renderer::lighting`'s order): the shadow maps, the
    /// environment's light.
    pub(super) lighting_parts: Vec<Box<dyn std::any::Any>>,
    /// The lighting inputs' codes together (`SurfacePipelineKey::shadow_lights`), fixed
    /// when the parts are made.
    pub(super) lighting_code: u32,
    /// Group 3 of the surface pipelines (`Layouts::lighting`).
    pub(super) lighting_group: wgpu::BindGroup,
    /// Each object capture's part (`Renderer::captures`' order), `None` where no object of
    /// the scene asks for it.
    pub(super) capture_parts: Vec<Option<Box<dyn std::any::Any>>>,
    /// The materials (in `materials`) of each capture's surfaces, in the order of its
    /// `surfaces`.
    pub(super) capture_materials: Vec<Vec<usize>>,
    /// Each card technique's part (`Renderer::cards`' order), `None` where the scene has
    /// none of its cards.
    pub(super) card_parts: Vec<Option<Box<dyn std::any::Any>>>,
    /// The probe tags each card technique's part uses (`frame::cards::CardSlots`).
    pub(super) card_tags: Vec<std::ops::Range<u32>>,
    /// The objects the card techniques draw as real meshes this frame (set each frame by
    /// `Renderer::render` once the cards are arranged).
    pub(super) card_meshes: Vec<crate::frame::cards::CardMeshes>,
    /// The objects with blended materials, farthest from the main camera first (set each
    /// frame by `Renderer::render`; captures draw them in the same order).
    pub(super) blended_order: Vec<usize>,
}

impl GpuScene {
    /// The part of type `P` of an object capture (`frame::capture`), when the scene has one:
    /// how a technique's own calls and tests reach its probes or mirrors without the core
    /// naming them.
    pub fn capture_part<P: 'static>(&self) -> Option<&P> {
        self.capture_parts
            .iter()
            .flatten()
            .find_map(|p| p.downcast_ref::<P>())
    }

    /// [`GpuScene::capture_part`], mutable (a refresh asked of a probe).
    pub fn capture_part_mut<P: 'static>(&mut self) -> Option<&mut P> {
        self.capture_parts
            .iter_mut()
            .flatten()
            .find_map(|p| p.downcast_mut::<P>())
    }

    /// The lighting inputs' codes together, the surface pipelines' `SHADOW_LIGHTS`
    /// (`frame::lighting::light_code`; 0 when no light looks anything up).
    pub fn lighting_code(&self) -> u32 {
        self.lighting_code
    }

    /// The part of type `P` of a lighting input (`frame::lighting`), when one made it: how a
    /// technique's own calls and tests reach it (the shadow maps drawn so far) without the
    /// core naming it.
    pub fn lighting_part<P: 'static>(&self) -> Option<&P> {
        self.lighting_parts
            .iter()
            .find_map(|p| p.downcast_ref::<P>())
    }

    /// The part of type `P` of a card technique (`frame::cards`), when the scene has one:
    /// how a technique's own calls and tests reach its groups (an impostor's captures)
    /// without the core naming them.
    pub fn card_part<P: 'static>(&self) -> Option<&P> {
        self.card_parts
            .iter()
            .flatten()
            .find_map(|p| p.downcast_ref::<P>())
    }

    /// The card technique's part a pixel probe's card tag names
    /// (`frame::cards::card_record::IDS`), and the group's place among that part's.
    pub fn card_part_of_tag(&self, tag: usize) -> Option<(&dyn std::any::Any, usize)> {
        let tag = u32::try_from(tag).ok()?;
        self.card_tags
            .iter()
            .zip(&self.card_parts)
            .find(|(tags, _)| tags.contains(&tag))
            .and_then(|(tags, part)| Some((&**part.as_ref()?, (tag - tags.start) as usize)))
    }
}

impl Renderer {
    /// Fits a frame's request to this adapter: removes from `data` (and from `msaa`) what
    /// the adapter cannot run and returns one sentence for each (none on Vulkan, Metal,
    /// DX12 and WebGPU). A caller that may not drop them refuses the scene with these.
    ///
    /// Each stage participant removes what it cannot run (`StageParticipant::fit_to_adapter`:
    /// on wgpu's GL backend, the lens flare and soft particles). And on wgpu's GL backend
    /// a 4× MSAA render resolves to a blank (white) image on Mesa's llvmpipe GL, even for
    /// a frame that is only cleared; single-sampled frames match Vulkan's (tests/golden.rs).
    pub fn fit_to_adapter(&self, data: &mut SceneData, msaa: &mut bool) -> Vec<String> {
        let backend = self.gpu.adapter.get_info().backend;
        let mut missing: Vec<String> = self
            .stages
            .iter()
            .filter_map(|s| s.fit_to_adapter(data, backend))
            .collect();
        if backend != wgpu::Backend::Gl {
            return missing;
        }
        if !crate::gpu::msaa_resolves(&self.gpu) && std::mem::replace(msaa, false) {
            missing.push(crate::gpu::MSAA_BLANK_ON_GL.to_string());
        }
        missing
    }

    /// The stage participants' readings of `scene` (`frame::stage::StageReading`), in the
    /// participants' order.
    pub(super) fn stage_readings<'a>(&self, scene: &'a GpuScene) -> Vec<StageReading<'a>> {
        self.stages
            .iter()
            .zip(&scene.stage_parts)
            .filter_map(|(s, part)| part.as_ref().map(|p| s.readings(&**p)))
            .flatten()
            .collect()
    }

    /// The ids of the stage participants (`techniques::registry::stage_participants`), in
    /// their order.
    pub fn stage_participant_ids(&self) -> Vec<&'static str> {
        self.stages.iter().map(|s| s.place().id).collect()
    }

    /// The ids of the card techniques (`techniques::registry::card_techniques`), in order.
    pub fn card_technique_ids(&self) -> Vec<&'static str> {
        self.cards.iter().map(|c| c.id()).collect()
    }

    /// The id of the frame output (`techniques::registry::frame_output`).
    pub fn frame_output_id(&self) -> &'static str {
        self.output.id()
    }

    /// Whether the frame output takes `scene`'s frames under the current debug view
    /// (otherwise the main view draws into the target directly).
    pub fn frame_output_takes(&self, scene: &GpuScene) -> bool {
        self.output.takes(&scene.data, self.debug_view)
    }

    /// The ids of the stage participants `scene` uses (those that made a part for it).
    pub fn stage_participants_used(&self, scene: &GpuScene) -> Vec<&'static str> {
        self.stages
            .iter()
            .zip(&scene.stage_parts)
            .filter(|(_, part)| part.is_some())
            .map(|(s, _)| s.place().id)
            .collect()
    }

    /// The ids of the object captures `scene` uses (those that made a part for it).
    pub fn object_captures_used(&self, scene: &GpuScene) -> Vec<&'static str> {
        self.captures
            .iter()
            .zip(&scene.capture_parts)
            .filter(|(_, part)| part.is_some())
            .map(|(c, _)| c.id())
            .collect()
    }

    /// The ids of the card techniques `scene` uses (those that made a part for it).
    pub fn card_techniques_used(&self, scene: &GpuScene) -> Vec<&'static str> {
        self.cards_of(scene).map(|(c, _)| c.id()).collect()
    }

    /// The ids of the stage participants the last frame's main view drew (those whose
    /// `update` said so).
    pub fn stage_participants_drawn_last_frame(&self) -> Vec<&'static str> {
        self.stages
            .iter()
            .zip(&self.stages_drawn_last)
            .filter(|(_, drawn)| **drawn)
            .map(|(s, _)| s.place().id)
            .collect()
    }

    /// Reads back the stage reading `name` of `scene` as the last frame left it (the lens
    /// flare's `VISIBILITY_READING`, say), when the scene has it.
    pub fn read_stage_reading(&self, scene: &GpuScene, name: &str) -> Option<Result<f32>> {
        let readings = self.stage_readings(scene);
        let reading = readings.iter().find(|r| r.name == name)?;
        let readback = self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("stage reading readback"),
            size: 4,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("stage reading copy"),
            });
        encoder.copy_buffer_to_buffer(reading.buffer, 0, &readback, 0, 4);
        self.gpu.queue.submit([encoder.finish()]);
        Some(crate::gpu::map_read(&self.gpu, &readback).map(|bytes| {
            let word: [u8; 4] = std::array::from_fn(|i| bytes.get(i).copied().unwrap_or(0));
            f32::from_le_bytes(word)
        }))
    }
}
