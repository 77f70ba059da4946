//! Shared test harness: one GPU context per test binary, golden-image comparison with
//! nv-flip, and small scene builders.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use mappa::assets::AssetRoot;
use mappa::gpu::{GpuContext, RgbaImage};
use mappa::render::Renderer;
use mappa::scene::{SceneData, load_scene_str};

/// The GPU context shared by the tests of one binary.
pub fn gpu() -> GpuContext {
    static GPU: OnceLock<GpuContext> = OnceLock::new();
    GPU.get_or_init(|| {
        GpuContext::new(None).expect(
            "no GPU adapter: install Mesa's Vulkan driver (apt-get install mesa-vulkan-drivers)",
        )
    })
    .clone()
}

/// Renders `data` at time `t` and asserts wgpu reported no validation error.
pub fn render(data: SceneData, t: f32, width: u32, height: u32, msaa: bool) -> RgbaImage {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).expect("renderer");
    let mut scene = renderer.prepare(data).expect("prepare");
    let image = renderer
        .render_image(&mut scene, t, width, height, msaa)
        .expect("render");
    gpu.check_validation().expect("no wgpu validation errors");
    image
}

/// Renders `data` at time `t` single-sampled under the debug view `debug` and asserts wgpu
/// reported no validation error.
#[allow(dead_code)]
pub fn render_view(
    data: SceneData,
    debug: mappa::render::DebugView,
    t: f32,
    width: u32,
    height: u32,
) -> RgbaImage {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).expect("renderer");
    renderer.set_debug_view(debug);
    let mut scene = renderer.prepare(data).expect("prepare");
    let image = renderer
        .render_image(&mut scene, t, width, height, false)
        .expect("render");
    gpu.check_validation().expect("no wgpu validation errors");
    image
}

/// Whether texture coordinate `t` falls on a white cell of a 2×2 checker (texel (0, 0)
/// white) sampled nearest with repeat.
#[allow(dead_code)]
pub fn on_white_cell(t: glam::Vec2) -> bool {
    let cell = |c: f32| (c * 2.0).floor().rem_euclid(2.0) as u32;
    (cell(t.x) + cell(t.y)) % 2 == 0
}

/// Parses a scene given as TOML text (no asset files).
pub fn scene_from_toml(text: &str) -> SceneData {
    load_scene_str(text, Path::new("test.toml"), &AssetRoot::Embedded(&[])).expect("test scene")
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Mean FLIP error between two images of the same size (0 = identical, 1 = maximal).
pub fn flip_mean(reference: &RgbaImage, test: &RgbaImage) -> (f32, RgbaImage) {
    assert_eq!(
        reference.dimensions(),
        test.dimensions(),
        "image sizes differ"
    );
    let (w, h) = reference.dimensions();
    let rgb =
        |img: &RgbaImage| -> Vec<u8> { img.pixels().flat_map(|p| [p[0], p[1], p[2]]).collect() };
    let r = nv_flip::FlipImageRgb8::with_data(w, h, &rgb(reference));
    let t = nv_flip::FlipImageRgb8::with_data(w, h, &rgb(test));
    let error = nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    let mean = nv_flip::FlipPool::from_image(&error).mean();
    let heat = error.apply_color_lut(&nv_flip::magma_lut());
    let heat = heat.to_vec();
    let diff = RgbaImage::from_fn(w, h, |x, y| {
        let i = ((y * w + x) * 3) as usize;
        image::Rgba([heat[i], heat[i + 1], heat[i + 2], 255])
    });
    (mean, diff)
}

/// Compares `image` with `tests/golden/NAME.png` by mean FLIP error. With `BLESS=1` the
/// reference is (re)written instead; a missing reference fails otherwise. On failure the
/// actual image and a FLIP heat map go to `target/golden-failures/`.
pub fn check_golden(name: &str, image: &RgbaImage, max_mean_flip: f32) {
    let reference_path = repo().join("tests/golden").join(format!("{name}.png"));
    if std::env::var("BLESS").is_ok_and(|v| v == "1") {
        image.save(&reference_path).expect("write reference");
        eprintln!("blessed {}", reference_path.display());
        return;
    }
    let Ok(reference) = image::open(&reference_path) else {
        panic!(
            "missing golden reference {}; run the test with BLESS=1 to create it, then look at it",
            reference_path.display()
        );
    };
    let reference = reference.into_rgba8();
    let (mean, diff) = flip_mean(&reference, image);
    if mean > max_mean_flip {
        let dir = repo().join("target/golden-failures");
        std::fs::create_dir_all(&dir).expect("failure folder");
        image.save(dir.join(format!("{name}-actual.png"))).ok();
        diff.save(dir.join(format!("{name}-difference.png"))).ok();
        panic!(
            "{name}: mean FLIP error {mean:.5} exceeds {max_mean_flip}; see {}",
            dir.display()
        );
    }
}

/// Decodes an sRGB byte to linear.
pub fn lin(v: u8) -> f32 {
    mappa::assets::srgb_to_linear(v as f32 / 255.0)
}

/// A GLB file's JSON chunk (parsed) and binary chunk.
pub fn glb_parts(glb: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let json = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let at = 20 + json_len;
    let bin_len = u32::from_le_bytes(glb[at..at + 4].try_into().unwrap()) as usize;
    (json, glb[at + 8..at + 8 + bin_len].to_vec())
}

/// A GLB file from a JSON document and a binary chunk (each padded to 4 bytes, as the
/// specification requires).
#[allow(dead_code)]
pub fn glb_from_parts(doc: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut json = serde_json::to_vec(doc).unwrap();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&json);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&bin);
    out
}

/// The distance along `o + t·d` (0 < t < t_max) at which the ray meets triangle `a b c`,
/// either face (Möller–Trumbore): the ray casts that tests hold the renderer to.
pub fn ray_triangle(
    o: glam::Vec3,
    d: glam::Vec3,
    a: glam::Vec3,
    b: glam::Vec3,
    c: glam::Vec3,
    t_max: f32,
) -> Option<f32> {
    let (e1, e2) = (b - a, c - a);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - a;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t > 0.0 && t < t_max).then_some(t)
}
