//! The fuzz harness: hostile inputs give an error or a result, never a panic, never a hang.
//!
//! Mutation-based and seeded, on stable Rust: every built-in scene and the documented
//! example (TOML), the test assets (OBJ, GLB, and the GLB rewritten as a `.gltf` with a
//! data: URI buffer) and a PNG are mutated (bit flips, interesting bytes, cut, repeated and
//! dropped ranges; in text, numbers replaced by extreme values and lines dropped or
//! repeated) and loaded through the library's public loaders. Each case runs on a worker
//! thread; one that takes longer than `CASE_LIMIT` fails the test as a hang. A failing
//! input is written to `target/fuzz-failures/` to be kept in `tests/fuzz/regressions/`,
//! whose every file is run first on each run.
//!
//! Budget: `MAPPA_FUZZ_SECONDS` (default 40) of mutated cases after the regressions;
//! `MAPPA_FUZZ_SEED` picks another sequence (the default one is fixed, so CI is
//! reproducible). A longer run: `MAPPA_FUZZ_SECONDS=1800 cargo test --test fuzz -- --nocapture`.

mod common;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use mappa::assets::{AssetRoot, ColorSpace, Image, load_gltf, load_obj};
use mappa::scene::load_scene_str;

/// A case slower than this is a hang (generous: the slowest built-in scene loads in a few
/// seconds on a loaded 2-core machine).
const CASE_LIMIT: Duration = Duration::from_secs(120);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Scene,
    Obj,
    Gltf,
    Glb,
    Png,
}

impl Kind {
    fn extension(self) -> &'static str {
        match self {
            Kind::Scene => "toml",
            Kind::Obj => "obj",
            Kind::Gltf => "gltf",
            Kind::Glb => "glb",
            Kind::Png => "png",
        }
    }

    fn of(path: &Path) -> Option<Kind> {
        match path.extension()?.to_str()? {
            "toml" => Some(Kind::Scene),
            "obj" => Some(Kind::Obj),
            "gltf" => Some(Kind::Gltf),
            "glb" => Some(Kind::Glb),
            "png" => Some(Kind::Png),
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
        Kind::Obj => load_obj(&case.bytes, name).is_ok(),
        Kind::Gltf | Kind::Glb => load_gltf(&case.bytes, &root, "fuzz.glb").is_ok(),
        Kind::Png => Image::decode(&case.bytes, name, ColorSpace::Srgb).is_ok(),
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

/// Runs cases on a worker thread, one at a time, each within [`CASE_LIMIT`].
fn run_all(cases: impl Iterator<Item = Case>, tally: &mut Tally, deadline: Option<Instant>) {
    let (to_worker, work) = mpsc::sync_channel::<Case>(0);
    let (to_main, results) = mpsc::channel::<(Case, std::thread::Result<bool>)>();
    let worker = std::thread::spawn(move || {
        for case in work {
            let outcome = std::panic::catch_unwind(|| run_case(&case));
            if to_main.send((case, outcome)).is_err() {
                break;
            }
        }
    });
    for case in cases {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        let label = format!("{} ({})", case.label, case.kind.extension());
        let panics_before = PANICS.load(Ordering::SeqCst);
        to_worker.send(case).unwrap();
        let answer = results.recv_timeout(CASE_LIMIT);
        let panicked = PANICS.load(Ordering::SeqCst) > panics_before;
        match answer {
            Ok((case, _)) if panicked => tally.failures.push(save_failure(&case, "panic")),
            Ok((_, Ok(true))) => tally.loaded += 1,
            Ok((_, Ok(false))) => tally.refused += 1,
            Ok((case, Err(_))) => tally.failures.push(save_failure(&case, "panic")),
            Err(_) => {
                tally
                    .failures
                    .push(format!("{label}: no answer in {CASE_LIMIT:?} (a hang)"));
                // The worker is stuck: stop here, leaving it behind.
                return;
            }
        }
    }
    drop(to_worker);
    let _ = worker.join();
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
    count_panics_quietly();

    let mut regression_tally = Tally::default();
    let regression_cases = regressions();
    let regression_count = regression_cases.len();
    run_all(regression_cases.into_iter(), &mut regression_tally, None);

    let seeds = seeds();
    let mut rng = Rng(seed);
    let mut tally = Tally::default();
    let deadline = Instant::now() + budget;
    let cases = std::iter::from_fn(|| {
        let from = &seeds[rng.below(seeds.len())];
        Some(mutate(from, &mut rng))
    });
    run_all(cases, &mut tally, Some(deadline));

    // Back to the default hook, so that this test's own assertions are shown.
    drop(std::panic::take_hook());
    println!(
        "fuzz: {regression_count} regression files ({} loaded, {} refused); {} mutated cases \
         in {budget:?} with seed {seed:#x} ({} loaded, {} refused)",
        regression_tally.loaded,
        regression_tally.refused,
        tally.loaded + tally.refused + tally.failures.len(),
        tally.loaded,
        tally.refused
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
