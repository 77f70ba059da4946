//! Writes the small mesh files that the `basics` scene and the loader tests use:
//! `tests/assets/gem.obj` (a faceted bipyramid, flat normals, UVs) and
//! `tests/assets/crate.glb` (a cube with UVs and normals but no tangents, so loading
//! exercises MikkTSpace, a node transform, and an embedded PNG base-colour texture).
//!
//! It also writes `docs/example/gem.obj` and `docs/example/tiles.png` for the documented
//! example scene.
//!
//! Run: `cargo run --example make_test_assets`. The output is deterministic.

use std::f32::consts::TAU;
use std::fmt::Write as _;

use mappa::assets::{Image, Mesh, procedural};

fn gem_obj() -> String {
    let sides = 8;
    let mut s = String::from("# mappa test asset: an 8-sided bipyramid (gem)\no gem\n");
    s += "v 0 0.9 0\nv 0 -0.9 0\n";
    for i in 0..sides {
        let a = i as f32 / sides as f32 * TAU;
        writeln!(s, "v {:.6} 0 {:.6}", 0.6 * a.sin(), 0.6 * a.cos()).unwrap();
    }
    s += "vt 0.5 1\nvt 0.5 0\n";
    for i in 0..=sides {
        writeln!(s, "vt {:.6} 0.5", i as f32 / sides as f32).unwrap();
    }
    // One flat normal per face.
    let ring = |i: usize| {
        let a = (i % sides) as f32 / sides as f32 * TAU;
        glam::vec3(0.6 * a.sin(), 0.0, 0.6 * a.cos())
    };
    let mut faces = String::new();
    let mut n = 0;
    for i in 0..sides {
        let (a, b) = (ring(i), ring(i + 1));
        let (va, vb) = (3 + i, 3 + (i + 1) % sides);
        let (ta, tb) = (3 + i, 4 + i);
        for (apex, vt_apex, up) in [
            (glam::vec3(0.0, 0.9, 0.0), 1, true),
            (glam::vec3(0.0, -0.9, 0.0), 2, false),
        ] {
            let normal = if up {
                (a - apex).cross(b - apex)
            } else {
                (b - apex).cross(a - apex)
            }
            .normalize();
            writeln!(s, "vn {:.6} {:.6} {:.6}", normal.x, normal.y, normal.z).unwrap();
            n += 1;
            let apex_index = if up { 1 } else { 2 };
            if up {
                writeln!(
                    faces,
                    "f {apex_index}/{vt_apex}/{n} {va}/{ta}/{n} {vb}/{tb}/{n}"
                )
                .unwrap();
            } else {
                writeln!(
                    faces,
                    "f {apex_index}/{vt_apex}/{n} {vb}/{tb}/{n} {va}/{ta}/{n}"
                )
                .unwrap();
            }
        }
    }
    s + &faces
}

fn pad4(v: &mut Vec<u8>, byte: u8) {
    while !v.len().is_multiple_of(4) {
        v.push(byte);
    }
}

fn crate_glb() -> Vec<u8> {
    let mesh = Mesh::cube(1.0);
    let texture: Image = procedural::bricks(64, 4, [0.55, 0.35, 0.15], [0.25, 0.15, 0.05], 0.12);
    let mappa::assets::Pixels::Rgba8(rgba) = &texture.pixels else {
        unreachable!("procedural textures are 8-bit")
    };
    let mut png = Vec::new();
    image::RgbaImage::from_raw(texture.width, texture.height, rgba.clone())
        .expect("size matches")
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .expect("PNG encoding");

    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut push_view = |bin: &mut Vec<u8>, bytes: &[u8], target: Option<u32>| {
        pad4(bin, 0);
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        let mut v =
            serde_json::json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()});
        if let Some(t) = target {
            v["target"] = t.into();
        }
        views.push(v);
        views.len() - 1
    };
    let positions: Vec<f32> = mesh.vertices.iter().flat_map(|v| v.position).collect();
    let normals: Vec<f32> = mesh.vertices.iter().flat_map(|v| v.normal).collect();
    let uvs: Vec<f32> = mesh.vertices.iter().flat_map(|v| v.uv).collect();
    let indices: Vec<u16> = mesh.indices.iter().map(|&i| i as u16).collect();
    let pv = push_view(&mut bin, bytemuck::cast_slice(&positions), Some(34962));
    let nv = push_view(&mut bin, bytemuck::cast_slice(&normals), Some(34962));
    let tv = push_view(&mut bin, bytemuck::cast_slice(&uvs), Some(34962));
    let iv = push_view(&mut bin, bytemuck::cast_slice(&indices), Some(34963));
    let imv = push_view(&mut bin, &png, None);
    pad4(&mut bin, 0);
    let count = mesh.vertices.len();
    let json = serde_json::json!({
        "asset": {"version": "2.0", "generator": "mappa make_test_assets"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "translation": [0.0, 0.5, 0.0], "scale": [0.8, 0.8, 0.8]}],
        "meshes": [{"primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
            "indices": 3, "material": 0
        }]}],
        "materials": [{"pbrMetallicRoughness": {
            "baseColorFactor": [1.0, 1.0, 1.0, 1.0],
            "baseColorTexture": {"index": 0},
            "metallicFactor": 0.0,
            "roughnessFactor": 0.6
        }}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9729, "minFilter": 9987}],
        "images": [{"bufferView": imv, "mimeType": "image/png"}],
        "accessors": [
            {"bufferView": pv, "componentType": 5126, "count": count, "type": "VEC3",
             "min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5]},
            {"bufferView": nv, "componentType": 5126, "count": count, "type": "VEC3"},
            {"bufferView": tv, "componentType": 5126, "count": count, "type": "VEC2"},
            {"bufferView": iv, "componentType": 5123, "count": indices.len(), "type": "SCALAR"}
        ],
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}]
    });
    let mut json = serde_json::to_vec(&json).expect("JSON");
    pad4(&mut json, b' ');
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut glb = Vec::with_capacity(total);
    glb.extend_from_slice(b"glTF");
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&(total as u32).to_le_bytes());
    glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&json);
    glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(&bin);
    glb
}

fn main() -> std::io::Result<()> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/assets");
    std::fs::create_dir_all(&dir)?;
    std::fs::write(dir.join("gem.obj"), gem_obj())?;
    std::fs::write(dir.join("crate.glb"), crate_glb())?;
    println!("wrote {}/gem.obj and crate.glb", dir.display());
    // The documented example scene (docs/scene-format.md) ships its own small assets.
    let example = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/example");
    std::fs::create_dir_all(&example)?;
    std::fs::write(example.join("gem.obj"), gem_obj())?;
    let tiles = procedural::checker(32, 4, [0.9, 0.85, 0.7], [0.3, 0.45, 0.6]);
    let mappa::assets::Pixels::Rgba8(rgba) = tiles.pixels else {
        unreachable!("procedural textures are 8-bit")
    };
    image::RgbaImage::from_raw(32, 32, rgba)
        .expect("size matches")
        .save(example.join("tiles.png"))
        .map_err(std::io::Error::other)?;
    println!("wrote {}/gem.obj and tiles.png", example.display());
    Ok(())
}
