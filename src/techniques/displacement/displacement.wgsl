// Displacement mapping (techniques.md §6). CPU twins in `techniques/displacement/mod.rs`.

// The surface derivatives (P_u, P_v) of a triangle from screen-space derivatives of its
// position and texture coordinates.
fn surface_derivatives(p: vec3f, uv: vec2f) -> array<vec3f, 2> {
    let dp1 = dpdx(p);
    let dp2 = dpdy(p);
    let duv1 = dpdx(uv);
    let duv2 = dpdy(uv);
    var det = duv1.x * duv2.y - duv1.y * duv2.x;
    if abs(det) < 1e-12 {
        det = 1e-12;
    }
    let inv = 1.0 / det;
    return array<vec3f, 2>((dp1 * duv2.y - dp2 * duv1.y) * inv, (dp2 * duv1.x - dp1 * duv2.x) * inv);
}

// Normal of S = P + h N: bump_normal(n, P_u, P_v, h_u / |P_u x P_v|, h_v / |P_u x P_v|).
fn displaced_normal(n: vec3f, p_u: vec3f, p_v: vec3f, h_u: f32, h_v: f32) -> vec3f {
    let area = max(length(cross(p_u, p_v)), 1e-12);
    return bump_normal(n, p_u, p_v, h_u / area, h_v / area);
}
