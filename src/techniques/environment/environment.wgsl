// Environment mapping formulas (techniques.md §2). CPU twins in `techniques/environment/mod.rs`.
// This file is a library: the renderer prepends it to the shaders that use it.

const ENV_PI: f32 = 3.14159265358979;

// r = reflect(-v, n) = 2(n.v)n - v, v = unit vector from the surface to the eye.
fn reflect_view(v: vec3f, n: vec3f) -> vec3f {
    return 2.0 * dot(n, v) * n - v;
}

// The slide's sphere map: u = atan2(r_y, r_x)/(2 pi) + 1/2, v = arccos(r_z)/pi (pole on +Z).
fn sphere_map_uv_lecture(r: vec3f) -> vec2f {
    let d = normalize(r);
    return vec2f(atan2(d.y, d.x) / (2.0 * ENV_PI) + 0.5, acos(clamp(d.z, -1.0, 1.0)) / ENV_PI);
}

// Classic view-space sphere map (matcap): m = 2 sqrt(r_x^2 + r_y^2 + (r_z + 1)^2),
// (s, t) = (r_x/m + 1/2, r_y/m + 1/2), returned as (s, 1 - t) for top-down images.
fn matcap_uv(r: vec3f) -> vec2f {
    let m = max(2.0 * sqrt(r.x * r.x + r.y * r.y + (r.z + 1.0) * (r.z + 1.0)), 1e-6);
    return vec2f(r.x / m + 0.5, 1.0 - (r.y / m + 0.5));
}
