//! The fuzz harness: hostile inputs give an error or a result, never a panic, never a hang.
//!
//! Mutation-based and seeded, on stable Rust: every built-in scene and the documented
//! example (TOML), the test assets (OBJ, GLB, and the GLB rewritten as a `.gltf` with a
//! data: URI buffer) and a PNG are mutated (bit flips, interesting bytes, cut, repeated and
//! dropped ranges; in text, numbers replaced by extreme values and lines dropped or
//! repeated) and loaded through the library's public loaders. The regressions include the
//! amplification cases (a 32 KB PNG whose header says 16384², six faces or twelve textures
//! naming it, 100 faces where 6 are expected, meshes and particle systems whose parameters
//! ask for minutes of work).
//!
//! Every case runs in a child process (this test binary again, running only
//! [`fuzz_child`]) under a memory ceiling ([`MEMORY_LIMIT`], RLIMIT_AS) and the parent's
//! time limit ([`CASE_LIMIT`]): a case that aborts the child (a failed allocation, which no
//! `catch_unwind` can catch) or hangs fails the test by name, and a fresh child takes the
//! remaining cases. A failing input is written to `target/fuzz-failures/` to be kept in
//! `tests/fuzz/regressions/`, whose every file is run first on each run.
//!
//! Budget: `MAPPA_FUZZ_SECONDS` (default 40) of mutated cases after the regressions;
//! `MAPPA_FUZZ_SEED` picks another sequence (the default one is fixed, so CI is
//! reproducible). A longer run: `MAPPA_FUZZ_SECONDS=1800 cargo test --test fuzz -- --nocapture`.

mod common;

use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use mappa::assets::{
    AssetRoot, ColorSpace, Image, LoadLimits, load_gltf, load_obj, load_obj_model,
};
use mappa::scene::load_scene_str;

/// A case slower than this is a hang (generous: the slowest accepted case loads in about
/// 20 s on a loaded 2-core machine).
const CASE_LIMIT: Duration = Duration::from_secs(120);

/// The child's address-space ceiling: a case that needs more aborts its child, and the
/// test names it.
const MEMORY_LIMIT: u64 = 4 << 30;

/// The most an image case may decode to: what a scene can still hold for one texture
/// (its CPU and GPU copies with mips are 8/3 of it, within the 2 GiB scene limit).
const IMAGE_CASE_BYTES: u64 = 768 << 20;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Scene,
    Obj,
    Gltf,
    Glb,
    Png,
    /// The harness's own check: a case that asks for more memory than the ceiling.
    Allocate,
    /// The harness's own check: a case that never ends.
    Hang,
}

impl Kind {
    fn extension(self) -> &'static str {
        match self {
            Kind::Scene => "toml",
            Kind::Obj => "obj",
            Kind::Gltf => "gltf",
            Kind::Glb => "glb",
            Kind::Png => "png",
            Kind::Allocate => "allocate",
            Kind::Hang => "hang",
        }
    }

    fn of(path: &Path) -> Option<Kind> {
        match path.extension()?.to_str()? {
            "toml" => Some(Kind::Scene),
            "obj" => Some(Kind::Obj),
            "gltf" => Some(Kind::Gltf),
            "glb" => Some(Kind::Glb),
            "png" => Some(Kind::Png),
            "allocate" => Some(Kind::Allocate),
            "hang" => Some(Kind::Hang),
            _ => None,
        }
    }
}

/// One input: its kind, bytes, and the folder its relative paths resolve in.
#[derive(Clone)]
struct Case {
    kind: Kind,
    bytes: Vec<u8>,
    folder: PathBuf,
    label: String,
}

/// Loads a case; `Ok(true)` when it loaded, `Ok(false)` for a clean error.
fn run_case(case: &Case) -> bool {
    let root = AssetRoot::Dir {
        root: case.folder.clone(),
        allow_outside: false,
    };
    let name = Path::new("fuzz");
    match case.kind {
        Kind::Scene => match std::str::from_utf8(&case.bytes) {
            Ok(text) => load_scene_str(text, Path::new("fuzz.toml"), &root).is_ok(),
            Err(_) => false,
        },
        Kind::Obj => {
            let geometry = load_obj(&case.bytes, name).is_ok();
            // With its materials: an `mtllib` goes through the folder rule.
            load_obj_model(&case.bytes, &root, "fuzz.obj", LoadLimits::default()).is_ok()
                && geometry
        }
        Kind::Gltf | Kind::Glb => load_gltf(&case.bytes, &root, "fuzz.glb").is_ok(),
        Kind::Png => {
            Image::decode_within(&case.bytes, name, ColorSpace::Srgb, IMAGE_CASE_BYTES).is_ok()
        }
        Kind::Allocate => {
            // Twice the ceiling, touched so that it is really taken.
            let big = vec![1u8; 2 * MEMORY_LIMIT as usize];
            big.iter().step_by(4096).count() > 0
        }
        Kind::Hang => loop {
            std::thread::sleep(Duration::from_secs(3600));
        },
    }
}

/// splitmix64: a small seeded generator, so a failing sequence can be replayed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

const EXTREMES: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1",
    "2",
    "1e30",
    "-1e30",
    "1e-30",
    "4294967295",
    "4294967296",
    "2147483648",
    "4000000000",
    "99",
    "65535",
    "16385",
    "-0.0",
];

const INTERESTING_BYTES: &[u8] = &[0, 0xff, 0x7f, 0x80, b'\n', b'"', b'[', b'{', b'%', b'\\'];

/// Replaces the `k`-th number of a text (a digit run with its sign, point and exponent).
fn replace_number(text: &str, rng: &mut Rng) -> Option<String> {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_digit() {
            let mut start = i;
            if start > 0 && bytes[start - 1] == b'-' {
                start -= 1;
            }
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'.') {
                i += 1;
            }
            spans.push(start..i);
        } else {
            i += 1;
        }
    }
    if spans.is_empty() {
        return None;
    }
    let span = spans[rng.below(spans.len())].clone();
    let value = EXTREMES[rng.below(EXTREMES.len())];
    Some(format!(
        "{}{value}{}",
        &text[..span.start],
        &text[span.end..]
    ))
}

fn mutate_lines(text: &str, rng: &mut Rng) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    if lines.is_empty() {
        return String::new();
    }
    let k = rng.below(lines.len());
    match rng.below(3) {
        0 => {
            lines.remove(k);
        }
        1 => {
            let line = lines[k];
            lines.insert(k, line);
        }
        _ => {
            let j = rng.below(lines.len());
            lines.swap(k, j);
        }
    }
    lines.join("\n")
}

fn mutate_bytes(bytes: &mut Vec<u8>, rng: &mut Rng) {
    if bytes.is_empty() {
        bytes.push(0);
        return;
    }
    let at = rng.below(bytes.len());
    match rng.below(6) {
        0 => bytes[at] ^= 1 << rng.below(8),
        1 => bytes[at] = INTERESTING_BYTES[rng.below(INTERESTING_BYTES.len())],
        2 => bytes.truncate(at),
        3 => {
            let end = (at + 1 + rng.below(64)).min(bytes.len());
            bytes.drain(at..end);
        }
        4 => {
            let end = (at + 1 + rng.below(64)).min(bytes.len());
            let copy = bytes[at..end].to_vec();
            bytes.splice(at..at, copy);
        }
        _ => {
            // A 32-bit field set to an extreme value (sizes and counts in binary headers).
            let value: u32 = [0, 1, 0x7fff_ffff, 0xffff_ffff, 0x4000, 0x10_0000][rng.below(6)];
            for (k, b) in value.to_le_bytes().iter().enumerate() {
                if let Some(slot) = bytes.get_mut(at + k) {
                    *slot = *b;
                }
            }
        }
    }
}

/// One to three mutations of a seed input.
fn mutate(seed: &Case, rng: &mut Rng) -> Case {
    let mut case = seed.clone();
    for _ in 0..1 + rng.below(3) {
        let text_kind = matches!(case.kind, Kind::Scene | Kind::Obj | Kind::Gltf);
        let choice = rng.below(4);
        match (text_kind, std::str::from_utf8(&case.bytes)) {
            (true, Ok(text)) if choice == 0 => {
                if let Some(t) = replace_number(text, rng) {
                    case.bytes = t.into_bytes();
                }
            }
            (true, Ok(text)) if choice == 1 => case.bytes = mutate_lines(text, rng).into_bytes(),
            _ => mutate_bytes(&mut case.bytes, rng),
        }
    }
    case
}

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The GLB's JSON chunk with its binary chunk moved into a data: URI (a `.gltf` seed).
fn gltf_from_glb(glb: &[u8]) -> Vec<u8> {
    use base64::Engine;
    let (mut doc, bin) = common::glb_parts(glb);
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bin)
    );
    doc["buffers"][0]["uri"] = serde_json::Value::String(uri);
    serde_json::to_vec_pretty(&doc).unwrap()
}

fn seeds() -> Vec<Case> {
    let root = manifest();
    let assets = root.join("tests/assets");
    let mut seeds = Vec::new();
    let mut add = |kind, bytes: Vec<u8>, folder: &Path, label: &str| {
        seeds.push(Case {
            kind,
            bytes,
            folder: folder.to_path_buf(),
            label: label.to_string(),
        })
    };
    for entry in std::fs::read_dir(root.join("scenes")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let label = path.file_name().unwrap().to_string_lossy().into_owned();
            // Built-in scenes name their assets by file name: the test assets folder.
            add(Kind::Scene, std::fs::read(&path).unwrap(), &assets, &label);
        }
    }
    let example = root.join("docs/example");
    add(
        Kind::Scene,
        std::fs::read(example.join("scene.toml")).unwrap(),
        &example,
        "example scene",
    );
    add(
        Kind::Obj,
        std::fs::read(assets.join("gem.obj")).unwrap(),
        &assets,
        "gem.obj",
    );
    let glb = std::fs::read(assets.join("crate.glb")).unwrap();
    add(Kind::Gltf, gltf_from_glb(&glb), &assets, "crate.gltf");
    add(Kind::Glb, glb, &assets, "crate.glb");
    // Khronos sample models: per-primitive materials and samplers, COLOR_0 and
    // KHR_materials-free files, EXT_mesh_gpu_instancing (each beside its buffers).
    for model in ["TextureSettingsTest", "VertexColorTest", "SimpleInstancing"] {
        let folder = assets.join("khronos").join(model);
        let text = std::fs::read(folder.join(format!("{model}.gltf"))).unwrap();
        add(Kind::Gltf, text, &folder, &format!("{model}.gltf"));
    }
    add(
        Kind::Png,
        std::fs::read(example.join("tiles.png")).unwrap(),
        &example,
        "tiles.png",
    );
    seeds
}

fn regressions() -> Vec<Case> {
    let dir = manifest().join("tests/fuzz/regressions");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| Kind::of(p).is_some())
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| Case {
            kind: Kind::of(&p).unwrap(),
            bytes: std::fs::read(&p).unwrap(),
            folder: dir.clone(),
            label: p.file_name().unwrap().to_string_lossy().into_owned(),
        })
        .collect()
}

/// What became of the cases.
#[derive(Default, Debug)]
struct Tally {
    loaded: usize,
    refused: usize,
    failures: Vec<String>,
}

/// Panics seen on any thread, also those a loader caught and turned into an error (its
/// guard is a safety net, not a licence: a caught panic is still a bug to fix).
static PANICS: AtomicUsize = AtomicUsize::new(0);

fn count_panics_quietly() {
    std::panic::set_hook(Box::new(|_| {
        PANICS.fetch_add(1, Ordering::SeqCst);
    }));
}

/// The child's answers start with this (libtest prints its own text around them).
const ANSWER: &str = "@fuzz-case ";

/// In a child started by [`Children`] (`MAPPA_FUZZ_CHILD` set): reads cases from standard
/// input, a line each (`kind<TAB>folder<TAB>file holding the bytes`), and answers each with
/// `@fuzz-case loaded|refused|panic`. Elsewhere it does nothing.
#[test]
fn fuzz_child() {
    if std::env::var_os("MAPPA_FUZZ_CHILD").is_none() {
        return;
    }
    count_panics_quietly();
    let stdin = std::io::stdin();
    let mut out = std::io::stdout();
    for line in stdin.lock().lines() {
        let Ok(line) = line else { break };
        let mut parts = line.splitn(3, '\t');
        let (Some(kind), Some(folder), Some(file)) = (parts.next(), parts.next(), parts.next())
        else {
            break;
        };
        let case = Case {
            kind: Kind::of(Path::new(&format!("x.{kind}"))).expect("a known kind"),
            bytes: std::fs::read(file).expect("the case file"),
            folder: PathBuf::from(folder),
            label: String::new(),
        };
        let before = PANICS.load(Ordering::SeqCst);
        let outcome = std::panic::catch_unwind(|| run_case(&case));
        let answer = match outcome {
            _ if PANICS.load(Ordering::SeqCst) > before => "panic",
            Ok(true) => "loaded",
            Ok(false) => "refused",
            Err(_) => "panic",
        };
        let _ = writeln!(out, "{ANSWER}{answer}");
        let _ = out.flush();
    }
}

/// One child process and the channel its answers arrive on.
struct ChildRun {
    child: Child,
    input: ChildStdin,
    answers: mpsc::Receiver<String>,
}

impl ChildRun {
    /// This test binary again, running only [`fuzz_child`], with its address space held
    /// to [`MEMORY_LIMIT`].
    fn start() -> ChildRun {
        let mut command = Command::new(std::env::current_exe().unwrap());
        command
            .args(["--exact", "fuzz_child", "--nocapture", "--test-threads=1"])
            .env("MAPPA_FUZZ_CHILD", "1")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null());
        #[cfg(all(target_os = "linux", target_env = "gnu"))]
        {
            use std::os::unix::process::CommandExt;
            // SAFETY: setrlimit is async-signal-safe; nothing else runs between fork and exec.
            unsafe {
                command.pre_exec(|| {
                    let limit = libc::rlimit {
                        rlim_cur: MEMORY_LIMIT,
                        rlim_max: MEMORY_LIMIT,
                    };
                    if libc::setrlimit(libc::RLIMIT_AS, &limit) != 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                    Ok(())
                });
            }
        }
        let mut child = command.spawn().expect("start a fuzz child");
        let input = child.stdin.take().unwrap();
        let output = child.stdout.take().unwrap();
        let (send, answers) = mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(output).lines() {
                let Ok(line) = line else { break };
                // The first answer follows libtest's `test fuzz_child ... ` on its line.
                if let Some(at) = line.find(ANSWER)
                    && send.send(line[at + ANSWER.len()..].to_string()).is_err()
                {
                    break;
                }
            }
        });
        ChildRun {
            child,
            input,
            answers,
        }
    }

    fn stop(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Runs cases in child processes, each within `limit` and [`MEMORY_LIMIT`].
fn run_all(
    cases: impl Iterator<Item = Case>,
    tally: &mut Tally,
    deadline: Option<Instant>,
    limit: Duration,
) {
    let files = tempfile::tempdir().unwrap();
    let mut run = ChildRun::start();
    for (n, case) in cases.enumerate() {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        let label = format!("{} ({})", case.label, case.kind.extension());
        let file = files.path().join(format!("case{n}"));
        std::fs::write(&file, &case.bytes).unwrap();
        let line = format!(
            "{}\t{}\t{}\n",
            case.kind.extension(),
            case.folder.display(),
            file.display()
        );
        let sent = run
            .input
            .write_all(line.as_bytes())
            .and_then(|()| run.input.flush());
        let answer = match sent {
            Ok(()) => run.answers.recv_timeout(limit),
            Err(_) => Err(mpsc::RecvTimeoutError::Disconnected),
        };
        match answer.as_deref() {
            Ok("loaded") => tally.loaded += 1,
            Ok("refused") => tally.refused += 1,
            Ok(_) => tally.failures.push(save_failure(&case, "panic")),
            Err(mpsc::RecvTimeoutError::Timeout) => {
                tally
                    .failures
                    .push(format!("{label}: no answer in {limit:?} (a hang)"));
                run.stop();
                run = ChildRun::start();
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                let status = run.child.wait().ok();
                tally.failures.push(save_failure(
                    &case,
                    &format!(
                        "the child process died ({}; an abort, or more than {} GiB of memory)",
                        status.map_or("no status".to_string(), |s| s.to_string()),
                        MEMORY_LIMIT >> 30
                    ),
                ));
                run = ChildRun::start();
            }
        }
        let _ = std::fs::remove_file(&file);
    }
    run.stop();
}

fn save_failure(case: &Case, what: &str) -> String {
    let dir = manifest().join("target/fuzz-failures");
    let _ = std::fs::create_dir_all(&dir);
    let hash = case.bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x100_0000_01b3)
    });
    let path = dir.join(format!("{hash:016x}.{}", case.kind.extension()));
    let _ = std::fs::write(&path, &case.bytes);
    format!(
        "{} ({}): {what}; input saved as {}",
        case.label,
        case.kind.extension(),
        path.display()
    )
}

#[test]
fn hostile_inputs_give_errors_never_panics_or_hangs() {
    let env_number = |name: &str, default: u64| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let budget = Duration::from_secs(env_number("MAPPA_FUZZ_SECONDS", 40));
    let seed = env_number("MAPPA_FUZZ_SEED", 0x006d_6170_7061);

    let mut regression_tally = Tally::default();
    let regression_cases = regressions();
    let regression_count = regression_cases.len();
    run_all(
        regression_cases.into_iter(),
        &mut regression_tally,
        None,
        CASE_LIMIT,
    );

    let seeds = seeds();
    let mut rng = Rng(seed);
    let mut tally = Tally::default();
    let deadline = Instant::now() + budget;
    let cases = std::iter::from_fn(|| {
        let from = &seeds[rng.below(seeds.len())];
        Some(mutate(from, &mut rng))
    });
    run_all(cases, &mut tally, Some(deadline), CASE_LIMIT);

    println!(
        "fuzz: {regression_count} regression files ({} loaded, {} refused); {} mutated cases \
         in {budget:?} with seed {seed:#x} ({} loaded, {} refused); each in a child process \
         under {} GiB and {CASE_LIMIT:?}",
        regression_tally.loaded,
        regression_tally.refused,
        tally.loaded + tally.refused + tally.failures.len(),
        tally.loaded,
        tally.refused,
        MEMORY_LIMIT >> 30
    );
    let failures: Vec<_> = regression_tally
        .failures
        .iter()
        .chain(&tally.failures)
        .collect();
    assert!(
        regression_count > 0,
        "tests/fuzz/regressions holds the inputs that ever failed"
    );
    assert!(
        tally.loaded + tally.refused > 0,
        "the budget ran no mutated case"
    );
    assert!(failures.is_empty(), "failures:\n{failures:#?}");
}

#[test]
fn the_memory_and_time_ceilings_stop_an_abort_and_a_hang() {
    let case = |kind, label: &str| Case {
        kind,
        bytes: Vec::new(),
        folder: manifest(),
        label: label.to_string(),
    };
    let png = std::fs::read(manifest().join("docs/example/tiles.png")).unwrap();
    let cases = vec![
        case(Kind::Allocate, "eight GiB"),
        case(Kind::Hang, "forever"),
        Case {
            bytes: png,
            ..case(Kind::Png, "tiles.png")
        },
    ];
    let mut tally = Tally::default();
    run_all(cases.into_iter(), &mut tally, None, Duration::from_secs(5));
    assert_eq!(tally.failures.len(), 2, "{:#?}", tally.failures);
    assert!(
        tally.failures[0].contains("eight GiB") && tally.failures[0].contains("child process died"),
        "{}",
        tally.failures[0]
    );
    assert!(tally.failures[1].contains("forever") && tally.failures[1].contains("a hang"));
    // A fresh child takes the case after them.
    assert_eq!(tally.loaded, 1);
}
