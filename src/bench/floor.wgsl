// Floor passes for `mappa bench`: the cheapest work of each kind, measured in the same run
// as the scenes so that scene times can be read as ratios.

struct VertexOut {
    @builtin(position) clip: vec4f,
    @location(0) uv: vec2f,
    @location(1) color: vec4f,
};

// One triangle that covers the whole viewport: (-1,-1), (3,-1), (-1,3).
@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> VertexOut {
    let p = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
    var out: VertexOut;
    out.clip = vec4f(p * 2.0 - 1.0, 0.0, 1.0);
    out.uv = vec2f(p.x, 1.0 - p.y);
    out.color = vec4f(0.2, 0.3, 0.4, 1.0);
    return out;
}

@fragment
fn fs_solid(in: VertexOut) -> @location(0) vec4f {
    return in.color;
}

@group(0) @binding(0) var floor_texture: texture_2d<f32>;
@group(0) @binding(1) var floor_sampler: sampler;

@fragment
fn fs_textured(in: VertexOut) -> @location(0) vec4f {
    return textureSample(floor_texture, floor_sampler, in.uv * 4.0);
}

// The least work of a shadow lookup: `n` bilinear depth comparisons (`LessEqual`, as the
// shadow maps are compared) per pixel in a 2048² depth map cleared to 0.5, each at the
// pixel's place in the map moved 1.5 texels in one of four directions (PCF's first four
// taps; the reference depth varies across the screen so that about half pass).
@group(0) @binding(0) var floor_depth: texture_depth_2d;
@group(0) @binding(1) var floor_compare: sampler_comparison;

const COMPARISON_OFFSETS = array<vec2f, 4>(
    vec2f(1.5, 0.0), vec2f(0.0, 1.5), vec2f(-1.5, 0.0), vec2f(0.0, -1.5)
);

fn depth_comparisons(uv: vec2f, n: u32) -> vec4f {
    let texel = 1.0 / vec2f(textureDimensions(floor_depth));
    var sum = 0.0;
    for (var k = 0u; k < n; k++) {
        let at = uv + COMPARISON_OFFSETS[k] * texel;
        sum += textureSampleCompareLevel(floor_depth, floor_compare, at, uv.x);
    }
    return vec4f(vec3f(sum / f32(n)), 1.0);
}

@fragment
fn fs_one_comparison(in: VertexOut) -> @location(0) vec4f {
    return depth_comparisons(in.uv, 1u);
}

@fragment
fn fs_four_comparisons(in: VertexOut) -> @location(0) vec4f {
    return depth_comparisons(in.uv, 4u);
}

// Instanced quads on a square grid of side ceil(sqrt(count)), each 6 vertices, no buffers.
struct QuadGrid {
    side: u32,
    count: u32,
    quad_size: f32,
    _pad: u32,
};
@group(0) @binding(0) var<uniform> grid: QuadGrid;

@vertex
fn vs_quad(@builtin(vertex_index) v: u32, @builtin(instance_index) inst: u32) -> VertexOut {
    var corners = array<vec2f, 6>(
        vec2f(0.0, 0.0), vec2f(1.0, 0.0), vec2f(1.0, 1.0),
        vec2f(0.0, 0.0), vec2f(1.0, 1.0), vec2f(0.0, 1.0),
    );
    let cell = vec2f(f32(inst % grid.side), f32(inst / grid.side));
    let step = 2.0 / f32(grid.side);
    let p = -1.0 + (cell + 0.5) * step + (corners[v] - 0.5) * step * grid.quad_size;
    var out: VertexOut;
    out.clip = vec4f(p, 0.5, 1.0);
    out.uv = corners[v];
    out.color = vec4f(corners[v], f32(inst) / f32(grid.count), 1.0);
    return out;
}

@group(0) @binding(0) var<storage, read_write> values: array<f32>;

@compute @workgroup_size(64)
fn cs_main(@builtin(global_invocation_id) id: vec3u) {
    if id.x < arrayLength(&values) {
        values[id.x] = values[id.x] * 0.5 + 1.0;
    }
}

// The particle floor: one thread per 32-byte particle slot, reading and writing both of its
// vec4s, as the particle update does, and nothing else.
struct Slot {
    a: vec4f,
    b: vec4f,
};
@group(0) @binding(0) var<storage, read_write> slots: array<Slot>;

@compute @workgroup_size(64)
fn cs_slots(@builtin(global_invocation_id) id: vec3u) {
    if id.x < arrayLength(&slots) {
        let s = slots[id.x];
        slots[id.x] = Slot(s.a * 0.5 + vec4f(1.0), s.b * 0.5 + vec4f(1.0));
    }
}
