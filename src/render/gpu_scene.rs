//! The scene on the GPU: meshes, materials (bind groups per feature set), textures and
//! every technique's GPU state, uploaded once by [`Renderer::prepare`].

use wgpu::util::DeviceExt;

use super::{MaterialUniform, ObjectUniform, Renderer, features, material_features};
use crate::assets::Mesh;
use crate::error::{Error, Result};
use crate::frame::SceneView;
use crate::frame::capture::{CaptureScene, CaptureSurface};
use crate::frame::lighting::LightingScene;
use crate::frame::material::MaterialScene;
use crate::frame::stage::{ErasedPart, SceneInputs, StageReading};
use crate::gpu::{GpuContext, GpuCubeTexture, GpuTexture, RgbaImage};
use crate::scene::{MaterialData, SceneData};
use crate::techniques::billboard::{
    BillboardGroup, BillboardMode, BillboardTexture, GpuBillboards,
};
use crate::techniques::impostor::{GpuImpostor, ImpostorAtlas, ImpostorParts, bounding_sphere};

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
    /// (`ObjectData::instances`, after the impostors' near instances).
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
    pub(super) billboard_groups: Vec<GpuBillboards>,
    pub(super) impostors: Vec<GpuImpostor>,
    pub(super) impostor_billboards: Vec<GpuBillboards>,
    /// What each impostor group's cards are, as a billboard group (their centres: every
    /// instance; each frame draws the far ones).
    pub(super) impostor_cards: Vec<BillboardGroup>,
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

    /// Captures made so far by impostor group `group`.
    pub fn impostor_captures(&self, group: usize) -> Option<u64> {
        self.impostors.get(group).map(|i| i.state.captures)
    }

    /// Reads back the current capture of impostor group `group`.
    pub fn read_impostor(&self, gpu: &GpuContext, group: usize) -> Result<RgbaImage> {
        self.read_impostor_level(gpu, group, 0)?
            .ok_or_else(|| Error::Device("an impostor capture without level 0".into()))
    }

    /// Reads back mip level `level` of impostor group `group`'s capture (`None` past its
    /// last level).
    pub fn read_impostor_level(
        &self,
        gpu: &GpuContext,
        group: usize,
        level: u32,
    ) -> Result<Option<RgbaImage>> {
        let i = self
            .impostors
            .get(group)
            .ok_or_else(|| Error::InvalidArgument(format!("no impostor group {group}")))?;
        if level >= i.target.texture.mip_level_count() {
            return Ok(None);
        }
        let side = (i.side() >> level).max(1);
        crate::gpu::readback_texture_level(gpu, &i.target.texture, (level, 0), side, side).map(Some)
    }
}

/// What a material's group takes from beyond its own data: the scene, and the material
/// inputs' parts (`frame::material`), which bind what they derived for scene material
/// `source` (a probe's or mirror's material is made from its object's).
pub(super) struct DerivedInputs<'a> {
    pub(super) data: &'a SceneData,
    pub(super) parts: &'a [Box<dyn std::any::Any>],
    pub(super) source: usize,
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

    /// Uploads a scene.
    pub fn prepare(&self, data: SceneData) -> Result<GpuScene> {
        check_references(&data)?;
        let gpu = &self.gpu;
        let textures = data
            .textures
            .iter()
            .map(|t| GpuTexture::new(gpu, &t.image, &t.sampler, &format!("texture {}", t.name)))
            .collect::<Result<Vec<_>>>()?;
        let environment = match &data.environment {
            Some(env) => Some(GpuCubeTexture::new(
                gpu,
                &env.cube.faces,
                "environment cube",
            )?),
            None => None,
        };
        let env_cube = environment.as_ref().unwrap_or(&self.black_cube);
        let env_cube = (&env_cube.view, &env_cube.sampler);
        let env_image = |m: &MaterialData| {
            let t = m
                .env_image
                .and_then(|i| textures.get(i))
                .unwrap_or(&self.white);
            (&t.view, &t.sampler)
        };
        // What the material inputs derive from the textures (splat layer arrays, slope
        // maps), before any material's group is made.
        let material_scene = MaterialScene {
            gpu,
            data: &data,
            textures: &textures,
        };
        let material_parts = self
            .material_inputs
            .iter()
            .map(|m| m.upload(&material_scene))
            .collect::<Result<Vec<_>>>()?;
        let derived = |source| DerivedInputs {
            data: &data,
            parts: &material_parts,
            source,
        };
        let mut materials = data
            .materials
            .iter()
            .enumerate()
            .map(|(mi, m)| self.material(m, &textures, env_cube, env_image(m), &derived(mi)))
            .collect::<Vec<_>>();
        let mut object_materials: Vec<usize> = data.objects.iter().map(|o| o.material).collect();
        // The object captures (probes, mirrors): each one's objects drawn with the surface
        // it describes, in registry order (an object with two is drawn with the last).
        let capture_scene = CaptureScene {
            gpu,
            data: &data,
            frame_layout: &self.layouts.frame,
        };
        let capture_parts = self
            .captures
            .iter()
            .map(|c| c.upload(&capture_scene))
            .collect::<Result<Vec<_>>>()?;
        let mut capture_materials = Vec::new();
        for (capture, part) in self.captures.iter().zip(&capture_parts) {
            let surfaces = part
                .as_ref()
                .map(|p| capture.surfaces(&**p, &data))
                .unwrap_or_default();
            let mut indices = Vec::new();
            for surface in &surfaces {
                let inputs = (
                    &textures[..],
                    env_cube,
                    &derived(surface_source(&data, surface)),
                );
                materials.push(self.capture_material(surface, inputs));
                object_materials[surface.object] = materials.len() - 1;
                indices.push(materials.len() - 1);
            }
            capture_materials.push(indices);
        }
        let meshes = data
            .meshes
            .iter()
            .enumerate()
            .map(|(i, m)| GpuMesh::new(gpu, m, &format!("mesh {i}")))
            .collect::<Result<Vec<_>>>()?;
        let main_view = SceneView::new(gpu, &self.layouts.frame, "main view");
        let mut impostors = Vec::new();
        let mut impostor_billboards = Vec::new();
        let mut impostor_cards = Vec::new();
        for (k, g) in data.impostors.iter().enumerate() {
            let o = &data.objects[g.object];
            let (centre, radius) = bounding_sphere(&data.meshes[o.mesh], o.model_matrix(0.0));
            let offset = centre - o.position;
            let label = format!("impostor {k} ({})", o.name);
            // At most MAX_ATLAS_SIDE texels a side (what scene files may ask for), whatever
            // the caller built (the viewer's atlas control, say).
            let mut settings = g.settings;
            settings.atlas = settings.atlas.map(|a| ImpostorAtlas {
                cells: a.cells.clamp(2, 16),
                ..a
            });
            let cells = settings.atlas.map_or(1, |a| a.cells);
            let side = gpu
                .max_texture_side()
                .min(crate::techniques::impostor::MAX_ATLAS_SIDE);
            let cell = settings.resolution.clamp(8, (side / cells).max(8));
            let imp = GpuImpostor::new(
                gpu,
                ImpostorParts {
                    object: g.object,
                    settings,
                    cell,
                    cells,
                    offset,
                    radius,
                    positions: g.centres.clone(),
                    near_distance: g.near_distance,
                },
                &self.layouts.frame,
                &label,
            );
            let quads = BillboardGroup {
                texture: 0,
                mode: BillboardMode::Viewpoint,
                axis: glam::Vec3::Y,
                size: glam::Vec2::splat(2.0 * radius),
                anchor: glam::Vec2::ZERO,
                cutoff: 0.5,
                blend: false,
                quads: 1,
                tint: glam::Vec4::ONE,
                centres: g.centres.iter().map(|c| *c + offset).collect(),
                // The cards stand for the model: they cast when it does.
                cast_shadows: o.cast_shadows,
            };
            let texture = BillboardTexture {
                view: &imp.target.sampled,
                sampler: &imp.target.sampler,
                atlas: settings.atlas,
            };
            let tag = (data.billboards.len() + k) as u32;
            impostor_billboards.push(self.billboards.group(gpu, &quads, texture, (&label, tag)));
            impostor_cards.push(quads);
            impostors.push(imp);
        }
        let billboard_groups = data
            .billboards
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let t = &textures[g.texture];
                let texture = BillboardTexture {
                    view: &t.view,
                    sampler: &t.sampler,
                    atlas: None,
                };
                let label = format!("billboards {i}");
                self.billboards.group(gpu, g, texture, (&label, i as u32))
            })
            .collect();
        // Room after the scene's objects for impostor instances drawn as real meshes.
        let mut object_count = data.objects.len();
        for imp in &mut impostors {
            imp.near_base = object_count as u32;
            if imp.near_distance > 0.0 {
                object_count += imp.positions.len();
            }
        }
        // Then room for objects drawn once per instance.
        let object_entries: Vec<std::ops::Range<u32>> = data
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| {
                if o.instances.is_empty() {
                    return i as u32..i as u32 + 1;
                }
                let base = object_count as u32;
                object_count += o.instances.len();
                base..object_count as u32
            })
            .collect();
        let object_count = object_count.max(1);
        // Group 3, what lights a surface beyond the frame uniform: every lighting input's
        // entries (the shadow maps, the environment's light, the split-sum table).
        let lighting_scene = LightingScene {
            gpu,
            data: &data,
            environment: environment.as_ref(),
            frame_layout: &self.layouts.frame,
        };
        let lighting_parts = self
            .lighting
            .iter()
            .map(|l| l.upload(&lighting_scene))
            .collect::<Result<Vec<_>>>()?;
        let lighting_code = self
            .lighting
            .iter()
            .zip(&lighting_parts)
            .fold(0, |code, (l, p)| code | l.lighting_code(&**p));
        let lighting_entries: Vec<wgpu::BindGroupEntry> = self
            .lighting
            .iter()
            .zip(&lighting_parts)
            .flat_map(|(l, p)| l.entries(&**p))
            .collect();
        let lighting_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("lighting bind group (the lighting inputs' entries)"),
            layout: &self.layouts.lighting,
            entries: &lighting_entries,
        });
        let inputs = SceneInputs {
            gpu,
            data: &data,
            environment: environment.as_ref(),
            textures: &textures,
            lighting_group: &lighting_group,
        };
        let stage_parts = self
            .stages
            .iter()
            .map(|s| s.upload(&inputs))
            .collect::<Result<Vec<_>>>()?;
        let object_buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("object transforms"),
            size: (object_count * std::mem::size_of::<ObjectUniform>()) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let object_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("object bind group"),
            layout: &self.layouts.objects,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: object_buffer.as_entire_binding(),
            }],
        });
        gpu.check_validation()?;
        Ok(GpuScene {
            data,
            meshes,
            materials,
            textures,
            material_parts,
            environment,
            stage_parts,
            main_view,
            object_buffer,
            object_group,
            object_materials,
            instances_written_for: vec![None; object_entries.len()],
            lighting_parts,
            lighting_code,
            lighting_group,
            object_entries,
            capture_parts,
            capture_materials,
            billboard_groups,
            impostors,
            impostor_billboards,
            impostor_cards,
            blended_order: Vec::new(),
        })
    }

    /// The bind group of material `m`, reflecting `env_cube` and with `env_image` as its
    /// sphere map / mirror image.
    pub(super) fn material(
        &self,
        m: &MaterialData,
        textures: &[GpuTexture],
        env_cube: (&wgpu::TextureView, &wgpu::Sampler),
        env_image: (&wgpu::TextureView, &wgpu::Sampler),
        inputs: &DerivedInputs,
    ) -> GpuMaterial {
        let gpu = &self.gpu;
        let texture = m
            .texture
            .and_then(|i| textures.get(i))
            .unwrap_or(&self.white);
        let d = &m.detail;
        let height = d
            .height_map
            .and_then(|i| textures.get(i))
            .unwrap_or(&self.zero_height);
        let normal = d
            .normal_map
            .and_then(|n| textures.get(n.texture))
            .unwrap_or(&self.flat_normal);
        let control = d
            .splat
            .and_then(|sp| textures.get(sp.control))
            .unwrap_or(&self.white);
        let emissive = m
            .emissive_texture
            .and_then(|i| textures.get(i))
            .unwrap_or(&self.white);
        let occlusion = m
            .occlusion
            .and_then(|(i, _)| textures.get(i))
            .unwrap_or(&self.white);
        let metal_rough = m
            .metallic_roughness
            .and_then(|mr| mr.texture)
            .and_then(|i| textures.get(i))
            .unwrap_or(&self.white);
        let height_size = d
            .height_map
            .and_then(|i| inputs.data.textures.get(i))
            .map(|t| (t.image.width, t.image.height));
        let uniform = MaterialUniform::new(m, height_size);
        let buffer = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("material {} uniform", m.name)),
                contents: bytemuck::bytes_of(&uniform),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        // The core's bindings (see `Layouts::new` and `lit.wgsl`): the uniform at 0, then
        // each texture at its binding and its sampler at the next; then the material
        // inputs' (13-16).
        fn pair(t: &GpuTexture) -> (&wgpu::TextureView, &wgpu::Sampler) {
            (&t.view, &t.sampler)
        }
        let textures_at = [
            (1, pair(texture)),
            (3, env_cube),
            (5, env_image),
            (7, pair(height)),
            (9, pair(normal)),
            (11, pair(control)),
            (17, pair(emissive)),
            (19, pair(occlusion)),
            (21, pair(metal_rough)),
        ];
        let derived = self
            .material_inputs
            .iter()
            .zip(inputs.parts)
            .flat_map(|(input, part)| input.entries(&**part, inputs.data, inputs.source));
        let entries: Vec<wgpu::BindGroupEntry> = std::iter::once(wgpu::BindGroupEntry {
            binding: 0,
            resource: buffer.as_entire_binding(),
        })
        .chain(
            textures_at
                .into_iter()
                .flat_map(|(binding, (view, sampler))| {
                    [
                        wgpu::BindGroupEntry {
                            binding,
                            resource: wgpu::BindingResource::TextureView(view),
                        },
                        wgpu::BindGroupEntry {
                            binding: binding + 1,
                            resource: wgpu::BindingResource::Sampler(sampler),
                        },
                    ]
                }),
        )
        .chain(derived)
        .collect();
        let bind_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("material {} bind group", m.name)),
            layout: &self.layouts.material,
            entries: &entries,
        });
        GpuMaterial {
            bind_group,
            blended: m.blended(),
            features: material_features(m),
            uniform,
        }
    }

    /// The material of a capture's surface: the surface's material with the capture's
    /// images bound in place of the environment cube and image it replaces (the scene's and
    /// the material's otherwise).
    fn capture_material(
        &self,
        surface: &CaptureSurface,
        (textures, env_cube, inputs): (
            &[GpuTexture],
            (&wgpu::TextureView, &wgpu::Sampler),
            &DerivedInputs,
        ),
    ) -> GpuMaterial {
        let env_image = surface.env_image.unwrap_or_else(|| {
            let t = surface
                .material
                .env_image
                .and_then(|i| textures.get(i))
                .unwrap_or(&self.white);
            (&t.view, &t.sampler)
        });
        let cube = surface.env_cube.unwrap_or(env_cube);
        let mut material = self.material(&surface.material, textures, cube, env_image, inputs);
        if surface.prefiltered {
            material.features |= features::PROBE_LIGHT;
        }
        material
    }

    /// Makes capture `k`'s surfaces' materials again (its images were remade: a mirror's
    /// target at the main view's new size).
    pub(super) fn rebuild_capture_surfaces(&self, scene: &mut GpuScene, k: usize) {
        let (Some(capture), Some(Some(part))) = (self.captures.get(k), scene.capture_parts.get(k))
        else {
            return;
        };
        let env_cube = scene.environment.as_ref().unwrap_or(&self.black_cube);
        let rebuilt: Vec<GpuMaterial> = capture
            .surfaces(&**part, &scene.data)
            .iter()
            .map(|surface| {
                let inputs = DerivedInputs {
                    data: &scene.data,
                    parts: &scene.material_parts,
                    source: surface_source(&scene.data, surface),
                };
                self.capture_material(
                    surface,
                    (
                        &scene.textures,
                        (&env_cube.view, &env_cube.sampler),
                        &inputs,
                    ),
                )
            })
            .collect();
        let indices = scene.capture_materials.get(k).cloned().unwrap_or_default();
        for (i, material) in indices.into_iter().zip(rebuilt) {
            if let Some(slot) = scene.materials.get_mut(i) {
                *slot = material;
            }
        }
    }
}

/// The scene material a capture's surface is made from (its object's), whose derived
/// inputs (splat layers, slope maps) it binds.
fn surface_source(data: &SceneData, surface: &CaptureSurface) -> usize {
    data.objects.get(surface.object).map_or(0, |o| o.material)
}

/// Checks that every index in `data` points at something (scene files are checked when
/// parsed; this guards scenes built in code).
pub(super) fn check_references(data: &SceneData) -> Result<()> {
    let textures = data.textures.len();
    for m in &data.materials {
        let d = &m.detail;
        let mut used: Vec<usize> = [
            m.texture,
            m.env_image,
            d.height_map,
            d.normal_map.map(|n| n.texture),
            m.emissive_texture,
            m.occlusion.map(|o| o.0),
            m.metallic_roughness.and_then(|mr| mr.texture),
        ]
        .into_iter()
        .flatten()
        .collect();
        if let Some(sp) = d.splat {
            used.push(sp.control);
            used.extend(sp.layers);
        }
        if let Some(&bad) = used.iter().find(|&&i| i >= textures) {
            return Err(Error::InvalidArgument(format!(
                "material {} refers to texture {bad}, but the scene has {textures}",
                m.name
            )));
        }
    }
    let billboard_textures = data.billboards.iter().map(|b| b.texture);
    let sprite_textures = data.sprites.iter().map(|sp| sp.texture);
    if let Some(bad) = billboard_textures
        .chain(sprite_textures)
        .find(|&i| i >= textures)
    {
        return Err(Error::InvalidArgument(format!(
            "a billboard group or sprite refers to texture {bad}, but the scene has {textures}"
        )));
    }
    if let Some(p) = data.particles.iter().find(|p| p.texture >= textures) {
        return Err(Error::InvalidArgument(format!(
            "particle system {:?} refers to texture {}, but the scene has {textures}",
            p.name, p.texture
        )));
    }
    if let Some(g) = data
        .impostors
        .iter()
        .find(|g| g.object >= data.objects.len())
    {
        return Err(Error::InvalidArgument(format!(
            "an impostor group captures object {}, but the scene has {}",
            g.object,
            data.objects.len()
        )));
    }
    for o in &data.objects {
        if o.mesh >= data.meshes.len() || o.material >= data.materials.len() {
            return Err(Error::InvalidArgument(format!(
                "object {} refers to a mesh or material that does not exist",
                o.name
            )));
        }
    }
    Ok(())
}
