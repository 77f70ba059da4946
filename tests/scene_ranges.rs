//! The scene format's document states the range of every number exactly as the validator
//! enforces it: docs/scene-format.md's range table is `mappa::scene::ranges::FIELD_RANGES`.
//! `BLESS=1` rewrites the table from the code.

use mappa::scene::ranges::{DEFAULT_LIMIT, doc_table};

const BEGIN: &str = "<!-- ranges:begin -->\n";
const END: &str = "<!-- ranges:end -->";

#[test]
fn the_documented_ranges_are_the_enforced_ranges() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/scene-format.md");
    let doc = std::fs::read_to_string(path).unwrap();
    let start = doc.find(BEGIN).expect("the range table's begin mark") + BEGIN.len();
    let end = doc[start..].find(END).expect("the range table's end mark") + start;
    let expected = doc_table();
    if std::env::var_os("BLESS").is_some() {
        let blessed = format!("{}{expected}{}", &doc[..start], &doc[end..]);
        std::fs::write(path, blessed).unwrap();
        return;
    }
    assert_eq!(
        doc[start..end],
        expected,
        "docs/scene-format.md's range table differs from FIELD_RANGES (BLESS=1 rewrites it)"
    );
    assert!(
        doc.contains(&format!("magnitude at most {DEFAULT_LIMIT:e}")),
        "the document states the limit of unlisted numbers"
    );
}

/// The fields a table accepts, as serde lists them when it refuses an unknown one.
fn accepted_fields(probe: &str) -> Vec<String> {
    let e = mappa::scene::load_scene_str(
        probe,
        std::path::Path::new("probe.toml"),
        &mappa::assets::AssetRoot::Embedded(&[]),
    )
    .map(|_| ())
    .expect_err(probe)
    .to_string();
    let (_, expected) = e
        .split_once("expected")
        .unwrap_or_else(|| panic!("{probe}: {e}"));
    expected
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

/// Every field every table accepts is named in the document's section for that table (the
/// serde types and the document cannot drift apart).
#[test]
fn every_accepted_field_is_documented() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/scene-format.md");
    let doc = std::fs::read_to_string(path).unwrap();
    let section = |header: &str| -> &str {
        let start = doc
            .find(&format!("## `{header}"))
            .unwrap_or_else(|| panic!("no section {header}"));
        let end = doc[start + 3..]
            .find("\n## ")
            .map_or(doc.len(), |e| e + start + 3);
        &doc[start..end]
    };
    let procedural = [
        "checker",
        "bricks",
        "noise",
        "bricks_height",
        "fbm_height",
        "normal_from_height",
        "sphere_object_normals",
        "splat_control",
        "environment",
        "tree",
        "grass",
        "soft_disc",
    ];
    let meshes = [
        "plane", "cube", "sphere", "torus", "cylinder", "tree", "obj", "gltf",
    ];
    let mut probes: Vec<(String, &str)> = vec![
        ("[scene]\nzz = 1\n".into(), "[scene]"),
        ("[camera]\nzz = 1\n".into(), "[camera]"),
        (
            "[[lights]]\nkind = \"directional\"\nzz = 1\n".into(),
            "[[lights]]",
        ),
        (
            "[[lights]]\nkind = \"point\"\nzz = 1\n".into(),
            "[[lights]]",
        ),
        ("[[lights]]\nkind = \"spot\"\nzz = 1\n".into(), "[[lights]]"),
        (
            "[[lights]]\nkind = \"point\"\nposition = [0, 1, 0]\nshadows = { zz = 1 }\n".into(),
            "[[lights]]",
        ),
        ("[environment]\nzz = 1\n".into(), "[environment]"),
        ("[textures.t]\nzz = 1\n".into(), "[textures.NAME]"),
        ("[materials.m]\nzz = 1\n".into(), "[materials.NAME]"),
        (
            "[materials.m]\ndisplacement = { zz = 1 }\n".into(),
            "[materials.NAME]",
        ),
        (
            "[materials.m]\nsplat = { zz = 1 }\n".into(),
            "[materials.NAME]",
        ),
        ("[[objects]]\nzz = 1\n".into(), "[[objects]]"),
        (
            "[[objects]]\nmesh = { kind = \"cube\" }\nprobe = { zz = 1 }\n".into(),
            "[[objects]]",
        ),
        (
            "[[objects]]\nmesh = { kind = \"cube\" }\nmirror = { zz = 1 }\n".into(),
            "[[objects]]",
        ),
        ("[[billboards]]\nzz = 1\n".into(), "[[billboards]]"),
        (
            "[[billboards]]\ntexture = \"t\"\nscatter = { zz = 1 }\n".into(),
            "[[billboards]]",
        ),
        (
            "[[billboards]]\ntexture = \"t\"\ngrid = { zz = 1 }\n".into(),
            "[[billboards]]",
        ),
        ("[[sprites]]\nzz = 1\n".into(), "[[sprites]]"),
        ("[lens_flare]\nzz = 1\n".into(), "[lens_flare]"),
        (
            "[lens_flare]\nlight = 0\nelements = [{ zz = 1 }]\n".into(),
            "[lens_flare]",
        ),
        ("[[impostors]]\nzz = 1\n".into(), "[[impostors]]"),
        ("[[particles]]\nzz = 1\n".into(), "[[particles]]"),
        (
            "[[particles]]\nattractor = { zz = 1 }\n".into(),
            "[[particles]]",
        ),
        (
            "[[particles]]\nturbulence = { zz = 1 }\n".into(),
            "[[particles]]",
        ),
        (
            "[[particles]]\nneighbours = { zz = 1 }\n".into(),
            "[[particles]]",
        ),
        (
            "[[particles]]\n[[particles.emitters]]\nzz = 1\n".into(),
            "[[particles]]",
        ),
        (
            "[[particles]]\n[[particles.emitters]]\nbursts = [{ zz = 1 }]\n".into(),
            "[[particles]]",
        ),
    ];
    for kind in ["sky", "faces", "cross", "equirect"] {
        probes.push((
            format!("[environment]\nsource = {{ kind = \"{kind}\", zz = 1 }}\n"),
            "[environment]",
        ));
    }
    for kind in procedural {
        probes.push((
            format!("[textures.t]\nprocedural = {{ kind = \"{kind}\", zz = 1 }}\n"),
            "[textures.NAME]",
        ));
    }
    for kind in meshes {
        probes.push((
            format!("[[objects]]\nmesh = {{ kind = \"{kind}\", zz = 1 }}\n"),
            "[[objects]]",
        ));
    }
    let mut missing = Vec::new();
    for (probe, header) in &probes {
        let text = section(header);
        for field in accepted_fields(probe) {
            let named = [
                format!("`{field}`"),
                format!("{field} ="),
                format!(" {field},"),
                format!(" {field} }}"),
            ];
            if !named.iter().any(|n| text.contains(n.as_str())) {
                missing.push(format!("{header}: {field}"));
            }
        }
    }
    assert!(missing.is_empty(), "undocumented fields: {missing:?}");
}
