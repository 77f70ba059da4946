//! The registry of techniques is complete: every entry has a built-in scene that uses it, a
//! golden image of that scene, a section in docs/techniques.md, a viewer switch that turns
//! it off (the scene's data changes), and a line in `mappa list`.

use std::path::Path;

use mappa::scenes::{builtin, load_builtin};
use mappa::techniques::registry::REGISTRY;
use mappa::viewer::controls::{Controls, apply};

#[test]
fn every_registered_technique_has_its_scene_golden_docs_and_switch() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let docs = std::fs::read_to_string(root.join("docs/techniques.md")).unwrap();
    let mut problems = Vec::new();
    for t in REGISTRY {
        let heading = |level: &str| format!("{level} {}. ", t.section);
        if !docs.contains(&heading("##")) && !docs.contains(&heading("###")) {
            problems.push(format!(
                "{}: no section {} in docs/techniques.md",
                t.name, t.section
            ));
        }
        let switch = &t.switch;
        if t.scenes.is_empty() {
            problems.push(format!("{}: no built-in scene", t.name));
        }
        for scene in t.scenes {
            if builtin(scene).is_none() {
                problems.push(format!("{}: {scene} is not a built-in scene", t.name));
                continue;
            }
            if !root.join(format!("tests/golden/{scene}.png")).exists() {
                problems.push(format!("{}: no golden image of {scene}", t.name));
            }
            let data = load_builtin(scene).unwrap();
            if !switch.present_in(&data) {
                problems.push(format!("{}: {scene} does not use it", t.name));
                continue;
            }
            let mut off = Controls::default();
            off.set(switch, false);
            let before = format!("{:?}", apply(&data, &Controls::default()));
            if format!("{:?}", apply(&data, &off)) == before {
                problems.push(format!(
                    "{}: switching {:?} off changes nothing in {scene}",
                    t.name, t.switch.id
                ));
            }
        }
    }
    assert!(problems.is_empty(), "{problems:#?}");
}

#[test]
fn mappa_list_prints_every_registered_technique() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mappa"))
        .arg("list")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    for t in REGISTRY {
        assert!(
            text.lines()
                .any(|l| l.contains(t.name) && l.contains(t.scenes[0])),
            "mappa list lacks {}:\n{text}",
            t.name
        );
    }
}

#[test]
fn the_readme_table_is_the_registry() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md");
    let readme = std::fs::read_to_string(&path).unwrap();
    let (begin, end) = ("<!-- techniques:begin -->\n", "<!-- techniques:end -->");
    let start = readme
        .find(begin)
        .expect("README has the techniques markers")
        + begin.len();
    let stop = readme.find(end).expect("README has the end marker");
    let table = mappa::techniques::registry::markdown_table();
    if std::env::var("BLESS").is_ok_and(|v| v == "1") {
        let updated = format!("{}{table}{}", &readme[..start], &readme[stop..]);
        std::fs::write(&path, updated).unwrap();
        return;
    }
    assert_eq!(
        &readme[start..stop],
        table,
        "README's technique table is not the registry's; run with BLESS=1"
    );
}
