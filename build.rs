//! Embeds every `.wgsl` file under `src/` in a table the shader composer reads
//! (`shaders::compose`), so a technique's WGSL is found by its name wherever its folder is,
//! and no list of shader files is kept by hand.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn wgsl_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|entry| entry.expect("a readable folder entry").path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            wgsl_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "wgsl") {
            out.push(path);
        }
    }
}

fn main() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    println!("cargo:rerun-if-changed=src");
    let mut files = Vec::new();
    wgsl_files(&src, &mut files);
    let mut table = String::from("&[\n");
    let mut names = std::collections::BTreeMap::new();
    for file in &files {
        let relative = file
            .strip_prefix(&src)
            .expect("under src")
            .to_string_lossy()
            .replace('\\', "/");
        let name = file
            .file_stem()
            .expect("a file name")
            .to_string_lossy()
            .into_owned();
        if let Some(other) = names.insert(name.clone(), relative.clone()) {
            panic!("two WGSL files are named `{name}`: src/{other} and src/{relative}");
        }
        writeln!(
            table,
            "    WgslFile {{ name: {name:?}, path: {path:?}, text: include_str!({abs:?}) }},",
            path = format!("src/{relative}"),
            abs = file.display().to_string(),
        )
        .expect("writing to a string");
    }
    table.push(']');
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    std::fs::write(out.join("wgsl_files.rs"), table).expect("writable OUT_DIR");
}
