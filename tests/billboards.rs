//! Billboards and sprites on the GPU against the CPU basis (techniques.md §7).

mod common;

use common::render;
use glam::{Vec2, Vec3, Vec4};
use mappa::assets::{ColorSpace, Image};
use mappa::gpu::{RgbaImage, SamplerOptions};
use mappa::math::{Camera, Projection};
use mappa::scene::{SceneData, TextureData};
use mappa::techniques::billboard::{
    BillboardGroup, BillboardMode, BillboardView, Sprite, billboard_basis,
};

const W: u32 = 128;
const H: u32 = 128;

fn white_texture() -> TextureData {
    TextureData {
        name: "white".into(),
        image: Image::from_rgba8(4, 4, vec![255; 64], ColorSpace::Srgb),
        sampler: SamplerOptions::nearest_exact(),
    }
}

fn camera(position: Vec3, target: Vec3, up: Vec3) -> Camera {
    Camera {
        position,
        target,
        up,
        projection: Projection::Perspective { fov_y_deg: 50.0 },
        near: 0.1,
        far: 50.0,
    }
}

fn group(mode: BillboardMode, centre: Vec3, size: Vec2) -> BillboardGroup {
    BillboardGroup {
        texture: 0,
        mode,
        axis: Vec3::Y,
        size,
        anchor: Vec2::ZERO,
        cutoff: 0.5,
        blend: false,
        quads: if mode == BillboardMode::CrossedAxial {
            3
        } else {
            1
        },
        tint: Vec4::ONE,
        centres: vec![centre],
        cast_shadows: true,
    }
}

fn scene(cam: Camera, groups: Vec<BillboardGroup>) -> SceneData {
    let mut data = SceneData::empty("billboards");
    data.camera = cam;
    data.textures = vec![white_texture()];
    data.billboards = groups;
    data
}

fn mask(img: &RgbaImage) -> Vec<bool> {
    img.pixels().map(|p| p[0] > 128).collect()
}

/// The camera's basis as the shader reads it from the view matrix.
fn view_of(cam: &Camera) -> BillboardView {
    let v = cam.view();
    let row = |r: usize| Vec3::new(v.col(0)[r], v.col(1)[r], v.col(2)[r]);
    BillboardView {
        eye: cam.position,
        forward: -row(2),
        up: row(1),
    }
}

/// Pixels whose centres fall inside the CPU-predicted quad.
fn cpu_mask(cam: &Camera, g: &BillboardGroup) -> Vec<bool> {
    let centre = g.centres[0];
    let b = billboard_basis(g.mode, centre, &view_of(cam), g.axis);
    let vp = cam.view_projection(W as f32 / H as f32);
    let corners: Vec<Vec2> = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]
        .iter()
        .map(|&(x, y)| {
            let p = centre + b.right * (x * g.size.x) + b.up * (y * g.size.y);
            let ndc = vp.project_point3(p);
            Vec2::new(
                (ndc.x + 1.0) * 0.5 * W as f32,
                (1.0 - ndc.y) * 0.5 * H as f32,
            )
        })
        .collect();
    let inside = |p: Vec2| {
        let mut sign = 0.0f32;
        for k in 0..4 {
            let (a, c) = (corners[k], corners[(k + 1) % 4]);
            let cross = (c - a).perp_dot(p - a);
            if cross.abs() < 1e-6 {
                continue;
            }
            if sign == 0.0 {
                sign = cross.signum();
            } else if cross.signum() != sign {
                return false;
            }
        }
        true
    };
    (0..H)
        .flat_map(|y| (0..W).map(move |x| Vec2::new(x as f32 + 0.5, y as f32 + 0.5)))
        .map(inside)
        .collect()
}

#[test]
fn every_mode_covers_the_quad_its_cpu_basis_predicts() {
    let cams = [
        camera(Vec3::new(0.0, 1.0, 6.0), Vec3::ZERO, Vec3::Y),
        camera(Vec3::new(4.0, 3.0, 3.0), Vec3::new(0.5, 0.0, 0.0), Vec3::Y),
        camera(
            Vec3::new(-3.0, 5.0, 2.0),
            Vec3::ZERO,
            Vec3::new(0.3, 1.0, 0.0),
        ),
    ];
    for cam in cams {
        for mode in [
            BillboardMode::ScreenAligned,
            BillboardMode::ViewPlane,
            BillboardMode::Viewpoint,
            BillboardMode::Axial,
        ] {
            let g = group(mode, Vec3::new(1.0, 0.3, -0.5), Vec2::new(1.5, 2.0));
            let expected = cpu_mask(&cam, &g);
            let got = mask(&render(scene(cam, vec![g]), 0.0, W, H, false));
            let covered = expected.iter().filter(|&&m| m).count();
            let wrong = expected.iter().zip(&got).filter(|(a, b)| a != b).count();
            assert!(covered > 200, "{mode:?}: quad too small ({covered})");
            assert!(
                wrong * 20 < covered,
                "{mode:?} from {}: {wrong} of {covered} pixels differ",
                cam.position
            );
        }
    }
}

#[test]
fn a_screen_aligned_billboard_keeps_its_screen_rectangle_when_the_camera_rolls() {
    let g = || {
        group(
            BillboardMode::ScreenAligned,
            Vec3::ZERO,
            Vec2::new(1.2, 0.8),
        )
    };
    let upright = camera(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y);
    let rolled = camera(
        Vec3::new(0.0, 0.0, 5.0),
        Vec3::ZERO,
        Vec3::new(0.6, 0.8, 0.0),
    );
    let a = mask(&render(scene(upright, vec![g()]), 0.0, W, H, false));
    let b = mask(&render(scene(rolled, vec![g()]), 0.0, W, H, false));
    assert_eq!(a.iter().zip(&b).filter(|(p, q)| p != q).count(), 0);
    // A view-plane billboard keeps world up instead, so rolling the camera turns it on screen.
    let v = || group(BillboardMode::ViewPlane, Vec3::ZERO, Vec2::new(1.2, 0.8));
    let c = mask(&render(scene(upright, vec![v()]), 0.0, W, H, false));
    let d = mask(&render(scene(rolled, vec![v()]), 0.0, W, H, false));
    assert!(c.iter().zip(&d).filter(|(p, q)| p != q).count() > 100);
}

#[test]
fn crossed_axial_billboards_do_not_vanish_seen_almost_along_the_axis() {
    // From nearly above, a single axial quad is a thin card; the crossed group's third quad,
    // across the axis, still shows.
    let cam = camera(Vec3::new(0.0, 6.0, 0.6), Vec3::ZERO, Vec3::Y);
    let single = mask(&render(
        scene(
            cam,
            vec![group(BillboardMode::Axial, Vec3::ZERO, Vec2::new(2.0, 2.0))],
        ),
        0.0,
        W,
        H,
        false,
    ));
    let crossed = mask(&render(
        scene(
            cam,
            vec![group(
                BillboardMode::CrossedAxial,
                Vec3::ZERO,
                Vec2::new(2.0, 2.0),
            )],
        ),
        0.0,
        W,
        H,
        false,
    ));
    let count = |m: &[bool]| m.iter().filter(|&&x| x).count();
    assert!(
        count(&crossed) > 3 * count(&single),
        "{} vs {}",
        count(&crossed),
        count(&single)
    );
}

#[test]
fn alpha_test_cuts_out_the_transparent_texels() {
    let cam = camera(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y);
    let mut data = scene(
        cam,
        vec![group(
            BillboardMode::ScreenAligned,
            Vec3::ZERO,
            Vec2::new(2.0, 2.0),
        )],
    );
    // Left half opaque, right half transparent.
    data.textures[0].image = Image::from_fn(8, 8, ColorSpace::Srgb, |x, _| {
        let a = if x < 4 { 1.0 } else { 0.0 };
        [1.0, 1.0, 1.0, a]
    });
    let img = render(data, 0.0, W, H, false);
    assert!(img.get_pixel(W / 2 - 10, H / 2)[0] > 200);
    assert_eq!(img.get_pixel(W / 2 + 10, H / 2)[0], 0);
}

#[test]
fn a_sprite_maps_its_image_one_to_one() {
    let mut seed = 77u32;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        (seed >> 24) as u8
    };
    let (w, h) = (37u32, 23u32);
    let bytes: Vec<u8> = (0..w * h)
        .flat_map(|_| [next(), next(), next(), 255])
        .collect();
    let mut data = SceneData::empty("hud");
    data.textures = vec![TextureData {
        name: "hud".into(),
        image: Image::from_rgba8(w, h, bytes.clone(), ColorSpace::Srgb),
        sampler: SamplerOptions::nearest_exact(),
    }];
    data.sprites = vec![Sprite {
        texture: 0,
        position: Vec2::new(10.0, 7.0),
        scale: 1,
    }];
    let img = render(data, 0.0, W, H, false);
    for y in 0..h {
        for x in 0..w {
            let i = ((y * w + x) * 4) as usize;
            assert_eq!(
                img.get_pixel(10 + x, 7 + y).0,
                [bytes[i], bytes[i + 1], bytes[i + 2], 255],
                "texel {x},{y}"
            );
        }
    }
    // Nothing outside the rectangle.
    assert_eq!(img.get_pixel(9, 7).0, [0, 0, 0, 255]);
    assert_eq!(img.get_pixel(10 + w, 7).0, [0, 0, 0, 255]);
}

#[test]
fn alpha_blended_billboards_of_a_group_are_drawn_back_to_front() {
    // One group of two half-transparent view-plane cards, each half red (u < ½) and half
    // blue, offset so that their halves overlap at the screen centre: card A (listed first)
    // at z = +0.5, x = +0.25; card B at z = −0.5, x = −0.25. From +z the centre shows A's
    // red half and B's blue half; from −z (the cards' right turns to −x) A's blue half and
    // B's red half. The nearer card is drawn last, so red dominates the centre from both
    // sides. In file order, blue would win from +z; front to back, blue would win from −z.
    let mut halves = Vec::new();
    for _y in 0..4 {
        for x in 0..4 {
            halves.extend(if x < 2 {
                [255, 0, 0, 128]
            } else {
                [0, 0, 255, 128]
            });
        }
    }
    let texture = TextureData {
        image: Image::from_rgba8(4, 4, halves, ColorSpace::Srgb),
        ..white_texture()
    };
    let mut g = group(BillboardMode::ViewPlane, Vec3::ZERO, Vec2::splat(1.0));
    g.blend = true;
    g.cutoff = 0.0;
    g.centres = vec![Vec3::new(0.25, 0.0, 0.5), Vec3::new(-0.25, 0.0, -0.5)];
    let centre_colour = |eye: Vec3| {
        let mut data = scene(camera(eye, Vec3::ZERO, Vec3::Y), vec![g.clone()]);
        data.textures = vec![texture.clone()];
        let img = render(data, 0.0, W, H, false);
        img.get_pixel(W / 2, H / 2).0
    };
    for eye in [Vec3::new(0.0, 0.0, 4.0), Vec3::new(0.0, 0.0, -4.0)] {
        let c = centre_colour(eye);
        assert!(
            c[0] > c[2] + 20,
            "from {eye} the near card's red half is on top: {c:?}"
        );
    }
}
