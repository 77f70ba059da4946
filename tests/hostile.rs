//! Hostile but realistic inputs: glTF URIs that try to leave the scene's folder, meshes that
//! crashed the loaders, graphs and times that made work unbounded, numbers that rendered
//! silently wrong, and the messages that named such inputs. Each test failed before the fix
//! it guards (see the regression inputs in tests/fuzz/regressions).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use base64::Engine;
use mappa::assets::{AssetRoot, load_gltf, load_obj};
use mappa::scene::{load_scene_file, load_scene_str};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The test GLB's JSON and binary chunks.
fn crate_parts() -> (serde_json::Value, Vec<u8>) {
    common::glb_parts(&std::fs::read(repo().join("tests/assets/crate.glb")).unwrap())
}

/// A folder layout: `outside/secret.bin` (+ `secret.png`) and `scene/` holding the glTF
/// under test, beside the tested root `scene/`.
struct Layout {
    _dir: tempfile::TempDir,
    outside: PathBuf,
    scene: PathBuf,
}

fn layout() -> Layout {
    let dir = tempfile::tempdir().unwrap();
    let outside = dir.path().join("outside");
    let scene = dir.path().join("scene");
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::create_dir_all(scene.join("sub")).unwrap();
    let (_, bin) = crate_parts();
    std::fs::write(outside.join("secret.bin"), &bin).unwrap();
    std::fs::copy(
        repo().join("docs/example/tiles.png"),
        outside.join("secret.png"),
    )
    .unwrap();
    Layout {
        _dir: dir,
        outside,
        scene,
    }
}

fn root(dir: &Path, allow_outside: bool) -> AssetRoot {
    AssetRoot::Dir {
        root: dir.to_path_buf(),
        allow_outside,
    }
}

/// The crate glTF with its buffer at `buffer_uri` and, when given, an image URI for the
/// base colour texture.
fn gltf_with(buffer_uri: &str, image_uri: Option<&str>) -> Vec<u8> {
    let (mut doc, bin) = crate_parts();
    doc["buffers"][0]["uri"] = buffer_uri.into();
    if buffer_uri == "data" {
        doc["buffers"][0]["uri"] = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&bin)
        )
        .into();
    }
    if let Some(uri) = image_uri {
        doc["images"][0] = serde_json::json!({ "uri": uri });
    }
    serde_json::to_vec(&doc).unwrap()
}

/// Every URI form that escaped the folder before, as a buffer and as an image.
#[test]
fn gltf_uris_cannot_leave_the_scene_folder() {
    let l = layout();
    let outside = l.outside.display().to_string();
    let forms = [
        format!("file://{outside}/secret.BIN"),
        "file:///etc/passwd".to_string(),
        "%2e%2e/outside/secret.BIN".to_string(),
        "..%2Foutside%2Fsecret.BIN".to_string(),
        format!("{}/secret.BIN", outside.replace('/', "%2F")),
        "%2e%2e/%2e%2e/%2e%2e/%2e%2e/%2e%2e/%2e%2e/etc/passwd".to_string(),
        "sub/%2e%2e/%2e%2e/outside/secret.BIN".to_string(),
        "http://example.com/secret.BIN".to_string(),
    ];
    for form in &forms {
        for as_image in [false, true] {
            let (buffer, image) = if as_image {
                let img = form.replace("secret.BIN", "secret.png");
                ("data".to_string(), Some(img))
            } else {
                (form.replace("secret.BIN", "secret.bin"), None)
            };
            let file = gltf_with(&buffer, image.as_deref());
            std::fs::write(l.scene.join("model.gltf"), &file).unwrap();
            let shown = image.clone().unwrap_or(buffer.clone());
            let e = load_gltf(&file, &root(&l.scene, false), "model.gltf")
                .map(|_| ())
                .expect_err(&format!("{shown} was followed outside the folder"))
                .to_string();
            assert!(
                e.contains(&shown),
                "the error names the URI as written: {e}"
            );
            assert!(
                !e.contains("6144") && !e.contains("bytes"),
                "the error describes the outside file: {e}"
            );
        }
    }
    // With --allow-outside-assets the forms that name an existing file load it.
    for form in [
        format!("file://{outside}/secret.bin"),
        "%2e%2e/outside/secret.bin".to_string(),
        "..%2Foutside%2Fsecret.bin".to_string(),
    ] {
        let file = gltf_with(&form, None);
        load_gltf(&file, &root(&l.scene, true), "model.gltf")
            .unwrap_or_else(|e| panic!("{form} with the flag: {e}"));
        let image = form.replace("secret.bin", "secret.png");
        let file = gltf_with("data", Some(&image));
        let model = load_gltf(&file, &root(&l.scene, true), "model.gltf")
            .unwrap_or_else(|e| panic!("{image} with the flag: {e}"));
        assert_eq!(
            model.base_color_texture.unwrap().width,
            32,
            "the outside image"
        );
    }
}

/// Percent-encoded spellings of a link's name are held to the link rule, and relative
/// `file:` URIs resolve against the glTF file's folder, not the working directory.
#[test]
fn links_and_relative_file_uris_follow_the_folder_rule() {
    let l = layout();
    std::os::unix::fs::symlink(l.outside.join("secret.bin"), l.scene.join("link_out.bin")).unwrap();
    let (_, bin) = crate_parts();
    std::fs::write(l.scene.join("sub/inside.bin"), &bin).unwrap();
    for uri in ["link_out.bin", "link%5Fout.bin", "file:link_out.bin"] {
        let file = gltf_with(uri, None);
        let e = load_gltf(&file, &root(&l.scene, false), "model.gltf")
            .map(|_| ())
            .expect_err(uri)
            .to_string();
        assert!(e.contains(uri), "{e}");
    }
    // Relative file: URI with the flag: next to the glTF file (in sub/).
    let file = gltf_with("file:inside.bin", None);
    load_gltf(&file, &root(&l.scene, true), "sub/model.gltf").expect("file:inside.bin in sub/");
    // Percent-encoded inside names still work without the flag.
    let file = gltf_with("%69nside.bin", None);
    load_gltf(&file, &root(&l.scene, false), "sub/model.gltf").expect("%69nside.bin");
}

#[test]
fn meshes_that_crashed_the_loaders_are_errors() {
    for (obj, what) in [
        ("v 0 0 0\nv 1 0 0\nf 1 2\n", "face of two vertices"),
        ("v 0 0 0\nf 1\n", "face of one vertex"),
        (
            "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n",
            "triangle of one point",
        ),
        ("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "triangle on a line"),
    ] {
        let e = load_obj(obj.as_bytes(), Path::new("bad.obj"))
            .expect_err(what)
            .to_string();
        assert!(e.starts_with("bad.obj:"), "{what}: {e}");
    }
    // A degenerate triangle beside a good one is dropped; the good one stays.
    let mesh = load_obj(
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 1 2\n",
        Path::new("mixed.obj"),
    )
    .unwrap();
    assert_eq!(mesh.triangle_count(), 1);
}

/// Regression glTF files (made from the test GLB): each is a clear error naming the file.
#[test]
fn malformed_gltf_files_are_errors_naming_the_file() {
    let dir = repo().join("tests/fuzz/regressions");
    for (file, expect) in [
        ("node-scale-zero.gltf", "degenerate"),
        ("accessor-99.gltf", "model.gltf"),
        ("accessors-missing.gltf", "model.gltf"),
        ("node-cycle-self.gltf", "reached twice"),
        ("node-cycle-pair.gltf", "reached twice"),
        ("index-count-huge.gltf", "do not fit"),
        ("view-length-2e31.gltf", "does not fit its buffer"),
        ("position-unsigned-byte.gltf", "not allowed"),
        ("accessor-count-zero.gltf", "count is 0"),
    ] {
        let bytes = std::fs::read(dir.join(file)).unwrap();
        let e = load_gltf(&bytes, &root(&dir, false), "model.gltf")
            .map(|_| ())
            .expect_err(file)
            .to_string();
        assert!(e.contains("model.gltf"), "{file}: {e}");
        assert!(e.contains(expect), "{file}: expected {expect:?} in {e}");
    }
}

fn scene_error(text: &str) -> String {
    load_scene_str(text, Path::new("s.toml"), &AssetRoot::Embedded(&[]))
        .map(|_| ())
        .expect_err(text)
        .to_string()
}

#[test]
fn numbers_that_rendered_silently_wrong_are_refused_with_their_place() {
    for (text, expect) in [
        (
            "[camera]\norbit_speed = inf\n",
            "s.toml:2:15: camera.orbit_speed",
        ),
        (
            "[environment]\nsource = { kind = \"sky\", sun_size = nan }\n",
            "environment.source.sun_size",
        ),
        (
            "[environment]\nsource = { kind = \"sky\", zenith = [nan, 0, 0] }\n",
            "environment.source.zenith[0]",
        ),
        (
            "[environment]\nsource = { kind = \"sky\", size = 4096, sun_direction = [nan, 1, 0] }\n",
            "environment.source.sun_direction[0]",
        ),
        (
            "[materials.m]\nbase_color = [1, -1, 0, 1]\n",
            "materials.m.base_color[1]: expected 0..=1000, got -1",
        ),
        (
            "[materials.m]\nspecular = [-9.2e18, 0, 0]\n",
            "materials.m.specular[0]",
        ),
        (
            "[camera]\nnear = 1e-30\nfar = 1e30\n",
            "camera.far: expected (0, 1e7], got 1e30",
        ),
        (
            "[camera]\nnear = 1e-30\n",
            "camera.near: expected 0.0001..=1e5, got 1e-30",
        ),
        ("[camera]\nnear = 0.001\nfar = 1e5\n", "camera.far"),
        (
            "[textures.c]\nprocedural = { kind = \"checker\", cells = 0 }\n",
            "textures.c.procedural.cells: expected 1..=4096, got 0",
        ),
        (
            "[textures.b]\nprocedural = { kind = \"bricks\", rows = 0 }\n",
            "textures.b.procedural.rows",
        ),
        (
            "[[lights]]\nkind = \"point\"\nposition = [0, 1, 0]\ncolor = [inf, 1, 1]\n",
            "lights[0].color[0]",
        ),
        (
            "[[impostors]]\nobject = \"x\"\natlas = 1\nresolution = 513\n",
            "impostors[0].atlas: expected 0..=16, not 1, got 1",
        ),
        (
            "[[objects]]\nmesh = { kind = \"cube\" }\nprobe = { size = 2049 }\n",
            "objects[0].probe.size",
        ),
    ] {
        let e = scene_error(text);
        assert!(e.contains(expect), "expected {expect:?} in {e}");
    }
}

#[test]
fn unbounded_particle_times_and_totals_are_refused_before_work() {
    let e = scene_error("[scene]\npreview_time = 100000\n[[particles]]\npreset = \"fire\"\n");
    assert!(
        e.contains("simulation steps") && e.contains("100000"),
        "{e}"
    );
    let data = load_scene_str(
        "[[particles]]\npreset = \"fire\"\n",
        Path::new("s.toml"),
        &AssetRoot::Embedded(&[]),
    )
    .unwrap();
    for t in [1.0e6, 1.0e30, -1.0, f32::NAN] {
        assert!(data.check_time(t).is_err(), "t = {t}");
    }
    assert!(data.check_time(10.0).is_ok());
    let group = "[[billboards]]\ntexture = \"t\"\nscatter = { count = 4000000, min = [0, 0, 0], \
                 max = [1, 1, 1] }\ngrid = { count = 4000000, min = [0, 0, 0], max = [1, 1, 1] }\n";
    let text = format!(
        "[textures.t]\nprocedural = {{ kind = \"soft_disc\", size = 4 }}\n{}",
        group.repeat(4)
    );
    let e = scene_error(&text);
    assert!(
        e.contains("32000000 instances") && e.contains("limit"),
        "{e}"
    );
}

#[test]
fn a_fifo_asset_is_refused_without_blocking() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.png");
    let status = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(status.success());
    std::fs::write(
        dir.path().join("scene.toml"),
        "[textures.t]\npath = \"pipe.png\"\n",
    )
    .unwrap();
    let e = load_scene_file(&dir.path().join("scene.toml"), false)
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a regular file"), "{e}");
    // The scene file itself may not be a FIFO either.
    let e = load_scene_file(&fifo, false)
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a regular file"), "{e}");
}

#[test]
fn messages_name_cycles_escape_hidden_characters_and_locate_bad_utf8() {
    let e = scene_error(
        "[textures.a]\nprocedural = { kind = \"normal_from_height\", height = \"b\" }\n\
         [textures.b]\nprocedural = { kind = \"normal_from_height\", height = \"a\" }\n",
    );
    assert!(
        e.contains("cycle") && e.contains("\"a\" -> \"b\" -> \"a\""),
        "{e}"
    );

    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.toml");
    std::fs::write(&scene, b"[scene]\ntitle = \"ok\"\n[camera]\nfov_y = \xff\n").unwrap();
    let e = load_scene_file(&scene, false)
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("scene.toml:4:9:") && e.contains("UTF-8"), "{e}");

    std::fs::write(
        &scene,
        "[textures.t]\npath = \"evil\u{202e}gnp.png\\u0007\"\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_mappa"))
        .args(["render", "scene.toml", "-o", "out.png"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        !err.chars().any(|c| c == '\u{202e}' || c == '\u{7}'),
        "raw hidden characters in {err:?}"
    );
    assert!(err.contains("\\u{202e}") && err.contains("\\u{7}"), "{err}");
}

#[test]
fn a_closed_stdout_ends_the_program_quietly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_mappa"))
        .arg("list")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Close the reading end at once: every line mappa prints then meets a closed pipe.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !err.contains("Broken pipe") && !err.contains("panicked"),
        "{err}"
    );
    use std::os::unix::process::ExitStatusExt;
    assert!(
        out.status.code() == Some(0) || out.status.signal() == Some(13),
        "{:?}",
        out.status
    );
}

/// Times and sizes given on the command line obey the same rules, in one sentence each,
/// before any frame is written.
#[test]
fn command_line_times_and_sizes_are_refused_before_any_output() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["--time", "1e6"][..],
        &["--time", "1e30"],
        &["--time=-1"],
        &["--fps", "1e-9", "--frames", "2"],
        &["--size", "16384x16384"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_mappa"))
            .args(["render", "fire", "-o", "out.png"])
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: one line, got {err}");
        assert!(
            err.contains("simulation steps")
                || err.contains(">= 0")
                || err.contains("target memory"),
            "{args:?}: {err}"
        );
        let written: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(written.is_empty(), "{args:?} left {written:?}");
    }
}
