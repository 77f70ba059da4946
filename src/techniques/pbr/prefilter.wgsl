// The environment's specular light (techniques.md §13, `pbr::prefilter`): one pass per
// face and level draws a level of the prefiltered cube, each texel the GGX lobe of the
// level's roughness around its direction (n = v = r), estimated from PREFILTER_SAMPLES
// half vectors with filtered importance sampling (each sample read at the source's mip
// level whose texel is the sample's share of the sphere, 1/(N·pdf)). CPU reference:
// `prefilter::PrefilterReference::convolved`.
// #import pbr
// #import fullscreen_triangle

// `prefilter::SAMPLES`.
const PREFILTER_SAMPLES: u32 = 64u;

// One pass: the face (0..6, +X -X +Y -Y +Z -Z), the level's face side, the source cube's
// face side and the level's roughness (`pbr::gpu::PrefilterPassUniform`).
struct PrefilterPass {
    face: u32,
    side: u32,
    source_side: f32,
    roughness: f32,
};

@group(0) @binding(0) var<uniform> prefilter_pass: PrefilterPass;
@group(0) @binding(1) var prefilter_source: texture_cube<f32>;
@group(0) @binding(2) var prefilter_sampler: sampler;

// The unit direction through `uv` of `face` (`environment::cube_face_direction`): the
// face's axis plus its (sc, tc) axes of the Vulkan cube table times 2·uv − 1.
fn cube_face_direction(face: u32, uv: vec2f) -> vec3f {
    var axis = array<vec3f, 6>(vec3f(1.0, 0.0, 0.0), vec3f(-1.0, 0.0, 0.0), vec3f(0.0, 1.0, 0.0),
        vec3f(0.0, -1.0, 0.0), vec3f(0.0, 0.0, 1.0), vec3f(0.0, 0.0, -1.0));
    var sc = array<vec3f, 6>(vec3f(0.0, 0.0, -1.0), vec3f(0.0, 0.0, 1.0), vec3f(1.0, 0.0, 0.0),
        vec3f(1.0, 0.0, 0.0), vec3f(1.0, 0.0, 0.0), vec3f(-1.0, 0.0, 0.0));
    var tc = array<vec3f, 6>(vec3f(0.0, -1.0, 0.0), vec3f(0.0, -1.0, 0.0), vec3f(0.0, 0.0, 1.0),
        vec3f(0.0, 0.0, -1.0), vec3f(0.0, -1.0, 0.0), vec3f(0.0, -1.0, 0.0));
    let st = 2.0 * uv - 1.0;
    return normalize(axis[face] + sc[face] * st.x + tc[face] * st.y);
}

@fragment
fn fs_prefilter(@builtin(position) pixel: vec4f) -> @location(0) vec4f {
    let side = f32(prefilter_pass.side);
    let r = cube_face_direction(prefilter_pass.face, pixel.xy / side);
    // Level 0 is the source, read at the mip level of this level's texel size.
    if prefilter_pass.roughness <= 0.0 {
        let lod = max(log2(prefilter_pass.source_side / side), 0.0);
        return vec4f(textureSampleLevel(prefilter_source, prefilter_sampler, r, lod).rgb, 1.0);
    }
    let alpha = max(prefilter_pass.roughness * prefilter_pass.roughness, MIN_ALPHA);
    // A frame around r for the half vectors sampled around +z.
    let up = select(vec3f(0.0, 0.0, 1.0), vec3f(1.0, 0.0, 0.0), abs(r.z) > 0.999);
    let t = normalize(cross(up, r));
    let b = cross(r, t);
    // The solid angle of one source texel at level 0.
    let texel = 4.0 * PBR_PI / (6.0 * prefilter_pass.source_side * prefilter_pass.source_side);
    let top = log2(prefilter_pass.source_side);
    var sum = vec3f(0.0);
    var total = 0.0;
    for (var i = 0u; i < PREFILTER_SAMPLES; i++) {
        let hz = ggx_half_vector(hammersley(i, PREFILTER_SAMPLES), alpha);
        let h = t * hz.x + b * hz.y + r * hz.z;
        let l = 2.0 * hz.z * h - r;
        let r_l = dot(r, l);
        if r_l <= 0.0 {
            continue;
        }
        // pdf(l) = D(h)/4 with n = v; the sample stands for 1/(N·pdf) of the sphere.
        let pdf = ggx_distribution(hz.z, alpha) * 0.25;
        let share = 1.0 / (f32(PREFILTER_SAMPLES) * pdf);
        let lod = clamp(0.5 * log2(share / texel), 0.0, top);
        sum += textureSampleLevel(prefilter_source, prefilter_sampler, l, lod).rgb * r_l;
        total += r_l;
    }
    return vec4f(sum / max(total, 1e-6), 1.0);
}
