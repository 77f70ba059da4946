// Tone mapping (techniques.md §14, `techniques::tonemap`): one full-screen pass reads the
// HDR frame (linear radiance, half floats) and writes c = T(2^EV · L), clamped to [0, 1],
// into the sRGB target. CPU twin: `ToneMapping::map`.
// #import fullscreen_triangle

// `ToneMapper::code`.
const TONE_NONE: u32 = 0u;
const TONE_ACES: u32 = 1u;
const TONE_KHRONOS_NEUTRAL: u32 = 2u;
const TONE_AGX: u32 = 3u;
// `NEUTRAL_START`, `NEUTRAL_DESATURATION`, `AGX_MIN_EV`, `AGX_MAX_EV`.
const NEUTRAL_START: f32 = 0.76;
const NEUTRAL_DESATURATION: f32 = 0.15;
const AGX_MIN_EV: f32 = -12.47393;
const AGX_MAX_EV: f32 = 4.026069;

// The mapper's code: a pipeline constant, so a pipeline holds its own curve only
// (lavapipe runs every side of a branch on a uniform).
override TONE_MAPPER: u32 = TONE_NONE;

// `gpu::ToneUniform`: 2^EV.
struct ToneUniform {
    scale: f32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
};

@group(0) @binding(0) var hdr_frame: texture_2d<f32>;
@group(0) @binding(1) var<uniform> tone: ToneUniform;

// Hill's ACES fit: M_out · RRT_ODT(M_in · L / 0.6). Matrices written by rows.
fn tone_aces(l: vec3f) -> vec3f {
    let m_in = transpose(mat3x3f(
        vec3f(0.59719, 0.35458, 0.04823),
        vec3f(0.07600, 0.90834, 0.01566),
        vec3f(0.02840, 0.13383, 0.83777)));
    let m_out = transpose(mat3x3f(
        vec3f(1.60475, -0.53108, -0.07367),
        vec3f(-0.10208, 1.10813, -0.00605),
        vec3f(-0.00327, -0.07276, 1.07602)));
    let v = m_in * (l / 0.6);
    let a = v * (v + 0.0245786) - 0.000090537;
    let b = v * (0.983729 * v + 0.432951) + 0.238081;
    return m_out * (a / b);
}

// Khronos PBR Neutral: offset, then the peak above 0.76 compressed and desaturated.
fn tone_khronos_neutral(l: vec3f) -> vec3f {
    let start = NEUTRAL_START;
    let x = min(l.r, min(l.g, l.b));
    let offset = select(0.04, x - 6.25 * x * x, x < 0.08);
    let c = l - offset;
    let peak = max(c.r, max(c.g, c.b));
    if peak < start {
        return c;
    }
    let d = 1.0 - start;
    let new_peak = 1.0 - d * d / (peak + d - start);
    let g = 1.0 - 1.0 / (NEUTRAL_DESATURATION * (peak - new_peak) + 1.0);
    return mix(c * (new_peak / peak), vec3f(new_peak), g);
}

// AgX: inset, log2 over 16.5 stops about mid-grey, Wrensch's sigmoid, outset, 2.2 undone.
fn tone_agx(l: vec3f) -> vec3f {
    let inset = transpose(mat3x3f(
        vec3f(0.842479062253094, 0.0784335999999992, 0.0792237451477643),
        vec3f(0.0423282422610123, 0.878468636469772, 0.0791661274605434),
        vec3f(0.0423756549057051, 0.0784336, 0.879142973793104)));
    let outset = transpose(mat3x3f(
        vec3f(1.19687900512017, -0.0980208811401368, -0.0990297440797205),
        vec3f(-0.0528968517574562, 1.15190312990417, -0.0989611768448433),
        vec3f(-0.0529716355144438, -0.0980434501171241, 1.15107367264116)));
    let min_ev = AGX_MIN_EV;
    let max_ev = AGX_MAX_EV;
    let v = inset * l;
    let e = (clamp(log2(max(v, vec3f(1e-10))), vec3f(min_ev), vec3f(max_ev)) - min_ev)
        / (max_ev - min_ev);
    let e2 = e * e;
    let e4 = e2 * e2;
    let s = 15.5 * e4 * e2 - 40.14 * e4 * e + 31.96 * e4 - 6.868 * e2 * e + 0.4298 * e2
        + 0.1191 * e - 0.00232;
    return pow(max(outset * s, vec3f(0.0)), vec3f(2.2));
}

fn tone_map(radiance: vec3f) -> vec3f {
    let l = max(radiance * tone.scale, vec3f(0.0));
    var c = l;
    switch TONE_MAPPER {
        case TONE_ACES: {
            c = tone_aces(l);
        }
        case TONE_KHRONOS_NEUTRAL: {
            c = tone_khronos_neutral(l);
        }
        case TONE_AGX: {
            c = tone_agx(l);
        }
        default: {}
    }
    return clamp(c, vec3f(0.0), vec3f(1.0));
}

@fragment
fn fs_tonemap(@builtin(position) pixel: vec4f) -> @location(0) vec4f {
    let hdr = textureLoad(hdr_frame, vec2i(pixel.xy), 0);
    return vec4f(tone_map(hdr.rgb), hdr.a);
}
