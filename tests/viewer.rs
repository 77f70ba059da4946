//! The interactive viewer: its screenshot under Xvfb against the headless render, the panel's
//! technique toggles (the same `controls::apply` the panel calls), live reload.

mod common;

use std::path::Path;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use mappa::viewer::controls::{Controls, apply, switch};
use mappa::viewer::reload::{Reload, SceneWatcher};

/// An Xvfb server on a display number it picks itself (`-displayfd`), stopped on drop. It
/// holds the process's one window turn while it lives: two viewers on lavapipe and two cores
/// starve each other (each renders every frame on the CPU), so the window tests take turns.
///
/// Xvfb chooses the number because it knows which are free: it skips the displays of live
/// servers and takes over the lock of a dead one. The test's own scan of `/tmp/.X*-lock`
/// could not tell a dead server's lock from a live one, so the locks that killed servers left
/// behind used up `:90..:140` on a machine that runs the suite again and again.
struct Xvfb {
    child: Child,
    display: String,
    _turn: std::sync::MutexGuard<'static, ()>,
}

impl Xvfb {
    fn start() -> Xvfb {
        use std::io::BufRead;
        static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
        let mut child = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1280x800x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("Xvfb is not installed: scripts/test installs it (apt-get install -y xvfb)");
        // Xvfb writes the display's number once it accepts clients. A thread reads it, so a
        // server that never starts fails the test after 10 s instead of hanging it, and then
        // drains the pipe until the server exits.
        let stdout = child.stdout.take().expect("Xvfb's stdout is piped");
        let (number_tx, number_rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut reader = std::io::BufReader::new(stdout);
            let mut line = String::new();
            let _ = reader.read_line(&mut line);
            let _ = number_tx.send(line);
            let _ = std::io::copy(&mut reader, &mut std::io::sink());
        });
        let line = number_rx
            .recv_timeout(Duration::from_secs(10))
            .unwrap_or_default();
        let Ok(number) = line.trim().parse::<u32>() else {
            let _ = child.kill();
            let _ = child.wait();
            panic!("Xvfb did not report a display number within 10 s (it printed {line:?})");
        };
        Xvfb {
            child,
            display: format!(":{number}"),
            _turn: turn,
        }
    }
}

impl Drop for Xvfb {
    /// Stops the server with SIGTERM, so it removes its lock file and socket, and kills it
    /// only if it is still running 5 s later.
    fn drop(&mut self) {
        // SAFETY: `kill` has no memory effects; the pid is this test's own child, not yet
        // reaped (so not reused).
        unsafe {
            libc::kill(self.child.id() as libc::pid_t, libc::SIGTERM);
        }
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(5) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
fn the_viewer_screenshot_matches_the_headless_render() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("view.png");
    let out = Command::new(env!("CARGO_BIN_EXE_mappa"))
        .args([
            "view",
            "basics",
            "--size",
            "720x420",
            "--after-frames",
            "10",
            "--screenshot",
        ])
        .arg(&shot)
        .env("DISPLAY", &x.display)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .current_dir(dir.path())
        .output()
        .expect("run mappa view");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "mappa view failed:\n{stderr}");
    let view = image::open(&shot).expect("screenshot written").to_rgba8();
    // "wrote PATH (WxH, t = T s)": render the same scene at the same size and time headless.
    let t: f32 = stderr
        .split("t = ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no time in {stderr:?}"));
    assert!(
        (t - 9.0 / 60.0).abs() < 1e-3,
        "the 10th frame is at 9/60 s, got t = {t}"
    );
    let data = mappa::scenes::load_builtin("basics").unwrap();
    let headless = common::render(data, t, view.width(), view.height(), true);
    let (mean, _) = common::flip_mean(&headless, &view);
    assert!(
        mean < 0.01,
        "viewer and headless frames differ (mean FLIP {mean})"
    );
}

fn render(data: mappa::scene::SceneData) -> mappa::gpu::RgbaImage {
    common::render(data, 0.5, 160, 96, false)
}

fn differing(a: &mappa::gpu::RgbaImage, b: &mappa::gpu::RgbaImage) -> usize {
    a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count()
}

#[test]
fn toggling_a_technique_changes_the_frame_and_toggling_back_restores_it() {
    for (scene, technique) in [
        ("bump-normal-displace", "displacement"),
        ("bump-normal-displace", "bump"),
        ("skybox", "skybox"),
        ("env-cube", "environment-maps"),
        ("mirror", "mirrors"),
        ("billboards", "billboards"),
        ("lens-flare", "lens-flare"),
        ("fire", "particles"),
    ] {
        let base = mappa::scenes::load_builtin(scene).unwrap();
        let technique = switch(technique).expect("a registered switch");
        assert!(technique.present_in(&base), "{scene} has no {technique:?}");
        let mut controls = Controls::default();
        let before = render(apply(&base, &controls));
        controls.set(technique, false);
        let off = render(apply(&base, &controls));
        assert!(
            differing(&before, &off) > 50,
            "{scene}: switching {technique:?} off changed nothing"
        );
        controls.set(technique, true);
        let again = render(apply(&base, &controls));
        assert_eq!(
            differing(&before, &again),
            0,
            "{scene}: {technique:?} back on"
        );
    }
}

#[test]
fn panel_parameters_change_the_frame() {
    let base = mappa::scenes::load_builtin("bump-normal-displace").unwrap();
    let before = render(apply(&base, &Controls::default()));
    let stronger = Controls {
        bump_strength: 3.0,
        displacement_scale: 2.0,
        ..Controls::default()
    };
    assert!(differing(&before, &render(apply(&base, &stronger))) > 50);
}

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
    // Make sure the modification time moves even on coarse-grained file systems.
    let later = std::time::SystemTime::now() + Duration::from_secs(1);
    let file = std::fs::File::options().write(true).open(path).unwrap();
    file.set_modified(later).unwrap();
}

#[test]
fn live_reload_keeps_the_last_good_scene_and_reports_a_bad_edit() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.toml");
    write(&path, "[scene]\ntitle = \"one\"\n");
    let mut watcher = SceneWatcher::new(&path, false);
    assert!(matches!(watcher.poll(), Reload::Unchanged));
    let mut shown = watcher.load().unwrap();
    assert_eq!(shown.title, "one");

    write(
        &path,
        "[scene]\ntitle = \"two\"\n[camera]\nfov_y = \"wide\"\n",
    );
    match watcher.poll() {
        Reload::Failed(e) => {
            let m = e.to_string();
            assert!(m.contains("scene.toml:4") && m.contains("fov_y"), "{m}");
        }
        other => panic!("a bad edit should fail, got {other:?}"),
    }
    assert_eq!(shown.title, "one", "the last good scene stays");

    write(&path, "[scene]\ntitle = \"three\"\n");
    match watcher.poll() {
        Reload::Loaded(data) => shown = *data,
        other => panic!("a good edit should load, got {other:?}"),
    }
    assert_eq!(shown.title, "three");
    assert!(matches!(watcher.poll(), Reload::Unchanged));
}

fn render_debug(
    data: mappa::scene::SceneData,
    view: mappa::render::DebugView,
    t: f32,
) -> mappa::gpu::RgbaImage {
    common::render_view(data, view, t, 96, 96)
}

fn linear(p: &image::Rgba<u8>) -> [f32; 3] {
    [p[0], p[1], p[2]].map(|c| mappa::assets::srgb_to_linear(c as f32 / 255.0))
}

#[test]
fn debug_views_show_normals_and_cube_faces_of_a_sphere() {
    use mappa::render::DebugView;
    let mut data = mappa::scene::SceneData::empty("sphere");
    data.camera.position = glam::Vec3::new(0.0, 0.0, 3.0);
    data.camera.target = glam::Vec3::ZERO;
    data.push_object(
        "ball",
        mappa::assets::Mesh::uv_sphere(1.0, 48, 24),
        mappa::scene::MaterialData::default(),
    );
    // Facing the camera at its centre: n = +z → (0.5, 0.5, 1); the reflected ray goes back
    // to the camera, +z → the +z face's colour (blue).
    let normals = render_debug(data.clone(), DebugView::WorldNormals, 0.0);
    let c = linear(normals.get_pixel(48, 48));
    assert!(
        (c[0] - 0.5).abs() < 0.05 && (c[1] - 0.5).abs() < 0.05 && c[2] > 0.95,
        "{c:?}"
    );
    // Just inside the top of the silhouette the normal points up: green dominates.
    let bg = *normals.get_pixel(0, 0);
    let edge = (0..48)
        .find(|&y| *normals.get_pixel(48, y) != bg)
        .expect("the ball");
    let top = linear(normals.get_pixel(48, edge + 1));
    assert!(top[1] > 0.85 && top[1] > top[2], "top {top:?}");
    let faces = render_debug(data.clone(), DebugView::CubeFace, 0.0);
    assert_eq!(
        linear(faces.get_pixel(48, 48)).map(|v| (v * 10.0).round()),
        [0.0, 0.0, 10.0]
    );
    let flat = render_debug(data, DebugView::TangentNormals, 0.0);
    let f = linear(flat.get_pixel(48, 48));
    assert!(
        (f[0] - 0.5).abs() < 0.05 && (f[1] - 0.5).abs() < 0.05 && f[2] > 0.95,
        "{f:?}"
    );
}

#[test]
fn the_particle_cell_view_colours_particles_by_grid_cell() {
    use mappa::render::DebugView;
    let data = mappa::scenes::load_builtin("fountain").unwrap();
    let shaded = render_debug(data.clone(), DebugView::None, 1.0);
    let cells = render_debug(data, DebugView::ParticleCells, 1.0);
    assert!(
        differing(&shaded, &cells) > 100,
        "the cell view looks like the shaded one"
    );
    let distinct: std::collections::HashSet<[u8; 3]> = cells
        .pixels()
        .map(|p| [p[0] / 32, p[1] / 32, p[2] / 32])
        .collect();
    assert!(distinct.len() > 20, "only {} colours", distinct.len());
}

/// A still scene (no animation), so the camera a screenshot reports is the user's only.
const STILL_SCENE: &str = r#"
[camera]
position = [0.0, 2.0, 6.0]
target = [0.0, 0.5, 0.0]
[[lights]]
kind = "directional"
direction = [-1.0, -2.0, -1.0]
[materials.red]
base_color = [0.9, 0.2, 0.2, 1.0]
[[objects]]
mesh = { kind = "plane", size = [6.0, 6.0] }
[[objects]]
mesh = { kind = "cube" }
material = "red"
position = [0.0, 0.5, 0.0]
"#;

fn xdotool(display: &str, args: &[&str]) -> String {
    let out = Command::new("xdotool")
        .args(args)
        .env("DISPLAY", display)
        .output()
        .expect("xdotool is not installed: scripts/test installs it (apt-get install -y xdotool)");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn wait_for(what: &str, limit: Duration, mut ready: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ready() {
        assert!(
            start.elapsed() < limit,
            "{what} did not happen in {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// One viewer run in `dir` (fly mode), driven by xdotool: `drive` gets the display.
fn drive_viewer(x: &Xvfb, dir: &Path, drive: impl FnOnce(&str)) -> String {
    let mut child = Command::new(env!("CARGO_BIN_EXE_mappa"))
        .args([
            "view",
            "scene.toml",
            "--fly",
            "--size",
            "900x560",
            "--no-vsync",
        ])
        .current_dir(dir)
        .env("DISPLAY", &x.display)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut window = String::new();
    wait_for("the viewer's window", Duration::from_secs(120), || {
        window = xdotool(&x.display, &["search", "--name", "mappa"]);
        !window.trim().is_empty()
    });
    let id = window.lines().next().unwrap().trim().to_string();
    xdotool(&x.display, &["windowfocus", &id]);
    // Let the first frames (scene upload, pipelines) pass.
    std::thread::sleep(Duration::from_secs(4));
    drive(&x.display);
    let _ = child.kill();
    let out = child.wait_with_output().unwrap();
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The real window: typing in the path box in fly mode moves nothing and saves nothing,
/// and F12 in a second run continues the numbering instead of replacing the first run's
/// screenshots.
#[test]
fn typing_goes_to_the_panel_and_screenshots_are_never_overwritten() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), STILL_SCENE).unwrap();
    let shot = |n: u32| dir.path().join(format!("mappa-{n:04}.png"));
    let key = |display: &str, k: &str| {
        xdotool(display, &["key", k]);
    };
    let log = drive_viewer(&x, dir.path(), |display| {
        xdotool(display, &["mousemove", "600", "300"]);
        key(display, "F12");
        wait_for("mappa-0001.png", Duration::from_secs(60), || {
            shot(1).exists()
        });
        // The path box is the panel's first text field (fixed-width panel).
        // Clicked twice, seconds apart: on a loaded machine a frame can take longer than
        // one press and release, and egui must see the click to give the box the focus.
        for _ in 0..2 {
            xdotool(display, &["mousemove", "100", "79", "click", "1"]);
            std::thread::sleep(Duration::from_secs(2));
        }
        xdotool(display, &["type", "--delay", "120", "wwwwdddd"]);
        key(display, "F12");
        std::thread::sleep(Duration::from_secs(3));
        assert!(!shot(2).exists(), "F12 fired while typing in the path box");
        // Back in the view, F12 saves again.
        xdotool(display, &["mousemove", "600", "400", "click", "1"]);
        std::thread::sleep(Duration::from_secs(1));
        key(display, "F12");
        wait_for("mappa-0002.png", Duration::from_secs(60), || {
            shot(2).exists()
        });
    });
    let eyes: Vec<&str> = log
        .lines()
        .filter(|l| l.starts_with("wrote ./mappa-"))
        .map(|l| l.split("eye at").nth(1).unwrap_or(""))
        .collect();
    assert_eq!(eyes.len(), 2, "{log}");
    assert_eq!(eyes[0], eyes[1], "typing moved the camera:\n{log}");
    let first = [
        std::fs::read(shot(1)).unwrap(),
        std::fs::read(shot(2)).unwrap(),
    ];

    let log = drive_viewer(&x, dir.path(), |display| {
        xdotool(display, &["mousemove", "600", "300"]);
        key(display, "F12");
        wait_for("mappa-0003.png", Duration::from_secs(60), || {
            shot(3).exists()
        });
    });
    assert!(log.contains("wrote ./mappa-0003.png"), "{log}");
    assert_eq!(
        std::fs::read(shot(1)).unwrap(),
        first[0],
        "mappa-0001.png was replaced"
    );
    assert_eq!(
        std::fs::read(shot(2)).unwrap(),
        first[1],
        "mappa-0002.png was replaced"
    );
}

/// Probe mode in the real window: P, then a click on the view's centre (the red cube,
/// which the camera looks at) pins that pixel; the viewer explains it every frame and
/// says so once a pixel on stderr, with the CPU's colour beside the GPU's.
#[test]
fn the_probe_mode_explains_the_clicked_pixel() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), STILL_SCENE).unwrap();
    let log = drive_viewer(&x, dir.path(), |display| {
        xdotool(display, &["mousemove", "600", "300"]);
        xdotool(display, &["key", "p"]);
        std::thread::sleep(Duration::from_secs(2));
        // Clicked twice, seconds apart: egui must see a whole click on a slow frame.
        for _ in 0..2 {
            xdotool(display, &["mousemove", "591", "284", "click", "1"]);
            std::thread::sleep(Duration::from_secs(4));
        }
    });
    let probes: Vec<&str> = log.lines().filter(|l| l.starts_with("probe: ")).collect();
    assert!(!probes.is_empty(), "no pixel was explained:\n{log}");
    for line in probes {
        assert!(
            line.contains("object 1 \"object1\""),
            "not the cube: {line}"
        );
        let steps: u32 = line
            .rsplit(": ")
            .next()
            .and_then(|s| s.split(' ').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no difference in {line}"));
        assert!(steps <= 2, "{line}");
    }
}
