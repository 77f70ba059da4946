//! The one list of the lecture's techniques: `mappa list` prints it, the viewer's switches
//! name their entry, and `tests/registry.rs` fails when an entry lacks a built-in scene, a
//! golden image, a section in docs/techniques.md or a viewer switch that turns it off.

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
    /// The viewer's switch that turns it off (`viewer::controls::Technique::id`).
    pub switch: &'static str,
    /// The module that implements it.
    pub module: &'static str,
}

const fn technique(
    section: &'static str,
    name: &'static str,
    formula: &'static str,
    scenes: &'static [&'static str],
    switch: &'static str,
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

/// Every technique, in the lecture's order.
pub const REGISTRY: &[TechniqueInfo] = &[
    technique(
        "1",
        "texture splatting",
        "c = Σ w_k layer_k(uv · tiling_k) / Σ w_k",
        &["terrain-splat"],
        "splatting",
        "techniques::splatting",
    ),
    technique(
        "2a",
        "sphere mapping and matcap",
        "u = atan2(r_y, r_x)/2π + ½, v = arccos(r_z)/π",
        &["env-sphere"],
        "environment-maps",
        "techniques::environment",
    ),
    technique(
        "2b",
        "cube mapping",
        "r = 2(n·v)n − v; the largest |r_i| picks the face",
        &["env-cube", "env-sphere"],
        "environment-maps",
        "techniques::environment",
    ),
    technique(
        "2c",
        "dynamic cube maps",
        "six 90° views from the object's centre, refreshed by policy",
        &["env-dynamic"],
        "probes",
        "techniques::dynamic_cube",
    ),
    technique(
        "2d",
        "planar mirrors",
        "R = I − 2nnᵀ, t = −2dn; clip n·p + d < 0",
        &["mirror"],
        "mirrors",
        "techniques::mirror",
    ),
    technique(
        "3",
        "skybox",
        "the environment cube seen with the camera's rotation only, drawn first",
        &["skybox", "env-cube"],
        "skybox",
        "techniques::skybox",
    ),
    technique(
        "4",
        "bump mapping",
        "n' = n − b_v (n × p_u) + b_u (n × p_v)",
        &["bump-normal-displace"],
        "bump",
        "techniques::bump",
    ),
    technique(
        "5",
        "normal mapping",
        "N = normalize(2·texel − 1), turned by the tangent frame",
        &["normal-spaces", "bump-normal-displace"],
        "normal-maps",
        "techniques::normal_map",
    ),
    technique(
        "6",
        "displacement mapping",
        "P' = P + (scale·h + bias) N",
        &["bump-normal-displace", "terrain-splat"],
        "displacement",
        "techniques::displacement",
    ),
    technique(
        "7",
        "billboards",
        "r = normalize(u × n), u' = n × r",
        &["billboards", "forest"],
        "billboards",
        "techniques::billboard",
    ),
    technique(
        "7",
        "sprites",
        "2D images mapped 1:1 to pixels",
        &["hud"],
        "sprites",
        "techniques::billboard",
    ),
    technique(
        "8",
        "impostors",
        "a capture re-made past an angle or distance ratio; octahedral atlases",
        &["forest", "impostor-atlas"],
        "impostors",
        "techniques::impostor",
    ),
    technique(
        "9",
        "lens flares",
        "P_i = L + t_i (C − L), scaled by the light's depth-tested visibility",
        &["lens-flare"],
        "lens-flare",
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
        "particles",
        "techniques::particles",
    ),
];
