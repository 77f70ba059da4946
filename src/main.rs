//! The `mappa` command line: a thin layer over the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use mappa::assets::escape_for_message;
use mappa::bench::{BenchOptions, run as run_bench};
use mappa::gpu::{GpuContext, list_adapters};
use mappa::output::write_png_atomic;
use mappa::render::Renderer;
use mappa::scene::{SceneData, load_scene_file};
use mappa::scenes::{BENCH_SCENES, BUILTIN_SCENES, builtin};
use mappa::{Error, Result};

/// mappa: every technique of a lecture on textures, rendered with wgpu.
#[derive(Parser, Debug)]
#[command(name = "mappa", version, about, long_about = None)]
struct Cli {
    /// Adapter to use: a case-insensitive part of its name, or a backend (vulkan, gl, ...).
    /// Default: the MAPPA_ADAPTER variable, else a hardware GPU, else a software one.
    #[arg(long, global = true, value_name = "NAME")]
    adapter: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a scene (a TOML file or a built-in name) to PNG.
    Render(RenderArgs),
    /// List built-in scenes and techniques (or adapters).
    List {
        /// List the GPU adapters instead.
        #[arg(long)]
        adapters: bool,
    },
    /// Render every built-in scene and write an index.html beside the images.
    Gallery {
        /// Output folder.
        #[arg(short, long, default_value = "gallery")]
        output: PathBuf,
        /// Image size, WIDTHxHEIGHT.
        #[arg(long, default_value = "960x540", value_parser = parse_size)]
        size: (u32, u32),
        /// A folder of glTF sample models (NAME/NAME.gltf beside
        /// NAME/reference-screenshot.png or .jpg, as tests/assets/khronos holds them): adds a
        /// "glTF conformance" section, each model beside its reference.
        #[arg(long, value_name = "FOLDER")]
        conformance: Option<PathBuf>,
    },
    /// Derive a tangent-space normal map from a height map (its red channel, linear):
    /// n' = normalize(-b_u, -b_v, 1), b = strength · central differences.
    BakeNormal {
        /// The height map (PNG, 8 or 16 bits, or JPEG/HDR).
        height: PathBuf,
        /// Output PNG.
        #[arg(short, long)]
        output: PathBuf,
        /// Bump strength (height units per texel are multiplied by it).
        #[arg(long, default_value_t = 1.0, value_parser = parse_strength)]
        strength: f32,
    },
    /// Open a window on a scene (orbit/fly camera, a panel to toggle techniques and change
    /// their parameters, split view, F12 saves the view, live reload of scene files).
    View {
        /// A scene file (.toml), a glTF or OBJ file, or the name of a built-in scene.
        #[arg(default_value = "basics")]
        scene: String,
        /// Window size in logical pixels, WIDTHxHEIGHT.
        #[arg(long, default_value = "1280x720", value_parser = parse_size)]
        size: (u32, u32),
        /// Do not wait for the display's refresh.
        #[arg(long)]
        no_vsync: bool,
        /// Disable 4x multisample anti-aliasing in the views.
        #[arg(long)]
        no_msaa: bool,
        /// Save the view (without the panel) to this PNG after --after-frames frames and exit.
        /// Frames then advance time by 1/60 s each from the scene's preview_time.
        #[arg(long)]
        screenshot: Option<PathBuf>,
        /// Frames to draw before --screenshot.
        #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        after_frames: u32,
        /// Accept asset paths outside the scene file's folder.
        #[arg(long)]
        allow_outside_assets: bool,
        /// Start in fly mode (W A S D) instead of orbiting.
        #[arg(long)]
        fly: bool,
        /// For a glTF file: view from its camera N (0 = the first).
        #[arg(long, value_name = "N")]
        camera: Option<usize>,
    },
    /// Explain one pixel: what covers it, and each formula of docs/techniques.md that made
    /// its colour, evaluated by the CPU reference from the inputs the GPU had there, with
    /// the colour the CPU predicts beside the colour the GPU wrote (single-sampled frame;
    /// --msaa sets the 4x MSAA frame's colour beside it).
    Explain {
        /// A scene file (.toml), a glTF or OBJ file, or the name of a built-in scene.
        scene: String,
        /// The pixel, X,Y (x from the left, y from the top, from 0).
        #[arg(long, value_parser = parse_pixel)]
        pixel: (u32, u32),
        /// Time, seconds (default: the scene's `preview_time`).
        #[arg(long)]
        time: Option<f32>,
        /// Frame size, WIDTHxHEIGHT.
        #[arg(long, default_value = "960x540", value_parser = parse_size)]
        size: (u32, u32),
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Also render the frame with 4x MSAA and show its colour at the pixel beside the
        /// explained single-sampled one (they differ where the pixel's samples meet an edge).
        #[arg(long)]
        msaa: bool,
        /// For a glTF file: view from its camera N.
        #[arg(long, value_name = "N")]
        camera: Option<usize>,
        /// Accept asset paths outside the scene file's folder.
        #[arg(long)]
        allow_outside_assets: bool,
    },
    /// Time scenes beside floor passes measured in the same run.
    Bench {
        /// Built-in scene names or TOML files (default: every built-in scene).
        scenes: Vec<String>,
        /// Timed frames per row.
        #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        frames: u32,
        /// Rounds the frames are split into; each round times every floor and scene in turn,
        /// so the machine's drift reaches floors and scenes alike.
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
        rounds: u32,
        /// Target size, WIDTHxHEIGHT.
        #[arg(long, default_value = "800x600", value_parser = parse_size)]
        size: (u32, u32),
        /// Render scenes with 4x MSAA.
        #[arg(long)]
        msaa: bool,
        /// Write the scenes' linear shading into a non-sRGB target, skipping the sRGB encode
        /// of every pixel (the work of peers whose framebuffer is not sRGB, like glmark2's).
        #[arg(long, conflicts_with = "msaa")]
        linear_output: bool,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Accept asset paths outside each scene file's folder.
        #[arg(long)]
        allow_outside_assets: bool,
    },
}

#[derive(Args, Debug)]
struct RenderArgs {
    /// A scene file (.toml), a glTF or OBJ file (.gltf, .glb, .obj), or the name of a
    /// built-in scene.
    scene: String,
    /// For a glTF file: view from its camera N (0 = the first; without this option the
    /// first camera, or a camera framing the model when the file has none).
    #[arg(long, value_name = "N")]
    camera: Option<usize>,
    /// Output PNG. With --frames N > 1, frames go to OUT_0001.png, OUT_0002.png, ...
    #[arg(short, long)]
    output: PathBuf,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "960x540", value_parser = parse_size)]
    size: (u32, u32),
    /// Number of frames to render (an animation sequence when > 1).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    frames: u32,
    /// Frames per second of the sequence (time step 1/FPS).
    #[arg(long, default_value_t = 30.0, value_parser = parse_fps)]
    fps: f32,
    /// Time of the first frame, seconds (default: the scene's `preview_time`, often 0).
    #[arg(long)]
    time: Option<f32>,
    /// Disable 4x multisample anti-aliasing.
    #[arg(long)]
    no_msaa: bool,
    /// Show a technique's math instead of the shaded scene: world-normals, tangent-normals,
    /// cube-face, sphere-map-uv, splat-weights, particle-cells, billboard-bases,
    /// impostor-cells, shadow-mask, shadow-texels, shadow-map, roughness, metallic,
    /// diffuse-light, specular-light or brdf-table.
    #[arg(long, value_parser = parse_debug_view)]
    debug_view: Option<mappa::render::DebugView>,
    /// Accept asset paths outside the scene file's folder.
    #[arg(long)]
    allow_outside_assets: bool,
    /// Render without the techniques this adapter cannot run (each is named on stderr)
    /// instead of refusing the scene.
    #[arg(long)]
    allow_missing_features: bool,
}

fn parse_debug_view(s: &str) -> std::result::Result<mappa::render::DebugView, String> {
    use mappa::render::DebugView;
    // Every view but the shaded scene (the default without the flag).
    let views = &DebugView::ALL[1..];
    views
        .iter()
        .copied()
        .find(|v| v.name() == s)
        .ok_or_else(|| {
            let all: Vec<_> = views.iter().map(|v| v.name()).collect();
            format!("expected one of {}, got {s:?}", all.join(", "))
        })
}

fn parse_size(s: &str) -> std::result::Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT (e.g. 640x480), got {s:?}"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|&n| (1..=16384).contains(&n))
            .ok_or_else(|| {
                format!("expected each side to be a whole number in 1..=16384, got {s:?}")
            })
    };
    Ok((parse(w)?, parse(h)?))
}

fn parse_pixel(s: &str) -> std::result::Result<(u32, u32), String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("expected X,Y (e.g. 480,270), got {s:?}"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("expected X,Y as two whole numbers from 0, got {s:?}"))
    };
    Ok((parse(x)?, parse(y)?))
}

fn explain(
    gpu: &GpuContext,
    (scene, camera, allow_outside): (&str, Option<usize>, bool),
    (time, size, pixel): (Option<f32>, (u32, u32), (u32, u32)),
    (with_msaa, json): (bool, bool),
) -> Result<()> {
    let (_, mut data) = load_scene_arg_quietly(scene, allow_outside, camera)?;
    print_warnings(&data);
    let t = time.unwrap_or(data.preview_time);
    data.check_time(t)
        .map_err(|m| Error::InvalidArgument(format!("--time {t}: {m}")))?;
    let mut renderer = Renderer::new(gpu)?;
    // The explained frame is single-sampled; --msaa adds a second one where it resolves.
    for m in renderer.fit_to_adapter(&mut data, &mut false) {
        eprintln!("warning: {scene}: {m}; explained without it");
    }
    let msaa = with_msaa && mappa::gpu::msaa_resolves(gpu);
    if with_msaa && !msaa {
        eprintln!(
            "warning: --msaa: 4x MSAA resolves to a blank image on wgpu's GL backend (Mesa's llvmpipe); no MSAA frame is shown"
        );
    }
    let mut prepared = renderer.prepare(data)?;
    let mut explanation = mappa::explain::explain(&mut renderer, &mut prepared, t, size, pixel)?;
    if msaa {
        mappa::explain::add_msaa_frame(
            &mut renderer,
            &mut prepared,
            (t, size),
            std::slice::from_mut(&mut explanation),
        )?;
    }
    if json {
        println!("{:#}", explanation.to_json());
    } else {
        print!("{explanation}");
    }
    Ok(())
}

fn parse_strength(s: &str) -> std::result::Result<f32, String> {
    s.parse::<f32>()
        .ok()
        .filter(|f| f.is_finite() && f.abs() <= 1.0e4)
        .ok_or_else(|| format!("expected a finite number in [-10000, 10000], got {s:?}"))
}

fn bake_normal(height: &Path, output: &Path, strength: f32) -> Result<()> {
    check_output_path(output)?;
    let image = mappa::assets::Image::load(height, mappa::assets::ColorSpace::Linear)?;
    let map = mappa::techniques::normal_map::bake_normal_map(&image, strength);
    let mappa::assets::Pixels::Rgba8(bytes) = map.pixels else {
        return Err(Error::InvalidArgument("baked maps are 8-bit".into()));
    };
    let png = mappa::gpu::RgbaImage::from_raw(map.width, map.height, bytes)
        .ok_or_else(|| Error::InvalidArgument("baked map has the wrong size".into()))?;
    write_png_atomic(&png, output)?;
    eprintln!("wrote {} ({}x{})", output.display(), map.width, map.height);
    Ok(())
}

fn parse_fps(s: &str) -> std::result::Result<f32, String> {
    s.parse::<f32>()
        .ok()
        .filter(|f| f.is_finite() && *f > 0.0 && *f <= 10_000.0)
        .ok_or_else(|| format!("expected frames per second in (0, 10000], got {s:?}"))
}

/// A scene argument: an existing file, else a built-in name. The scene's warnings (what its
/// files say that mappa does not draw) go to stderr, one line each.
fn load_scene_arg(arg: &str, allow_outside: bool) -> Result<(String, SceneData)> {
    let (name, data) = load_scene_arg_quietly(arg, allow_outside, None)?;
    print_warnings(&data);
    Ok((name, data))
}

fn print_warnings(data: &SceneData) {
    for w in &data.warnings {
        eprintln!("warning: {}", escape_for_message(w));
    }
}

/// [`load_scene_arg`] without printing, with the camera of a glTF file to view from.
fn load_scene_arg_quietly(
    arg: &str,
    allow_outside: bool,
    camera: Option<usize>,
) -> Result<(String, SceneData)> {
    let path = Path::new(arg);
    if let Some(n) = camera
        && !(mappa::scene::is_model_file(path) && path.is_file())
    {
        return Err(Error::InvalidArgument(format!(
            "--camera {n}: picks a camera of a glTF file; {arg:?} is not one (a TOML scene \
             has its own [camera])"
        )));
    }
    if let Some(n) = camera {
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| arg.to_string());
        return Ok((
            name,
            mappa::scene::load_model_file(path, allow_outside, Some(n))?,
        ));
    }
    let built_in = builtin(arg);
    // A name that is both a built-in scene and something on disk: a file wins, anything else
    // (a folder, say) gives way to the built-in scene; either way the choice is said.
    if let (Some(_), true) = (built_in, path.exists()) {
        if path.is_file() {
            eprintln!(
                "warning: {arg:?} names a built-in scene and a file here; using the file {}",
                escape_for_message(&path.display().to_string())
            );
        } else {
            eprintln!(
                "warning: {arg:?} names a built-in scene and a folder here; using the built-in \
                 scene (give a path such as ./{arg}/scene.toml for a file in the folder)"
            );
        }
    }
    if path.exists() && (path.is_file() || built_in.is_none()) {
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| arg.to_string());
        return Ok((name, load_scene_file(path, allow_outside)?));
    }
    match built_in {
        Some(b) => Ok((b.name.to_string(), b.load()?)),
        None => {
            let names: Vec<_> = BUILTIN_SCENES
                .iter()
                .chain(BENCH_SCENES)
                .map(|s| s.name)
                .collect();
            Err(Error::io(
                path,
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    format!(
                        "no such scene file, and no built-in scene of that name (built-in: {})",
                        names.join(", ")
                    ),
                ),
            ))
        }
    }
}

/// `out.png` + frame 3 → `out_0003.png`.
fn frame_path(output: &Path, frame: u32) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "frame".into());
    let ext = output
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_else(|| "png".into());
    output.with_file_name(format!("{stem}_{frame:04}.{ext}"))
}

fn check_output_path(output: &Path) -> Result<()> {
    let ext = output
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase());
    if ext.as_deref() != Some("png") {
        return Err(Error::InvalidArgument(format!(
            "{}: the output must be a .png file",
            output.display()
        )));
    }
    if let Some(dir) = output.parent().filter(|p| !p.as_os_str().is_empty())
        && !dir.is_dir()
    {
        return Err(Error::InvalidArgument(format!(
            "{}: the output folder {} does not exist",
            output.display(),
            dir.display()
        )));
    }
    Ok(())
}

fn render(gpu: &GpuContext, args: &RenderArgs) -> Result<()> {
    check_output_path(&args.output)?;
    let (_, mut data) =
        load_scene_arg_quietly(&args.scene, args.allow_outside_assets, args.camera)?;
    print_warnings(&data);
    let start = args.time.unwrap_or(data.preview_time);
    // Every frame's time is checked before the first is rendered: no partial sequence.
    let last = start + (args.frames - 1) as f32 / args.fps;
    data.check_time(start)
        .and_then(|()| data.check_time(last))
        .map_err(|m| {
            Error::InvalidArgument(format!(
                "--time {start} with {} frames at --fps {} (last frame at t = {last} s): {m}",
                args.frames, args.fps
            ))
        })?;
    let mut renderer = Renderer::new(gpu)?;
    if let Some(view) = args.debug_view {
        renderer.set_debug_view(view);
    }
    let mut msaa = !args.no_msaa;
    let missing = renderer.fit_to_adapter(&mut data, &mut msaa);
    if !missing.is_empty() {
        let adapter = gpu.adapter.get_info().name;
        if !args.allow_missing_features {
            return Err(Error::InvalidArgument(format!(
                "{}: not as asked on this adapter ({adapter}): {}; pass \
                 --allow-missing-features to render without it, or choose another adapter \
                 (MAPPA_ADAPTER)",
                args.scene,
                missing.join("; ")
            )));
        }
        for m in &missing {
            eprintln!(
                "warning: {} on {adapter}: {m}; rendered without it",
                args.scene
            );
        }
    }
    let mut scene = renderer.prepare(data)?;
    let (w, h) = args.size;
    if args.frames == 1 {
        let image = renderer.render_image(&mut scene, start, w, h, msaa)?;
        write_png_atomic(&image, &args.output)?;
        eprintln!("wrote {}", args.output.display());
        return Ok(());
    }
    let bar = ProgressBar::new(args.frames as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames  {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    // All or nothing: frames are staged beside their places and moved there at the end.
    let mut frames = mappa::output::Sequence::default();
    for i in 0..args.frames {
        let t = start + i as f32 / args.fps;
        let image = renderer.render_image(&mut scene, t, w, h, msaa)?;
        frames.stage_png(&image, &frame_path(&args.output, i + 1))?;
        bar.inc(1);
    }
    frames.commit()?;
    bar.finish();
    eprintln!(
        "wrote {} .. {}",
        frame_path(&args.output, 1).display(),
        frame_path(&args.output, args.frames).display()
    );
    for line in renderer.capture_report(&scene) {
        eprintln!("{line}");
    }
    Ok(())
}

fn list(adapters: bool) -> Result<()> {
    if adapters {
        let list = list_adapters();
        if list.is_empty() {
            return Err(Error::NoAdapter {
                details: "wgpu enumerated no adapters on any backend".into(),
            });
        }
        for (i, a) in list.iter().enumerate() {
            println!("{}{a}", if i == 0 { "* " } else { "  " });
        }
        println!("(* = the default choice; pick another with --adapter NAME or MAPPA_ADAPTER)");
        return Ok(());
    }
    println!("Built-in scenes:");
    for s in BUILTIN_SCENES {
        println!("  {:<12} {}", s.name, s.techniques);
    }
    println!("\nBenchmark scenes (mappa bench NAME):");
    for s in BENCH_SCENES {
        println!("  {:<14} {}", s.name, s.techniques);
    }
    println!("\nTechniques (docs/techniques.md sections), all implemented:");
    println!("  {:<4} {:<40} built-in scenes", "§", "technique");
    println!(
        "  {:<4} {:<40} basics",
        "-", "Blinn-Phong lighting, textures, meshes"
    );
    for t in mappa::techniques::registry::REGISTRY {
        println!("  {:<4} {:<40} {}", t.section, t.name, t.scenes.join(", "));
    }
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    let adapter = cli.adapter.as_deref();
    match cli.command {
        Command::List { adapters } => list(adapters),
        Command::View {
            scene,
            size,
            no_vsync,
            no_msaa,
            screenshot,
            after_frames,
            allow_outside_assets,
            fly,
            camera,
        } => {
            if let Some(path) = &screenshot {
                check_output_path(path)?;
            }
            let gpu = GpuContext::new(adapter)?;
            mappa::viewer::run(
                &gpu,
                mappa::viewer::ViewOptions {
                    scene,
                    allow_outside_assets,
                    size,
                    vsync: !no_vsync,
                    msaa: !no_msaa,
                    screenshot: screenshot.map(|p| (p, after_frames)),
                    fly,
                    camera,
                },
            )
        }
        Command::BakeNormal {
            height,
            output,
            strength,
        } => bake_normal(&height, &output, strength),
        Command::Render(args) => render(&GpuContext::new(adapter)?, &args),
        Command::Explain {
            scene,
            pixel,
            time,
            size,
            json,
            msaa,
            camera,
            allow_outside_assets,
        } => explain(
            &GpuContext::new(adapter)?,
            (&scene, camera, allow_outside_assets),
            (time, size, pixel),
            (msaa, json),
        ),
        Command::Gallery {
            output,
            size,
            conformance,
        } => {
            let gpu = GpuContext::new(adapter)?;
            let mut renderer = Renderer::new(&gpu)?;
            let bar = ProgressBar::new(BUILTIN_SCENES.len() as u64);
            let (entries, pairs) = mappa::gallery::write_gallery_with(
                &mut renderer,
                &output,
                size,
                conformance.as_deref(),
                |done, _, name| {
                    bar.set_position(done as u64);
                    bar.set_message(name.to_string());
                },
            )?;
            bar.finish_and_clear();
            eprintln!(
                "wrote {} scene(s), {} conformance pair(s) and {}",
                entries.len(),
                pairs.len(),
                output.join("index.html").display()
            );
            Ok(())
        }
        Command::Bench {
            scenes,
            frames,
            rounds,
            size,
            msaa,
            linear_output,
            json,
            allow_outside_assets,
        } => {
            let names: Vec<String> = if scenes.is_empty() {
                BUILTIN_SCENES.iter().map(|s| s.name.to_string()).collect()
            } else {
                scenes
            };
            let mut loaded = Vec::new();
            for n in &names {
                let (name, data) = load_scene_arg(n, allow_outside_assets)?;
                loaded.extend(mappa::bench::with_variants(&name, data));
            }
            let gpu = GpuContext::new(adapter)?;
            let opts = BenchOptions {
                frames: frames as usize,
                rounds: rounds as usize,
                width: size.0,
                height: size.1,
                msaa,
                linear_output,
                ..BenchOptions::default()
            };
            let report = run_bench(&gpu, loaded, &opts)?;
            if json {
                let text = serde_json::to_string_pretty(&report)
                    .map_err(|e| Error::InvalidArgument(format!("JSON encoding failed: {e}")))?;
                println!("{text}");
            } else {
                print!("{}", report.table());
            }
            Ok(())
        }
    }
}

/// Keeps freed memory in the process for reuse. Mesa's lavapipe allocates its binned scene
/// (tens of MB for 100k small triangles) afresh each frame; with glibc's defaults those blocks
/// go back to the kernel and every frame page-faults them in again, which made the same
/// frame's time depend on what ran before it (the 100k-quad bench floor: 48 or 64 ms).
/// Blocks up to 64 MiB come from the heap, and up to 256 MiB of free heap is kept.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_freed_memory() {
    // SAFETY: mallopt only sets allocator parameters; called before any other thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 64 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_freed_memory() {}

/// Restores the default action of SIGPIPE (Rust ignores it), so that a closed stdout
/// (`mappa list | head -c 1`) ends the program quietly, as it ends other command-line tools,
/// instead of a "Broken pipe" panic in `println!`.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn quiet_on_closed_pipe() {
    // SAFETY: sets a signal disposition before any other thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn quiet_on_closed_pipe() {}

fn main() -> ExitCode {
    keep_freed_memory();
    quiet_on_closed_pipe();
    // Mesa's Vulkan drivers print "XDG_RUNTIME_DIR is invalid or not set" on headless
    // machines while probing for Wayland; mappa's commands are not Wayland clients, so
    // give them a harmless value to keep that noise out of the output.
    #[cfg(target_os = "linux")]
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        // SAFETY: still single-threaded here; nothing else reads the environment yet.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir()) };
    }
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("error")).init();
    // `mappa view --help` lists the viewer's keyboard shortcuts after its options.
    let shortcuts: String = std::iter::once("Keyboard and mouse in the viewer:".to_string())
        .chain(
            mappa::viewer::session::SHORTCUTS
                .iter()
                .map(|(keys, what)| format!("  {keys:<18} {what}")),
        )
        .collect::<Vec<_>>()
        .join("\n");
    let matches = <Cli as clap::CommandFactory>::command()
        .mut_subcommand("view", |view| view.after_help(shortcuts))
        .get_matches();
    let cli = match <Cli as clap::FromArgMatches>::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // Names from a file (paths, URIs) may hold control or direction-override
            // characters: print them escaped, keeping the message's own line breaks.
            let text = e.to_string();
            let lines: Vec<String> = text
                .lines()
                .map(mappa::assets::escape_for_message)
                .collect();
            eprintln!("error: {}", lines.join("\n"));
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
