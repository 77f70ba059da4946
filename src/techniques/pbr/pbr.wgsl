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

// The environment's diffuse light (`pbr::gpu::EnvironmentLightUniform`): E(n)/π as nine
// spherical-harmonic coefficients (`pbr::irradiance::Irradiance`).
struct EnvironmentLight {
    sh: array<vec4f, 9>,
    // x: 1 when the scene has an environment.
    info: vec4f,
};

@group(3) @binding(3) var<uniform> environment_light: EnvironmentLight;

// The real harmonics of bands 0-2 (`irradiance::sh9`).
fn sh9(d: vec3f) -> array<f32, 9> {
    return array<f32, 9>(
        0.282095,
        0.488603 * d.y, 0.488603 * d.z, 0.488603 * d.x,
        1.092548 * d.x * d.y, 1.092548 * d.y * d.z, 0.315392 * (3.0 * d.z * d.z - 1.0),
        1.092548 * d.x * d.z, 0.546274 * (d.x * d.x - d.y * d.y));
}

// What a white Lambert surface with unit normal n reflects of the light around it
// (`pbr::surrounding_light`): the environment's E(n)/π (`Irradiance::at`), or the scene's
// uniform ambient without an environment.
fn surrounding_light(n: vec3f) -> vec3f {
    if environment_light.info.x < 0.5 {
        return frame.ambient.rgb;
    }
    let y = sh9(n);
    var c = vec3f(0.0);
    for (var k = 0u; k < 9u; k++) {
        c += environment_light.sh[k].xyz * y[k];
    }
    return max(c, vec3f(0.0));
}
