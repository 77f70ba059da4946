//! Surface pipeline variants, built on demand from a hashable key.

use super::{EXTRA_LAYOUT, VERTEX_LAYOUT};
use crate::scene::{MaterialData, NormalSpace};

pub use crate::frame::DebugView;

/// Bits of the surface shader's `FEATURES` override constant (`lit.wgsl` declares the same
/// values): each pipeline is specialised for one combination, so the shader compiler drops
/// the paths a material does not use.
pub mod features {
    /// Bump mapping from the height map.
    pub const BUMP: u32 = 1;
    /// Tangent-space normal map.
    pub const NORMAL_TANGENT: u32 = 2;
    /// Object-space normal map.
    pub const NORMAL_OBJECT: u32 = 4;
    /// Two-channel normal map (z rebuilt).
    pub const TWO_CHANNEL: u32 = 8;
    /// Displacement in the vertex shader.
    pub const DISPLACE: u32 = 16;
    /// Texture splatting.
    pub const SPLAT: u32 = 32;
    /// Height-based splat blending.
    pub const HEIGHT_BLEND: u32 = 64;
    /// The material has a base texture (without one the base colour is used as is, and
    /// the fragment shader samples nothing for it).
    pub const BASE_TEXTURE: u32 = 128;
    /// Parallax occlusion mapping of the height map (the lookups move before shading).
    pub const PARALLAX: u32 = 2048;
    /// The environment mode (`EnvMapping::shader_mode`) sits at this bit.
    pub const ENV_SHIFT: u32 = 8;
    /// No lighting.
    pub const UNLIT: u32 = 4096;
    /// Discard fragments behind the frame's clip plane (mirror views).
    pub const CLIP: u32 = 8192;
    /// An opaque pipeline: fragments write alpha 1 (set from the key's `blended`, not
    /// from the material's bits). On lavapipe a constant alpha also spares each pixel the
    /// conversion and store of a computed one.
    pub const OPAQUE: u32 = 16384;
    /// The number of lights sits at this bit.
    pub const LIGHT_SHIFT: u32 = 16;
    /// The debug view (`DebugView::code`, 3 bits) sits at this bit.
    pub const DEBUG_SHIFT: u32 = 20;
    /// One bit per light from here (8 bits): set for a point or spot light, clear for a
    /// directional one, so each light's path is chosen when the pipeline is built.
    pub const POINT_LIGHT_SHIFT: u32 = 23;
    /// Bits from here on reach the shader in a second constant, `FEATURES_HIGH`
    /// (`features >> 32`): WGSL override constants are 32 bits.
    pub const HIGH_SHIFT: u32 = 32;
    /// An emissive texture multiplies the emissive colour.
    pub const EMISSIVE_MAP: u64 = 1 << 32;
    /// An occlusion texture scales the ambient and environment terms.
    pub const OCCLUSION_MAP: u64 = 1 << 33;
    /// Alpha test: fragments below the material's cutoff are dropped.
    pub const ALPHA_MASK: u64 = 1 << 34;
    /// Both sides drawn: the pipeline culls nothing.
    pub const DOUBLE_SIDED: u64 = 1 << 35;
    /// Metallic-roughness factors mapped onto Blinn-Phong per pixel.
    pub const METALLIC_ROUGHNESS: u64 = 1 << 36;
    /// A metallic-roughness texture multiplies the factors.
    pub const METALLIC_ROUGHNESS_MAP: u64 = 1 << 37;
    /// The mesh has the second vertex stream (`COLOR_0`, `TEXCOORD_1`): set per draw from
    /// the mesh, not from the material.
    pub const VERTEX_EXTRA: u64 = 1 << 38;
    /// The alpha test turned into coverage: set by the pipeline for alpha-masked
    /// materials drawn multisampled (alpha to coverage), not by the material.
    pub const ALPHA_TO_COVERAGE: u64 = 1 << 39;
    /// The scene's lights cast shadows: surfaces look their lights up in the shadow maps
    /// (set per pass, techniques.md §12).
    pub const SHADOWS: u64 = 1 << 40;
    /// Shaded by glTF's metallic-roughness BRDF instead of Blinn-Phong (techniques.md §13).
    pub const PBR: u64 = 1 << 41;
    /// The physically based debug view (`DebugView::pbr_code`, 3 bits) sits at this bit.
    pub const PBR_DEBUG_SHIFT: u32 = 42;
    /// A physically based object lit by its own probe: its specular light reads the
    /// material's cube (the probe's, prefiltered) instead of the scene's (techniques.md
    /// §2c, §13). Set by the scene for probe objects, not by the material.
    pub const PROBE_LIGHT: u64 = 1 << 45;
    /// A pixel probe's pipeline (`mappa explain`, `render::probe`): the fragment writes
    /// the record of its inputs and terms that the frame uniform's `light_count.z` names,
    /// as bits in an RGBA32Uint target, instead of its colour. Never set in a frame's own
    /// passes.
    pub const PIXEL_PROBE: u64 = 1 << 46;
}

/// The features of a material's shadow caster pipeline: only what changes which
/// fragments a caster covers (displacement; for alpha-masked and blended materials the
/// alpha cut, which reads the base colour).
pub fn caster_features(material: u64, blended: bool) -> u64 {
    use features::*;
    let cut = blended || material & ALPHA_MASK != 0;
    let mut f = material & (u64::from(DISPLACE) | ALPHA_MASK);
    if cut {
        f |= material & u64::from(BASE_TEXTURE | SPLAT | HEIGHT_BLEND);
    }
    if !blended {
        f |= u64::from(OPAQUE);
    }
    f
}

/// Whether a caster with `features` ([`caster_features`]) cuts fragments away (alpha-tested
/// and blended materials), so it needs a fragment stage whatever its map stores.
pub fn caster_cuts(features: u64) -> bool {
    features & features::ALPHA_MASK != 0 || features & u64::from(features::OPAQUE) == 0
}

/// How a shadow caster's pipeline writes its map's depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CasterDepth {
    /// `fs_shadow` writes it: `shadow_caster_depth` (the rasterised depth plus the slope
    /// bias the view's frame uniform holds), and cuts alpha-tested and blended materials.
    Shader,
    /// The rasterised depth, biased by the rasteriser: `z + slope · max(|∂z/∂x|, |∂z/∂y|)`
    /// (`wgpu::DepthBiasState::slope_scale`, here as the f32's bits), the formula
    /// `shadow_caster_depth` computes. No fragment stage, so lavapipe keeps its early depth
    /// test; only for casters that cut nothing ([`caster_cuts`]) into maps that store the
    /// rasterised depth (every shadow map).
    Raster { slope_bits: u32 },
}

impl CasterDepth {
    /// What a caster with `features` writes into a map whose view allows `raster`: cutting
    /// casters keep their fragment stage ([`CasterDepth::Shader`]).
    pub fn of(features: u64, raster: CasterDepth) -> CasterDepth {
        if caster_cuts(features) {
            CasterDepth::Shader
        } else {
            raster
        }
    }
}

/// The light bits of a pass's features: how many lights, and which are point lights.
pub fn light_features(lights: &[crate::math::Light]) -> u32 {
    let mut f = (lights.len().min(15) as u32) << features::LIGHT_SHIFT;
    for (i, l) in lights.iter().take(8).enumerate() {
        if l.position().is_some() {
            f |= 1 << (features::POINT_LIGHT_SHIFT + i as u32);
        }
    }
    f
}

impl DebugView {
    /// Every view, in menu order.
    pub const ALL: [DebugView; 17] = [
        DebugView::None,
        DebugView::WorldNormals,
        DebugView::TangentNormals,
        DebugView::CubeFace,
        DebugView::SphereMapUv,
        DebugView::SplatWeights,
        DebugView::ParticleCells,
        DebugView::BillboardBases,
        DebugView::ImpostorCells,
        DebugView::ShadowMask,
        DebugView::ShadowTexels,
        DebugView::ShadowMap,
        DebugView::Roughness,
        DebugView::Metallic,
        DebugView::DiffuseLight,
        DebugView::SpecularLight,
        DebugView::BrdfTable,
    ];

    /// Its name on the command line (`mappa render --debug-view NAME`); `shaded` for none.
    pub fn name(self) -> &'static str {
        match self {
            DebugView::None => "shaded",
            DebugView::WorldNormals => "world-normals",
            DebugView::TangentNormals => "tangent-normals",
            DebugView::CubeFace => "cube-face",
            DebugView::SphereMapUv => "sphere-map-uv",
            DebugView::SplatWeights => "splat-weights",
            DebugView::ParticleCells => "particle-cells",
            DebugView::BillboardBases => "billboard-bases",
            DebugView::ImpostorCells => "impostor-cells",
            DebugView::ShadowMask => "shadow-mask",
            DebugView::ShadowTexels => "shadow-texels",
            DebugView::ShadowMap => "shadow-map",
            DebugView::Roughness => "roughness",
            DebugView::Metallic => "metallic",
            DebugView::DiffuseLight => "diffuse-light",
            DebugView::SpecularLight => "specular-light",
            DebugView::BrdfTable => "brdf-table",
        }
    }

    /// The code when surfaces show it (`FEATURES >> DEBUG_SHIFT`, 3 bits); particle,
    /// billboard and impostor views leave surfaces shaded (0), and so does the shadow-map
    /// view, which is drawn over the frame.
    pub fn surface_code(self) -> u32 {
        match self {
            DebugView::ParticleCells
            | DebugView::BillboardBases
            | DebugView::ImpostorCells
            | DebugView::ShadowMap => 0,
            DebugView::ShadowMask => 6,
            DebugView::ShadowTexels => 7,
            v if v.pbr_code() != 0 => 0,
            v => v as u32,
        }
    }

    /// The code of the physically based views (`FEATURES >> PBR_DEBUG_SHIFT`, 3 bits; 0
    /// for every other view).
    pub fn pbr_code(self) -> u32 {
        match self {
            DebugView::Roughness => 1,
            DebugView::Metallic => 2,
            DebugView::DiffuseLight => 3,
            DebugView::SpecularLight => 4,
            DebugView::BrdfTable => 5,
            _ => 0,
        }
    }

    /// Its bits of a surface pipeline's features.
    pub fn surface_features(self) -> u64 {
        u64::from(self.surface_code() << features::DEBUG_SHIFT)
            | u64::from(self.pbr_code()) << features::PBR_DEBUG_SHIFT
    }
}

/// The feature bits a material needs (everything but lights and clipping).
pub fn material_features(m: &MaterialData) -> u64 {
    use features::*;
    let d = &m.detail;
    let mut f = u64::from(m.environment.shader_mode() << ENV_SHIFT);
    if m.emissive_texture.is_some() {
        f |= EMISSIVE_MAP;
    }
    if m.occlusion.is_some() {
        f |= OCCLUSION_MAP;
    }
    if matches!(m.alpha, crate::scene::AlphaMode::Mask { .. }) {
        f |= ALPHA_MASK;
    }
    if m.double_sided {
        f |= DOUBLE_SIDED;
    }
    if let Some(mr) = m.metallic_roughness {
        f |= METALLIC_ROUGHNESS;
        if mr.texture.is_some() {
            f |= METALLIC_ROUGHNESS_MAP;
        }
    }
    if m.pbr && !m.unlit {
        f |= PBR;
    }
    let mut low = 0;
    if m.texture.is_some() {
        low |= BASE_TEXTURE;
    }
    if m.unlit {
        low |= UNLIT;
    }
    if d.bumps() {
        low |= BUMP;
    }
    if let Some(n) = d.normal_map {
        low |= match n.space {
            NormalSpace::Tangent => NORMAL_TANGENT,
            NormalSpace::Object => NORMAL_OBJECT,
        };
        if n.two_channel {
            low |= TWO_CHANNEL;
        }
    }
    if d.displaces() {
        low |= DISPLACE;
    }
    if d.parallax.is_some() && d.height_map.is_some() {
        low |= PARALLAX;
    }
    if let Some(sp) = d.splat {
        low |= SPLAT;
        if sp.height_blend {
            low |= HEIGHT_BLEND;
        }
    }
    f | u64::from(low)
}

/// A material's features in one pass: with the lights of `light_bits` ([`light_features`])
/// and, for mirror views, the clip plane.
pub fn pass_features(material: u64, light_bits: u32, clip: bool) -> u64 {
    let mut f = material | u64::from(light_bits);
    if clip {
        f |= u64::from(features::CLIP);
    }
    f
}

/// Everything that makes two surface pipelines differ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SurfacePipelineKey {
    /// Colour target format.
    pub format: wgpu::TextureFormat,
    /// MSAA samples.
    pub sample_count: u32,
    /// The view contains a reflection (mirror views, cube-map faces): screen-space winding
    /// is reversed, so front faces are the clockwise ones. Culling and the shader's
    /// `front_facing` then still mean what they mean in an ordinary view.
    pub mirrored: bool,
    /// Alpha blending with depth writes off (materials with alpha < 1).
    pub blended: bool,
    /// The shader's `FEATURES` (low 32 bits) and `FEATURES_HIGH` (see [`features`]).
    pub features: u64,
    /// A shadow caster, and how it writes its map's depth: depth only, into a shadow map
    /// ([`caster_features`]; `format`, `sample_count`, `mirrored` and `blended` are
    /// ignored).
    pub caster: Option<CasterDepth>,
    /// The shader's `SHADOW_LIGHTS`: each light's shadow kind and filter, four bits a
    /// light (`frame::lighting::light_code`, the lighting inputs' codes together), so a pipeline holds only the lookups its
    /// lights make (llvmpipe runs both sides of a branch).
    pub shadow_lights: u32,
}

pub(super) fn surface_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    shader: &wgpu::ShaderModule,
    key: SurfacePipelineKey,
) -> wgpu::RenderPipeline {
    if let Some(depth) = key.caster {
        return caster_pipeline(device, layout, shader, key.features, depth);
    }
    let label = format!("surface pipeline {key:?}");
    // Object-space normal maps get the normal matrix as flat varyings (see lit.wgsl).
    let extra = key.features & features::VERTEX_EXTRA != 0;
    let probe = key.features & features::PIXEL_PROBE != 0;
    let (vs, fs) = if key.features & u64::from(features::NORMAL_OBJECT) != 0 {
        (
            "vs_object_normals",
            if probe {
                "fs_object_normals_probe"
            } else {
                "fs_object_normals"
            },
        )
    } else if extra {
        (
            "vs_extra",
            if probe { "fs_extra_probe" } else { "fs_extra" },
        )
    } else {
        ("vs_main", if probe { "fs_main_probe" } else { "fs_main" })
    };
    let one: &[Option<wgpu::VertexBufferLayout>] = &[Some(VERTEX_LAYOUT)];
    let two: &[Option<wgpu::VertexBufferLayout>] = &[Some(VERTEX_LAYOUT), Some(EXTRA_LAYOUT)];
    let opaque = if key.blended { 0 } else { features::OPAQUE };
    // Multisampled, an alpha test becomes coverage: the edge of a cut-out is
    // antialiased like a triangle's.
    let coverage = key.sample_count > 1 && key.features & features::ALPHA_MASK != 0;
    let features = if coverage {
        key.features | features::ALPHA_TO_COVERAGE
    } else {
        key.features
    };
    let low = features as u32 | opaque;
    let high = (features >> features::HIGH_SHIFT) as u32;
    let constants = [
        ("FEATURES", f64::from(low)),
        ("FEATURES_HIGH", f64::from(high)),
        ("SHADOW_LIGHTS", f64::from(key.shadow_lights)),
    ];
    let options = wgpu::PipelineCompilationOptions {
        constants: &constants,
        zero_initialize_workgroup_memory: false,
    };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(&label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module: shader,
            entry_point: Some(vs),
            compilation_options: options.clone(),
            buffers: if extra { two } else { one },
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            front_face: if key.mirrored {
                wgpu::FrontFace::Cw
            } else {
                wgpu::FrontFace::Ccw
            },
            // Surfaces cull their back faces (front faces as `front_face` says), unless
            // the material is double-sided.
            cull_mode: (key.features & features::DOUBLE_SIDED == 0).then_some(wgpu::Face::Back),
            ..Default::default()
        },
        // A probe's pipeline (blended materials' too) keeps the nearest fragment's records;
        // its blended passes find the same fragment again in each (`render::probe`).
        depth_stencil: crate::gpu::depth_state(
            !key.blended || probe,
            if probe && key.blended {
                wgpu::CompareFunction::LessEqual
            } else {
                wgpu::CompareFunction::Less
            },
        ),
        multisample: wgpu::MultisampleState {
            alpha_to_coverage_enabled: coverage,
            ..crate::gpu::multisample(key.sample_count)
        },
        fragment: Some(wgpu::FragmentState {
            module: shader,
            entry_point: Some(fs),
            compilation_options: options,
            targets: &[Some(wgpu::ColorTargetState {
                format: key.format,
                blend: (key.blended && !probe).then_some(wgpu::BlendState::ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// A shadow caster's pipeline: the surface shader's vertex stage (so displaced surfaces
/// cast their displaced silhouette), then as `depth` says either `fs_shadow`, which cuts
/// alpha-tested and blended materials and writes the map's depth with its slope bias, or
/// no fragment stage and the rasteriser's slope bias. Both faces cast: a plane seen from
/// behind still shadows.
fn caster_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    shader: &wgpu::ShaderModule,
    features: u64,
    depth: CasterDepth,
) -> wgpu::RenderPipeline {
    let constants = [
        ("FEATURES", f64::from(features as u32)),
        (
            "FEATURES_HIGH",
            f64::from((features >> features::HIGH_SHIFT) as u32),
        ),
    ];
    let options = wgpu::PipelineCompilationOptions {
        constants: &constants,
        zero_initialize_workgroup_memory: false,
    };
    let mut depth_stencil = crate::gpu::depth_state(true, wgpu::CompareFunction::Less);
    let fragment = match depth {
        CasterDepth::Shader => Some(wgpu::FragmentState {
            module: shader,
            entry_point: Some("fs_shadow"),
            compilation_options: options.clone(),
            targets: &[],
        }),
        CasterDepth::Raster { slope_bits } => {
            if let Some(state) = depth_stencil.as_mut() {
                state.bias = wgpu::DepthBiasState {
                    constant: 0,
                    slope_scale: f32::from_bits(slope_bits),
                    clamp: 0.0,
                };
            }
            None
        }
    };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(&format!("shadow caster pipeline {features:#x} {depth:?}")),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module: shader,
            entry_point: Some("vs_main"),
            compilation_options: options.clone(),
            buffers: &[Some(VERTEX_LAYOUT)],
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil,
        multisample: crate::gpu::multisample(1),
        fragment,
        multiview_mask: None,
        cache: None,
    })
}
