// Lit surfaces: the lecture's Phong lighting model with the Blinn half vector, environment
// reflections, and surface detail (splatting, bump, normal and displacement mapping).
// CPU twins: `mappa::math::blinn_phong` and the technique modules.
// #import frame
// #import environment
// #import bump
// #import normal_map
// #import displacement
// #import splatting
// #import parallax
// #import shadows
// #import pbr_light

// Each pipeline is specialised for one set of features (`render::pipelines::features`; the
// constants below are read back against those by tests/wgsl.rs), so the
// shader compiler drops every path a material does not use: bits 0-6 surface detail, 7 a
// base texture (on lavapipe a sample costs a texel-filtering routine a pixel, so a
// material without a texture samples nothing),
// 8-10 the environment mode, 12 unlit, 13 the clip plane (mirror views), 14 an opaque
// pipeline (alpha written as 1), 16-19 the number
// of lights, 20-22 a debug view, 23-30 which lights are point lights.
override FEATURES: u32 = 0u;
// Bits 32 and up of the Rust key (`features::HIGH_SHIFT`): material maps and modes.
override FEATURES_HIGH: u32 = 0u;
const FLAG_HI_EMISSIVE_MAP: u32 = 1u;
const FLAG_HI_OCCLUSION_MAP: u32 = 2u;
const FLAG_HI_ALPHA_MASK: u32 = 4u;
const FLAG_HI_DOUBLE_SIDED: u32 = 8u;
const FLAG_HI_METALLIC_ROUGHNESS: u32 = 16u;
const FLAG_HI_METALLIC_ROUGHNESS_MAP: u32 = 32u;
const FLAG_HI_VERTEX_EXTRA: u32 = 64u;
const FLAG_HI_ALPHA_TO_COVERAGE: u32 = 128u;
const FLAG_HI_SHADOWS: u32 = 256u;
const FLAG_HI_PBR: u32 = 512u;
// Bit 45: a physically based object lit by its own probe (its material's cube holds the
// probe's prefiltered cube).
const FLAG_HI_PROBE_LIGHT: u32 = 8192u;
// A pixel probe's pipeline (`mappa explain`): fragments write one of `probe`'s records.
const FLAG_HI_PIXEL_PROBE: u32 = 16384u;

const FLAG_BUMP: u32 = 1u;
const FLAG_NORMAL_TANGENT: u32 = 2u;
const FLAG_NORMAL_OBJECT: u32 = 4u;
const FLAG_TWO_CHANNEL: u32 = 8u;
const FLAG_DISPLACE: u32 = 16u;
const FLAG_SPLAT: u32 = 32u;
const FLAG_HEIGHT_BLEND: u32 = 64u;
const FLAG_BASE_TEXTURE: u32 = 128u;
const FLAG_PARALLAX: u32 = 2048u;
const FLAG_UNLIT: u32 = 4096u;
const FLAG_CLIP: u32 = 8192u;
const FLAG_OPAQUE: u32 = 16384u;
const ENV_SHIFT: u32 = 8u;
const LIGHT_SHIFT: u32 = 16u;
const DEBUG_SHIFT: u32 = 20u;
const POINT_LIGHT_SHIFT: u32 = 23u;

fn has(flag: u32) -> bool {
    return (FEATURES & flag) != 0u;
}

fn has_high(flag: u32) -> bool {
    return (FEATURES_HIGH & flag) != 0u;
}

// What a pixel probe reads back (`render::probe`, `explain`): the fragment's inputs and the
// intermediate values of its shading, one vec4 a record; a probe pass writes the record
// `frame.light_count.z`, its bits in an RGBA32Uint target (renderable on every backend,
// where RGBA32Float is not on GL). Other pipelines never write it (`record` is dead code
// there: the bit is a pipeline constant). The numbers are `render::probe::record`'s.
const PROBE_RECORDS: u32 = 82u;
// Where light i's shadow-map records (two a light) and filter records (five) begin.
const PROBE_SHADOW_0: u32 = 26u;
const PROBE_FILTER_0: u32 = 42u;
var<private> probe: array<vec4f, PROBE_RECORDS>;

fn record(k: u32, value: vec4f) {
    if has_high(FLAG_HI_PIXEL_PROBE) {
        probe[k] = value;
    }
}

// What a probe pipeline's entry point writes after the shading wrote `c`: the record this
// pass reads back (record 11 is the shaded colour itself).
fn probe_output(c: vec4f) -> vec4u {
    probe[11] = c;
    return bitcast<vec4u>(probe[min(frame.light_count.z, PROBE_RECORDS - 1u)]);
}

fn env_mode() -> u32 {
    return (FEATURES >> ENV_SHIFT) & 7u;
}

fn light_count() -> u32 {
    return min((FEATURES >> LIGHT_SHIFT) & 15u, MAX_LIGHTS);
}

// Whether light i is a point light (bits 23-30; clear = directional).
fn is_point_light(i: u32) -> bool {
    return ((FEATURES >> (POINT_LIGHT_SHIFT + i)) & 1u) != 0u;
}

// The debug view (`render::DebugView::code`), bits 20-22: 0 = the shaded scene.
fn debug_mode() -> u32 {
    return (FEATURES >> DEBUG_SHIFT) & 7u;
}

// The physically based debug view (`DebugView::pbr_code`), bits 42-44 of the features.
const PBR_DEBUG_SHIFT_HIGH: u32 = 10u;

fn pbr_debug_mode() -> u32 {
    return (FEATURES_HIGH >> PBR_DEBUG_SHIFT_HIGH) & 7u;
}

struct Object {
    model: mat4x4f,
    // Inverse transpose of the model matrix's upper 3x3, in a mat4 for alignment.
    normal: mat4x4f,
};

struct Material {
    base_color: vec4f,
    // rgb: specular reflectance k_s; a: shininess.
    specular: vec4f,
    // xy: UV scale; z: 1 = unlit (texture * colour, no lighting); w: unused.
    params: vec4f,
    // x: environment mode (0 none, 1 cube, 2 sphere map, 3 matcap, 4 planar mirror; the
    // pipeline's FEATURES decide); y: reflectivity k (c = mix(lit, environment, k)).
    env: vec4f,
    // x: bump strength; y: displacement scale; z: displacement bias.
    detail: vec4f,
    // Tiling of the four splat layers.
    splat_tiling: vec4f,
    // xy: one height-map texel in UV units.
    texel: vec4f,
    // x: parallax depth (UV units); y: search steps; z: refinement halvings.
    parallax: vec4f,
    // rgb: emitted light (linear); a: the alpha cutoff of masked materials.
    emissive: vec4f,
    // xy: factors of the decoded normal map's x and y (glTF's scale, y negated for
    // green-down maps); z: occlusion strength.
    maps: vec4f,
    // x: metallic, y: roughness factors (metallic-roughness materials).
    metallic_roughness: vec4f,
    // xy: cos and sin of the UV rotation; zw: the UV offset.
    uv_transform: vec4f,
    // The UV set (0 or 1) of the base colour, normal, occlusion and emissive maps.
    uv_sets: vec4f,
    map_uv: array<vec4f, 10>,
};

@group(1) @binding(0) var<storage, read> objects: array<Object>;
@group(2) @binding(0) var<uniform> material: Material;
@group(2) @binding(1) var base_texture: texture_2d<f32>;
@group(2) @binding(2) var base_sampler: sampler;
@group(2) @binding(3) var env_cube: texture_cube<f32>;
@group(2) @binding(4) var env_cube_sampler: sampler;
// Sphere map / matcap image, or the planar mirror's reflection image.
@group(2) @binding(5) var env_image: texture_2d<f32>;
@group(2) @binding(6) var env_image_sampler: sampler;
@group(2) @binding(7) var height_map: texture_2d<f32>;
@group(2) @binding(8) var height_sampler: sampler;
@group(2) @binding(9) var normal_map: texture_2d<f32>;
@group(2) @binding(10) var normal_sampler: sampler;
@group(2) @binding(11) var splat_control: texture_2d<f32>;
@group(2) @binding(12) var splat_control_sampler: sampler;
// Bindings 13-16 are the material inputs' (`frame::material`): the splat layers
// (splatting.wgsl) and the height map's slope map (bump.wgsl).
@group(2) @binding(17) var emissive_map: texture_2d<f32>;
@group(2) @binding(18) var emissive_sampler: sampler;
@group(2) @binding(19) var occlusion_map: texture_2d<f32>;
@group(2) @binding(20) var occlusion_sampler: sampler;
// glTF's metallicRoughnessTexture: blue metallic, green roughness.
@group(2) @binding(21) var metallic_roughness_map: texture_2d<f32>;
@group(2) @binding(22) var metallic_roughness_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3f,
    @location(1) normal: vec3f,
    @location(2) uv: vec2f,
    @location(3) tangent: vec4f,
};

struct VertexOut {
    @builtin(position) clip: vec4f,
    @location(0) world_pos: vec3f,
    @location(1) normal: vec3f,
    @location(2) uv: vec2f,
    @location(3) clip_pos: vec4f,
    // The position before displacement (surface derivatives for recomputed normals).
    @location(4) base_world_pos: vec3f,
    @location(5) tangent: vec4f,
    // The mesh's own UVs (splat control map).
    @location(6) mesh_uv: vec2f,
    @location(7) @interpolate(flat) object: u32,
};

fn height_at(uv: vec2f) -> f32 {
    return textureSampleLevel(height_map, height_sampler, uv, 0.0).r;
}

// VertexOut plus the object's normal matrix (columns, flat): the interface of pipelines
// with object-space normal maps, whose fragments would otherwise read the matrix from
// `objects` per pixel (on lavapipe a gather: the flat index is not known to be the same
// across the SIMD lanes). Only those pipelines pay for the nine extra varyings. WGSL
// interface structs cannot nest, so the fields up to `object` repeat VertexOut's, in its
// order (fs_object_normals rebuilds a VertexOut from them).
struct VertexOutObjectNormals {
    @builtin(position) clip: vec4f,
    @location(0) world_pos: vec3f,
    @location(1) normal: vec3f,
    @location(2) uv: vec2f,
    @location(3) clip_pos: vec4f,
    @location(4) base_world_pos: vec3f,
    @location(5) tangent: vec4f,
    @location(6) mesh_uv: vec2f,
    @location(7) @interpolate(flat) object: u32,
    @location(8) @interpolate(flat) normal_x: vec3f,
    @location(9) @interpolate(flat) normal_y: vec3f,
    @location(10) @interpolate(flat) normal_z: vec3f,
};

@vertex
fn vs_main(in: VertexIn, @builtin(instance_index) object: u32) -> VertexOut {
    return vertex(in, object);
}

@vertex
fn vs_object_normals(in: VertexIn, @builtin(instance_index) object: u32) -> VertexOutObjectNormals {
    let v = vertex(in, object);
    let m = objects[object].normal;
    return VertexOutObjectNormals(v.clip, v.world_pos, v.normal, v.uv, v.clip_pos, v.base_world_pos,
        v.tangent, v.mesh_uv, v.object, m[0].xyz, m[1].xyz, m[2].xyz);
}

fn vertex(in: VertexIn, object: u32) -> VertexOut {
    let o = objects[object];
    let uv = material_uv(in.uv);
    var position = in.position;
    // P_new = P_old + h N, h = scale * height + bias (explicit LOD in the vertex stage).
    if has(FLAG_DISPLACE) {
        let h = material.detail.y * height_at(uv) + material.detail.z;
        position += h * normalize(in.normal);
    }
    let world = o.model * vec4f(position, 1.0);
    var out: VertexOut;
    out.clip = frame.view_proj * world;
    out.world_pos = world.xyz;
    out.base_world_pos = (o.model * vec4f(in.position, 1.0)).xyz;
    // The tangent frame, unit and orthogonal at the vertex (Gram-Schmidt here, once a
    // vertex); fragments use it as interpolated (`detail_normal`).
    let n = unit((o.normal * vec4f(in.normal, 0.0)).xyz);
    let t = (o.model * vec4f(in.tangent.xyz, 0.0)).xyz;
    let t_perp = t - n * dot(n, t);
    out.normal = n;
    out.tangent = vec4f(t_perp * inverseSqrt(max(dot(t_perp, t_perp), 1e-30)), in.tangent.w);
    out.uv = uv;
    out.mesh_uv = in.uv;
    out.clip_pos = out.clip;
    out.object = object;
    return out;
}

// uv' = offset + R (scale * uv), R = [[cos, sin], [-sin, cos]] (KHR_texture_transform;
// CPU twin `math::texture_transform`).
fn material_uv(uv: vec2f) -> vec2f {
    let s = uv * material.params.xy;
    let r = material.uv_transform;
    return vec2f(r.x * s.x + r.y * s.y, r.x * s.y - r.y * s.x) + r.zw;
}

// What the second vertex stream gives a fragment: COLOR_0 and the second UV set (the
// material's transform applied); white and the first set for meshes without it.
struct Extra {
    color: vec4f,
    uv1: vec2f,
};

struct VertexExtraIn {
    @location(4) color: vec4f,
    @location(5) uv1: vec2f,
};

// VertexOut plus the second stream (pipelines with `VERTEX_EXTRA` only).
struct VertexOutExtra {
    @builtin(position) clip: vec4f,
    @location(0) world_pos: vec3f,
    @location(1) normal: vec3f,
    @location(2) uv: vec2f,
    @location(3) clip_pos: vec4f,
    @location(4) base_world_pos: vec3f,
    @location(5) tangent: vec4f,
    @location(6) mesh_uv: vec2f,
    @location(7) @interpolate(flat) object: u32,
    @location(8) color: vec4f,
    @location(9) uv1: vec2f,
};

@vertex
fn vs_extra(in: VertexIn, extra: VertexExtraIn, @builtin(instance_index) object: u32) -> VertexOutExtra {
    let v = vertex(in, object);
    return VertexOutExtra(v.clip, v.world_pos, v.normal, v.uv, v.clip_pos, v.base_world_pos,
        v.tangent, v.mesh_uv, v.object, extra.color, material_uv(extra.uv1));
}

@fragment
fn fs_extra(in: VertexOutExtra, @builtin(front_facing) front: bool) -> @location(0) vec4f {
    return extra_fragment(in, front);
}

@fragment
fn fs_extra_probe(in: VertexOutExtra, @builtin(front_facing) front: bool) -> @location(0) vec4u {
    return probe_output(extra_fragment(in, front));
}

fn extra_fragment(in: VertexOutExtra, front: bool) -> vec4f {
    let v = VertexOut(in.clip, in.world_pos, in.normal, in.uv, in.clip_pos, in.base_world_pos,
        in.tangent, in.mesh_uv, in.object);
    let m = objects[in.object].normal;
    return fragment(v, Extra(in.color, in.uv1), front, mat3x3f(m[0].xyz, m[1].xyz, m[2].xyz));
}

// The UV map `k` (base colour, normal, occlusion, emissive, metallic-roughness) of set
// `uv_set` (0 or 1) reads: the set's UV, the material's transform applied, then the map's
// own (glTF's per-texture KHR_texture_transform, `MaterialData::map_uv`; identity
// elsewhere).
fn map_uv(k: u32, uv_set: f32, in: VertexOut, extra: Extra) -> vec2f {
    let uv = select(in.uv, extra.uv1, uv_set > 0.5);
    let m = material.map_uv[2u * k];
    return mat2x2f(m.xy, m.zw) * uv + material.map_uv[2u * k + 1u].xy;
}

// c = ambient*albedo + sum att*I*(albedo*max(n.l,0) + ks*max(n.h,0)^shininess), h = normalize(l+v).
// With d = eye - p, v = d/|d| and h = normalize(l |d| + d), so n.h = n.w / |w|: the same
// vectors for two square roots and one division a light (on lavapipe a normalize is a
// square root and three divisions).
// A light that reaches the surface (n.l > 0) is dimmed by its shadow map where `shadow`
// says the surface receives shadows (techniques.md §12; looked up only there, since the
// lookup is the dearest part of a shadowed frame).
struct ShadowInput {
    receive: bool,
    // The geometric normal, facing the viewer (the lookup's normal offset).
    geometric: vec3f,
    pixel: vec2f,
};

// What reaches p (shading normal n) from light k through its shadow map: 1 for a light
// that casts none (a pipeline constant: no code), a surface that does not receive, or one
// the light does not face.
fn light_visibility(k: u32, n: vec3f, p: vec3f, shadow: ShadowInput) -> f32 {
    if shadow_kind(k) == 0u || k >= light_count() || !shadow.receive {
        return 1.0;
    }
    var l = -frame.lights[k].position.xyz;
    if is_point_light(k) {
        l = frame.lights[k].position.xyz - p;
    }
    if dot(n, l) <= 0.0 {
        return 1.0;
    }
    return shadow_visibility(k, p, shadow.geometric, shadow.pixel);
}

// Each light's shadow at p, looked up before the light loop with a constant light index:
// inside the loop the index is a variable, and lavapipe then ran the lookup several times
// slower (BENCHMARKS.md, 2026-12-20: shadow lookups out of the light loop).
struct Visibilities {
    lo: vec4f,
    hi: vec4f,
};

fn visibilities(n: vec3f, p: vec3f, shadow: ShadowInput) -> Visibilities {
    return Visibilities(
        vec4f(light_visibility(0u, n, p, shadow), light_visibility(1u, n, p, shadow),
            light_visibility(2u, n, p, shadow), light_visibility(3u, n, p, shadow)),
        vec4f(light_visibility(4u, n, p, shadow), light_visibility(5u, n, p, shadow),
            light_visibility(6u, n, p, shadow), light_visibility(7u, n, p, shadow)));
}

fn visible(v: Visibilities, i: u32) -> f32 {
    return select(v.hi[i & 3u], v.lo[i & 3u], i < 4u);
}

// The unit direction from p towards light i and the radiance it brings there (CPU twin:
// `math::light_incidence`).
struct Incidence {
    l: vec3f,
    radiance: vec3f,
};

fn light_incidence(i: u32, p: vec3f) -> Incidence {
    let light = frame.lights[i];
    if !is_point_light(i) {
        // Unit length (normalised on the CPU).
        return Incidence(-light.position.xyz, light.color.rgb);
    }
    let to_light = light.position.xyz - p;
    let dist = length(to_light);
    let a = light.attenuation;
    let l = to_light * (1.0 / max(dist, 1e-6));
    // glTF's range cut-off, clamp(1 - (d/range)^4, 0, 1) (`math::range_window`), with
    // 1/range in colour.w (0: no range, the window is 1).
    let x = dist * light.color.w;
    let x2 = x * x;
    let window = clamp(1.0 - x2 * x2, 0.0, 1.0);
    let falloff = window / max(a.x + a.y * dist + a.z * dist * dist, 1e-6);
    return Incidence(l, light.color.rgb * falloff * spot_cone(dot(light.spot.xyz, -l), a.w, light.spot.w));
}

fn shade_blinn_phong(n: vec3f, p: vec3f, eye: vec3f, albedo: vec3f, ks: vec3f, shininess: f32, ao: f32, shadow: ShadowInput) -> vec3f {
    let d = eye - p;
    let eye_distance = length(d);
    // The ambient term is the one occlusion darkens (`ao`, `occlusion_factor`).
    var c = frame.ambient.rgb * ao * albedo;
    let seen = visibilities(n, p, shadow);
    record(9u, seen.lo);
    record(10u, seen.hi);
    for (var i = 0u; i < light_count(); i++) {
        let light = light_incidence(i, p);
        let l = light.l;
        let ndl = dot(n, l);
        if ndl > 0.0 {
            let radiance = light.radiance * visible(seen, i);
            let w = l * eye_distance + d;
            let ndh = dot(n, w) / max(length(w), 1e-30);
            let spec = pow(max(ndh, 0.0), shininess);
            c += radiance * (albedo * ndl + ks * spec);
        }
    }
    return c;
}

// glTF's metallic-roughness surface (techniques.md §13; CPU twin `pbr::shade_pbr`): the
// light around it, c_diff·A(n) + S·L_pre(r, ρ) times `ao` (A: the environment's E/π;
// L_pre: the environment prefiltered at the roughness ρ, along the mirrored view r; both
// the uniform ambient without an environment; S the lobe's albedo from the split-sum
// table, energy compensated), plus π·f·E·(n·l) per light, each dimmed by its shadow map.
fn shade_pbr(n: vec3f, p: vec3f, eye: vec3f, s: PbrSurface, ao: f32, shadow: ShadowInput) -> vec3f {
    let v = unit(eye - p);
    let r = 2.0 * dot(n, v) * n - v;
    let ab = split_sum_at(dot(n, v), s.roughness);
    let specular = specular_albedo(pbr_f0(s), ab);
    let around = surrounding_light(n);
    let along = specular_light(r, s.roughness);
    record(15u, vec4f(around, 0.0));
    record(16u, vec4f(along, 0.0));
    record(17u, vec4f(ab, 0.0, 0.0));
    var c = ao * (pbr_diffuse(s) * around + specular * along);
    let seen = visibilities(n, p, shadow);
    record(9u, seen.lo);
    record(10u, seen.hi);
    for (var i = 0u; i < light_count(); i++) {
        let light = light_incidence(i, p);
        let ndl = dot(n, light.l);
        if ndl > 0.0 {
            c += PBR_PI * pbr_brdf(n, v, light.l, s) * light.radiance * (ndl * visible(seen, i));
        }
    }
    return c;
}

// The specular light along r of a surface of `roughness`: its own probe's prefiltered
// cube (the material's cube, level roughness·(levels - 1)) for an object lit by its
// probe, else the scene environment's (`surrounding_specular`).
fn specular_light(r: vec3f, roughness: f32) -> vec3f {
    if has_high(FLAG_HI_PROBE_LIGHT) {
        let lod = clamp(roughness, 0.0, 1.0) * (PREFILTER_LEVELS - 1.0);
        return textureSampleLevel(env_cube, env_cube_sampler, r, lod).rgb;
    }
    return surrounding_specular(r, roughness);
}

// What a physically based debug view shows at a surface (`DebugView::pbr_code`): 1 its
// roughness, 2 its metallic, 3 the light around's diffuse part, 4 its specular part (the
// two terms of `shade_pbr` before the lights), 5 the split-sum table's (A, B).
fn pbr_debug_color(mode: u32, n: vec3f, p: vec3f, eye: vec3f, s: PbrSurface, ao: f32) -> vec3f {
    let v = unit(eye - p);
    let ab = split_sum_at(dot(n, v), s.roughness);
    switch mode {
        case 1u: {
            return vec3f(s.roughness);
        }
        case 2u: {
            return vec3f(s.metallic);
        }
        case 3u: {
            return ao * pbr_diffuse(s) * surrounding_light(n);
        }
        case 4u: {
            let r = 2.0 * dot(n, v) * n - v;
            return ao * specular_albedo(pbr_f0(s), ab) * specular_light(r, s.roughness);
        }
        default: {
            return vec3f(ab, 0.0);
        }
    }
}

// A spot light's cone: t = clamp((cos θ - cos outer) / (cos inner - cos outer), 0, 1), t²
// (CPU twin `math::spot_cone`); 1 for point lights (cos outer = -2, cos inner = -1).
fn spot_cone(cos_angle: f32, cos_inner: f32, cos_outer: f32) -> f32 {
    let t = clamp((cos_angle - cos_outer) / max(cos_inner - cos_outer, 1e-4), 0.0, 1.0);
    return t * t;
}

// The environment seen along the reflection of the view ray (or, for a planar mirror,
// the mirror image at this pixel's projective coordinates).
fn environment(mode: u32, n: vec3f, p: vec3f, clip_pos: vec4f) -> vec3f {
    let v = normalize(frame.camera_pos.xyz - p);
    let r = reflect_view(v, n);
    switch mode {
        case 1u: {
            return textureSample(env_cube, env_cube_sampler, r).rgb;
        }
        case 2u: {
            return textureSample(env_image, env_image_sampler, sphere_map_uv_lecture(r)).rgb;
        }
        case 3u: {
            let r_view = (frame.view * vec4f(r, 0.0)).xyz;
            return textureSample(env_image, env_image_sampler, matcap_uv(r_view)).rgb;
        }
        default: {
            // Projective texture coordinates from the main camera: NDC -> [0, 1], y down.
            let ndc = clip_pos.xy / clip_pos.w;
            let uv = vec2f(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
            return textureSample(env_image, env_image_sampler, uv).rgb;
        }
    }
}

// The shading normal: the interpolated normal, perturbed by displacement (recomputed from
// the height field), bump mapping and/or the normal map, in that order.
// The tangent frame (n, t, b = w n x t: t along +u, b up the image, glTF's frame) is used
// as interpolated, not renormalised per pixel,
// as MikkTSpace prescribes for the pixel stage: it is unit and orthogonal at the vertices
// (`vertex`), and every path below normalises what it builds from it (on lavapipe each
// normalisation is a square root and a division a pixel).
fn detail_normal(in: VertexOut, normal_uv: vec2f, derivatives: array<vec3f, 2>, object_normal: mat3x3f) -> vec3f {
    var n = in.normal;
    let t = in.tangent.xyz;
    let b = in.tangent.w * cross(n, t);
    var slope = vec2f(0.0);
    if has(FLAG_DISPLACE) || has(FLAG_BUMP) {
        slope = height_slope_at(in.uv);
        record(12u, vec4f(slope, 0.0, 0.0));
    }
    if has(FLAG_DISPLACE) {
        // h_u, h_v per unit of u and v, by central differences (slope / texel size).
        let s = material.detail.y;
        let h_u = s * slope.x / material.texel.x;
        let h_v = s * slope.y / material.texel.y;
        n = displaced_normal(unit(n), derivatives[0], derivatives[1], h_u, h_v);
    }
    if has(FLAG_BUMP) {
        // b_u, b_v: central differences in texel space times the strength, along +u and
        // +v (down the image), so the frame's axes are t and -b.
        let k = material.detail.x;
        n = bump_normal_orthonormal(n, t, -b, k * slope.x, k * slope.y);
    }
    let two = has(FLAG_TWO_CHANNEL);
    if has(FLAG_NORMAL_TANGENT) {
        let texel = textureSample(normal_map, normal_sampler, normal_uv);
        record(13u, texel);
        let m = decode_normal_direction(texel.rgb, two);
        // glTF's scale on x and y, and the green axis's sign (`NormalMapData`).
        n = tangent_to_world(m * vec3f(material.maps.xy, 1.0), t, b, n);
    } else if has(FLAG_NORMAL_OBJECT) {
        let texel = textureSample(normal_map, normal_sampler, in.uv);
        record(13u, texel);
        let m = decode_normal_direction(texel.rgb, two);
        n = unit(object_normal * m);
    } else if !has(FLAG_BUMP) && !has(FLAG_DISPLACE) {
        n = unit(n);
    }
    return n;
}

// The surface colour: the base texture, or the splatted layers.
fn surface_color(in: VertexOut, base_uv: vec2f) -> vec4f {
    if has(FLAG_SPLAT) {
        let w0 = textureSample(splat_control, splat_control_sampler, in.mesh_uv);
        let k = material.splat_tiling;
        let l0 = textureSample(splat_layers, splat_layers_sampler, in.mesh_uv * k.x, 0);
        let l1 = textureSample(splat_layers, splat_layers_sampler, in.mesh_uv * k.y, 1);
        let l2 = textureSample(splat_layers, splat_layers_sampler, in.mesh_uv * k.z, 2);
        let l3 = textureSample(splat_layers, splat_layers_sampler, in.mesh_uv * k.w, 3);
        let blend = has(FLAG_HEIGHT_BLEND);
        let w = splat_weights(w0, vec4f(l0.a, l1.a, l2.a, l3.a), blend);
        let c = l0.rgb * w.x + l1.rgb * w.y + l2.rgb * w.z + l3.rgb * w.w;
        record(18u, w0);
        record(19u, l0);
        record(20u, l1);
        record(21u, l2);
        record(22u, l3);
        record(4u, vec4f(c, 1.0));
        return vec4f(c, 1.0) * material.base_color;
    }
    if !has(FLAG_BASE_TEXTURE) {
        record(4u, vec4f(1.0));
        return material.base_color;
    }
    let texel = textureSample(base_texture, base_sampler, base_uv);
    record(4u, texel);
    return texel * material.base_color;
}

// The math behind the techniques, as colour (the viewer's debug views).
fn debug_color(mode: u32, in: VertexOut, n: vec3f) -> vec3f {
    let v = normalize(frame.camera_pos.xyz - in.world_pos);
    let r = reflect_view(v, n);
    switch mode {
        case 1u: {
            return n * 0.5 + vec3f(0.5);
        }
        case 2u: {
            let n0 = normalize(in.normal);
            let t = normalize(in.tangent.xyz - n0 * dot(n0, in.tangent.xyz));
            let b = in.tangent.w * cross(n0, t);
            return vec3f(dot(n, t), dot(n, b), dot(n, n0)) * 0.5 + vec3f(0.5);
        }
        case 3u: {
            let a = abs(r);
            var axis = vec3f(0.0, 0.0, select(0.35, 1.0, r.z > 0.0));
            if a.x >= a.y && a.x >= a.z {
                axis = vec3f(select(0.35, 1.0, r.x > 0.0), 0.0, 0.0);
            } else if a.y >= a.z {
                axis = vec3f(0.0, select(0.35, 1.0, r.y > 0.0), 0.0);
            }
            return axis;
        }
        case 4u: {
            return vec3f(sphere_map_uv_lecture(r), 0.0);
        }
        case 5u: {
            if !has(FLAG_SPLAT) {
                return vec3f(0.0);
            }
            let w0 = textureSample(splat_control, splat_control_sampler, in.mesh_uv);
            let w = splat_weights(w0, vec4f(1.0), false);
            return w.xyz + vec3f(w.w * 0.5);
        }
        default: {
            return vec3f(1.0, 0.0, 1.0);
        }
    }
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4f {
    return main_fragment(in, front);
}

// The pixel probes' entry points (`features::PIXEL_PROBE`): each runs its twin's shading.
@fragment
fn fs_main_probe(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4u {
    return probe_output(main_fragment(in, front));
}

fn main_fragment(in: VertexOut, front: bool) -> vec4f {
    // Pipelines with object-space normal maps use fs_object_normals; this read is dead
    // code everywhere else.
    let m = objects[in.object].normal;
    return fragment(in, Extra(vec4f(1.0), in.uv), front, mat3x3f(m[0].xyz, m[1].xyz, m[2].xyz));
}

@fragment
fn fs_object_normals(in: VertexOutObjectNormals, @builtin(front_facing) front: bool) -> @location(0) vec4f {
    return object_normals_fragment(in, front);
}

@fragment
fn fs_object_normals_probe(in: VertexOutObjectNormals, @builtin(front_facing) front: bool) -> @location(0) vec4u {
    return probe_output(object_normals_fragment(in, front));
}

fn object_normals_fragment(in: VertexOutObjectNormals, front: bool) -> vec4f {
    let v = VertexOut(in.clip, in.world_pos, in.normal, in.uv, in.clip_pos, in.base_world_pos,
        in.tangent, in.mesh_uv, in.object);
    return fragment(v, Extra(vec4f(1.0), v.uv), front, mat3x3f(in.normal_x, in.normal_y, in.normal_z));
}

// The lookups of a parallax-mapped surface, moved to where the view ray meets its carved
// height field (`parallax_occlusion_uv`): the eye direction in the texture's frame as
// interpolated (+u = t, +v = -b, down the image, where b = w n x t runs up it; n).
fn parallax_lookup(in: VertexOut) -> vec2f {
    let v = frame.camera_pos.xyz - in.world_pos;
    let n = in.normal;
    let t = in.tangent.xyz;
    let b = in.tangent.w * cross(n, t);
    let v_ts = normalize(vec3f(dot(v, t), -dot(v, b), dot(v, n)));
    let p = material.parallax;
    return parallax_occlusion_uv(in.uv, v_ts, p.x, u32(p.y), u32(p.z));
}

// The shaded fragment; `object_normal` maps object-space normals to world space.
fn fragment(surface: VertexOut, extra: Extra, front: bool, object_normal: mat3x3f) -> vec4f {
    if has(FLAG_CLIP) && dot(frame.clip_plane.xyz, surface.world_pos) + frame.clip_plane.w < 0.0 {
        discard;
    }
    record(0u, vec4f(surface.world_pos, f32(surface.object)));
    record(1u, vec4f(surface.normal, select(0.0, 1.0, front)));
    record(2u, surface.tangent);
    record(3u, vec4f(surface.uv, surface.mesh_uv));
    record(14u, vec4f(surface.clip.xyz, surface.clip_pos.w));
    var in = surface;
    if has(FLAG_PARALLAX) {
        in.uv = parallax_lookup(surface);
    }
    // Without the second stream every map reads the first set (parallax-moved).
    var second = extra;
    if !has_high(FLAG_HI_VERTEX_EXTRA) {
        second.uv1 = in.uv;
    }
    let base = surface_color(in, map_uv(0u, material.uv_sets.x, in, second)) * second.color;
    record(25u, second.color);
    // Alpha test (glTF's MASK): the fragment is dropped, or kept opaque. Multisampled,
    // the test becomes coverage: alpha sharpened around the cutoff to one pixel's width,
    // a = (alpha - cutoff) / fwidth(alpha) + 0.5, so the samples covered follow the
    // cut-out's edge inside the pixel.
    var coverage = 1.0;
    if has_high(FLAG_HI_ALPHA_TO_COVERAGE) {
        coverage = mask_coverage(base.a, material.emissive.a, fwidth(base.a));
    } else if has_high(FLAG_HI_ALPHA_MASK) && base.a < material.emissive.a {
        discard;
    }
    var emitted = material.emissive.rgb;
    if has_high(FLAG_HI_EMISSIVE_MAP) {
        emitted *= textureSample(emissive_map, emissive_sampler, map_uv(3u, material.uv_sets.w, in, second)).rgb;
    }
    var ao = 1.0;
    if has_high(FLAG_HI_OCCLUSION_MAP) {
        ao = occlusion_factor(textureSample(occlusion_map, occlusion_sampler, map_uv(2u, material.uv_sets.z, in, second)).r, material.maps.z);
    }
    record(6u, vec4f(emitted, coverage));
    let mode = env_mode();
    // Unlit surfaces skip lighting, not reflection: c = mix(base, environment, k).
    if has(FLAG_UNLIT) && mode == 0u {
        return vec4f(base.rgb + emitted, output_alpha(base.a, coverage));
    }
    var derivatives = array<vec3f, 2>(vec3f(0.0), vec3f(0.0));
    if has(FLAG_DISPLACE) {
        derivatives = surface_derivatives(in.base_world_pos, in.uv);
        record(23u, vec4f(derivatives[0], 0.0));
        record(24u, vec4f(derivatives[1], 0.0));
    }
    var n = detail_normal(in, map_uv(1u, material.uv_sets.y, in, second), derivatives, object_normal);
    if !front {
        n = -n;
    }
    record(5u, vec4f(n, ao));
    // The shadow maps are looked up from the geometric normal (facing the viewer, as the
    // shading normal does).
    let shadow = ShadowInput(receives_shadows(in.object), select(-1.0, 1.0, front) * unit(in.normal), in.clip.xy);
    let geometric = shadow.geometric;
    if has_high(FLAG_HI_PIXEL_PROBE) && shadow.receive {
        for (var i = 0u; i < MAX_LIGHTS; i++) {
            probe_shadow(i, in.world_pos, geometric, in.clip.xy);
        }
    }
    // Debug views keep cut-outs cut (their alpha is the coverage under alpha to coverage).
    let cut = select(1.0, coverage, has_high(FLAG_HI_ALPHA_TO_COVERAGE));
    if debug_mode() == 6u {
        // What reaches this point from lights 0, 1 and 2 through their shadow maps.
        var visible = vec3f(1.0);
        if shadow.receive {
            for (var i = 0u; i < min(light_count(), 3u); i++) {
                visible[i] = shadow_visibility(i, in.world_pos, geometric, in.clip.xy);
            }
        }
        return vec4f(visible, cut);
    }
    if debug_mode() == 7u {
        return vec4f(shadow_texels(in.world_pos, geometric, in.clip.xy), cut);
    }
    if debug_mode() != 0u {
        return vec4f(debug_color(debug_mode(), in, n), cut);
    }
    var env = vec3f(0.0);
    if mode != 0u && !has_high(FLAG_HI_PROBE_LIGHT) {
        env = environment(mode, n, in.world_pos, in.clip_pos);
    }
    record(7u, vec4f(env, f32(mode)));
    var c = base.rgb;
    if !has(FLAG_UNLIT) {
        var terms = BlinnPhongTerms(base.rgb, material.specular.rgb, material.specular.a);
        var mr = material.metallic_roughness.xy;
        if has_high(FLAG_HI_METALLIC_ROUGHNESS_MAP) {
            let mr_uv = map_uv(4u, material.metallic_roughness.z, in, second);
            mr *= textureSample(metallic_roughness_map, metallic_roughness_sampler, mr_uv).bg;
        }
        record(8u, vec4f(mr, in.uv));
        if pbr_debug_mode() != 0u {
            var shown = vec3f(0.0);
            if has_high(FLAG_HI_PBR) {
                shown = pbr_debug_color(pbr_debug_mode(), n, in.world_pos, frame.camera_pos.xyz, PbrSurface(base.rgb, mr.x, mr.y), ao);
            }
            return vec4f(shown, cut);
        }
        if has_high(FLAG_HI_PBR) {
            c = shade_pbr(n, in.world_pos, frame.camera_pos.xyz, PbrSurface(base.rgb, mr.x, mr.y), ao, shadow);
        } else {
            if has_high(FLAG_HI_METALLIC_ROUGHNESS) {
                terms = metallic_roughness_terms(base.rgb, mr.x, mr.y);
            }
            c = shade_blinn_phong(n, in.world_pos, frame.camera_pos.xyz, terms.albedo, terms.ks, terms.shininess, ao, shadow);
        }
    }
    if mode != 0u && !has_high(FLAG_HI_PROBE_LIGHT) {
        // The environment is light from around the surface: occlusion darkens it too. (An
        // object lit by its probe reflects it through its specular lobe instead.)
        c = mix(c, env * ao, material.env.y);
    }
    return vec4f(c + emitted, output_alpha(base.a, coverage));
}

// A pixel probe's records of light i's shadow map, every light up to MAX_LIGHTS (the
// probe draws the passes of casting lights only). Records PROBE_SHADOW_0 + 2i and the
// next: where p is found (uv, layer, its light depth z) and the lecture's comparison at
// that texel's centre, `lit = z - bias <= stored`, the stored depth found by bisection of
// comparisons (`stored_depth`). Records PROBE_FILTER_0 + 5i and the next four: what its
// PCF / PCSS filter took (`shadow_taps`). The costly ones are computed only in the pass
// that reads them back.
fn probe_shadow(i: u32, p: vec3f, n: vec3f, pixel: vec2f) {
    if shadow_kind(i) == 0u || i >= light_count() {
        return;
    }
    let probed = frame.light_count.z;
    let filter_records = PROBE_FILTER_0 + 5u * i;
    if probed >= filter_records && probed < filter_records + 5u {
        let taken = shadow_taps(i, p, n, pixel);
        record(filter_records, taken.disc);
        for (var g = 0u; g < 4u; g++) {
            record(filter_records + 1u + g, taken.taps[g]);
        }
        return;
    }
    let c = shadow_coord(i, p, n, cascade_noise(pixel));
    if !c.found {
        return;
    }
    let z = c.depth - shadows.lights[i].bias.x / c.range;
    record(PROBE_SHADOW_0 + 2u * i, vec4f(c.uv, f32(c.layer), c.depth));
    if probed == PROBE_SHADOW_0 + 2u * i + 1u {
        let side = shadows.atlas.x;
        let centre = (floor(c.uv * shadows.lights[i].eye.w * side) + 0.5) / side;
        record(PROBE_SHADOW_0 + 2u * i + 1u, vec4f(z, stored_depth(centre, c.layer), c.texel, 1.0));
    }
}

// Whether object `object`'s surfaces look up the shadow maps (pipelines of scenes with
// shadows; the flag is `ObjectUniform::receiving_shadows`).
fn receives_shadows(object: u32) -> bool {
    return has_high(FLAG_HI_SHADOWS) && objects[object].normal[0].w > 0.5;
}

// The shadow-texels debug view: the first casting light's map texels at p as a checker,
// tinted by the cascade or cube face that holds p (at screen pixel `pixel`: in a blend
// band the cascade is drawn per pixel).
fn shadow_texels(p: vec3f, n: vec3f, pixel: vec2f) -> vec3f {
    let tints = array<vec3f, 6>(vec3f(1.0, 0.35, 0.35), vec3f(0.35, 1.0, 0.35),
        vec3f(0.35, 0.35, 1.0), vec3f(1.0, 1.0, 0.35), vec3f(1.0, 0.35, 1.0), vec3f(0.35, 1.0, 1.0));
    for (var i = 0u; i < light_count(); i++) {
        if shadow_kind(i) == 0u {
            continue;
        }
        let c = shadow_coord(i, p, n, cascade_noise(pixel));
        if !c.found {
            return vec3f(0.2);
        }
        let texel = floor(c.uv * shadows.lights[i].eye.w * shadows.atlas.x);
        let odd = (i32(texel.x) + i32(texel.y)) & 1;
        let k = c.layer - u32(shadows.lights[i].info.x);
        return tints[min(k, 5u)] * select(1.0, 0.55, odd == 1);
    }
    return vec3f(0.2);
}

// A shadow caster's fragment (shadow maps' depth passes): alpha-tested and blended
// materials cut at their cutoff (blended: 0.5); the depth is `shadow_caster_depth`'s. Not
// run for the casters that cut nothing (`CasterDepth::Raster`: the rasteriser adds the same
// slope bias).
@fragment
fn fs_shadow(in: VertexOut) -> @builtin(frag_depth) f32 {
    let depth = shadow_caster_depth(in.clip.z);
    if has_high(FLAG_HI_ALPHA_MASK) || !has(FLAG_OPAQUE) {
        let alpha = surface_color(in, in.uv).a;
        let cutoff = select(0.5, material.emissive.a, has_high(FLAG_HI_ALPHA_MASK));
        if alpha < cutoff {
            discard;
        }
    }
    return depth;
}

// The coverage of an alpha-masked fragment under alpha to coverage: 0 below the cutoff by
// more than half a pixel's change of alpha, 1 above it, linear between.
fn mask_coverage(alpha: f32, cutoff: f32, width: f32) -> f32 {
    return clamp((alpha - cutoff) / max(width, 1e-4) + 0.5, 0.0, 1.0);
}

struct BlinnPhongTerms {
    albedo: vec3f,
    ks: vec3f,
    shininess: f32,
};

// A metallic-roughness surface as Blinn-Phong terms: albedo = base (1 - m),
// k_s = mix(0.04, base, m), shininess = 2 / a^2 - 2 with a = roughness^2, held to 1..=2048.
// CPU twin: `math::metallic_roughness_terms`.
fn metallic_roughness_terms(base: vec3f, metallic: f32, roughness: f32) -> BlinnPhongTerms {
    let m = clamp(metallic, 0.0, 1.0);
    let r = clamp(roughness, 0.0, 1.0);
    let a = max(r * r, 1e-3);
    let shininess = clamp(2.0 / (a * a) - 2.0, 1.0, 2048.0);
    return BlinnPhongTerms(base * (1.0 - m), mix(vec3f(0.04), base, m), shininess);
}

// glTF's ambient occlusion: ao = 1 + strength (r - 1). CPU twin: `math::occlusion_factor`.
fn occlusion_factor(r: f32, strength: f32) -> f32 {
    return 1.0 + strength * (r - 1.0);
}

// The alpha a fragment writes: the surface's for blended pipelines; 1 for opaque ones,
// which cover what is behind them whatever their texture's alpha (impostor captures read
// it as coverage); the mask's coverage under alpha to coverage.
fn output_alpha(a: f32, coverage: f32) -> f32 {
    if has_high(FLAG_HI_ALPHA_TO_COVERAGE) {
        return coverage;
    }
    return select(a, 1.0, has(FLAG_OPAQUE));
}
