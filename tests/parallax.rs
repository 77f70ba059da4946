//! Parallax occlusion mapping (techniques.md §11) on the GPU: against real geometry (a
//! flat field carved `d` deep must look exactly like the plane moved `d` down, seen from
//! the same camera), and against its CPU twin `parallax_occlusion_uv` on a field of steps.

mod common;

use common::{lin, render};
use glam::{Vec2, Vec3, Vec4};
use mappa::assets::{ColorSpace, Image, Mesh, Pixels};
use mappa::gpu::{RgbaImage, SamplerOptions, TextureFilter, TextureWrap};
use mappa::math::{Camera, Projection};
use mappa::scene::{MaterialData, SceneData, SurfaceDetail, TextureData};
use mappa::techniques::parallax::{ParallaxSettings, parallax_occlusion_uv};

const W: u32 = 128;
const H: u32 = 128;
/// Texels of the base texture per side: texel (i, j) has colour (i/15, j/15, 0.5).
const TEXELS: u32 = 16;

fn camera() -> Camera {
    Camera {
        position: Vec3::new(0.6, 1.1, 1.9),
        target: Vec3::new(0.0, -0.1, 0.0),
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 45.0 },
        near: 0.1,
        far: 20.0,
    }
}

fn nearest(name: &str, image: Image) -> TextureData {
    TextureData {
        name: name.into(),
        image,
        sampler: SamplerOptions {
            filter: TextureFilter::Nearest,
            wrap: TextureWrap::Repeat,
            wrap_v: None,
            minify: None,
            mipmaps: false,
            anisotropy: 1,
        },
    }
}

fn float_image(side: u32, f: impl Fn(u32, u32) -> f32) -> Image {
    let mut px = Vec::new();
    for y in 0..side {
        for x in 0..side {
            let v = f(x, y);
            px.extend([v, v, v, 1.0]);
        }
    }
    Image {
        width: side,
        height: side,
        pixels: Pixels::RgbaF32(px),
        color_space: ColorSpace::Linear,
    }
}

fn index_texture() -> Image {
    let mut px = Vec::new();
    for y in 0..TEXELS {
        for x in 0..TEXELS {
            let s = (TEXELS - 1) as f32;
            px.extend([x as f32 / s, y as f32 / s, 0.5, 1.0]);
        }
    }
    Image {
        width: TEXELS,
        height: TEXELS,
        pixels: Pixels::RgbaF32(px),
        color_space: ColorSpace::Linear,
    }
}

/// A 2×2 plane (UV 0..1 over x, z ∈ −1..1: two world units per UV unit) at height `y`,
/// unlit with the index texture, with `parallax` over `height` when given.
fn scene(y: f32, parallax: Option<(Image, ParallaxSettings)>) -> SceneData {
    let mut data = SceneData::empty("parallax");
    data.camera = camera();
    data.background = Vec3::new(1.0, 0.0, 1.0);
    data.ambient = Vec3::ZERO;
    data.textures = vec![nearest("index", index_texture())];
    let mut detail = SurfaceDetail::default();
    if let Some((h, p)) = parallax {
        data.textures.push(nearest("height", h));
        detail.height_map = Some(1);
        detail.parallax = Some(p);
    }
    let material = MaterialData {
        name: "index".into(),
        base_color: Vec4::ONE,
        texture: Some(0),
        unlit: true,
        detail,
        ..MaterialData::default()
    };
    data.push_object("plane", Mesh::plane(2.0, 2.0, 1), material)
        .position = Vec3::new(0.0, y, 0.0);
    data
}

/// The index texel a pixel shows, or `None` for the background.
fn texel_of(img: &RgbaImage, x: u32, y: u32) -> Option<(u32, u32)> {
    let p = img.get_pixel(x, y);
    if p[0] == 255 && p[1] == 0 && p[2] == 255 {
        return None;
    }
    let s = (TEXELS - 1) as f32;
    Some((
        (lin(p[0]) * s).round() as u32,
        (lin(p[1]) * s).round() as u32,
    ))
}

#[test]
fn a_flat_field_carved_d_deep_looks_like_the_plane_moved_d_down() {
    // h = 0.25 everywhere: the field lies (1 − 0.25)·depth UV units below the polygon,
    // i.e. 2·0.75·depth world units. The real plane there, seen by the same camera, must
    // show the same texel at every pixel where both are visible.
    let settings = ParallaxSettings {
        depth: 0.1,
        steps: 64,
        refine: 8,
    };
    let carved = render(
        scene(0.0, Some((float_image(4, |_, _| 0.25), settings))),
        0.0,
        W,
        H,
        false,
    );
    let real = render(scene(-2.0 * 0.75 * 0.1, None), 0.0, W, H, false);
    let (mut both, mut same) = (0, 0);
    for y in 0..H {
        for x in 0..W {
            if let (Some(a), Some(b)) = (texel_of(&carved, x, y), texel_of(&real, x, y)) {
                both += 1;
                same += usize::from(a == b);
            }
        }
    }
    // Without parallax the top plane shows other texels at most of these pixels.
    let flat = render(scene(0.0, None), 0.0, W, H, false);
    let flat_same = (0..H)
        .flat_map(|y| (0..W).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            matches!((texel_of(&flat, x, y), texel_of(&real, x, y)), (Some(a), Some(b)) if a == b)
        })
        .count();
    assert!(both > 4000, "only {both} pixels show both planes");
    let agree = same as f64 / both as f64;
    let flat_agree = flat_same as f64 / both as f64;
    eprintln!("carved vs real: {same} of {both} agree; unshifted {flat_agree}");
    assert!(
        agree > 0.98,
        "carved vs real: {same} of {both} pixels agree"
    );
    assert!(
        flat_agree < 0.5,
        "the test must see the shift: unshifted agrees at {flat_agree}"
    );
}

/// The eye ray through the centre of pixel (x, y) meets the plane y = 0 at this point.
fn plane_hit(x: u32, y: u32) -> Option<Vec3> {
    let cam = camera();
    let inverse = (cam.projection_matrix(W as f32 / H as f32) * cam.view()).inverse();
    let ndc = Vec2::new(
        (x as f32 + 0.5) / W as f32 * 2.0 - 1.0,
        1.0 - (y as f32 + 0.5) / H as f32 * 2.0,
    );
    let far = inverse.project_point3(ndc.extend(1.0));
    let dir = (far - cam.position).normalize();
    let t = -cam.position.y / dir.y;
    let p = cam.position + dir * t;
    (t > 0.0 && p.x.abs() < 1.0 && p.z.abs() < 1.0).then_some(p)
}

#[test]
fn the_gpu_march_finds_the_texel_its_cpu_twin_finds_on_a_field_of_steps() {
    // Heights of 1, 0.6 and 0.1 on an 8×8 grid: occlusion edges everywhere.
    let heights = |x: u32, y: u32| [1.0, 0.6, 0.1][((x * 7 + y * 3) % 5 % 3) as usize];
    let field = float_image(8, heights);
    let settings = ParallaxSettings {
        depth: 0.08,
        steps: 16,
        refine: 4,
    };
    let img = render(
        scene(0.0, Some((field.clone(), settings))),
        0.0,
        W,
        H,
        false,
    );
    let sample = |uv: Vec2| {
        let (i, j) = (
            (uv.x * 8.0).floor().rem_euclid(8.0) as u32,
            (uv.y * 8.0).floor().rem_euclid(8.0) as u32,
        );
        heights(i, j)
    };
    let (mut checked, mut same, mut moved) = (0, 0, 0);
    for y in 0..H {
        for x in 0..W {
            let Some(p) = plane_hit(x, y) else { continue };
            let Some(gpu) = texel_of(&img, x, y) else {
                continue;
            };
            let uv0 = Vec2::new((p.x + 1.0) / 2.0, (p.z + 1.0) / 2.0);
            // The plane's tangent frame: t = +x (u), b = +z (v), n = +y.
            let v = (camera().position - p).normalize();
            let uv = parallax_occlusion_uv(sample, uv0, Vec3::new(v.x, v.z, v.y), &settings);
            let texel = |uv: Vec2| {
                let f = |c: f32| ((c * TEXELS as f32).floor() as i64).rem_euclid(TEXELS as i64);
                (f(uv.x) as u32, f(uv.y) as u32)
            };
            checked += 1;
            same += usize::from(texel(uv) == gpu);
            moved += usize::from(texel(uv) != texel(uv0));
        }
    }
    assert!(checked > 4000, "{checked}");
    assert!(
        moved > checked / 3,
        "the march must move lookups: {moved} of {checked}"
    );
    let agree = same as f64 / checked as f64;
    eprintln!("GPU vs CPU: {same} of {checked} agree, {moved} moved");
    assert!(agree > 0.97, "GPU vs CPU: {same} of {checked} pixels agree");
}
