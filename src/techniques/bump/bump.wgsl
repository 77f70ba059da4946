// Bump mapping (techniques.md §4). CPU twin: `techniques::bump::bump_normal`.

// The height map's slope map, in the material group (`bump::SlopeMaps`, a material input):
// central differences in texel space, ((h[x+1] - h[x-1]) / 2, (h[y+1] - h[y-1]) / 2) per
// texel (slopes.wgsl), with the height map's filter and wrap. Bilinear filtering is linear,
// so one sample of it at uv is the central difference of the filtered height at uv +- one
// texel: one texel read a pixel, not four. Bump mapping and displaced normals read it.
@group(2) @binding(15) var height_slopes: texture_2d<f32>;
@group(2) @binding(16) var height_slopes_sampler: sampler;

// (h(uv + du) - h(uv - du), h(uv + dv) - h(uv - dv)) / 2, one texel (du, dv) apart.
fn height_slope_at(uv: vec2f) -> vec2f {
    return textureSampleLevel(height_slopes, height_slopes_sampler, uv, 0.0).xy;
}

// n' = normalize(n - b_v (n x p_u) + b_u (n x p_v)), b_u and b_v times the frame's
// handedness sign((p_u x p_v).n) so left-handed UV layouts tilt the right way.
fn bump_normal(n: vec3f, p_u: vec3f, p_v: vec3f, b_u: f32, b_v: f32) -> vec3f {
    let s = select(1.0, -1.0, dot(cross(p_u, p_v), n) < 0.0);
    let m = n - s * b_v * cross(n, p_u) + s * b_u * cross(n, p_v);
    // m / |m| through inverseSqrt: on lavapipe a square root and one division, not three.
    let len2 = dot(m, m);
    if len2 < 1e-16 {
        return n;
    }
    return m * inverseSqrt(len2);
}

// bump_normal for the renderer's orthonormal frame (t, b = w n x t, n; w = +-1), where it
// reduces to normalize(n - b_u t - b_v b). CPU twin: `bump::bump_normal_orthonormal`.
// No zero-length guard: in that frame |m|^2 = 1 + b_u^2 + b_v^2 >= 1 (as interpolated
// across a triangle the frame is within a few percent of it), so m never vanishes.
fn bump_normal_orthonormal(n: vec3f, t: vec3f, b: vec3f, b_u: f32, b_v: f32) -> vec3f {
    let m = n - b_u * t - b_v * b;
    return m * inverseSqrt(dot(m, m));
}
