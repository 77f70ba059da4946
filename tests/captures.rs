//! Captures: dynamic cube maps (techniques.md §2c) and planar mirrors (§2d), on the GPU.

mod common;

use common::gpu;
use glam::{Vec3, Vec4};
use mappa::assets::Mesh;
use mappa::gpu::RgbaImage;
use mappa::math::{Camera, Projection};
use mappa::render::{GpuScene, Renderer};
use mappa::scene::{EnvMapping, MaterialData, MirrorSettings, SceneData};
use mappa::techniques::dynamic_cube::capture::Probes;
use mappa::techniques::dynamic_cube::{ProbeSettings, RefreshPolicy};
use mappa::techniques::environment::CubeFace;
use mappa::techniques::mirror::ReusePolicy;
use mappa::techniques::mirror::capture::Mirrors;

const W: u32 = 128;
const H: u32 = 128;

fn unlit(name: &str, rgb: [f32; 3]) -> MaterialData {
    MaterialData {
        name: name.into(),
        base_color: Vec4::new(rgb[0], rgb[1], rgb[2], 1.0),
        unlit: true,
        ..MaterialData::default()
    }
}

fn is_red(p: &image::Rgba<u8>) -> bool {
    p[0] > 150 && p[1] < 80 && p[2] < 80
}

fn is_green(p: &image::Rgba<u8>) -> bool {
    p[1] > 150 && p[0] < 80 && p[2] < 80
}

/// A chrome ball with a probe at the origin and a red cube at `red_at`.
fn probe_scene(red_at: Vec3, refresh: RefreshPolicy) -> SceneData {
    let mut data = SceneData::empty("probe");
    data.camera = Camera {
        position: Vec3::new(0.0, 0.0, 5.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 40.0 },
        near: 0.1,
        far: 50.0,
    };
    let chrome = MaterialData {
        name: "chrome".into(),
        environment: EnvMapping::Cube,
        reflectivity: 1.0,
        ..MaterialData::default()
    };
    data.push_object("ball", Mesh::uv_sphere(1.0, 96, 48), chrome)
        .probe = Some(ProbeSettings {
        refresh,
        every: 1,
        size: 64,
    });
    data.push_object("red cube", Mesh::cube(1.5), unlit("red", [1.0, 0.0, 0.0]))
        .position = red_at;
    data
}

/// The scene's probes.
fn probes(scene: &GpuScene) -> &Probes {
    scene
        .capture_part::<Probes>()
        .expect("the scene has probes")
}

/// The scene's mirrors.
fn mirrors(scene: &GpuScene) -> &Mirrors {
    scene
        .capture_part::<Mirrors>()
        .expect("the scene has mirrors")
}

/// Renders and reuses of the mirror on object 0.
fn mirror_stats(scene: &GpuScene) -> mappa::techniques::mirror::MirrorStats {
    mirrors(scene).stats(0).expect("object 0 is a mirror")
}

fn frame(renderer: &mut Renderer, scene: &mut GpuScene, t: f32) -> RgbaImage {
    let img = renderer.render_image(scene, t, W, H, false).unwrap();
    gpu().check_validation().expect("no validation errors");
    img
}

/// Red pixels on the ball's left and right halves.
fn red_by_side(img: &RgbaImage) -> (usize, usize) {
    let (mut left, mut right) = (0, 0);
    // The ball (radius 1 at 5 units, 40° fov) covers about the central 55 pixels.
    for y in 40..88 {
        for x in 36..92 {
            if is_red(img.get_pixel(x, y)) {
                if x < 64 { left += 1 } else { right += 1 }
            }
        }
    }
    (left, right)
}

#[test]
fn an_object_on_the_plus_x_side_appears_in_the_plus_x_face_and_on_that_side() {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut scene = renderer
        .prepare(probe_scene(
            Vec3::new(3.0, 0.0, 0.0),
            RefreshPolicy::EveryFrame,
        ))
        .unwrap();
    let img = frame(&mut renderer, &mut scene, 0.0);
    let centre = |scene: &GpuScene, face| {
        let f = probes(scene)
            .probe(0)
            .expect("the probe")
            .read_face(&gpu, face)
            .unwrap();
        *f.get_pixel(32, 32)
    };
    let px = centre(&scene, CubeFace::PosX);
    assert!(is_red(&px), "+X face centre {px:?}");
    for face in [
        CubeFace::NegX,
        CubeFace::PosY,
        CubeFace::NegY,
        CubeFace::PosZ,
        CubeFace::NegZ,
    ] {
        assert!(!is_red(&centre(&scene, face)), "{face:?} shows the cube");
    }
    let (left, right) = red_by_side(&img);
    assert!(
        right > 20 && left == 0,
        "reflection: {left} red pixels left, {right} right"
    );

    // Moving the cube changes the next refresh: now it is on -X.
    scene.data.objects[1].position = Vec3::new(-3.0, 0.0, 0.0);
    let img = frame(&mut renderer, &mut scene, 0.0);
    assert!(is_red(&centre(&scene, CubeFace::NegX)));
    assert!(!is_red(&centre(&scene, CubeFace::PosX)));
    let (left, right) = red_by_side(&img);
    assert!(
        left > 20 && right == 0,
        "after the move: {left} left, {right} right"
    );
}

#[test]
fn one_face_per_frame_renews_the_whole_cube_in_six_frames() {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut scene = renderer
        .prepare(probe_scene(
            Vec3::new(3.0, 0.0, 0.0),
            RefreshPolicy::OneFacePerFrame,
        ))
        .unwrap();
    frame(&mut renderer, &mut scene, 0.0);
    assert_eq!(probes(&scene).state(0).unwrap().faces_rendered, 1);
    for _ in 1..6 {
        frame(&mut renderer, &mut scene, 0.0);
    }
    let state = probes(&scene).state(0).unwrap();
    assert_eq!(state.faces_rendered, 6);
    let frames: Vec<u64> = state
        .last_refresh
        .iter()
        .map(|f| f.expect("every face refreshed"))
        .collect();
    assert_eq!(frames, vec![0, 1, 2, 3, 4, 5]);
}

#[test]
fn on_demand_probes_refresh_only_when_asked() {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut scene = renderer
        .prepare(probe_scene(
            Vec3::new(3.0, 0.0, 0.0),
            RefreshPolicy::OnDemand,
        ))
        .unwrap();
    frame(&mut renderer, &mut scene, 0.0);
    scene.data.objects[1].position = Vec3::new(-3.0, 0.0, 0.0);
    frame(&mut renderer, &mut scene, 0.0);
    assert_eq!(
        probes(&scene).state(0).unwrap().faces_rendered,
        6,
        "no refresh without a request"
    );
    let stale = probes(&scene)
        .probe(0)
        .expect("the probe")
        .read_face(&gpu, CubeFace::PosX)
        .unwrap();
    assert!(is_red(stale.get_pixel(32, 32)), "the old image is kept");
    scene
        .capture_part_mut::<Probes>()
        .unwrap()
        .request_refresh(0);
    frame(&mut renderer, &mut scene, 0.0);
    assert_eq!(probes(&scene).state(0).unwrap().faces_rendered, 12);
    let fresh = probes(&scene)
        .probe(0)
        .expect("the probe")
        .read_face(&gpu, CubeFace::NegX)
        .unwrap();
    assert!(is_red(fresh.get_pixel(32, 32)));
}

fn mirror_camera() -> Camera {
    Camera {
        position: Vec3::new(0.0, 0.5, 6.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 40.0 },
        near: 0.1,
        far: 50.0,
    }
}

/// A lit red ball and an unlit blue cube on the `side` (+1 or -1) of the plane z = 0, under
/// a light symmetric about that plane (so front-face culling and the mirrored eye matter).
fn objects(data: &mut SceneData, side: f32) {
    // A point light on the plane: its mirror image is itself. Lighting then differs between
    // a ball's near and far sides, so wrong culling or flipped normals show.
    data.lights = vec![mappa::math::Light::Point {
        position: Vec3::new(2.0, 1.5, 0.0),
        color: Vec3::ONE,
        intensity: 3.0,
        attenuation: Vec3::new(1.0, 0.0, 0.1),
        range: f32::INFINITY,
    }];
    data.ambient = Vec3::splat(0.2);
    let red = MaterialData {
        name: "lit red".into(),
        base_color: Vec4::new(1.0, 0.0, 0.0, 1.0),
        specular: Vec3::splat(1.0),
        shininess: 8.0,
        ..MaterialData::default()
    };
    data.push_object("red ball", Mesh::uv_sphere(0.4, 48, 24), red)
        .position = Vec3::new(0.6, 0.0, 1.5 * side);
    data.push_object("blue cube", Mesh::cube(0.5), unlit("blue", [0.0, 0.0, 1.0]))
        .position = Vec3::new(-0.6, 0.2, 1.0 * side);
}

/// A 4×4 mirror in the plane z = 0 facing +Z, plus the objects in front of it.
fn mirror_scene() -> SceneData {
    let mut data = SceneData::empty("mirror");
    data.background = Vec3::new(0.1, 0.1, 0.1);
    data.camera = mirror_camera();
    let glass = MaterialData {
        name: "glass".into(),
        ..MaterialData::default()
    };
    let mirror = data.push_object("mirror", Mesh::plane(4.0, 4.0, 1), glass);
    mirror.rotation = glam::Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
    mirror.mirror = Some(MirrorSettings {
        normal: Vec3::Y,
        reflectivity: 1.0,
        reuse: ReusePolicy::default(),
    });
    objects(&mut data, 1.0);
    data
}

fn count_differing(a: &RgbaImage, b: &RgbaImage) -> usize {
    a.pixels()
        .zip(b.pixels())
        .filter(|(p, q)| p.0.iter().zip(q.0).any(|(x, y)| x.abs_diff(y) > 8))
        .count()
}

#[test]
fn a_symmetric_scene_looks_the_same_through_the_mirror_as_directly() {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut scene = renderer.prepare(mirror_scene()).unwrap();
    let composite = frame(&mut renderer, &mut scene, 0.0);
    let reflection = mirrors(&scene).read_image(&gpu, 0).unwrap();

    // What the mirror must show: the mirror images of the objects, seen directly.
    let mut behind = SceneData::empty("mirrored objects");
    behind.background = Vec3::new(0.1, 0.1, 0.1);
    behind.camera = mirror_camera();
    objects(&mut behind, -1.0);
    let direct = common::render(behind, 0.0, W, H, false);
    let differing = count_differing(&reflection, &direct);
    assert!(
        differing < (W * H / 100) as usize,
        "{differing} pixels differ"
    );
    assert!(
        reflection.pixels().any(is_red),
        "the reflection shows the red ball"
    );

    // The mirror's surface shows that image at projective coordinates: where the mirror is
    // visible and no object is in front of it, the frame equals the reflection image.
    let mut front = SceneData::empty("objects");
    front.background = Vec3::ZERO;
    front.camera = mirror_camera();
    objects(&mut front, 1.0);
    let occluders = common::render(front, 0.0, W, H, false);
    let cam = mirror_camera();
    let mut compared = 0;
    for (x, y, p) in composite.enumerate_pixels() {
        let (o, d) = mappa::math::pixel_ray(&cam, x as f32, y as f32, W, H);
        let t = -o.z / d.z;
        let hit = o + d * t;
        let on_mirror = t > 0.0 && hit.x.abs() < 1.9 && hit.y.abs() < 1.9;
        if !on_mirror || occluders.get_pixel(x, y).0[..3] != [0, 0, 0] {
            continue;
        }
        let r = reflection.get_pixel(x, y);
        assert!(
            p.0.iter().zip(r.0).all(|(a, b)| a.abs_diff(b) <= 2),
            "pixel {x},{y}: {p:?} vs {r:?}"
        );
        compared += 1;
    }
    assert!(compared > 3000, "{compared}");
}

#[test]
fn objects_behind_the_mirror_do_not_appear_in_it() {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut data = mirror_scene();
    data.push_object(
        "green cube",
        Mesh::cube(0.8),
        unlit("green", [0.0, 1.0, 0.0]),
    )
    .position = Vec3::new(0.0, 0.0, -1.5);
    let mut scene = renderer.prepare(data).unwrap();
    let composite = frame(&mut renderer, &mut scene, 0.0);
    let reflection = mirrors(&scene).read_image(&gpu, 0).unwrap();
    assert!(
        !reflection.pixels().any(is_green),
        "the cube behind the mirror was reflected"
    );
    assert!(
        !composite.pixels().any(is_green),
        "the opaque mirror hides what is behind it"
    );
    assert!(reflection.pixels().any(is_red));
}

#[test]
fn the_mirror_image_is_reused_while_nothing_moves() {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut scene = renderer.prepare(mirror_scene()).unwrap();
    let first = frame(&mut renderer, &mut scene, 0.0);
    let second = frame(&mut renderer, &mut scene, 0.0);
    let stats = mirror_stats(&scene);
    assert_eq!((stats.renders, stats.reuses), (1, 1));
    assert_eq!(count_differing(&first, &second), 0);
    // A move below the threshold keeps the image; a real move re-renders.
    scene.data.camera.position.x += 0.005;
    frame(&mut renderer, &mut scene, 0.0);
    assert_eq!(mirror_stats(&scene).renders, 1);
    scene.data.camera.position.x += 1.0;
    frame(&mut renderer, &mut scene, 0.0);
    assert_eq!(mirror_stats(&scene).renders, 2);
    // An object that moves (even with the camera still) forces a re-render.
    scene.data.objects[1].position.x += 0.3;
    frame(&mut renderer, &mut scene, 0.0);
    assert_eq!(mirror_stats(&scene).renders, 3);
}

/// The object captures are scheduled in registry order and a mirror's reuse fingerprint
/// counts what the captures before it drew (`ObjectCapture::generation`): a still mirror in
/// front of which an on-demand probe refreshes must draw its image again (the probe's
/// object looks different), and otherwise keep it. Two mirrors must not count each other,
/// or each one's render would make the other render again, every frame.
#[test]
fn a_still_mirror_redraws_when_a_probe_refreshes_and_two_mirrors_keep_their_images() {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut data = mirror_scene();
    let chrome = MaterialData {
        name: "chrome".into(),
        environment: EnvMapping::Cube,
        reflectivity: 1.0,
        ..MaterialData::default()
    };
    let ball = data.objects.len();
    let probed = data.push_object("chrome ball", Mesh::uv_sphere(0.3, 32, 16), chrome);
    probed.position = Vec3::new(0.0, 0.9, 1.2);
    probed.probe = Some(ProbeSettings {
        refresh: RefreshPolicy::OnDemand,
        every: 1,
        size: 16,
    });
    let mut scene = renderer.prepare(data).unwrap();
    let renders = |scene: &GpuScene| {
        let faces = probes(scene).state(ball).unwrap();
        (mirror_stats(scene).renders, faces.faces_rendered)
    };
    frame(&mut renderer, &mut scene, 0.0);
    frame(&mut renderer, &mut scene, 0.0);
    assert_eq!(renders(&scene), (1, 6), "still: the mirror keeps its image");
    scene
        .capture_part_mut::<Probes>()
        .unwrap()
        .request_refresh(ball);
    frame(&mut renderer, &mut scene, 0.0);
    assert_eq!(
        renders(&scene),
        (2, 12),
        "the probe refreshed: the mirror redraws"
    );
    frame(&mut renderer, &mut scene, 0.0);
    assert_eq!(renders(&scene), (2, 12), "still again");

    // A second mirror in front of the first: after the first frame, both keep their images.
    let mut two = mirror_scene();
    let second = two.objects[0].clone();
    two.objects.push(mappa::scene::ObjectData {
        name: "second mirror".into(),
        position: Vec3::new(0.0, 0.0, 3.0),
        ..second
    });
    let mut scene = renderer.prepare(two).unwrap();
    for _ in 0..3 {
        frame(&mut renderer, &mut scene, 0.0);
    }
    let mirrors = mirrors(&scene);
    let counts: Vec<(u64, u64)> = [0, 3]
        .map(|o| {
            let s = mirrors.stats(o).unwrap();
            (s.renders, s.reuses)
        })
        .to_vec();
    assert_eq!(counts, [(1, 2), (1, 2)], "(renders, reuses) of each mirror");
}

/// Unlit objects above an unlit mirror floor (reflectivity 1).
const UNLIT_MIRROR: &str = r#"
[scene]
background = [0.1, 0.1, 0.2]
[camera]
position = [0.0, 3.0, 7.0]
target = [0.0, 0.3, 0.0]
[materials.floor]
base_color = [0.0, 0.0, 0.0, 1.0]
unlit = true
[materials.red]
base_color = [1.0, 0.1, 0.1, 1.0]
unlit = true
[materials.green]
base_color = [0.1, 1.0, 0.1, 1.0]
unlit = true
[[objects]]
name = "floor"
mesh = { kind = "plane", size = [200.0, 200.0] }
material = "floor"
mirror = { reflectivity = 1.0 }
"#;

/// The unlit objects at heights `sign · h`.
fn unlit_objects(sign: f32) -> String {
    format!(
        "[[objects]]\nmesh = {{ kind = \"cube\", size = 1.0 }}\nmaterial = \"red\"\n\
         position = [-1.0, {}, 0.0]\nrotation = [0.0, 30.0, 0.0]\n\
         [[objects]]\nmesh = {{ kind = \"sphere\", radius = 0.6 }}\nmaterial = \"green\"\n\
         position = [1.2, {}, -1.0]\n",
        0.9 * sign,
        1.1 * sign
    )
}

/// Reflection is not lighting: an unlit mirror shows the scene mirrored, exactly as the
/// mirrored copies of the objects would look with no mirror at all.
#[test]
fn an_unlit_mirror_floor_equals_mirrored_copies_of_the_scene() {
    let with_mirror = common::scene_from_toml(&format!("{UNLIT_MIRROR}{}", unlit_objects(1.0)));
    let header = UNLIT_MIRROR.split("[[objects]]").next().unwrap();
    let copies = common::scene_from_toml(&format!(
        "{header}{}{}",
        unlit_objects(1.0),
        unlit_objects(-1.0)
    ));
    let a = common::render(with_mirror, 0.0, W, H, false);
    let b = common::render(copies, 0.0, W, H, false);
    let differing = count_differing(&a, &b);
    assert!(
        differing < (W * H / 50) as usize,
        "{differing} pixels differ"
    );
    // The reflection is there: green below the horizon as well as above it.
    let green = |p: &image::Rgba<u8>| p[1] > 200 && p[0] < 140 && p[2] < 140;
    let green_rows: Vec<u32> = (0..H)
        .filter(|&y| (0..W).any(|x| green(a.get_pixel(x, y))))
        .collect();
    assert!(green_rows.len() > 20, "{green_rows:?}");
}

/// A still camera in front of a mirror, with an orbiting light and a fire: the mirror must
/// re-render as the light and flames change, so frame k of a sequence equals a fresh render
/// of its time.
const CHANGING_MIRROR: &str = r#"
[scene]
background = [0.05, 0.05, 0.08]
[camera]
position = [0.0, 1.5, 6.0]
target = [0.0, 0.5, 0.0]
[[lights]]
kind = "point"
position = [2.0, 2.0, 2.0]
orbit = 120
[materials.glass]
base_color = [0.2, 0.2, 0.2, 1.0]
[materials.red]
base_color = [1.0, 0.3, 0.3, 1.0]
[[objects]]
name = "mirror"
mesh = { kind = "plane", size = [8.0, 8.0] }
material = "glass"
rotation = [90.0, 0.0, 0.0]
position = [0.0, 0.0, -1.0]
mirror = { normal = [0.0, 1.0, 0.0] }
[[objects]]
mesh = { kind = "sphere", radius = 0.5 }
material = "red"
position = [0.8, 0.5, 0.5]
[[particles]]
preset = "fire"
position = [-0.8, 0.0, 0.5]
"#;

#[test]
fn a_sequence_frame_equals_a_fresh_render_of_its_time_in_front_of_a_mirror() {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut scene = renderer
        .prepare(common::scene_from_toml(CHANGING_MIRROR))
        .unwrap();
    let times = [1.0, 1.1, 1.2, 1.3];
    for (k, &t) in times.iter().enumerate() {
        let sequence = frame(&mut renderer, &mut scene, t);
        let fresh = common::render(common::scene_from_toml(CHANGING_MIRROR), t, W, H, false);
        assert_eq!(
            count_differing(&sequence, &fresh),
            0,
            "frame {k} (t = {t}) differs from a fresh render"
        );
    }
    let stats = mirror_stats(&scene);
    assert_eq!((stats.renders, stats.reuses), (times.len() as u64, 0));

    // Without the light's orbit and the fire, the same still camera reuses the image over
    // time (nothing the mirror sees changes).
    let still = CHANGING_MIRROR.replace("orbit = 120\n", "").replace(
        "[[particles]]\npreset = \"fire\"\nposition = [-0.8, 0.0, 0.5]\n",
        "",
    );
    let mut scene = renderer.prepare(common::scene_from_toml(&still)).unwrap();
    for &t in &times {
        frame(&mut renderer, &mut scene, t);
    }
    let stats = mirror_stats(&scene);
    assert_eq!((stats.renders, stats.reuses), (1, times.len() as u64 - 1));
}
