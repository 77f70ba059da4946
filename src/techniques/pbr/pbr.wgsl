// Physically based shading (techniques.md §13): glTF's metallic-roughness BRDF,
// f = (1 - F)·c_diff/π + F·D·V, and the split-sum table's sampling. No bindings: the lit
// shader reads the lighting through `pbr_light`, the table's compute pass imports this
// alone. CPU twins in `techniques::pbr`.

const PBR_PI: f32 = 3.14159265;
// `pbr::DIELECTRIC_F0`, `pbr::MIN_ALPHA`.
const DIELECTRIC_F0: f32 = 0.04;
const MIN_ALPHA: f32 = 0.002;

// GGX's distribution of microfacet normals (`pbr::ggx_distribution`).
fn ggx_distribution(n_h: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let d = n_h * n_h * (a2 - 1.0) + 1.0;
    return a2 / (PBR_PI * d * d);
}

// Height-correlated Smith visibility G₂ / (4 (n·l)(n·v)) (`pbr::smith_visibility`).
fn smith_visibility(n_v: f32, n_l: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let towards_v = n_l * sqrt(n_v * n_v * (1.0 - a2) + a2);
    let towards_l = n_v * sqrt(n_l * n_l * (1.0 - a2) + a2);
    let sum = towards_v + towards_l;
    return select(0.0, 0.5 / sum, sum > 0.0);
}

// Schlick's Fresnel (`pbr::schlick_fresnel`).
fn schlick_fresnel(f0: vec3f, v_h: f32) -> vec3f {
    let m = 1.0 - clamp(v_h, 0.0, 1.0);
    let m2 = m * m;
    return f0 + (vec3f(1.0) - f0) * (m2 * m2 * m);
}

// A metallic-roughness surface at one point (`pbr::PbrSurface`).
struct PbrSurface {
    base: vec3f,
    metallic: f32,
    roughness: f32,
};

fn pbr_alpha(s: PbrSurface) -> f32 {
    let r = clamp(s.roughness, 0.0, 1.0);
    return max(r * r, MIN_ALPHA);
}

fn pbr_diffuse(s: PbrSurface) -> vec3f {
    return s.base * (1.0 - clamp(s.metallic, 0.0, 1.0));
}

fn pbr_f0(s: PbrSurface) -> vec3f {
    return mix(vec3f(DIELECTRIC_F0), s.base, clamp(s.metallic, 0.0, 1.0));
}

// The BRDF f(l, v) (`pbr::brdf`); zero where l or v is below the surface.
fn pbr_brdf(n: vec3f, v: vec3f, l: vec3f, s: PbrSurface) -> vec3f {
    let n_l = dot(n, l);
    let n_v = dot(n, v);
    if n_l <= 0.0 || n_v <= 0.0 {
        return vec3f(0.0);
    }
    let h = normalize(l + v);
    let alpha = pbr_alpha(s);
    let f = schlick_fresnel(pbr_f0(s), dot(v, h));
    let specular = f * (ggx_distribution(max(dot(n, h), 0.0), alpha) * smith_visibility(n_v, n_l, alpha));
    return (vec3f(1.0) - f) * pbr_diffuse(s) / PBR_PI + specular;
}


// The i-th of n points of the Hammersley set (`split_sum::hammersley`).
fn hammersley(i: u32, n: u32) -> vec2f {
    return vec2f(f32(i) / f32(n), f32(reverseBits(i)) * 2.3283064e-10);
}

// GGX's half vector around +z for a point of the unit square, with density D(h)·(n·h)
// (`split_sum::ggx_half_vector`).
fn ggx_half_vector(u: vec2f, alpha: f32) -> vec3f {
    let a2 = alpha * alpha;
    let cos2 = clamp((1.0 - u.y) / (1.0 + (a2 - 1.0) * u.y), 0.0, 1.0);
    let c = sqrt(cos2);
    let s = sqrt(1.0 - cos2);
    let phi = 2.0 * PBR_PI * u.x;
    return vec3f(s * cos(phi), s * sin(phi), c);
}

// The split-sum scale and bias (A, B) of the GGX lobe at n·v and roughness, from
// `samples` half vectors (`split_sum::split_sum`).
fn split_sum(n_v_in: f32, roughness: f32, samples: u32) -> vec2f {
    let n_v = clamp(n_v_in, 1e-4, 1.0);
    let r = clamp(roughness, 0.0, 1.0);
    let alpha = max(r * r, MIN_ALPHA);
    let v = vec3f(sqrt(1.0 - n_v * n_v), 0.0, n_v);
    var ab = vec2f(0.0);
    for (var i = 0u; i < samples; i++) {
        let h = ggx_half_vector(hammersley(i, samples), alpha);
        let v_h = dot(v, h);
        let l = 2.0 * v_h * h - v;
        if l.z <= 0.0 || v_h <= 0.0 {
            continue;
        }
        let weight = smith_visibility(n_v, l.z, alpha) * 4.0 * v_h * l.z / h.z;
        let fc = pow(1.0 - v_h, 5.0);
        ab += vec2f(1.0 - fc, fc) * weight;
    }
    return ab / f32(samples);
}
