//! The CPU reference of `lit.wgsl`'s `fragment`, stage by stage, from what a pixel probe
//! read back: the fragment's interpolated inputs and the filtered texture samples it took
//! (texture filtering is the sampler's, not a formula of the lecture). Each stage is the
//! CPU twin of its WGSL, and says its formula with its numbers.

use glam::{Vec3, Vec4, Vec4Swizzles};

use super::Step;
use crate::frame::lighting::{code_filter, code_kind};
use crate::math::Light;
use crate::render::features::*;
use crate::render::probe::{PixelProbe, ProbedSurface, record};
use crate::techniques::bump::bump_normal_orthonormal;
use crate::techniques::displacement::displaced_normal;
use crate::techniques::environment::{
    cube_face_uv, matcap_uv, reflect_view, sphere_map_uv_lecture,
};
use crate::techniques::pbr::{self, PbrSurface};
use crate::techniques::shadows::{
    ShadowSettings, gradient_noise, pcf_tap, pcf_visibility, pcss_radius, rim_agrees,
};

/// What the chain predicts: the surface's colour (linear, alpha), and its stages.
pub struct Prediction {
    pub color: Vec4,
    pub steps: Vec<Step>,
    /// The cube-mapped reflection's lookup, where the surface reflects a cube.
    pub reflection: Option<super::CubeLookup>,
    /// The unit vectors at the point: `n`, `v`, `r`, and `l`, `h` per light.
    pub vectors: Vec<(String, Vec3)>,
    /// Each casting light's shadow-map comparison at the point, where it is in its maps.
    pub shadows: Vec<super::ShadowTest>,
}

fn has(f: u64, bit: u32) -> bool {
    f & u64::from(bit) != 0
}

fn has_high(f: u64, bit: u64) -> bool {
    f & bit != 0
}

fn unit(v: Vec3) -> Vec3 {
    v * v.dot(v).sqrt().recip()
}

pub(super) fn v2(v: glam::Vec2) -> String {
    format!("({:.4}, {:.4})", v.x, v.y)
}

pub(super) fn v3(v: Vec3) -> String {
    format!("({:.4}, {:.4}, {:.4})", v.x, v.y, v.z)
}

pub(super) fn v4(v: Vec4) -> String {
    format!("({:.4}, {:.4}, {:.4}, {:.4})", v.x, v.y, v.z, v.w)
}

/// `decode_normal_direction` of `normal_map.wgsl`: `2·texel − 1` (z rebuilt from two
/// channels), not normalised (the callers normalise after their linear map).
fn decode_direction(texel: Vec3, two: bool) -> Vec3 {
    let mut t = texel * 2.0 - Vec3::ONE;
    if two {
        t.z = (1.0 - t.x * t.x - t.y * t.y).max(0.0).sqrt();
    }
    if t.dot(t) < 1e-16 { Vec3::Z } else { t }
}

/// The scene's lights at the frame: each light, the ambient term, each light's shadows.
pub struct Lighting<'a> {
    pub lights: &'a [Light],
    pub ambient: Vec3,
    pub shadows: &'a [Option<ShadowSettings>],
}

/// What a cube-mapped surface reflects: the scene's cube (where the CPU has it), or its
/// own dynamic probe's (§2c: rendered on the GPU, so the CPU has no texels of it).
pub struct Reflected<'a> {
    pub cube: Option<&'a crate::techniques::environment::CubeImage>,
    pub own_probe: bool,
}

/// Evaluates the surface stages at the probed fragment.
pub fn predict(
    probe: &PixelProbe,
    s: &ProbedSurface,
    lighting: &Lighting<'_>,
    eye: Vec3,
    object_normal: glam::Mat3,
    reflected: Reflected<'_>,
) -> Prediction {
    let env_cube = reflected.cube;
    let f = s.features;
    let m = &s.uniform;
    let (lights, ambient) = (lighting.lights, lighting.ambient);
    let r = |k| probe.get(k);
    let mut steps = Vec::new();
    let p = r(record::POSITION).xyz();
    let n_interp = r(record::NORMAL).xyz();
    let front = r(record::NORMAL).w > 0.5;
    let tangent = r(record::TANGENT);
    let uv = r(record::UV);

    // The surface colour: texel × factor × vertex colour (splatting: the layers' blend).
    let texel = r(record::BASE_TEXEL);
    let vertex_color = r(record::VERTEX_COLOR);
    let base = texel * Vec4::from(m.base_color) * vertex_color;
    if has(f, SPLAT) {
        let w0 = r(record::SPLAT_CONTROL);
        let layers: [Vec4; 4] = std::array::from_fn(|i| r(record::SPLAT_LAYER_0 + i));
        let heights = has(f, HEIGHT_BLEND).then(|| layers.map(|l| l.w));
        let w = crate::techniques::splatting::splat_weights(w0.to_array(), heights);
        let c = crate::techniques::splatting::splat_color(layers, w);
        steps.push(Step::new(
            "1",
            "Texture splatting",
            "c = Σ w_i·layer_i, w = control / Σ control (height blend: weights sharpened by the layers' heights)",
            vec![
                ("control texel".into(), v4(w0)),
                (
                    "layers".into(),
                    layers.iter().map(|l| v4(*l)).collect::<Vec<_>>().join(" "),
                ),
                (
                    "w".into(),
                    format!("({:.4}, {:.4}, {:.4}, {:.4})", w[0], w[1], w[2], w[3]),
                ),
                ("c (CPU)".into(), v3(c.xyz())),
                ("c (GPU)".into(), v3(texel.xyz())),
            ],
        ));
    }
    steps.push(Step::new(
        "",
        "Surface colour",
        "base = texel × base_color × vertex colour",
        vec![
            ("uv".into(), format!("({:.4}, {:.4})", uv.x, uv.y)),
            ("texel".into(), v4(texel)),
            ("base_color".into(), v4(Vec4::from(m.base_color))),
            ("vertex colour".into(), v4(vertex_color)),
            ("base".into(), v4(base)),
        ],
    ));
    let emitted = r(record::EMITTED).xyz();
    let env_mode = (f >> ENV_SHIFT) as u32 & 7;
    let probe_light = has_high(f, PROBE_LIGHT);
    if has(f, UNLIT) && env_mode == 0 {
        let c = base.xyz() + emitted;
        steps.push(Step::new(
            "",
            "Unlit",
            "c = base + emitted",
            vec![("c".into(), v3(c))],
        ));
        return Prediction {
            color: c.extend(output_alpha(f, base.w, r(record::EMITTED).w)),
            steps,
            reflection: None,
            vectors: Vec::new(),
            shadows: Vec::new(),
        };
    }

    // The shading normal (`detail_normal`).
    let mut n = n_interp;
    let t = tangent.xyz();
    let b = tangent.w * n_interp.cross(t);
    let slope = r(record::HEIGHT_SLOPE);
    let mut normal_values = vec![
        ("interpolated n".into(), v3(n_interp)),
        ("t".into(), v3(t)),
        ("b = w·(n × t)".into(), v3(b)),
    ];
    if has(f, DISPLACE) {
        let p_u = r(record::DERIVATIVE_U).xyz();
        let p_v = r(record::DERIVATIVE_V).xyz();
        let h_u = m.detail[1] * slope.x / m.texel[0];
        let h_v = m.detail[1] * slope.y / m.texel[1];
        n = displaced_normal(unit(n), p_u, p_v, h_u, h_v);
        steps.push(Step::new(
            "6",
            "Displacement mapping",
            "n' = bump_normal(n, p_u, p_v, h_u/|p_u×p_v|, h_v/|p_u×p_v|)",
            vec![
                ("p_u".into(), v3(p_u)),
                ("p_v".into(), v3(p_v)),
                ("h_u, h_v".into(), format!("{h_u:.4}, {h_v:.4}")),
                ("n'".into(), v3(n)),
            ],
        ));
    }
    if has(f, BUMP) {
        let k = m.detail[0];
        let (b_u, b_v) = (k * slope.x, k * slope.y);
        n = bump_normal_orthonormal(n, t, -b, b_u, b_v);
        steps.push(Step::new(
            "4",
            "Bump mapping",
            "n' = normalize(n − b_v (n × p_u) + b_u (n × p_v)) = normalize(n − b_u·t + b_v·b) in the orthonormal frame",
            vec![
                ("p_u = t".into(), v3(t)),
                ("p_v = −b".into(), v3(-b)),
                ("b_u, b_v".into(), format!("{b_u:.4}, {b_v:.4}")),
                ("n'".into(), v3(n)),
            ],
        ));
    }
    let two = has(f, TWO_CHANNEL);
    let normal_texel = r(record::NORMAL_TEXEL);
    if has(f, NORMAL_TANGENT) {
        let d = decode_direction(normal_texel.xyz(), two);
        let scaled = d * Vec3::new(m.maps[0], m.maps[1], 1.0);
        n = unit(t * scaled.x + b * scaled.y + n * scaled.z);
        steps.push(Step::new(
            "5",
            "Normal mapping (tangent space)",
            "N = normalize(T·x + B·y + n·z), (x, y, z) = 2·texel − 1 (x, y scaled)",
            vec![
                ("texel".into(), v3(normal_texel.xyz())),
                ("(x, y, z)".into(), v3(scaled)),
                ("N".into(), v3(n)),
            ],
        ));
    } else if has(f, NORMAL_OBJECT) {
        let d = decode_direction(normal_texel.xyz(), two);
        n = unit(object_normal * d);
        steps.push(Step::new(
            "5",
            "Normal mapping (object space)",
            "N = normalize(M_normal · (2·texel − 1))",
            vec![
                ("texel".into(), v3(normal_texel.xyz())),
                ("N".into(), v3(n)),
            ],
        ));
    } else if !has(f, BUMP) && !has(f, DISPLACE) {
        n = unit(n);
    }
    if !front {
        n = -n;
    }
    normal_values.push(("front face".into(), front.to_string()));
    normal_values.push(("shading n (CPU)".into(), v3(n)));
    normal_values.push((
        "shading n (GPU)".into(),
        v3(r(record::SHADING_NORMAL).xyz()),
    ));
    steps.push(Step::new(
        "",
        "Shading normal",
        "n = the interpolated normal after the techniques above, negated on a back face",
        normal_values,
    ));
    if has(f, PARALLAX) {
        let moved = r(record::METALLIC_ROUGHNESS).zw();
        steps.push(Step::new(
            "11",
            "Parallax occlusion mapping",
            "uv' = where the view ray, marched through the carved height field, meets it",
            vec![
                ("uv".into(), format!("({:.4}, {:.4})", uv.x, uv.y)),
                (
                    "uv' (GPU)".into(),
                    format!("({:.4}, {:.4})", moved.x, moved.y),
                ),
            ],
        ));
    }
    let v = unit(eye - p);
    let mut vectors = vec![
        ("n".to_string(), n),
        ("v".to_string(), v),
        ("r".to_string(), reflect_view(v, n)),
    ];
    for (i, light) in lights.iter().enumerate() {
        let (l, _) = crate::math::light_incidence(light, p);
        vectors.push((format!("l{i}"), l));
        vectors.push((format!("h{i}"), unit(l + v)));
    }
    let ao = r(record::SHADING_NORMAL).w;
    let vis = [r(record::VISIBILITY_LO), r(record::VISIBILITY_HI)];
    let visible = |i: usize| vis[i / 4][i % 4];
    // `light_visibility`: a light the shading normal faces away from is not looked up.
    let faces = |i: usize| {
        lights
            .get(i)
            .is_some_and(|light| n.dot(crate::math::light_incidence(light, p).0) > 0.0)
    };
    let shadows = shadow_tests(probe, s, lighting, (&visible, &faces), &mut steps);

    let mut env = Vec3::ZERO;
    let mut reflection = None;
    if env_mode != 0 && !probe_light {
        env = r(record::ENVIRONMENT).xyz();
        let v = unit(eye - p);
        let rv = reflect_view(v, n);
        let mut values = vec![("v".into(), v3(v)), ("r = 2(n·v)n − v".into(), v3(rv))];
        let (section, title, formula) = match env_mode {
            1 => {
                let (face, fuv) = cube_face_uv(rv);
                values.push(("face".into(), face.name().to_string()));
                values.push(("face uv".into(), format!("({:.4}, {:.4})", fuv.x, fuv.y)));
                let cpu = env_cube.map(|cube| Vec4::from(cube.sample(rv)).xyz());
                if let Some(texel) = cpu {
                    values.push(("texel (CPU, bilinear, level 0)".into(), v3(texel)));
                }
                reflection = Some(super::CubeLookup {
                    r: rv,
                    face: face.name(),
                    cpu,
                    gpu: env,
                });
                if reflected.own_probe {
                    (
                        "2c",
                        "Dynamic cube map (the object's own probe)",
                        "six 90° views from the object's centre; face = the largest |r_i|, (u, v) = ((sc/|ma| + 1)/2, (tc/|ma| + 1)/2)",
                    )
                } else {
                    (
                        "2b",
                        "Cube environment map",
                        "face = the largest |r_i|, (u, v) = ((sc/|ma| + 1)/2, (tc/|ma| + 1)/2)",
                    )
                }
            }
            2 => {
                let suv = sphere_map_uv_lecture(rv);
                values.push(("(u, v)".into(), format!("({:.4}, {:.4})", suv.x, suv.y)));
                (
                    "2a",
                    "Sphere map (the slide's)",
                    "u = atan2(r_y, r_x)/2π + ½, v = arccos(r_z)/π",
                )
            }
            3 => {
                let view = glam::Mat4::from_cols_array_2d(&probe.frame.view);
                let suv = matcap_uv(view.transform_vector3(rv));
                values.push(("(s, t)".into(), format!("({:.4}, {:.4})", suv.x, suv.y)));
                (
                    "2a",
                    "Sphere map (view space, matcap)",
                    "m = 2√(r_x² + r_y² + (r_z + 1)²), (s, t) = (r_x/m + ½, r_y/m + ½)",
                )
            }
            _ => {
                let clip = r(record::FRAGMENT);
                let size = probe.size;
                let puv = (clip.x / size.0 as f32, clip.y / size.1 as f32);
                values.push((
                    "projective uv".into(),
                    format!("({:.4}, {:.4})", puv.0, puv.1),
                ));
                (
                    "2d",
                    "Planar mirror",
                    "uv = the main camera's NDC of this pixel → [0, 1], y down",
                )
            }
        };
        values.push(("texel (GPU's sample)".into(), v3(env)));
        values.push(("reflectivity k".into(), format!("{:.4}", m.env[1])));
        steps.push(Step::new(section, title, formula, values));
    }
    let mut c = base.xyz();
    if !has(f, UNLIT) {
        let mr = r(record::METALLIC_ROUGHNESS).xy();
        if has_high(f, PBR) {
            c = shade_pbr(
                &mut steps,
                (n, p, eye),
                PbrSurface {
                    base: base.xyz(),
                    metallic: mr.x,
                    roughness: mr.y,
                },
                ao,
                (probe, lights, &visible),
            );
        } else {
            let (albedo, ks, shininess) = if has_high(f, METALLIC_ROUGHNESS) {
                crate::math::metallic_roughness_terms(base.xyz(), mr.x, mr.y)
            } else {
                (
                    base.xyz(),
                    Vec3::from_slice(&m.specular[..3]),
                    m.specular[3],
                )
            };
            c = shade_blinn_phong(
                &mut steps,
                (n, p, eye),
                (albedo, ks, shininess),
                (ambient, ao),
                (lights, &visible),
            );
        }
    }
    if env_mode != 0 && !probe_light {
        let k = m.env[1];
        let mixed = c.lerp(env * ao, k);
        steps.push(Step::new(
            "2",
            "Reflection mixed in",
            "c = mix(c, env·ao, k)",
            vec![("c before".into(), v3(c)), ("c".into(), v3(mixed))],
        ));
        c = mixed;
    }
    if emitted != Vec3::ZERO {
        steps.push(Step::new(
            "",
            "Emission",
            "c = c + emitted",
            vec![("emitted".into(), v3(emitted))],
        ));
    }
    Prediction {
        color: (c + emitted).extend(output_alpha(f, base.w, r(record::EMITTED).w)),
        steps,
        reflection,
        vectors,
        shadows,
    }
}

/// §12 at the point for every light that casts shadows: where it is in the light's maps
/// and the lecture's comparison `lit = z − bias ≤ stored` at that texel's centre (the
/// stored depth found by bisection of the hardware comparison), beside the visibility the
/// GPU's filter gave; for PCF and PCSS, the filter's disc and taps ([`filter_taps`]).
fn shadow_tests(
    probe: &PixelProbe,
    s: &ProbedSurface,
    lighting: &Lighting<'_>,
    (visible, faces): (&dyn Fn(usize) -> f32, &dyn Fn(usize) -> bool),
    steps: &mut Vec<Step>,
) -> Vec<super::ShadowTest> {
    let mut tests = Vec::new();
    for i in 0..crate::scene::MAX_LIGHTS {
        let at = probe.get(record::SHADOW_0 + 2 * i);
        let test = probe.get(record::SHADOW_TEST_0 + 2 * i);
        if test.w < 0.5 {
            continue;
        }
        let filter = match code_filter(s.shadow_lights, i) {
            0 => "hard",
            1 => "pcf",
            _ => "pcss",
        };
        let settings = lighting.shadows.get(i).copied().flatten();
        let directional = code_kind(s.shadow_lights, i) == 1;
        let t = super::ShadowTest {
            light: i,
            filter,
            depth: test.x,
            stored: test.y,
            lit_at_centre: test.x <= test.y,
            visibility: visible(i),
            looked_up: faces(i),
            taps: settings
                .filter(|_| filter != "hard")
                .map(|settings| filter_taps(probe, i, (settings, directional), test.z)),
        };
        steps.push(Step::new(
            "12",
            "Shadow maps",
            "lit = z_light(p') − bias ≤ depth_map(proj_light(p')), p' = p moved along its normal by the normal offset",
            vec![
                ("light".into(), i.to_string()),
                (
                    "proj_light(p'): map uv, layer".into(),
                    format!("({:.4}, {:.4}), {}", at.x, at.y, at.z as u32),
                ),
                ("z_light(p')".into(), format!("{:.6}", at.w)),
                ("bias (in depth units)".into(), format!("{:.6}", at.w - test.x)),
                ("z − bias".into(), format!("{:.6}", test.x)),
                (
                    "stored depth at the texel's centre (by bisection)".into(),
                    format!("{:.6}", test.y),
                ),
                (
                    "comparison there".into(),
                    (if t.lit_at_centre { "lit" } else { "in shadow" }).into(),
                ),
                ("a texel's world size".into(), format!("{:.5}", test.z)),
                (
                    format!("visibility through the {filter} filter (GPU)"),
                    format!("{:.4}", t.visibility),
                ),
            ],
        ));
        if let Some(taps) = &t.taps {
            steps.push(filter_step(i, filter, taps));
        }
        tests.push(t);
    }
    tests
}

/// Light `i`'s PCF / PCSS filter at the pixel from its records: the disc's turn beside its
/// CPU twin (`2π·gradient_noise` of the pixel's centre), its radius beside the CPU's (the
/// light's `radius`; for PCSS [`pcss_radius`] of the blockers' distance the GPU found), and
/// [`pcf_visibility`] of the GPU's 16 comparisons. `texel`: a texel's world size at the
/// point.
fn filter_taps(
    probe: &PixelProbe,
    i: usize,
    (settings, directional): (ShadowSettings, bool),
    texel: f32,
) -> super::FilterTaps {
    let disc = probe.get(record::FILTER_0 + 5 * i);
    let taps: [f32; 16] = std::array::from_fn(|k| probe.get(record::TAPS_0 + 5 * i + k / 4)[k % 4]);
    let pixel = glam::Vec2::new(probe.pixel.0 as f32 + 0.5, probe.pixel.1 as f32 + 0.5);
    let angle = std::f32::consts::TAU * gradient_noise(pixel);
    let blocker = (disc.z >= 0.0).then_some((disc.z, disc.w));
    let pcss = settings.filter == crate::techniques::shadows::ShadowFilter::Pcss;
    let radius = match (pcss, blocker) {
        (false, _) => settings.radius,
        (true, Some((blocker, receiver))) => {
            pcss_radius(receiver, blocker, (settings.light_size, directional), texel)
        }
        // No blocker: wholly lit, no tap taken.
        (true, None) => -1.0,
    };
    super::FilterTaps {
        // The GPU reads its turn off the matrix: −π..π.
        angle: (disc.x.rem_euclid(std::f32::consts::TAU), angle),
        radius: (disc.y, radius),
        blocker: blocker.filter(|_| pcss),
        visibility: if radius < 0.0 {
            1.0
        } else {
            pcf_visibility(&taps)
        },
        taps,
    }
}

/// The step that shows a filter's disc and taps.
fn filter_step(i: usize, filter: &str, f: &super::FilterTaps) -> Step {
    let mut values = vec![
        ("light".into(), i.to_string()),
        (
            "θ = 2π·IGN(pixel): GPU, CPU".into(),
            format!("{:.4}, {:.4}", f.angle.0, f.angle.1),
        ),
        (
            "disc radius r (texels): GPU, CPU".into(),
            format!("{:.3}, {:.3}", f.radius.0, f.radius.1),
        ),
    ];
    if let Some((blocker, receiver)) = f.blocker {
        values.push((
            "blockers' mean distance, receiver's (PCSS)".into(),
            format!("{blocker:.4}, {receiver:.4}"),
        ));
    }
    if f.radius.1 < 0.0 {
        values.push(("taps".into(), "none: no blocker, wholly lit".into()));
    } else {
        let all = !rim_agrees(&f.taps);
        for (k, value) in f.taps.iter().enumerate() {
            let d = pcf_tap(k, f.angle.1, f.radius.1);
            let taken = k < 4 || all;
            values.push((
                format!("tap {k} at ({:+.2}, {:+.2}) texels", d.x, d.y),
                if taken {
                    format!("{value:.4}")
                } else {
                    format!("{value:.4} (not taken: the rim agrees)")
                },
            ));
        }
    }
    values.push((
        "visibility from the taps (CPU)".into(),
        format!("{:.4}", f.visibility),
    ));
    Step::new(
        "12",
        if filter == "pcss" {
            "Shadow filter: PCSS"
        } else {
            "Shadow filter: PCF"
        },
        "vis = the mean of the comparisons at uv + R(θ)·d_k·r (k < 16), or of the rim's four (k < 4) where they agree",
        values,
    )
}

fn output_alpha(f: u64, a: f32, coverage: f32) -> f32 {
    if has_high(f, ALPHA_TO_COVERAGE) {
        coverage
    } else if has(f, OPAQUE) {
        1.0
    } else {
        a
    }
}

/// `shade_blinn_phong`: `c = ambient·ao·albedo + Σ vis·I·(albedo·(n·l) + k_s·(n·h)^s)`.
fn shade_blinn_phong(
    steps: &mut Vec<Step>,
    (n, p, eye): (Vec3, Vec3, Vec3),
    (albedo, ks, shininess): (Vec3, Vec3, f32),
    (ambient, ao): (Vec3, f32),
    (lights, visible): (&[Light], &dyn Fn(usize) -> f32),
) -> Vec3 {
    let d = eye - p;
    let distance = d.length();
    let v = d / distance;
    let mut c = ambient * ao * albedo;
    let mut values = vec![
        ("albedo".into(), v3(albedo)),
        ("k_s, s".into(), format!("{}, {shininess:.2}", v3(ks))),
        ("ambient·ao·albedo".into(), v3(c)),
        ("v".into(), v3(v)),
    ];
    for (i, light) in lights.iter().enumerate() {
        let (l, radiance) = crate::math::light_incidence(light, p);
        let ndl = n.dot(l);
        let h = unit(l + v);
        if ndl > 0.0 {
            let w = l * distance + d;
            let ndh = n.dot(w) / w.length().max(1e-30);
            let spec = ndh.max(0.0).powf(shininess);
            let term = radiance * visible(i) * (albedo * ndl + ks * spec);
            c += term;
            values.push((
                format!("light {i}"),
                format!(
                    "l = {}, h = {}, n·l = {ndl:.4}, (n·h)^s = {spec:.4}, I·att = {}, shadow visibility {:.3}, contribution {}",
                    v3(l),
                    v3(h),
                    v3(radiance),
                    visible(i),
                    v3(term)
                ),
            ));
        } else {
            values.push(facing_away(i, l, ndl));
        }
    }
    values.push(("c".into(), v3(c)));
    steps.push(Step::new(
        "",
        "Blinn-Phong",
        "c = ambient·ao·albedo + Σ vis·I·att·(albedo·max(n·l, 0) + k_s·max(n·h, 0)^s), h = normalize(l + v)",
        values,
    ));
    c
}

/// The line of a light the surface faces away from.
fn facing_away(i: usize, l: Vec3, ndl: f32) -> (String, String) {
    (
        format!("light {i}"),
        format!("l = {}, n·l = {ndl:.4} ≤ 0: no contribution", v3(l)),
    )
}

/// `shade_pbr`: the light around, `ao·(c_diff·A(n) + S·L_pre(r, ρ))`, plus `π·f·E·(n·l)`
/// per light.
fn shade_pbr(
    steps: &mut Vec<Step>,
    (n, p, eye): (Vec3, Vec3, Vec3),
    s: PbrSurface,
    ao: f32,
    (probe, lights, visible): (&PixelProbe, &[Light], &dyn Fn(usize) -> f32),
) -> Vec3 {
    let v = unit(eye - p);
    let n_v = n.dot(v);
    let rv = 2.0 * n_v * n - v;
    let ab = probe.get(record::SPLIT_SUM);
    let (a, b) = (ab.x, ab.y);
    let specular = pbr::split_sum::specular_albedo(s.f0(), (a, b), true);
    let around = probe.get(record::IRRADIANCE).xyz();
    let along = probe.get(record::PREFILTERED).xyz();
    let mut c = ao * (s.diffuse() * around + specular * along);
    let reference = pbr::split_sum::split_sum(n_v.clamp(0.0, 1.0), s.roughness, 256);
    let mut values = vec![
        (
            "base, metallic, roughness".into(),
            format!("{}, {:.4}, {:.4}", v3(s.base), s.metallic, s.roughness),
        ),
        ("α = roughness²".into(), format!("{:.4}", s.alpha())),
        ("F0 = mix(0.04, base, metallic)".into(), v3(s.f0())),
        ("c_diff = base·(1 − metallic)".into(), v3(s.diffuse())),
        ("v, n·v".into(), format!("{}, {n_v:.4}", v3(v))),
        ("r = 2(n·v)n − v".into(), v3(rv)),
        (
            "split-sum (A, B), table (GPU)".into(),
            format!("({a:.4}, {b:.4})"),
        ),
        (
            "split-sum (A, B), integral (CPU, 256 samples)".into(),
            format!("({:.4}, {:.4})", reference.0, reference.1),
        ),
        ("S = (F0·A + B)(1 + F0(1/(A+B) − 1))".into(), v3(specular)),
        ("A(n): irradiance / π (GPU)".into(), v3(around)),
        (
            format!(
                "L_pre(r, ρ): prefiltered, level ρ·{}",
                pbr::prefilter::LEVELS - 1
            ),
            v3(along),
        ),
        ("ao".into(), format!("{ao:.4}")),
        ("light around".into(), v3(c)),
    ];
    for (i, light) in lights.iter().enumerate() {
        let (l, radiance) = crate::math::light_incidence(light, p);
        let ndl = n.dot(l);
        if ndl > 0.0 {
            let h = unit(l + v);
            let alpha = s.alpha();
            let d = pbr::ggx_distribution(n.dot(h).max(0.0), alpha);
            let vis = pbr::smith_visibility(n_v, ndl, alpha);
            let fresnel = pbr::schlick_fresnel(s.f0(), v.dot(h));
            let term =
                std::f32::consts::PI * pbr::brdf(n, v, l, &s) * radiance * (ndl * visible(i));
            c += term;
            values.push((
                format!("light {i}"),
                format!(
                    "l = {}, h = {}, n·l = {ndl:.4}, D = {d:.4}, V = {vis:.4}, F = {}, E = {}, shadow visibility {:.3}, π·f·E·(n·l) = {}",
                    v3(l),
                    v3(h),
                    v3(fresnel),
                    v3(radiance),
                    visible(i),
                    v3(term)
                ),
            ));
        } else {
            values.push(facing_away(i, l, ndl));
        }
    }
    values.push(("c".into(), v3(c)));
    steps.push(Step::new(
        "13",
        "Physically based shading",
        "c = ao·(c_diff·A(n) + S·L_pre(r, ρ)) + Σ π·f(l, v)·E·(n·l), f = (1 − F)·c_diff/π + F·D·V",
        values,
    ));
    c
}
