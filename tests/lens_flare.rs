//! Lens flares on the GPU (techniques.md §9): element positions, depth-tested visibility, no flare
//! for a light behind the camera.

mod common;

use common::gpu;
use glam::{Vec2, Vec3, Vec4};
use mappa::assets::Mesh;
use mappa::gpu::RgbaImage;
use mappa::math::{Camera, Light, Projection, pixel_ray};
use mappa::render::Renderer;
use mappa::scene::{MaterialData, SceneData};
use mappa::techniques::lens_flare::{
    FlareElement, FlareShape, LensFlare, VISIBILITY_READING, flare_centre,
};

const W: u32 = 128;
const H: u32 = 128;
const SUN_PIXEL: (f32, f32) = (96.0, 40.0);

fn camera() -> Camera {
    Camera {
        position: Vec3::new(0.0, 0.0, 5.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 50.0 },
        near: 0.1,
        far: 50.0,
    }
}

fn ndc_of(px: (f32, f32)) -> Vec2 {
    Vec2::new(
        (px.0 + 0.5) / W as f32 * 2.0 - 1.0,
        1.0 - (px.1 + 0.5) / H as f32 * 2.0,
    )
}

fn pixel_of(ndc: Vec2) -> (u32, u32) {
    (
        ((ndc.x + 1.0) * 0.5 * W as f32) as u32,
        ((1.0 - ndc.y) * 0.5 * H as f32) as u32,
    )
}

const TS: [f32; 4] = [0.0, 0.5, 1.0, 1.6];

/// A sun seen at `SUN_PIXEL` (or behind the camera), with four small disc elements.
fn flare_scene(sun_behind: bool) -> SceneData {
    let cam = camera();
    let (_, d) = pixel_ray(&cam, SUN_PIXEL.0, SUN_PIXEL.1, W, H);
    let mut data = SceneData::empty("flare");
    data.camera = cam;
    data.lights = vec![Light::Directional {
        // The light travels from the sun towards the viewer.
        direction: if sun_behind { d } else { -d },
        color: Vec3::ONE,
        intensity: 1.0,
    }];
    data.lens_flare = Some(LensFlare {
        light: 0,
        intensity: 1.0,
        elements: TS
            .iter()
            .map(|&t| FlareElement {
                t,
                size: 0.03,
                shape: FlareShape::Disc,
                color: Vec3::ONE,
            })
            .collect(),
    });
    data
}

/// An unlit square of side `side` in front of the sun, centred `shift` pixels to the right.
fn add_occluder(data: &mut SceneData, side: f32, shift: f32) {
    let cam = data.camera;
    let (o, d) = pixel_ray(&cam, SUN_PIXEL.0 + shift, SUN_PIXEL.1, W, H);
    let centre = o + d * ((2.0 - o.z) / d.z); // on the plane z = 2
    let grey = MaterialData {
        name: "occluder".into(),
        base_color: Vec4::new(0.2, 0.2, 0.2, 1.0),
        unlit: true,
        ..MaterialData::default()
    };
    let plane = data.push_object("occluder", Mesh::plane(side, side, 1), grey);
    plane.position = centre;
    plane.rotation = glam::Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
}

fn run(data: SceneData) -> (RgbaImage, f32) {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut scene = renderer.prepare(data).unwrap();
    let img = renderer.render_image(&mut scene, 0.0, W, H, false).unwrap();
    gpu.check_validation().expect("no validation errors");
    let vis = renderer
        .read_stage_reading(&scene, VISIBILITY_READING)
        .expect("the scene has a flare")
        .unwrap();
    (img, vis)
}

fn brightness(img: &RgbaImage, p: (u32, u32)) -> u8 {
    img.get_pixel(p.0, p.1)[0]
}

#[test]
fn elements_sit_on_the_line_from_the_light_through_the_centre() {
    let (img, vis) = run(flare_scene(false));
    assert_eq!(vis, 1.0, "an unoccluded sun is fully visible");
    let l = ndc_of(SUN_PIXEL);
    for t in TS {
        let c = flare_centre(l, t);
        let on = brightness(&img, pixel_of(c));
        // The same distance off the line, perpendicular to it.
        let off = c + l.perp().normalize() * 0.2;
        assert!(on > 100, "element t = {t} missing at {c}: {on}");
        assert_eq!(
            brightness(&img, pixel_of(off)),
            0,
            "light off the line at {off}"
        );
    }
}

#[test]
fn an_occluder_over_the_light_removes_the_flare() {
    let mut data = flare_scene(false);
    add_occluder(&mut data, 1.0, 0.0);
    let (img, vis) = run(data);
    assert_eq!(vis, 0.0);
    // Elements away from the occluder are gone.
    let l = ndc_of(SUN_PIXEL);
    for t in [1.0, 1.6] {
        assert_eq!(brightness(&img, pixel_of(flare_centre(l, t))), 0, "t = {t}");
    }
}

#[test]
fn a_partial_occluder_dims_the_flare() {
    let (full, _) = run(flare_scene(false));
    let mut data = flare_scene(false);
    // The square's left edge passes through the sun: about half the samples are covered.
    add_occluder(&mut data, 0.6, 12.0);
    let (img, vis) = run(data);
    assert!(vis > 0.2 && vis < 0.8, "visibility {vis}");
    let c = pixel_of(flare_centre(ndc_of(SUN_PIXEL), 1.6));
    let (a, b) = (brightness(&img, c), brightness(&full, c));
    assert!(a > 10 && a < b, "dimmed element {a}, full {b}");
}

#[test]
fn a_light_behind_the_camera_gives_no_flare() {
    let (img, _) = run(flare_scene(true));
    assert!(
        img.pixels().all(|p| p.0 == [0, 0, 0, 255]),
        "something was drawn"
    );
}
