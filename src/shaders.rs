//! WGSL sources as the renderer and the techniques compile them (a module of its own, so
//! that neither imports the other for its shaders). WGSL has no `#include`, so shared pieces
//! (the frame uniform, technique formula libraries) are concatenated in front of the
//! shaders that use them; `tests/wgsl.rs` validates exactly these composed sources.

/// The per-frame uniform declaration shared by scene shaders.
pub const FRAME_WGSL: &str = include_str!("render/frame.wgsl");
/// Environment mapping formulas (reflection, sphere map, matcap).
pub const ENVIRONMENT_WGSL: &str = include_str!("techniques/environment/environment.wgsl");
/// Bump mapping.
pub const BUMP_WGSL: &str = include_str!("techniques/bump/bump.wgsl");
/// Normal mapping.
pub const NORMAL_MAP_WGSL: &str = include_str!("techniques/normal_map/normal_map.wgsl");
/// Displacement mapping.
pub const DISPLACEMENT_WGSL: &str = include_str!("techniques/displacement/displacement.wgsl");
/// Texture splatting.
pub const SPLATTING_WGSL: &str = include_str!("techniques/splatting/splatting.wgsl");
/// Lit surfaces.
pub const LIT_WGSL: &str = include_str!("render/lit.wgsl");
/// The skybox.
pub const SKYBOX_WGSL: &str = include_str!("techniques/skybox/skybox.wgsl");
/// Billboard orientation (shared by billboards and particles).
pub const BILLBOARD_BASIS_WGSL: &str = include_str!("techniques/billboard/billboard_basis.wgsl");
/// Octahedral direction map (impostor atlases).
pub const OCTAHEDRAL_WGSL: &str = include_str!("techniques/impostor/octahedral.wgsl");
/// Billboards and sprites.
pub const BILLBOARD_WGSL: &str = include_str!("techniques/billboard/billboard.wgsl");
/// The particle struct shared by the particle programs.
pub const PARTICLE_COMMON_WGSL: &str = include_str!("techniques/particles/particle_common.wgsl");
/// Particle simulation (compute).
pub const PARTICLE_SIM_WGSL: &str = include_str!("techniques/particles/simulate.wgsl");
/// Particle back-to-front sort (compute).
pub const PARTICLE_SORT_WGSL: &str = include_str!("techniques/particles/sort.wgsl");
/// Particle draw.
pub const PARTICLE_DRAW_WGSL: &str = include_str!("techniques/particles/particle.wgsl");
/// Lens flares (self-contained).
pub const LENS_FLARE_WGSL: &str = include_str!("techniques/lens_flare/lens_flare.wgsl");
/// Mip-chain downsampling (self-contained).
pub use crate::gpu::MIPMAP_WGSL;
/// The height field's slope map (`bump::SlopeMapBuilder`).
pub const SLOPES_WGSL: &str = include_str!("techniques/bump/slopes.wgsl");
/// Benchmark floor passes (self-contained).
pub const FLOOR_WGSL: &str = include_str!("bench/floor.wgsl");

/// The lit surface shader: frame + technique libraries + lit.
pub fn surface_source() -> String {
    [
        FRAME_WGSL,
        ENVIRONMENT_WGSL,
        BUMP_WGSL,
        NORMAL_MAP_WGSL,
        DISPLACEMENT_WGSL,
        SPLATTING_WGSL,
        LIT_WGSL,
    ]
    .join("\n")
}

/// The skybox shader: frame + skybox.
pub fn skybox_source() -> String {
    [FRAME_WGSL, SKYBOX_WGSL].join("\n")
}

/// The billboard, impostor and sprite shader: frame + billboard basis + octahedral map +
/// billboard.
pub fn billboard_source() -> String {
    [
        FRAME_WGSL,
        BILLBOARD_BASIS_WGSL,
        OCTAHEDRAL_WGSL,
        BILLBOARD_WGSL,
    ]
    .join("\n")
}

/// The particle simulation: particle struct + simulation kernels.
pub fn particle_sim_source() -> String {
    [PARTICLE_COMMON_WGSL, PARTICLE_SIM_WGSL].join("\n")
}

/// The particle sort: particle struct + bitonic sort kernels.
pub fn particle_sort_source() -> String {
    [PARTICLE_COMMON_WGSL, PARTICLE_SORT_WGSL].join("\n")
}

/// The particle draw: frame + billboard basis (view-plane mode) + particle struct + draw.
pub fn particle_draw_source() -> String {
    [
        FRAME_WGSL,
        BILLBOARD_BASIS_WGSL,
        PARTICLE_COMMON_WGSL,
        PARTICLE_DRAW_WGSL,
    ]
    .join("\n")
}

/// Every shader program the crate builds, by name.
pub fn all_shader_sources() -> Vec<(&'static str, String)> {
    vec![
        ("surface", surface_source()),
        ("skybox", skybox_source()),
        ("billboard", billboard_source()),
        ("particle simulation", particle_sim_source()),
        ("particle sort", particle_sort_source()),
        ("particle draw", particle_draw_source()),
        ("lens flare", LENS_FLARE_WGSL.to_string()),
        ("mip downsample", MIPMAP_WGSL.to_string()),
        ("height slopes", SLOPES_WGSL.to_string()),
        ("bench floor", FLOOR_WGSL.to_string()),
    ]
}

pub use crate::gpu::shader_module as module;
