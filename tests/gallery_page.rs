//! The gallery page in headless Chromium (installed by scripts/test): every image loads, the
//! page has no console errors, and a screenshot shows it drawn.

mod common;

use std::path::Path;
use std::process::Command;

use mappa::render::Renderer;

const CHROMIUM_FLAGS: &[&str] = &[
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-logging=stderr",
    "--v=0",
    "--virtual-time-budget=10000",
];

fn chromium(args: &[&str], dir: &Path) -> std::process::Output {
    let home = dir.join("home");
    std::fs::create_dir_all(&home).unwrap();
    Command::new("chromium")
        .args(CHROMIUM_FLAGS)
        .arg(format!("--user-data-dir={}", dir.join("profile").display()))
        .args(args)
        .env("HOME", &home)
        .output()
        .expect("chromium is not installed: scripts/test installs it (apt-get install -y chromium)")
}

#[test]
fn the_gallery_page_loads_every_image_without_console_errors() {
    let dir = tempfile::tempdir().unwrap();
    let gallery = dir.path().join("gallery");
    let gpu = common::gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let khronos = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/assets/khronos");
    let (entries, pairs) = mappa::gallery::write_gallery_with(
        &mut renderer,
        &gallery,
        (96, 54),
        Some(&khronos),
        |_, _, _| {},
    )
    .unwrap();
    assert_eq!(pairs.len(), 8, "every sample model beside its reference");
    let page = format!("file://{}", gallery.join("index.html").display());

    let dom = chromium(&["--dump-dom", &page], dir.path());
    let html = String::from_utf8_lossy(&dom.stdout);
    let log = String::from_utf8_lossy(&dom.stderr);
    let n = entries.len() + 2 * pairs.len();
    assert!(
        html.contains(&format!("data-loaded=\"{n}/{n}\"")),
        "not every image loaded:\n{}",
        html.lines()
            .find(|l| l.contains("<body"))
            .unwrap_or("no <body>")
    );
    assert!(
        html.contains("data-errors=\"0\""),
        "the page reported errors"
    );
    let console_errors: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("CONSOLE") && !l.contains(":INFO:"))
        .collect();
    assert!(console_errors.is_empty(), "console: {console_errors:?}");
    assert!(
        html.matches("<math display=\"block\"").count() >= entries.len(),
        "a formula per scene"
    );
    assert!(
        html.contains("glTF conformance") && html.contains("khronos-BoxTextured-reference.png")
    );

    let shot = dir.path().join("shot.png");
    let out = chromium(
        &[
            &format!("--screenshot={}", shot.display()),
            "--window-size=420,900",
            &page,
        ],
        dir.path(),
    );
    assert!(
        shot.exists(),
        "no screenshot: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&shot).unwrap().to_rgba8();
    let first = *img.get_pixel(0, 0);
    let drawn = img.pixels().filter(|p| **p != first).count();
    assert!(
        drawn > 5000,
        "the screenshot is nearly blank ({drawn} pixels)"
    );
}
