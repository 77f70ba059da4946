//! Every shader program the crate builds parses and validates with naga (no GPU needed),
//! its errors name the file and line they come from, every `.wgsl` file under `src/` is
//! part of at least one program, and the constants WGSL shares with Rust have the Rust
//! values (read from the parsed programs, not from hand-typed numbers).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mappa::render::features;
use mappa::shaders::{Program, programs};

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

/// Where in the source files a span of a composed program lies.
fn origin(program: &Program, location: Option<naga::SourceLocation>) -> String {
    location
        .and_then(|l| program.locate(l.line_number as usize))
        .map_or_else(|| "(no location)".into(), |(f, l)| format!("{f}:{l}"))
}

fn validate(program: &Program) -> Result<naga::Module, String> {
    let source = &program.source;
    let module = naga::front::wgsl::parse_str(source).map_err(|e| {
        format!(
            "{}: {}",
            origin(program, e.location(source)),
            e.emit_to_string_with_path(source, program.name)
        )
    })?;
    let mut validator = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    );
    validator.validate(&module).map_err(|e| {
        format!(
            "{}: {}",
            origin(program, e.location(source)),
            e.emit_to_string_with_path(source, program.name)
        )
    })?;
    Ok(module)
}

#[test]
fn every_shader_program_validates() {
    let programs = programs();
    assert!(programs.len() >= 10, "found {} programs", programs.len());
    let failures: Vec<String> = programs.iter().filter_map(|p| validate(p).err()).collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_naga_error_names_the_file_and_line_it_came_from() {
    // Break one line of an imported file: the error must point into that file, not at the
    // composed program's line.
    let mut program = mappa::shaders::compose("lit").expect("lit composes");
    let bump = mappa::shaders::file("bump").expect("bump.wgsl");
    let target = "return m * inverseSqrt(len2);";
    let line_in_file = bump
        .text
        .lines()
        .position(|l| l.contains(target))
        .expect("the line")
        + 1;
    program.source = program
        .source
        .replacen(target, "return m * undefined_name;", 1);
    let e = validate(&program).expect_err("broken");
    let expected = format!("src/techniques/bump/bump.wgsl:{line_in_file}");
    assert!(e.starts_with(&expected), "{expected} expected in: {e}");
}

#[test]
fn every_wgsl_file_is_compiled_by_some_program() {
    let mut files = Vec::new();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    wgsl_files(&root.join("src"), &mut files);
    assert!(files.len() >= 4, "found only {files:?}");
    let programs = programs();
    for file in &files {
        let relative = file.strip_prefix(root).expect("under the root");
        let relative = relative.to_string_lossy().replace('\\', "/");
        assert!(
            programs
                .iter()
                .any(|p| p.files().any(|f| f.path == relative)),
            "{relative} is not part of any shader program, so nothing validates it"
        );
    }
}

/// Every module-scope `const` of every program with a literal value, by name.
fn wgsl_constants() -> BTreeMap<String, (f64, String)> {
    let mut out = BTreeMap::new();
    for program in programs() {
        let module = validate(&program).expect("valid");
        for (_, c) in module.constants.iter() {
            let value = match module.global_expressions[c.init] {
                naga::Expression::Literal(naga::Literal::U32(v)) => f64::from(v),
                naga::Expression::Literal(naga::Literal::I32(v)) => f64::from(v),
                naga::Expression::Literal(naga::Literal::F32(v)) => f64::from(v),
                _ => continue,
            };
            if let Some(name) = &c.name {
                out.insert(name.clone(), (value, program.name.to_string()));
            }
        }
    }
    out
}

#[test]
fn constants_shared_with_rust_have_the_rust_values() {
    use features::*;
    use mappa::techniques::tonemap::{self, ToneMapper};
    let high = |bit: u64| {
        assert!(
            bit >> HIGH_SHIFT << HIGH_SHIFT == bit,
            "{bit:#x} is not a high bit"
        );
        (bit >> HIGH_SHIFT) as f64
    };
    let rust: &[(&str, f64)] = &[
        ("FLAG_BUMP", f64::from(BUMP)),
        ("FLAG_NORMAL_TANGENT", f64::from(NORMAL_TANGENT)),
        ("FLAG_NORMAL_OBJECT", f64::from(NORMAL_OBJECT)),
        ("FLAG_TWO_CHANNEL", f64::from(TWO_CHANNEL)),
        ("FLAG_DISPLACE", f64::from(DISPLACE)),
        ("FLAG_SPLAT", f64::from(SPLAT)),
        ("FLAG_HEIGHT_BLEND", f64::from(HEIGHT_BLEND)),
        ("FLAG_BASE_TEXTURE", f64::from(BASE_TEXTURE)),
        ("FLAG_PARALLAX", f64::from(PARALLAX)),
        ("FLAG_UNLIT", f64::from(UNLIT)),
        ("FLAG_CLIP", f64::from(CLIP)),
        ("FLAG_OPAQUE", f64::from(OPAQUE)),
        // Bits 32 and up reach the shader in FEATURES_HIGH.
        ("FLAG_HI_EMISSIVE_MAP", high(EMISSIVE_MAP)),
        ("FLAG_HI_OCCLUSION_MAP", high(OCCLUSION_MAP)),
        ("FLAG_HI_ALPHA_MASK", high(ALPHA_MASK)),
        ("FLAG_HI_DOUBLE_SIDED", high(DOUBLE_SIDED)),
        ("FLAG_HI_METALLIC_ROUGHNESS", high(METALLIC_ROUGHNESS)),
        (
            "FLAG_HI_METALLIC_ROUGHNESS_MAP",
            high(METALLIC_ROUGHNESS_MAP),
        ),
        ("FLAG_HI_VERTEX_EXTRA", high(VERTEX_EXTRA)),
        ("FLAG_HI_ALPHA_TO_COVERAGE", high(ALPHA_TO_COVERAGE)),
        ("FLAG_HI_SHADOWS", high(SHADOWS)),
        ("FLAG_HI_PBR", high(PBR)),
        ("FLAG_HI_PROBE_LIGHT", high(PROBE_LIGHT)),
        ("FLAG_HI_PIXEL_PROBE", high(PIXEL_PROBE)),
        ("ENV_SHIFT", f64::from(ENV_SHIFT)),
        ("LIGHT_SHIFT", f64::from(LIGHT_SHIFT)),
        ("DEBUG_SHIFT", f64::from(DEBUG_SHIFT)),
        (
            "PBR_DEBUG_SHIFT_HIGH",
            f64::from(PBR_DEBUG_SHIFT - HIGH_SHIFT),
        ),
        ("POINT_LIGHT_SHIFT", f64::from(POINT_LIGHT_SHIFT)),
        ("MAX_LIGHTS", mappa::scene::MAX_LIGHTS as f64),
        ("PROBE_RECORDS", mappa::render::probe::RECORDS as f64),
        (
            "PROBE_SHADOW_0",
            mappa::render::probe::record::SHADOW_0 as f64,
        ),
        (
            "PROBE_FILTER_0",
            mappa::render::probe::record::FILTER_0 as f64,
        ),
        (
            "BLOCKER_STEPS",
            f64::from(mappa::techniques::shadows::BLOCKER_STEPS),
        ),
        (
            "DIELECTRIC_F0",
            f64::from(mappa::techniques::pbr::DIELECTRIC_F0),
        ),
        ("MIN_ALPHA", f64::from(mappa::techniques::pbr::MIN_ALPHA)),
        (
            "TABLE_SIDE",
            f64::from(mappa::techniques::pbr::split_sum::TABLE_SIDE),
        ),
        (
            "TABLE_SAMPLES",
            f64::from(mappa::techniques::pbr::split_sum::TABLE_SAMPLES),
        ),
        (
            "PREFILTER_SAMPLES",
            f64::from(mappa::techniques::pbr::prefilter::SAMPLES),
        ),
        (
            "PREFILTER_LEVELS",
            f64::from(mappa::techniques::pbr::prefilter::LEVELS),
        ),
        ("TONE_NONE", f64::from(ToneMapper::None.code())),
        ("TONE_ACES", f64::from(ToneMapper::Aces.code())),
        (
            "TONE_KHRONOS_NEUTRAL",
            f64::from(ToneMapper::KhronosNeutral.code()),
        ),
        ("TONE_AGX", f64::from(ToneMapper::Agx.code())),
        ("NEUTRAL_START", f64::from(tonemap::NEUTRAL_START)),
        (
            "NEUTRAL_DESATURATION",
            f64::from(tonemap::NEUTRAL_DESATURATION),
        ),
        ("AGX_MIN_EV", f64::from(tonemap::AGX_MIN_EV)),
        ("AGX_MAX_EV", f64::from(tonemap::AGX_MAX_EV)),
        (
            "MAP_VIEW_STEPS",
            f64::from(mappa::techniques::shadows::map_view::MAP_VIEW_STEPS),
        ),
        (
            "STORED_DEPTH_STEPS",
            f64::from(mappa::techniques::shadows::map_view::STORED_DEPTH_STEPS),
        ),
        (
            "EDGE_MARGIN",
            f64::from(mappa::techniques::lens_flare::EDGE_MARGIN),
        ),
        (
            "HEIGHT_BLEND_DEPTH",
            f64::from(mappa::techniques::splatting::HEIGHT_BLEND_DEPTH),
        ),
    ];
    let wgsl = wgsl_constants();
    for (name, value) in rust {
        let Some((w, program)) = wgsl.get(*name) else {
            panic!("no program declares `const {name}`");
        };
        assert_eq!(*w, *value, "{name} in {program}: WGSL {w} vs Rust {value}");
    }
    // A FLAG_ constant nobody checks would be a feature bit kept by hand.
    for name in wgsl.keys().filter(|n| n.starts_with("FLAG_")) {
        assert!(
            rust.iter().any(|(r, _)| r == name),
            "{name} has no Rust twin in this test"
        );
    }
}
