//! Environment mapping and skybox on the GPU, held against the CPU formulas (techniques.md §2, §3).

mod common;

use common::{lin, render};
use glam::{Vec2, Vec3};
use mappa::assets::{ColorSpace, Image, Mesh};
use mappa::gpu::{RgbaImage, SamplerOptions};
use mappa::math::{Camera, Projection, pixel_ray, ray_sphere};
use mappa::scene::{EnvMapping, EnvironmentData, MaterialData, SceneData, TextureData};
use mappa::techniques::environment::{
    CubeImage, cube_face_uv, matcap_uv, reflect_view, sphere_map_uv_lecture,
};

const W: u32 = 128;
const H: u32 = 128;

fn camera(position: Vec3, look: Vec3) -> Camera {
    Camera {
        position,
        target: position + look,
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 90.0 },
        near: 0.1,
        far: 100.0,
    }
}

fn sky_scene(cam: Camera) -> SceneData {
    let mut data = SceneData::empty("sky");
    data.camera = cam;
    data.environment = Some(EnvironmentData {
        cube: CubeImage::debug(64),
        skybox: true,
        lighting: true,
        intensity: 1.0,
    });
    data
}

fn rgb_linear(img: &RgbaImage, x: u32, y: u32) -> Vec3 {
    let p = img.get_pixel(x, y);
    Vec3::new(lin(p[0]), lin(p[1]), lin(p[2]))
}

/// The debug cube's colour along `d` by the Vulkan table: (u, v, face id).
fn debug_expected(d: Vec3) -> Option<Vec3> {
    let (face, uv) = cube_face_uv(d);
    let inner = uv.cmpgt(Vec2::splat(0.03)).all() && uv.cmplt(Vec2::splat(0.97)).all();
    inner.then(|| {
        Vec3::new(
            uv.x,
            uv.y,
            mappa::techniques::environment::debug_face_blue(face),
        )
    })
}

#[test]
fn translating_the_camera_leaves_every_sky_pixel_unchanged() {
    // Exactly representable offsets, so both cameras have bit-identical orientations.
    let look = Vec3::new(0.25, 0.125, -1.0);
    let a = render(sky_scene(camera(Vec3::ZERO, look)), 0.0, W, H, false);
    let b = render(
        sky_scene(camera(Vec3::new(25.0, -7.0, 13.0), look)),
        0.0,
        W,
        H,
        false,
    );
    let differing = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    assert_eq!(
        differing, 0,
        "{differing} sky pixels changed with the translation"
    );
}

#[test]
fn sky_pixels_follow_cube_face_uv_for_any_rotation() {
    for look in [
        Vec3::NEG_Z,
        Vec3::new(1.0, 0.7, 0.3),
        Vec3::new(-0.4, -0.9, 0.2),
    ] {
        let cam = camera(Vec3::new(1.0, 2.0, 3.0), look);
        let img = render(sky_scene(cam), 0.0, W, H, false);
        let (mut checked, mut worst) = (0, 0.0f32);
        for y in (0..H).step_by(3) {
            for x in (0..W).step_by(3) {
                let (_, d) = pixel_ray(&cam, x as f32, y as f32, W, H);
                let Some(expected) = debug_expected(d) else {
                    continue;
                };
                worst = worst.max((rgb_linear(&img, x, y) - expected).abs().max_element());
                checked += 1;
            }
        }
        assert!(checked > 1000, "{checked}");
        assert!(worst < 0.025, "look {look}: worst error {worst}");
    }
}

#[test]
fn scene_geometry_is_never_hidden_by_the_sky() {
    let cam = camera(Vec3::ZERO, Vec3::NEG_Z);
    let mut data = sky_scene(cam);
    let red = MaterialData {
        name: "red".into(),
        base_color: glam::Vec4::new(1.0, 0.0, 0.0, 1.0),
        unlit: true,
        ..MaterialData::default()
    };
    // Far beyond the unit sky cube, yet in front of the sky.
    data.push_object("far cube", Mesh::cube(20.0), red).position = Vec3::new(0.0, 0.0, -60.0);
    let img = render(data, 0.0, W, H, false);
    let c = img.get_pixel(W / 2, H / 2);
    assert_eq!([c[0], c[1], c[2]], [255, 0, 0]);
    // And the sky is there around it.
    assert_ne!(img.get_pixel(2, 2), img.get_pixel(W / 2, H / 2));
}

/// A unit sphere at the origin seen from +Z, reflecting with `mapping`; `env_image` is the
/// 2D image for sphere/matcap mapping.
fn mirror_ball(mapping: EnvMapping, env_image: Option<Image>) -> (SceneData, Camera) {
    let cam = Camera {
        position: Vec3::new(0.0, 0.0, 3.5),
        target: Vec3::ZERO,
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 40.0 },
        near: 0.1,
        far: 20.0,
    };
    let mut data = sky_scene(cam);
    data.environment.as_mut().unwrap().skybox = false;
    let env_image = env_image.map(|image| {
        data.textures.push(TextureData {
            name: "env".into(),
            image,
            sampler: SamplerOptions {
                wrap: mappa::gpu::TextureWrap::Clamp,
                ..SamplerOptions::default()
            },
        });
        data.textures.len() - 1
    });
    let chrome = MaterialData {
        name: "chrome".into(),
        environment: mapping,
        reflectivity: 1.0,
        env_image,
        ..MaterialData::default()
    };
    data.push_object("ball", Mesh::uv_sphere(1.0, 192, 96), chrome);
    (data, cam)
}

/// Compares every sphere pixel with `expected(r_world)`; returns (mean, 95th percentile).
fn compare_ball(
    img: &RgbaImage,
    cam: &Camera,
    expected: impl Fn(Vec3) -> Option<Vec3>,
) -> (f32, f32) {
    let mut errors = Vec::new();
    for y in 0..H {
        for x in 0..W {
            let (o, d) = pixel_ray(cam, x as f32, y as f32, W, H);
            let Some(t) = ray_sphere(o, d, Vec3::ZERO, 1.0) else {
                continue;
            };
            let n = (o + d * t).normalize();
            if n.dot(-d) < 0.35 {
                continue;
            }
            let r = reflect_view(-d, n);
            let Some(e) = expected(r) else { continue };
            errors.push((rgb_linear(img, x, y) - e).abs().max_element());
        }
    }
    assert!(errors.len() > 2000, "only {} pixels compared", errors.len());
    errors.sort_by(f32::total_cmp);
    let mean = errors.iter().sum::<f32>() / errors.len() as f32;
    (mean, errors[errors.len() * 95 / 100])
}

#[test]
fn reflective_sphere_samples_the_cube_along_the_reflected_ray() {
    let (data, cam) = mirror_ball(EnvMapping::Cube, None);
    let img = render(data, 0.0, W, H, false);
    let (mean, p95) = compare_ball(&img, &cam, debug_expected);
    assert!(mean < 0.01 && p95 < 0.03, "mean {mean}, p95 {p95}");
}

/// A linear image whose texel (x, y) holds (u, v) of its centre in red and green.
fn uv_image(size: u32) -> Image {
    Image::from_fn(size, size, ColorSpace::Linear, |x, y| {
        [
            (x as f32 + 0.5) / size as f32,
            (y as f32 + 0.5) / size as f32,
            0.5,
            1.0,
        ]
    })
}

fn uv_expected(uv: Vec2) -> Option<Vec3> {
    let inner = uv.cmpgt(Vec2::splat(0.06)).all() && uv.cmplt(Vec2::splat(0.94)).all();
    inner.then(|| Vec3::new(uv.x, uv.y, 0.5))
}

#[test]
fn sphere_map_lookup_matches_the_slide_formula() {
    let (data, cam) = mirror_ball(EnvMapping::Sphere, Some(uv_image(256)));
    let img = render(data, 0.0, W, H, false);
    let (mean, p95) = compare_ball(&img, &cam, |r| uv_expected(sphere_map_uv_lecture(r)));
    assert!(mean < 0.01 && p95 < 0.03, "mean {mean}, p95 {p95}");
}

#[test]
fn matcap_lookup_matches_the_view_space_formula() {
    let (data, cam) = mirror_ball(EnvMapping::Matcap, Some(uv_image(256)));
    let view = cam.view();
    let img = render(data, 0.0, W, H, false);
    let (mean, p95) = compare_ball(&img, &cam, |r| {
        uv_expected(matcap_uv(view.transform_vector3(r)))
    });
    assert!(mean < 0.01 && p95 < 0.03, "mean {mean}, p95 {p95}");
}
