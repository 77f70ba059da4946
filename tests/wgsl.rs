//! Every shader program the crate builds parses and validates with naga (no GPU needed),
//! and every `.wgsl` file under `src/` is part of at least one of them.

use std::path::{Path, PathBuf};

fn wgsl_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("readable source folder") {
        let path = entry.expect("entry").path();
        if path.is_dir() {
            wgsl_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "wgsl") {
            out.push(path);
        }
    }
}

/// The renderer's programs and the viewer's.
fn programs() -> Vec<(&'static str, String)> {
    let mut all = mappa::render::shaders::all_shader_sources();
    all.extend(mappa::viewer::shader_sources());
    all
}

#[test]
fn every_shader_program_validates() {
    let mut failures = Vec::new();
    for (name, source) in programs() {
        let module = match naga::front::wgsl::parse_str(&source) {
            Ok(m) => m,
            Err(e) => {
                failures.push(e.emit_to_string_with_path(&source, name));
                continue;
            }
        };
        let mut validator = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        );
        if let Err(e) = validator.validate(&module) {
            failures.push(e.emit_to_string_with_path(&source, name));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_wgsl_file_is_compiled_by_some_program() {
    let mut files = Vec::new();
    wgsl_files(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("src"),
        &mut files,
    );
    assert!(files.len() >= 4, "found only {files:?}");
    let programs = programs();
    for file in &files {
        let text = std::fs::read_to_string(file).expect("readable shader");
        assert!(
            programs.iter().any(|(_, s)| s.contains(&text)),
            "{} is not part of any shader program, so nothing validates it",
            file.display()
        );
    }
}
