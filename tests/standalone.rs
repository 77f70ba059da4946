//! The repository stands alone: no code, scene or document refers to a file outside it
//! (the project's specification and design notes live beside the repository, not in it;
//! docs/techniques.md is the repository's own account of each technique).

use std::path::{Path, PathBuf};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with('.') || name == "target" || name == "gallery" {
            continue;
        }
        if path.is_dir() {
            files(&path, out);
        } else if path.extension().is_some_and(|e| {
            ["rs", "md", "toml", "wgsl", "html", "sh"].contains(&e.to_str().unwrap_or(""))
        }) || path.parent().is_some_and(|p| p.ends_with("scripts"))
        {
            out.push(path);
        }
    }
}

#[test]
fn no_file_refers_to_files_outside_the_repository() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut all = Vec::new();
    files(root, &mut all);
    assert!(all.len() > 50, "{}", all.len());
    // Spelled in pieces, so this file does not find itself.
    let outside = [
        ["SPEC", ".md"].concat(),
        ["DESIGN", ".md"].concat(),
        ["../", "shared"].concat(),
        ["SPEC", " §"].concat(),
    ];
    let mut found = Vec::new();
    for path in &all {
        let Ok(text) = std::fs::read_to_string(path) else {
            continue;
        };
        for (n, line) in text.lines().enumerate() {
            if outside.iter().any(|o| line.contains(o.as_str())) {
                found.push(format!("{}:{}: {line}", path.display(), n + 1));
            }
        }
    }
    assert!(
        found.is_empty(),
        "references outside the repository:\n{}",
        found.join("\n")
    );
    // And the sections the code cites exist in docs/techniques.md.
    let techniques = std::fs::read_to_string(root.join("docs/techniques.md")).unwrap();
    for section in [
        "1", "2a", "2b", "2c", "2d", "3", "4", "5", "6", "7", "8", "9", "10",
    ] {
        assert!(
            techniques.contains(&format!("## {section}. "))
                || techniques.contains(&format!("### {section}. ")),
            "docs/techniques.md has no section {section}"
        );
    }
}
