// Lit surfaces: the lecture's Phong lighting model with the Blinn half vector.
// CPU twin: `mappa::math::blinn_phong`.

const MAX_LIGHTS: u32 = 8u;

struct Light {
    // xyz: direction the light travels (w = 0) or position (w = 1).
    position: vec4f,
    // rgb: colour * intensity.
    color: vec4f,
    // x, y, z: constant, linear, quadratic attenuation (point lights).
    attenuation: vec4f,
};

struct Frame {
    view_proj: mat4x4f,
    camera_pos: vec4f,
    ambient: vec4f,
    light_count: vec4u,
    lights: array<Light, MAX_LIGHTS>,
};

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
};

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<storage, read> objects: array<Object>;
@group(2) @binding(0) var<uniform> material: Material;
@group(2) @binding(1) var base_texture: texture_2d<f32>;
@group(2) @binding(2) var base_sampler: sampler;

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

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4f {
    let texel = textureSample(base_texture, base_sampler, in.uv);
    let base = texel * material.base_color;
    if material.params.z > 0.5 {
        return base;
    }
    var n = normalize(in.normal);
    if !front {
        n = -n;
    }
    let c = shade_blinn_phong(n, in.world_pos, frame.camera_pos.xyz, base.rgb, material.specular.rgb, material.specular.a);
    return vec4f(c, base.a);
}
