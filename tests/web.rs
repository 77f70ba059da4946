//! mappa in a real browser: headless Chromium (WebGPU on SwiftShader, on the CPU) loads the
//! page built by `scripts/web` for every built-in scene in its deterministic mode (fixed
//! time and size, one frame), the page posts its pixels back to the server that served it,
//! and they must match the native render (lavapipe) of the same scene at the same time.
//! Console errors, WebGPU validation errors and blank images fail.

mod common;

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use base64::Engine as _;
use mappa::gpu::RgbaImage;

const SIZE: (u32, u32) = (320, 240);
const TIME: f32 = 1.0;
/// Mean FLIP between the browser's frame and the native one, measured over every built-in
/// scene (largest seen: see the test's output and BENCHMARKS.md) with room for rounding.
const MAX_MEAN_FLIP: f32 = 0.05;

fn dist() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dist = root.join("target/web/dist");
    if !dist.join("mappa_web_bg.wasm").exists() {
        let status = Command::new(root.join("scripts/web"))
            .status()
            .expect("scripts/web runs");
        assert!(status.success(), "scripts/web failed");
    }
    dist
}

/// What the pages posted, by request path (`/report/pixels?scene=…`).
type Reports = Arc<Mutex<HashMap<String, String>>>;

/// A static file server for `dist` that also takes the pages' reports.
fn serve(dist: PathBuf) -> (u16, Reports) {
    serve_with(dist, None)
}

/// [`serve`], with the files of `user` under `/user/` (scene files a test hands the page).
fn serve_with(dist: PathBuf, user: Option<PathBuf>) -> (u16, Reports) {
    let listener = TcpListener::bind("127.0.0.1:0").expect("a local port");
    let port = listener.local_addr().expect("address").port();
    let reports: Reports = Arc::default();
    let sink = reports.clone();
    std::thread::spawn(move || {
        for stream in listener.incoming().flatten() {
            let (dist, user) = (dist.clone(), user.clone());
            let sink = sink.clone();
            std::thread::spawn(move || answer(stream, &dist, user.as_deref(), &sink));
        }
    });
    (port, reports)
}

fn answer(stream: TcpStream, dist: &Path, user: Option<&Path>, reports: &Reports) {
    let mut reader = BufReader::new(stream);
    let mut line = String::new();
    if reader.read_line(&mut line).is_err() {
        return;
    }
    let mut parts = line.split_whitespace();
    let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or("/"));
    let mut length = 0usize;
    loop {
        let mut header = String::new();
        if reader.read_line(&mut header).is_err() || header.trim().is_empty() {
            break;
        }
        if let Some(v) = header.to_ascii_lowercase().strip_prefix("content-length:") {
            length = v.trim().parse().unwrap_or(0);
        }
    }
    let mut body = vec![0; length];
    let _ = reader.read_exact(&mut body);
    let mut stream = reader.into_inner();
    let (status, kind, content) = if method == "POST" {
        reports.lock().unwrap().insert(
            target.to_string(),
            String::from_utf8_lossy(&body).into_owned(),
        );
        ("200 OK", "text/plain", Vec::new())
    } else {
        let path = target.split('?').next().unwrap_or("/");
        let name = if path == "/" {
            "index.html"
        } else {
            path.trim_start_matches('/')
        };
        let file = match (name.strip_prefix("user/"), user) {
            (Some(rest), Some(dir)) => dir.join(rest),
            _ => dist.join(name),
        };
        match std::fs::read(file) {
            Ok(bytes) if !name.contains("..") => {
                let kind = match name.rsplit('.').next() {
                    Some("wasm") => "application/wasm",
                    Some("js") => "text/javascript",
                    Some("html") => "text/html; charset=utf-8",
                    _ => "application/octet-stream",
                };
                ("200 OK", kind, bytes)
            }
            _ => ("404 Not Found", "text/plain", b"not found".to_vec()),
        }
    };
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        content.len()
    );
    let _ = stream.write_all(head.as_bytes());
    let _ = stream.write_all(&content);
}

/// A headless Chromium with its own profile folder; killed (and the folder removed) on drop.
struct Browser {
    child: Child,
    _profile: tempfile::TempDir,
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn chromium(url: &str) -> Browser {
    let profile = tempfile::tempdir().expect("a profile folder");
    let child = Command::new("chromium")
        .args([
            "--headless=new",
            "--enable-unsafe-webgpu",
            "--no-sandbox",
            "--no-first-run",
            "--disable-extensions",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(url)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("chromium starts (scripts/ensure-deps installs it)");
    Browser {
        child,
        _profile: profile,
    }
}

/// The page's outcome for `query`: its pixels and the milliseconds from navigation to them.
fn page_frame(port: u16, reports: &Reports, query: &str) -> Result<(RgbaImage, f64), String> {
    page_report(port, reports, query).map(|(img, ms, _)| (img, ms))
}

/// [`page_frame`] with the page's frame timings ("median,p95" ms, with `&frames=N`).
fn page_report(
    port: u16,
    reports: &Reports,
    query: &str,
) -> Result<(RgbaImage, f64, String), String> {
    let url = format!("http://127.0.0.1:{port}/?{query}&report");
    let _browser = chromium(&url);
    let key = |kind: &str| format!("/report/{kind}?{query}&report");
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(180) {
        std::thread::sleep(Duration::from_millis(100));
        let r = reports.lock().unwrap();
        for kind in ["error", "console"] {
            if let Some(text) = r.get(&key(kind)) {
                return Err(format!("{query}: the page reported a {kind} error: {text}"));
            }
        }
        if let Some(text) = r.get(&key("pixels")) {
            let (head, url) = text.split_once('\n').ok_or("a malformed report")?;
            let (ms, frames) = head.split_once(' ').unwrap_or((head, ""));
            let b64 = url
                .strip_prefix("data:image/png;base64,")
                .ok_or("not a PNG data URL")?;
            let png = base64::engine::general_purpose::STANDARD
                .decode(b64.trim())
                .map_err(|e| e.to_string())?;
            let img = image::load_from_memory(&png)
                .map_err(|e| e.to_string())?
                .into_rgba8();
            return Ok((img, ms.parse().unwrap_or(f64::NAN), frames.to_string()));
        }
    }
    Err(format!("{query}: no report within 180 s"))
}

fn native(scene: &str) -> RgbaImage {
    let data = mappa::scenes::load_builtin(scene).expect("a built-in scene");
    common::render(data, TIME, SIZE.0, SIZE.1, true)
}

#[test]
fn every_builtin_scene_in_the_browser_matches_its_native_render() {
    let (port, reports) = serve(dist());
    let mut failures = Vec::new();
    let mut worst = (0.0f32, String::new());
    for s in mappa::scenes::BUILTIN_SCENES {
        let query = format!(
            "scene={}&time={TIME}&size={}x{}&still",
            s.name, SIZE.0, SIZE.1
        );
        let (web, ms) = match page_frame(port, &reports, &query) {
            Ok(r) => r,
            Err(e) => {
                failures.push(e);
                continue;
            }
        };
        let first = *web.get_pixel(0, 0);
        if web.pixels().all(|p| *p == first) {
            failures.push(format!("{}: the browser's frame is one colour", s.name));
            continue;
        }
        let (mean, _) = common::flip_mean(&native(s.name), &web);
        // The browser's frames, to look at (target/web-frames/).
        let frames = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/web-frames");
        if std::fs::create_dir_all(&frames).is_ok() {
            web.save(frames.join(format!("{}.png", s.name))).ok();
        }
        eprintln!(
            "{:<22} FLIP {mean:.4}, first frame after {ms:.0} ms",
            s.name
        );
        if mean > worst.0 {
            worst = (mean, s.name.to_string());
        }
        if mean > MAX_MEAN_FLIP {
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/web-failures");
            std::fs::create_dir_all(&dir).ok();
            web.save(dir.join(format!("{}-browser.png", s.name))).ok();
            native(s.name)
                .save(dir.join(format!("{}-native.png", s.name)))
                .ok();
            failures.push(format!("{}: mean FLIP {mean:.4} > {MAX_MEAN_FLIP}", s.name));
        }
    }
    eprintln!("largest mean FLIP: {:.4} ({})", worst.0, worst.1);
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn switching_a_technique_off_through_the_page_changes_the_frame() {
    let (port, reports) = serve(dist());
    let base = format!("scene=mirror&time={TIME}&size={}x{}&still", SIZE.0, SIZE.1);
    let (on, _) = page_frame(port, &reports, &base).expect("the mirror scene");
    let (off, _) = page_frame(port, &reports, &format!("{base}&off=mirrors")).expect("mirror off");
    let differing = on
        .pixels()
        .zip(off.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(differing > 500, "only {differing} pixels changed");
    // And it is the native scene with the same switch off.
    let data = mappa::scenes::load_builtin("mirror").unwrap();
    let mut c = mappa::viewer::controls::Controls::default();
    c.set(mappa::viewer::controls::switch("mirrors").unwrap(), false);
    let native_off = common::render(
        mappa::viewer::controls::apply(&data, &c),
        TIME,
        SIZE.0,
        SIZE.1,
        true,
    );
    let (mean, _) = common::flip_mean(&native_off, &off);
    assert!(mean < MAX_MEAN_FLIP, "mirror off: FLIP {mean}");
}

/// Figures for BENCHMARKS.md (not a check: no timed assertions): frame times of `basics`,
/// `fire` and `mirror` at 800×600 in headless Chromium. Run with
/// `cargo test --release --test web -- --ignored --nocapture`, beside
/// `mappa bench basics fire mirror --msaa` for lavapipe in the same session.
#[test]
#[ignore]
fn browser_frame_times() {
    let (port, reports) = serve(dist());
    for scene in ["basics", "fire", "mirror"] {
        let still = format!("scene={scene}&time=1&size=800x600&still");
        let (_, first) = page_frame(port, &reports, &still).expect("a frame");
        let timed = format!("{still}&frames=30");
        let (_, _, frames) = page_report(port, &reports, &timed).expect("a report");
        eprintln!(
            "{scene:<8} 800x600 4x MSAA: median,p95 = {frames} ms; \
             page load to first pixels {first:.0} ms"
        );
    }
}

/// A scene file with an error, given to the page by URL, gives the command line's message
/// (file:line:column and what was expected); a scene naming an asset it was not given with
/// is refused; a good one renders as natively.
#[test]
fn scene_files_given_to_the_page_get_the_command_line_s_checks() {
    let dir = tempfile::tempdir().unwrap();
    let bad = "[scene]\ntitle = \"bad\"\n\n[camera]\nfov_y = 500\n";
    let outside = "[textures.t]\npath = \"../secret.png\"\n";
    let good = "[scene]\ntitle = \"user scene\"\nbackground = [0.1, 0.2, 0.3]\n\n\
                [materials.m]\nbase_color = [0.9, 0.3, 0.2, 1.0]\n\n\
                [[objects]]\nmesh = { kind = \"sphere\", radius = 1.0 }\nmaterial = \"m\"\n\n\
                [[lights]]\nkind = \"directional\"\ndirection = [-1.0, -1.0, -1.0]\n";
    for (name, text) in [
        ("bad.toml", bad),
        ("outside.toml", outside),
        ("good.toml", good),
    ] {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    let (port, reports) = serve_with(dist(), Some(dir.path().to_path_buf()));
    let size = format!("size={}x{}&still", SIZE.0, SIZE.1);
    // The command line's message for the same file.
    let cli = Command::new(env!("CARGO_BIN_EXE_mappa"))
        .args(["render", "bad.toml", "-o", "x.png"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let cli = String::from_utf8_lossy(&cli.stderr).into_owned();
    let cli = cli
        .trim()
        .strip_prefix("error: ")
        .unwrap_or(&cli)
        .to_string();
    let err = page_frame(port, &reports, &format!("src=user/bad.toml&{size}")).unwrap_err();
    assert!(cli.starts_with("bad.toml:5:"), "{cli}");
    assert!(err.ends_with(&cli), "browser: {err}\ncli: {cli}");
    let err = page_frame(port, &reports, &format!("src=user/outside.toml&{size}")).unwrap_err();
    assert!(
        err.contains("is not among the files given with the scene"),
        "{err}"
    );
    let query = format!("src=user/good.toml&time=0&{size}");
    let (web, _) = page_frame(port, &reports, &query).expect("the good scene");
    let native = common::render(common::scene_from_toml(good), 0.0, SIZE.0, SIZE.1, true);
    let (mean, _) = common::flip_mean(&native, &web);
    assert!(mean < MAX_MEAN_FLIP, "good.toml: FLIP {mean}");
}

/// Dragging the page's camera (`&orbit=DX,DY`, the drag a mouse or a finger gives) turns the
/// view as the viewer's orbit camera does for the same drag natively.
#[test]
fn the_page_s_orbit_camera_is_the_viewer_s() {
    let (port, reports) = serve(dist());
    let base = format!("scene=basics&time={TIME}&size={}x{}&still", SIZE.0, SIZE.1);
    let (still, _) = page_frame(port, &reports, &base).expect("basics");
    let (turned, _) =
        page_frame(port, &reports, &format!("{base}&orbit=80,-30")).expect("basics, turned");
    let differing = still
        .pixels()
        .zip(turned.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(differing > 5000, "the drag changed only {differing} pixels");
    let mut data = mappa::scenes::load_builtin("basics").unwrap();
    let camera = data.camera_at(TIME);
    let floor = mappa::viewer::session::has_floor_below(&data, camera.target);
    let mut cam = mappa::viewer::session::ViewCamera::from(camera, floor);
    cam.orbit(80.0, -30.0);
    (data.camera, data.camera_orbit_speed) = (cam.camera, 0.0);
    let native = common::render(data, TIME, SIZE.0, SIZE.1, true);
    let (mean, _) = common::flip_mean(&native, &turned);
    assert!(mean < MAX_MEAN_FLIP, "turned basics: FLIP {mean}");
}

/// The viewer's egui panel in the page: a click on its "planar mirrors" checkbox (where
/// the panel's layout puts it, as a mouse would click it) switches the mirror off, and the
/// view beside the panel is then the native render with the same switch off.
#[test]
fn a_click_on_the_page_s_panel_switches_a_technique_off() {
    let (port, reports) = serve(dist());
    let (w, h) = (800, 600);
    let base = format!("scene=mirror&time={TIME}&size={w}x{h}&still&panel");
    let (on, _) = page_frame(port, &reports, &base).expect("the page with its panel");
    let (off, _) = page_frame(port, &reports, &format!("{base}&click=15,47")).expect("clicked");
    // The view beside the panel (250 px wide, with a margin).
    let view = |img: &RgbaImage| image::imageops::crop_imm(img, 260, 0, w - 260, h).to_image();
    let native = |switch_off: bool| {
        let data = mappa::scenes::load_builtin("mirror").unwrap();
        let mut c = mappa::viewer::controls::Controls::default();
        if switch_off {
            c.set(mappa::viewer::controls::switch("mirrors").unwrap(), false);
        }
        view(&common::render(
            mappa::viewer::controls::apply(&data, &c),
            TIME,
            w,
            h,
            true,
        ))
    };
    let differing = view(&on)
        .pixels()
        .zip(view(&off).pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        differing > 10_000,
        "the click changed only {differing} pixels"
    );
    for (page, switched_off) in [(&on, false), (&off, true)] {
        let (mean, _) = common::flip_mean(&native(switched_off), &view(page));
        assert!(
            mean < MAX_MEAN_FLIP,
            "mirror off = {switched_off}: FLIP {mean} against the native view"
        );
    }
}
