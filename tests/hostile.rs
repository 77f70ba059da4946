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
        assert_eq!(model.images[0].width, 32, "the outside image");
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
        ("index-count-huge.gltf", "1333333333 triangles"),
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

/// The error of loading the scene file at `path` (which must fail).
fn file_error(path: &Path) -> String {
    load_scene_file(path, false)
        .map(|_| ())
        .expect_err(&format!("{} is refused", path.display()))
        .to_string()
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
    let e = file_error(&dir.path().join("scene.toml"));
    assert!(e.contains("not a regular file"), "{e}");
    // The scene file itself may not be a FIFO either.
    let e = file_error(&fifo);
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
    let e = file_error(&scene);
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

/// Builds, under `base`, a file whose real path is longer than PATH_MAX (4096 bytes) and a
/// chain of two links that reaches it from `base/scene/<name>`: `scene/<name>` → `../mid2`
/// → `mid/<names>/secret` where `mid` → `deep/<names>`. Every link's text is shorter than
/// PATH_MAX; only the resolved path is too long, so `realpath` fails while `open` succeeds.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn long_path_link(base: &Path, name: &str, contents: &[u8]) -> PathBuf {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let level = "n".repeat(250);
    // No path past PATH_MAX can be named: the folders are made one level at a time, each
    // relative to the open folder above it.
    std::fs::create_dir(base.join("deep")).unwrap();
    let deep = CString::new(base.join("deep").as_os_str().as_bytes()).unwrap();
    let step = CString::new(level.as_bytes()).unwrap();
    let secret = CString::new("secret").unwrap();
    // SAFETY: plain POSIX calls on NUL-terminated names and descriptors this function owns.
    unsafe {
        let mut dir = libc::open(deep.as_ptr(), libc::O_DIRECTORY | libc::O_RDONLY);
        assert!(dir >= 0);
        for _ in 0..17 {
            assert_eq!(libc::mkdirat(dir, step.as_ptr(), 0o755), 0);
            let next = libc::openat(dir, step.as_ptr(), libc::O_DIRECTORY | libc::O_RDONLY);
            assert!(next >= 0);
            libc::close(dir);
            dir = next;
        }
        let file = libc::openat(
            dir,
            secret.as_ptr(),
            libc::O_CREAT | libc::O_WRONLY,
            0o644 as libc::c_uint,
        );
        assert!(file >= 0);
        let written = libc::write(file, contents.as_ptr().cast(), contents.len());
        assert_eq!(written, contents.len() as isize);
        libc::close(file);
        libc::close(dir);
    }
    let levels = |n: usize| vec![level.as_str(); n].join("/");
    std::os::unix::fs::symlink(format!("deep/{}", levels(9)), base.join("mid")).unwrap();
    std::os::unix::fs::symlink(format!("mid/{}/secret", levels(8)), base.join("mid2")).unwrap();
    let scene = base.join("scene");
    std::fs::create_dir_all(&scene).unwrap();
    std::os::unix::fs::symlink("../mid2", scene.join(name)).unwrap();
    scene
}

#[test]
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn a_link_to_a_path_longer_than_path_max_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (_, bin) = crate_parts();
    let scene = long_path_link(dir.path(), "secret.bin", &bin);
    // The hostile layout works: the kernel opens the file, realpath cannot name it.
    assert_eq!(std::fs::read(scene.join("secret.bin")).unwrap(), bin);
    assert!(scene.join("secret.bin").canonicalize().is_err());

    let e = root(&scene, false)
        .read("secret.bin")
        .unwrap_err()
        .to_string();
    assert!(e.contains("cannot be resolved"), "{e}");
    // The same file as a glTF buffer URI.
    let gltf = gltf_with("secret.bin", None);
    std::fs::write(scene.join("model.gltf"), &gltf).unwrap();
    let e = load_gltf(&gltf, &root(&scene, false), "model.gltf")
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("buffer 0") && e.contains("cannot be resolved"),
        "{e}"
    );
    // And as a scene's texture path, with the field named.
    std::fs::write(
        scene.join("scene.toml"),
        "[textures.t]\npath = \"secret.bin\"\n",
    )
    .unwrap();
    let e = file_error(&scene.join("scene.toml"));
    assert!(
        e.contains("scene.toml:2:") && e.contains("cannot be resolved"),
        "{e}"
    );
}

#[test]
fn bake_normal_reads_only_regular_files() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.png");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    for input in [fifo.as_path(), Path::new("/dev/zero")] {
        let out = Command::new(env!("CARGO_BIN_EXE_mappa"))
            .arg("bake-normal")
            .arg(input)
            .arg("-o")
            .arg(dir.path().join("out.png"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{stderr}");
        assert!(stderr.contains("not a regular file"), "{stderr}");
        assert!(!dir.path().join("out.png").exists());
    }
}

/// Every table kind of docs/scene-format.md, with `@` where a field is put, the dotted name
/// the message must give that table, and one of its number fields (for a wrong type).
const TABLE_KINDS: &[(&str, &str, Option<&str>)] = &[
    ("[scene]\n@\n", "scene", Some("preview_time")),
    ("[camera]\n@\n", "camera", Some("fov_y")),
    (
        "[[lights]]\nkind = \"directional\"\n@\n",
        "lights[0]",
        Some("intensity"),
    ),
    (
        "[camera]\n[[lights]]\nkind = \"point\"\n@\n",
        "lights[0]",
        Some("intensity"),
    ),
    (
        "[environment]\n@\nsource = { kind = \"sky\" }\n",
        "environment",
        None,
    ),
    (
        "[environment]\nsource = { kind = \"sky\", @ }\n",
        "environment.source",
        Some("size"),
    ),
    (
        "[environment]\nsource = { kind = \"equirect\", path = \"a.hdr\", @ }\n",
        "environment.source",
        Some("size"),
    ),
    (
        "[environment]\nsource = { kind = \"faces\", paths = [], @ }\n",
        "environment.source",
        None,
    ),
    (
        "[textures.t]\npath = \"a.png\"\n@\n",
        "textures.t",
        Some("anisotropy"),
    ),
    (
        "[textures.t]\nprocedural = { kind = \"checker\", @ }\n",
        "textures.t.procedural",
        Some("size"),
    ),
    (
        "[textures.t]\nprocedural = { kind = \"noise\", @ }\n",
        "textures.t.procedural",
        Some("cells"),
    ),
    ("[materials.m]\n@\n", "materials.m", Some("shininess")),
    (
        "[materials.m]\nparallax = { @ }\n",
        "materials.m.parallax",
        Some("steps"),
    ),
    (
        "[materials.m]\ndisplacement = { @ }\n",
        "materials.m.displacement",
        Some("scale"),
    ),
    ("[[objects]]\n@\n", "objects[0]", Some("orbit")),
    (
        "[[objects]]\nmesh = { kind = \"plane\", @ }\n",
        "objects[0].mesh",
        Some("subdivisions"),
    ),
    (
        "[[objects]]\nmesh = { kind = \"sphere\", @ }\n",
        "objects[0].mesh",
        Some("rings"),
    ),
    (
        "[[objects]]\nmesh = { kind = \"torus\", @ }\n",
        "objects[0].mesh",
        Some("sides"),
    ),
    (
        "[[objects]]\nmesh = { kind = \"gltf\", path = \"a.glb\", @ }\n",
        "objects[0].mesh",
        None,
    ),
    (
        "[[objects]]\nprobe = { @ }\n",
        "objects[0].probe",
        Some("size"),
    ),
    (
        "[[objects]]\nmirror = { @ }\n",
        "objects[0].mirror",
        Some("reflectivity"),
    ),
    (
        "[[billboards]]\ntexture = \"t\"\n@\n",
        "billboards[0]",
        Some("cutoff"),
    ),
    (
        "[[billboards]]\ntexture = \"t\"\nscatter = { @ }\n",
        "billboards[0].scatter",
        Some("count"),
    ),
    (
        "[[sprites]]\ntexture = \"t\"\n@\n",
        "sprites[0]",
        Some("scale"),
    ),
    (
        "[[impostors]]\nobject = \"o\"\n@\n",
        "impostors[0]",
        Some("resolution"),
    ),
    (
        "[lens_flare]\nlight = 0\n@\n",
        "lens_flare",
        Some("intensity"),
    ),
    ("[[particles]]\n@\n", "particles[0]", Some("capacity")),
    (
        "[[particles]]\nturbulence = { @ }\n",
        "particles[0].turbulence",
        Some("frequency"),
    ),
    (
        "[[particles]]\nneighbours = { @ }\n",
        "particles[0].neighbours",
        Some("radius"),
    ),
    (
        "[[particles]]\n[[particles]]\n[[particles.emitters]]\n@\n",
        "particles[1].emitters[0]",
        Some("rate"),
    ),
];

#[test]
fn an_unknown_field_or_a_wrong_type_is_named_at_its_own_table_and_line() {
    let root = root(&repo().join("tests/assets"), false);
    for (template, table, number) in TABLE_KINDS {
        let line = template[..template.find('@').unwrap()]
            .matches('\n')
            .count()
            + 1;
        let mut cases = vec![("bogus_field = 1", "bogus_field", "unknown field")];
        if let Some(key) = number {
            cases.push((
                Box::leak(format!("{key} = \"x\"").into_boxed_str()),
                key,
                "invalid type",
            ));
        }
        for (field, key, what) in cases {
            let text = template.replace('@', field);
            let e = load_scene_str(&text, Path::new("t.toml"), &root)
                .map(|_| ())
                .unwrap_err()
                .to_string();
            let place = format!("t.toml:{line}:");
            let name = format!("{table}.{key}: {what}");
            assert!(
                e.contains(&place) && e.contains(&name),
                "{text:?}: expected {place} … {name}, got {e}"
            );
        }
    }
}

#[test]
fn small_files_that_ask_for_big_memory_or_work_are_refused_before_it() {
    let dir = repo().join("tests/fuzz/regressions");
    for (file, expect) in [
        // One 32 KB PNG whose header says 16384²: charged from the header, never decoded.
        (
            "faces-bomb.toml",
            "the Png image is 16384x16384, 1.0 GiB once decoded",
        ),
        ("textures-bomb-12.toml", "over mappa's limit of 2.0 GiB"),
        // The count is checked before any face is read.
        (
            "faces-100.toml",
            "expected 6 images (+x, -x, +y, -y, +z, -z), found 100",
        ),
        ("plane-2048.toml", "objects[0].mesh: 8388608 triangles"),
        (
            "spheres-12.toml",
            "mappa draws at most 4194304 triangles a frame",
        ),
        ("particles-work.toml", "100000 steps × about"),
        (
            "neighbours-wide.toml",
            "lower capacity, neighbours.radius or the time",
        ),
    ] {
        let e = file_error(&dir.join(file));
        assert!(e.contains(expect), "{file}: expected {expect:?} in {e}");
    }
    // A 16384×8192 HDR is within the side limit; its refusal names sizes and the limit.
    let tmp = tempfile::tempdir().unwrap();
    // Its header and the start of its first scanline (the decoder reads one to open it).
    let mut hdr = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 8192 +X 16384\n".to_vec();
    hdr.extend(std::iter::repeat_n(0x80u8, 1 << 16));
    std::fs::write(tmp.path().join("big.hdr"), hdr).unwrap();
    std::fs::write(
        tmp.path().join("s.toml"),
        "[environment]\nsource = { kind = \"equirect\", path = \"big.hdr\", size = 256 }\n",
    )
    .unwrap();
    let e = file_error(&tmp.path().join("s.toml"));
    assert!(
        e.contains("16384x8192")
            && e.contains("2.0 GiB")
            && e.contains("limit")
            && !e.contains("corrupt"),
        "{e}"
    );
}

#[test]
fn a_gltf_index_buffer_instanced_by_many_nodes_is_refused_from_its_counts() {
    // 75,000 u32 indices (300 KB) in one mesh, named by 1000 nodes: 25 million triangles.
    let indices: Vec<u8> = (0..75_000u32).flat_map(|i| (i % 3).to_le_bytes()).collect();
    let positions: Vec<u8> = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    let mut bin = positions.clone();
    bin.extend(&indices);
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bin)
    );
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": (0..1000).collect::<Vec<_>>()}],
        "nodes": (0..1000).map(|_| serde_json::json!({"mesh": 0})).collect::<Vec<_>>(),
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5125, "count": 75000, "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteLength": positions.len()},
            {"buffer": 0, "byteOffset": positions.len(), "byteLength": indices.len()}
        ],
        "buffers": [{"byteLength": bin.len(), "uri": uri}]
    });
    let bytes = serde_json::to_vec(&doc).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let e = load_gltf(&bytes, &root(dir.path(), false), "model.gltf")
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("25000000 triangles") && e.contains("limit"),
        "{e}"
    );
}

#[test]
fn an_obj_with_more_faces_than_a_frame_draws_is_refused_before_parsing() {
    let mut obj = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    // 2.2 million quads: 4.4 million triangles, one more than the limit allows.
    obj.push_str(&"f 1 2 3 1\n".repeat(2_200_000));
    let e = load_obj(obj.as_bytes(), Path::new("big.obj"))
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("its face lines declare") && e.contains("4400000 triangles"),
        "{e}"
    );
}

#[test]
fn numbers_are_held_to_their_ranges_as_the_gpu_sees_them() {
    for (text, expect) in [
        ("[camera]\nfov_y = 1e-320\n", "camera.fov_y"),
        (
            "[camera]\nprojection = \"orthographic\"\northo_height = 1e-300\n",
            "camera.ortho_height",
        ),
        (
            "[textures.t]\nprocedural = { kind = \"checker\" }\n[[billboards]]\ntexture = \"t\"\nsize = [1e-300, 1]\n",
            "billboards[0].size[0]",
        ),
    ] {
        let e = scene_error(text);
        assert!(
            e.contains(expect) && e.contains("32-bit float"),
            "{text}: {e}"
        );
    }
    let e = scene_error("[camera]\nposition = [1, 2, 3, 4]\n");
    assert!(
        e.contains("s.toml:2:")
            && e.contains("camera.position: invalid length 4, expected an array of 3"),
        "{e}"
    );
    for big in ["4294967296", "12345678901234567890"] {
        let e = scene_error(&format!(
            "[environment]\nsource = {{ kind = \"sky\", seed = {big} }}\n"
        ));
        assert!(
            e.contains("environment.source.seed: expected 0..=4294967295"),
            "{e}"
        );
    }
    // glTF factors are held to the specification's ranges.
    let (mut doc, bin) = crate_parts();
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] =
        serde_json::json!([1e39, -5, 1e39, 2]);
    let glb = common::glb_from_parts(&doc, &bin);
    let e = load_gltf(&glb, &root(&repo(), false), "model.glb")
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("baseColorFactor") && e.contains("0..=1"), "{e}");
}
