// Physically based shading (techniques.md §13): glTF's metallic-roughness BRDF,
// f = (1 - F)·c_diff/π + F·D·V. CPU twins in `techniques::pbr`.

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
    let k = pow(1.0 - clamp(v_h, 0.0, 1.0), 5.0);
    return f0 + (vec3f(1.0) - f0) * k;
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
    let h = unit(l + v);
    let alpha = pbr_alpha(s);
    let f = schlick_fresnel(pbr_f0(s), dot(v, h));
    let specular = f * (ggx_distribution(max(dot(n, h), 0.0), alpha) * smith_visibility(n_v, n_l, alpha));
    return (vec3f(1.0) - f) * pbr_diffuse(s) / PBR_PI + specular;
}
