//! Impostors on the GPU (techniques.md §8): close to the real object from the capture direction,
//! worse as the view turns away, repaired by a re-capture; one capture for all instances;
//! an octahedral atlas that needs no re-capture, each instance showing its own cell.

mod common;

use common::{flip_mean, gpu};
use glam::{Vec3, Vec4};
use mappa::assets::Mesh;
use mappa::gpu::RgbaImage;
use mappa::math::{Camera, Light, Projection};
use mappa::render::DebugView;
use mappa::render::Renderer;
use mappa::scene::{MaterialData, SceneData};
use mappa::techniques::impostor::cards::Impostors;
use mappa::techniques::impostor::{AtlasLayout, ImpostorAtlas, ImpostorGroup, ImpostorSettings};

const W: u32 = 128;
const H: u32 = 128;

fn camera_at(angle_deg: f32) -> Camera {
    let a = angle_deg.to_radians();
    Camera {
        position: Vec3::new(14.0 * a.sin(), 3.0, 14.0 * a.cos()),
        target: Vec3::new(0.0, 0.5, 0.0),
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 12.0 },
        near: 0.5,
        far: 50.0,
    }
}

/// A lit, asymmetric model (a tilted torus) at the origin.
fn model_scene(cam: Camera) -> SceneData {
    let mut data = SceneData::empty("impostor");
    data.camera = cam;
    data.background = Vec3::new(0.2, 0.25, 0.3);
    data.ambient = Vec3::splat(0.1);
    data.lights = vec![Light::Directional {
        direction: Vec3::new(-0.5, -1.0, -0.3).normalize(),
        color: Vec3::ONE,
        intensity: 1.0,
    }];
    let red = MaterialData {
        name: "red".into(),
        base_color: Vec4::new(0.8, 0.2, 0.15, 1.0),
        ..MaterialData::default()
    };
    let torus = data.push_object("torus", Mesh::torus(0.8, 0.3, 48, 24), red);
    torus.position = Vec3::new(0.0, 0.5, 0.0);
    torus.rotation = glam::Quat::from_rotation_x(1.1);
    data
}

fn impostor_scene(cam: Camera, max_angle: f32, instances: Vec<Vec3>) -> SceneData {
    let mut data = model_scene(cam);
    data.objects[0].visible = false;
    data.impostors = vec![ImpostorGroup {
        object: 0,
        centres: instances,
        settings: ImpostorSettings {
            max_angle_deg: max_angle,
            max_distance_ratio: 10.0,
            resolution: 256,
            atlas: None,
        },
        near_distance: 0.0,
    }];
    data
}

fn atlas_scene(cam: Camera, atlas: ImpostorAtlas, instances: Vec<Vec3>) -> SceneData {
    let mut data = impostor_scene(cam, 10.0, instances);
    data.impostors[0].settings.atlas = Some(atlas);
    data.impostors[0].settings.resolution = 128;
    data
}

/// One instance at the origin with a single capture from 0° that is never redone.
fn frozen_capture(renderer: &mut Renderer) -> mappa::render::GpuScene {
    let data = impostor_scene(camera_at(0.0), 180.0, vec![Vec3::new(0.0, 0.5, 0.0)]);
    renderer.prepare(data).unwrap()
}

/// One instance at the origin showing `atlas`, seen from 0°.
fn one_atlas_instance(renderer: &mut Renderer, atlas: ImpostorAtlas) -> mappa::render::GpuScene {
    let data = atlas_scene(camera_at(0.0), atlas, vec![Vec3::new(0.0, 0.5, 0.0)]);
    renderer.prepare(data).unwrap()
}

/// The scene's impostor groups (its card technique's part).
fn impostors(scene: &mappa::render::GpuScene) -> &Impostors {
    scene
        .card_part::<Impostors>()
        .expect("the scene has impostors")
}

fn draw(renderer: &mut Renderer, scene: &mut mappa::render::GpuScene) -> RgbaImage {
    let img = renderer.render_image(scene, 0.0, W, H, true).unwrap();
    gpu().check_validation().expect("no validation errors");
    img
}

#[test]
fn the_impostor_matches_the_object_from_its_capture_direction_and_degrades_away_from_it() {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut real = |angle: f32| {
        let mut s = renderer.prepare(model_scene(camera_at(angle))).unwrap();
        renderer.render_image(&mut s, 0.0, W, H, true).unwrap()
    };
    let reference: Vec<RgbaImage> = [0.0, 25.0, 60.0].iter().map(|&a| real(a)).collect();
    let mut renderer = Renderer::new(&gpu).unwrap();
    // Never re-capture: the capture from 0° is reused as the camera orbits.
    let mut frozen = frozen_capture(&mut renderer);
    let mut errors = Vec::new();
    for (k, angle) in [0.0, 25.0, 60.0].into_iter().enumerate() {
        frozen.data.camera = camera_at(angle);
        let img = draw(&mut renderer, &mut frozen);
        errors.push(flip_mean(&reference[k], &img).0);
    }
    assert_eq!(impostors(&frozen).captures(0), Some(1));
    // From the capture direction only the alpha-tested edges and the resampling differ
    // (measured 0.054 here, against 0.135 at 25° and 0.265 at 60°).
    assert!(
        errors[0] < 0.08,
        "from the capture direction: FLIP {}",
        errors[0]
    );
    assert!(
        errors[1] > errors[0] && errors[2] > errors[1],
        "errors {errors:?} must grow with the angle"
    );
    // With a 10° threshold the 60° view re-captures, and the error comes back down.
    let mut fresh = renderer
        .prepare(impostor_scene(
            camera_at(0.0),
            10.0,
            vec![Vec3::new(0.0, 0.5, 0.0)],
        ))
        .unwrap();
    draw(&mut renderer, &mut fresh);
    fresh.data.camera = camera_at(60.0);
    let img = draw(&mut renderer, &mut fresh);
    assert_eq!(impostors(&fresh).captures(0), Some(2));
    let repaired = flip_mean(&reference[2], &img).0;
    assert!(
        repaired < errors[2] * 0.5 && repaired < 0.08,
        "re-captured FLIP {repaired} vs {}",
        errors[2]
    );
}

#[test]
fn a_hundred_instances_cost_one_capture() {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let instances: Vec<Vec3> = (0..100)
        .map(|k| Vec3::new((k % 10) as f32 * 2.5 - 11.0, 0.5, -((k / 10) as f32) * 2.5))
        .collect();
    let mut cam = camera_at(0.0);
    cam.projection = Projection::Perspective { fov_y_deg: 70.0 };
    cam.position = Vec3::new(0.0, 8.0, 14.0);
    let mut scene = renderer
        .prepare(impostor_scene(cam, 10.0, instances))
        .unwrap();
    let a = draw(&mut renderer, &mut scene);
    let b = draw(&mut renderer, &mut scene);
    assert_eq!(
        impostors(&scene).captures(0),
        Some(1),
        "one capture, reused"
    );
    assert_eq!(a, b);
    // Many instances show up: count torus-red pixels.
    let red = a
        .pixels()
        .filter(|p| p[0] > 90 && p[1] < 70 && p[2] < 70)
        .count();
    assert!(red > 150, "{red}");
    // The capture has a transparent background.
    let capture = impostors(&scene).read(&gpu, 0).unwrap();
    assert_eq!(capture.get_pixel(0, 0)[3], 0);
    assert!(capture.pixels().any(|p| p[3] == 255));
}

#[test]
fn instances_near_the_eye_are_drawn_as_the_real_mesh() {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut cam = camera_at(0.0);
    cam.projection = Projection::Perspective { fov_y_deg: 40.0 };
    // Left and near (8.6 from the eye), right and far (20.2).
    let instances = vec![Vec3::new(-2.5, 0.5, 6.0), Vec3::new(3.0, 0.5, -6.0)];
    // The same two tori as real objects.
    let mut real = model_scene(cam);
    for (k, p) in instances.iter().enumerate() {
        let mut o = real.objects[0].clone();
        o.name = format!("copy {k}");
        o.position = *p;
        real.objects.push(o);
    }
    real.objects[0].visible = false;
    let mut s = renderer.prepare(real).unwrap();
    let reference = draw(&mut renderer, &mut s);
    // Every instance within the near distance: identical to the real objects.
    let mut all_near = impostor_scene(cam, 10.0, instances.clone());
    all_near.impostors[0].near_distance = 100.0;
    let mut s = renderer.prepare(all_near).unwrap();
    let img = draw(&mut renderer, &mut s);
    assert_eq!(
        flip_mean(&reference, &img).0,
        0.0,
        "near instances must be the real mesh"
    );
    // Only the left one is near: it is the real mesh, the right one an impostor.
    let mut mixed = impostor_scene(cam, 10.0, instances.clone());
    mixed.impostors[0].near_distance = 12.0;
    let mut s = renderer.prepare(mixed).unwrap();
    let img = draw(&mut renderer, &mut s);
    let half = |im: &RgbaImage, right: bool| -> Vec<[u8; 4]> {
        let xs = if right { W / 2..W } else { 0..W / 2 };
        (0..H)
            .flat_map(|y| xs.clone().map(move |x| (x, y)))
            .map(|(x, y)| im.get_pixel(x, y).0)
            .collect()
    };
    let background = reference.get_pixel(0, 0).0;
    assert!(
        half(&reference, false)
            .iter()
            .filter(|p| **p != background)
            .count()
            > 200,
        "the near torus is on the left"
    );
    assert_eq!(
        half(&reference, false),
        half(&img, false),
        "the near instance is the real mesh"
    );
    assert_ne!(
        half(&reference, true),
        half(&img, true),
        "the far one is an impostor"
    );
}

#[test]
fn an_octahedral_atlas_shows_every_side_without_recapturing() {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let angles = [0.0, 25.0, 60.0, 130.0, 215.0, 300.0];
    let reference: Vec<RgbaImage> = angles
        .iter()
        .map(|&a| {
            let mut s = renderer.prepare(model_scene(camera_at(a))).unwrap();
            renderer.render_image(&mut s, 0.0, W, H, true).unwrap()
        })
        .collect();
    // The single capture from 0°, never re-captured, for comparison.
    let mut frozen = frozen_capture(&mut renderer);
    let atlas = ImpostorAtlas {
        cells: 12,
        layout: AtlasLayout::Hemisphere,
    };
    let mut with_atlas = one_atlas_instance(&mut renderer, atlas);
    let (mut single, mut atlas_errors) = (Vec::new(), Vec::new());
    for (k, &angle) in angles.iter().enumerate() {
        frozen.data.camera = camera_at(angle);
        with_atlas.data.camera = camera_at(angle);
        single.push(flip_mean(&reference[k], &draw(&mut renderer, &mut frozen)).0);
        atlas_errors.push(flip_mean(&reference[k], &draw(&mut renderer, &mut with_atlas)).0);
    }
    assert_eq!(
        impostors(&with_atlas).captures(0),
        Some(1),
        "one atlas capture"
    );
    for (k, e) in atlas_errors.iter().enumerate() {
        assert!(
            *e < 0.12,
            "atlas from {}°: FLIP {e} (single capture {})",
            angles[k],
            single[k]
        );
    }
    // Away from the single capture's direction the atlas is far closer to the object.
    for k in 2..angles.len() {
        assert!(
            atlas_errors[k] < single[k] * 0.5,
            "{}°: atlas {} vs single {}",
            angles[k],
            atlas_errors[k],
            single[k]
        );
    }
    // The atlas holds 144 views: a transparent background and the object in every cell.
    let image = impostors(&with_atlas).read(&gpu, 0).unwrap();
    assert_eq!(image.dimensions(), (12 * 128, 12 * 128));
    for cell in atlas.cells() {
        let covered = (0..128 * 128)
            .map(|k| image.get_pixel(cell.x * 128 + k % 128, cell.y * 128 + k / 128)[3])
            .filter(|&a| a == 255)
            .count();
        assert!(covered > 500, "cell {cell} covers {covered} texels");
        assert_eq!(
            image.get_pixel(cell.x * 128, cell.y * 128)[3],
            0,
            "cell {cell}"
        );
    }
}

#[test]
fn each_impostor_shows_the_atlas_cell_of_its_own_direction() {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    renderer.set_debug_view(DebugView::ImpostorCells);
    let (w, h) = (256u32, 256u32);
    for layout in [AtlasLayout::Hemisphere, AtlasLayout::Sphere] {
        let atlas = ImpostorAtlas { cells: 8, layout };
        // A wide camera over a grid of spheres (a sphere covers its centre from every side);
        // the eye is inside the grid's height range, so some are seen from below.
        let cam = Camera {
            position: Vec3::new(0.5, 2.0, 9.0),
            target: Vec3::new(0.0, 0.0, 0.0),
            up: Vec3::Y,
            projection: Projection::Perspective { fov_y_deg: 100.0 },
            near: 0.1,
            far: 60.0,
        };
        let instances: Vec<Vec3> = (0..49)
            .map(|k| {
                let (i, j) = ((k % 7) as f32, (k / 7) as f32);
                Vec3::new(i * 2.6 - 7.8, j * 1.2 - 1.6, -(i + j) * 0.7)
            })
            .collect();
        let mut data = atlas_scene(cam, atlas, instances.clone());
        data.objects[0].mesh = data.meshes.len();
        data.meshes.push(Mesh::uv_sphere(0.45, 24, 12));
        data.objects[0].rotation = glam::Quat::IDENTITY;
        let mut scene = renderer.prepare(data).unwrap();
        let img = renderer.render_image(&mut scene, 0.0, w, h, false).unwrap();
        gpu.check_validation().expect("no validation errors");
        let view_proj = cam.view_projection(w as f32 / h as f32);
        let (mut checked, mut cells) = (0, std::collections::HashSet::new());
        for centre in instances {
            let ndc = view_proj.project_point3(centre);
            if ndc.x.abs() > 0.95 || ndc.y.abs() > 0.95 || ndc.z > 1.0 {
                continue;
            }
            let to_eye = (cam.position - centre).normalize();
            // Skip directions within a hair of a cell border (CPU and GPU round alike
            // only away from it).
            let uv = mappa::techniques::impostor::octahedral_encode(to_eye, layout) * 8.0;
            let on_border =
                |x: f32| (x - x.round()).abs() < 1e-3 && (1.0..8.0).contains(&x.round());
            if on_border(uv.x) || on_border(uv.y) {
                continue;
            }
            let cell = atlas.cell_of(to_eye);
            let px = ((ndc.x * 0.5 + 0.5) * w as f32) as u32;
            let py = ((0.5 - ndc.y * 0.5) * h as f32) as u32;
            let p = img.get_pixel(px, py);
            let shown = [
                (common::lin(p[0]) * 8.0 - 0.5).round() as u32,
                (common::lin(p[1]) * 8.0 - 0.5).round() as u32,
            ];
            assert!(
                common::lin(p[2]) > 0.9,
                "{layout:?} {centre}: not an impostor pixel {p:?}"
            );
            assert_eq!(shown, [cell.x, cell.y], "{layout:?} instance at {centre}");
            checked += 1;
            cells.insert(cell);
        }
        assert!(
            checked >= 30 && cells.len() >= 6,
            "{layout:?}: {checked} instances, {} cells",
            cells.len()
        );
    }
}

#[test]
fn capture_mip_levels_are_the_alpha_weighted_box_filter_of_the_level_above() {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let atlas = ImpostorAtlas {
        cells: 4,
        layout: AtlasLayout::Sphere,
    };
    let mut scene = one_atlas_instance(&mut renderer, atlas);
    draw(&mut renderer, &mut scene);
    let srgb = |v: f32| (mappa::assets::linear_to_srgb(v.clamp(0.0, 1.0)) * 255.0).round();
    // 128-texel cells: levels 128, 64, 32, 16, 8, 4.
    let mut above = impostors(&scene).read_level(&gpu, 0, 0).unwrap().unwrap();
    let mut levels = 1;
    while let Some(level) = impostors(&scene).read_level(&gpu, 0, levels).unwrap() {
        assert_eq!(level.width() * 2, above.width(), "level {levels}");
        let mut worst = 0.0f32;
        for (x, y, p) in level.enumerate_pixels() {
            let texel = |dx, dy| {
                let q = above.get_pixel(2 * x + dx, 2 * y + dy);
                [
                    common::lin(q[0]),
                    common::lin(q[1]),
                    common::lin(q[2]),
                    q[3] as f32 / 255.0,
                ]
            };
            let want = mappa::gpu::downsample_alpha_weighted([
                texel(0, 0),
                texel(1, 0),
                texel(0, 1),
                texel(1, 1),
            ]);
            // Compare alpha always, colour where there is some coverage to weigh it.
            worst = worst.max((want[3] * 255.0 - p[3] as f32).abs());
            if want[3] > 0.0 {
                for c in 0..3 {
                    worst = worst.max((srgb(want[c]) - p[c] as f32).abs());
                }
            }
        }
        assert!(worst <= 1.0, "level {levels}: worst {worst} of 255");
        above = level;
        levels += 1;
    }
    assert_eq!(levels, 6, "mip levels of 128-texel cells");
    // Every level keeps whole cells (4 texels each at the last): the box filter never
    // mixes two cells' views.
    assert_eq!(above.width(), 4 * atlas.cells);
}

#[test]
fn an_impostor_on_its_card_trimmed_to_the_silhouette_matches_the_object() {
    // A tree fills about half of its square card: the card is cut to the silhouette's
    // rectangle, and the image must still land where the tree is.
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let with_tree = |mut data: SceneData| {
        data.objects[0].mesh = data.meshes.len();
        data.meshes.push(Mesh::tree(1.6, 12));
        data.objects[0].rotation = glam::Quat::IDENTITY;
        data.objects[0].position = Vec3::new(0.0, -0.3, 0.0);
        data
    };
    let mut real = renderer
        .prepare(with_tree(model_scene(camera_at(0.0))))
        .unwrap();
    let reference = draw(&mut renderer, &mut real);
    let mut data = with_tree(impostor_scene(
        camera_at(0.0),
        10.0,
        vec![Vec3::new(0.0, -0.3, 0.0)],
    ));
    data.objects[0].visible = false;
    let mut impostor = renderer.prepare(data).unwrap();
    let img = draw(&mut renderer, &mut impostor);
    let (error, _) = flip_mean(&reference, &img);
    assert!(error < 0.03, "trimmed impostor vs the tree: FLIP {error}");
    // Same silhouette: the pixels that differ from the background are the same ones, but
    // for the alpha-tested edge.
    let bg = reference.get_pixel(0, 0).0;
    let covered = |im: &RgbaImage| im.pixels().filter(|p| p.0 != bg).count() as f32;
    let (a, b) = (covered(&reference), covered(&img));
    assert!(a > 800.0 && (a - b).abs() < a * 0.08, "covered {a} vs {b}");
}

#[test]
fn an_impostors_capture_shows_its_object_alone_not_the_billboards_around_it() {
    // `CaptureJob::only`: the capture draws the object and no cards. A billboard group
    // standing inside the object's bounding sphere, in front of it from the capture
    // direction, would otherwise be captured into every instance's card (the forest's grass
    // tufts around its tree model were, before the cards became a card technique).
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let without = impostor_scene(camera_at(0.0), 10.0, vec![Vec3::new(6.0, 0.5, 0.0)]);
    let mut with = without.clone();
    with.textures = vec![mappa::scene::TextureData {
        name: "white".into(),
        image: mappa::assets::Image::from_rgba8(
            4,
            4,
            vec![255; 64],
            mappa::assets::ColorSpace::Srgb,
        ),
        sampler: mappa::gpu::SamplerOptions::nearest_exact(),
    }];
    with.billboards = vec![mappa::techniques::billboard::BillboardGroup {
        texture: 0,
        mode: mappa::techniques::billboard::BillboardMode::Viewpoint,
        axis: Vec3::Y,
        size: glam::Vec2::splat(0.8),
        anchor: glam::Vec2::ZERO,
        cutoff: 0.5,
        blend: false,
        quads: 1,
        tint: Vec4::ONE,
        // In front of the torus at the origin, towards the camera at 0°.
        centres: vec![Vec3::new(0.0, 0.5, 0.9)],
        cast_shadows: true,
    }];
    let mut captures = Vec::new();
    for data in [without, with] {
        let mut scene = renderer.prepare(data).unwrap();
        let frame = draw(&mut renderer, &mut scene);
        captures.push((impostors(&scene).read(&gpu, 0).unwrap(), frame));
    }
    let (alone, _) = &captures[0];
    let (beside_cards, frame) = &captures[1];
    // The card is in the frame: white pixels where it stands.
    assert!(
        frame.pixels().any(|p| p.0[..3] == [255, 255, 255]),
        "the billboard is drawn in the main view"
    );
    let differing = alone
        .pixels()
        .zip(beside_cards.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(differing, 0, "capture texels the billboard changed");
}
