//! Golden images of the built-in scenes (nv-flip, threshold per test), each paired with a
//! property check on the same image.

mod common;

use common::{check_golden, gpu};
use mappa::render::Renderer;
use mappa::scenes::{BENCH_SCENES, BUILTIN_SCENES, load_builtin};

fn render_builtin(name: &str, t: f32) -> mappa::gpu::RgbaImage {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut scene = renderer.prepare(load_builtin(name).unwrap()).unwrap();
    let img = renderer
        .render_image(&mut scene, t, 320, 192, true)
        .unwrap();
    gpu.check_validation().expect("no validation errors");
    img
}

#[test]
fn basics_matches_its_reference() {
    let img = render_builtin("basics", 0.0);
    check_golden("basics", &img, 0.02);
    // Property: the top rows show only the background (nothing is above the horizon there),
    // and the scene is not blank: most pixels differ from the background.
    let bg = *img.get_pixel(0, 0);
    assert!((0..320).all(|x| *img.get_pixel(x, 2) == bg));
    let covered = img.pixels().filter(|p| **p != bg).count();
    assert!(covered > 320 * 192 / 2, "only {covered} pixels drawn");
}

#[test]
fn basics_animates_its_camera_orbit() {
    let a = render_builtin("basics", 0.0);
    let b = render_builtin("basics", 1.5);
    check_golden("basics-t1.5", &b, 0.02);
    let (mean, _) = common::flip_mean(&a, &b);
    assert!(mean > 0.05, "time 1.5 s looks like time 0 (FLIP {mean})");
}

#[test]
fn every_builtin_scene_matches_its_reference() {
    for s in BUILTIN_SCENES {
        let time = load_builtin(s.name).unwrap().preview_time;
        let img = render_builtin(s.name, time);
        let first = *img.get_pixel(0, 0);
        assert!(img.pixels().any(|p| *p != first), "{} is blank", s.name);
        if s.name != "basics" {
            check_golden(s.name, &img, 0.02);
        }
    }
}

#[test]
fn skybox_scene_sky_turns_with_the_orbit_but_is_not_blank() {
    // The top rows are sky only: they change as the camera orbits (rotation), and they are
    // not the clear colour (the sky is drawn).
    let a = render_builtin("skybox", 0.0);
    let b = render_builtin("skybox", 3.0);
    let data = load_builtin("skybox").unwrap();
    let bg = data
        .background
        .to_array()
        .map(|c| (mappa::assets::linear_to_srgb(c) * 255.0).round() as u8);
    let top =
        |img: &mappa::gpu::RgbaImage| (0..320).map(|x| *img.get_pixel(x, 1)).collect::<Vec<_>>();
    assert!(top(&a).iter().all(|p| [p[0], p[1], p[2]] != bg));
    assert_ne!(top(&a), top(&b));
}

#[test]
fn benchmark_scenes_load_and_render() {
    for s in BENCH_SCENES {
        let data = load_builtin(s.name).unwrap();
        if !data.particles.is_empty() && data.particles.iter().all(|p| !p.visible) {
            // Simulation-only benchmarks: their particles are emitted and alive.
            let gpu = gpu();
            let renderer = Renderer::new(&gpu).unwrap();
            let mut scene = renderer.prepare(data).unwrap();
            let (particles, systems) = renderer
                .stage_part_mut::<mappa::techniques::particles::gpu::ParticleRenderer>(&mut scene)
                .unwrap();
            systems.step_to(&gpu, particles, 2).unwrap();
            for p in &systems.systems {
                let alive = p
                    .read_particles(&gpu)
                    .unwrap()
                    .iter()
                    .filter(|s| s.alive())
                    .count();
                assert_eq!(alive as u32, p.system.capacity, "{}", s.name);
            }
            continue;
        }
        let img = render_builtin(s.name, data.preview_time);
        let bg = *img.get_pixel(0, 0);
        let covered = img.pixels().filter(|p| **p != bg).count();
        assert!(covered > 2000, "{} draws only {covered} pixels", s.name);
    }
}

/// wgpu's GL backend picks a texture's GL target from its layer count when the texture is
/// made (1 layer: 2D, 6: cube, a larger multiple of 6: cube array), so a shadow-map array of
/// one map (one spot light) or six (one point light) was not an array there, and the
/// lookups read nothing: that light's whole contribution was lost on GL (a mean difference
/// of 9.6 and 9.2 levels against Vulkan at 480×270 before `gpu::array_layers_for_gl`). The
/// `shadows` scene with its spot light alone, and with its point light alone, must draw on
/// GL as on Vulkan, the light lighting the frame.
#[test]
fn a_lone_spot_or_point_lights_shadow_maps_are_read_on_the_gl_backend_as_on_vulkan() {
    use mappa::math::Light;
    let gl = mappa::gpu::GpuContext::new(Some("gl"))
        .expect("wgpu's GL backend (scripts/ensure-deps installs Mesa's EGL and GL)");
    let vulkan = gpu();
    let render = |gpu: &mappa::gpu::GpuContext, data: mappa::scene::SceneData| {
        let mut renderer = Renderer::new(gpu).unwrap();
        let mut scene = renderer.prepare(data).unwrap();
        let img = renderer
            .render_image(&mut scene, 0.0, 240, 136, false)
            .unwrap();
        gpu.check_validation().expect("no validation errors");
        img
    };
    let scene = load_builtin("shadows").unwrap();
    for (kind, is_kind) in [
        (
            "spot",
            (|l: &Light| matches!(l, Light::Spot { .. })) as fn(&Light) -> bool,
        ),
        ("point", |l: &Light| matches!(l, Light::Point { .. })),
    ] {
        let mut data = scene.clone();
        let i = data
            .lights
            .iter()
            .position(is_kind)
            .unwrap_or_else(|| panic!("the shadows scene has a {kind} light"));
        data.lights = vec![data.lights[i]];
        data.light_orbits = vec![data.light_orbits[i]];
        data.light_shadows = vec![data.light_shadows[i]];
        assert!(data.light_shadows[0].is_some(), "the {kind} light casts");
        let on_gl = render(&gl, data.clone());
        let on_vulkan = render(&vulkan, data.clone());
        let (mean, _) = common::flip_mean(&on_vulkan, &on_gl);
        // The light does light the frame: without it the floor is darker.
        let mut dark = data;
        if let Light::Spot { intensity, .. } | Light::Point { intensity, .. } = &mut dark.lights[0]
        {
            *intensity = 0.0;
        }
        let unlit = render(&vulkan, dark);
        let (lit, _) = common::flip_mean(&on_vulkan, &unlit);
        assert!(
            lit > 0.05,
            "the {kind} light changes the frame (mean FLIP {lit})"
        );
        assert!(
            mean <= 0.02,
            "a lone {kind} light: GL differs from Vulkan by mean FLIP {mean} (the light's contribution: {lit})"
        );
    }
}

/// wgpu's GL backend (Mesa's llvmpipe through EGL) draws every built-in scene as lavapipe's
/// Vulkan does. Frames are single-sampled on both (4x MSAA resolves to a blank image on this
/// GL, so `Renderer::fit_to_adapter` turns it off there), and what GL cannot run (the lens
/// flare, soft particles) is taken out of both, so that the comparison is of the same frame.
#[test]
fn every_builtin_scene_renders_on_the_gl_backend_as_on_vulkan() {
    let gl = mappa::gpu::GpuContext::new(Some("gl"))
        .expect("wgpu's GL backend (scripts/ensure-deps installs Mesa's EGL and GL)");
    assert_eq!(gl.adapter.get_info().backend, wgpu::Backend::Gl);
    let vulkan = gpu();
    let render = |gpu: &mappa::gpu::GpuContext, data: mappa::scene::SceneData| {
        let t = data.preview_time;
        let mut renderer = Renderer::new(gpu).unwrap();
        let mut scene = renderer.prepare(data).unwrap();
        let img = renderer
            .render_image(&mut scene, t, 320, 192, false)
            .unwrap();
        gpu.check_validation().expect("no validation errors");
        img
    };
    let mut worst = (0.0f32, "");
    for s in BUILTIN_SCENES {
        let mut data = load_builtin(s.name).unwrap();
        let mut msaa = true;
        let missing = Renderer::new(&gl)
            .unwrap()
            .fit_to_adapter(&mut data, &mut msaa);
        assert!(!msaa, "GL frames are single-sampled");
        assert!(missing.len() <= 3, "{}: {missing:?}", s.name);
        let on_gl = render(&gl, data.clone());
        let on_vulkan = render(&vulkan, data);
        let (mean, diff) = common::flip_mean(&on_vulkan, &on_gl);
        let golden = image::open(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join(format!("tests/golden/{}.png", s.name)),
        )
        .unwrap()
        .into_rgba8();
        let (against_golden, _) = common::flip_mean(&golden, &on_gl);
        println!(
            "{}: mean FLIP GL against Vulkan {mean:.4}, against the (4x MSAA) golden {against_golden:.4}",
            s.name
        );
        if mean > 0.02 {
            let dir =
                std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/golden-failures");
            std::fs::create_dir_all(&dir).unwrap();
            on_gl.save(dir.join(format!("{}-gl.png", s.name))).unwrap();
            on_vulkan
                .save(dir.join(format!("{}-vulkan.png", s.name)))
                .unwrap();
            diff.save(dir.join(format!("{}-gl-difference.png", s.name)))
                .unwrap();
        }
        if mean > worst.0 {
            worst = (mean, s.name);
        }
    }
    assert!(
        worst.0 <= 0.02,
        "{}: GL differs from Vulkan by mean FLIP {}",
        worst.1,
        worst.0
    );
}
