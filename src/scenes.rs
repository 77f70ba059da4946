//! Built-in scenes, embedded in the binary with their assets (procedural textures and the
//! small meshes under `tests/assets/`), so they run with no files on disk.

use std::path::Path;

use crate::assets::AssetRoot;
use crate::error::{Error, Result};
use crate::scene::{SceneData, load_scene_str};

/// A scene compiled into the binary.
#[derive(Debug, Clone, Copy)]
pub struct BuiltinScene {
    /// Name used on the command line.
    pub name: &'static str,
    /// The technique(s) it shows, with their docs/techniques.md sections.
    pub techniques: &'static str,
    /// Its TOML text.
    pub toml: &'static str,
    /// Files its paths name.
    pub assets: &'static [(&'static str, &'static [u8])],
}

const BASICS_ASSETS: &[(&str, &[u8])] = &[
    ("gem.obj", include_bytes!("../tests/assets/gem.obj")),
    ("crate.glb", include_bytes!("../tests/assets/crate.glb")),
];

/// Every built-in scene, in gallery order.
pub const BUILTIN_SCENES: &[BuiltinScene] = &[
    BuiltinScene {
        name: "basics",
        techniques: "camera, Blinn-Phong lighting, textures, depth buffer, OBJ + glTF loading",
        toml: include_str!("../scenes/basics.toml"),
        assets: BASICS_ASSETS,
    },
    BuiltinScene {
        name: "skybox",
        techniques: "skybox (§3)",
        toml: include_str!("../scenes/skybox.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "env-cube",
        techniques: "cube environment mapping (§2b)",
        toml: include_str!("../scenes/env-cube.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "env-dynamic",
        techniques: "dynamic cube map (§2c)",
        toml: include_str!("../scenes/env-dynamic.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "mirror",
        techniques: "planar mirror (§2d)",
        toml: include_str!("../scenes/mirror.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "terrain-splat",
        techniques: "texture splatting (§1) on a displaced terrain (§6)",
        toml: include_str!("../scenes/terrain-splat.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "bump-normal-displace",
        techniques: "one height field: bump, normal and displacement mapping (§4, 5, 6)",
        toml: include_str!("../scenes/bump-normal-displace.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "parallax",
        techniques: "parallax occlusion mapping beside bump mapping (§11, 4)",
        toml: include_str!("../scenes/parallax.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "shadows",
        techniques: "shadow maps: cascades, spot and point lights, PCF and PCSS (§12)",
        toml: include_str!("../scenes/shadows.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "pbr",
        techniques: "physically based shading: metallic across, roughness down (§13)",
        toml: include_str!("../scenes/pbr.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "normal-spaces",
        techniques: "tangent- vs object-space normal maps (§5)",
        toml: include_str!("../scenes/normal-spaces.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "billboards",
        techniques: "billboards, every orientation mode (§7)",
        toml: include_str!("../scenes/billboards.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "hud",
        techniques: "sprites mapped 1:1 to pixels (§7)",
        toml: include_str!("../scenes/hud.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "forest",
        techniques: "impostors shared by 2,000 trees (§8)",
        toml: include_str!("../scenes/forest.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "impostor-atlas",
        techniques: "impostors from an octahedral atlas vs one capture (§8)",
        toml: include_str!("../scenes/impostor-atlas.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "lens-flare",
        techniques: "lens flare with depth-tested visibility (§9)",
        toml: include_str!("../scenes/lens-flare.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "env-sphere",
        techniques: "sphere mapping and matcap vs cube mapping (§2a)",
        toml: include_str!("../scenes/env-sphere.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "fire",
        techniques: "GPU particles: fire (additive) and soft smoke (§10)",
        toml: include_str!("../scenes/fire.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "smoke",
        techniques: "GPU particles: smoke, sorted back to front on the GPU, soft (§10)",
        toml: include_str!("../scenes/smoke.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "fountain",
        techniques: "GPU particles: fountain with a neighbour rule on a GPU grid (§10)",
        toml: include_str!("../scenes/fountain.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "explosion",
        techniques: "GPU particles: bursts of fire, sparks and smoke (§10)",
        toml: include_str!("../scenes/explosion.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "snow",
        techniques: "GPU particles: snow with drag, wind and curl noise (§10)",
        toml: include_str!("../scenes/snow.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "particles-million",
        techniques: "GPU particles: one million in one system (§10)",
        toml: include_str!("../scenes/particles-million.toml"),
        assets: &[],
    },
];

/// Scenes made for `mappa bench` (not in the gallery): loads named in issues' targets.
pub const BENCH_SCENES: &[BuiltinScene] = &[
    BuiltinScene {
        name: "bench-shadows",
        techniques: "basics with its sun casting shadows: 2048² maps, 2 cascades, PCF (§12)",
        toml: include_str!("../scenes/bench/bench-shadows.toml"),
        assets: BASICS_ASSETS,
    },
    BuiltinScene {
        name: "bench-shadows-point",
        techniques: "basics with its point light casting shadows: six 1024² cube faces, PCF (§12)",
        toml: include_str!("../scenes/bench/bench-shadows-point.toml"),
        assets: BASICS_ASSETS,
    },
    BuiltinScene {
        name: "bench-normal",
        techniques: "normal-mapped 4096-triangle torus (peer: glmark2 bump-render=normals)",
        toml: include_str!("../scenes/bench/bench-normal.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "bench-bump",
        techniques: "bump-mapped 4096-triangle torus (peer: glmark2 bump-render=height)",
        toml: include_str!("../scenes/bench/bench-bump.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "bench-normal-peer",
        techniques: "glmark2's bump-render=normals workload: 480 triangles, 11 % of the frame, object-space map",
        toml: include_str!("../scenes/bench/bench-normal-peer.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "bench-bump-peer",
        techniques: "glmark2's bump-render=height workload: 480 triangles, 11 % of the frame, bump-mapped",
        toml: include_str!("../scenes/bench/bench-bump-peer.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "bench-billboards",
        techniques: "100k view-plane billboards (vs the floor of 100k instanced quads)",
        toml: include_str!("../scenes/bench/bench-billboards.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "bench-impostors",
        techniques: "40k impostor trees (vs the same trees as real meshes)",
        toml: include_str!("../scenes/bench/bench-impostors.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "bench-displace",
        techniques: "displacement on a 500k-triangle grid (vs the same grid undisplaced)",
        toml: include_str!("../scenes/bench/bench-displace.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "bench-particles",
        techniques: "100k particles, update + draw (vs the 100k-slot compute floor + 100k-quad floor)",
        toml: include_str!("../scenes/bench/bench-particles.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "bench-particles-million",
        techniques: "update of 1M particles, no neighbour rule (vs the 1M-slot compute floor)",
        toml: include_str!("../scenes/bench/bench-particles-million.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "bench-neighbours-100k",
        techniques: "neighbour rule at 100k particles",
        toml: include_str!("../scenes/bench/bench-neighbours-100k.toml"),
        assets: &[],
    },
    BuiltinScene {
        name: "bench-neighbours-400k",
        techniques: "neighbour rule at 400k particles, same density (cost ≤ 5× the 100k one)",
        toml: include_str!("../scenes/bench/bench-neighbours-400k.toml"),
        assets: &[],
    },
];

/// Finds a built-in or benchmark scene by name.
pub fn builtin(name: &str) -> Option<&'static BuiltinScene> {
    BUILTIN_SCENES
        .iter()
        .chain(BENCH_SCENES)
        .find(|s| s.name == name)
}

impl BuiltinScene {
    /// Parses and loads it.
    pub fn load(&self) -> Result<SceneData> {
        let file = format!("<built-in>/{}.toml", self.name);
        load_scene_str(
            self.toml,
            Path::new(&file),
            &AssetRoot::Embedded(self.assets),
        )
    }
}

/// Loads a built-in scene by name.
pub fn load_builtin(name: &str) -> Result<SceneData> {
    builtin(name)
        .ok_or_else(|| {
            let names: Vec<_> = BUILTIN_SCENES
                .iter()
                .chain(BENCH_SCENES)
                .map(|s| s.name)
                .collect();
            Error::InvalidArgument(format!(
                "no built-in scene named {name:?}; built-in scenes: {}",
                names.join(", ")
            ))
        })?
        .load()
}
