// The slope map of a height field (`bump::SlopeMapBuilder`): texel (x, y) holds the
// central differences in texel space
//   s = ((h[x+1, y] - h[x-1, y]) / 2, (h[x, y+1] - h[x, y-1]) / 2),
// neighbours past an edge wrapped as the height map's sampler wraps them (repeat tiles;
// clamp and mirror both reuse the edge texel). Sampling it bilinearly at uv gives the
// central differences of the bilinearly filtered height at uv +- one texel exactly (both
// are the same weights on the same texels), so a pixel reads one texel instead of four.
// CPU twin: `bump::height_slopes`.

struct SlopeParams {
    // x: 1 = repeat, 0 = clamp to the edge (clamp and mirror).
    wrap: vec4u,
};

@group(0) @binding(0) var slope_height: texture_2d<f32>;
@group(0) @binding(1) var<uniform> slope_params: SlopeParams;

@vertex
fn vs_slopes(@builtin(vertex_index) i: u32) -> @builtin(position) vec4f {
    let p = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4f(p * 2.0 - 1.0, 0.0, 1.0);
}

fn slope_height_at(p: vec2i, size: vec2i) -> f32 {
    var q = clamp(p, vec2i(0), size - vec2i(1));
    if slope_params.wrap.x == 1u {
        q = ((p % size) + size) % size;
    }
    return textureLoad(slope_height, q, 0).r;
}

@fragment
fn fs_slopes(@builtin(position) pixel: vec4f) -> @location(0) vec4f {
    let size = vec2i(textureDimensions(slope_height));
    let p = vec2i(pixel.xy);
    let du = vec2i(1, 0);
    let dv = vec2i(0, 1);
    let s_u = (slope_height_at(p + du, size) - slope_height_at(p - du, size)) * 0.5;
    let s_v = (slope_height_at(p + dv, size) - slope_height_at(p - dv, size)) * 0.5;
    return vec4f(s_u, s_v, 0.0, 0.0);
}
