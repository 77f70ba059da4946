// Lit surfaces: the lecture's Phong lighting model with the Blinn half vector, plus
// environment reflections. CPU twin: `mappa::math::blinn_phong`.
// Prepended by the renderer: render/frame.wgsl, techniques/environment/environment.wgsl.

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
    // x: environment mode (0 none, 1 cube, 2 sphere map, 3 matcap, 4 planar mirror);
    // y: reflectivity k (c = mix(lit, environment, k)).
    env: vec4f,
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
};

@vertex
fn vs_main(in: VertexIn, @builtin(instance_index) object: u32) -> VertexOut {
    let o = objects[object];
    let world = o.model * vec4f(in.position, 1.0);
    var out: VertexOut;
    out.clip = frame.view_proj * world;
    out.world_pos = world.xyz;
    out.normal = (o.normal * vec4f(in.normal, 0.0)).xyz;
    out.uv = in.uv * material.params.xy;
    out.clip_pos = out.clip;
    return out;
}

// c = ambient*albedo + sum att*I*(albedo*max(n.l,0) + ks*max(n.h,0)^shininess), h = normalize(l+v).
fn shade_blinn_phong(n: vec3f, p: vec3f, eye: vec3f, albedo: vec3f, ks: vec3f, shininess: f32) -> vec3f {
    let v = normalize(eye - p);
    var c = frame.ambient.rgb * albedo;
    let count = min(frame.light_count.x, MAX_LIGHTS);
    for (var i = 0u; i < count; i++) {
        let light = frame.lights[i];
        var l: vec3f;
        var radiance = light.color.rgb;
        if light.position.w == 0.0 {
            l = -normalize(light.position.xyz);
        } else {
            let d = light.position.xyz - p;
            let dist = length(d);
            let a = light.attenuation;
            radiance = radiance / max(a.x + a.y * dist + a.z * dist * dist, 1e-6);
            l = d / max(dist, 1e-6);
        }
        let ndl = dot(n, l);
        if ndl > 0.0 {
            let h = normalize(l + v);
            let spec = pow(max(dot(n, h), 0.0), shininess);
            c += radiance * (albedo * ndl + ks * spec);
        }
    }
    return c;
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

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4f {
    if dot(frame.clip_plane.xyz, in.world_pos) + frame.clip_plane.w < 0.0 {
        discard;
    }
    let texel = textureSample(base_texture, base_sampler, in.uv);
    let base = texel * material.base_color;
    var n = normalize(in.normal);
    if !front {
        n = -n;
    }
    let mode = u32(material.env.x + 0.5);
    var env = vec3f(0.0);
    if mode != 0u {
        env = environment(mode, n, in.world_pos, in.clip_pos);
    }
    if material.params.z > 0.5 {
        return base;
    }
    var c = shade_blinn_phong(n, in.world_pos, frame.camera_pos.xyz, base.rgb, material.specular.rgb, material.specular.a);
    c = mix(c, env, material.env.y);
    return vec4f(c, base.a);
}
