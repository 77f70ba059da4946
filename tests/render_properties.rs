//! Properties of the core pipeline that fail when the math or the pipeline is wrong.

mod common;

use common::{gpu, lin, render, scene_from_toml};
use glam::{Vec3, Vec4};
use mappa::assets::{ColorSpace, Image, Mesh};
use mappa::gpu::SamplerOptions;
use mappa::math::{Camera, Light, PhongMaterial, Projection, blinn_phong, pixel_ray, ray_sphere};
use mappa::scene::{MaterialData, SceneData, TextureData};

fn two_quads(red_first: bool) -> String {
    let red = r#"
[[objects]]
mesh = { kind = "plane", size = [2.0, 2.0] }
material = "red"
position = [-0.5, 0.0, 0.5]
rotation = [90.0, 0.0, 0.0]
"#;
    let blue = r#"
[[objects]]
mesh = { kind = "plane", size = [2.0, 2.0] }
material = "blue"
position = [0.5, 0.0, -0.5]
rotation = [90.0, 0.0, 0.0]
"#;
    let head = r#"
[scene]
background = [0.0, 0.0, 0.0]
[camera]
position = [0.0, 0.0, 5.0]
[materials.red]
base_color = [1.0, 0.0, 0.0, 1.0]
unlit = true
[materials.blue]
base_color = [0.0, 0.0, 1.0, 1.0]
unlit = true
"#;
    if red_first {
        format!("{head}{red}{blue}")
    } else {
        format!("{head}{blue}{red}")
    }
}

#[test]
fn near_object_occludes_far_one_whatever_the_draw_order() {
    let a = render(scene_from_toml(&two_quads(true)), 0.0, 128, 128, false);
    let b = render(scene_from_toml(&two_quads(false)), 0.0, 128, 128, false);
    // The overlap is around the centre: the near (red) quad must win in both orders.
    for img in [&a, &b] {
        let c = img.get_pixel(64, 64);
        assert_eq!([c[0], c[1], c[2]], [255, 0, 0], "centre pixel {c:?}");
        // Right of the red quad only the blue one is visible.
        let r = img.get_pixel(100, 64);
        assert_eq!([r[0], r[1], r[2]], [0, 0, 255], "right pixel {r:?}");
    }
    assert_eq!(a, b, "draw order changed the image");
}

/// A 2x2 plane filling a `size`-pixel square under an orthographic camera of height
/// `view_height` looking down, textured with `image` (unlit) so texel (x, y) of the image
/// lands on pixel (x, y) when the sizes match and `uv_scale` is 1.
fn textured_quad_scene(
    image: Image,
    sampler: SamplerOptions,
    uv_scale: f32,
    view_height: f32,
) -> SceneData {
    let mut data = SceneData::empty("textured quad");
    data.camera = Camera {
        position: Vec3::new(0.0, 5.0, 0.0),
        target: Vec3::ZERO,
        up: Vec3::NEG_Z,
        projection: Projection::Orthographic {
            height: view_height,
        },
        near: 0.1,
        far: 10.0,
    };
    data.textures.push(TextureData {
        name: "image".into(),
        image,
        sampler,
    });
    let unlit = MaterialData {
        name: "unlit".into(),
        texture: Some(0),
        unlit: true,
        uv_scale: glam::Vec2::splat(uv_scale),
        ..MaterialData::default()
    };
    data.push_object("quad", Mesh::plane(2.0, 2.0, 1), unlit);
    data
}

#[test]
fn texels_arrive_unchanged_one_to_one() {
    // A noisy 64x64 texture mapped one texel to one pixel, nearest filter, unlit.
    let mut seed = 0x1234_5678u32;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        (seed >> 24) as u8
    };
    let bytes: Vec<u8> = (0..64 * 64 * 4).map(|_| next()).collect();
    let image = Image::from_rgba8(64, 64, bytes.clone(), ColorSpace::Srgb);
    let data = textured_quad_scene(image, SamplerOptions::nearest_exact(), 1.0, 2.0);
    let out = render(data, 0.0, 64, 64, false);
    // Colour exactly; the material is opaque, so every pixel's alpha is 1 whatever the
    // texel's (an opaque surface covers what is behind it).
    let mismatches = out
        .as_raw()
        .chunks_exact(4)
        .zip(bytes.chunks_exact(4))
        .filter(|(a, b)| a[..3] != b[..3] || a[3] != 255)
        .count();
    assert_eq!(mismatches, 0, "{mismatches} pixels differ from the texture");
}

#[test]
fn wrap_modes_repeat_clamp_and_mirror_outside_zero_to_one() {
    use mappa::gpu::TextureWrap;
    // Texels: red, green / blue, white. With uv in 0..2 the first row of quarters reads
    // R G R G (repeat), R G G G (clamp), R G G R (mirror).
    let texels = vec![
        255, 0, 0, 255, 0, 255, 0, 255, //
        0, 0, 255, 255, 255, 255, 255, 255,
    ];
    let image = Image::from_rgba8(2, 2, texels, ColorSpace::Srgb);
    let red = [255, 0, 0];
    let green = [0, 255, 0];
    for (wrap, expected) in [
        (TextureWrap::Repeat, [red, green, red, green]),
        (TextureWrap::Clamp, [red, green, green, green]),
        (TextureWrap::Mirror, [red, green, green, red]),
    ] {
        let sampler = SamplerOptions {
            wrap,
            ..SamplerOptions::nearest_exact()
        };
        let out = render(
            textured_quad_scene(image.clone(), sampler, 2.0, 2.0),
            0.0,
            64,
            64,
            false,
        );
        let row: Vec<[u8; 3]> = [8, 24, 40, 56]
            .iter()
            .map(|&x| {
                let p = out.get_pixel(x, 8);
                [p[0], p[1], p[2]]
            })
            .collect();
        assert_eq!(row, expected, "{wrap:?}");
    }
}

#[test]
fn mipmaps_average_a_minified_checker_to_its_linear_mean() {
    // A one-texel checker seen ~4x minified: with the mip chain every pixel is the linear
    // average (0.5, sRGB 188); without it the samples alias between black and white.
    let checker = mappa::assets::procedural::checker(256, 256, [1.0; 3], [0.0; 3]);
    let view = 2.1; // a non-integer ratio, so samples do not sit on texel boundaries
    let with = SamplerOptions::default();
    let without = SamplerOptions {
        mipmaps: false,
        ..SamplerOptions::default()
    };
    let mipped = render(
        textured_quad_scene(checker.clone(), with, 1.0, view),
        0.0,
        64,
        64,
        false,
    );
    let aliased = render(
        textured_quad_scene(checker, without, 1.0, view),
        0.0,
        64,
        64,
        false,
    );
    let centre = |img: &mappa::gpu::RgbaImage| -> Vec<u8> {
        (8..56)
            .flat_map(|y| (8..56).map(move |x| (x, y)))
            .map(|(x, y)| img.get_pixel(x, y)[0])
            .collect()
    };
    let m = centre(&mipped);
    assert!(
        m.iter().all(|&v| (185..=191).contains(&v)),
        "mipped range {:?}..{:?}",
        m.iter().min(),
        m.iter().max()
    );
    let a = centre(&aliased);
    let spread = a.iter().max().unwrap() - a.iter().min().unwrap();
    assert!(
        spread > 100,
        "without mipmaps the checker should alias, spread {spread}"
    );
}

fn lit_sphere(direction: Vec3, specular: f32) -> (SceneData, PhongMaterial, Vec<Light>) {
    let material = PhongMaterial {
        albedo: Vec3::new(0.8, 0.7, 0.6),
        specular: Vec3::splat(specular),
        shininess: 24.0,
    };
    let lights = vec![Light::Directional {
        direction: direction.normalize(),
        color: Vec3::ONE,
        intensity: 1.0,
    }];
    let mut data = SceneData::empty("sphere");
    data.camera = Camera {
        position: Vec3::new(0.0, 0.0, 4.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 40.0 },
        near: 0.5,
        far: 10.0,
    };
    data.ambient = Vec3::splat(0.05);
    data.lights = lights.clone();
    let matte = MaterialData {
        name: "matte".into(),
        base_color: material.albedo.extend(1.0),
        specular: material.specular,
        shininess: material.shininess,
        ..MaterialData::default()
    };
    data.push_object("sphere", Mesh::uv_sphere(1.0, 160, 80), matte);
    (data, material, lights)
}

#[test]
fn lit_sphere_is_brightest_where_n_dot_l_is_largest() {
    let direction = -Vec3::new(0.5, 0.4, 1.0);
    let (data, _, _) = lit_sphere(direction, 0.0);
    let camera = data.camera;
    let (w, h) = (128, 128);
    let img = render(data, 0.0, w, h, false);
    let (mut best, mut best_px) = (0.0f32, (0, 0));
    for (x, y, p) in img.enumerate_pixels() {
        let v = lin(p[0]) + lin(p[1]) + lin(p[2]);
        if v > best {
            best = v;
            best_px = (x, y);
        }
    }
    let (o, d) = pixel_ray(&camera, best_px.0 as f32, best_px.1 as f32, w, h);
    let t = ray_sphere(o, d, Vec3::ZERO, 1.0).expect("brightest pixel is on the sphere");
    let n = (o + d * t).normalize();
    let l = -direction.normalize();
    let angle = n.dot(l).clamp(-1.0, 1.0).acos().to_degrees();
    assert!(
        angle < 4.0,
        "brightest normal is {angle:.2}° away from the light"
    );
}

#[test]
fn gpu_shading_matches_the_cpu_blinn_phong_reference() {
    let direction = -Vec3::new(-0.6, 0.5, 0.8);
    let (data, material, lights) = lit_sphere(direction, 0.5);
    compare_with_cpu_shading(data, material, lights);
}

#[test]
fn gpu_shading_matches_the_cpu_reference_with_point_and_directional_lights() {
    // A point light first and a directional one second: each light's kind is a pipeline
    // constant, so a wrong index would shade the point light as directional.
    let (mut data, material, _) = lit_sphere(Vec3::NEG_Z, 0.5);
    let lights = point_and_directional();
    data.lights = lights.clone();
    compare_with_cpu_shading(data, material, lights);
}

/// A point light first and a directional one second. The point light's range (glTF's
/// cut-off, 3.5) ends inside the sphere's far side: the window runs from 0.9 to 0 over it.
fn point_and_directional() -> Vec<Light> {
    vec![
        Light::Point {
            position: Vec3::new(1.6, 1.2, 2.2),
            color: Vec3::new(1.0, 0.8, 0.6),
            intensity: 2.5,
            attenuation: Vec3::new(1.0, 0.2, 0.1),
            range: 3.5,
        },
        Light::Directional {
            direction: Vec3::new(0.4, -0.2, -1.0).normalize(),
            color: Vec3::new(0.3, 0.4, 0.6),
            intensity: 1.0,
        },
    ]
}

/// Renders `data` (a unit sphere at the origin) at 128² and compares each sphere pixel
/// away from the silhouette with `expected(n, p)` (clipped to 1): `(worst, mean, pixels)`
/// of the largest channel difference, in linear units.
fn sphere_against(data: SceneData, expected: impl Fn(Vec3, Vec3) -> Vec3) -> (f32, f32, usize) {
    let camera = data.camera;
    let (w, h) = (128, 128);
    let img = render(data, 0.0, w, h, false);
    let (mut worst, mut total, mut count) = (0.0f32, 0.0f32, 0);
    for (x, y, p) in img.enumerate_pixels() {
        let (o, d) = pixel_ray(&camera, x as f32, y as f32, w, h);
        let Some(t) = ray_sphere(o, d, Vec3::ZERO, 1.0) else {
            continue;
        };
        let hit = o + d * t;
        let n = hit.normalize();
        if n.dot(-d) < 0.3 {
            continue; // silhouette: the tessellated sphere's edge differs from the ideal one
        }
        let got = Vec3::new(lin(p[0]), lin(p[1]), lin(p[2]));
        let err = (got - expected(n, hit).min(Vec3::ONE)).abs().max_element();
        worst = worst.max(err);
        total += err;
        count += 1;
    }
    (worst, total / count.max(1) as f32, count)
}

fn compare_with_cpu_shading(data: SceneData, material: PhongMaterial, lights: Vec<Light>) {
    let (eye, ambient) = (data.camera.position, data.ambient);
    let (worst, mean, count) = sphere_against(data, |n, p| {
        blinn_phong(n, p, eye, &lights, ambient, &material)
    });
    assert!(count > 3000, "only {count} sphere pixels");
    assert!(
        worst < 0.03 && mean < 0.004,
        "worst {worst:.4}, mean {mean:.5} (linear units)"
    );
}

/// glTF's metallic-roughness BRDF on the GPU against `pbr::shade_pbr` on the CPU, for a
/// dielectric and a metal, smooth and rough, under a point and a directional light.
#[test]
fn gpu_pbr_shading_matches_the_cpu_reference() {
    use mappa::scene::{MaterialData, MetallicRoughness};
    use mappa::techniques::pbr::{PbrSurface, shade_pbr};
    let (mut data, _, _) = lit_sphere(Vec3::NEG_Z, 0.5);
    let lights = point_and_directional();
    data.lights = lights.clone();
    let camera = data.camera;
    let ambient = data.ambient;
    for (metallic, roughness) in [(0.0, 0.35), (0.0, 0.8), (1.0, 0.35), (1.0, 0.8)] {
        let surface = PbrSurface {
            base: Vec3::new(0.8, 0.6, 0.3),
            metallic,
            roughness,
        };
        let mut scene = data.clone();
        let sphere = scene.objects[0].material;
        scene.materials[sphere] = MaterialData {
            name: "pbr".into(),
            base_color: surface.base.extend(1.0),
            metallic_roughness: Some(MetallicRoughness {
                metallic,
                roughness,
                texture: None,
            }),
            pbr: true,
            ..MaterialData::default()
        };
        let (worst, mean, count) = sphere_against(scene, |n, p| {
            shade_pbr(n, p, camera.position, &lights, ambient, None, 1.0, &surface)
        });
        eprintln!("metallic {metallic}, roughness {roughness}: worst {worst:.4}, mean {mean:.5}");
        assert!(count > 3000, "only {count} sphere pixels");
        assert!(
            worst < 0.03 && mean < 0.004,
            "metallic {metallic}, roughness {roughness}: worst {worst:.4}, mean {mean:.5}"
        );
    }
}

/// The environment's diffuse light on a white dielectric sphere (no lights, no ambient):
/// each pixel is `shade_pbr` with the sky's nine harmonics (`Irradiance::at`), which give
/// more light from the bright sky (+y) than from the ground.
#[test]
fn gpu_environment_irradiance_matches_the_cpu_harmonics() {
    use mappa::techniques::pbr::{EnvironmentReference, PbrSurface, shade_pbr};
    let data = scene_from_toml(
        "[scene]\nambient = [0, 0, 0]\nbackground = [0, 0, 0]\n\
         [camera]\nposition = [0, 0, 4]\ntarget = [0, 0, 0]\nfov_y = 40\n\
         [environment]\nsource = { kind = \"sky\", size = 64, sun_direction = [0.3, 0.6, 0.5], clouds = 0.3, seed = 3 }\n\
         skybox = false\n\
         [materials.white]\nshading = \"pbr\"\nbase_color = [0.9, 0.9, 0.9, 1]\nmetallic = 0\nroughness = 0.7\n\
         [[objects]]\nmesh = { kind = \"sphere\", radius = 1.0, segments = 160, rings = 80 }\nmaterial = \"white\"\n",
    );
    let environment = EnvironmentReference::new(&data.environment.as_ref().expect("sky").cube, 32);
    let irradiance = environment.irradiance;
    let eye = data.camera.position;
    let surface = PbrSurface {
        base: Vec3::splat(0.9),
        metallic: 0.0,
        roughness: 0.7,
    };
    let (worst, mean, count) = sphere_against(data, |n, p| {
        shade_pbr(
            n,
            p,
            eye,
            &[],
            Vec3::ZERO,
            Some(&environment),
            1.0,
            &surface,
        )
    });
    let (top, bottom) = (irradiance.at(Vec3::Y), irradiance.at(Vec3::NEG_Y));
    eprintln!(
        "environment irradiance: worst {worst:.4}, mean {mean:.5}; E/π up {top}, down {bottom}"
    );
    assert!(count > 3000, "only {count} sphere pixels");
    assert!(
        worst < 0.02 && mean < 0.004,
        "worst {worst:.4}, mean {mean:.5}"
    );
    // The sky's cube is read the right way up: more light from above than from the ground.
    assert!(
        top.length() > bottom.length() * 1.2,
        "up {top}, down {bottom}"
    );
}

/// A cube of `side`² faces whose texels are `radiance` (0..1) of their direction.
fn cube_of(
    side: u32,
    radiance: impl Fn(Vec3) -> Vec3,
) -> mappa::techniques::environment::CubeImage {
    use mappa::techniques::environment::{CubeFace, CubeImage, cube_face_direction};
    let faces = CubeFace::ALL.map(|face| {
        Image::from_fn(side, side, ColorSpace::Linear, |x, y| {
            let uv = glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5) / side as f32;
            radiance(cube_face_direction(face, uv))
                .extend(1.0)
                .to_array()
        })
    });
    CubeImage::from_faces(faces).expect("cube")
}

/// One prefiltered level (`faces` of `side`² texels, linear) against `expected` at an
/// 8 × 8 grid of texels a face: (worst, mean, texels compared) of the largest channel
/// difference.
fn level_against(
    faces: &[Vec<Vec3>],
    side: u32,
    expected: impl Fn(Vec3) -> Vec3,
) -> (f32, f32, usize) {
    use mappa::techniques::environment::{CubeFace, cube_face_direction};
    let step = (side / 8).max(1) as usize;
    let (mut worst, mut total, mut count) = (0.0f32, 0.0f32, 0);
    for (face, texels) in CubeFace::ALL.iter().zip(faces) {
        for y in (0..side).step_by(step) {
            for x in (0..side).step_by(step) {
                let uv = glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5) / side as f32;
                let d = cube_face_direction(*face, uv);
                let err = (texels[(y * side + x) as usize] - expected(d))
                    .abs()
                    .max_element();
                worst = worst.max(err);
                total += err;
                count += 1;
            }
        }
    }
    (worst, total / count.max(1) as f32, count)
}

/// The prefiltered cube the GPU draws when a scene loads holds, at every texel of every
/// level, the GGX lobe integral `PrefilterReference::convolved` takes over the cube's
/// texels (a different estimator: quadrature, not importance sampling); level 0 is the
/// source. A level drawn at the wrong roughness, or a skipped level, would differ.
#[test]
fn the_gpu_prefiltered_cube_is_the_cpu_lobe_integral() {
    use mappa::gpu::GpuCubeTexture;
    use mappa::techniques::pbr::gpu::PrefilteredCube;
    use mappa::techniques::pbr::prefilter::{self, PrefilterReference};
    let gpu = gpu();
    // A sky brighter upwards with a bright band towards +x: smooth and sharp detail.
    let sky = |d: Vec3| {
        Vec3::new(0.15, 0.2, 0.3)
            + Vec3::new(0.5, 0.45, 0.35) * d.y.max(0.0)
            + Vec3::splat(0.45) * f32::from(d.x > 0.6)
    };
    let cube = cube_of(64, sky);
    let source = GpuCubeTexture::new(&gpu, &cube.faces, "test sky").expect("cube");
    let prefiltered = PrefilteredCube::new(&gpu, &source);
    gpu.check_validation().expect("no validation error");
    assert_eq!(prefiltered.side(), 64);
    let coarse = PrefilterReference::new(&cube, 32);
    let fine = PrefilterReference::new(&cube, 64);
    for level in 0..prefilter::LEVELS {
        let rho = prefilter::level_roughness(level);
        let side = prefilter::level_side(64, level);
        let faces = prefiltered.read_back(&gpu, level).expect("read back");
        let reference = if level <= 1 { &fine } else { &coarse };
        let (worst, mean, count) = level_against(&faces, side, |d| reference.convolved(d, rho));
        eprintln!(
            "prefiltered level {level} (ρ {rho}): worst {worst:.4}, mean {mean:.4} over {count}"
        );
        assert!(
            worst < 0.03 && mean < 0.01,
            "level {level}: worst {worst}, mean {mean}"
        );
    }
}

/// Roughness blurs monotonically: across the horizon of a sky white above and black
/// below, each level of the prefiltered cube rises more gently than the one before, as
/// the CPU integral does (the edge width `1/slope`, in degrees, from the two texels
/// either side of the horizon on the +X face, within 10 % of the CPU's at the same
/// directions). A level drawn at the wrong roughness, or skipped, breaks the order.
#[test]
fn a_rougher_level_blurs_the_horizon_wider() {
    use mappa::gpu::GpuCubeTexture;
    use mappa::techniques::pbr::gpu::PrefilteredCube;
    use mappa::techniques::pbr::prefilter::{self, PrefilterReference};
    let gpu = gpu();
    let cube = cube_of(128, |d| Vec3::splat(f32::from(d.y > 0.0)));
    let source = GpuCubeTexture::new(&gpu, &cube.faces, "test horizon").expect("cube");
    let prefiltered = PrefilteredCube::new(&gpu, &source);
    let reference = PrefilterReference::new(&cube, 64);
    let mut last = 0.0;
    for level in 1..prefilter::LEVELS {
        let rho = prefilter::level_roughness(level);
        let side = prefilter::level_side(128, level);
        // The +X face's middle column: row y looks at elevation atan(1 − 2(y + ½)/side)
        // (the face's tc axis is −y); rows side/2 − 1 and side/2 straddle the horizon.
        let faces = prefiltered.read_back(&gpu, level).expect("read back");
        let (above, below) = (side / 2 - 1, side / 2);
        let elevation = |y: u32| (1.0 - 2.0 * (y as f32 + 0.5) / side as f32).atan();
        let direction = |y: u32| Vec3::new(1.0, elevation(y).tan(), 0.0).normalize();
        let span = (elevation(above) - elevation(below)).to_degrees();
        let got = span
            / (faces[0][(above * side + side / 2) as usize].x
                - faces[0][(below * side + side / 2) as usize].x);
        let expected = span
            / (reference.convolved(direction(above), rho).x
                - reference.convolved(direction(below), rho).x);
        eprintln!("level {level} (ρ {rho}): horizon width {got:.2}° (CPU {expected:.2}°)");
        assert!(got > last * 1.2, "level {level}: {got}° after {last}°");
        assert!(
            (got / expected - 1.0).abs() < 0.1,
            "level {level}: {got}° vs {expected}°"
        );
        last = got;
    }
}

/// At roughness 0 a white metal is the lecture's mirror: a `pbr` sphere of metallic 1 and
/// roughness 0 under a sky (no lights, no ambient) looks like §2b's chrome sphere
/// (`environment = "cube"`, reflectivity 1) under the same sky, within a mean FLIP of
/// 0.02 (the prefiltered cube's level 0 is the sky resampled once more). Roughness 0.5
/// is visibly blurrier.
#[test]
fn a_smooth_white_metal_is_the_lectures_mirror_sphere() {
    use common::flip_mean;
    // Large enough that the mirror reads its sky near mip level 0, as level 0 of the
    // prefiltered cube is (smaller, the mirror's mip chain and the metal's level 0 part).
    const SIDE: u32 = 384;
    let scene = |material: &str| {
        scene_from_toml(&format!(
            "[scene]\nambient = [0, 0, 0]\nbackground = [0, 0, 0]\n\
             [camera]\nposition = [0, 0.4, 2.6]\ntarget = [0, 0, 0]\nfov_y = 50\n\
             [environment]\nsource = {{ kind = \"sky\", size = 256, sun_direction = [0.3, 0.6, 0.5], clouds = 0.5, seed = 7 }}\n\
             skybox = false\nlighting = true\n\
             [materials.sphere]\n{material}\n\
             [[objects]]\nmesh = {{ kind = \"sphere\", radius = 1.0, segments = 160, rings = 80 }}\nmaterial = \"sphere\"\n"
        ))
    };
    let mirror = render(
        scene("base_color = [1, 1, 1, 1]\nenvironment = \"cube\"\nreflectivity = 1"),
        0.0,
        SIDE,
        SIDE,
        false,
    );
    let metal = |roughness: f32| {
        render(
            scene(&format!(
                "shading = \"pbr\"\nbase_color = [1, 1, 1, 1]\nmetallic = 1\nroughness = {roughness}"
            )),
            0.0,
            SIDE,
            SIDE,
            false,
        )
    };
    let (smooth, _) = flip_mean(&mirror, &metal(0.0));
    let (rough, _) = flip_mean(&mirror, &metal(0.5));
    eprintln!(
        "mirror sphere against the pbr metal: roughness 0 FLIP {smooth:.4}, 0.5 FLIP {rough:.4}"
    );
    assert!(smooth < 0.02, "roughness 0: mean FLIP {smooth}");
    assert!(
        rough > 2.0 * smooth.max(0.01),
        "roughness 0.5: mean FLIP {rough}"
    );
}

/// The split-sum table the GPU fills at startup holds, at every texel's centre, the
/// `(A, B)` that `split_sum::split_sum` integrates on the CPU (to the table's 16-bit
/// floats); a table with its axes swapped would not.
#[test]
fn the_gpu_split_sum_table_is_the_cpu_integral() {
    use mappa::techniques::pbr::split_sum::{
        TABLE_SAMPLES, TABLE_SIDE, split_sum, table_coordinates,
    };
    let gpu = gpu();
    let renderer = mappa::render::Renderer::new(&gpu).expect("renderer");
    let table = renderer
        .lighting_input::<mappa::techniques::pbr::gpu::PbrLighting>()
        .expect("physically based shading is a lighting input")
        .brdf_table()
        .read_back(&gpu)
        .expect("table");
    let mut worst = 0.0f32;
    for y in 0..TABLE_SIDE {
        for x in 0..TABLE_SIDE {
            let (n_v, roughness) = table_coordinates(x, y);
            let (a, b) = split_sum(n_v, roughness, TABLE_SAMPLES);
            let [ga, gb] = table[(y * TABLE_SIDE + x) as usize];
            worst = worst.max((ga - a).abs()).max((gb - b).abs());
        }
    }
    eprintln!("split-sum table: worst difference {worst:.5}");
    assert!(worst < 0.004, "worst {worst}");
    // The corners: smooth and head-on reflects all (A ≈ 1, B ≈ 0); rough and grazing, little.
    let [a, b] = table[(TABLE_SIDE - 1) as usize];
    assert!(a > 0.95 && b < 0.02, "smooth, head-on: {a}, {b}");
}

/// The furnace test: a white metal sphere of any roughness in a uniform white environment
/// (the ambient, no lights) is as bright as the environment everywhere, within 2 %: the
/// energy single scattering loses at high roughness is given back. Without the
/// compensation the same spheres would lose `1 − (A + B)` of it.
#[test]
fn a_white_metal_sphere_vanishes_in_a_white_furnace() {
    use mappa::scene::MetallicRoughness;
    use mappa::techniques::pbr::split_sum::{TABLE_SAMPLES, split_sum};
    let furnace = 0.5;
    for roughness in [0.1f32, 0.5, 1.0] {
        let (mut data, _, _) = lit_sphere(Vec3::NEG_Z, 0.0);
        data.lights.clear();
        data.ambient = Vec3::splat(furnace);
        let sphere = data.objects[0].material;
        data.materials[sphere] = MaterialData {
            name: "white metal".into(),
            base_color: Vec4::ONE,
            metallic_roughness: Some(MetallicRoughness {
                metallic: 1.0,
                roughness,
                texture: None,
            }),
            pbr: true,
            ..MaterialData::default()
        };
        let camera = data.camera;
        let (w, h) = (96, 96);
        let img = render(data, 0.0, w, h, false);
        let (mut worst, mut count) = (0.0f32, 0);
        let mut single_worst = 0.0f32;
        for (x, y, p) in img.enumerate_pixels() {
            let (o, d) = pixel_ray(&camera, x as f32, y as f32, w, h);
            let Some(t) = ray_sphere(o, d, Vec3::ZERO, 1.0) else {
                continue;
            };
            let n = (o + d * t).normalize();
            if n.dot(-d) < 0.2 {
                continue;
            }
            let got = Vec3::new(lin(p[0]), lin(p[1]), lin(p[2]));
            worst = worst.max((got / furnace - Vec3::ONE).abs().max_element());
            let (a, b) = split_sum(n.dot(-d), roughness, TABLE_SAMPLES);
            single_worst = single_worst.max(1.0 - (a + b));
            count += 1;
        }
        eprintln!(
            "roughness {roughness}: worst {:.2} % off the furnace; single scattering alone would lose up to {:.1} %",
            worst * 100.0,
            single_worst * 100.0
        );
        assert!(count > 1500, "only {count} pixels");
        assert!(worst < 0.02, "roughness {roughness}: {worst}");
    }
}

#[test]
fn readback_handles_row_padding_at_odd_sizes() {
    // The linear value whose sRGB encoding is exactly 128.
    let toml = format!("[scene]\nbackground = [{}, 0.0, 1.0]\n", lin(128));
    for (w, h) in [(37, 23), (1, 1), (65, 3)] {
        let img = render(scene_from_toml(&toml), 0.0, w, h, false);
        assert_eq!(img.dimensions(), (w, h));
        for p in img.pixels() {
            assert_eq!(p.0, [128, 0, 255, 255]);
        }
    }
}

#[test]
fn msaa_smooths_edges_but_keeps_interiors() {
    let plain = render(scene_from_toml(&two_quads(true)), 0.0, 128, 128, false);
    let msaa = render(scene_from_toml(&two_quads(true)), 0.0, 128, 128, true);
    // Interiors identical.
    assert_eq!(plain.get_pixel(64, 64), msaa.get_pixel(64, 64));
    assert_eq!(plain.get_pixel(100, 64), msaa.get_pixel(100, 64));
    // Only MSAA produces intermediate edge colours (pixels mixing red and black, etc.).
    let mixed = |img: &mappa::gpu::RgbaImage| {
        img.pixels()
            .filter(|p| p.0[..3].iter().any(|&c| c != 0 && c != 255))
            .count()
    };
    assert_eq!(mixed(&plain), 0);
    assert!(
        mixed(&msaa) > 50,
        "MSAA produced {} blended pixels",
        mixed(&msaa)
    );
}

#[test]
fn absurd_target_sizes_are_errors_not_panics() {
    let gpu = gpu();
    let max = gpu.max_texture_side();
    for (w, h) in [(0, 10), (10, 0), (max + 1, 4)] {
        let err = mappa::gpu::OffscreenTarget::new(&gpu, w, h, false)
            .err()
            .expect("size must be rejected");
        assert!(err.to_string().contains("out of range"), "{err}");
    }
}

/// A row of HDR values per hue, `2^((x − 32)/4)` across: 1/256 to 181.
fn hdr_ramp() -> (u32, u32, Vec<Vec3>) {
    let hues = [
        Vec3::ONE,
        Vec3::new(1.0, 0.5, 0.2),
        Vec3::new(0.1, 0.3, 1.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.2),
        Vec3::new(0.9, 0.8, 0.05),
    ];
    let width = 64;
    let texels = hues
        .iter()
        .flat_map(|h| (0..width).map(move |x| *h * 2f32.powf((x as f32 - 32.0) / 4.0)))
        .collect();
    (width, hues.len() as u32, texels)
}

/// The tone-mapping pass on the GPU, each mapper at two exposures, over [`hdr_ramp`]:
/// every pixel is `ToneMapping::map` of its texel, sRGB-encoded, within one 8-bit step.
#[test]
fn the_gpu_tone_mapper_is_the_cpu_curve() {
    use mappa::techniques::tonemap::gpu::ToneMapPass;
    use mappa::techniques::tonemap::{ToneMapper, ToneMapping};
    let gpu = gpu();
    let (w, h, texels) = hdr_ramp();
    let source = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("test HDR ramp"),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let rgba: Vec<f32> = texels.iter().flat_map(|c| [c.x, c.y, c.z, 1.0]).collect();
    gpu.queue.write_texture(
        source.as_image_copy(),
        bytemuck::cast_slice(&rgba),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(w * 16),
            rows_per_image: None,
        },
        source.size(),
    );
    let source_view = source.create_view(&Default::default());
    let mut pass = ToneMapPass::new(&gpu);
    let target = mappa::gpu::OffscreenTarget::new(&gpu, w, h, false).expect("target");
    for mapper in ToneMapper::ALL {
        for exposure in [0.0, -1.5] {
            let mapping = ToneMapping { exposure, mapper };
            let mut encoder = gpu.device.create_command_encoder(&Default::default());
            let dest = (target.color_views().0, mappa::gpu::COLOR_FORMAT, 1);
            pass.record(&gpu, &mut encoder, &source_view, dest, &mapping);
            gpu.queue.submit([encoder.finish()]);
            let image = target.read(&gpu).expect("read back");
            let mut worst = 0i32;
            for (i, texel) in texels.iter().enumerate() {
                let expected = mapping
                    .map(*texel)
                    .to_array()
                    .map(|c| (mappa::assets::linear_to_srgb(c) * 255.0).round() as i32);
                let got = image.get_pixel(i as u32 % w, i as u32 / w).0;
                for k in 0..3 {
                    worst = worst.max((expected[k] - i32::from(got[k])).abs());
                }
            }
            eprintln!("{mapper:?} at {exposure} EV: worst {worst} steps");
            assert!(worst <= 1, "{mapper:?} at {exposure} EV: {worst} steps");
        }
    }
    gpu.check_validation().expect("no wgpu validation errors");
}

/// An HDR sky whose sun is 12× white, looked at: under `none` its glow clips to one flat
/// white disc; each tone mapper keeps a gradient there (far fewer clipped pixels).
#[test]
fn a_tone_mapper_keeps_the_detail_that_clipping_loses() {
    let sky = |tonemap: &str| {
        format!(
            "[scene]\ntonemap = \"{tonemap}\"\n\
             [environment]\nsource = {{ kind = \"sky\", size = 128, clouds = 0.0, \
             sun_direction = [0.0, 0.3, -1.0], sun_color = [12.0, 11.0, 9.0] }}\n\
             [camera]\nposition = [0.0, 0.0, 0.0]\ntarget = [0.0, 0.3, -1.0]\nfov_y = 60\n"
        )
    };
    let clipped = |tonemap: &str| {
        let image = render(scene_from_toml(&sky(tonemap)), 0.0, 96, 96, false);
        image
            .pixels()
            .filter(|p| p.0[..3].iter().all(|&c| c >= 254))
            .count()
    };
    let none = clipped("none");
    assert!(
        none > 200,
        "the sun's glow should clip under none: {none} pixels"
    );
    for mapper in ["aces", "khronos-neutral", "agx"] {
        let mapped = clipped(mapper);
        eprintln!("clipped pixels: none {none}, {mapper} {mapped}");
        assert!(
            mapped * 4 < none,
            "{mapper}: {mapped} clipped against {none}"
        );
    }
}

/// Exposure 0 and `none` draw straight into the sRGB target; the same scene through the
/// HDR frame at an exposure of 2^-20 stops (the identity in every float) is the same
/// image within the half floats' rounding (one 8-bit step). Single-sampled: under MSAA
/// the half-float frame resolves its samples in linear light, which an sRGB target's
/// resolve need not do, so edges may differ.
#[test]
fn the_hdr_path_at_identity_is_the_direct_image() {
    let direct = mappa::scenes::load_builtin("basics").expect("basics scene");
    assert!(direct.tone_mapping.is_identity());
    let mut hdr = direct.clone();
    hdr.tone_mapping.exposure = 2f32.powi(-20);
    assert!(!hdr.tone_mapping.is_identity());
    let (a, b) = (
        render(direct, 0.0, 160, 120, false),
        render(hdr, 0.0, 160, 120, false),
    );
    let (mut worst, mut total) = (0i32, 0i64);
    for (p, q) in a.pixels().zip(b.pixels()) {
        for k in 0..3 {
            let d = (i32::from(p.0[k]) - i32::from(q.0[k])).abs();
            worst = worst.max(d);
            total += i64::from(d);
        }
    }
    let mean = total as f64 / f64::from(160 * 120 * 3);
    eprintln!("HDR path at identity: worst {worst} steps, mean {mean:.4}");
    assert!(worst <= 1 && mean < 0.2, "worst {worst}, mean {mean}");
}

/// The pixel at the centre of each of the `pbr` scene's spheres (the ray through it meets
/// the sphere where n·v = 1), with the sphere's (metallic, roughness).
fn pbr_sphere_centres(data: &SceneData, (w, h): (u32, u32)) -> Vec<((u32, u32), f32, f32)> {
    let view_proj = data.camera.projection_matrix(w as f32 / h as f32) * data.camera.view();
    data.objects
        .iter()
        .map(|o| {
            let ndc = view_proj.project_point3(o.position);
            let x = ((ndc.x * 0.5 + 0.5) * w as f32) as u32;
            let y = ((0.5 - ndc.y * 0.5) * h as f32) as u32;
            let mr = data.materials[o.material]
                .metallic_roughness
                .expect("pbr spheres have factors");
            ((x, y), mr.metallic, mr.roughness)
        })
        .collect()
}

/// The physically based debug views: roughness and metallic show each sphere's factors;
/// the split-sum table view shows the table at n·v = 1; and the diffuse and specular
/// views add up to the scene shaded without its lights (the light around alone).
#[test]
fn the_pbr_debug_views_show_the_factors_and_split_the_light_around() {
    use mappa::render::DebugView;
    use mappa::techniques::pbr::split_sum::{TABLE_SAMPLES, split_sum};
    let size = (200, 200);
    let data = mappa::scenes::load_builtin("pbr").expect("pbr scene");
    let centres = pbr_sphere_centres(&data, size);
    assert_eq!(centres.len(), 25);
    let view = |debug| common::render_view(data.clone(), debug, 0.0, size.0, size.1);
    let (roughness, metallic, table) = (
        view(DebugView::Roughness),
        view(DebugView::Metallic),
        view(DebugView::BrdfTable),
    );
    let srgb = |v: f32| (mappa::assets::linear_to_srgb(v) * 255.0).round() as i32;
    for &((x, y), m, r) in &centres {
        let (rp, mp) = (roughness.get_pixel(x, y).0, metallic.get_pixel(x, y).0);
        assert!(
            (i32::from(rp[0]) - srgb(r)).abs() <= 1,
            "roughness {r} shows {rp:?}"
        );
        assert!(
            (i32::from(mp[1]) - srgb(m)).abs() <= 1,
            "metallic {m} shows {mp:?}"
        );
        let (a, b) = split_sum(1.0, r, TABLE_SAMPLES);
        let tp = table.get_pixel(x, y).0;
        let (ga, gb) = (lin(tp[0]), lin(tp[1]));
        assert!(
            (ga - a).abs() < 0.02 && (gb - b).abs() < 0.02,
            "roughness {r}: table shows ({ga}, {gb}), the integral is ({a}, {b})"
        );
    }
    // The light around alone: no lights, no tone mapping.
    let mut around = data.clone();
    around.lights.clear();
    around.light_shadows.clear();
    around.tone_mapping = Default::default();
    let shaded = common::render_view(around, DebugView::None, 0.0, size.0, size.1);
    let (diffuse, specular) = (
        view(DebugView::DiffuseLight),
        view(DebugView::SpecularLight),
    );
    let mut worst = 0.0f32;
    for &((x, y), _, _) in &centres {
        for (dx, dy) in [(0, 0), (-3, 0), (3, 0), (0, -3), (0, 3)] {
            let (px, py) = ((x as i32 + dx) as u32, (y as i32 + dy) as u32);
            let (d, s, c) = (
                diffuse.get_pixel(px, py).0,
                specular.get_pixel(px, py).0,
                shaded.get_pixel(px, py).0,
            );
            for k in 0..3 {
                let sum = (lin(d[k]) + lin(s[k])).min(1.0);
                worst = worst.max((sum - lin(c[k])).abs());
            }
        }
    }
    eprintln!("diffuse + specular light against the lights-off image: worst {worst:.4}");
    assert!(worst < 0.01, "worst {worst}");
}

/// `[environment] intensity` scales the light around physically based surfaces, both its
/// diffuse and its specular part, and nothing else (the skybox keeps its value).
#[test]
fn the_environments_intensity_scales_its_light_and_not_the_sky() {
    use mappa::render::DebugView;
    let size = (160, 160);
    let full = mappa::scenes::load_builtin("pbr").expect("pbr scene");
    let mut half = full.clone();
    half.environment.as_mut().expect("a sky").intensity = 0.5;
    let centres = pbr_sphere_centres(&full, size);
    let mut worst = 0.0f32;
    for debug in [DebugView::DiffuseLight, DebugView::SpecularLight] {
        let a = common::render_view(full.clone(), debug, 0.0, size.0, size.1);
        let b = common::render_view(half.clone(), debug, 0.0, size.0, size.1);
        for &((x, y), _, _) in &centres {
            let (p, q) = (a.get_pixel(x, y).0, b.get_pixel(x, y).0);
            for k in 0..3 {
                if lin(p[k]) < 1.0 {
                    worst = worst.max((lin(p[k]) * 0.5 - lin(q[k])).abs());
                }
            }
        }
        // The sky in the corner is the same.
        assert_eq!(
            a.get_pixel(2, 2),
            b.get_pixel(2, 2),
            "{debug:?}: the skybox changed"
        );
    }
    eprintln!("intensity 0.5 against half the light: worst {worst:.4}");
    assert!(worst < 0.006, "worst {worst}");
}

/// A physically based object carrying a probe is lit by it: when its faces are drawn, the
/// probe's cube is prefiltered per roughness like the scene's environment, and each level
/// holds the CPU lobe integral of the faces just drawn; when a neighbour moves and the
/// faces are drawn again, the levels follow (a rough ball reflects it, blurred).
#[test]
fn a_probe_lights_its_physically_based_object_prefiltered_each_refresh() {
    use mappa::techniques::environment::{CubeFace, CubeImage};
    use mappa::techniques::pbr::prefilter::{self, PrefilterReference};
    let toml = r#"
        [camera]
        position = [0.0, 1.8, 6.0]
        target = [0.0, 1.0, 0.0]
        [environment]
        source = { kind = "sky", size = 64, clouds = 0.0 }
        [[lights]]
        kind = "directional"
        direction = [-0.4, -0.6, -0.7]
        [textures.floor]
        procedural = { kind = "checker", size = 64, cells = 8 }
        [materials.floor]
        texture = "floor"
        uv_scale = [3.0, 3.0]
        [materials.gold]
        shading = "pbr"
        base_color = [1.0, 0.8, 0.4, 1.0]
        metallic = 1.0
        roughness = 0.45
        environment = "cube"
        [materials.red]
        base_color = [0.9, 0.1, 0.1, 1.0]
        [[objects]]
        mesh = { kind = "plane", size = [14.0, 14.0] }
        material = "floor"
        [[objects]]
        mesh = { kind = "sphere", radius = 1.0 }
        material = "gold"
        position = [0.0, 1.0, 0.0]
        probe = { refresh = "every_frame", size = 64 }
        [[objects]]
        mesh = { kind = "cube", size = 1.2 }
        material = "red"
        position = [2.2, 0.8, 0.0]
        orbit = 45
    "#;
    let gpu = gpu();
    let mut renderer = mappa::render::Renderer::new(&gpu).expect("renderer");
    let mut scene = renderer.prepare(scene_from_toml(toml)).expect("prepare");
    let mut levels_at = |t: f32| {
        renderer
            .render_image(&mut scene, t, 96, 72, false)
            .expect("render");
        let faces = CubeFace::ALL.map(|f| {
            let img = scene
                .capture_part::<mappa::techniques::dynamic_cube::capture::Probes>()
                .and_then(|p| p.probe(1))
                .expect("the probe")
                .read_face(&gpu, f)
                .expect("probe face");
            Image::from_rgba8(img.width(), img.height(), img.into_raw(), ColorSpace::Srgb)
        });
        let cube = CubeImage::from_faces(faces).expect("probe cube");
        let light = scene
            .capture_part::<mappa::techniques::dynamic_cube::capture::Probes>()
            .and_then(|p| p.probe(1))
            .and_then(|p| p.light())
            .expect("the gold ball is lit by its probe");
        let levels: Vec<_> = (0..prefilter::LEVELS)
            .map(|k| light.read_back(&gpu, k).expect("read back"))
            .collect();
        (cube, levels, light.side())
    };
    let (cube, levels, side) = levels_at(0.0);
    gpu.check_validation().expect("no validation error");
    assert_eq!(side, 64);
    let reference = PrefilterReference::new(&cube, 32);
    for level in 1..prefilter::LEVELS {
        let rho = prefilter::level_roughness(level);
        let level_side = prefilter::level_side(side, level);
        let (worst, mean, _) = level_against(&levels[level as usize], level_side, |d| {
            reference.convolved(d, rho)
        });
        eprintln!("probe level {level} (ρ {rho}): worst {worst:.4}, mean {mean:.4}");
        assert!(
            worst < 0.04 && mean < 0.015,
            "level {level}: worst {worst}, mean {mean}"
        );
    }
    // Two seconds later the cube has gone a quarter turn round: the faces were drawn again
    // and so was every level.
    let (_, later, _) = levels_at(2.0);
    let moved = levels[2]
        .iter()
        .flatten()
        .zip(later[2].iter().flatten())
        .map(|(a, b)| (*a - *b).abs().max_element())
        .fold(0.0f32, f32::max);
    eprintln!("level 2 after the cube moved: largest change {moved:.3}");
    assert!(
        moved > 0.05,
        "the prefiltered probe did not follow: {moved}"
    );
}
