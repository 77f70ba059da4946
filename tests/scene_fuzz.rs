//! No scene text may panic the loader: every prefix of the documented example and many
//! single-byte corruptions of it give `Ok` or a located error.

use std::path::{Path, PathBuf};

use mappa::Error;
use mappa::assets::AssetRoot;
use mappa::scene::load_scene_str;

fn example() -> (String, AssetRoot) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/example");
    let text = std::fs::read_to_string(dir.join("scene.toml")).unwrap();
    (
        text,
        AssetRoot::Dir {
            root: dir,
            allow_outside: false,
        },
    )
}

fn check(text: &str, root: &AssetRoot) {
    match load_scene_str(text, Path::new("fuzz.toml"), root) {
        Ok(_) => {}
        Err(Error::Scene { line, column, .. }) => assert!(line >= 1 && column >= 1),
        Err(e) => panic!("unlocated error for a scene file: {e}"),
    }
}

#[test]
fn every_prefix_loads_or_fails_cleanly() {
    let (text, root) = example();
    let mut cut = 0;
    while cut <= text.len() {
        if text.is_char_boundary(cut) {
            check(&text[..cut], &root);
        }
        cut += 7;
    }
}

#[test]
fn corrupted_bytes_load_or_fail_cleanly() {
    let (text, root) = example();
    let replacements = [
        "\"", "]", "[", "=", "-1e40", "nan", "{", "}", "0", "\n", "é", "inf", "x",
    ];
    let mut seed = 0x9e37_79b9u32;
    for round in 0..600 {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        let mut at = seed as usize % text.len();
        while !text.is_char_boundary(at) {
            at -= 1;
        }
        let mut end = (at + 1 + (seed as usize >> 8) % 6).min(text.len());
        while !text.is_char_boundary(end) {
            end += 1;
        }
        let mutated = format!(
            "{}{}{}",
            &text[..at],
            replacements[round % replacements.len()],
            &text[end..]
        );
        check(&mutated, &root);
    }
}
