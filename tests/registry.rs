//! The registry of techniques is complete: every entry has a built-in scene that uses it, a
//! golden image of that scene, a section in docs/techniques.md, a viewer switch that turns
//! it off (the scene's data changes), and a line in `mappa list`.

mod common;

use std::path::Path;

use mappa::scene::SceneData;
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
/// turned off removes it or keeps the main view from drawing it (no pipeline of it is built
/// for a scene that does not use it; hidden particle systems are still simulated).
/// For each of `ids` (registered `kind`s, each named by its registry switch): every built-in
/// scene of its registry line, as loaded and with the switch off. An id that no registry
/// line has is a problem.
fn scenes_of(
    kind: &str,
    ids: &[&'static str],
    problems: &mut Vec<String>,
) -> Vec<(&'static str, &'static str, SceneData, SceneData)> {
    let mut out = Vec::new();
    for &id in ids {
        let Some(t) = REGISTRY.iter().find(|t| t.switch.id == id) else {
            problems.push(format!("{kind} {id}: no registry line has its switch"));
            continue;
        };
        let mut off = Controls::default();
        off.set(&t.switch, false);
        for &scene in t.scenes {
            let data = load_builtin(scene).unwrap();
            let without = apply(&data, &off);
            out.push((id, scene, data, without));
        }
    }
    out
}

#[test]
fn every_stage_participant_is_registered_and_built_only_for_the_scenes_that_use_it() {
    let gpu = common::gpu();
    let mut renderer = mappa::render::Renderer::new(&gpu).unwrap();
    let ids = renderer.stage_participant_ids();
    assert!(
        ["skybox", "lens-flare", "sprites", "particles"]
            .iter()
            .all(|id| ids.contains(id)),
        "{ids:?}"
    );
    let mut problems = Vec::new();
    for (id, scene, data, without) in scenes_of("stage participant", &ids, &mut problems) {
        let on = renderer.prepare(data).unwrap();
        if !renderer.stage_participants_used(&on).contains(&id) {
            problems.push(format!("{id}: {scene} does not build it"));
        }
        let mut without = renderer.prepare(without).unwrap();
        renderer
            .render_image(&mut without, 0.0, 64, 48, false)
            .unwrap();
        if renderer.stage_participants_used(&without).contains(&id)
            && renderer.stage_participants_drawn_last_frame().contains(&id)
        {
            problems.push(format!("{id}: {scene} draws it with its switch off"));
        }
    }
    gpu.check_validation().expect("no validation errors");
    assert!(problems.is_empty(), "{problems:#?}");
}

/// The object captures (`techniques::registry::object_captures`: the scene drawn from
/// other viewpoints for an object, shown on its surface; the render core names none of
/// them) are registry lines: the scenes of each one's line make its part, and with its
/// switch off they make none and draw no capture of that kind.
#[test]
fn every_object_capture_is_registered_and_made_only_for_the_scenes_that_use_it() {
    let gpu = common::gpu();
    let mut renderer = mappa::render::Renderer::new(&gpu).unwrap();
    let ids: Vec<&str> = mappa::techniques::registry::object_captures()
        .iter()
        .map(|c| c.id())
        .collect();
    assert_eq!(
        ids,
        ["probes", "mirrors"],
        "the registered captures, in order"
    );
    let mut problems = Vec::new();
    for (id, scene, data, without) in scenes_of("object capture", &ids, &mut problems) {
        let mut on = renderer.prepare(data).unwrap();
        renderer.render_image(&mut on, 0.0, 64, 48, false).unwrap();
        if !renderer.object_captures_used(&on).contains(&id) {
            problems.push(format!("{id}: {scene} does not make it"));
        }
        if renderer.capture_report(&on).is_empty() {
            problems.push(format!("{id}: {scene} reports no capture"));
        }
        let without = renderer.prepare(without).unwrap();
        if renderer.object_captures_used(&without).contains(&id) {
            problems.push(format!("{id}: {scene} makes it with its switch off"));
        }
    }
    gpu.check_validation().expect("no validation errors");
    assert!(problems.is_empty(), "{problems:#?}");
}

/// Every card technique (`techniques::registry::card_techniques`: the cards the render core
/// draws among the surfaces without naming them) is a registry line, makes its part for
/// that line's scenes and none with its switch off, and numbers its probe tags after the
/// techniques before it.
#[test]
fn every_card_technique_is_registered_and_made_only_for_the_scenes_that_use_it() {
    let gpu = common::gpu();
    let mut renderer = mappa::render::Renderer::new(&gpu).unwrap();
    let ids = renderer.card_technique_ids();
    assert_eq!(
        ids,
        ["billboards", "impostors"],
        "the registered card techniques, in order"
    );
    let mut problems = Vec::new();
    for (id, scene, data, without) in scenes_of("card technique", &ids, &mut problems) {
        let mut on = renderer.prepare(data).unwrap();
        renderer.render_image(&mut on, 0.0, 64, 48, false).unwrap();
        if !renderer.card_techniques_used(&on).contains(&id) {
            problems.push(format!("{id}: {scene} does not make it"));
        }
        let without = renderer.prepare(without).unwrap();
        if renderer.card_techniques_used(&without).contains(&id) {
            problems.push(format!("{id}: {scene} makes it with its switch off"));
        }
    }
    gpu.check_validation().expect("no validation errors");
    assert!(problems.is_empty(), "{problems:#?}");
    // The forest's two billboard groups take tags 0 and 1, its impostor group 2.
    let forest = renderer.prepare(load_builtin("forest").unwrap()).unwrap();
    let technique_of = |tag: usize| {
        forest.card_part_of_tag(tag).map(|(part, k)| {
            let name = if part.is::<mappa::techniques::billboard::cards::Billboards>() {
                "billboards"
            } else if part.is::<mappa::techniques::impostor::cards::Impostors>() {
                "impostors"
            } else {
                "another"
            };
            (name, k)
        })
    };
    assert_eq!(
        (0..4).map(technique_of).collect::<Vec<_>>(),
        [
            Some(("billboards", 0)),
            Some(("billboards", 1)),
            Some(("impostors", 0)),
            None
        ],
        "the forest's card tags"
    );
}

/// The frame output (`techniques::registry::frame_output`, through which the main view
/// reaches its target; the render core names no technique for it) is a registry line: the
/// frames of its scenes pass through it and it changes them, with its switch off or under a
/// debug view (raw values) none does.
#[test]
fn the_frame_output_is_registered_and_takes_only_the_frames_that_use_it() {
    let gpu = common::gpu();
    let mut renderer = mappa::render::Renderer::new(&gpu).unwrap();
    let id = renderer.frame_output_id();
    let t = REGISTRY
        .iter()
        .find(|t| t.switch.id == id)
        .unwrap_or_else(|| panic!("frame output {id}: no registry line has its switch"));
    assert!(!t.scenes.is_empty(), "{id} has a built-in scene");
    for scene in t.scenes {
        let data = load_builtin(scene).unwrap();
        let mut off = Controls::default();
        off.set(&t.switch, false);
        let mut on = renderer.prepare(data.clone()).unwrap();
        let mut without = renderer.prepare(apply(&data, &off)).unwrap();
        assert!(renderer.frame_output_takes(&on), "{id} takes {scene}");
        assert!(
            !renderer.frame_output_takes(&without),
            "{id} takes {scene} with its switch off"
        );
        let through = renderer.render_image(&mut on, 0.0, 64, 48, false).unwrap();
        let direct = renderer
            .render_image(&mut without, 0.0, 64, 48, false)
            .unwrap();
        // Where the direct frame did not clip, the frame through the output is the CPU's
        // curve of it (`ToneMapping::map`), within the 8-bit steps both were stored in.
        let (mut unclipped, mut agree, mut changed) = (0, 0, 0);
        for (a, b) in through.pixels().zip(direct.pixels()) {
            changed += usize::from(a != b);
            if b.0[..3].iter().any(|&c| c >= 250) {
                continue;
            }
            unclipped += 1;
            let linear =
                b.0.map(|c| mappa::assets::srgb_to_linear(f32::from(c) / 255.0));
            let mapped = data
                .tone_mapping
                .map(glam::Vec3::new(linear[0], linear[1], linear[2]));
            let close = (0..3).all(|k| {
                let expected = mappa::assets::linear_to_srgb(mapped[k]) * 255.0;
                (expected - f32::from(a.0[k])).abs() <= 3.0
            });
            agree += usize::from(close);
        }
        let pixels = through.pixels().len();
        assert!(
            changed * 4 > pixels,
            "{scene}: {changed} of {pixels} pixels changed by {id}"
        );
        assert!(
            unclipped * 2 > pixels && agree * 100 >= unclipped * 95,
            "{scene}: {agree} of {unclipped} unclipped pixels are {id}'s curve of the direct frame"
        );
        renderer.set_debug_view(mappa::frame::DebugView::WorldNormals);
        assert!(
            !renderer.frame_output_takes(&on),
            "{id} takes {scene}'s debug view"
        );
        renderer.set_debug_view(mappa::frame::DebugView::None);
    }
    gpu.check_validation().expect("no validation errors");
}

/// `(binding, the folder of the file declaring it)` of every `@group(group)` binding the
/// surface shader (`lit`, composed with its imports) declares.
fn surface_shader_bindings(group: u32) -> Vec<(u32, String)> {
    let lit = mappa::shaders::compose("lit").unwrap();
    let prefix = format!("@group({group}) @binding(");
    lit.files()
        .flat_map(|f| {
            let prefix = prefix.clone();
            f.text.lines().filter_map(move |l| {
                let rest = l.trim().strip_prefix(prefix.as_str())?;
                let binding = rest.split(')').next()?.parse().ok()?;
                let folder = Path::new(f.path).parent()?.file_name()?.to_str()?;
                Some((binding, folder.to_string()))
            })
        })
        .collect()
}

/// What is wrong with `inputs` (each one's id and the bindings of its layout entries) as
/// registered providers of `@group(group)` bindings: an id that is no registry switch, an
/// input whose bindings are not those its own folder's WGSL declares in the surface shader,
/// or `core` (the bindings the render core makes itself) and the inputs together not being
/// every binding the shader declares.
fn binding_problems(group: u32, inputs: &[(&str, Vec<u32>)], core: &[u32]) -> Vec<String> {
    let declared = surface_shader_bindings(group);
    let mut problems = Vec::new();
    let mut bound = core.to_vec();
    for (id, own) in inputs {
        let Some(t) = REGISTRY.iter().find(|t| t.switch.id == *id) else {
            problems.push(format!("input {id}: no registry line has its switch"));
            continue;
        };
        let folder = t.module.trim_start_matches("techniques::");
        let mut own = own.clone();
        own.sort_unstable();
        let mut in_shader: Vec<u32> = declared
            .iter()
            .filter(|(_, f)| f == folder)
            .map(|(b, _)| *b)
            .collect();
        in_shader.sort_unstable();
        if own != in_shader {
            problems.push(format!(
                "input {id} binds {own:?} of group {group}; its WGSL in the surface shader declares {in_shader:?}"
            ));
        }
        bound.extend(own);
    }
    bound.sort_unstable();
    let mut all: Vec<u32> = declared.iter().map(|(b, _)| *b).collect();
    all.sort_unstable();
    if bound != all {
        problems.push(format!(
            "the core and the inputs bind {bound:?} of group {group}; the surface shader declares {all:?}"
        ));
    }
    problems
}

/// Each input's id and the bindings of its layout entries.
fn bindings_of(
    inputs: impl Iterator<Item = (&'static str, Vec<wgpu::BindGroupLayoutEntry>)>,
) -> Vec<(&'static str, Vec<u32>)> {
    inputs
        .map(|(id, entries)| (id, entries.iter().map(|e| e.binding).collect()))
        .collect()
}

/// The lighting inputs (`techniques::registry::lighting_inputs`: what lit surfaces read
/// in group 3; the render core names none of them) are registry lines, and each one's
/// layout entries are the group-3 bindings its own folder's WGSL declares in the surface
/// shader: an input that is not registered, or that binds what its shader does not read,
/// fails here by name. Each input's scenes turn it on: the shadows' code the surface
/// pipelines are specialised by is non-zero in its scene and zero with its switch off.
#[test]
fn every_lighting_input_is_registered_and_binds_what_its_shader_declares() {
    let gpu = common::gpu();
    let inputs = mappa::techniques::registry::lighting_inputs(&gpu);
    let bindings = bindings_of(inputs.iter().map(|i| (i.id(), i.layout_entries())));
    let problems = binding_problems(3, &bindings, &[]);
    assert!(problems.is_empty(), "{problems:#?}");
    let ids: Vec<&str> = inputs.iter().map(|i| i.id()).collect();
    assert_eq!(ids, ["shadows", "pbr"], "the registered inputs");

    // The lighting code: the shadows scene's lights look their maps up; with shadows
    // switched off, no light does.
    let shadows = REGISTRY.iter().find(|t| t.switch.id == "shadows").unwrap();
    let renderer = mappa::render::Renderer::new(&gpu).unwrap();
    for scene in shadows.scenes {
        let data = load_builtin(scene).unwrap();
        let mut off = Controls::default();
        off.set(&shadows.switch, false);
        let code = |data| renderer.prepare(data).unwrap().lighting_code();
        assert_ne!(code(data.clone()), 0, "{scene}: its lights cast");
        assert_eq!(code(apply(&data, &off)), 0, "{scene}: shadows off");
    }
    gpu.check_validation().expect("no validation errors");
}

/// The material inputs (`techniques::registry::material_inputs`: what a technique derives
/// from the scene's textures into the material bind group, group 2) are registry lines, and
/// each one's layout entries are the group-2 bindings its folder's WGSL declares in the
/// surface shader; with the core's own bindings they are every binding of group 2 the
/// shader declares. (That what they derive reaches the surfaces is held by the techniques'
/// own tests against their CPU twins: `tests/render_properties.rs`, `tests/golden.rs`.)
#[test]
fn every_material_input_is_registered_and_binds_what_its_shader_declares() {
    let gpu = common::gpu();
    let inputs = mappa::techniques::registry::material_inputs(&gpu).unwrap();
    let bindings = bindings_of(inputs.iter().map(|i| (i.id(), i.layout_entries())));
    // The core's: the material uniform, base colour, environment cube and image, height,
    // normal and control maps, emissive, occlusion and metallic-roughness maps.
    let core: Vec<u32> = (0..=12).chain(17..=22).collect();
    let problems = binding_problems(2, &bindings, &core);
    assert!(problems.is_empty(), "{problems:#?}");
    let ids: Vec<&str> = bindings.iter().map(|(id, _)| *id).collect();
    assert_eq!(ids, ["splatting", "bump"], "the registered inputs");
    gpu.check_validation().expect("no validation errors");
}

/// What the render core (`src/render/`) still names of the techniques, besides the
/// registry: technique modules in its Rust (`techniques::<module>`) and technique shaders
/// its WGSL imports (the surface functions `lit.wgsl` calls). ARCHITECTURE.md ("The
/// technique interface") says why each is still named. The lists only shrink: a technique
/// newly named in the core fails here (make it a registered participant instead), and one
/// no longer named must come off its list.
#[test]
fn the_render_core_names_only_the_techniques_it_is_known_to_name() {
    const RUST_STILL_NAMED: &[&str] = &[];
    const WGSL_STILL_IMPORTED: &[&str] = &[
        "bump",
        "displacement",
        "environment",
        "normal_map",
        "parallax",
        "pbr_light",
        "shadows",
        "splatting",
    ];
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let technique_shaders: std::collections::BTreeSet<String> = walk(&root.join("src/techniques"))
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "wgsl"))
        .filter_map(|p| Some(p.file_stem()?.to_str()?.to_string()))
        .collect();
    let mut rust = std::collections::BTreeSet::new();
    let mut wgsl = std::collections::BTreeSet::new();
    for path in walk(&root.join("src/render")) {
        let text = std::fs::read_to_string(&path).unwrap();
        match path.extension().and_then(|e| e.to_str()) {
            Some("rs") => {
                for (at, _) in text.match_indices("techniques::") {
                    let module: String = text[at + "techniques::".len()..]
                        .chars()
                        .take_while(|c| c.is_ascii_lowercase() || *c == '_')
                        .collect();
                    if module != "registry" && !module.is_empty() {
                        rust.insert(module);
                    }
                }
            }
            Some("wgsl") => {
                for line in text.lines() {
                    if let Some(name) = line.trim().strip_prefix("// #import ")
                        && technique_shaders.contains(name.trim())
                    {
                        wgsl.insert(name.trim().to_string());
                    }
                }
            }
            _ => {}
        }
    }
    let rust: Vec<&str> = rust.iter().map(String::as_str).collect();
    let wgsl: Vec<&str> = wgsl.iter().map(String::as_str).collect();
    assert_eq!(
        rust, RUST_STILL_NAMED,
        "technique modules src/render names (the list only shrinks)"
    );
    assert_eq!(
        wgsl, WGSL_STILL_IMPORTED,
        "technique shaders src/render imports (the list only shrinks)"
    );
}

/// Every file under `dir`, recursively.
fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files.extend(walk(&path));
        } else {
            files.push(path);
        }
    }
    files.sort();
    files
}
