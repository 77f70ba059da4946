//! Materials: what a surface is made of ([`MaterialData`]), built from a scene's
//! `[materials]` table or from a glTF or OBJ file's own materials, with one model for all
//! of them (so a TOML scene can say everything a glTF file can).

use std::ops::Range;

use glam::{Vec2, Vec3, Vec4};
use toml::Spanned;

use super::desc::{self, EnvMappingDesc, MaterialDesc};
use super::{Locator, TextureData, check_finite, list, texture_index};
pub use crate::assets::AlphaMode;
use crate::error::Result;

/// Which environment a material reflects (techniques.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum EnvMapping {
    /// No reflection.
    #[default]
    None,
    /// The scene's cube map (or the object's dynamic probe) along `r`.
    Cube,
    /// A sphere-map image indexed with the slide's formula (world frame, pole on +Z).
    Sphere,
    /// A view-space sphere map ("matcap").
    Matcap,
    /// A planar mirror's reflection image at projective screen coordinates.
    Mirror,
}

impl EnvMapping {
    /// The mode number `lit.wgsl` switches on.
    pub fn shader_mode(self) -> u32 {
        match self {
            EnvMapping::None => 0,
            EnvMapping::Cube => 1,
            EnvMapping::Sphere => 2,
            EnvMapping::Matcap => 3,
            EnvMapping::Mirror => 4,
        }
    }
}

/// Space of a normal map (techniques.md §5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NormalSpace {
    /// Re-oriented by the mesh's TBN frame.
    Tangent,
    /// In the object's frame.
    Object,
}

/// A normal map on a material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalMapData {
    /// Index into [`super::SceneData::textures`].
    pub texture: usize,
    /// Tangent or object space.
    pub space: NormalSpace,
    /// Two channels (z rebuilt) instead of three.
    pub two_channel: bool,
    /// glTF's `normalTexture.scale`: the decoded x and y are multiplied by it before the
    /// normal is renormalised, `n = normalize((2·texel - 1)·(s, s, 1))`; 1 leaves the map
    /// as it is.
    pub scale: f32,
    /// The map's green channel points down the image (the DirectX convention) and is
    /// negated before use; glTF maps, and mappa's baked ones, point up (OpenGL).
    pub green_down: bool,
}

/// Texture splatting on a material (techniques.md §1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplatData {
    /// Control texture index.
    pub control: usize,
    /// The four layer texture indices (same size).
    pub layers: [usize; 4],
    /// Tiling of each layer.
    pub tiling: [f32; 4],
    /// Height-based blending with layer alpha as height.
    pub height_blend: bool,
}

/// Surface detail of a material: one height field for bump mapping and displacement, a
/// normal map, splatting (techniques.md §1, 4, 5, 6).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SurfaceDetail {
    /// Height field texture index (red channel, linear).
    pub height_map: Option<usize>,
    /// Bump-mapping strength; 0 = off.
    pub bump_strength: f32,
    /// Displacement `(scale, bias)`; `None` = off.
    pub displacement: Option<(f32, f32)>,
    /// Normal map.
    pub normal_map: Option<NormalMapData>,
    /// Splatting.
    pub splat: Option<SplatData>,
    /// Parallax occlusion mapping of the height map; `None` = off.
    pub parallax: Option<crate::techniques::parallax::ParallaxSettings>,
}

impl SurfaceDetail {
    /// Whether bump mapping perturbs the normal with the height field (`features::BUMP`).
    pub fn bumps(&self) -> bool {
        self.bump_strength != 0.0 && self.height_map.is_some()
    }

    /// Whether displacement moves the vertices along the height field (`features::DISPLACE`).
    pub fn displaces(&self) -> bool {
        self.displacement.is_some() && self.height_map.is_some()
    }
}

/// A material ready for upload.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialData {
    /// Name in the scene.
    pub name: String,
    /// Linear RGBA multiplied with the texture.
    pub base_color: Vec4,
    /// Index into [`super::SceneData::textures`]; `None` = white.
    pub texture: Option<usize>,
    /// Specular reflectance.
    pub specular: Vec3,
    /// Specular exponent.
    pub shininess: f32,
    /// No lighting.
    pub unlit: bool,
    /// UV tiling (the scale of [`crate::math::texture_transform`]).
    pub uv_scale: Vec2,
    /// UV offset, after the scale and rotation.
    pub uv_offset: Vec2,
    /// UV rotation, radians (glTF's `KHR_texture_transform`).
    pub uv_rotation: f32,
    /// The texture coordinate set (0 or 1: glTF's `TEXCOORD_0`, `TEXCOORD_1`) each map
    /// reads: base colour, normal, occlusion, emissive, metallic-roughness. Meshes without
    /// a second set read the first for 1.
    pub uv_sets: [u32; 5],
    /// Each map's own transform, in the order of `uv_sets`, applied after the material's
    /// (`uv_scale`, `uv_rotation`, `uv_offset`): glTF's per-texture `KHR_texture_transform`
    /// ([`crate::math::texture_transform_affine`]; glTF materials leave the material's
    /// transform at identity). Identity in TOML scenes, whose one transform is the
    /// material's.
    pub map_uv: [glam::Affine2; 5],
    /// Environment reflection.
    pub environment: EnvMapping,
    /// Mix factor `k` of the reflection: `c = mix(lit, environment, k)`.
    pub reflectivity: f32,
    /// Index into [`super::SceneData::textures`] of the sphere map / matcap image.
    pub env_image: Option<usize>,
    /// Bump, normal, displacement and splatting.
    pub detail: SurfaceDetail,
    /// Light the surface emits, added to the shaded colour (linear RGB: glTF's
    /// `emissiveFactor` times `KHR_materials_emissive_strength`).
    pub emissive: Vec3,
    /// Index into [`super::SceneData::textures`] (sRGB) multiplying `emissive`.
    pub emissive_texture: Option<usize>,
    /// Ambient occlusion: a texture (red channel, linear) and a strength; the ambient and
    /// environment terms are scaled by `1 + strength·(r - 1)` (glTF's `occlusionTexture`).
    pub occlusion: Option<(usize, f32)>,
    /// How alpha is used.
    pub alpha: AlphaMode,
    /// Both sides are drawn: no back-face culling, and back faces shade with their normal
    /// (and so their tangent frame) reversed.
    pub double_sided: bool,
    /// glTF's metallic-roughness factors: shaded by their BRDF when `pbr`, else through
    /// their Blinn-Phong mapping per pixel ([`crate::math::metallic_roughness_terms`]) in
    /// place of `specular` and `shininess`; `None`: those two as they are.
    pub metallic_roughness: Option<MetallicRoughness>,
    /// Shaded by glTF's metallic-roughness BRDF ([`crate::techniques::pbr`]) with
    /// `metallic_roughness`'s factors (or metallic 0, roughness 0.5) instead of
    /// Blinn-Phong.
    pub pbr: bool,
}

/// A metallic-roughness surface: factors, and a texture that multiplies them (blue
/// metallic, green roughness, linear).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetallicRoughness {
    /// `metallicFactor`, 0..=1.
    pub metallic: f32,
    /// `roughnessFactor`, 0..=1.
    pub roughness: f32,
    /// Index into [`super::SceneData::textures`].
    pub texture: Option<usize>,
}

impl MaterialData {
    /// Whether it draws in the blended stage.
    pub fn blended(&self) -> bool {
        self.alpha == AlphaMode::Blend
    }
}

impl Default for MaterialData {
    fn default() -> Self {
        MaterialData {
            name: "default".into(),
            base_color: Vec4::ONE,
            texture: None,
            specular: Vec3::splat(0.3),
            shininess: 32.0,
            unlit: false,
            uv_scale: Vec2::ONE,
            uv_offset: Vec2::ZERO,
            uv_rotation: 0.0,
            uv_sets: [0; 5],
            map_uv: [glam::Affine2::IDENTITY; 5],
            environment: EnvMapping::None,
            reflectivity: 0.0,
            env_image: None,
            detail: SurfaceDetail::default(),
            emissive: Vec3::ZERO,
            emissive_texture: None,
            occlusion: None,
            alpha: AlphaMode::Opaque,
            double_sided: false,
            metallic_roughness: None,
            pbr: false,
        }
    }
}

pub(super) fn build_material(
    name: &str,
    m: &Spanned<MaterialDesc>,
    texture_names: &[String],
    textures: &[TextureData],
    loc: &Locator,
) -> Result<MaterialData> {
    let d = m.get_ref();
    let texture_ref = |t: &Spanned<String>, field: &str| {
        texture_index(t, &format!("materials.{name}.{field}"), texture_names, loc)
    };
    let texture = d
        .texture
        .as_ref()
        .map(|t| texture_ref(t, "texture"))
        .transpose()?;
    let env_image = d
        .env_image
        .as_ref()
        .map(|t| texture_ref(t, "env_image"))
        .transpose()?;
    let environment = match d.environment.get_ref() {
        EnvMappingDesc::None => EnvMapping::None,
        EnvMappingDesc::Cube => EnvMapping::Cube,
        EnvMappingDesc::Sphere => EnvMapping::Sphere,
        EnvMappingDesc::Matcap => EnvMapping::Matcap,
    };
    if matches!(environment, EnvMapping::Sphere | EnvMapping::Matcap) && env_image.is_none() {
        return Err(loc.error(
            d.environment.span(),
            format!("materials.{name}.environment: sphere and matcap mapping need `env_image`, a texture name"),
        ));
    }
    let height_map = d
        .height_map
        .as_ref()
        .map(|t| texture_ref(t, "height_map"))
        .transpose()?;
    let bump_strength = *d.bump.get_ref();
    if !bump_strength.is_finite() {
        return Err(loc.error(
            d.bump.span(),
            format!("materials.{name}.bump: expected a finite number"),
        ));
    }
    if bump_strength != 0.0 && height_map.is_none() {
        return Err(loc.error(
            d.bump.span(),
            format!("materials.{name}.bump: needs `height_map`"),
        ));
    }
    let displacement = match &d.displacement {
        Some(disp) => {
            let dd = disp.get_ref();
            check_finite(
                loc,
                disp.span(),
                &format!("materials.{name}.displacement"),
                &[dd.scale, dd.bias],
            )?;
            if height_map.is_none() {
                return Err(loc.error(
                    disp.span(),
                    format!("materials.{name}.displacement: needs `height_map`"),
                ));
            }
            Some((dd.scale, dd.bias))
        }
        None => None,
    };
    let parallax = match &d.parallax {
        Some(p) if height_map.is_none() => {
            return Err(loc.error(
                p.span(),
                format!("materials.{name}.parallax: needs `height_map`"),
            ));
        }
        Some(p) => Some(crate::techniques::parallax::ParallaxSettings::from(
            *p.get_ref(),
        )),
        None => None,
    };
    let channels = *d.normal_channels.get_ref();
    let normal_map = match &d.normal_map {
        Some(t) => Some(NormalMapData {
            texture: texture_ref(t, "normal_map")?,
            space: match d.normal_space {
                desc::NormalSpaceDesc::Tangent => NormalSpace::Tangent,
                desc::NormalSpaceDesc::Object => NormalSpace::Object,
            },
            two_channel: channels == 2,
            scale: *d.normal_scale.get_ref(),
            green_down: d
                .normal_map_convention
                .as_ref()
                .is_some_and(|c| *c.get_ref() == desc::NormalConventionDesc::Directx),
        }),
        None => None,
    };
    let emissive_texture = d
        .emissive_map
        .as_ref()
        .map(|t| texture_ref(t, "emissive_map"))
        .transpose()?;
    let occlusion = d
        .occlusion_map
        .as_ref()
        .map(|t| texture_ref(t, "occlusion_map"))
        .transpose()?
        .map(|t| (t, *d.occlusion_strength.get_ref()));
    let cutoff = d.alpha_cutoff.as_ref().map(|c| *c.get_ref());
    let alpha = match d.alpha.as_ref().map(|a| *a.get_ref()) {
        Some(desc::MaterialAlphaDesc::Mask) => AlphaMode::Mask {
            cutoff: cutoff.unwrap_or(0.5),
        },
        Some(desc::MaterialAlphaDesc::Blend) => AlphaMode::Blend,
        Some(desc::MaterialAlphaDesc::Opaque) => AlphaMode::Opaque,
        None if d.base_color[3] < 1.0 => AlphaMode::Blend,
        None => AlphaMode::Opaque,
    };
    let splat = match &d.splat {
        Some(sp) => {
            let sd = sp.get_ref();
            let control = texture_ref(&sd.control, "splat.control")?;
            if sd.layers.get_ref().len() != 4 {
                return Err(loc.error(
                    sd.layers.span(),
                    format!(
                        "materials.{name}.splat.layers: expected exactly 4 texture names, got {}",
                        sd.layers.get_ref().len()
                    ),
                ));
            }
            let mut layers = [0usize; 4];
            for (k, layer) in sd.layers.get_ref().iter().enumerate() {
                layers[k] = texture_names.iter().position(|n| n == layer).ok_or_else(|| {
                    loc.error(
                        sd.layers.span(),
                        format!(
                            "materials.{name}.splat.layers[{k}]: no texture named {layer:?}; defined: {}",
                            list(texture_names)
                        ),
                    )
                })?;
            }
            let first = &textures[layers[0]].image;
            for (k, &l) in layers.iter().enumerate() {
                let img = &textures[l].image;
                let same_kind = std::mem::discriminant(&img.pixels)
                    == std::mem::discriminant(&first.pixels)
                    && img.color_space == first.color_space;
                if (img.width, img.height) != (first.width, first.height) || !same_kind {
                    return Err(loc.error(
                        sd.layers.span(),
                        format!(
                            "materials.{name}.splat.layers: layers must share one size and pixel type; \
                             {} is {}x{} but {} is {}x{}",
                            sd.layers.get_ref()[0],
                            first.width,
                            first.height,
                            sd.layers.get_ref()[k],
                            img.width,
                            img.height
                        ),
                    ));
                }
            }
            check_finite(
                loc,
                sp.span(),
                &format!("materials.{name}.splat.tiling"),
                &sd.tiling,
            )?;
            Some(SplatData {
                control,
                layers,
                tiling: sd.tiling,
                height_blend: sd.height_blend,
            })
        }
        None => None,
    };
    let reflectivity = *d.reflectivity.get_ref();
    let shininess = *d.shininess.get_ref();
    unused_material_fields(name, d, loc)?;
    let pbr = d.shading.as_ref().map(|s| *s.get_ref()) == Some(desc::ShadingDesc::Pbr);
    let mr_texture = d
        .metallic_roughness_map
        .as_ref()
        .map(|t| texture_ref(t, "metallic_roughness_map"))
        .transpose()?;
    // Under Blinn-Phong, metallic-roughness fields shade through their Blinn-Phong mapping
    // (`math::metallic_roughness_terms`), so the two models can be compared on one material.
    let metallic_roughness =
        (pbr || d.metallic.is_some() || d.roughness.is_some() || mr_texture.is_some()).then(|| {
            MetallicRoughness {
                metallic: d.metallic.as_ref().map_or(0.0, |m| *m.get_ref()),
                roughness: d.roughness.as_ref().map_or(0.5, |r| *r.get_ref()),
                texture: mr_texture,
            }
        });
    check_finite(
        loc,
        m.span(),
        &format!("materials.{name}"),
        &[
            d.base_color.as_slice(),
            &d.specular,
            &d.uv_scale,
            &d.emissive,
            &d.uv_offset,
            &[d.uv_rotation],
        ]
        .concat(),
    )?;
    Ok(MaterialData {
        name: name.to_string(),
        base_color: Vec4::from(d.base_color),
        texture,
        specular: Vec3::from(d.specular),
        shininess,
        unlit: d.unlit,
        uv_scale: Vec2::from(d.uv_scale),
        uv_offset: Vec2::from(d.uv_offset),
        uv_rotation: d.uv_rotation.to_radians(),
        uv_sets: [0; 5],
        map_uv: [glam::Affine2::IDENTITY; 5],
        environment,
        reflectivity: if environment == EnvMapping::None {
            0.0
        } else {
            reflectivity
        },
        env_image,
        detail: SurfaceDetail {
            height_map,
            bump_strength,
            displacement,
            normal_map,
            splat,
            parallax,
        },
        emissive: Vec3::from(d.emissive),
        emissive_texture,
        occlusion,
        alpha,
        double_sided: d.double_sided,
        metallic_roughness,
        pbr,
    })
}

/// Refuses fields that a material's other fields make meaningless, so that nothing a scene
/// says is silently ignored. (Fields with defaults count as given when the file names them:
/// their span is not empty.)
fn unused_material_fields(name: &str, d: &MaterialDesc, loc: &Locator) -> Result<()> {
    let given = |span: &Range<usize>| !span.is_empty();
    let env = *d.environment.get_ref();
    let field = |f: &str| format!("materials.{name}.{f}");
    if let Some(t) = &d.env_image
        && !matches!(env, EnvMappingDesc::Sphere | EnvMappingDesc::Matcap)
    {
        return Err(loc.error(
            t.span(),
            format!(
                "{}: only environment = \"sphere\" or \"matcap\" reads it; set one or remove it",
                field("env_image")
            ),
        ));
    }
    if given(&d.reflectivity.span()) && env == EnvMappingDesc::None {
        return Err(loc.error(
            d.reflectivity.span(),
            format!(
                "{}: mixes in a reflection, but the material has no `environment`",
                field("reflectivity")
            ),
        ));
    }
    let needs_normal_map = [
        (&d.normal_channels.span(), "normal_channels"),
        (&d.normal_scale.span(), "normal_scale"),
        (
            &d.normal_map_convention.as_ref().map_or(0..0, |c| c.span()),
            "normal_map_convention",
        ),
    ];
    for (span, f) in needs_normal_map {
        if given(span) && d.normal_map.is_none() {
            return Err(loc.error(
                span.clone(),
                format!(
                    "{}: describes a `normal_map`, which the material does not have",
                    field(f)
                ),
            ));
        }
    }
    if let Some(c) = &d.normal_map_convention
        && d.normal_space == desc::NormalSpaceDesc::Object
    {
        return Err(loc.error(
            c.span(),
            format!(
                "{}: object-space maps store the normal itself; the convention is a \
                 tangent-space map's",
                field("normal_map_convention")
            ),
        ));
    }
    if given(&d.occlusion_strength.span()) && d.occlusion_map.is_none() {
        return Err(loc.error(
            d.occlusion_strength.span(),
            format!(
                "{}: describes an `occlusion_map`, which the material does not have",
                field("occlusion_strength")
            ),
        ));
    }
    if let Some(c) = &d.alpha_cutoff
        && d.alpha.as_ref().map(|a| *a.get_ref()) != Some(desc::MaterialAlphaDesc::Mask)
    {
        return Err(loc.error(
            c.span(),
            format!(
                "{}: only alpha = \"mask\" reads it; set it or remove the cutoff",
                field("alpha_cutoff")
            ),
        ));
    }
    if let Some(h) = &d.height_map
        && *d.bump.get_ref() == 0.0
        && d.displacement.is_none()
        && d.parallax.is_none()
    {
        return Err(loc.error(
            h.span(),
            format!(
                "{}: read only by `bump` (non-zero), `displacement` or `parallax`; the material has none",
                field("height_map")
            ),
        ));
    }
    if d.shading.as_ref().map(|s| *s.get_ref()) == Some(desc::ShadingDesc::Pbr) {
        if given(&d.shininess.span()) {
            return Err(loc.error(
                d.shininess.span(),
                format!(
                    "{}: shading = \"pbr\" reads `roughness` instead; remove it or shade \"phong\"",
                    field("shininess")
                ),
            ));
        }
        if d.specular != super::desc::default_specular() {
            return Err(loc.error(
                d.shading.as_ref().map_or(0..0, |s| s.span()),
                format!(
                    "{}: shading = \"pbr\" derives the specular colour from `metallic` and the base \
                     colour; remove it or shade \"phong\"",
                    field("specular")
                ),
            ));
        }
        if d.unlit {
            return Err(loc.error(
                d.shading.as_ref().map_or(0..0, |s| s.span()),
                format!("{}: an unlit material is not shaded", field("shading")),
            ));
        }
    }
    if d.unlit {
        if given(&d.shininess.span()) {
            return Err(loc.error(
                d.shininess.span(),
                format!(
                    "{}: unlit materials have no specular lighting",
                    field("shininess")
                ),
            ));
        }
        let detail = d.normal_map.is_some() || *d.bump.get_ref() != 0.0;
        if detail && env == EnvMappingDesc::None {
            return Err(loc.error(
                d.normal_map.as_ref().map_or(d.bump.span(), |n| n.span()),
                format!(
                    "materials.{name}: `bump` and `normal_map` change the normal, which an unlit \
                     material without an `environment` never reads"
                ),
            ));
        }
    }
    Ok(())
}
