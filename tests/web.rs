//! mappa in a real browser: headless Chromium (WebGPU on SwiftShader, on the CPU) loads the
//! page built by `scripts/web`. In its still mode (fixed time and size, one frame) every
//! built-in scene must match the native render (lavapipe) of the same scene at the same
//! time. The live page (the canvas presented each animation frame, the panel, the split
//! view) is driven through the DevTools protocol with the browser's own input events, and
//! what it draws and what the browser shows must again be the native renders. The pages
//! post their pixels back to the server that served them; console errors, WebGPU
//! validation errors, a lost device and blank images fail.

mod common;

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use base64::Engine as _;
use mappa::gpu::RgbaImage;

const SIZE: (u32, u32) = (320, 240);
const TIME: f32 = 1.0;
/// Mean FLIP between the browser's frame and the native one, measured over every built-in
/// scene (largest seen: see the test's output and BENCHMARKS.md) with room for rounding.
const MAX_MEAN_FLIP: f32 = 0.05;

fn dist() -> PathBuf {
    // One build for all the tests that want it (in parallel each would start its own).
    static BUILD: Mutex<()> = Mutex::new(());
    let _built_once = BUILD.lock().unwrap_or_else(|e| e.into_inner());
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
/// It holds the process's one browser turn ([`browser_turn`]) while it lives.
struct Browser {
    child: Child,
    _profile: tempfile::TempDir,
    _turn: MutexGuard<'static, ()>,
}

/// One browser at a time: the tests of this file run in parallel, and two SwiftShader
/// Chromiums on two cores starve each other's pages past any deadline (a clean-clone run
/// once waited 180 s for a state the same test reaches in 37 s alone). A test waits here for
/// its turn, then for its page's states.
fn browser_turn() -> MutexGuard<'static, ()> {
    static TURN: Mutex<()> = Mutex::new(());
    TURN.lock().unwrap_or_else(|e| e.into_inner())
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// How Chromium runs here: headless, with WebGPU on SwiftShader's Vulkan. The flags from
/// `--use-angle` on put the compositor on SwiftShader too (ANGLE on SwiftShader, Vulkan
/// compositing), so a WebGPU canvas can be presented: without them Chromium 156 finds no
/// shared-image backing for the canvas's swap chain and destroys the device at its first
/// present.
const CHROMIUM_FLAGS: &[&str] = &[
    "--headless=new",
    "--enable-unsafe-webgpu",
    "--no-sandbox",
    "--no-first-run",
    "--disable-extensions",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
    "--enable-gpu",
    "--enable-features=Vulkan",
    "--use-vulkan=swiftshader",
];

fn chromium(url: &str) -> Browser {
    let turn = browser_turn();
    let profile = tempfile::tempdir().expect("a profile folder");
    let child = Command::new("chromium")
        .args(CHROMIUM_FLAGS)
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(url)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("chromium starts (scripts/ensure-deps installs it)");
    Browser {
        child,
        _profile: profile,
        _turn: turn,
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
    let changed = differing(&on, &off);
    assert!(changed > 500, "only {changed} pixels changed");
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
/// `fire` and `mirror` at 800×600 in headless Chromium, offscreen and on the live page. Run with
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
        // The live page: its canvas with the panel, presented each animation frame, over
        // ten seconds of real time (its once-a-second report included; the scene's own
        // clock runs slower where the page holds particle steps back).
        let live = format!("scene={scene}&time=1&size=800x600");
        let _page = DevTools::open(&format!("http://127.0.0.1:{port}/?{live}&report"));
        let a = live_report(&reports, &live, "a frame", |r| r.frames() > 0);
        let since = std::time::Instant::now();
        let b = live_report(&reports, &live, "ten seconds", |_| {
            since.elapsed().as_secs_f32() > 10.0
        });
        let wall = since.elapsed().as_secs_f32();
        let t = |r: &LiveReport| r.get("t").parse::<f32>().expect("t=");
        let frames = (b.frames() - a.frames()).max(1) as f32;
        eprintln!(
            "{scene:<8} live page 800x600 with its panel: {:.0} ms a frame ({frames} frames \
             in {wall:.1} s; scene time {:.2} s)",
            1000.0 * wall / frames,
            t(&b) - t(&a)
        );
    }
}

/// Issue 28's browser figure: the `pbr` scene's frame in headless Chromium against the same
/// scene with `off=pbr` (every material through its Blinn-Phong stand-in, as
/// `mappa bench pbr` pairs them), the two alternated round by round so the machine's
/// drift reaches both (five rounds). Run with `cargo test --test web -- --ignored
/// --nocapture browser_pbr_frame` after `scripts/web`.
#[test]
#[ignore]
fn browser_pbr_frame_against_phong() {
    let (port, reports) = serve(dist());
    let median = |r: &str| -> f64 {
        r.split(',')
            .next()
            .and_then(|m| m.trim().parse().ok())
            .expect("median ms")
    };
    let mut ratios = Vec::new();
    for round in 0..5 {
        let mut ms = [0.0; 2];
        for (k, extra) in ["", "&off=pbr"].iter().enumerate() {
            // The round in the query too: reports are kept by their query.
            let query =
                format!("scene=pbr&time=1&size=800x600&still&frames=30{extra}&round={round}");
            let (_, _, frames) = page_report(port, &reports, &query).expect("a report");
            ms[k] = median(&frames);
        }
        eprintln!(
            "round {round}: pbr {:.1} ms, pbr off (Blinn-Phong) {:.1} ms: {:.3}x",
            ms[0],
            ms[1],
            ms[0] / ms[1]
        );
        ratios.push(ms[0] / ms[1]);
    }
    ratios.sort_by(f64::total_cmp);
    eprintln!(
        "pbr / Blinn-Phong in the page, median of 5 rounds: {:.3}x (from {:.3}x to {:.3}x)",
        ratios[2], ratios[0], ratios[4]
    );
}

/// The live `fire` page (its canvas and panel, each animation frame) never lets one frame
/// simulate more than `MAX_STEPS_PER_FRAME` particle steps: over its reports the scene's
/// clock advances at most that many steps a frame drawn, however slow the frames are (on
/// SwiftShader about a second each, which without the cap simulated 60 steps a frame).
#[test]
fn the_live_page_caps_the_particle_steps_of_a_frame() {
    let (port, reports) = serve(dist());
    let live = format!("scene=fire&time=1&size={}x{}", SIZE.0, SIZE.1);
    let _page = DevTools::open(&format!("http://127.0.0.1:{port}/?{live}&report"));
    let t = |r: &LiveReport| r.get("frame_t").parse::<f32>().expect("frame_t=");
    let a = live_report(&reports, &live, "a frame", |r| r.frames() > 0);
    let b = live_report(&reports, &live, "ten more frames", |r| {
        r.frames() >= a.frames() + 10
    });
    let data = mappa::scenes::load_builtin("fire").unwrap();
    let max = mappa::viewer::session::max_frame_advance(&data).expect("fire has particles");
    let frames = (b.frames() - a.frames()) as f32;
    // frame_t: the time the last frame drawn was drawn at.
    assert!(
        t(&b) - t(&a) <= frames * max + 1e-3,
        "{} s of scene time over {frames} frames (at most {max} s a frame)",
        t(&b) - t(&a)
    );
}

/// Probe mode in the page: P, then a click on the view's centre pins that pixel; the page
/// maps the probe's readback asynchronously and explains it, and its report names what
/// covers the pixel (the object `mappa explain` finds there natively) and how far the CPU's
/// colour is from the GPU's.
#[test]
fn the_page_s_probe_mode_explains_the_clicked_pixel() {
    let (port, reports) = serve(dist());
    let query = format!("scene=basics&time={TIME}&paused&size=800x600");
    let mut page = DevTools::open(&format!("http://127.0.0.1:{port}/?{query}&report"));
    let first = live_report(&reports, &query, "a frame", |r| r.frames() > 0);
    assert_eq!(first.get("probe"), "none");
    page.key("KeyP", "p", 80);
    let on = live_report(&reports, &query, "two frames after P", |r| {
        r.frames() >= first.frames() + 2
    });
    page.click(on.side_centre(0));
    let explained = live_report(&reports, &query, "an explained pixel", |r| {
        r.get("probe") != "none"
    });
    let token = explained.get("probe").to_string();
    // What a person sees: the marker, the vectors and the panel's explanation.
    let frames = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/web-frames");
    if std::fs::create_dir_all(&frames).is_ok() {
        page.screenshot().save(frames.join("probe-page.png")).ok();
    }
    let (what, steps, _) = probe_token(&token);
    assert!(
        steps <= 2,
        "the page's CPU and GPU colours differ by {steps}: {token}"
    );
    // The same pixel natively (the side's centre at its size).
    let (_, size) = explained.sides()[0];
    let data = mappa::scenes::load_builtin("basics").unwrap();
    let gpu = common::gpu();
    let mut renderer = mappa::render::Renderer::new(&gpu).unwrap();
    let mut scene = renderer.prepare(data).unwrap();
    let native = mappa::explain::explain(
        &mut renderer,
        &mut scene,
        TIME,
        size,
        (size.0 / 2, size.1 / 2),
    )
    .unwrap();
    let expected = match native.covered {
        mappa::explain::Covered::Surface { object, .. } => format!("object{object}"),
        other => panic!("natively the centre is {other:?}"),
    };
    assert_eq!(what, expected, "page {token}, natively:\n{native}");
}

/// A probe's report token `WHAT:STEPS:FRAGMENTS` (`ViewProbe::report_token`): what covers
/// the pixel, the CPU's colour's steps from the GPU's, the particle fragments blended.
fn probe_token(token: &str) -> (&str, u32, usize) {
    let mut parts = token.split(':');
    let what = parts.next().expect("WHAT");
    let steps = parts.next().and_then(|s| s.parse().ok()).expect("STEPS");
    let fragments = parts
        .next()
        .and_then(|s| s.parse().ok())
        .expect("FRAGMENTS");
    (what, steps, fragments)
}

/// The page reads the particles' slots back with its probe, as `mappa explain` does: at a
/// pixel of `fire` where natively particle fragments are blended, the page's explanation
/// blends them too, and its colour is the GPU's within what the native test allows there.
#[test]
fn the_page_s_probe_explains_the_particles_at_the_pixel() {
    let (port, reports) = serve(dist());
    let query = format!("scene=fire&time={TIME}&paused&size=800x600");
    let mut page = DevTools::open(&format!("http://127.0.0.1:{port}/?{query}&report"));
    let first = live_report(&reports, &query, "a frame", |r| r.frames() > 0);
    let (rect, size) = first.sides()[0];
    // Natively, at the side's size: the pixel nearest the centre with the most fragments.
    let data = mappa::scenes::load_builtin("fire").unwrap();
    let gpu = common::gpu();
    let mut renderer = mappa::render::Renderer::new(&gpu).unwrap();
    let mut scene = renderer.prepare(data).unwrap();
    let pixels: Vec<(u32, u32)> = (1..8)
        .flat_map(|j| (1..8).map(move |i| (size.0 * i / 8, size.1 * j / 8)))
        .collect();
    let native =
        mappa::explain::explain_pixels(&mut renderer, &mut scene, TIME, size, &pixels).unwrap();
    let best = native
        .iter()
        .filter(|e| e.particle_fragments >= 4)
        .min_by_key(|e| {
            let (dx, dy) = (
                e.pixel.0.abs_diff(size.0 / 2),
                e.pixel.1.abs_diff(size.1 / 2),
            );
            dx * dx + dy * dy
        })
        .expect("a pixel of fire with particles natively");
    page.key("KeyP", "p", 80);
    let on = live_report(&reports, &query, "two frames after P", |r| {
        r.frames() >= first.frames() + 2
    });
    // The pixel's centre on the canvas (the side's rectangle holds its `size` pixels).
    let (cx, cy) = on.canvas_at();
    page.click((
        cx + rect.0 + (best.pixel.0 as f32 + 0.5) * rect.2 / size.0 as f32,
        cy + rect.1 + (best.pixel.1 as f32 + 0.5) * rect.3 / size.1 as f32,
    ));
    let explained = live_report(&reports, &query, "an explained pixel", |r| {
        r.get("probe") != "none"
    });
    let token = explained.get("probe").to_string();
    let frames = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/web-frames");
    if std::fs::create_dir_all(&frames).is_ok() {
        page.screenshot()
            .save(frames.join("probe-fire-page.png"))
            .ok();
    }
    let (_, steps, fragments) = probe_token(&token);
    eprintln!(
        "fire at {:?}: the page {token}; natively {} fragments, {} steps",
        best.pixel,
        best.particle_fragments,
        best.difference()
    );
    assert!(
        fragments > 0,
        "the page blends no particle at {:?} (natively {}): {token}",
        best.pixel,
        best.particle_fragments
    );
    assert!(
        steps <= 8,
        "the page's CPU and GPU colours differ by {steps}: {token}\nnatively:\n{best}"
    );
}

/// Writes `bad.toml` (an out-of-range field on line 5) and `outside.toml` (a texture path
/// leaving the folder) into `dir`; returns the command line's message for `bad.toml`.
fn bad_scene_files(dir: &Path) -> String {
    let bad = "[scene]\ntitle = \"bad\"\n\n[camera]\nfov_y = 500\n";
    let outside = "[textures.t]\npath = \"../secret.png\"\n";
    std::fs::write(dir.join("bad.toml"), bad).unwrap();
    std::fs::write(dir.join("outside.toml"), outside).unwrap();
    let cli = Command::new(env!("CARGO_BIN_EXE_mappa"))
        .args(["render", "bad.toml", "-o", "x.png"])
        .current_dir(dir)
        .output()
        .unwrap();
    let cli = String::from_utf8_lossy(&cli.stderr).into_owned();
    let cli = cli
        .trim()
        .strip_prefix("error: ")
        .unwrap_or(&cli)
        .to_string();
    assert!(cli.starts_with("bad.toml:5:"), "{cli}");
    cli
}

/// A scene file with an error, given to the page by URL, gives the command line's message
/// (file:line:column and what was expected); a scene naming an asset it was not given with
/// is refused; a good one renders as natively.
#[test]
fn scene_files_given_to_the_page_get_the_command_line_s_checks() {
    let dir = tempfile::tempdir().unwrap();
    let good = "[scene]\ntitle = \"user scene\"\nbackground = [0.1, 0.2, 0.3]\n\n\
                [materials.m]\nbase_color = [0.9, 0.3, 0.2, 1.0]\n\n\
                [[objects]]\nmesh = { kind = \"sphere\", radius = 1.0 }\nmaterial = \"m\"\n\n\
                [[lights]]\nkind = \"directional\"\ndirection = [-1.0, -1.0, -1.0]\n";
    std::fs::write(dir.path().join("good.toml"), good).unwrap();
    let cli = bad_scene_files(dir.path());
    let (port, reports) = serve_with(dist(), Some(dir.path().to_path_buf()));
    let size = format!("size={}x{}&still", SIZE.0, SIZE.1);
    let err = page_frame(port, &reports, &format!("src=user/bad.toml&{size}")).unwrap_err();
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
    let changed = differing(&still, &turned);
    assert!(changed > 5000, "the drag changed only {changed} pixels");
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

/// Chromium driven through the DevTools protocol (over its WebSocket), as Puppeteer drives
/// it: the page gets the browser's own input events (trusted pointer, wheel and key events,
/// a file chosen in the file input) and the screenshot is the composited page, what a
/// person sees.
struct DevTools {
    socket: tungstenite::WebSocket<TcpStream>,
    next_id: u64,
    session: String,
    _browser: Browser,
}

impl DevTools {
    /// A headless Chromium showing `url` in a 1200×800 page at one device pixel per CSS
    /// pixel.
    fn open(url: &str) -> DevTools {
        let turn = browser_turn();
        let profile = tempfile::tempdir().expect("a profile folder");
        let child = Command::new("chromium")
            .args(CHROMIUM_FLAGS)
            .arg("--remote-debugging-port=0")
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromium starts (scripts/ensure-deps installs it)");
        let browser = Browser {
            child,
            _profile: profile,
            _turn: turn,
        };
        // Chromium writes its port and the browser's WebSocket path once it listens.
        let port_file = browser._profile.path().join("DevToolsActivePort");
        let start = Instant::now();
        let (port, path) = loop {
            let text = std::fs::read_to_string(&port_file).unwrap_or_default();
            let mut lines = text.lines();
            if let (Some(port), Some(path)) = (lines.next(), lines.next()) {
                break (port.to_string(), path.to_string());
            }
            assert!(
                start.elapsed() < Duration::from_secs(60),
                "Chromium opened no DevTools port"
            );
            std::thread::sleep(Duration::from_millis(100));
        };
        let stream = TcpStream::connect(format!("127.0.0.1:{port}")).expect("the DevTools port");
        let (socket, _) = tungstenite::client(format!("ws://127.0.0.1:{port}{path}"), stream)
            .expect("the DevTools WebSocket");
        let mut devtools = DevTools {
            socket,
            next_id: 0,
            session: String::new(),
            _browser: browser,
        };
        let target = devtools.call(
            "Target.createTarget",
            serde_json::json!({ "url": "about:blank" }),
        );
        let attached = devtools.call(
            "Target.attachToTarget",
            serde_json::json!({ "targetId": target["targetId"], "flatten": true }),
        );
        devtools.session = attached["sessionId"]
            .as_str()
            .expect("a session")
            .to_string();
        devtools.call(
            "Emulation.setDeviceMetricsOverride",
            serde_json::json!({ "width": 1200, "height": 800, "deviceScaleFactor": 1, "mobile": false }),
        );
        devtools.call("Page.navigate", serde_json::json!({ "url": url }));
        devtools
    }

    /// Sends `method` and waits for its answer (events in between are skipped).
    fn call(&mut self, method: &str, params: serde_json::Value) -> serde_json::Value {
        self.next_id += 1;
        let mut message =
            serde_json::json!({ "id": self.next_id, "method": method, "params": params });
        if !self.session.is_empty() {
            message["sessionId"] = self.session.clone().into();
        }
        self.socket
            .send(tungstenite::Message::text(message.to_string()))
            .expect("DevTools takes the command");
        loop {
            let answer = self.socket.read().expect("DevTools answers");
            let tungstenite::Message::Text(text) = answer else {
                continue;
            };
            let v: serde_json::Value = serde_json::from_str(&text).expect("JSON from DevTools");
            if v["id"] == self.next_id {
                assert!(v.get("error").is_none(), "{method}: {v}");
                return v["result"].clone();
            }
        }
    }

    fn mouse(&mut self, kind: &str, (x, y): (f32, f32), clicks: u32) {
        self.call(
            "Input.dispatchMouseEvent",
            serde_json::json!({ "type": kind, "x": x, "y": y, "button": "left",
                "buttons": if kind == "mouseReleased" || clicks == 0 { 0 } else { 1 },
                "clickCount": clicks }),
        );
    }

    fn click(&mut self, at: (f32, f32)) {
        self.mouse("mouseMoved", at, 0);
        self.mouse("mousePressed", at, 1);
        self.mouse("mouseReleased", at, 1);
    }

    fn double_click(&mut self, at: (f32, f32)) {
        self.click(at);
        self.mouse("mousePressed", at, 2);
        self.mouse("mouseReleased", at, 2);
    }

    /// A drag from `from` by `by`, in ten moves.
    fn drag(&mut self, from: (f32, f32), by: (f32, f32)) {
        self.mouse("mouseMoved", from, 0);
        self.mouse("mousePressed", from, 1);
        for i in 1..=10 {
            let f = i as f32 / 10.0;
            let at = (from.0 + by.0 * f, from.1 + by.1 * f);
            self.call(
                "Input.dispatchMouseEvent",
                serde_json::json!({ "type": "mouseMoved", "x": at.0, "y": at.1,
                    "button": "left", "buttons": 1 }),
            );
        }
        self.mouse("mouseReleased", (from.0 + by.0, from.1 + by.1), 1);
    }

    fn wheel(&mut self, at: (f32, f32), dy: f32) {
        self.call(
            "Input.dispatchMouseEvent",
            serde_json::json!({ "type": "mouseWheel", "x": at.0, "y": at.1, "deltaX": 0, "deltaY": dy }),
        );
    }

    /// A key pressed and released: `code` as `KeyboardEvent.code` names it, `key` its
    /// character, `vk` its Windows key code.
    fn key(&mut self, code: &str, key: &str, vk: u32) {
        for kind in ["keyDown", "keyUp"] {
            self.call(
                "Input.dispatchKeyEvent",
                serde_json::json!({ "type": kind, "code": code, "key": key,
                    "windowsVirtualKeyCode": vk, "text": if kind == "keyDown" { key } else { "" } }),
            );
        }
    }

    /// A one-finger drag from `from` by `by`, in ten moves (touch points, as a touch
    /// screen gives them).
    fn finger_drag(&mut self, from: (f32, f32), by: (f32, f32)) {
        let point = |(x, y): (f32, f32)| serde_json::json!([{ "x": x, "y": y, "id": 1 }]);
        self.call(
            "Input.dispatchTouchEvent",
            serde_json::json!({ "type": "touchStart", "touchPoints": point(from) }),
        );
        for i in 1..=10 {
            let f = i as f32 / 10.0;
            let at = (from.0 + by.0 * f, from.1 + by.1 * f);
            self.call(
                "Input.dispatchTouchEvent",
                serde_json::json!({ "type": "touchMove", "touchPoints": point(at) }),
            );
        }
        self.call(
            "Input.dispatchTouchEvent",
            serde_json::json!({ "type": "touchEnd", "touchPoints": [] }),
        );
    }

    /// Drops `files` on the page at `at`, as a file manager's drag would.
    fn drop_files(&mut self, at: (f32, f32), files: &[PathBuf]) {
        let files: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        let data = serde_json::json!({ "items": [], "files": files, "dragOperationsMask": 1 });
        for kind in ["dragEnter", "dragOver", "drop"] {
            self.call(
                "Input.dispatchDragEvent",
                serde_json::json!({ "type": kind, "x": at.0, "y": at.1, "data": data }),
            );
        }
    }

    /// Chooses `files` in the page's file input, as the file dialog would.
    fn choose_files(&mut self, files: &[PathBuf]) {
        let doc = self.call("DOM.getDocument", serde_json::json!({}));
        let input = self.call(
            "DOM.querySelector",
            serde_json::json!({ "nodeId": doc["root"]["nodeId"], "selector": "#files" }),
        );
        let files: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        self.call(
            "DOM.setFileInputFiles",
            serde_json::json!({ "nodeId": input["nodeId"], "files": files }),
        );
    }

    /// The page as the browser composited it.
    fn screenshot(&mut self) -> RgbaImage {
        let shot = self.call(
            "Page.captureScreenshot",
            serde_json::json!({ "format": "png" }),
        );
        let png = base64::engine::general_purpose::STANDARD
            .decode(shot["data"].as_str().expect("a screenshot"))
            .expect("base64");
        image::load_from_memory(&png).expect("a PNG").into_rgba8()
    }
}

/// A live page's report (`&report`): its layout line and its canvas as drawn.
struct LiveReport {
    fields: HashMap<String, String>,
    canvas: RgbaImage,
}

/// An `x,y,w,h` rectangle.
type Rect = (f32, f32, f32, f32);

fn parse_rect(text: &str) -> Rect {
    let v: Vec<f32> = text
        .split(',')
        .map(|n| n.parse().expect("a number"))
        .collect();
    (v[0], v[1], v[2], v[3])
}

impl LiveReport {
    fn parse(text: &str) -> LiveReport {
        let (line, url) = text.split_once('\n').expect("a layout line and a data URL");
        let (plain, quoted) = line.split_once(" title=").expect("title=");
        let mut fields: HashMap<String, String> = plain
            .split(' ')
            .filter_map(|kv| kv.split_once('='))
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        let (title, message) = quoted.split_once(" message=").expect("message=");
        fields.insert("title".into(), title.trim_matches('"').to_string());
        fields.insert("message".into(), message.trim_matches('"').to_string());
        let png = base64::engine::general_purpose::STANDARD
            .decode(
                url.trim()
                    .strip_prefix("data:image/png;base64,")
                    .expect("a PNG data URL"),
            )
            .expect("base64");
        let canvas = image::load_from_memory(&png).expect("a PNG").into_rgba8();
        LiveReport { fields, canvas }
    }

    fn get(&self, key: &str) -> &str {
        self.fields.get(key).map_or("", String::as_str)
    }

    fn frames(&self) -> u64 {
        self.get("frames").parse().expect("frames=N")
    }

    /// The canvas's top-left corner in the page.
    fn canvas_at(&self) -> (f32, f32) {
        let (x, y) = self.get("canvas").split_once(',').expect("canvas=x,y");
        (x.parse().expect("x"), y.parse().expect("y"))
    }

    /// The shown sides: rectangle in the canvas and rendered size.
    fn sides(&self) -> Vec<(Rect, (u32, u32))> {
        self.get("sides")
            .split(';')
            .filter(|s| !s.is_empty())
            .map(|s| {
                let (rect, size) = s.split_once('@').expect("rect@WxH");
                let (w, h) = size.split_once('x').expect("WxH");
                (
                    parse_rect(rect),
                    (w.parse().expect("w"), h.parse().expect("h")),
                )
            })
            .collect()
    }

    /// The centre of side `side`'s checkbox for switch `id`, in page coordinates.
    fn switch_at(&self, side: usize, id: &str) -> (f32, f32) {
        let key = format!("{side}:{id}");
        let rect = self
            .get("switches")
            .split(';')
            .find_map(|s| s.strip_prefix(&key)?.strip_prefix('=').map(parse_rect))
            .unwrap_or_else(|| panic!("no switch {key} in {}", self.get("switches")));
        let (cx, cy) = self.canvas_at();
        // The box is at the left of the checkbox's row.
        (cx + rect.0 + 9.0, cy + rect.1 + rect.3 / 2.0)
    }

    /// The centre of side `side` in page coordinates.
    fn side_centre(&self, side: usize) -> (f32, f32) {
        let (r, _) = self.sides()[side];
        let (cx, cy) = self.canvas_at();
        (cx + r.0 + r.2 / 2.0, cy + r.1 + r.3 / 2.0)
    }

    /// Side `side`'s image as the canvas holds it.
    fn side_image(&self, side: usize) -> RgbaImage {
        let ((x, y, _, _), (w, h)) = self.sides()[side];
        image::imageops::crop_imm(&self.canvas, x as u32, y as u32, w, h).to_image()
    }
}

/// Waits (up to 180 s) for a live report from the page at `query` that `ready` accepts;
/// a page error fails.
fn live_report(
    reports: &Reports,
    query: &str,
    what: &str,
    ready: impl Fn(&LiveReport) -> bool,
) -> LiveReport {
    let key = |kind: &str| format!("/report/{kind}?{query}&report");
    let start = Instant::now();
    let mut last = String::from("no report");
    while start.elapsed() < Duration::from_secs(180) {
        std::thread::sleep(Duration::from_millis(200));
        let text = {
            let r = reports.lock().unwrap();
            for kind in ["error", "console"] {
                if let Some(text) = r.get(&key(kind)) {
                    panic!("{query}: the page reported a {kind} error: {text}");
                }
            }
            r.get(&key("live")).cloned()
        };
        if let Some(text) = text {
            let report = LiveReport::parse(&text);
            if ready(&report) {
                return report;
            }
            last = text.lines().next().unwrap_or("").to_string();
        }
    }
    panic!("{query}: no report with {what} within 180 s; the last: {last}");
}

/// The native render of `scene` at `TIME` and `size`, with `off` switched off.
fn native_with(scene: mappa::scene::SceneData, off: &[&str], size: (u32, u32)) -> RgbaImage {
    let mut c = mappa::viewer::controls::Controls::default();
    for id in off {
        c.set(
            mappa::viewer::controls::switch(id).expect("a switch"),
            false,
        );
    }
    common::render(
        mappa::viewer::controls::apply(&scene, &c),
        TIME,
        size.0,
        size.1,
        true,
    )
}

/// How many pixels of `a` and `b` (the same size) differ.
fn differing(a: &RgbaImage, b: &RgbaImage) -> usize {
    a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count()
}

fn flip_against(native: &RgbaImage, page: &RgbaImage, what: &str) -> f32 {
    let (mean, _) = common::flip_mean(native, page);
    eprintln!(
        "{what} ({}x{}): mean FLIP {mean:.4}",
        page.width(),
        page.height()
    );
    if mean > MAX_MEAN_FLIP {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/web-failures");
        std::fs::create_dir_all(&dir).ok();
        let name = what.replace(' ', "-");
        page.save(dir.join(format!("{name}-browser.png"))).ok();
        native.save(dir.join(format!("{name}-native.png"))).ok();
    }
    mean
}

/// The live page (the canvas, presented each animation frame): what it draws into its
/// canvas is the native render of the same scene and time, the browser's composited page
/// shows that canvas, and frames keep coming; with time running the picture moves.
#[test]
fn the_live_page_presents_the_native_renderer_s_frames_in_its_canvas() {
    let (port, reports) = serve(dist());
    let query = format!("scene=mirror&time={TIME}&paused&size=800x600");
    let mut page = DevTools::open(&format!("http://127.0.0.1:{port}/?{query}&report"));
    let first = live_report(&reports, &query, "a frame", |r| r.frames() > 0);
    let later = live_report(&reports, &query, "more frames", |r| {
        r.frames() >= first.frames() + 5
    });
    let sides = later.sides();
    assert_eq!(sides.len(), 1, "one side: {:?}", later.get("sides"));
    let native = native_with(
        mappa::scenes::load_builtin("mirror").unwrap(),
        &[],
        sides[0].1,
    );
    let mean = flip_against(&native, &later.side_image(0), "live mirror");
    assert!(mean < MAX_MEAN_FLIP, "the canvas's view: FLIP {mean}");
    // What the browser shows is the canvas (time is held, so each frame is the same).
    let shot = page.screenshot();
    let (cx, cy) = later.canvas_at();
    let (w, h) = later.canvas.dimensions();
    let shown = image::imageops::crop_imm(&shot, cx as u32, cy as u32, w, h).to_image();
    let frames = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/web-frames");
    if std::fs::create_dir_all(&frames).is_ok() {
        shot.save(frames.join("live-page.png")).ok();
    }
    let mean = flip_against(&later.canvas, &shown, "composited canvas");
    assert!(mean < 0.01, "the page shows its canvas: FLIP {mean}");

    // With time running, frames move on.
    let query = format!("scene=fire&time={TIME}&size=400x300");
    page.call(
        "Page.navigate",
        serde_json::json!({ "url": format!("http://127.0.0.1:{port}/?{query}&report") }),
    );
    let a = live_report(&reports, &query, "a frame", |r| r.frames() > 0);
    let t0: f32 = a.get("t").parse().unwrap();
    let b = live_report(&reports, &query, "a later time", |r| {
        r.get("t").parse::<f32>().unwrap() > t0 + 0.3
    });
    let moved = differing(&a.side_image(0), &b.side_image(0));
    assert!(moved > 500, "fire from t = {t0}: only {moved} pixels moved");
}

/// The live page with the browser's own input events: a click on the panel's checkbox
/// switches the mirror off, V splits the view (the new right side starts with the left's
/// switches, and its own checkbox turns its mirror back on), a drag turns the camera, a
/// double click gives the scene its camera back, a finger's drag turns it too, the wheel
/// zooms, H hides the panel. Each side must then be the native render with the same
/// switches.
#[test]
fn the_live_page_s_panel_keys_and_camera_take_the_browser_s_input() {
    let (port, reports) = serve(dist());
    let query = format!("scene=mirror&time={TIME}&paused&size=800x600");
    let mut page = DevTools::open(&format!("http://127.0.0.1:{port}/?{query}&report"));
    let mirror = mappa::scenes::load_builtin("mirror").unwrap();
    let on = live_report(&reports, &query, "a frame", |r| r.frames() > 0);

    page.click(on.switch_at(0, "mirrors"));
    let off = live_report(&reports, &query, "the mirror off", |r| {
        r.get("off") == "mirrors"
    });
    let size = off.sides()[0].1;
    let mean = flip_against(
        &native_with(mirror.clone(), &["mirrors"], size),
        &off.side_image(0),
        "clicked off",
    );
    assert!(mean < MAX_MEAN_FLIP, "after the click: FLIP {mean}");

    page.key("KeyV", "v", 86);
    let split = live_report(&reports, &query, "a split view", |r| {
        r.get("split") == "true" && r.sides().len() == 2
    });
    assert_eq!(
        split.get("off"),
        "mirrors|mirrors",
        "the right side starts as the left"
    );
    page.click(split.switch_at(1, "mirrors"));
    let both = live_report(&reports, &query, "the right mirror on", |r| {
        r.get("off") == "mirrors|"
    });
    let sides = both.sides();
    assert!(
        sides[1].0.0 > sides[0].0.0 + sides[0].0.2,
        "right of the left side"
    );
    let frames = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/web-frames");
    if std::fs::create_dir_all(&frames).is_ok() {
        page.screenshot().save(frames.join("live-split.png")).ok();
    }
    let left = flip_against(
        &native_with(mirror.clone(), &["mirrors"], sides[0].1),
        &both.side_image(0),
        "left side",
    );
    let right = flip_against(
        &native_with(mirror.clone(), &[], sides[1].1),
        &both.side_image(1),
        "right side",
    );
    assert!(
        left < MAX_MEAN_FLIP && right < MAX_MEAN_FLIP,
        "left {left}, right {right}"
    );

    page.drag(both.side_centre(0), (80.0, -30.0));
    let turned = live_report(&reports, &query, "the user's camera", |r| {
        r.get("camera") == "user"
    });
    let changed = differing(&both.side_image(0), &turned.side_image(0));
    assert!(changed > 5000, "the drag changed only {changed} pixels");
    page.double_click(turned.side_centre(0));
    let reset = live_report(&reports, &query, "the scene's camera", |r| {
        r.get("camera") == "scene"
    });
    let mean = flip_against(
        &native_with(mirror.clone(), &["mirrors"], reset.sides()[0].1),
        &reset.side_image(0),
        "reset camera",
    );
    assert!(mean < MAX_MEAN_FLIP, "after the double click: FLIP {mean}");
    // A finger turns the camera as the mouse does; a double click gives it back again.
    page.finger_drag(reset.side_centre(0), (-60.0, 20.0));
    let touched = live_report(&reports, &query, "a finger's camera", |r| {
        r.get("camera") == "user"
    });
    let changed = differing(&reset.side_image(0), &touched.side_image(0));
    assert!(changed > 5000, "the finger changed only {changed} pixels");
    page.double_click(touched.side_centre(0));
    live_report(&reports, &query, "the scene's camera", |r| {
        r.get("camera") == "scene"
    });
    page.wheel(reset.side_centre(1), -300.0);
    let zoomed = live_report(&reports, &query, "a zoom", |r| r.get("camera") == "user");
    let changed = differing(&reset.side_image(1), &zoomed.side_image(1));
    assert!(changed > 5000, "the wheel changed only {changed} pixels");

    page.key("KeyH", "h", 72);
    let hidden = live_report(&reports, &query, "the panel hidden", |r| {
        r.get("panel") == "false"
    });
    let (rect, _) = hidden.sides()[0];
    assert_eq!(
        rect.0, 8.0,
        "without the panel the view starts at the margin"
    );
}

/// A scene chosen in the page's file input (as the file dialog gives it) or dropped on the
/// page, with its asset files: a file with an error shows the command line's `file:line:column` message in
/// the panel and keeps the last good scene; a scene naming a file it was not given with is
/// refused; a good one replaces the scene and renders as natively.
#[test]
fn a_scene_chosen_in_the_page_gets_the_command_line_s_checks() {
    let dir = tempfile::tempdir().unwrap();
    let good = "[scene]\ntitle = \"user scene\"\nbackground = [0.1, 0.2, 0.3]\n\n\
                [materials.m]\nbase_color = [0.9, 0.3, 0.2, 1.0]\ntexture = \"t\"\n\n\
                [textures.t]\npath = \"checker.png\"\n\n\
                [[objects]]\nmesh = { kind = \"sphere\", radius = 1.0 }\nmaterial = \"m\"\n\n\
                [[lights]]\nkind = \"directional\"\ndirection = [-1.0, -1.0, -1.0]\n";
    std::fs::write(dir.path().join("good.toml"), good).unwrap();
    let checker = image::RgbaImage::from_fn(8, 8, |x, y| {
        if (x + y) % 2 == 0 {
            image::Rgba([240, 240, 240, 255])
        } else {
            image::Rgba([30, 30, 30, 255])
        }
    });
    checker.save(dir.path().join("checker.png")).unwrap();
    let cli = bad_scene_files(dir.path());

    let (port, reports) = serve(dist());
    let query = format!("scene=basics&time={TIME}&paused&size=640x480");
    let mut page = DevTools::open(&format!("http://127.0.0.1:{port}/?{query}&report"));
    let basics = live_report(&reports, &query, "a frame", |r| r.frames() > 0);
    let title = basics.get("title").to_string();
    let path = |name: &str| dir.path().join(name);

    page.choose_files(&[path("bad.toml")]);
    let refused = live_report(&reports, &query, "the error", |r| {
        !r.get("message").is_empty()
    });
    // The report quotes the message as Rust does (`{:?}`), so compare its unquoted text.
    let shown = refused.get("message").replace("\\\"", "\"");
    assert_eq!(shown, cli, "the page's message against the command line's");
    assert_eq!(refused.get("title"), title, "the last good scene stays");

    page.choose_files(&[path("outside.toml")]);
    let outside = live_report(&reports, &query, "the refusal", |r| {
        r.get("message")
            .contains("is not among the files given with the scene")
    });
    assert_eq!(outside.get("title"), title);

    // The good scene arrives by a drop on the page, the same way a file manager gives it.
    page.drop_files(
        outside.side_centre(0),
        &[path("good.toml"), path("checker.png")],
    );
    let opened = live_report(&reports, &query, "the user's scene", |r| {
        r.get("title") == "user scene"
    });
    let scene = mappa::scene::load_scene_file(&path("good.toml"), false).expect("good.toml");
    let size = opened.sides()[0].1;
    let native = common::render(scene, TIME, size.0, size.1, true);
    let mean = flip_against(&native, &opened.side_image(0), "chosen scene");
    assert!(mean < MAX_MEAN_FLIP, "the chosen scene: FLIP {mean}");

    // A glTF file dropped with its buffer and image is a scene of its own, as
    // `mappa render model.gltf` opens it.
    let khronos = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/assets/khronos/BoxTextured");
    let files =
        ["BoxTextured.gltf", "BoxTextured0.bin", "CesiumLogoFlat.png"].map(|f| khronos.join(f));
    page.drop_files(opened.side_centre(0), &files);
    let model = live_report(&reports, &query, "the dropped model", |r| {
        r.get("title") == "BoxTextured"
    });
    let scene = mappa::scene::load_model_file(&files[0], false, None).expect("BoxTextured");
    let size = model.sides()[0].1;
    let native = common::render(scene, TIME, size.0, size.1, true);
    let mean = flip_against(&native, &model.side_image(0), "dropped glTF");
    assert!(mean < MAX_MEAN_FLIP, "the dropped glTF: FLIP {mean}");
}
