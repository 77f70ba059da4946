// The viewer's 3D views copied into the window: one full-viewport triangle per view, its
// offscreen image sampled through a plain (non-sRGB) view, so the sRGB bytes arrive in the
// window's non-sRGB surface unchanged. A single texture sample per pixel: egui's own
// shader, which lavapipe runs with both of its filtering paths and a dither, cost the
// viewer more than the scene did.

@group(0) @binding(0) var view_image: texture_2d<f32>;
@group(0) @binding(1) var view_sampler: sampler;

struct BlitOut {
    @builtin(position) clip: vec4f,
    @location(0) uv: vec2f,
};

@vertex
fn vs_blit(@builtin(vertex_index) i: u32) -> BlitOut {
    let p = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
    return BlitOut(vec4f(p * 2.0 - 1.0, 0.0, 1.0), vec2f(p.x, 1.0 - p.y));
}

@fragment
fn fs_blit(in: BlitOut) -> @location(0) vec4f {
    return vec4f(textureSample(view_image, view_sampler, in.uv).rgb, 1.0);
}
