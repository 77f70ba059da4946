//! Uploading a scene: [`Renderer::prepare`] turns a [`SceneData`] into a [`GpuScene`] (its
//! textures, materials, the techniques' parts, the cards and the object buffer), after
//! [`check_references`] has refused any index that points at nothing.

use wgpu::util::DeviceExt;

use super::gpu_scene::{GpuMaterial, GpuMesh, GpuScene};
use super::{MaterialUniform, ObjectUniform, Renderer, features, material_features};
use crate::error::{Error, Result};
use crate::frame::SceneView;
use crate::frame::capture::{CaptureScene, CaptureSurface};
use crate::frame::cards::CardSlots;
use crate::frame::lighting::LightingScene;
use crate::frame::material::{MaterialScene, Sampled, sampled_entries};
use crate::frame::stage::SceneInputs;
use crate::gpu::{GpuCubeTexture, GpuTexture};
use crate::scene::{MaterialData, SceneData};

/// What a material's group takes from beyond its own data: the scene, and the material
/// inputs' parts (`frame::material`), which bind what they derived for scene material
/// `source` (a probe's or mirror's material is made from its object's).
pub(super) struct DerivedInputs<'a> {
    pub(super) data: &'a SceneData,
    pub(super) parts: &'a [Box<dyn std::any::Any>],
    pub(super) source: usize,
}

impl Renderer {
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
        let SceneMaterials {
            materials,
            object_materials,
            material_parts,
            capture_parts,
            capture_materials,
        } = self.upload_materials(&data, &textures, environment.as_ref())?;
        let meshes = data
            .meshes
            .iter()
            .enumerate()
            .map(|(i, m)| GpuMesh::new(gpu, m, &format!("mesh {i}")))
            .collect::<Result<Vec<_>>>()?;
        let main_view = SceneView::new(gpu, &self.layouts.frame, "main view");
        let SceneLighting {
            parts: lighting_parts,
            code: lighting_code,
            group: lighting_group,
        } = self.upload_lighting(&data, environment.as_ref())?;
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
        let SceneCards {
            parts: card_parts,
            tags: card_tags,
            next,
        } = self.upload_cards(&inputs)?;
        let (object_entries, object_count) = object_entries(&data, next.first_entry);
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
            card_parts,
            card_tags,
            card_meshes: Vec::new(),
            blended_order: Vec::new(),
        })
    }

    /// The scene's materials (its own, in `SceneData::materials` order, then its object
    /// captures' surfaces) and the parts of the material inputs and object captures they
    /// bind.
    fn upload_materials(
        &self,
        data: &SceneData,
        textures: &[GpuTexture],
        environment: Option<&GpuCubeTexture>,
    ) -> Result<SceneMaterials> {
        let gpu = &self.gpu;
        let env_cube = environment.unwrap_or(&self.black_cube).binding();
        // What the material inputs derive from the textures (splat layer arrays, slope
        // maps), before any material's group is made.
        let material_scene = MaterialScene {
            gpu,
            data,
            textures,
        };
        let material_parts = self
            .material_inputs
            .iter()
            .map(|m| m.upload(&material_scene))
            .collect::<Result<Vec<_>>>()?;
        let derived = |source| DerivedInputs {
            data,
            parts: &material_parts,
            source,
        };
        let mut materials = data
            .materials
            .iter()
            .enumerate()
            .map(|(mi, m)| self.material(m, textures, env_cube, None, &derived(mi)))
            .collect::<Vec<_>>();
        let mut object_materials: Vec<usize> = data.objects.iter().map(|o| o.material).collect();
        // The object captures (probes, mirrors): each one's objects drawn with the surface
        // it describes, in registry order (an object with two is drawn with the last).
        let capture_scene = CaptureScene {
            gpu,
            data,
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
                .map(|p| capture.surfaces(&**p, data))
                .unwrap_or_default();
            let mut indices = Vec::new();
            for surface in &surfaces {
                let inputs = (textures, env_cube, &derived(surface_source(data, surface)));
                materials.push(self.capture_material(surface, inputs));
                if let Some(drawn_with) = object_materials.get_mut(surface.object) {
                    *drawn_with = materials.len() - 1;
                }
                indices.push(materials.len() - 1);
            }
            capture_materials.push(indices);
        }
        Ok(SceneMaterials {
            materials,
            object_materials,
            material_parts,
            capture_parts,
            capture_materials,
        })
    }

    /// Each card technique's part (billboard groups, impostor groups), with the probe tags
    /// and object-buffer entries of each following those of the one before; `next` is
    /// where the next would start.
    fn upload_cards(&self, inputs: &SceneInputs) -> Result<SceneCards> {
        let mut next = CardSlots {
            first_tag: 0,
            first_entry: inputs.data.objects.len() as u32,
        };
        let mut parts = Vec::new();
        let mut tags = Vec::new();
        for technique in &self.cards {
            let part = technique.upload(inputs, next)?;
            let counts = part
                .as_ref()
                .map(|p| technique.counts(&**p))
                .unwrap_or_default();
            tags.push(next.first_tag..next.first_tag + counts.tags);
            next.first_tag += counts.tags;
            next.first_entry += counts.entries;
            parts.push(part);
        }
        Ok(SceneCards { parts, tags, next })
    }

    /// Group 3 of the scene's surface pipelines: every lighting input's part and entries
    /// (the shadow maps, the environment's light, the split-sum table), and their code.
    fn upload_lighting(
        &self,
        data: &SceneData,
        environment: Option<&GpuCubeTexture>,
    ) -> Result<SceneLighting> {
        let gpu = &self.gpu;
        // Group 3, what lights a surface beyond the frame uniform: every lighting input's
        // entries (the shadow maps, the environment's light, the split-sum table).
        let lighting_scene = LightingScene {
            gpu,
            data,
            environment,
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
        Ok(SceneLighting {
            parts: lighting_parts,
            code: lighting_code,
            group: lighting_group,
        })
    }

    /// The bind group of material `m`, reflecting `env_cube` and with `env_image` as its
    /// sphere map / mirror image.
    pub(super) fn material(
        &self,
        m: &MaterialData,
        textures: &[GpuTexture],
        env_cube: Sampled,
        env_image: Option<Sampled>,
        inputs: &DerivedInputs,
    ) -> GpuMaterial {
        let gpu = &self.gpu;
        // The material's own environment image unless a capture binds its image there.
        let env_image = env_image.unwrap_or_else(|| {
            m.env_image
                .and_then(|i| textures.get(i))
                .unwrap_or(&self.white)
                .binding()
        });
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
        let textures_at = [
            (1, texture.binding()),
            (3, env_cube),
            (5, env_image),
            (7, height.binding()),
            (9, normal.binding()),
            (11, control.binding()),
            (17, emissive.binding()),
            (19, occlusion.binding()),
            (21, metal_rough.binding()),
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
                .flat_map(|(binding, sampled)| sampled_entries(binding, sampled)),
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
        (textures, env_cube, inputs): (&[GpuTexture], Sampled, &DerivedInputs),
    ) -> GpuMaterial {
        let cube = surface.env_cube.unwrap_or(env_cube);
        let mut material =
            self.material(&surface.material, textures, cube, surface.env_image, inputs);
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
                self.capture_material(surface, (&scene.textures, env_cube.binding(), &inputs))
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

/// Where each object's entries lie in the object buffer, and how many entries it holds:
/// the scene's objects first, then the entries the card techniques reserved (an impostor
/// group's near instances, drawn as real meshes), up to `first_free`, then the entries of
/// objects drawn once per instance.
fn object_entries(data: &SceneData, first_free: u32) -> (Vec<std::ops::Range<u32>>, usize) {
    let mut object_count = first_free as usize;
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
    (object_entries, object_count.max(1))
}

/// What [`Renderer::upload_materials`] makes.
struct SceneMaterials {
    materials: Vec<GpuMaterial>,
    object_materials: Vec<usize>,
    material_parts: Vec<Box<dyn std::any::Any>>,
    capture_parts: Vec<Option<Box<dyn std::any::Any>>>,
    capture_materials: Vec<Vec<usize>>,
}

/// What [`Renderer::upload_cards`] makes.
struct SceneCards {
    parts: Vec<Option<Box<dyn std::any::Any>>>,
    tags: Vec<std::ops::Range<u32>>,
    next: CardSlots,
}

/// What [`Renderer::upload_lighting`] makes.
struct SceneLighting {
    parts: Vec<Box<dyn std::any::Any>>,
    code: u32,
    group: wgpu::BindGroup,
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
