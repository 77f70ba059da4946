// The split-sum table of physically based shading (techniques.md §13): each texel (n·v
// across, roughness down) holds the GGX lobe's (A, B), integrated by importance sampling
// (`split_sum::split_sum`; `pbr::split_sum::TABLE_SIDE`, `TABLE_SAMPLES`). One compute
// pass when the renderer starts.
// #import pbr

const TABLE_SIDE: u32 = 32u;
const TABLE_SAMPLES: u32 = 512u;

@group(0) @binding(0) var table: texture_storage_2d<rgba16float, write>;

@compute @workgroup_size(8, 8)
fn cs_brdf_table(@builtin(global_invocation_id) id: vec3u) {
    if id.x >= TABLE_SIDE || id.y >= TABLE_SIDE {
        return;
    }
    let at = (vec2f(id.xy) + 0.5) / f32(TABLE_SIDE);
    let ab = split_sum(at.x, at.y, TABLE_SAMPLES);
    textureStore(table, id.xy, vec4f(ab, 0.0, 1.0));
}
