//! The accepted range of every number in a scene file, in one table.
//!
//! [`check_numbers`] walks the parsed TOML document before anything is built or loaded, so
//! a NaN, an infinity or a value out of range is refused with its line and column before
//! any expensive work (a sky bake, a mesh load) starts. Numbers inside arrays (`[r, g, b]`)
//! each obey their field's range. A field that has no row here still has to be a finite
//! number of magnitude at most [`DEFAULT_LIMIT`]. docs/scene-format.md states each range;
//! `tests/scene_ranges.rs` holds the document to this table.

use std::ops::Range as Span;

use toml::Spanned;

use super::{MAX_BILLBOARDS, MAX_LIGHTS, MAX_PROCEDURAL_SIDE, MAX_SUBDIVISIONS};
use crate::techniques::impostor::MAX_ATLAS_CELLS;
use crate::techniques::particles::MAX_CAPACITY;
use toml::de::{DeTable, DeValue};

/// Magnitude limit of numbers that have no row in [`FIELD_RANGES`] (positions, rotations,
/// directions, scales): finite and at most this far from zero.
pub const DEFAULT_LIMIT: f64 = 1.0e6;

/// An interval of accepted values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub min: f64,
    /// Whether `min` itself is accepted.
    pub min_inclusive: bool,
    /// Upper end.
    pub max: f64,
    /// Whether `max` itself is accepted.
    pub max_inclusive: bool,
    /// One value inside the interval that is nevertheless refused (`atlas = 1`).
    pub except: Option<f64>,
}

/// `min..=max`.
const fn closed(min: f64, max: f64) -> Interval {
    Interval {
        min,
        min_inclusive: true,
        max,
        max_inclusive: true,
        except: None,
    }
}

/// `(min, max]`: above `min`, at most `max`.
const fn above(min: f64, max: f64) -> Interval {
    Interval {
        min_inclusive: false,
        ..closed(min, max)
    }
}

/// `(min, max)`.
const fn open(min: f64, max: f64) -> Interval {
    Interval {
        min_inclusive: false,
        max_inclusive: false,
        ..closed(min, max)
    }
}

impl Interval {
    /// Whether `x` is accepted.
    pub fn contains(&self, x: f64) -> bool {
        let low = if self.min_inclusive {
            x >= self.min
        } else {
            x > self.min
        };
        let high = if self.max_inclusive {
            x <= self.max
        } else {
            x < self.max
        };
        low && high && self.except != Some(x)
    }
}

/// How an end is written: whole numbers without a fraction, others as Rust prints them.
fn number(x: f64) -> String {
    if x == u32::MAX as f64 {
        "4294967295".into()
    } else if x.abs() >= 1.0e5 && x.fract() == 0.0 {
        let exp = x.abs().log10().round();
        if 10f64.powf(exp) == x.abs() {
            format!("{}1e{exp}", if x < 0.0 { "-" } else { "" })
        } else {
            format!("{x}")
        }
    } else {
        format!("{x}")
    }
}

impl std::fmt::Display for Interval {
    /// `a..=b` when both ends are accepted, else interval notation (`(0, 180)`, `(0, 1e6]`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (lo, hi) = (number(self.min), number(self.max));
        if self.min_inclusive && self.max_inclusive {
            write!(f, "{lo}..={hi}")?;
        } else {
            let open_mark = if self.min_inclusive { '[' } else { '(' };
            let close_mark = if self.max_inclusive { ']' } else { ')' };
            write!(f, "{open_mark}{lo}, {hi}{close_mark}")?;
        }
        if let Some(x) = self.except {
            write!(f, ", not {}", number(x))?;
        }
        Ok(())
    }
}

/// One field's range. `field` is a dotted path; `*` stands for one name (a texture's or a
/// material's), `**.` at the start for any path ending in the rest. Array indices are left
/// out: `lights.color` is every light's colour, and each of its three numbers.
#[derive(Debug, Clone, Copy)]
pub struct FieldRange {
    /// The field's path.
    pub field: &'static str,
    /// What it accepts.
    pub range: Interval,
}

const fn field(field: &'static str, range: Interval) -> FieldRange {
    FieldRange { field, range }
}

const SIDE: f64 = MAX_PROCEDURAL_SIDE as f64;
const SUBDIVISIONS: f64 = MAX_SUBDIVISIONS as f64;
const INSTANCES: f64 = MAX_BILLBOARDS as f64;
const MIN_SHADOW_SIDE: f64 = crate::techniques::shadows::MIN_RESOLUTION as f64;
const MAX_SHADOW_SIDE: f64 = crate::techniques::shadows::MAX_RESOLUTION as f64;
const MAX_SHADOW_RADIUS: f64 = crate::techniques::shadows::MAX_RADIUS as f64;
const EXPOSURE: f64 = crate::techniques::tonemap::MAX_EXPOSURE as f64;
const MAX_CASCADES: f64 = crate::techniques::shadows::MAX_CASCADES as f64;

/// Linear colour channels (HDR values above 1 are fine; negative light is not).
const COLOUR: Interval = closed(0.0, 1000.0);
/// Angular rates, degrees per second.
const RATE: Interval = closed(-3600.0, 3600.0);
/// Lengths that must be positive.
const LENGTH: Interval = above(0.0, 1.0e6);
/// Lengths and distances that may be zero.
const DISTANCE: Interval = closed(0.0, 1.0e6);
/// Fractions and reflectivities.
const UNIT: Interval = closed(0.0, 1.0);

/// Every ranged number of the scene format. The order follows docs/scene-format.md.
pub const FIELD_RANGES: &[FieldRange] = &[
    field("**.seed", closed(0.0, u32::MAX as f64)),
    field("scene.background", COLOUR),
    field("scene.ambient", COLOUR),
    field("scene.preview_time", closed(0.0, 1.0e6)),
    field("scene.exposure", closed(-EXPOSURE, EXPOSURE)),
    field("camera.fov_y", open(0.0, 180.0)),
    field("camera.ortho_height", LENGTH),
    field("camera.near", closed(1.0e-4, 1.0e5)),
    field("camera.far", above(0.0, 1.0e7)),
    field("camera.orbit_speed", RATE),
    field("lights.color", COLOUR),
    field("lights.intensity", closed(0.0, 1.0e4)),
    field("lights.attenuation", DISTANCE),
    field("lights.range", LENGTH),
    field("lights.orbit", RATE),
    field("lights.inner_angle", closed(0.0, 89.0)),
    field("lights.outer_angle", above(0.0, 90.0)),
    field(
        "lights.shadows.resolution",
        closed(MIN_SHADOW_SIDE, MAX_SHADOW_SIDE),
    ),
    field("lights.shadows.bias", closed(0.0, 100.0)),
    field("lights.shadows.slope_bias", closed(0.0, 64.0)),
    field("lights.shadows.normal_bias", closed(0.0, 16.0)),
    field("lights.shadows.radius", closed(0.5, MAX_SHADOW_RADIUS)),
    field("lights.shadows.cascades", closed(1.0, MAX_CASCADES)),
    field("lights.shadows.light_size", closed(0.0, 100.0)),
    field("lights.shadows.distance", closed(0.0, 1.0e6)),
    field("lights.shadows.blend", closed(0.0, 0.5)),
    field("environment.intensity", closed(0.0, 1.0e4)),
    field("environment.rotation", closed(-3600.0, 3600.0)),
    field("environment.source.size", closed(1.0, SIDE)),
    field("environment.source.zenith", COLOUR),
    field("environment.source.horizon", COLOUR),
    field("environment.source.ground", COLOUR),
    field("environment.source.sun_color", COLOUR),
    field("environment.source.sun_size", closed(0.0, 90.0)),
    field("environment.source.clouds", UNIT),
    field("textures.*.anisotropy", closed(1.0, 16.0)),
    field("textures.*.procedural.size", closed(1.0, SIDE)),
    field("textures.*.procedural.cells", closed(1.0, SIDE)),
    field("textures.*.procedural.rows", closed(1.0, SIDE)),
    field("textures.*.procedural.octaves", closed(1.0, 12.0)),
    field("textures.*.procedural.blades", closed(1.0, 256.0)),
    field("textures.*.procedural.mortar_width", closed(0.0, 0.5)),
    field("textures.*.procedural.strength", closed(-1.0e4, 1.0e4)),
    field("textures.*.procedural.extent", LENGTH),
    field("textures.*.procedural.a", COLOUR),
    field("textures.*.procedural.b", COLOUR),
    field("textures.*.procedural.brick", COLOUR),
    field("textures.*.procedural.mortar", COLOUR),
    field("materials.*.base_color", COLOUR),
    field("materials.*.specular", COLOUR),
    field("materials.*.shininess", closed(1.0, 1.0e4)),
    field("materials.*.reflectivity", UNIT),
    field("materials.*.metallic", UNIT),
    field("materials.*.roughness", UNIT),
    field("materials.*.bump", closed(-1.0e4, 1.0e4)),
    field("materials.*.normal_channels", closed(2.0, 3.0)),
    field("materials.*.uv_scale", closed(-1.0e4, 1.0e4)),
    field("materials.*.normal_scale", closed(-1.0e3, 1.0e3)),
    field("materials.*.uv_offset", closed(-1.0e4, 1.0e4)),
    field("materials.*.uv_rotation", closed(-3600.0, 3600.0)),
    field("materials.*.emissive", COLOUR),
    field("materials.*.occlusion_strength", UNIT),
    field("materials.*.alpha_cutoff", UNIT),
    field("materials.*.splat.tiling", above(0.0, 1.0e4)),
    field("materials.*.parallax.depth", closed(0.0, 0.5)),
    field(
        "materials.*.parallax.steps",
        closed(1.0, crate::techniques::parallax::MAX_STEPS as f64),
    ),
    field(
        "materials.*.parallax.refine",
        closed(0.0, crate::techniques::parallax::MAX_REFINE as f64),
    ),
    field("objects.spin", RATE),
    field("objects.orbit", RATE),
    field("objects.mesh.size", LENGTH),
    field("objects.mesh.radius", LENGTH),
    field("objects.mesh.major", LENGTH),
    field("objects.mesh.minor", LENGTH),
    field("objects.mesh.height", LENGTH),
    field("objects.mesh.subdivisions", closed(1.0, SUBDIVISIONS)),
    field("objects.mesh.segments", closed(3.0, SUBDIVISIONS)),
    field("objects.mesh.rings", closed(2.0, SUBDIVISIONS)),
    field("objects.mesh.sides", closed(3.0, SUBDIVISIONS)),
    field("objects.probe.every", closed(1.0, 1.0e6)),
    field("objects.probe.size", closed(1.0, 2048.0)),
    field("objects.mirror.reflectivity", UNIT),
    field("objects.mirror.reuse_distance", DISTANCE),
    field("objects.mirror.reuse_angle", closed(0.0, 180.0)),
    field("billboards.size", LENGTH),
    field("billboards.anchor", closed(-1.0e3, 1.0e3)),
    field("billboards.cutoff", UNIT),
    field("billboards.quads", closed(2.0, 3.0)),
    field("billboards.tint", COLOUR),
    field("billboards.scatter.count", closed(1.0, INSTANCES)),
    field("billboards.grid.count", closed(1.0, INSTANCES)),
    field("sprites.scale", closed(1.0, 64.0)),
    field("lens_flare.light", closed(0.0, (MAX_LIGHTS - 1) as f64)),
    field("lens_flare.intensity", closed(0.0, 1.0e4)),
    field("lens_flare.elements.t", closed(-10.0, 10.0)),
    field("lens_flare.elements.size", above(0.0, 1.0e3)),
    field("lens_flare.elements.color", COLOUR),
    field("impostors.max_angle", above(0.0, 180.0)),
    field("impostors.max_distance_ratio", closed(1.0, 1.0e3)),
    field("impostors.resolution", closed(8.0, 2048.0)),
    field(
        "impostors.atlas",
        Interval {
            except: Some(1.0),
            ..closed(0.0, MAX_ATLAS_CELLS as f64)
        },
    ),
    field("impostors.near_distance", DISTANCE),
    field("impostors.scatter.count", closed(1.0, INSTANCES)),
    field("impostors.grid.count", closed(1.0, INSTANCES)),
    field("particles.scale", above(0.0, 1.0e3)),
    field("particles.amount", above(0.0, 1.0e3)),
    field("particles.capacity", closed(1.0, MAX_CAPACITY as f64)),
    field("particles.time_step", closed(1.0e-4, 1.0)),
    field("particles.color", COLOUR),
    field("particles.size", DISTANCE),
    field("particles.spin", closed(-1.0e4, 1.0e4)),
    field("particles.soft", DISTANCE),
    field("particles.drag", closed(0.0, 1.0e3)),
    field("particles.turbulence.frequency", closed(0.0, 1.0e3)),
    field("particles.neighbours.radius", above(0.0, 1.0e3)),
    field("particles.emitters.angle", closed(0.0, 180.0)),
    field("particles.emitters.radius", DISTANCE),
    field("particles.emitters.half_size", DISTANCE),
    field("particles.emitters.lifetime", above(0.0, 1.0e4)),
    field("particles.emitters.rate", closed(0.0, 1.0e7)),
    field("particles.emitters.bursts.time", closed(0.0, 1.0e6)),
    field("particles.emitters.bursts.count", closed(0.0, 4.0e6)),
];

/// The document's table of [`FIELD_RANGES`] (docs/scene-format.md, between its
/// `ranges:begin` and `ranges:end` marks), one row a field.
pub fn doc_table() -> String {
    let mut out = String::from("| field | accepted values |\n|---|---|\n");
    for r in FIELD_RANGES {
        out.push_str(&format!("| `{}` | {} |\n", r.field, r.range));
    }
    out
}

/// Whether the dotted `path` (names, no indices) matches `pattern` (without allocating:
/// it runs once per number of a scene file).
fn matches(pattern: &str, path: &[&str]) -> bool {
    match pattern.strip_prefix("**.") {
        Some(tail) => {
            let n = tail.split('.').count();
            n <= path.len() && tail.split('.').eq(path[path.len() - n..].iter().copied())
        }
        None => {
            let mut parts = pattern.split('.');
            let all = path
                .iter()
                .all(|s| parts.next().is_some_and(|p| p == "*" || p == *s));
            all && parts.next().is_none()
        }
    }
}

/// The range of the field at `path`, if the table has one.
pub fn range_of(path: &[&str]) -> Option<&'static FieldRange> {
    FIELD_RANGES.iter().find(|r| matches(r.field, path))
}

/// A number out of its range: where it is (byte span), the field and the message.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeError {
    /// Byte span of the value.
    pub span: Span<usize>,
    /// The message (field, what was expected, what was found).
    pub message: String,
}

/// Checks every number of a parsed scene document against [`FIELD_RANGES`] (and every
/// other number against finiteness and [`DEFAULT_LIMIT`]); the first offender is returned.
pub fn check_numbers(doc: &Spanned<DeTable>) -> Result<(), RangeError> {
    let mut shown = Vec::new();
    let mut names = Vec::new();
    walk_table(doc.get_ref(), &mut names, &mut shown)
}

fn walk_table<'a>(
    table: &'a DeTable,
    names: &mut Vec<&'a str>,
    shown: &mut Vec<String>,
) -> Result<(), RangeError> {
    for (key, value) in table {
        let key: &str = key.get_ref();
        // Texture and material tables are keyed by the user's names: they match `*`.
        names.push(key);
        shown.push(key.to_string());
        walk_value(value, names, shown)?;
        shown.pop();
        names.pop();
    }
    Ok(())
}

fn walk_value<'a>(
    value: &'a Spanned<DeValue>,
    names: &mut Vec<&'a str>,
    shown: &mut Vec<String>,
) -> Result<(), RangeError> {
    let number = match value.get_ref() {
        DeValue::Table(t) => return walk_table(t, names, shown),
        DeValue::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                let last = shown.pop().unwrap_or_default();
                shown.push(format!("{last}[{i}]"));
                let result = walk_value(item, names, shown);
                shown.pop();
                shown.push(last);
                result?;
            }
            return Ok(());
        }
        DeValue::Integer(i) => {
            let digits = i.as_str().replace('_', "");
            i128::from_str_radix(&digits, i.radix()).map_or(f64::INFINITY, |v| v as f64)
        }
        DeValue::Float(f) => f
            .as_str()
            .replace('_', "")
            .parse::<f64>()
            .unwrap_or(f64::NAN),
        _ => return Ok(()),
    };
    let field = shown.join(".");
    let fail = |expected: String| RangeError {
        span: value.span(),
        message: format!(
            "{field}: expected {expected}, got {}",
            number_text(value.get_ref())
        ),
    };
    // The GPU (and every later computation) holds the number as an f32: its range is
    // checked on that value, and a non-zero request that rounds to zero or to a subnormal
    // (flushed to zero on GPUs) is refused rather than silently made 0.
    let gpu = number as f32;
    let is_float = matches!(value.get_ref(), DeValue::Float(_));
    if is_float && number != 0.0 && number.is_finite() && !gpu.is_normal() && gpu.is_finite() {
        return Err(fail(format!(
            "0 or a magnitude of at least {:e} (a 32-bit float, as the GPU holds it, \
             rounds this to {gpu:e})",
            f32::MIN_POSITIVE
        )));
    }
    let number = if is_float { f64::from(gpu) } else { number };
    match range_of(names) {
        Some(rule) if !rule.range.contains(number) => Err(fail(rule.range.to_string())),
        None if !(number.is_finite() && number.abs() <= DEFAULT_LIMIT) => Err(fail(format!(
            "a finite number in {}",
            closed(-DEFAULT_LIMIT, DEFAULT_LIMIT)
        ))),
        _ => Ok(()),
    }
}

/// The text of a number as written (for messages).
fn number_text(value: &DeValue) -> String {
    match value {
        DeValue::Integer(i) => i.to_string(),
        DeValue::Float(f) => f.as_str().to_string(),
        _ => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(text: &str) -> Result<(), RangeError> {
        check_numbers(&DeTable::parse(text).unwrap())
    }

    #[test]
    fn intervals_print_as_the_document_writes_them() {
        assert_eq!(open(0.0, 180.0).to_string(), "(0, 180)");
        assert_eq!(closed(1.0, 16.0).to_string(), "1..=16");
        assert_eq!(above(0.0, 1.0e6).to_string(), "(0, 1e6]");
        assert_eq!(closed(0.0, u32::MAX as f64).to_string(), "0..=4294967295");
        let atlas = range_of(&["impostors", "atlas"]).unwrap().range;
        assert_eq!(atlas.to_string(), "0..=16, not 1");
        assert!(atlas.contains(0.0) && atlas.contains(2.0) && !atlas.contains(1.0));
    }

    #[test]
    fn names_match_stars_and_suffixes() {
        assert!(range_of(&["textures", "rock", "procedural", "cells"]).is_some());
        assert!(range_of(&["environment", "source", "seed"]).is_some());
        assert!(range_of(&["objects", "position"]).is_none());
    }

    #[test]
    fn non_finite_and_out_of_range_numbers_are_located() {
        let e = check("[camera]\nfov_y = 200\n").unwrap_err();
        assert_eq!(e.message, "camera.fov_y: expected (0, 180), got 200");
        assert_eq!(e.span.start, 17);
        let e = check("[[lights]]\nkind = \"point\"\nposition = [0, nan, 0]\n").unwrap_err();
        assert!(
            e.message
                .starts_with("lights[0].position[1]: expected a finite number"),
            "{}",
            e.message
        );
        let e = check("[materials.m]\nbase_color = [1, -1, 0, 1]\n").unwrap_err();
        assert_eq!(
            e.message,
            "materials.m.base_color[1]: expected 0..=1000, got -1"
        );
        let e = check("[[objects]]\norbit = inf\n").unwrap_err();
        assert!(e.message.contains("objects[0].orbit"), "{}", e.message);
        assert!(check("[camera]\nfov_y = 60\nnear = 0.1\n").is_ok());
    }

    #[test]
    fn ranges_hold_for_the_f32_the_gpu_sees() {
        // In range as f64, zero or subnormal as f32: refused, not rendered flat.
        for text in [
            "[camera]\nfov_y = 1e-320\n",
            "[camera]\northo_height = 1e-300\n",
            "[[billboards]]\nsize = [1e-300, 1]\n",
            "[[objects]]\nposition = [1e-40, 0, 0]\n",
        ] {
            let e = check(text).unwrap_err();
            assert!(e.message.contains("32-bit float"), "{text}: {}", e.message);
        }
        // Just under 180 as f64 is 180 as f32, which the open interval refuses.
        let e = check("[camera]\nfov_y = 179.999999999\n").unwrap_err();
        assert!(e.message.contains("expected (0, 180)"), "{}", e.message);
        assert!(check("[[objects]]\nposition = [0.0, -0.0, 1e-30]\n").is_ok());
    }
}
