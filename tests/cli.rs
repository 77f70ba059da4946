//! The command line: every bad input gives one clear error (file, place, expectation), a
//! non-zero exit code and no output file; the good paths write what they promise.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn mappa(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mappa"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run mappa")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A scene folder with a good texture, a good mesh and some broken files.
fn workspace() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    std::fs::copy(repo().join("docs/example/tiles.png"), p.join("tiles.png")).unwrap();
    std::fs::copy(repo().join("tests/assets/gem.obj"), p.join("gem.obj")).unwrap();
    std::fs::write(
        p.join("corrupt.png"),
        b"\x89PNG\r\n\x1a\n this is not a png",
    )
    .unwrap();
    std::fs::write(p.join("corrupt.obj"), "v 0 0 0\nf 1 2 3\n").unwrap();
    std::fs::write(p.join("corrupt.glb"), b"glTF\x02\0\0\0garbage").unwrap();
    std::fs::create_dir(p.join("sub")).unwrap();
    image::RgbaImage::new(16, 16)
        .save(p.join("small.png"))
        .unwrap();
    dir
}

const BASE: &str = "[camera]\nposition = [0.0, 1.0, 4.0]\n";

/// Runs `render` on `scene` (written to scene.toml) and checks the failure.
fn assert_render_fails(scene: &str, expect: &[&str]) {
    let dir = workspace();
    std::fs::write(dir.path().join("scene.toml"), scene).unwrap();
    let out = mappa(
        &["render", "scene.toml", "-o", "out.png", "--size", "64x64"],
        dir.path(),
    );
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "exit code; stderr: {err}");
    for e in expect {
        assert!(err.contains(e), "stderr lacks {e:?}:\n{err}");
    }
    assert_eq!(
        err.lines().filter(|l| l.starts_with("error:")).count(),
        1,
        "one error line expected:\n{err}"
    );
    assert!(
        !dir.path().join("out.png").exists(),
        "output written despite the error"
    );
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("out"))
        .collect();
    assert!(leftovers.is_empty(), "left behind: {leftovers:?}");
}

#[test]
fn malformed_toml_names_file_line_and_column() {
    assert_render_fails(
        "[camera]\nposition = [0.0, 1.0,\n",
        &["scene.toml:2:", "error:"],
    );
    assert_render_fails("[scene\ntitle = 1\n", &["scene.toml:1:"]);
}

#[test]
fn unknown_fields_are_rejected_with_the_expected_ones() {
    assert_render_fails(
        &format!("{BASE}fov = 30\n"),
        &["scene.toml:3:1", "unknown field `fov`", "fov_y"],
    );
    assert_render_fails(
        &format!("{BASE}[[objects]]\nmesh = {{ kind = \"cube\", sise = 2.0 }}\n"),
        &["scene.toml:4:", "sise"],
    );
    assert_render_fails(
        &format!("{BASE}[[objects]]\nmesh = {{ kind = \"teapot\" }}\n"),
        &["scene.toml:4:", "teapot", "plane"],
    );
}

#[test]
fn wrong_types_and_ranges_say_what_was_expected() {
    assert_render_fails(
        &format!("{BASE}fov_y = \"wide\"\n"),
        &["scene.toml:3:9", "fov_y"],
    );
    assert_render_fails(
        &format!("{BASE}fov_y = 200\n"),
        &["scene.toml:3:9", "(0, 180)"],
    );
    assert_render_fails(
        &format!("{BASE}[[lights]]\nkind = \"directional\"\ndirection = [0.0, 0.0, 0.0]\n"),
        &["scene.toml:3:", "lights[0]", "non-zero"],
    );
    assert_render_fails(
        &format!("{BASE}[[objects]]\nmesh = {{ kind = \"plane\", subdivisions = 100000 }}\n"),
        &["scene.toml:4:", "subdivisions", "1..=2048"],
    );
    assert_render_fails(
        &format!("{BASE}[textures.t]\nprocedural = {{ kind = \"checker\", size = 99999 }}\n"),
        &["scene.toml:4:", "size", "1..=4096"],
    );
}

#[test]
fn unknown_material_and_texture_references_list_the_defined_ones() {
    assert_render_fails(
        &format!(
            "{BASE}[materials.stone]\n[[objects]]\nmesh = {{ kind = \"cube\" }}\nmaterial = \"wood\"\n"
        ),
        &["scene.toml:6:12", "no material named \"wood\"", "stone"],
    );
    assert_render_fails(
        &format!("{BASE}[materials.stone]\ntexture = \"granite\"\n"),
        &["scene.toml:4:11", "no texture named \"granite\""],
    );
}

#[test]
fn missing_and_corrupt_assets_name_the_file() {
    assert_render_fails(
        &format!("{BASE}[textures.t]\npath = \"nope.png\"\n"),
        &["scene.toml:4:8", "nope.png"],
    );
    assert_render_fails(
        &format!("{BASE}[textures.t]\npath = \"corrupt.png\"\n"),
        &["scene.toml:4:8", "corrupt.png", "corrupt"],
    );
    assert_render_fails(
        &format!("{BASE}[[objects]]\nmesh = {{ kind = \"obj\", path = \"missing.obj\" }}\n"),
        &["scene.toml:4:", "missing.obj"],
    );
    assert_render_fails(
        &format!("{BASE}[[objects]]\nmesh = {{ kind = \"obj\", path = \"corrupt.obj\" }}\n"),
        &["scene.toml:4:", "corrupt.obj", "out of bounds"],
    );
    assert_render_fails(
        &format!("{BASE}[[objects]]\nmesh = {{ kind = \"gltf\", path = \"corrupt.glb\" }}\n"),
        &["scene.toml:4:", "corrupt.glb", "glTF"],
    );
}

#[test]
fn asset_paths_may_not_escape_the_scene_folder_unless_allowed() {
    let dir = workspace();
    let scene = format!("{BASE}[textures.t]\npath = \"../tiles.png\"\n");
    std::fs::write(dir.path().join("sub/scene.toml"), &scene).unwrap();
    let out = mappa(
        &[
            "render",
            "sub/scene.toml",
            "-o",
            "out.png",
            "--size",
            "64x64",
        ],
        dir.path(),
    );
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("scene.toml:4:8") && err.contains("leaves the scene's folder"),
        "{err}"
    );
    assert!(!dir.path().join("out.png").exists());
    let out = mappa(
        &[
            "render",
            "sub/scene.toml",
            "-o",
            "out.png",
            "--size",
            "64x64",
            "--allow-outside-assets",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(dir.path().join("out.png").exists());
}

#[test]
fn bad_command_line_values_are_usage_errors() {
    let dir = workspace();
    for args in [
        &["render", "basics", "-o", "out.png", "--size", "0x10"][..],
        &["render", "basics", "-o", "out.png", "--size", "100000x10"],
        &["render", "basics", "-o", "out.png", "--size", "big"],
        &["render", "basics", "-o", "out.png", "--frames", "0"],
        &["render", "basics", "-o", "out.png", "--fps", "-1"],
    ] {
        let out = mappa(args, dir.path());
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains("error:"), "{args:?}");
        assert!(!dir.path().join("out.png").exists());
    }
    let out = mappa(&["render", "no-such-scene", "-o", "out.png"], dir.path());
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("no-such-scene") && stderr(&out).contains("basics"));
    let out = mappa(&["render", "basics", "-o", "out.jpg"], dir.path());
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains(".png"));
    let out = mappa(&["render", "basics", "-o", "missing/out.png"], dir.path());
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("does not exist"));
}

#[test]
fn no_adapter_is_a_clear_error_with_exit_code_2() {
    let dir = workspace();
    let out = Command::new(env!("CARGO_BIN_EXE_mappa"))
        .args(["render", "basics", "-o", "out.png"])
        .current_dir(dir.path())
        .env("VK_ICD_FILENAMES", "/nonexistent.json")
        .env("VK_DRIVER_FILES", "/nonexistent.json")
        .env("WGPU_BACKEND", "vulkan")
        .output()
        .unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("apt-get install mesa-vulkan-drivers"), "{err}");
    assert!(!dir.path().join("out.png").exists());
}

#[test]
fn unknown_adapter_lists_the_available_ones() {
    let dir = workspace();
    let out = mappa(
        &[
            "--adapter",
            "no-such-gpu",
            "render",
            "basics",
            "-o",
            "out.png",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no-such-gpu") && stderr(&out).contains("available"));
}

#[test]
fn documented_example_scene_renders() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo().join("docs/example/scene.toml");
    let out = mappa(
        &[
            "render",
            &scene.to_string_lossy(),
            "-o",
            "example.png",
            "--size",
            "128x64",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let img = image::open(dir.path().join("example.png")).unwrap();
    assert_eq!((img.width(), img.height()), (128, 64));
}

#[test]
fn sequences_are_numbered_and_animate() {
    let dir = tempfile::tempdir().unwrap();
    let out = mappa(
        &[
            "render", "basics", "-o", "seq.png", "--size", "64x64", "--frames", "3", "--fps", "2",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let frames: Vec<_> = (1..=3)
        .map(|i| {
            image::open(dir.path().join(format!("seq_{i:04}.png")))
                .unwrap()
                .into_rgba8()
        })
        .collect();
    assert_ne!(frames[0], frames[1]);
    assert_ne!(frames[1], frames[2]);
    assert!(!dir.path().join("seq.png").exists());
}

#[test]
fn every_subcommand_has_help() {
    let dir = tempfile::tempdir().unwrap();
    for sub in [
        &["--help"][..],
        &["render", "--help"],
        &["list", "--help"],
        &["gallery", "--help"],
        &["bench", "--help"],
    ] {
        let out = mappa(sub, dir.path());
        assert!(out.status.success(), "{sub:?}");
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("Usage"),
            "{sub:?}"
        );
    }
}

#[test]
fn list_shows_scenes_techniques_and_adapters() {
    let dir = tempfile::tempdir().unwrap();
    let out = mappa(&["list"], dir.path());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.contains("basics") && text.contains("cube mapping"));
    let out = mappa(&["list", "--adapters"], dir.path());
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("* "));
}

#[test]
fn gallery_writes_images_and_an_index() {
    let dir = tempfile::tempdir().unwrap();
    let out = mappa(&["gallery", "-o", "g", "--size", "128x64"], dir.path());
    assert!(out.status.success(), "{}", stderr(&out));
    let html = std::fs::read_to_string(dir.path().join("g/index.html")).unwrap();
    assert!(html.contains("<img src=\"basics.png\""), "{html}");
    assert!(html.contains("Blinn-Phong"));
    assert!(dir.path().join("g/basics.png").exists());
}

#[test]
fn bench_reports_scenes_beside_the_floors_as_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = mappa(
        &[
            "bench", "basics", "--frames", "3", "--rounds", "2", "--size", "128x128", "--json",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(report["frames"], 3);
    assert_eq!(report["rounds"], 2, "three frames in two rounds");
    let entries = report["entries"].as_array().unwrap();
    let floors = entries.iter().filter(|e| e["kind"] == "floor").count();
    assert_eq!(
        floors, 8,
        "six floors (two of them depth comparisons) plus two particle-slot compute floors"
    );
    assert!(
        entries
            .iter()
            .any(|e| e["name"] == "full-screen triangle, 4 depth comparisons a pixel (2048²)"),
        "PCF's least work is a floor"
    );
    let scene = entries
        .iter()
        .find(|e| e["name"] == "basics")
        .expect("basics row");
    assert!(scene["median_ms"].as_f64().unwrap() > 0.0);
    assert!(scene["p95_ms"].as_f64().unwrap() >= scene["median_ms"].as_f64().unwrap());
    assert!(
        scene["prepare_ms"].as_f64().unwrap() > 0.0,
        "a scene's load is timed"
    );
    let floor = entries
        .iter()
        .find(|e| e["kind"] == "floor")
        .expect("a floor");
    assert!(floor["prepare_ms"].is_null(), "a floor loads nothing");
    let out = mappa(
        &["bench", "basics", "--frames", "2", "--size", "64x64"],
        dir.path(),
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("clear + full-screen triangle") && table.contains("basics"),
        "{table}"
    );
    assert!(
        table.contains("2 timed frames per row in 2 rounds"),
        "{table}"
    );
    let out = mappa(&["bench", "basics", "--rounds", "0"], dir.path());
    assert!(!out.status.success());
    assert!(stderr(&out).contains("--rounds"), "{}", stderr(&out));
    // Linear output: the report says so; with MSAA it is a usage error.
    let out = mappa(
        &[
            "bench",
            "basics",
            "--frames",
            "2",
            "--size",
            "64x64",
            "--linear-output",
            "--json",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(report["linear_output"], true);
    let out = mappa(
        &["bench", "basics", "--linear-output", "--msaa"],
        dir.path(),
    );
    assert!(!out.status.success());
    assert!(stderr(&out).contains("--msaa"), "{}", stderr(&out));
}

#[test]
fn scene_format_doc_embeds_the_example_file_verbatim() {
    let doc = std::fs::read_to_string(repo().join("docs/scene-format.md")).unwrap();
    let example = std::fs::read_to_string(repo().join("docs/example/scene.toml")).unwrap();
    assert!(
        doc.contains(&example),
        "docs/scene-format.md is out of date with docs/example/scene.toml"
    );
}

#[test]
fn environment_sources_with_bad_shapes_are_errors() {
    assert_render_fails(
        &format!(
            "{BASE}[environment]\nsource = {{ kind = \"faces\", paths = [\"tiles.png\", \"tiles.png\", \"tiles.png\", \"small.png\", \"tiles.png\", \"tiles.png\"] }}\n"
        ),
        &["scene.toml:4:10", "differ in size", "-y is 16x16"],
    );
    assert_render_fails(
        &format!("{BASE}[environment]\nsource = {{ kind = \"equirect\", path = \"tiles.png\" }}\n"),
        &["scene.toml:4:10", "2:1", "32x32"],
    );
    assert_render_fails(
        &format!("{BASE}[environment]\nsource = {{ kind = \"cross\", path = \"tiles.png\" }}\n"),
        &["scene.toml:4:10", "4:3", "3:4"],
    );
    assert_render_fails(
        &format!("{BASE}[environment]\nsource = {{ kind = \"faces\", paths = [\"tiles.png\"] }}\n"),
        &["scene.toml:4:10", "expected 6 images"],
    );
    assert_render_fails(
        &format!(
            "{BASE}[environment]\nsource = {{ kind = \"sky\", sun_direction = [0.0, 0.0, 0.0] }}\n"
        ),
        &["scene.toml:4:10", "sun_direction", "non-zero"],
    );
}

#[test]
fn sphere_mapping_needs_an_image_and_baking_needs_an_environment() {
    assert_render_fails(
        &format!("{BASE}[materials.ball]\nenvironment = \"sphere\"\n"),
        &["scene.toml:4:15", "env_image"],
    );
    assert_render_fails(
        &format!("{BASE}[textures.env]\nprocedural = {{ kind = \"environment\" }}\n"),
        &["scene.toml:4:14", "[environment]"],
    );
    assert_render_fails(
        &format!("{BASE}[materials.ball]\nenvironment = \"cube\"\nreflectivity = 2.0\n"),
        &["scene.toml:5:16", "0..=1"],
    );
}

#[test]
fn mirrors_and_probes_reject_bad_settings() {
    assert_render_fails(
        &format!(
            "{BASE}[[objects]]\nmesh = {{ kind = \"plane\" }}\nmirror = {{ normal = [0.0, 0.0, 0.0] }}\n"
        ),
        &["scene.toml:5:10", "objects[0].mirror", "non-zero"],
    );
    assert_render_fails(
        &format!("{BASE}[[objects]]\nmesh = {{ kind = \"sphere\" }}\nprobe = {{ size = 64 }}\n"),
        &[
            "scene.toml:5:9",
            "objects[0].probe",
            "environment = \"cube\"",
        ],
    );
    assert_render_fails(
        &format!(
            "{BASE}[materials.c]\nenvironment = \"cube\"\n[[objects]]\nmesh = {{ kind = \"sphere\" }}\nmaterial = \"c\"\nprobe = {{ refresh = \"sometimes\" }}\n"
        ),
        &["scene.toml:8:21", "sometimes", "every_frame"],
    );
}

#[test]
fn surface_detail_settings_are_checked() {
    assert_render_fails(
        &format!("{BASE}[materials.m]\nbump = 2.0\n"),
        &["scene.toml:4:8", "needs `height_map`"],
    );
    assert_render_fails(
        &format!("{BASE}[materials.m]\nnormal_map = \"nope\"\n"),
        &["scene.toml:4:14", "no texture named \"nope\""],
    );
    assert_render_fails(
        &format!(
            "{BASE}[textures.h]\npath = \"tiles.png\"\n[materials.m]\nnormal_map = \"h\"\nnormal_channels = 4\n"
        ),
        &["scene.toml:7:19", "normal_channels", "2..=3", "got 4"],
    );
    // Layers of different sizes are refused with both sizes named.
    assert_render_fails(
        &format!(
            "{BASE}[textures.a]\npath = \"tiles.png\"\n[textures.b]\npath = \"small.png\"\n[materials.m]\nsplat = {{ control = \"a\", layers = [\"a\", \"a\", \"b\", \"a\"] }}\n"
        ),
        &["scene.toml:8:35", "share one size", "32x32", "16x16"],
    );
    assert_render_fails(
        &format!(
            "{BASE}[textures.a]\npath = \"tiles.png\"\n[materials.m]\nsplat = {{ control = \"a\", layers = [\"a\", \"a\"] }}\n"
        ),
        &["scene.toml:6:", "exactly 4"],
    );
}

#[test]
fn a_control_map_of_any_size_is_fine() {
    // The control map has its own UVs: a 16x16 control over 32x32 layers renders.
    let dir = workspace();
    let scene = format!(
        "{BASE}[textures.a]\npath = \"tiles.png\"\n[textures.c]\npath = \"small.png\"\n[materials.m]\nsplat = {{ control = \"c\", layers = [\"a\", \"a\", \"a\", \"a\"] }}\n[[objects]]\nmesh = {{ kind = \"plane\" }}\nmaterial = \"m\"\n"
    );
    std::fs::write(dir.path().join("scene.toml"), scene).unwrap();
    let out = mappa(
        &["render", "scene.toml", "-o", "out.png", "--size", "64x64"],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn bake_normal_writes_a_normal_map_and_rejects_bad_input() {
    let dir = workspace();
    // A 16-bit ramp: the baked map tilts against the slope (x below 0.5 everywhere inside).
    let ramp = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(32, 8, |x, _| {
        image::Luma([x as u16 * 2048])
    });
    image::DynamicImage::ImageLuma16(ramp)
        .save(dir.path().join("h.png"))
        .unwrap();
    let out = mappa(
        &["bake-normal", "h.png", "-o", "n.png", "--strength", "8"],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let n = image::open(dir.path().join("n.png")).unwrap().into_rgba8();
    assert_eq!(n.dimensions(), (32, 8));
    let p = n.get_pixel(10, 4);
    assert!(p[0] < 128 && p[1].abs_diff(128) <= 1 && p[2] > 128, "{p:?}");
    let out = mappa(&["bake-normal", "corrupt.png", "-o", "m.png"], dir.path());
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("corrupt.png"));
    assert!(!dir.path().join("m.png").exists());
    let out = mappa(
        &["bake-normal", "h.png", "-o", "m.png", "--strength", "nan"],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn billboards_and_sprites_check_their_settings() {
    assert_render_fails(
        &format!(
            "{BASE}[textures.t]\npath = \"tiles.png\"\n[[billboards]]\ntexture = \"t\"\nsize = [0.0, 1.0]\npositions = [[0.0, 0.0, 0.0]]\n"
        ),
        &[
            "scene.toml:7:9",
            "billboards[0].size[0]",
            "(0, 1e6]",
            "got 0.0",
        ],
    );
    assert_render_fails(
        &format!("{BASE}[textures.t]\npath = \"tiles.png\"\n[[billboards]]\ntexture = \"t\"\n"),
        &[
            "scene.toml:5:",
            "billboards[0]",
            "`positions`, `scatter` or `grid`",
        ],
    );
    assert_render_fails(
        &format!("{BASE}[[sprites]]\ntexture = \"cursor\"\n"),
        &["scene.toml:4:11", "sprites[0].texture", "no texture named"],
    );
}

#[test]
fn a_billboard_texture_without_alpha_is_accepted() {
    // An RGB JPEG has no alpha channel: it counts as opaque.
    let dir = workspace();
    let rgb = image::RgbImage::from_pixel(8, 8, image::Rgb([200, 40, 40]));
    image::DynamicImage::ImageRgb8(rgb)
        .save(dir.path().join("card.jpg"))
        .unwrap();
    let scene = format!(
        "{BASE}[textures.t]\npath = \"card.jpg\"\n[[billboards]]\ntexture = \"t\"\nsize = [2.0, 2.0]\npositions = [[0.0, 1.0, 0.0]]\n"
    );
    std::fs::write(dir.path().join("scene.toml"), scene).unwrap();
    let out = mappa(
        &[
            "render",
            "scene.toml",
            "-o",
            "out.png",
            "--size",
            "64x64",
            "--no-msaa",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let img = image::open(dir.path().join("out.png"))
        .unwrap()
        .into_rgba8();
    let p = img.get_pixel(32, 32);
    assert!(p[0] > 150 && p[1] < 90, "the opaque card is drawn: {p:?}");
}

#[test]
fn a_flare_needs_a_light() {
    assert_render_fails(
        &format!("{BASE}[lens_flare]\nlight = 0\n"),
        &[
            "scene.toml:3:1",
            "lens_flare.light",
            "needs a light",
            "0 light(s)",
        ],
    );
    assert_render_fails(
        &format!(
            "{BASE}[[lights]]\nkind = \"directional\"\ndirection = [0.0, -1.0, 0.0]\n[lens_flare]\nlight = 0\nelements = [{{ t = 0.5, size = 0.0 }}]\n"
        ),
        &["scene.toml:8:31", "elements[0].size", "(0, 1000]"],
    );
}

#[test]
fn impostors_name_an_existing_object() {
    assert_render_fails(
        &format!("{BASE}[[impostors]]\nobject = \"tree\"\npositions = [[0.0, 0.0, 0.0]]\n"),
        &["scene.toml:3:1", "impostors[0]", "no object named \"tree\""],
    );
}

#[test]
fn bad_impostor_atlases_are_clear_errors() {
    let object = "[[objects]]\nname = \"tree\"\nmesh = { kind = \"cube\" }\n";
    let group = "[[impostors]]\nobject = \"tree\"\npositions = [[0.0, 0.0, 0.0]]\n";
    assert_render_fails(
        &format!("{BASE}{object}{group}atlas = 1\n"),
        &[
            "scene.toml:9:9",
            "impostors[0].atlas",
            "0..=16, not 1",
            "got 1",
        ],
    );
    assert_render_fails(
        &format!("{BASE}{object}{group}atlas = 16\nresolution = 1024\n"),
        &[
            "impostors[0]",
            "16384-texel atlas",
            "8192",
            "resolution to 512",
        ],
    );
    assert_render_fails(
        &format!("{BASE}{object}{group}atlas = 4\natlas_layout = \"cube\"\n"),
        &["scene.toml", "atlas_layout", "hemisphere", "sphere"],
    );
}

#[test]
fn bad_particle_systems_are_clear_errors() {
    let emitter = "[[particles.emitters]]\nrate = 100.0\nlifetime = [1.0, 2.0]\n";
    assert_render_fails(
        &format!("{BASE}[[particles]]\ncapacity = 0\n{emitter}"),
        &[
            "scene.toml:4:12",
            "particles[0].capacity",
            "1..=4000000",
            "got 0",
        ],
    );
    assert_render_fails(
        &format!(
            "{BASE}[[particles]]\ncapacity = 500\n[[particles.emitters]]\nlifetime = [-1.0, 2.0]\n"
        ),
        &[
            "scene.toml:6:13",
            "particles[0].emitters[0].lifetime[0]",
            "(0, 10000]",
            "got -1.0",
        ],
    );
    assert_render_fails(
        &format!("{BASE}[[particles]]\ncapacity = 50\n{emitter}"),
        &["particles[0]", "raise capacity to at least 204"],
    );
    assert_render_fails(
        &format!("{BASE}[[particles]]\npreset = \"fire\"\nsprite = \"sparkle\"\n"),
        &["scene.toml:5:10", "particles[0].sprite", "soft_disc"],
    );
    assert_render_fails(
        &format!("{BASE}[[particles]]\npreset = \"rain\"\n"),
        &["scene.toml:4:10", "particles[0].preset", "fountain"],
    );
    assert_render_fails(
        &format!("{BASE}[[particles]]\ndrag = 1.0\n"),
        &["particles[0]", "preset", "[[particles.emitters]]"],
    );
    assert_render_fails(
        &format!("{BASE}[[particles]]\npreset = \"explosion\"\namount = 0.0\n"),
        &["particles[0].amount", "(0, 1000]", "got 0.0"],
    );
}

#[test]
fn every_toml_snippet_in_the_scene_format_doc_loads() {
    let doc = std::fs::read_to_string(repo().join("docs/scene-format.md")).unwrap();
    let mut snippets = 0;
    for block in doc.split("```toml\n").skip(1) {
        let text = block.split("```").next().unwrap();
        mappa::scene::load_scene_str(
            text,
            Path::new("snippet.toml"),
            // Snippets name files as the complete example does, beside it.
            &mappa::assets::AssetRoot::Dir {
                root: repo().join("docs/example"),
                allow_outside: false,
            },
        )
        .unwrap_or_else(|e| panic!("a snippet of docs/scene-format.md does not load: {e}\n{text}"));
        snippets += 1;
    }
    assert!(snippets >= 1);
}

#[test]
fn a_particle_scene_renders_as_a_frame_sequence() {
    let dir = tempfile::tempdir().unwrap();
    let out = mappa(
        &[
            "render",
            "explosion",
            "-o",
            "boom.png",
            "--frames",
            "3",
            "--fps",
            "10",
            "--size",
            "64x48",
            "--no-msaa",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let frames: Vec<_> = (1..=3)
        .map(|i| {
            image::open(dir.path().join(format!("boom_{i:04}.png")))
                .unwrap()
                .to_rgba8()
        })
        .collect();
    assert_ne!(
        frames[0].as_raw(),
        frames[1].as_raw(),
        "the explosion did not move"
    );
    assert_ne!(frames[1].as_raw(), frames[2].as_raw());
}

#[test]
fn a_sequence_whose_frame_cannot_be_written_leaves_no_frame() {
    let dir = tempfile::tempdir().unwrap();
    // Frame 2's place is taken by a folder: the sequence fails, and frame 1 goes with it.
    std::fs::create_dir(dir.path().join("seq_0002.png")).unwrap();
    let o = mappa(
        &[
            "render", "basics", "-o", "seq.png", "--frames", "3", "--size", "32x24",
        ],
        dir.path(),
    );
    assert!(!o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("seq_0002.png"), "{}", stderr(&o));
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, ["seq_0002.png"], "only the folder stays");
}

#[test]
fn a_folder_named_like_a_built_in_scene_says_which_one_is_used() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("basics")).unwrap();
    let o = mappa(
        &["render", "basics", "-o", "b.png", "--size", "32x24"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("names a built-in scene and a folder here; using the built-in scene"),
        "{}",
        stderr(&o)
    );
    // A file of that name is used, and that is said too.
    std::fs::remove_dir(dir.path().join("basics")).unwrap();
    std::fs::write(dir.path().join("basics"), "[scene]\ntitle = \"mine\"\n").unwrap();
    let o = mappa(
        &["render", "basics", "-o", "b.png", "--size", "32x24"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("using the file basics"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_huge_time_still_shows_an_orbiting_object() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("orbit.toml"),
        "[scene]\nbackground = [0, 0, 0]\nambient = [1, 1, 1]\n\n[camera]\nposition = [0, 0, 6]\n\n\
         [materials.white]\nunlit = true\n\n[[objects]]\nmesh = { kind = \"sphere\", radius = 2 }\n\
         material = \"white\"\norbit = 90\nspin = [0, 3600, 0]\n",
    )
    .unwrap();
    // t·rate in f32 is 3e38 · 90 = inf: the angle is reduced in f64 instead.
    let o = mappa(
        &[
            "render",
            "orbit.toml",
            "-o",
            "o.png",
            "--time",
            "3e38",
            "--size",
            "32x24",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let image = image::open(dir.path().join("o.png")).unwrap().to_rgba8();
    let lit = image.pixels().filter(|p| p[0] > 128).count();
    // The sphere of radius 2 at the origin covers about a fifth of the view at any angle.
    assert!(lit > 100, "only {lit} pixels show the sphere");
}

#[test]
fn what_the_gl_backend_cannot_run_is_named_and_dropped_only_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["render", "lens-flare", "-o", "f.png", "--size", "32x24"];
        args.extend_from_slice(extra);
        Command::new(env!("CARGO_BIN_EXE_mappa"))
            .args(&args)
            .env("MAPPA_ADAPTER", "gl")
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let o = run(&["--no-msaa"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("the lens flare needs to read the depth buffer"),
        "{}",
        stderr(&o)
    );
    assert!(
        stderr(&o).contains("--allow-missing-features"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.path().join("f.png").exists());
    // Asked for: the flare and MSAA are named, and the rest renders.
    let o = run(&["--allow-missing-features"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("rendered without it") && stderr(&o).contains("4x MSAA"),
        "{}",
        stderr(&o)
    );
    assert!(dir.path().join("f.png").exists());
}

#[test]
fn a_gltf_or_obj_file_renders_as_a_scene_and_says_what_it_ignores() {
    let dir = tempfile::tempdir().unwrap();
    let khronos = repo().join("tests/assets/khronos");
    let model = khronos.join("BoxTextured/BoxTextured.gltf");
    let out = mappa(
        &[
            "render",
            &model.to_string_lossy(),
            "-o",
            "box.png",
            "--size",
            "96x64",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(dir.path().join("box.png").is_file());
    // A file using something mappa does not read: one warning line naming it, still drawn.
    let (mut doc, bin) = {
        let glb = std::fs::read(repo().join("tests/assets/crate.glb")).unwrap();
        let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
        let doc: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
        (doc, glb[20 + json_len + 8..].to_vec())
    };
    doc["extensionsUsed"] = serde_json::json!(["KHR_materials_sheen"]);
    doc["buffers"][0]["uri"] = "crate.bin".into();
    std::fs::write(dir.path().join("crate.bin"), &bin).unwrap();
    std::fs::write(
        dir.path().join("sheen.gltf"),
        serde_json::to_vec(&doc).unwrap(),
    )
    .unwrap();
    let out = mappa(
        &["render", "sheen.gltf", "-o", "sheen.png", "--size", "32x32"],
        dir.path(),
    );
    let said = stderr(&out);
    assert!(out.status.success(), "{said}");
    assert_eq!(
        said.lines().filter(|l| l.starts_with("warning: ")).count(),
        1,
        "{said}"
    );
    assert!(
        said.contains("warning: sheen.gltf: extensionsUsed: KHR_materials_sheen"),
        "{said}"
    );
    // --camera belongs to glTF files, and to the cameras they have.
    let out = mappa(
        &["render", "basics", "-o", "x.png", "--camera", "0"],
        dir.path(),
    );
    assert!(
        !out.status.success() && stderr(&out).contains("--camera 0"),
        "{}",
        stderr(&out)
    );
    let out = mappa(
        &["render", "sheen.gltf", "-o", "x.png", "--camera", "2"],
        dir.path(),
    );
    assert!(!out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("0 camera(s)"), "{}", stderr(&out));
    assert!(!dir.path().join("x.png").exists());
    let out = mappa(&["view", "basics", "--camera", "1"], dir.path());
    assert!(
        !out.status.success() && stderr(&out).contains("--camera 1"),
        "{}",
        stderr(&out)
    );
    // An OBJ file too.
    let out = mappa(
        &[
            "render",
            &repo().join("tests/assets/gem.obj").to_string_lossy(),
            "-o",
            "gem.png",
            "--size",
            "32x32",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn explain_names_the_surface_and_its_formulas_and_predicts_the_pixel() {
    let dir = tempfile::tempdir().unwrap();
    // A pixel on the chrome sphere of env-cube (960x540): a cube-mapped reflection mixed
    // into Blinn-Phong.
    let out = mappa(&["explain", "env-cube", "--pixel", "380,250"], dir.path());
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    for expected in [
        "covered by object 1 \"chrome sphere\"",
        "§2b Cube environment map  [docs/techniques.md#2b-cube-mapping]",
        "r = 2(n·v)n − v = ",
        "face = +z",
        "Blinn-Phong",
        "§2 Reflection mixed in",
        "0 step(s) apart",
    ] {
        assert!(text.contains(expected), "no {expected:?} in:\n{text}");
    }
    let json = mappa(
        &[
            "explain", "pbr", "--pixel", "480,270", "--json", "--size", "960x540", "--msaa",
        ],
        dir.path(),
    );
    assert!(json.status.success(), "{}", stderr(&json));
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).expect("JSON");
    assert_eq!(v["covered"]["kind"], "surface");
    assert!(v["difference"].as_u64().is_some_and(|d| d <= 2), "{v:#}");
    // Inside a sphere the 4x MSAA frame holds the explained colour too.
    assert_eq!(v["msaa_frame"].as_array().map(Vec::len), Some(4), "{v:#}");
    assert!(
        v["msaa_difference"].as_u64().is_some_and(|d| d <= 2),
        "{v:#}"
    );
    let titles: Vec<&str> = v["steps"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|s| s["title"].as_str())
        .collect();
    assert!(titles.contains(&"Physically based shading"), "{titles:?}");
    // Nothing is written: explain only prints.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn explain_refuses_a_pixel_outside_the_frame_and_a_malformed_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = mappa(
        &[
            "explain", "basics", "--pixel", "960,10", "--size", "960x540",
        ],
        dir.path(),
    );
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(
        err.contains("pixel 960,10 is outside the 960x540 frame"),
        "{err}"
    );
    let out = mappa(&["explain", "basics", "--pixel", "12"], dir.path());
    assert!(!out.status.success());
    assert!(stderr(&out).contains("expected X,Y"), "{}", stderr(&out));
}
