// The per-frame uniform (group 0), shared by every scene shader. Mirrors
// `render::FrameUniform`.

const MAX_LIGHTS: u32 = 8u;

struct Light {
    // xyz: unit direction the light travels (w = 0) or position (w = 1).
    position: vec4f,
    // rgb: colour * intensity; w: 1/range of a point or spot light (0: no range).
    color: vec4f,
    // x, y, z: constant, linear, quadratic attenuation (point and spot lights); w: cos of a
    // spot light's inner angle (-1 otherwise).
    attenuation: vec4f,
    // A spot light's unit axis; w: cos of its outer angle (-2 otherwise: no cone).
    spot: vec4f,
};

struct Frame {
    view_proj: mat4x4f,
    view: mat4x4f,
    // Projection * view rotation only (the skybox's camera at the origin).
    sky_view_proj: mat4x4f,
    camera_pos: vec4f,
    ambient: vec4f,
    // World-space plane n.x + d: fragments with n.p + d < 0 are discarded (mirror views).
    clip_plane: vec4f,
    // xy: target size in pixels; zw: the projection's depth terms P[2][2], P[3][2] (main
    // view), from which soft particles linearise the depth buffer.
    viewport: vec4f,
    // x: lights used; y: 1 when the projection is orthographic.
    light_count: vec4u,
    lights: array<Light, MAX_LIGHTS>,
};

@group(0) @binding(0) var<uniform> frame: Frame;

// normalize(v) written as v * inverseSqrt(v.v): the same unit vector (NaN for a zero v, like
// normalize), but on lavapipe a normalize() compiles to a square root and three divisions
// and this to a square root, one division and three multiplications.
fn unit(v: vec3f) -> vec3f {
    return v * inverseSqrt(dot(v, v));
}
