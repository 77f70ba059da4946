//! What a mesh file (glTF 2.0, OBJ with its `.mtl`) holds, as the scene module takes it:
//! parts (one mesh per material, node transforms applied), the file's own materials and
//! decoded images, its cameras and lights, and one warning per feature the file uses that
//! mappa does not draw.

use glam::{Mat4, Vec3};

use super::{Image, Mesh};
use crate::gpu::SamplerOptions;
use crate::math::{Camera, Light};

/// How a material's alpha is used: glTF's `alphaMode`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum AlphaMode {
    /// Ignored: the surface is opaque.
    #[default]
    Opaque,
    /// Alpha-tested in the opaque pass: fragments with alpha below `cutoff` are dropped,
    /// the rest are opaque.
    Mask {
        /// glTF's `alphaCutoff` (0.5 by default).
        cutoff: f32,
    },
    /// Alpha-blended after the opaque surfaces, with depth writes off, sorted back to
    /// front with the other blended draws.
    Blend,
}

/// A texture a material reads: one of [`LoadedModel::images`] and how it is sampled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelTexture {
    /// Index into [`LoadedModel::images`].
    pub image: usize,
    /// The file's sampler (wrap per axis, filters).
    pub sampler: SamplerOptions,
    /// The texture coordinate set it reads: 0 (`TEXCOORD_0`) or 1 (`TEXCOORD_1`).
    pub uv_set: u32,
}

/// A material as the file states it (glTF's metallic-roughness model; an OBJ `.mtl`'s
/// Blinn-Phong terms map onto it).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelMaterial {
    /// The file's name for it, or `material N`.
    pub name: String,
    /// `baseColorFactor` (linear RGBA).
    pub base_color: [f32; 4],
    /// `baseColorTexture` (sRGB).
    pub base_color_texture: Option<ModelTexture>,
    /// `metallicFactor`, 0..=1.
    pub metallic: f32,
    /// `roughnessFactor`, 0..=1.
    pub roughness: f32,
    /// `metallicRoughnessTexture` (linear: blue metallic, green roughness).
    pub metallic_roughness_texture: Option<ModelTexture>,
    /// A `.mtl`'s own specular colour and exponent (`Ks`, `Ns`), which glTF has not.
    pub phong: Option<(Vec3, f32)>,
    /// `normalTexture` (linear) and its `scale`.
    pub normal: Option<(ModelTexture, f32)>,
    /// `occlusionTexture` (linear, red channel) and its `strength`.
    pub occlusion: Option<(ModelTexture, f32)>,
    /// `emissiveFactor` times `KHR_materials_emissive_strength` (linear RGB).
    pub emissive: [f32; 3],
    /// `emissiveTexture` (sRGB).
    pub emissive_texture: Option<ModelTexture>,
    /// `alphaMode` with `alphaCutoff`.
    pub alpha: AlphaMode,
    /// `doubleSided`.
    pub double_sided: bool,
    /// `KHR_materials_unlit`.
    pub unlit: bool,
    /// `KHR_texture_transform` of each texture, in the order of
    /// [`crate::scene::MaterialData::uv_sets`]: base colour, normal, occlusion, emissive,
    /// metallic-roughness.
    pub uv_transforms: [Option<UvTransform>; 5],
}

/// glTF's `KHR_texture_transform`: `uv' = offset + R(rotation)·(scale ⊙ uv)`
/// ([`crate::math::texture_transform`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UvTransform {
    /// `offset`.
    pub offset: [f32; 2],
    /// `rotation`, radians.
    pub rotation: f32,
    /// `scale`.
    pub scale: [f32; 2],
}

impl Default for ModelMaterial {
    /// glTF's default material: white, fully metallic and rough (the specification's
    /// defaults for a material whose fields are all absent).
    fn default() -> Self {
        ModelMaterial {
            name: "default".into(),
            base_color: [1.0; 4],
            base_color_texture: None,
            metallic: 1.0,
            roughness: 1.0,
            metallic_roughness_texture: None,
            phong: None,
            normal: None,
            occlusion: None,
            emissive: [0.0; 3],
            emissive_texture: None,
            alpha: AlphaMode::Opaque,
            double_sided: false,
            unlit: false,
            uv_transforms: [None; 5],
        }
    }
}

impl ModelMaterial {
    /// What a mesh file without materials is drawn with: mappa's default white
    /// Blinn-Phong material.
    pub fn plain_white() -> Self {
        ModelMaterial {
            phong: Some((Vec3::splat(0.3), 32.0)),
            ..ModelMaterial::default()
        }
    }

    /// The Blinn-Phong terms `(albedo, k_s, shininess)` of its factors, until physically
    /// based shading exists ([`crate::math::metallic_roughness_terms`]; the shader applies
    /// the same mapping per pixel to the factors times `metallicRoughnessTexture`). A
    /// `.mtl`'s `Ks` and `Ns` are used as they are.
    pub fn blinn_phong_terms(&self) -> (Vec3, Vec3, f32) {
        let base = Vec3::new(self.base_color[0], self.base_color[1], self.base_color[2]);
        match self.phong {
            Some((ks, ns)) => (base, ks, ns.clamp(1.0, 2048.0)),
            None => crate::math::metallic_roughness_terms(base, self.metallic, self.roughness),
        }
    }
}

/// One mesh with one material: all the primitives of the default scene that share a
/// material, each with its node's transform applied; or the primitives of one node with
/// `EXT_mesh_gpu_instancing` that share a material, drawn once per instance.
#[derive(Debug, Clone)]
pub struct ModelPart {
    /// The geometry: in the file's scene coordinates, or, for an instanced part, in its
    /// node's mesh coordinates.
    pub mesh: Mesh,
    /// Index into [`LoadedModel::materials`].
    pub material: usize,
    /// Where each instance of an instanced part is (node transform × instance transform,
    /// each with a positive determinant: a mirroring one's mirror is in the mesh); empty
    /// for a part drawn once as it is.
    pub instances: Vec<Mat4>,
}

impl ModelPart {
    /// A part drawn once as it is.
    pub fn single(mesh: Mesh, material: usize) -> Self {
        ModelPart {
            mesh,
            material,
            instances: Vec::new(),
        }
    }

    /// Its bounds in the file's scene coordinates, `(min, max)`, instances included.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let (lo, hi) = self.mesh.bounds();
        if self.instances.is_empty() {
            return (lo, hi);
        }
        crate::math::bounds_under(lo, hi, self.instances.iter().copied())
    }

    /// How many times it is drawn.
    pub fn draws(&self) -> u64 {
        (self.instances.len() as u64).max(1)
    }
}

/// A camera of the file, placed by its node.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelCamera {
    /// The file's name for it, or `camera N`.
    pub name: String,
    /// Where it is and what it shows.
    pub camera: Camera,
}

/// Everything a mesh file gives a scene.
#[derive(Debug, Clone, Default)]
pub struct LoadedModel {
    /// One part per material used.
    pub parts: Vec<ModelPart>,
    /// The materials the parts use (a part of a primitive without one uses glTF's default
    /// material, which is listed here too).
    pub materials: Vec<ModelMaterial>,
    /// Decoded images, each once (in the colour space its first use needs: sRGB for base
    /// colour and emissive, linear for normal and occlusion maps).
    pub images: Vec<Image>,
    /// The cameras of the default scene, in node order.
    pub cameras: Vec<ModelCamera>,
    /// `KHR_lights_punctual` lights of the default scene.
    pub lights: Vec<Light>,
    /// One line per feature the file uses that mappa ignores, naming it.
    pub warnings: Vec<String>,
}

impl LoadedModel {
    /// The bounds of every part, `(min, max)`; `None` without parts.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.parts
            .iter()
            .map(ModelPart::bounds)
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
    }
}
