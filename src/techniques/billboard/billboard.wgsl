// Billboards (SPEC §7) and sprites. CPU twin: `techniques::billboard::billboard_basis`.
// Prepended by the renderer: render/frame.wgsl.

struct Basis {
    right: vec3f,
    up: vec3f,
    normal: vec3f,
};

fn keep_normal(n: vec3f, u: vec3f, fallback_up: vec3f) -> Basis {
    var r = cross(u, n);
    if dot(r, r) < 1e-12 {
        r = cross(fallback_up, n);
    }
    r = normalize(r);
    return Basis(r, cross(n, r), n);
}

// r = normalize(u x n), u' = n x r (n kept); axial: u kept, n' = n - (n.u)u.
fn billboard_basis(mode: u32, centre: vec3f, eye: vec3f, forward: vec3f, cam_up: vec3f, axis: vec3f) -> Basis {
    let towards_viewer = -forward;
    switch mode {
        case 0u: {
            return keep_normal(towards_viewer, cam_up, axis);
        }
        case 1u: {
            return keep_normal(towards_viewer, axis, cam_up);
        }
        case 2u: {
            var n = eye - centre;
            if dot(n, n) < 1e-12 {
                n = towards_viewer;
            }
            return keep_normal(normalize(n), axis, cam_up);
        }
        default: {
            let u = normalize(axis);
            let to_eye = eye - centre;
            var n = to_eye - dot(to_eye, u) * u;
            if dot(n, n) < 1e-12 {
                n = towards_viewer - dot(towards_viewer, u) * u;
            }
            n = normalize(n);
            return Basis(cross(u, n), u, n);
        }
    }
}

// The orientation mode, a pipeline constant (`BillboardMode::shader_mode`) so the compiler
// keeps one branch of `billboard_basis`.
override BILLBOARD_MODE: u32 = 0u;

struct BillboardParams {
    // xyz: axis (world up for the world-oriented modes); w: unused.
    axis_mode: vec4f,
    // xy: size; z: alpha-test cutoff (0 = none); w: quads per instance (crossed axial).
    size: vec4f,
    // xy: anchor offset of the quad centre, in units of size (0,0 = centred; 0,0.5 = bottom).
    anchor: vec4f,
    tint: vec4f,
};

@group(1) @binding(0) var<storage, read> centres: array<vec4f>;
@group(1) @binding(1) var<uniform> params: BillboardParams;
@group(1) @binding(2) var billboard_texture: texture_2d<f32>;
@group(1) @binding(3) var billboard_sampler: sampler;

struct BillboardOut {
    @builtin(position) clip: vec4f,
    @location(0) uv: vec2f,
};

fn quad_corner(v: u32) -> vec2f {
    var corners = array<vec2f, 6>(
        vec2f(0.0, 0.0), vec2f(1.0, 0.0), vec2f(1.0, 1.0),
        vec2f(0.0, 0.0), vec2f(1.0, 1.0), vec2f(0.0, 1.0),
    );
    return corners[v % 6u];
}

@vertex
fn vs_billboard(@builtin(vertex_index) v: u32, @builtin(instance_index) i: u32) -> BillboardOut {
    let centre = centres[i].xyz;
    // Camera basis from the view matrix rows.
    let right_cam = vec3f(frame.view[0].x, frame.view[1].x, frame.view[2].x);
    let up_cam = vec3f(frame.view[0].y, frame.view[1].y, frame.view[2].y);
    let forward = -vec3f(frame.view[0].z, frame.view[1].z, frame.view[2].z);
    var b = billboard_basis(BILLBOARD_MODE, centre, frame.camera_pos.xyz, forward, up_cam, params.axis_mode.xyz);
    // Crossed axial: quads 0 and 1 cross at 90° about the axis; a third one lies across
    // the axis (it is what remains visible when the group is seen along its axis).
    let quads = max(u32(params.size.w + 0.5), 1u);
    let k = v / 6u;
    if quads > 1u && k == 1u {
        b = Basis(b.normal, b.up, -b.right);
    } else if quads > 1u && k == 2u {
        b = Basis(b.right, b.normal, -b.up);
    }
    let c = quad_corner(v);
    let local = (c - vec2f(0.5)) * params.size.xy;
    let lift = params.anchor.xy * params.size.xy;
    let world = centre + b.right * local.x + b.up * local.y + params.axis_mode.xyz * lift.y + b.right * lift.x;
    var out: BillboardOut;
    out.clip = frame.view_proj * vec4f(world, 1.0);
    out.uv = vec2f(c.x, 1.0 - c.y);
    return out;
}

@fragment
fn fs_billboard(in: BillboardOut) -> @location(0) vec4f {
    let c = textureSample(billboard_texture, billboard_sampler, in.uv) * params.tint;
    if params.size.z > 0.0 && c.a < params.size.z {
        discard;
    }
    return c;
}

// Sprites: 2D quads in pixels, mapped 1:1 (top-left origin, y down).
struct SpriteRect {
    // xy: top-left pixel; zw: size in pixels.
    rect: vec4f,
};

@group(1) @binding(4) var<uniform> sprite: SpriteRect;

@vertex
fn vs_sprite(@builtin(vertex_index) v: u32) -> BillboardOut {
    let c = quad_corner(v);
    let pixel = sprite.rect.xy + c * sprite.rect.zw;
    let ndc = vec2f(pixel.x / frame.viewport.x * 2.0 - 1.0, 1.0 - pixel.y / frame.viewport.y * 2.0);
    var out: BillboardOut;
    out.clip = vec4f(ndc, 0.0, 1.0);
    out.uv = c;
    return out;
}

@fragment
fn fs_sprite(in: BillboardOut) -> @location(0) vec4f {
    return textureSample(billboard_texture, billboard_sampler, in.uv);
}
