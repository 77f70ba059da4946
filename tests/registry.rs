//! The registry of techniques is complete: every entry has a built-in scene that uses it, a
//! golden image of that scene, a section in docs/techniques.md, a viewer switch that turns
//! it off (the scene's data changes), and a line in `mappa list`.

mod common;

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

/// Every technique that draws at a stage of the frame through `frame::stage` (the render
/// core names none of them) is a registry line, its scenes make its part, and its switch
/// turned off removes it (no pipeline of it is built for a scene that does not use it).
#[test]
fn every_stage_participant_is_registered_and_built_only_for_the_scenes_that_use_it() {
    let gpu = common::gpu();
    let mut renderer = mappa::render::Renderer::new(&gpu).unwrap();
    let ids = renderer.stage_participant_ids();
    assert!(
        ["skybox", "lens-flare", "sprites"]
            .iter()
            .all(|id| ids.contains(id)),
        "{ids:?}"
    );
    let mut problems = Vec::new();
    for id in ids {
        let Some(t) = REGISTRY.iter().find(|t| t.switch.id == id) else {
            problems.push(format!(
                "stage participant {id}: no registry line has its switch"
            ));
            continue;
        };
        for scene in t.scenes {
            let data = load_builtin(scene).unwrap();
            let mut off = Controls::default();
            off.set(&t.switch, false);
            let without = apply(&data, &off);
            let on = renderer.prepare(data).unwrap();
            if !renderer.stage_participants_used(&on).contains(&id) {
                problems.push(format!("{id}: {scene} does not build it"));
            }
            let mut without = renderer.prepare(without).unwrap();
            if renderer.stage_participants_used(&without).contains(&id) {
                problems.push(format!("{id}: {scene} builds it with its switch off"));
            }
            renderer
                .render_image(&mut without, 0.0, 64, 48, false)
                .unwrap();
        }
    }
    gpu.check_validation().expect("no validation errors");
    assert!(problems.is_empty(), "{problems:#?}");
}
