// The light around a physically based surface (techniques.md §13): the environment's
// irradiance harmonics, the split-sum table and the prefiltered cube, group 3 bindings 3-7
// beside the shadow maps' 0-2. CPU twins in `techniques::pbr`.
// #import frame
// #import pbr

// The environment's diffuse light (`pbr::gpu::EnvironmentLightUniform`): E(n)/π as nine
// spherical-harmonic coefficients (`pbr::irradiance::Irradiance`).
struct EnvironmentLight {
    // Times the environment's intensity.
    sh: array<vec4f, 9>,
    // x: 1 when the scene has an environment; y: its intensity.
    info: vec4f,
};

@group(3) @binding(3) var<uniform> environment_light: EnvironmentLight;

// What a white Lambert surface with unit normal n reflects of the light around it
// (`pbr::surrounding_light`): the environment's E(n)/π, Σ c_k·Y_k(n) over the real
// harmonics of bands 0-2 (`irradiance::sh9`, written out: an indexed array of them ran
// slowly on lavapipe), or the scene's uniform ambient without an environment.
// Both are computed and one selected, with no branch on the uniform: lavapipe inlines a
// uniform that a branch reads into a new variant of the shader, and with this one it
// compiled a variant every frame (BENCHMARKS.md, 2026-12-22: 7.9 s a frame with Mesa's
// shader cache off, 115-150 ms with it on, 47-69 ms without the branch).
fn surrounding_light(n: vec3f) -> vec3f {
    let c = environment_light.sh[0].xyz * 0.282095
        + (environment_light.sh[1].xyz * n.y + environment_light.sh[2].xyz * n.z + environment_light.sh[3].xyz * n.x) * 0.488603
        + (environment_light.sh[4].xyz * (n.x * n.y) + environment_light.sh[5].xyz * (n.y * n.z) + environment_light.sh[7].xyz * (n.x * n.z)) * 1.092548
        + environment_light.sh[6].xyz * (0.315392 * (3.0 * n.z * n.z - 1.0))
        + environment_light.sh[8].xyz * (0.546274 * (n.x * n.x - n.y * n.y));
    return select(max(c, vec3f(0.0)), frame.ambient.rgb, environment_light.info.x < 0.5);
}

// The split-sum table (`pbr::split_sum`, filled by `brdf_table.wgsl`): (A, B) at
// (n·v, roughness), texel centres at (k + 0.5) / side.
@group(3) @binding(4) var brdf_table: texture_2d<f32>;
@group(3) @binding(5) var brdf_table_sampler: sampler;

fn split_sum_at(n_v: f32, roughness: f32) -> vec2f {
    return textureSampleLevel(brdf_table, brdf_table_sampler, vec2f(n_v, roughness), 0.0).xy;
}

// The specular part of the light around a surface per unit of it: F0·A + B, with the
// energy single scattering loses given back, times 1 + F0·(1/(A + B) - 1)
// (`split_sum::specular_albedo` with compensation).
fn specular_albedo(f0: vec3f, ab: vec2f) -> vec3f {
    let e = max(ab.x + ab.y, 1e-4);
    return (f0 * ab.x + vec3f(ab.y)) * (vec3f(1.0) + f0 * (1.0 / e - 1.0));
}

// The environment prefiltered per roughness (`pbr::prefilter`, drawn by `prefilter.wgsl`):
// level k holds roughness k / (PREFILTER_LEVELS - 1).
@group(3) @binding(6) var prefiltered_environment: texture_cube<f32>;
@group(3) @binding(7) var prefiltered_sampler: sampler;

// `prefilter::LEVELS`.
const PREFILTER_LEVELS: f32 = 6.0;

// What a surface of `roughness` reflects along r per unit of its specular albedo: the
// prefiltered cube at level roughness·(levels - 1), its two nearest levels mixed
// (`PrefilterReference::at`), or the uniform ambient without an environment. The levels
// are blurred by the lobe, not box-filtered, so no level stands for a minified level 0:
// a smooth surface far away reads level 0 and may shimmer where a mirror's mip chain
// would not. Selected without a branch, as `surrounding_light`.
fn surrounding_specular(r: vec3f, roughness: f32) -> vec3f {
    let lod = clamp(roughness, 0.0, 1.0) * (PREFILTER_LEVELS - 1.0);
    let c = textureSampleLevel(prefiltered_environment, prefiltered_sampler, r, lod).rgb * environment_light.info.y;
    return select(c, frame.ambient.rgb, environment_light.info.x < 0.5);
}
