// GPU mip-chain downsampling (`gpu::MipGenerator`): each texel of level k is the 2×2 box of
// level k − 1, averaged with alpha weights, rgb = Σ a·rgb / Σ a, a = Σ a / 4, so colour
// from a transparent background (impostor captures) does not darken the edges.
// CPU twin: `gpu::downsample_alpha_weighted`.

// #import fullscreen_triangle

@group(0) @binding(0) var mip_source: texture_2d<f32>;

@fragment
fn fs_mip(@builtin(position) pixel: vec4f) -> @location(0) vec4f {
    let last = vec2i(textureDimensions(mip_source)) - vec2i(1);
    let base = vec2i(pixel.xy) * 2;
    var sum = vec4f(0.0);
    for (var k = 0; k < 4; k++) {
        let c = textureLoad(mip_source, min(base + vec2i(k & 1, k >> 1), last), 0);
        sum += vec4f(c.rgb * c.a, c.a);
    }
    if sum.a <= 0.0 {
        return vec4f(0.0);
    }
    return vec4f(sum.rgb / sum.a, sum.a * 0.25);
}
