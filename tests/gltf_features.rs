//! What a glTF file says beyond its meshes: extensions (read, warned about or refused by
//! name), its cameras and lights, instancing, texture transforms. Each file is the
//! project's crate.glb with its JSON changed as the feature needs.

mod common;

use std::path::{Path, PathBuf};

use glam::Vec3;
use mappa::math::{Light, Projection};
use mappa::scene::{SceneData, load_model_file};
use serde_json::json;

fn crate_parts() -> (serde_json::Value, Vec<u8>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/assets/crate.glb");
    common::glb_parts(&std::fs::read(path).expect("crate.glb"))
}

/// Writes crate.glb with `change` applied to its JSON and opens it as a scene.
fn open_changed(change: impl FnOnce(&mut serde_json::Value)) -> mappa::error::Result<SceneData> {
    let (mut doc, bin) = crate_parts();
    change(&mut doc);
    let dir = tempfile::tempdir().expect("temp dir");
    let path: PathBuf = dir.path().join("model.glb");
    std::fs::write(&path, common::glb_from_parts(&doc, &bin)).expect("write");
    load_model_file(&path, false, None)
}

#[test]
fn extensions_are_read_warned_about_or_refused_by_name() {
    let e = open_changed(|d| {
        d["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
        d["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    })
    .expect_err("a required extension mappa lacks")
    .to_string();
    assert!(
        e.contains("model.glb") && e.contains("KHR_draco_mesh_compression"),
        "{e}"
    );

    let data = open_changed(|d| {
        d["extensionsUsed"] = json!(["KHR_materials_clearcoat"]);
        d["materials"][0]["extensions"] = json!({ "KHR_materials_clearcoat": {} });
    })
    .expect("an optional extension is drawn without");
    let said = data.warnings.join("\n");
    assert!(
        said.contains("extensionsUsed: KHR_materials_clearcoat")
            && said.contains("material 0: KHR_materials_clearcoat"),
        "{said}"
    );

    // Formats mappa cannot decode are errors naming the image, not blank textures.
    let e = open_changed(|d| d["images"][0]["mimeType"] = json!("image/webp"))
        .expect_err("webp")
        .to_string();
    assert!(e.contains("image 0 is image/webp"), "{e}");
    let e = open_changed(|d| {
        d["extensionsUsed"] = json!(["KHR_texture_basisu"]);
        d["textures"][0]["extensions"] = json!({ "KHR_texture_basisu": { "source": 0 } });
    })
    .expect_err("ktx2")
    .to_string();
    assert!(e.contains("KHR_texture_basisu"), "{e}");

    // Features of the core specification mappa does not play: one warning each.
    let data = open_changed(|d| {
        d["animations"] = json!([{ "channels": [], "samplers": [] }]);
    })
    .expect("animated file");
    assert!(
        data.warnings.iter().any(|w| w.contains("animation")),
        "{:?}",
        data.warnings
    );
}

#[test]
fn the_files_camera_and_lights_are_the_scenes() {
    let data = open_changed(|d| {
        d["extensionsUsed"] = json!(["KHR_lights_punctual"]);
        d["cameras"] = json!([{ "type": "perspective",
            "perspective": { "yfov": 0.8, "znear": 0.1, "zfar": 50.0 } }]);
        // The sun node turned 90° about X: its -Z points down (-Y).
        d["extensions"] = json!({ "KHR_lights_punctual": { "lights": [
            { "type": "directional", "color": [1.0, 0.5, 0.25], "intensity": 2.0 }
        ] } });
        let nodes = d["nodes"].as_array_mut().expect("nodes");
        nodes.push(json!({ "camera": 0, "translation": [0.0, 1.0, 5.0] }));
        nodes.push(
            json!({ "extensions": { "KHR_lights_punctual": { "light": 0 } },
            "rotation": [-0.70710677, 0.0, 0.0, 0.70710677] }),
        );
        d["scenes"][0]["nodes"] = json!([0, 1, 2]);
    })
    .expect("camera and light");
    let c = data.camera;
    assert!(
        (c.position - Vec3::new(0.0, 1.0, 5.0)).length() < 1e-5,
        "{c:?}"
    );
    assert!(
        ((c.target - c.position).normalize() - Vec3::NEG_Z).length() < 1e-5,
        "a glTF camera looks down its -Z: {c:?}"
    );
    let Projection::Perspective { fov_y_deg } = c.projection else {
        panic!("perspective expected")
    };
    assert!((fov_y_deg - 0.8f32.to_degrees()).abs() < 1e-3);
    assert_eq!(
        data.lights.len(),
        1,
        "the file's light replaces the default rig"
    );
    let Light::Directional {
        direction,
        color,
        intensity,
    } = data.lights[0]
    else {
        panic!("directional expected")
    };
    assert!((direction - Vec3::NEG_Y).length() < 1e-5, "{direction}");
    // 2 lux as mappa's radiance E = I/π (its lights add π·f·E·(n·l)).
    assert_eq!(color, Vec3::new(1.0, 0.5, 0.25));
    assert!(
        (intensity - 2.0 / std::f32::consts::PI).abs() < 1e-6,
        "{intensity}"
    );

    // A light out of the extension's ranges is refused by name.
    let e = open_changed(|d| {
        d["extensionsUsed"] = json!(["KHR_lights_punctual"]);
        d["extensions"] = json!({ "KHR_lights_punctual": { "lights": [
            { "type": "point", "intensity": -2.0 }
        ] } });
        d["nodes"]
            .as_array_mut()
            .expect("nodes")
            .push(json!({ "extensions": { "KHR_lights_punctual": { "light": 0 } } }));
        d["scenes"][0]["nodes"] = json!([0, 1]);
    })
    .expect_err("a negative intensity")
    .to_string();
    assert!(e.contains("light 0") && e.contains("intensity -2"), "{e}");

    // A spot light keeps its cone (radians in the file, degrees in mappa), points down
    // its node's -Z and keeps its range.
    let spot = open_changed(|d| {
        d["extensionsUsed"] = json!(["KHR_lights_punctual"]);
        d["extensions"] = json!({ "KHR_lights_punctual": { "lights": [
            { "type": "spot", "range": 10.0,
              "spot": { "innerConeAngle": 0.3, "outerConeAngle": 0.6 } }
        ] } });
        d["nodes"].as_array_mut().expect("nodes").push(json!({
            "extensions": { "KHR_lights_punctual": { "light": 0 } },
            "translation": [0.0, 3.0, 0.0],
            "rotation": [-0.70710677, 0.0, 0.0, 0.70710677] }));
        d["scenes"][0]["nodes"] = json!([0, 1]);
    })
    .expect("spot light");
    let Light::Spot {
        position,
        direction,
        inner_deg,
        outer_deg,
        range,
        ..
    } = spot.lights[0]
    else {
        panic!("spot expected: {:?}", spot.lights[0])
    };
    assert!((position - Vec3::new(0.0, 3.0, 0.0)).length() < 1e-5);
    assert!((direction - Vec3::NEG_Y).length() < 1e-5, "{direction}");
    assert!((inner_deg - 0.3f32.to_degrees()).abs() < 1e-3);
    assert!((outer_deg - 0.6f32.to_degrees()).abs() < 1e-3);
    assert_eq!(range, 10.0);
    assert!(
        !spot.warnings.iter().any(|w| w.contains("range")),
        "{:?}",
        spot.warnings
    );
    // A range the specification does not allow is refused by name.
    let e = open_changed(|d| {
        d["extensionsUsed"] = json!(["KHR_lights_punctual"]);
        d["extensions"] = json!({ "KHR_lights_punctual": { "lights": [
            { "type": "point", "range": 0.0 }
        ] } });
        d["nodes"]
            .as_array_mut()
            .expect("nodes")
            .push(json!({ "extensions": { "KHR_lights_punctual": { "light": 0 } } }));
        d["scenes"][0]["nodes"] = json!([0, 1]);
    })
    .expect_err("a zero range")
    .to_string();
    assert!(e.contains("light 0") && e.contains("range 0"), "{e}");

    // Without a camera: one that frames the bounds from the front, and the default rig.
    let plain = open_changed(|_| {}).expect("plain");
    assert!(plain.camera.position.z > plain.camera.target.z);
    assert_eq!(plain.lights.len(), 2);
}

#[test]
fn camera_numbers_past_the_files_are_refused() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/assets/khronos/MultiUVTest/MultiUVTest.gltf");
    load_model_file(&path, false, Some(0)).expect("camera 0");
    let e = load_model_file(&path, false, Some(1))
        .expect_err("camera 1")
        .to_string();
    assert!(e.contains("--camera 1") && e.contains("1 camera(s)"), "{e}");
}

#[test]
fn simple_instancing_is_one_cube_drawn_125_times() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/assets/khronos/SimpleInstancing/SimpleInstancing.gltf");
    let data = load_model_file(&path, false, None).expect("SimpleInstancing");
    assert!(data.warnings.is_empty(), "{:?}", data.warnings);
    assert_eq!(data.meshes.len(), 1, "one part, one draw");
    // The file's cube once, 24 vertices and 12 triangles, and one transform per instance
    // (its TRANSLATION, ROTATION and SCALE), each in its own place.
    assert_eq!(data.meshes[0].triangle_count(), 12);
    let instances = &data.objects[0].instances;
    assert_eq!(instances.len(), 125);
    let centres: Vec<Vec3> = instances.iter().map(|m| m.w_axis.truncate()).collect();
    for (i, a) in centres.iter().enumerate() {
        for b in &centres[i + 1..] {
            assert!(a.distance(*b) > 1e-3, "two instances at {a}");
        }
    }
}

#[test]
fn instanced_nodes_render_as_the_same_nodes_written_out() {
    // crate.glb's cube placed three times (one of them mirrored by a negative scale): by
    // EXT_mesh_gpu_instancing on its node, and as three child nodes with the same
    // transforms (the specification's meaning of an instance: node transform × instance
    // transform). Both must give the same image.
    let (base, bin) = crate_parts();
    let translations: [[f32; 3]; 3] = [[-1.6, 0.0, 0.0], [0.0, 0.2, -1.0], [1.6, 0.3, 0.0]];
    let half = |deg: f32| (deg.to_radians() * 0.5).sin_cos();
    let (sy, cy) = half(30.0);
    let (sx, cx) = half(-25.0);
    let rotations: [[f32; 4]; 3] = [[0.0, 0.0, 0.0, 1.0], [0.0, sy, 0.0, cy], [sx, 0.0, 0.0, cx]];
    let scales: [[f32; 3]; 3] = [[1.0, 1.0, 1.0], [0.6, 1.3, 0.8], [-1.0, 1.0, 1.0]];
    let camera = json!({ "camera": 0, "translation": [0.0, 1.2, 6.0] });
    let cameras = json!([{ "type": "perspective",
        "perspective": { "yfov": 0.8, "znear": 0.1, "zfar": 50.0, "aspectRatio": 1.0 } }]);
    let node = json!({ "scale": [0.8, 0.8, 0.8], "translation": [0.0, 0.5, 0.0] });

    let mut instanced = base.clone();
    let mut data = bin.clone();
    let mut add_accessor = |doc: &mut serde_json::Value, values: &[f32], kind: &str, count| {
        let offset = data.len();
        data.extend(values.iter().flat_map(|f| f.to_le_bytes()));
        let views = doc["bufferViews"].as_array_mut().expect("views");
        views.push(json!({ "buffer": 0, "byteOffset": offset, "byteLength": values.len() * 4 }));
        let view = views.len() - 1;
        let accessors = doc["accessors"].as_array_mut().expect("accessors");
        accessors.push(
            json!({ "bufferView": view, "componentType": 5126, "count": count,
            "type": kind }),
        );
        accessors.len() - 1
    };
    let t = add_accessor(&mut instanced, translations.as_flattened(), "VEC3", 3);
    let r = add_accessor(&mut instanced, rotations.as_flattened(), "VEC4", 3);
    let sc = add_accessor(&mut instanced, scales.as_flattened(), "VEC3", 3);
    instanced["buffers"][0]["byteLength"] = json!(data.len());
    instanced["extensionsUsed"] = json!(["EXT_mesh_gpu_instancing"]);
    let mut holder = node.clone();
    holder["mesh"] = json!(0);
    holder["extensions"] = json!({ "EXT_mesh_gpu_instancing": {
        "attributes": { "TRANSLATION": t, "ROTATION": r, "SCALE": sc } } });
    instanced["nodes"] = json!([holder, camera]);
    instanced["scenes"] = json!([{ "nodes": [0, 1] }]);
    instanced["cameras"] = cameras.clone();

    let mut written = base.clone();
    let mut parent = node.clone();
    parent["children"] = json!([2, 3, 4]);
    let mut nodes = vec![parent, camera];
    for k in 0..3 {
        nodes.push(json!({ "mesh": 0, "translation": translations[k],
            "rotation": rotations[k], "scale": scales[k] }));
    }
    written["nodes"] = json!(nodes);
    written["scenes"] = json!([{ "nodes": [0, 1] }]);
    written["cameras"] = cameras;

    let dir = tempfile::tempdir().expect("temp dir");
    let open = |doc: &serde_json::Value, bin: &[u8], name: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, common::glb_from_parts(doc, bin)).expect("write");
        load_model_file(&path, false, None).expect(name)
    };
    let a = open(&instanced, &data, "instanced.glb");
    let b = open(&written, &bin, "written.glb");
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
    // Two instanced parts (the mirrored instance's mesh is mirrored once) against one
    // mesh of three baked copies.
    let counts: Vec<usize> = a.objects.iter().map(|o| o.instances.len()).collect();
    assert_eq!(counts, [2, 1]);
    assert_eq!(
        b.meshes[0].triangle_count(),
        3 * a.meshes[0].triangle_count()
    );
    const SIZE: u32 = 160;
    let (ia, ib) = (
        common::render(a, 0.0, SIZE, SIZE, false),
        common::render(b, 0.0, SIZE, SIZE, false),
    );
    let differing = ia
        .pixels()
        .zip(ib.pixels())
        .filter(|(p, q)| p.0.iter().zip(q.0).any(|(x, y)| x.abs_diff(y) > 8))
        .count();
    assert!(
        differing * 500 < (SIZE * SIZE) as usize,
        "{differing} pixels differ between the instanced and the written-out nodes"
    );
}

#[test]
fn texture_transforms_reach_each_texture() {
    let transform = json!({ "KHR_texture_transform": {
        "offset": [0.25, 0.5], "rotation": 1.5707964, "scale": [2.0, 3.0] } });
    let data = open_changed(|d| {
        d["extensionsUsed"] = json!(["KHR_texture_transform"]);
        d["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] =
            transform.clone();
    })
    .expect("transform");
    assert!(data.warnings.is_empty(), "{:?}", data.warnings);
    let m = data.materials.last().expect("material");
    // The base colour's own; the material's shared transform stays identity.
    let expected = mappa::math::texture_transform_affine(
        glam::Vec2::new(2.0, 3.0),
        std::f32::consts::FRAC_PI_2,
        glam::Vec2::new(0.25, 0.5),
    );
    assert!(m.map_uv[0].abs_diff_eq(expected, 1e-6), "{:?}", m.map_uv[0]);
    assert_eq!(m.map_uv[1..], [glam::Affine2::IDENTITY; 4]);
    assert_eq!(
        (m.uv_scale, m.uv_offset, m.uv_rotation),
        (glam::Vec2::ONE, glam::Vec2::ZERO, 0.0)
    );
    // Its texCoord replaces the texture's own set.
    let data = open_changed(|d| {
        d["extensionsUsed"] = json!(["KHR_texture_transform"]);
        d["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] =
            json!({ "KHR_texture_transform": { "texCoord": 1 } });
    })
    .expect("texCoord override");
    assert_eq!(data.materials.last().expect("material").uv_sets[0], 1);
    let e = open_changed(|d| {
        d["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] =
            json!({ "KHR_texture_transform": { "scale": [1e9, 1.0] } });
    })
    .expect_err("an absurd scale")
    .to_string();
    assert!(
        e.contains("KHR_texture_transform") && e.contains("scale"),
        "{e}"
    );
}

/// A unit quad facing +Z (UV (0, 0) at its top left, v down the image) seen by an
/// orthographic camera that fills the image with it, written as `quad.gltf` beside
/// `quad.bin`, with the materials, textures and images given.
fn write_quad_gltf(dir: &Path, extensions: &[&str], material: serde_json::Value, images: &[&str]) {
    let positions: [[f32; 3]; 4] = [[-1., 1., 0.], [1., 1., 0.], [-1., -1., 0.], [1., -1., 0.]];
    let uvs: [[f32; 2]; 4] = [[0., 0.], [1., 0.], [0., 1.], [1., 1.]];
    let indices: [u16; 6] = [0, 2, 1, 1, 2, 3];
    let mut bin: Vec<u8> = Vec::new();
    bin.extend(positions.iter().flatten().flat_map(|f| f.to_le_bytes()));
    bin.extend(uvs.iter().flatten().flat_map(|f| f.to_le_bytes()));
    bin.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    std::fs::write(dir.join("quad.bin"), &bin).expect("bin");
    let textures: Vec<_> = (0..images.len())
        .map(|i| json!({ "source": i, "sampler": 0 }))
        .collect();
    let images: Vec<_> = images.iter().map(|uri| json!({ "uri": uri })).collect();
    let doc = json!({
        "asset": { "version": "2.0" },
        "extensionsUsed": extensions,
        "scene": 0,
        "scenes": [{ "nodes": [0, 1] }],
        "nodes": [
            { "mesh": 0 },
            { "camera": 0, "translation": [0.0, 0.0, 5.0] }
        ],
        "cameras": [{ "type": "orthographic",
            "orthographic": { "xmag": 1.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0 } }],
        "meshes": [{ "primitives": [{
            "attributes": { "POSITION": 0, "TEXCOORD_0": 1 }, "indices": 2, "material": 0 }] }],
        "materials": [material],
        "textures": textures,
        "images": images,
        "samplers": [{ "magFilter": 9728, "minFilter": 9728 }],
        "buffers": [{ "uri": "quad.bin", "byteLength": bin.len() }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": 48 },
            { "buffer": 0, "byteOffset": 48, "byteLength": 32 },
            { "buffer": 0, "byteOffset": 80, "byteLength": 12 }
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
              "min": [-1.0, -1.0, 0.0], "max": [1.0, 1.0, 0.0] },
            { "bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2" },
            { "bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR" }
        ]
    });
    std::fs::write(dir.join("quad.gltf"), doc.to_string()).expect("gltf");
}

#[test]
fn each_texture_reads_through_its_own_transform() {
    // An unlit quad whose base colour is a red checker and whose emissive map is a green
    // one, each with its own KHR_texture_transform: every pixel's red channel shows the
    // cell the base colour's transform of its UV names, and its green the cell the
    // emissive's transform names (`math::texture_transform`, the extension's formula).
    let dir = tempfile::tempdir().expect("temp dir");
    for (name, channel) in [("red.png", 0), ("green.png", 1)] {
        let checker = mappa::gpu::RgbaImage::from_fn(2, 2, |x, y| {
            let mut p = [0, 0, 0, 255];
            if (x + y) % 2 == 0 {
                p[channel] = 255;
            }
            p.into()
        });
        checker.save(dir.path().join(name)).expect("png");
    }
    let (s0, r0, o0) = ([1.5f32, 0.75], 0.5f32, [0.1f32, 0.3]);
    let (s1, r1, o1) = ([0.6f32, 2.0], -0.8f32, [0.2f32, -0.1]);
    let info = |index: u32, s: [f32; 2], r: f32, o: [f32; 2]| {
        json!({ "index": index, "extensions": { "KHR_texture_transform": {
            "scale": s, "rotation": r, "offset": o } } })
    };
    write_quad_gltf(
        dir.path(),
        &["KHR_texture_transform", "KHR_materials_unlit"],
        json!({
            "pbrMetallicRoughness": { "baseColorTexture": info(0, s0, r0, o0) },
            "emissiveTexture": info(1, s1, r1, o1),
            "emissiveFactor": [1.0, 1.0, 1.0],
            "extensions": { "KHR_materials_unlit": {} }
        }),
        &["red.png", "green.png"],
    );
    let data = load_model_file(&dir.path().join("quad.gltf"), false, None).expect("quad");
    assert!(data.warnings.is_empty(), "{:?}", data.warnings);
    const SIZE: u32 = 64;
    let image = common::render(data, 0.0, SIZE, SIZE, false);
    let lit = |uv: glam::Vec2, s: [f32; 2], r: f32, o: [f32; 2]| {
        common::on_white_cell(mappa::math::texture_transform(uv, s.into(), r, o.into()))
    };
    let (mut same, mut total) = (0, 0);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let uv = glam::Vec2::new(
                (x as f32 + 0.5) / SIZE as f32,
                (y as f32 + 0.5) / SIZE as f32,
            );
            let p = image.get_pixel(x, y);
            total += 2;
            same += usize::from(lit(uv, s0, r0, o0) == (p[0] > 127));
            same += usize::from(lit(uv, s1, r1, o1) == (p[1] > 127));
        }
    }
    // Pixels on a cell edge may round either way.
    assert!(
        same * 100 > total * 97,
        "{same} of {total} channels show the expected cell"
    );
}

#[test]
fn a_node_scaled_to_nothing_is_skipped_and_said() {
    let data = open_changed(|d| {
        let nodes = d["nodes"].as_array_mut().expect("nodes");
        nodes.push(json!({ "mesh": 0, "scale": [0.0, 0.0, 0.0], "translation": [2.0, 0.0, 0.0] }));
        d["scenes"][0]["nodes"] = json!([0, 1]);
    })
    .expect("one node still draws");
    assert!(
        data.warnings
            .iter()
            .any(|w| w.contains("nodes [1] have a zero scale")),
        "{:?}",
        data.warnings
    );
    let (_, hi) = data.meshes[0].bounds();
    assert!(hi.x < 1.0, "the hidden copy at x = 2 is not in the mesh");
}

/// Appends `bytes` to the binary chunk (4-byte aligned) as a new buffer view; its index.
fn add_view(
    doc: &mut serde_json::Value,
    bin: &mut Vec<u8>,
    bytes: &[u8],
    stride: Option<usize>,
) -> usize {
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut view = json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len() });
    if let Some(s) = stride {
        view["byteStride"] = json!(s);
    }
    bin.extend_from_slice(bytes);
    doc["buffers"][0]["byteLength"] = json!(bin.len());
    let views = doc["bufferViews"].as_array_mut().expect("views");
    views.push(view);
    views.len() - 1
}

fn open_parts(doc: &serde_json::Value, bin: &[u8]) -> mappa::error::Result<SceneData> {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("model.glb");
    std::fs::write(&path, common::glb_from_parts(doc, bin)).expect("write");
    load_model_file(&path, false, None)
}

#[test]
fn sparse_accessors_substitute_their_values() {
    // Vertex 0 of the crate's positions moved by one sparse substitution (the crate node
    // scales by 0.8 and lifts by 0.5): its top reaches 0.8 · 3 + 0.5 = 2.9.
    let (mut doc, mut bin) = crate_parts();
    let indices = add_view(&mut doc, &mut bin, &[0u8], None);
    let values: Vec<u8> = [0.5f32, 3.0, 0.5]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    let values = add_view(&mut doc, &mut bin, &values, None);
    doc["accessors"][0]["sparse"] = json!({ "count": 1,
        "indices": { "bufferView": indices, "componentType": 5121 },
        "values": { "bufferView": values } });
    doc["accessors"][0]["max"] = json!([0.5, 3.0, 0.5]);
    let data = open_parts(&doc, &bin).expect("sparse positions");
    let (_, hi) = data.meshes[0].bounds();
    assert!((hi.y - 2.9).abs() < 1e-5, "{hi}");
    // An index past the accessor's count is refused by name.
    let mut bad = doc.clone();
    bad["accessors"][0]["sparse"]["count"] = json!(25);
    let e = open_parts(&bad, &bin)
        .expect_err("count past the accessor's")
        .to_string();
    assert!(e.contains("sparse.count 25"), "{e}");
}

#[test]
fn quantized_positions_decode_as_the_extension_says() {
    // The crate's positions as normalised shorts, c = round(p · 32767): the extension
    // decodes c / 32767, so the bounds stay those of the float file.
    let (mut doc, mut bin) = crate_parts();
    let view = &doc["bufferViews"][0];
    let (offset, length) = (
        view["byteOffset"].as_u64().unwrap_or(0) as usize,
        view["byteLength"].as_u64().expect("length") as usize,
    );
    let floats: Vec<f32> = bin[offset..offset + length]
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    let mut shorts = Vec::new();
    for p in floats.chunks_exact(3) {
        for c in p {
            shorts.extend(((c * 32767.0).round() as i16).to_le_bytes());
        }
        shorts.extend([0, 0]); // elements padded to 8 bytes (4-byte alignment)
    }
    let view = add_view(&mut doc, &mut bin, &shorts, Some(8));
    doc["accessors"][0]["bufferView"] = json!(view);
    doc["accessors"][0]["componentType"] = json!(5122);
    doc["accessors"][0]["normalized"] = json!(true);
    let e = open_parts(&doc, &bin)
        .expect_err("shorts without the extension")
        .to_string();
    assert!(e.contains("not allowed"), "{e}");
    doc["extensionsUsed"] = json!(["KHR_mesh_quantization"]);
    doc["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
    let data = open_parts(&doc, &bin).expect("quantized positions");
    let (lo, hi) = data.meshes[0].bounds();
    assert!((lo - Vec3::new(-0.4, 0.1, -0.4)).length() < 1e-4, "{lo}");
    assert!((hi - Vec3::new(0.4, 0.9, 0.4)).length() < 1e-4, "{hi}");
}
