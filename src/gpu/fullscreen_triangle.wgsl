// One triangle that covers the whole viewport (corners (-1,-1), (3,-1), (-1,3) in clip
// space), drawn with three vertices and no vertex buffer: the vertex stage of every
// full-screen pass (mip downsampling, cube prefiltering, tone mapping). Fragment stages
// read their pixel from @builtin(position).

@vertex
fn vs_fullscreen_triangle(@builtin(vertex_index) i: u32) -> @builtin(position) vec4f {
    let p = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4f(p * 2.0 - 1.0, 0.0, 1.0);
}
