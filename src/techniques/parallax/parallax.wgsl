// Parallax occlusion mapping (techniques.md §11). CPU twin:
// `techniques::parallax::parallax_occlusion_uv`; tests/parallax.rs holds them together.
// The importer provides `fn height_at(uv: vec2f) -> f32` (the height field, 0..1, one
// explicit-LOD sample: the search loop is not uniform control flow).

// `parallax::MAX_STEPS` and `parallax::MAX_REFINE` (read back by the module's tests).
const PARALLAX_MAX_STEPS: u32 = 64u;
const PARALLAX_MAX_REFINE: u32 = 8u;

// uv(s) = uv0 - s * depth * v.xy / v.z: a linear search of `steps` layers for the first
// depth below the carved surface d = 1 - h, then `refine` halvings of the last step.
fn parallax_occlusion_uv(uv0: vec2f, view: vec3f, depth: f32, steps: u32, refine: u32) -> vec2f {
    if view.z <= 0.0 {
        return uv0;
    }
    let shift = view.xy * (depth / view.z);
    let n = clamp(steps, 1u, PARALLAX_MAX_STEPS);
    let layer = 1.0 / f32(n);
    var s = 0.0;
    var i = 0u;
    while i < n && s < 1.0 - height_at(uv0 - shift * s) {
        s += layer;
        i += 1u;
    }
    var above = max(s - layer, 0.0);
    var below = s;
    for (var k = 0u; k < min(refine, PARALLAX_MAX_REFINE); k++) {
        let mid = 0.5 * (above + below);
        if mid < 1.0 - height_at(uv0 - shift * mid) {
            above = mid;
        } else {
            below = mid;
        }
    }
    return uv0 - shift * below;
}
