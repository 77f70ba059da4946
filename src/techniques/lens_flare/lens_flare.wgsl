// Lens flares (techniques.md §9). CPU twins in `techniques/lens_flare/mod.rs`.
// Self-contained: the flare pass needs only its own uniform.

const EDGE_MARGIN: f32 = 0.2;

struct Flare {
    // xy: the light in NDC; z: its depth; w: 1 when it is in front of the camera.
    light: vec4f,
    // x: intensity; y: sample radius in pixels; z: width / height.
    params: vec4f,
    // xy: target size in pixels.
    viewport: vec4f,
};

struct Element {
    // x: t; y: radius (fraction of the screen height); z: shape.
    t_size_shape: vec4f,
    color: vec4f,
};

@group(0) @binding(0) var<uniform> flare: Flare;
@group(0) @binding(1) var<storage, read> elements: array<Element>;
@group(0) @binding(2) var<storage, read> visibility: array<f32>;

// P_i = L + t_i (C - L), C = the screen centre.
fn flare_centre(light: vec2f, t: f32) -> vec2f {
    return light + t * (vec2f(0.0) - light);
}

fn edge_fade(light: vec2f, margin: f32) -> f32 {
    let d = 1.0 - max(abs(light.x), abs(light.y));
    return clamp(d / margin, 0.0, 1.0);
}

struct FlareOut {
    @builtin(position) clip: vec4f,
    @location(0) local: vec2f,
    @location(1) color: vec3f,
    @location(2) @interpolate(flat) shape: u32,
};

@vertex
fn vs_flare(@builtin(vertex_index) v: u32, @builtin(instance_index) i: u32) -> FlareOut {
    var corners = array<vec2f, 6>(
        vec2f(-1.0, -1.0), vec2f(1.0, -1.0), vec2f(1.0, 1.0),
        vec2f(-1.0, -1.0), vec2f(1.0, 1.0), vec2f(-1.0, 1.0),
    );
    let e = elements[i];
    let corner = corners[v % 6u];
    let centre = flare_centre(flare.light.xy, e.t_size_shape.x);
    // Radius in NDC: 2·size vertically, divided by the aspect horizontally (round shapes).
    let radius = 2.0 * e.t_size_shape.y * vec2f(1.0 / flare.params.z, 1.0);
    var out: FlareOut;
    out.clip = vec4f(centre + corner * radius, 0.0, 1.0);
    out.local = corner;
    let weight = flare.params.x * visibility[0] * edge_fade(flare.light.xy, EDGE_MARGIN) * flare.light.w;
    out.color = e.color.rgb * weight;
    out.shape = u32(e.t_size_shape.z + 0.5);
    return out;
}

@fragment
fn fs_flare(in: FlareOut) -> @location(0) vec4f {
    let r = length(in.local);
    var a = 0.0;
    switch in.shape {
        case 0u: {
            a = pow(max(1.0 - r, 0.0), 3.0);
        }
        case 1u: {
            a = 1.0 - smoothstep(0.8, 1.0, r);
        }
        case 2u: {
            a = smoothstep(0.7, 0.8, r) * (1.0 - smoothstep(0.9, 1.0, r));
        }
        default: {
            let p = abs(in.local);
            let hex = max(p.x * 0.8660254 + p.y * 0.5, p.y);
            a = 1.0 - smoothstep(0.85, 0.95, hex);
        }
    }
    return vec4f(in.color * a, 0.0);
}

// Visibility: 8x8 depth samples on a square of radius params.y pixels around the light;
// a sample sees the light when nothing nearer than the light was drawn there.
@group(0) @binding(3) var depth_single: texture_depth_2d;
@group(0) @binding(4) var depth_multi: texture_depth_multisampled_2d;
@group(0) @binding(5) var<storage, read_write> visibility_out: array<f32>;

var<workgroup> seen: atomic<u32>;

fn sample_pixel(id: vec2u) -> vec2i {
    let centre = (flare.light.xy * vec2f(0.5, -0.5) + 0.5) * flare.viewport.xy;
    let offset = (vec2f(id) - 3.5) / 3.5 * flare.params.y;
    return vec2i(floor(centre + offset));
}

fn inside(p: vec2i) -> bool {
    return p.x >= 0 && p.y >= 0 && f32(p.x) < flare.viewport.x && f32(p.y) < flare.viewport.y;
}

fn sees_light(depth: f32) -> bool {
    return depth >= min(flare.light.z, 1.0) - 1e-6;
}

@compute @workgroup_size(8, 8)
fn cs_visibility(@builtin(local_invocation_id) id: vec3u) {
    if id.x == 0u && id.y == 0u {
        atomicStore(&seen, 0u);
    }
    workgroupBarrier();
    let p = sample_pixel(id.xy);
    if inside(p) && sees_light(textureLoad(depth_single, p, 0)) {
        atomicAdd(&seen, 1u);
    }
    workgroupBarrier();
    if id.x == 0u && id.y == 0u {
        visibility_out[0] = f32(atomicLoad(&seen)) / 64.0;
    }
}

@compute @workgroup_size(8, 8)
fn cs_visibility_msaa(@builtin(local_invocation_id) id: vec3u) {
    if id.x == 0u && id.y == 0u {
        atomicStore(&seen, 0u);
    }
    workgroupBarrier();
    let p = sample_pixel(id.xy);
    if inside(p) && sees_light(textureLoad(depth_multi, p, 0)) {
        atomicAdd(&seen, 1u);
    }
    workgroupBarrier();
    if id.x == 0u && id.y == 0u {
        visibility_out[0] = f32(atomicLoad(&seen)) / 64.0;
    }
}
