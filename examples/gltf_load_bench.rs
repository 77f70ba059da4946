//! How long loading a textured glTF file takes beside decoding its images alone.
//!
//! Builds a DamagedHelmet-like GLB in a temporary folder (a 14k-triangle mesh and five
//! 2048² JPEG textures: base colour, metallic-roughness, normal, occlusion, emissive;
//! about 4 MB), then alternates, `ROUNDS` times, (a) decoding its five images one after
//! the other with mappa's decoder, (b) `mappa::assets::load_gltf` of the file (what the
//! loader costs: parse, checks, mesh, tangents, images) and (c)
//! `mappa::scene::load_model_file` (the file as a scene: also its materials, default lights
//! and the default sky), and prints the medians and their ratios to (a) (the paired method:
//! all variants see the same machine drift).
//!
//! Run: `cargo run --release --example gltf_load_bench [ROUNDS]` (default 7).

use std::path::Path;
use std::time::Instant;

use mappa::assets::{ColorSpace, Image, Mesh};

const SIDE: u32 = 2048;

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(7);
    let dir = std::env::temp_dir().join(format!("mappa-load-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp folder");
    let (glb, images) = helmet_like();
    let path = dir.join("helmet.glb");
    std::fs::write(&path, &glb).expect("write the GLB");
    println!(
        "GLB {:.1} MB, five {SIDE}² JPEGs of {:.1} MB together",
        glb.len() as f64 / 1e6,
        images.iter().map(Vec::len).sum::<usize>() as f64 / 1e6
    );
    let (mut decode, mut load, mut scene_load) = (Vec::new(), Vec::new(), Vec::new());
    let root = mappa::assets::AssetRoot::Dir {
        root: dir.clone(),
        allow_outside: false,
    };
    for _ in 0..rounds {
        let start = Instant::now();
        for bytes in &images {
            let image = Image::decode_within(bytes, Path::new("x.jpg"), ColorSpace::Srgb, 1 << 30)
                .expect("decode");
            std::hint::black_box(image);
        }
        decode.push(start.elapsed().as_secs_f64() * 1e3);
        let start = Instant::now();
        let model = mappa::assets::load_gltf(&glb, &root, "helmet.glb").expect("load");
        std::hint::black_box(model);
        load.push(start.elapsed().as_secs_f64() * 1e3);
        let start = Instant::now();
        let scene = mappa::scene::load_model_file(&path, false, None).expect("load");
        std::hint::black_box(scene);
        scene_load.push(start.elapsed().as_secs_f64() * 1e3);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (d, l, s) = (
        median(&mut decode),
        median(&mut load),
        median(&mut scene_load),
    );
    println!(
        "decode the five images alone: {d:.0} ms; load_gltf: {l:.0} ms ({:.2}x); the file \
         as a scene: {s:.0} ms ({:.2}x) (medians of {rounds} alternated rounds, {} threads)",
        l / d,
        s / d,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The GLB's bytes and its five JPEG images.
fn helmet_like() -> (Vec<u8>, Vec<Vec<u8>>) {
    let mesh = Mesh::uv_sphere(1.0, 120, 60);
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut push = |bin: &mut Vec<u8>, bytes: &[u8]| {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(serde_json::json!({
            "buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()
        }));
        bin.extend_from_slice(bytes);
        views.len() - 1
    };
    let floats = |f: &dyn Fn(&mappa::assets::Vertex) -> Vec<f32>| -> Vec<u8> {
        mesh.vertices
            .iter()
            .flat_map(f)
            .flat_map(f32::to_le_bytes)
            .collect()
    };
    let positions = push(&mut bin, &floats(&|v| v.position.to_vec()));
    let normals = push(&mut bin, &floats(&|v| v.normal.to_vec()));
    // glTF's UVs run down the image, as mappa's do.
    let uvs = push(&mut bin, &floats(&|v| v.uv.to_vec()));
    let indices: Vec<u8> = mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
    let index_view = push(&mut bin, &indices);
    let images: Vec<Vec<u8>> = (0..5).map(jpeg).collect();
    let image_views: Vec<usize> = images.iter().map(|j| push(&mut bin, j)).collect();
    let (lo, hi) = mesh.bounds();
    let n = mesh.vertices.len();
    let doc = serde_json::json!({
        "asset": { "version": "2.0", "generator": "mappa gltf_load_bench" },
        "buffers": [{ "byteLength": bin.len() }],
        "bufferViews": views,
        "accessors": [
            { "bufferView": positions, "componentType": 5126, "count": n, "type": "VEC3",
              "min": lo.to_array(), "max": hi.to_array() },
            { "bufferView": normals, "componentType": 5126, "count": n, "type": "VEC3" },
            { "bufferView": uvs, "componentType": 5126, "count": n, "type": "VEC2" },
            { "bufferView": index_view, "componentType": 5125, "count": mesh.indices.len(),
              "type": "SCALAR" }
        ],
        "images": image_views.iter().map(|&v| serde_json::json!({
            "bufferView": v, "mimeType": "image/jpeg" })).collect::<Vec<_>>(),
        "textures": (0..5).map(|i| serde_json::json!({ "source": i })).collect::<Vec<_>>(),
        "materials": [{
            "pbrMetallicRoughness": {
                "baseColorTexture": { "index": 0 },
                "metallicRoughnessTexture": { "index": 1 }
            },
            "normalTexture": { "index": 2 },
            "occlusionTexture": { "index": 3 },
            "emissiveTexture": { "index": 4 },
            "emissiveFactor": [1.0, 1.0, 1.0]
        }],
        "meshes": [{ "primitives": [{
            "attributes": { "POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2 },
            "indices": 3, "material": 0 }] }],
        "nodes": [{ "mesh": 0 }],
        "scenes": [{ "nodes": [0] }],
        "scene": 0
    });
    (glb(&doc, &bin), images)
}

/// A 2048² JPEG with smooth colour and fine detail (a photograph-like size, ~0.6 MB).
fn jpeg(seed: u32) -> Vec<u8> {
    let image = mappa::gpu::RgbaImage::from_fn(SIDE, SIDE, |x, y| {
        let h = (x.wrapping_mul(73_856_093)
            ^ y.wrapping_mul(19_349_663)
            ^ seed.wrapping_mul(83_492_791))
        .wrapping_mul(2_654_435_761)
            >> 27;
        let (u, v) = (x as f32 / SIDE as f32, y as f32 / SIDE as f32);
        // Fine grain on a smooth ramp, as photographs' textures have: about 0.8 MB a JPEG.
        let c = |a: f32| ((a * 0.8 + 0.1) * 255.0) as u8 ^ (h as u8 & 31);
        image::Rgba([c(u), c(v), c((u + v + seed as f32 * 0.2).fract()), 255])
    });
    let rgb = image::DynamicImage::ImageRgba8(image).to_rgb8();
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 85)
        .encode_image(&rgb)
        .expect("JPEG");
    out
}

/// A GLB of `doc` and `bin`, each chunk padded to 4 bytes.
fn glb(doc: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut json = serde_json::to_vec(doc).expect("JSON");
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
