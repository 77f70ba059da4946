//! The one list of the lecture's techniques. Each line says everything the rest of the
//! program needs to present a technique: its docs section, name and formula, the built-in
//! scenes that show it, and its [`Switch`] (whether a scene uses it, and how to turn it off).
//! `mappa list` prints this list, the viewer's panel draws one checkbox per switch, the
//! bench's "off" variants turn the same switches off, and `tests/registry.rs` fails when a
//! line lacks a built-in scene, a golden image, a section in docs/techniques.md or a switch
//! whose "off" changes the scene.

use std::fmt;

use crate::scene::{EnvMapping, SceneData};

/// How the viewer and the bench turn a technique off: a pure function of the scene.
#[derive(Clone, Copy)]
pub struct Switch {
    /// Its id (`"bump"`), used by the panel's state and the tests.
    pub id: &'static str,
    /// Its label in the panel.
    pub label: &'static str,
    /// Whether a scene uses the technique.
    pub present: fn(&SceneData) -> bool,
    /// Removes the technique from a scene (the rest stays as it is).
    pub off: fn(&mut SceneData),
}

impl Switch {
    /// Whether `data` uses the technique.
    pub fn present_in(&self, data: &SceneData) -> bool {
        (self.present)(data)
    }

    /// Turns the technique off in `data`.
    pub fn turn_off(&self, data: &mut SceneData) {
        (self.off)(data)
    }
}

impl PartialEq for Switch {
    fn eq(&self, other: &Self) -> bool {
        self.id == other.id
    }
}

impl Eq for Switch {}

impl fmt::Debug for Switch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.id)
    }
}

/// One technique as the project presents it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TechniqueInfo {
    /// Its section in docs/techniques.md (`"2d"`).
    pub section: &'static str,
    /// Its name (`"planar mirrors"`).
    pub name: &'static str,
    /// The formula it is built on, in one line.
    pub formula: &'static str,
    /// Built-in scenes that show it; the first is its own.
    pub scenes: &'static [&'static str],
    /// The switch that turns it off in the viewer and the bench.
    pub switch: Switch,
    /// The module that implements it.
    pub module: &'static str,
}

const fn technique(
    section: &'static str,
    name: &'static str,
    formula: &'static str,
    scenes: &'static [&'static str],
    switch: Switch,
    module: &'static str,
) -> TechniqueInfo {
    TechniqueInfo {
        section,
        name,
        formula,
        scenes,
        switch,
        module,
    }
}

/// The README's table of techniques and built-in scenes, made from [`REGISTRY`] (between
/// `<!-- techniques:begin -->` and `<!-- techniques:end -->`; `tests/registry.rs` holds the
/// two equal, and `BLESS=1` rewrites the README's copy).
pub fn markdown_table() -> String {
    let mut out = String::from(
        "| § | technique | formula | built-in scenes |\n|---|---|---|---|\n\
         | — | Blinn-Phong lighting, textures (mipmaps, anisotropy), OBJ/glTF meshes, depth | \
         `c = k_a + Σ (k_d n·l + k_s (n·h)^s) I` | `basics` |\n",
    );
    for t in REGISTRY {
        let scenes: Vec<String> = t.scenes.iter().map(|s| format!("`{s}`")).collect();
        out.push_str(&format!(
            "| {} | {} | `{}` | {} |\n",
            t.section,
            t.name,
            t.formula.replace('|', "\\|"),
            scenes.join(", ")
        ));
    }
    out
}

/// Every distinct switch, in registry order (two techniques may share one).
pub fn switches() -> Vec<&'static Switch> {
    let mut out: Vec<&'static Switch> = Vec::new();
    for t in REGISTRY {
        if !out.iter().any(|s| s.id == t.switch.id) {
            out.push(&t.switch);
        }
    }
    out
}

/// The switch with id `id`.
pub fn switch(id: &str) -> Option<&'static Switch> {
    REGISTRY.iter().map(|t| &t.switch).find(|s| s.id == id)
}

/// Sphere maps, matcaps and cube maps share one switch (the materials' reflection).
const ENVIRONMENT_MAPS: Switch = Switch {
    id: "environment-maps",
    label: "environment maps",
    present: |d| {
        d.materials
            .iter()
            .any(|m| is_environment_map(m.environment))
    },
    off: |d| {
        for m in &mut d.materials {
            if is_environment_map(m.environment) {
                m.environment = EnvMapping::None;
            }
        }
    },
};

fn is_environment_map(e: EnvMapping) -> bool {
    matches!(
        e,
        EnvMapping::Cube | EnvMapping::Sphere | EnvMapping::Matcap
    )
}

/// Every technique, in the lecture's order.
pub const REGISTRY: &[TechniqueInfo] = &[
    technique(
        "1",
        "texture splatting",
        "c = Σ w_k layer_k(uv · tiling_k) / Σ w_k",
        &["terrain-splat"],
        Switch {
            id: "splatting",
            label: "texture splatting",
            present: |d| d.materials.iter().any(|m| m.detail.splat.is_some()),
            off: |d| d.materials.iter_mut().for_each(|m| m.detail.splat = None),
        },
        "techniques::splatting",
    ),
    technique(
        "2a",
        "sphere mapping and matcap",
        "u = atan2(r_y, r_x)/2π + ½, v = arccos(r_z)/π",
        &["env-sphere"],
        ENVIRONMENT_MAPS,
        "techniques::environment",
    ),
    technique(
        "2b",
        "cube mapping",
        "r = 2(n·v)n − v; the largest |r_i| picks the face",
        &["env-cube", "env-sphere"],
        ENVIRONMENT_MAPS,
        "techniques::environment",
    ),
    technique(
        "2c",
        "dynamic cube maps",
        "six 90° views from the object's centre, refreshed by policy",
        &["env-dynamic"],
        Switch {
            id: "probes",
            label: "dynamic cube maps",
            present: |d| d.objects.iter().any(|o| o.probe.is_some()),
            off: |d| d.objects.iter_mut().for_each(|o| o.probe = None),
        },
        "techniques::dynamic_cube",
    ),
    technique(
        "2d",
        "planar mirrors",
        "R = I − 2nnᵀ, t = −2dn; clip n·p + d < 0",
        &["mirror"],
        Switch {
            id: "mirrors",
            label: "planar mirrors",
            present: |d| d.objects.iter().any(|o| o.mirror.is_some()),
            off: |d| d.objects.iter_mut().for_each(|o| o.mirror = None),
        },
        "techniques::mirror",
    ),
    technique(
        "3",
        "skybox",
        "the environment cube seen with the camera's rotation only, drawn first",
        &["skybox", "env-cube"],
        Switch {
            id: "skybox",
            label: "skybox",
            present: |d| d.environment.as_ref().is_some_and(|e| e.skybox),
            off: |d| {
                if let Some(env) = &mut d.environment {
                    env.skybox = false;
                }
            },
        },
        "techniques::skybox",
    ),
    technique(
        "4",
        "bump mapping",
        "n' = n − b_v (n × p_u) + b_u (n × p_v)",
        &["bump-normal-displace"],
        Switch {
            id: "bump",
            label: "bump mapping",
            present: |d| d.materials.iter().any(|m| m.detail.bump_strength != 0.0),
            off: |d| {
                d.materials
                    .iter_mut()
                    .for_each(|m| m.detail.bump_strength *= 0.0)
            },
        },
        "techniques::bump",
    ),
    technique(
        "5",
        "normal mapping",
        "N = normalize(2·texel − 1), turned by the tangent frame",
        &["normal-spaces", "bump-normal-displace"],
        Switch {
            id: "normal-maps",
            label: "normal mapping",
            present: |d| d.materials.iter().any(|m| m.detail.normal_map.is_some()),
            off: |d| {
                d.materials
                    .iter_mut()
                    .for_each(|m| m.detail.normal_map = None)
            },
        },
        "techniques::normal_map",
    ),
    technique(
        "6",
        "displacement mapping",
        "P' = P + (scale·h + bias) N",
        &["bump-normal-displace", "terrain-splat"],
        Switch {
            id: "displacement",
            label: "displacement mapping",
            present: |d| d.materials.iter().any(|m| m.detail.displacement.is_some()),
            off: |d| {
                d.materials
                    .iter_mut()
                    .for_each(|m| m.detail.displacement = None)
            },
        },
        "techniques::displacement",
    ),
    technique(
        "11",
        "parallax occlusion mapping",
        "uv(s) = uv₀ − s·depth·(v_t, v_b)/v_n; first s ≥ 1 − h(uv(s)), then halvings",
        &["parallax"],
        Switch {
            id: "parallax",
            label: "parallax occlusion mapping",
            present: |d| d.materials.iter().any(|m| m.detail.parallax.is_some()),
            off: |d| {
                d.materials
                    .iter_mut()
                    .for_each(|m| m.detail.parallax = None)
            },
        },
        "techniques::parallax",
    ),
    technique(
        "7",
        "billboards",
        "r = normalize(u × n), u' = n × r",
        &["billboards", "forest"],
        Switch {
            id: "billboards",
            label: "billboards",
            present: |d| !d.billboards.is_empty(),
            off: |d| d.billboards.clear(),
        },
        "techniques::billboard",
    ),
    technique(
        "7",
        "sprites",
        "2D images mapped 1:1 to pixels",
        &["hud"],
        Switch {
            id: "sprites",
            label: "sprites",
            present: |d| !d.sprites.is_empty(),
            off: |d| d.sprites.clear(),
        },
        "techniques::billboard",
    ),
    technique(
        "8",
        "impostors",
        "a capture re-made past an angle or distance ratio; octahedral atlases",
        &["forest", "impostor-atlas"],
        Switch {
            id: "impostors",
            label: "impostors",
            present: |d| !d.impostors.is_empty(),
            off: |d| d.impostors.clear(),
        },
        "techniques::impostor",
    ),
    technique(
        "9",
        "lens flares",
        "P_i = L + t_i (C − L), scaled by the light's depth-tested visibility",
        &["lens-flare"],
        Switch {
            id: "lens-flare",
            label: "lens flare",
            present: |d| d.lens_flare.is_some(),
            off: |d| d.lens_flare = None,
        },
        "techniques::lens_flare",
    ),
    technique(
        "10",
        "particle systems",
        "v' = v + a dt, p' = p + v' dt on the GPU; emitters, forces, a neighbour rule",
        &[
            "fire",
            "smoke",
            "fountain",
            "explosion",
            "snow",
            "particles-million",
        ],
        Switch {
            id: "particles",
            label: "particles",
            present: |d| !d.particles.is_empty(),
            off: |d| d.particles.iter_mut().for_each(|p| p.visible = false),
        },
        "techniques::particles",
    ),
    technique(
        "12",
        "shadow maps",
        "lit = z_light(p′) − bias ≤ depth_map(proj_light(p′)); cascades, cube faces, PCF, PCSS",
        &["shadows"],
        Switch {
            id: "shadows",
            label: "shadow maps",
            present: SceneData::casts_shadows,
            off: |d| d.light_shadows.iter_mut().for_each(|s| *s = None),
        },
        "techniques::shadows",
    ),
    technique(
        "13",
        "physically based shading",
        "f = (1 − F)·c_diff/π + F·D·V; GGX D, height-correlated Smith V, Schlick F",
        &["pbr"],
        Switch {
            id: "pbr",
            label: "physically based shading",
            present: |d| d.materials.iter().any(|m| m.pbr),
            // Metallic-roughness materials then shade through their Blinn-Phong stand-in.
            off: |d| d.materials.iter_mut().for_each(|m| m.pbr = false),
        },
        "techniques::pbr",
    ),
    technique(
        "14",
        "HDR frame and tone mapping",
        "c = T(2^EV · L); T: ACES (Hill), Khronos PBR Neutral, AgX",
        &["pbr"],
        Switch {
            id: "tone-mapping",
            label: "tone mapping",
            present: |d| !d.tone_mapping.is_identity(),
            // The frame is then drawn straight into the sRGB target, clipping at 1.
            off: |d| d.tone_mapping = Default::default(),
        },
        "techniques::tonemap",
    ),
];

/// The technique the main view reaches its target through (`frame::output`): tone mapping,
/// which takes the frames of scenes that map their tones.
pub fn frame_output(gpu: &crate::gpu::GpuContext) -> Box<dyn crate::frame::output::FrameOutput> {
    Box::new(super::tonemap::gpu::ToneMapPass::new(gpu))
}

/// The techniques that add to what lit surfaces read (`frame::lighting`), in the order of
/// their bindings in group 3: the render core's whole list of them. Each one's id is its
/// switch's in [`REGISTRY`] (`tests/registry.rs`).
pub fn lighting_inputs(
    gpu: &crate::gpu::GpuContext,
) -> Vec<Box<dyn crate::frame::lighting::ErasedLighting>> {
    vec![
        Box::new(super::shadows::gpu::ShadowLighting),
        Box::new(super::pbr::gpu::PbrLighting::new(gpu)),
    ]
}

/// The techniques that derive material bindings from the scene's textures
/// (`frame::material`): the render core's whole list of them. Each one's id is its
/// switch's in [`REGISTRY`] (`tests/registry.rs`).
pub fn material_inputs(
    gpu: &crate::gpu::GpuContext,
) -> crate::error::Result<Vec<Box<dyn crate::frame::material::ErasedMaterialInput>>> {
    Ok(vec![
        Box::new(super::splatting::layers::SplatLayers::new(gpu)?),
        Box::new(super::bump::SlopeMaps::new(gpu)?),
    ])
}

/// The techniques that capture the scene for objects (`frame::capture`), in the order they
/// are scheduled and recorded (a mirror shows a probe's object as refreshed this frame):
/// the render core's whole list of them. Each one's id is its switch's in [`REGISTRY`]
/// (`tests/registry.rs`).
pub fn object_captures() -> Vec<Box<dyn crate::frame::capture::ErasedCapture>> {
    vec![
        Box::new(super::dynamic_cube::capture::ProbeCaptures),
        Box::new(super::mirror::capture::MirrorCaptures),
    ]
}

/// The techniques that draw cards among the surfaces (`frame::cards`), in the order they
/// draw (and number their probe tags and object-buffer entries): the render core's whole
/// list of them. Each one's id is its switch's in [`REGISTRY`] (`tests/registry.rs`).
pub fn card_techniques(
    setup: &crate::frame::stage::StageSetup,
) -> Vec<Box<dyn crate::frame::cards::ErasedCards>> {
    vec![
        Box::new(super::billboard::cards::BillboardCards::new(setup)),
        Box::new(super::impostor::cards::ImpostorCards::new(setup)),
    ]
}

/// The techniques that draw at a stage of the frame, in the order they draw within one
/// stage: the render core's whole list of them (`crate::frame::stage`). Each one's id is
/// its switch's in [`REGISTRY`] (`tests/registry.rs`).
pub fn stage_participants(
    setup: &crate::frame::stage::StageSetup,
) -> Vec<Box<dyn crate::frame::stage::ErasedStage>> {
    vec![
        Box::new(super::skybox::SkyboxRenderer::new(setup)),
        Box::new(super::lens_flare::FlareRenderer::new(setup.gpu)),
        Box::new(super::billboard::SpriteRenderer::new(setup)),
        Box::new(super::shadows::map_view::ShadowMapView::new(setup)),
        Box::new(super::particles::gpu::ParticleRenderer::new(
            setup.gpu,
            setup.frame_layout,
            setup.quads.clone(),
        )),
    ]
}
