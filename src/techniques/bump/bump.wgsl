// Bump mapping (SPEC §4). CPU twin: `techniques::bump::bump_normal`.

// n' = normalize(n - b_v (n x p_u) + b_u (n x p_v))
fn bump_normal(n: vec3f, p_u: vec3f, p_v: vec3f, b_u: f32, b_v: f32) -> vec3f {
    let m = n - b_v * cross(n, p_u) + b_u * cross(n, p_v);
    let len = length(m);
    if len < 1e-8 {
        return n;
    }
    return m / len;
}
