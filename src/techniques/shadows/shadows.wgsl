// Shadow maps (techniques.md §12): the lookup a lit surface makes per light, and the depth
// a caster writes into a map. CPU twins in `techniques::shadows` (`shadow_depth`,
// `lit_by_texel`, `pcss_penumbra`, `pcf_tap`, `point_face`); mirrors `ShadowUniform`.
// #import frame

// The PCF / PCSS disc (`shadows::POISSON_DISC`).
const POISSON_DISC = array<vec2f, 16>(
    vec2f(0.922, 0.052), vec2f(0.282, 0.910), vec2f(-0.828, -0.042), vec2f(0.022, -0.935),
    vec2f(0.582, -0.172), vec2f(-0.365, -0.332), vec2f(-0.752, 0.405), vec2f(0.842, 0.475),
    vec2f(-0.270, 0.152), vec2f(0.290, 0.197), vec2f(0.005, -0.542), vec2f(0.442, -0.580),
    vec2f(-0.036, 0.663), vec2f(-0.739, -0.480), vec2f(0.062, -0.146), vec2f(-0.389, -0.862)
);

struct ShadowLight {
    // Directional: one per cascade; spot: [0]; point: one per cube face (`CubeFace` order).
    view_proj: array<mat4x4f, 6>,
    // x: the first layer of the map array; y: layers (cascades); z: the cascades' blend
    // band (share of a map's side); w: 1 for a perspective map (spot, point), else 0, for
    // the passes not specialised by SHADOW_LIGHTS (the shadow-map view).
    info: vec4f,
    // x: bias (world units); y: normal offset (texels); z: filter radius (texels);
    // w: PCSS light size.
    bias: vec4f,
    // Directional: world units per unit of stored depth, per cascade. Spot, point: x the
    // far distance, y the near one, of the perspective projection whose depth the maps
    // store.
    depth_range: vec4f,
    // World size of a texel: per cascade, or x at unit distance (spot, point).
    texel: vec4f,
    // xyz: the light's position (spot, point); w: the map's side over the array's side.
    eye: vec4f,
};

struct Shadows {
    lights: array<ShadowLight, MAX_LIGHTS>,
    // x: side of the map array (texels); y: 1 / side.
    atlas: vec4f,
};

@group(3) @binding(0) var<uniform> shadows: Shadows;
@group(3) @binding(1) var shadow_maps: texture_depth_2d_array;
// Bilinear LessEqual comparisons: `z - bias <= stored` is 1 (`shadows::lit_by_texel`); at a
// texel's centre, that texel's test alone. The maps are only ever compared, never read
// (wgpu's GL backend can do nothing else with a depth texture).
@group(3) @binding(2) var shadow_compare: sampler_comparison;

// Depths at which PCSS's blocker search measures its blockers (`shadows::BLOCKER_STEPS`).
const BLOCKER_STEPS: u32 = 8u;

// Each light's shadows, four bits a light (`GpuShadows::pipeline_code`): bits 0-1 the kind
// (0 none, 1 directional, 2 spot, 3 point), bits 2-3 the filter (0 hard, 1 pcf, 2 pcss). A
// pipeline constant, so each pipeline holds only the lookups its lights make.
override SHADOW_LIGHTS: u32 = 0u;

fn shadow_kind(i: u32) -> u32 {
    return (SHADOW_LIGHTS >> (4u * i)) & 3u;
}

fn shadow_filter(i: u32) -> u32 {
    return (SHADOW_LIGHTS >> (4u * i + 2u)) & 3u;
}

// Where a point is found in one light's maps.
struct ShadowCoord {
    // 0..1 in the light's own map (v down).
    uv: vec2f,
    layer: u32,
    // The receiver's light depth, bias not yet subtracted.
    depth: f32,
    // World size of one texel at the receiver.
    texel: f32,
    // World units per unit of depth at the receiver.
    range: f32,
    found: bool,
};

fn to_uv(q: vec4f) -> vec2f {
    let ndc = q.xy / q.w;
    return vec2f(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
}

// The face of a point light's cube that shows direction v (`shadows::point_face`).
fn point_face(v: vec3f) -> u32 {
    let a = abs(v);
    if a.x >= a.y && a.x >= a.z {
        return select(1u, 0u, v.x >= 0.0);
    }
    if a.y >= a.z {
        return select(3u, 2u, v.y >= 0.0);
    }
    return select(5u, 4u, v.z >= 0.0);
}

// `shadows::takes_next_cascade`: in the band at a cascade's edge, the share of pixels
// passed on to the next cascade falls from 1 at the edge to 0 at the band's inner side.
fn takes_next_cascade(edge: f32, band: f32, noise: f32) -> bool {
    return band > 0.0 && edge < band && noise * band >= edge;
}

// The depth a spot or point light's map stores at view depth w (`ShadowView::depth_at`):
// the perspective projection's z = f / (f - n) * (1 - n / w).
fn perspective_depth(i: u32, w: f32) -> f32 {
    let f = shadows.lights[i].depth_range.x;
    let n = shadows.lights[i].depth_range.y;
    return f / (f - n) * (1.0 - n / w);
}

// The view depth at which a spot or point light's map stores z (`ShadowView::distance_of`):
// w = n * f / (f - z * (f - n)).
fn perspective_distance(i: u32, z: f32) -> f32 {
    let f = shadows.lights[i].depth_range.x;
    let n = shadows.lights[i].depth_range.y;
    return n * f / max(f - z * (f - n), 1e-9);
}

// The distance from light i at which the receiver's depth z lies: along a directional
// light's box, or the view depth of a spot or point light's map.
fn light_distance(i: u32, c: ShadowCoord, z: f32) -> f32 {
    if shadow_kind(i) == 1u {
        return z * c.range;
    }
    return perspective_distance(i, z);
}

// The depth stored at distance d from light i (`light_distance`'s inverse).
fn depth_at_distance(i: u32, c: ShadowCoord, d: f32) -> f32 {
    if shadow_kind(i) == 1u {
        return d / c.range;
    }
    return perspective_depth(i, d);
}

// Finds p, moved along its geometric normal n by the light's normal offset, in the light's
// maps: a directional light's first cascade that holds it with the filter's margin (or,
// in that cascade's blend band and as `noise` (0..1, per pixel) draws, the next one that
// does), a spot light's map, or the cube face of a point light.
fn shadow_coord(i: u32, p: vec3f, n: vec3f, noise: f32) -> ShadowCoord {
    var c: ShadowCoord;
    c.found = false;
    let kind = shadow_kind(i);
    let first = u32(shadows.lights[i].info.x);
    if kind == 1u {
        let side = shadows.lights[i].eye.w * shadows.atlas.x;
        let margin = (shadows.lights[i].bias.z * 2.0 + 1.5) / side;
        let count = u32(shadows.lights[i].info.y);
        // The cascade that holds p when the next one, chosen in the band, does not.
        var held: ShadowCoord;
        held.found = false;
        for (var k = 0u; k < count; k++) {
            let moved = p + n * (shadows.lights[i].bias.y * shadows.lights[i].texel[k]);
            let q = shadows.lights[i].view_proj[k] * vec4f(moved, 1.0);
            let uv = to_uv(q);
            if all(uv >= vec2f(margin)) && all(uv <= vec2f(1.0 - margin)) && q.z <= 1.0 {
                c.uv = uv;
                c.layer = first + k;
                c.depth = q.z;
                c.texel = shadows.lights[i].texel[k];
                c.range = shadows.lights[i].depth_range[k];
                c.found = true;
                let edge = min(min(uv.x, uv.y) - margin, 1.0 - margin - max(uv.x, uv.y));
                if held.found || k + 1u == count || !takes_next_cascade(edge, shadows.lights[i].info.z, noise) {
                    return c;
                }
                held = c;
            } else if held.found {
                return held;
            }
        }
        return held;
    }
    let eye = shadows.lights[i].eye.xyz;
    let texel = shadows.lights[i].texel.x * length(p - eye);
    let moved = p + n * (shadows.lights[i].bias.y * texel);
    let v = moved - eye;
    var face = 0u;
    if kind == 3u {
        face = point_face(v);
    }
    let q = shadows.lights[i].view_proj[face] * vec4f(moved, 1.0);
    c.uv = to_uv(q);
    c.layer = first + face;
    // The perspective depth; a unit of it spans dw/dz = (f - n) w^2 / (f n) world units at
    // the receiver's view depth w = q.w (`ShadowView::range_at`).
    c.depth = q.z / q.w;
    let f = shadows.lights[i].depth_range.x;
    let near = shadows.lights[i].depth_range.y;
    c.range = (f - near) * q.w * q.w / (f * near);
    c.texel = texel;
    c.found = q.w > 0.0 && all(c.uv >= vec2f(0.0)) && all(c.uv <= vec2f(1.0));
    return c;
}

// Interleaved gradient noise (Jimenez 2014): a per-pixel angle that turns the PCF disc.
fn gradient_noise(pixel: vec2f) -> f32 {
    return fract(52.9829189 * fract(dot(pixel, vec2f(0.06711056, 0.00583715))));
}

// The per-pixel draw of the cascades' blend band: the disc's noise at another offset, so
// the two patterns do not line up.
fn cascade_noise(pixel: vec2f) -> f32 {
    return gradient_noise(pixel + vec2f(17.0, 41.0));
}

// `shadows::pcss_penumbra`: light_size * (d_receiver - d_blocker) / d_blocker.
fn pcss_penumbra(d_receiver: f32, d_blocker: f32, light_size: f32) -> f32 {
    return light_size * max(d_receiver - d_blocker, 0.0) / max(d_blocker, 1e-4);
}

// PCSS's disc radius, texels (`shadows::pcss_radius`): half the penumbra that light i's
// size casts at the receiver (distance d_receiver from the light, blockers at d_blocker),
// over the texel's world size, within 0.5..16. A directional light's size is its
// angular diameter.
fn pcss_radius(i: u32, d_receiver: f32, d_blocker: f32, texel: f32) -> f32 {
    var width: f32;
    if shadow_kind(i) == 1u {
        width = (d_receiver - d_blocker) * 2.0 * tan(radians(shadows.lights[i].bias.w) * 0.5);
    } else {
        width = pcss_penumbra(d_receiver, d_blocker, shadows.lights[i].bias.w);
    }
    return clamp(0.5 * width / texel, 0.5, 16.0);
}

// PCSS's blocker search from comparisons alone (`shadows::mean_blocker_depth`), in
// distances from the light (a perspective map's depth is not linear in them): F(d), the
// share of the search disc's taps (every other one of the disc) that store a depth nearer
// than distance d, at distances d_j crowding towards the receiver's d; the blockers' mean
// distance is d - ∫₀^d F / F(d). Returns it in world units, or -1 where no tap found a
// blocker.
fn blocker_distance(i: u32, c: ShadowCoord, uv: vec2f, z: f32, turn: mat2x2f) -> f32 {
    let search = shadows.lights[i].bias.z * shadows.atlas.y;
    let d = light_distance(i, c, z);
    var below = 0.0;
    var at_distance = 0.0;
    var integral = 0.0;
    for (var j = 1u; j <= BLOCKER_STEPS; j++) {
        let t = 1.0 - f32(j) / f32(BLOCKER_STEPS);
        let dj = d * (1.0 - t * t);
        let zj = depth_at_distance(i, c, dj);
        var f = 0.0;
        for (var k = 0u; k < 16u; k += 2u) {
            let at = uv + turn * POISSON_DISC[k] * search;
            f += 1.0 - textureSampleCompareLevel(shadow_maps, shadow_compare, at, c.layer, zj);
        }
        f /= 8.0;
        integral += 0.5 * (below + f) * (dj - at_distance);
        below = f;
        at_distance = dj;
    }
    if below < 1e-3 {
        return -1.0;
    }
    return d - integral / below;
}

// The disc's tap k (`shadows::pcf_tap`): the comparison at uv moved by the disc's point k,
// turned by `turn`, `radius` texels out.
fn disc_tap(c: ShadowCoord, uv: vec2f, turn: mat2x2f, k: u32, radius: f32, z: f32) -> f32 {
    let at = uv + turn * POISSON_DISC[k] * (radius * shadows.atlas.y);
    return textureSampleCompareLevel(shadow_maps, shadow_compare, at, c.layer, z);
}

// The turn of the disc at screen pixel `pixel`: 2π × its gradient noise.
fn disc_turn(pixel: vec2f) -> mat2x2f {
    let angle = 6.2831853 * gradient_noise(pixel);
    return mat2x2f(cos(angle), sin(angle), -sin(angle), cos(angle));
}

// The fraction of light i that reaches p (geometric normal n) at screen pixel `pixel`:
// `lit = z(p') - bias <= stored(p')`, filtered as the light says.
fn shadow_visibility(i: u32, p: vec3f, n: vec3f, pixel: vec2f) -> f32 {
    if shadow_kind(i) == 0u {
        return 1.0;
    }
    let c = shadow_coord(i, p, n, cascade_noise(pixel));
    if !c.found {
        return 1.0;
    }
    let z = c.depth - shadows.lights[i].bias.x / c.range;
    let uv = c.uv * shadows.lights[i].eye.w;
    let kind_of_filter = shadow_filter(i);
    if kind_of_filter == 0u {
        // The texel's centre: the bilinear weights are that texel's alone.
        let side = shadows.atlas.x;
        let centre = (floor(uv * side) + 0.5) / side;
        return textureSampleCompareLevel(shadow_maps, shadow_compare, centre, c.layer, z);
    }
    let turn = disc_turn(pixel);
    var radius = shadows.lights[i].bias.z;
    if kind_of_filter == 2u {
        let d_blocker = blocker_distance(i, c, uv, z, turn);
        if d_blocker < 0.0 {
            return 1.0;
        }
        radius = pcss_radius(i, light_distance(i, c, z), d_blocker, c.texel);
    }
    // The disc's first four taps lie at its rim in four directions: where they agree the
    // pixel is taken to be wholly lit or wholly shadowed (most pixels are), and the other
    // twelve are only taken in the penumbra (`shadows::pcf_visibility`).
    var sum = 0.0;
    for (var k = 0u; k < 4u; k++) {
        sum += disc_tap(c, uv, turn, k, radius, z);
    }
    if sum == 0.0 || sum == 4.0 {
        return sum * 0.25;
    }
    for (var k = 4u; k < 16u; k++) {
        sum += disc_tap(c, uv, turn, k, radius, z);
    }
    return sum / 16.0;
}

// What light i's PCF / PCSS filter works with at p (pixel probes, `explain`): the disc's
// turn (radians), its radius (texels; -1 where PCSS found no blocker and takes no tap),
// the blockers' mean distance and the receiver's (PCSS; -1 for PCF), and all 16 taps'
// comparisons, four a vec4 (the filter takes the first four, the rest only where those
// disagree).
struct ShadowTaps {
    disc: vec4f,
    taps: array<vec4f, 4>,
};

fn shadow_taps(i: u32, p: vec3f, n: vec3f, pixel: vec2f) -> ShadowTaps {
    var out: ShadowTaps;
    let c = shadow_coord(i, p, n, cascade_noise(pixel));
    if shadow_kind(i) == 0u || shadow_filter(i) == 0u || !c.found {
        return out;
    }
    let z = c.depth - shadows.lights[i].bias.x / c.range;
    let uv = c.uv * shadows.lights[i].eye.w;
    let turn = disc_turn(pixel);
    // The turn the taps take, read off its matrix (so the CPU checks the one used).
    let angle = atan2(turn[0].y, turn[0].x);
    var radius = shadows.lights[i].bias.z;
    var blocker = -1.0;
    var receiver = -1.0;
    if shadow_filter(i) == 2u {
        blocker = blocker_distance(i, c, uv, z, turn);
        receiver = light_distance(i, c, z);
        radius = select(-1.0, pcss_radius(i, receiver, blocker, c.texel), blocker >= 0.0);
    }
    out.disc = vec4f(angle, radius, blocker, receiver);
    if radius > 0.0 {
        for (var k = 0u; k < 16u; k++) {
            out.taps[k / 4u][k % 4u] = disc_tap(c, uv, turn, k, radius, z);
        }
    }
    return out;
}

// Bisection steps of a texel's stored depth: 2^-24, a float's precision near 1, where a
// perspective map's depths crowd.
const STORED_DEPTH_STEPS: u32 = 24u;

// The stored depth of the texel at `uv` (in the array) of `layer`, found from comparisons
// alone (the GL backend can do nothing else with a depth texture): `z ≤ stored` halves the
// interval each step (`map_view::stored_depth_by_bisection`).
fn stored_depth(uv: vec2f, layer: u32) -> f32 {
    var lo = 0.0;
    var hi = 1.0;
    for (var s = 0u; s < STORED_DEPTH_STEPS; s++) {
        let mid = 0.5 * (lo + hi);
        if textureSampleCompareLevel(shadow_maps, shadow_compare, uv, layer, mid) > 0.5 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return 0.5 * (lo + hi);
}

// Bisection steps of what the shadow-map view shows: 2^-12 is finer than its 8-bit grey.
const MAP_VIEW_STEPS: u32 = 12u;

// What the shadow-map view shows of light i's texel at `uv` of `layer`
// (`ShadowView::shown_depth`): a directional map's stored depth, or a spot or point map's
// view depth over its far distance (its stored depth crowds near 1), by bisection of the
// distance, each step compared at that distance's depth.
fn shown_depth(i: u32, uv: vec2f, layer: u32) -> f32 {
    let perspective = shadows.lights[i].info.w > 0.5;
    var lo = 0.0;
    var hi = 1.0;
    for (var s = 0u; s < MAP_VIEW_STEPS; s++) {
        let mid = 0.5 * (lo + hi);
        var z = mid;
        if perspective {
            z = perspective_depth(i, max(mid * shadows.lights[i].depth_range.x, 1e-6));
        }
        if textureSampleCompareLevel(shadow_maps, shadow_compare, uv, layer, z) > 0.5 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return 0.5 * (lo + hi);
}

// The depth a caster writes into the map being drawn: its rasterised depth
// (`shadows::shadow_depth`; orthographic or perspective, the light's projection's) plus the
// slope-scaled bias, z + slope_bias * max(|dz/dx|, |dz/dy|) per map texel
// (frame.viewport.z). The casters that cut nothing get the same term from the rasteriser
// instead (`render::pipelines::CasterDepth::Raster`, no fragment stage). Call it in uniform
// control flow (before a discard): it takes derivatives.
fn shadow_caster_depth(raster_depth: f32) -> f32 {
    let slope = max(abs(dpdx(raster_depth)), abs(dpdy(raster_depth)));
    return clamp(raster_depth + frame.viewport.z * slope, 0.0, 1.0);
}
