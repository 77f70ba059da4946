// The shadow-map debug view (techniques.md §12): the first casting light's depth maps drawn
// over the frame, one tile per map (a directional light's cascades in order, a spot
// light's one map, a point light's six faces in `CubeFace` order), each texel's depth as
// grey (`shown_depth`: 0 black at the light, 1 white where nothing is stored; a spot or
// point map's view depth over its far distance), written so that an sRGB
// target stores the depth itself as its byte (d · 255). CPU twins in
// `shadows::map_view` (`map_view_grid`, `map_view_tile`, `stored_depth_by_bisection`).
// #import shadows


struct MapViewOut {
    @builtin(position) clip: vec4f,
};

@vertex
fn vs_map_view(@builtin(vertex_index) i: u32) -> MapViewOut {
    // One triangle over the whole target.
    let xy = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
    var out: MapViewOut;
    out.clip = vec4f(xy * 2.0 - 1.0, 0.0, 1.0);
    return out;
}

// Columns and rows of the tiles for `layers` maps (`map_view::map_view_grid`).
fn map_view_grid(layers: u32) -> vec2u {
    let columns = array<u32, 6>(1u, 2u, 3u, 2u, 3u, 3u);
    let c = columns[clamp(layers, 1u, 6u) - 1u];
    return vec2u(c, (layers + c - 1u) / c);
}


// The linear value an sRGB target encodes as `s` (`assets::srgb_to_linear`), so a depth
// shows as that much grey, not brightened by the encoding.
fn srgb_decoded(s: f32) -> f32 {
    if s <= 0.04045 {
        return s / 12.92;
    }
    return pow((s + 0.055) / 1.055, 2.4);
}

@fragment
fn fs_map_view(in: MapViewOut) -> @location(0) vec4f {
    let background = vec4f(0.02, 0.02, 0.08, 1.0);
    var light = MAX_LIGHTS;
    for (var i = 0u; i < frame.light_count.x; i++) {
        if shadows.lights[i].info.y > 0.5 {
            light = i;
            break;
        }
    }
    if light == MAX_LIGHTS {
        return background;
    }
    let layers = u32(shadows.lights[light].info.y);
    let grid = map_view_grid(layers);
    // Square tiles as large as the grid allows, centred (`map_view::map_view_tile`).
    let size = frame.viewport.xy;
    let side = floor(min(size.x / f32(grid.x), size.y / f32(grid.y)));
    let origin = floor(0.5 * (size - side * vec2f(grid)));
    let at = (in.clip.xy - origin) / side;
    let cell = vec2u(floor(max(at, vec2f(0.0))));
    let k = cell.y * grid.x + cell.x;
    if any(at < vec2f(0.0)) || any(cell >= grid) || k >= layers {
        return background;
    }
    let uv = fract(at);
    let side_in_array = shadows.lights[light].eye.w;
    let texel = (floor(uv * side_in_array * shadows.atlas.x) + 0.5) * shadows.atlas.y;
    let d = shown_depth(light, texel, u32(shadows.lights[light].info.x) + k);
    return vec4f(vec3f(srgb_decoded(d)), 1.0);
}
