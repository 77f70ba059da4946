// Skybox (techniques.md §3): a unit cube around the observer, textured with the environment cube
// map and seen with the camera's rotation only. Drawn first, with depth test and write,
// lighting and blending off.
// #import frame

@group(1) @binding(0) var sky_cube: texture_cube<f32>;
@group(1) @binding(1) var sky_sampler: sampler;

struct SkyOut {
    @builtin(position) clip: vec4f,
    @location(0) direction: vec3f,
};

// 36 vertices of a cube of half-side 1, two triangles per face.
fn cube_corner(i: u32) -> vec3f {
    var faces = array<u32, 36>(
        1u, 3u, 7u, 1u, 7u, 5u, // +x
        0u, 4u, 6u, 0u, 6u, 2u, // -x
        2u, 6u, 7u, 2u, 7u, 3u, // +y
        0u, 1u, 5u, 0u, 5u, 4u, // -y
        4u, 5u, 7u, 4u, 7u, 6u, // +z
        0u, 2u, 3u, 0u, 3u, 1u, // -z
    );
    let c = faces[i];
    return vec3f(f32(c & 1u), f32((c >> 1u) & 1u), f32((c >> 2u) & 1u)) * 2.0 - 1.0;
}

@vertex
fn vs_sky(@builtin(vertex_index) i: u32) -> SkyOut {
    let p = cube_corner(i);
    var out: SkyOut;
    // Depth halfway, z = w/2, whatever the camera's near and far planes: the cube's corners
    // lie within √3 of the eye, nearer than the near plane of a camera framing a large
    // model, which would clip the whole sky away. Only the eye plane (w > 0) clips now, as
    // it must (depth is neither tested nor written).
    let clip = frame.sky_view_proj * vec4f(p, 1.0);
    out.clip = vec4f(clip.xy, 0.5 * clip.w, clip.w);
    out.direction = p;
    return out;
}

@fragment
fn fs_sky(in: SkyOut) -> @location(0) vec4f {
    return vec4f(textureSample(sky_cube, sky_sampler, in.direction).rgb, 1.0);
}
