//! `mappa explain`: why a pixel is the colour it is, in the lecture's terms.
//!
//! The frame is rendered, then the surface shader is run again at one pixel with
//! [`crate::render::probe`], which reads back the fragment's inputs (world position,
//! interpolated normal and tangent frame, UV, object-buffer entry) and the filtered texture
//! samples it took. [`chain::predict`] evaluates the CPU reference of each stage from those
//! inputs, formula by formula, and the colour it predicts (tone mapped and encoded as the
//! frame is) is set beside the colour the GPU wrote. A pixel no surface covers is the
//! skybox's (§3: the cube sampled along the view ray) or the background colour.
//!
//! A billboard or impostor card in front of the surface is probed too (the nearest card
//! fragment the frame keeps, and how many cover the pixel), and [`cards::predict`]
//! explains it: its basis, where the pixel ray meets it, its texel × tint, the alpha test
//! or the blend over what lies behind it, and which capture an impostor shows.
//!
//! Over them the lens flare ([`flare::predict`]: each element's centre and shape at the
//! pixel, weighted by the visibility the GPU counted) and the sprites
//! ([`sprites::predict`]: the texel at the pixel, blended over the frame) are added in the
//! order the frame draws them.
//!
//! The particles under them ([`particles::predict`]) are walked fragment by fragment from
//! the slots the frame drew, where the caller read them back.
//!
//! The nearest blended surface in front of the opaque ones is probed too and its own
//! chain blended over what lies behind it (`blend_surface`).
//!
//! Limits: the blended surfaces and cards behind the nearest blended one, and particles
//! not read back, are named where the pixel has them (the prediction is then what lies
//! under them), not explained term by term.

pub mod cards;
pub mod chain;
pub mod flare;
mod layers;
pub mod particles;
pub mod sprites;

use glam::{Vec3, Vec4, Vec4Swizzles};

use crate::error::Result;
use crate::render::probe::{PixelProbe, record};
use crate::render::{GpuScene, Renderer};
use crate::techniques::environment::cube_face_uv;
use crate::techniques::particles::gpu::ParticleRenderer;
use crate::techniques::particles::readback::ParticleState;

/// One stage of the pixel's colour: its docs/techniques.md section, the formula, and the
/// values it took here.
#[derive(Debug, Clone)]
pub struct Step {
    /// The section number in docs/techniques.md ("" for the renderer's own glue).
    pub section: &'static str,
    /// What the stage is.
    pub title: &'static str,
    /// Its formula, as the docs write it.
    pub formula: &'static str,
    /// Its inputs and results at this pixel, by name.
    pub values: Vec<(String, String)>,
}

impl Step {
    fn new(
        section: &'static str,
        title: &'static str,
        formula: &'static str,
        values: Vec<(String, String)>,
    ) -> Self {
        Step {
            section,
            title,
            formula,
            values,
        }
    }

    /// The link to its section of docs/techniques.md (the heading's anchor), if it has one.
    pub fn link(&self) -> Option<String> {
        let heading = docs_heading(self.section)?;
        Some(format!("docs/techniques.md#{}", anchor(heading)))
    }
}

/// The headings of docs/techniques.md's sections, by number (the explain test holds them
/// to the file).
pub const DOCS_HEADINGS: [(&str, &str); 18] = [
    ("1", "1. Texture splatting (multitexturing)"),
    ("2", "2. Environment mapping"),
    ("2a", "2a. Sphere mapping"),
    ("2b", "2b. Cube mapping"),
    ("2c", "2c. Dynamic cube maps (probes)"),
    ("2d", "2d. Planar mirrors"),
    ("3", "3. Skybox"),
    ("4", "4. Bump mapping"),
    ("5", "5. Normal mapping"),
    ("6", "6. Displacement mapping"),
    ("7", "7. Billboards and sprites"),
    ("8", "8. Impostors"),
    ("9", "9. Lens flares"),
    ("10", "10. Particle systems"),
    ("11", "11. Parallax occlusion mapping"),
    ("12", "12. Shadow maps"),
    ("13", "13. Physically based shading"),
    ("14", "14. HDR frame and tone mapping"),
];

fn docs_heading(number: &str) -> Option<&'static str> {
    DOCS_HEADINGS
        .iter()
        .find(|(n, _)| *n == number)
        .map(|(_, h)| *h)
}

/// GitHub's anchor of a heading: lower case, spaces to '-', other punctuation dropped.
pub fn anchor(heading: &str) -> String {
    heading
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

/// A cube map read along a direction: by the CPU's table and bilinear filter at level 0
/// (where the CPU has the cube: the scene's, not a probe's capture) and by the GPU's
/// sampler (the hardware's own face selection, filtered and mipmapped).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubeLookup {
    /// The direction read (the reflected view ray, or the view ray for the skybox).
    pub r: Vec3,
    /// The face the Vulkan table gives.
    pub face: &'static str,
    /// The CPU's texel.
    pub cpu: Option<Vec3>,
    /// The GPU's sample (for the skybox: the colour the frame holds, decoded).
    pub gpu: Vec3,
}

/// One light's shadow-map comparison at the pixel (§12).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadowTest {
    pub light: usize,
    /// `hard`, `pcf` or `pcss`.
    pub filter: &'static str,
    /// The point's light depth less the bias.
    pub depth: f32,
    /// The depth the map stores at the point's texel (found by bisection of comparisons:
    /// within 2⁻¹³).
    pub stored: f32,
    /// `depth ≤ stored`.
    pub lit_at_centre: bool,
    /// What the GPU's filter let through (1 where it was not looked up).
    pub visibility: f32,
    /// Whether the shading looked the map up: the shading normal faces the light
    /// (`light_visibility`; a surface facing away is dark without it).
    pub looked_up: bool,
    /// PCF and PCSS: the filter's disc and taps.
    pub taps: Option<FilterTaps>,
}

/// What a PCF or PCSS filter took at the pixel (§12), the GPU's beside the CPU's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterTaps {
    /// The disc's turn, radians: the GPU's, and `2π·gradient_noise` of the pixel's centre.
    pub angle: (f32, f32),
    /// The disc's radius, texels: the GPU's, and the CPU's (the light's `radius`; for
    /// PCSS, `pcss_radius` of the blockers' distance); −1 where PCSS found no blocker.
    pub radius: (f32, f32),
    /// PCSS: the blockers' mean distance from the light and the receiver's.
    pub blocker: Option<(f32, f32)>,
    /// The 16 comparisons at the disc's taps (`shadows::POISSON_DISC`, turned and scaled).
    pub taps: [f32; 16],
    /// `shadows::pcf_visibility` of the taps: what the filter makes of them (1 without a
    /// blocker).
    pub visibility: f32,
}

/// What covers the pixel.
#[derive(Debug, Clone, PartialEq)]
pub enum Covered {
    /// An opaque surface of object `object` (`SceneData::objects`); blended surfaces are
    /// drawn over it (`Explanation::drawn_after`).
    Surface {
        object: usize,
        name: String,
        material: String,
    },
    /// A card of billboard group `group` (`SceneData::billboards`), instance `instance`
    /// of its centres.
    Billboard { group: usize, instance: usize },
    /// A card of impostor group `group` (`SceneData::impostors`), standing for instance
    /// `instance` of object `object`.
    Impostor {
        group: usize,
        object: usize,
        name: String,
        instance: usize,
    },
    /// No surface: the skybox's cube along the view ray.
    Skybox,
    /// No surface and no skybox: the background colour.
    Background,
}

/// Why one pixel is its colour.
#[derive(Debug, Clone)]
pub struct Explanation {
    pub pixel: (u32, u32),
    pub size: (u32, u32),
    pub time: f32,
    pub covered: Covered,
    /// The fragment's world position and window depth (surfaces).
    pub position: Option<(Vec3, f32)>,
    /// The cube face the view ray or the reflection reads, where one is read.
    pub face: Option<&'static str>,
    /// That cube's lookup, read twice.
    pub cube_lookup: Option<CubeLookup>,
    pub steps: Vec<Step>,
    /// The colour the CPU chain predicts before tone mapping (linear RGB, alpha).
    pub predicted_linear: Vec4,
    /// The surface's colour as the CPU chain predicts it (linear; under a card, the
    /// surface behind it).
    pub surface_linear: Option<Vec4>,
    /// That colour tone mapped and encoded as the frame stores it.
    pub surface_encoded: Option<[u8; 4]>,
    /// The colour the GPU's surface fragment wrote before tone mapping.
    pub gpu_linear: Option<Vec4>,
    /// That colour tone mapped and encoded as the frame stores it.
    pub gpu_encoded: Option<[u8; 4]>,
    /// A card's uv where the pixel ray meets it by the CPU's basis, beside the GPU's.
    pub card_uv: Option<(Option<glam::Vec2>, glam::Vec2)>,
    /// An impostor card's atlas cell: the CPU's and the GPU's.
    pub atlas_cell: Option<(glam::UVec2, glam::UVec2)>,
    /// The tone mapping between them and the frame (`none` at 0 EV: none).
    pub tone_mapping: String,
    /// How the frame's target stores sRGB bytes (the adapter's conversions).
    pub srgb: crate::gpu::SrgbStore,
    /// The predicted colour as the frame stores it (sRGB, 8 bits).
    pub predicted: [u8; 4],
    /// What the frame holds there.
    pub written: [u8; 4],
    /// The last sprite drawn over the pixel (its index in `SceneData::sprites`), over what
    /// `covered` says.
    pub sprite: Option<usize>,
    /// Particle fragments blended at the pixel (techniques.md §10).
    pub particle_fragments: usize,
    /// Whether `covered` is a blended surface, drawn over what lies behind it.
    pub blended_surface: bool,
    /// What the scene draws after what is explained, which may cover this pixel (or, for
    /// a blended card, lies behind it) and is not in the prediction.
    pub drawn_after: Vec<String>,
    /// The unit vectors at the surface point (`n`, `v`, `r`, `l` and `h` per light).
    pub vectors: Vec<(String, Vec3)>,
    /// Each casting light's shadow-map comparison, where the point is in its maps.
    pub shadows: Vec<ShadowTest>,
    /// What the same frame rendered with 4x MSAA holds at the pixel, where it was asked for
    /// ([`add_msaa_frame`]): the explanation is of the single-sampled frame, whose one
    /// sample sits at the pixel's centre.
    pub msaa_frame: Option<[u8; 4]>,
}

impl Explanation {
    /// One line: the pixel, what covers it, the predicted and the written colour.
    pub fn summary(&self) -> String {
        let (x, y) = self.pixel;
        let what = match &self.covered {
            Covered::Surface {
                object,
                name,
                material,
                ..
            } => {
                format!("object {object} \"{name}\" (material \"{material}\")")
            }
            Covered::Billboard { group, instance } => {
                format!("billboard group {group}, instance {instance}")
            }
            Covered::Impostor {
                group,
                name,
                instance,
                ..
            } => format!("impostor group {group} (\"{name}\"), instance {instance}"),
            Covered::Skybox => "the skybox".to_string(),
            Covered::Background => "the background".to_string(),
        };
        let what = match self.sprite {
            Some(k) => format!("sprite {k} over {what}"),
            None => what,
        };
        let [r, g, b, _] = self.predicted;
        let [wr, wg, wb, _] = self.written;
        format!(
            "pixel {x},{y}: {what}; the CPU predicts ({r}, {g}, {b}), the GPU wrote ({wr}, {wg}, {wb}): {} step(s) apart",
            self.difference()
        )
    }

    /// The largest difference, in 8-bit steps, between the predicted and written colour's
    /// RGB.
    pub fn difference(&self) -> u8 {
        steps_apart(self.predicted, self.written)
    }

    /// The largest difference, in 8-bit steps, between the 4x MSAA frame's RGB and the
    /// single-sampled frame's, where the MSAA frame was rendered.
    pub fn msaa_difference(&self) -> Option<u8> {
        Some(steps_apart(self.msaa_frame?, self.written))
    }

    /// The largest difference, in 8-bit steps of the frame's encoding, between the CPU
    /// chain's colour and the GPU fragment's (surfaces only): the twins held together at
    /// this pixel, whatever is drawn over it later.
    pub fn surface_difference(&self) -> Option<u8> {
        let (cpu, gpu) = self.surface_encoded.zip(self.gpu_encoded)?;
        Some(steps_apart(cpu, gpu))
    }
}

/// The largest difference of two encoded colours' RGB, in 8-bit steps.
fn steps_apart(a: [u8; 4], b: [u8; 4]) -> u8 {
    (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0)
}

/// Renders `scene` at `t` into a `size` frame (single-sampled) and explains `pixel`.
pub fn explain(
    renderer: &mut Renderer,
    scene: &mut GpuScene,
    t: f32,
    size: (u32, u32),
    pixel: (u32, u32),
) -> Result<Explanation> {
    explain_pixels(renderer, scene, t, size, &[pixel])?
        .pop()
        .ok_or_else(|| crate::Error::InvalidArgument("no pixel to explain".into()))
}

/// Renders `scene` at `t` once and explains each of `pixels`.
pub fn explain_pixels(
    renderer: &mut Renderer,
    scene: &mut GpuScene,
    t: f32,
    size: (u32, u32),
    pixels: &[(u32, u32)],
) -> Result<Vec<Explanation>> {
    let probes = renderer.probe_pixels(scene, t, size, pixels)?;
    let states = match renderer.stage_part::<ParticleRenderer>(scene) {
        Some((_, systems)) => {
            systems.read_states(renderer.gpu(), particles::MAX_EXPLAINED_SLOTS)?
        }
        None => Vec::new(),
    };
    Ok(probes
        .iter()
        .map(|p| explain_probe(p, scene, t, Some(&states)))
        .collect())
}

/// Renders the frame of `explanations` again with 4x MSAA and sets each one's
/// `msaa_frame` to what that frame holds at its pixel. Where the four samples of a pixel
/// all meet the surface that covers its centre, the resolved colour is that surface's
/// (shaded once per pixel, at the centre) and equals the explained one; where they meet
/// several surfaces (an edge) it is their samples' mean, which the explanation does not
/// predict.
pub fn add_msaa_frame(
    renderer: &mut Renderer,
    scene: &mut GpuScene,
    (t, size): (f32, (u32, u32)),
    explanations: &mut [Explanation],
) -> Result<()> {
    let frame = renderer.render_image(scene, t, size.0, size.1, true)?;
    for e in explanations {
        let (x, y) = e.pixel;
        if x < frame.width() && y < frame.height() {
            e.msaa_frame = Some(frame.get_pixel(x, y).0);
        }
    }
    Ok(())
}

/// The encoded colour the frame would hold for linear `c`: tone mapped, then stored as the
/// target's sRGB conversion `srgb` stores it, 8 bits.
fn encode(data: &crate::scene::SceneData, c: Vec4, srgb: crate::gpu::SrgbStore) -> [u8; 4] {
    let mapped = data.tone_mapping.map(c.xyz());
    [
        srgb.encode(mapped.x),
        srgb.encode(mapped.y),
        srgb.encode(mapped.z),
        (c.w.clamp(0.0, 1.0) * 255.0).round() as u8,
    ]
}

/// Explains a probed pixel of `scene` at `t`; the particles too where their slots as the
/// frame drew them are given (`ParticleSystems::read_states`).
pub fn explain_probe(
    probe: &PixelProbe,
    scene: &GpuScene,
    t: f32,
    particle_states: Option<&[ParticleState]>,
) -> Explanation {
    let data = &scene.data;
    let camera = data.camera_at(t);
    let mut drawn_after: Vec<String> = Vec::new();
    let mut after = |present: bool, what: &str| {
        if present {
            drawn_after.push(what.to_string());
        }
    };
    for (k, system) in data.particles.iter().enumerate() {
        let explained = particle_states.is_some_and(|s| s.iter().any(|s| s.system == k));
        after(
            system.visible && !explained,
            &format!("particles (§10) of system {k} \"{}\"", system.name),
        );
    }
    let tone_mapping = if data.tone_mapping.is_identity() {
        "none".to_string()
    } else {
        format!(
            "{} at {} EV",
            data.tone_mapping.mapper.name(),
            data.tone_mapping.exposure
        )
    };
    let mut explanation = Explanation {
        pixel: probe.pixel,
        size: probe.size,
        time: t,
        covered: Covered::Background,
        position: None,
        face: None,
        cube_lookup: None,
        steps: Vec::new(),
        predicted_linear: data.background.extend(1.0),
        surface_linear: None,
        surface_encoded: None,
        gpu_linear: None,
        gpu_encoded: None,
        card_uv: None,
        atlas_cell: None,
        tone_mapping,
        srgb: probe.srgb,
        predicted: [0; 4],
        written: probe.written,
        sprite: None,
        particle_fragments: 0,
        blended_surface: false,
        drawn_after,
        vectors: Vec::new(),
        shadows: Vec::new(),
        msaa_frame: None,
    };
    if let Some(surface) = explain_surface(probe, scene, t) {
        explanation.covered = surface.covered;
        explanation.position = Some(surface.position);
        explanation.face = surface.prediction.reflection.map(|l| l.face);
        explanation.cube_lookup = surface.prediction.reflection;
        explanation.steps = surface.prediction.steps;
        explanation.vectors = surface.prediction.vectors;
        explanation.shadows = surface.prediction.shadows;
        explanation.predicted_linear = surface.prediction.color;
        explanation.surface_linear = Some(surface.prediction.color);
        explanation.gpu_linear = Some(probe.get(record::COLOR));
    } else if let Some(env) = data.environment.as_ref().filter(|e| e.skybox) {
        let (_, d) = crate::math::pixel_ray(
            &camera,
            probe.pixel.0 as f32,
            probe.pixel.1 as f32,
            probe.size.0,
            probe.size.1,
        );
        let (face, uv) = cube_face_uv(d);
        let texel = Vec4::from(env.cube.sample(d));
        explanation.covered = Covered::Skybox;
        explanation.face = Some(face.name());
        explanation.steps.push(Step::new(
            "3",
            "Skybox",
            "c = cube(d), d = the view ray through the pixel (the camera's rotation only)",
            vec![
                ("d".into(), chain::v3(d)),
                ("face".into(), face.name().to_string()),
                ("face uv".into(), format!("({:.4}, {:.4})", uv.x, uv.y)),
                ("texel (CPU, bilinear, level 0)".into(), chain::v4(texel)),
            ],
        ));
        explanation.predicted_linear = texel.xyz().extend(1.0);
    }
    explanation.surface_encoded = explanation
        .surface_linear
        .map(|c| encode(data, c, probe.srgb));
    explanation.gpu_encoded = explanation.gpu_linear.map(|g| encode(data, g, probe.srgb));
    // The opaque stage's last: an alpha-tested card hides what is behind it. Then the
    // blended stage, in its order: the blended surface, a blended card, the particles.
    let card_blended = probe
        .card
        .as_ref()
        .and_then(|b| cards::cards_of_tag(scene, b.tag))
        .map(|(group, _)| group.blend);
    // The depth the opaque stage leaves (blended surfaces and particles are tested
    // against it).
    let mut opaque_depth = explanation.position.map_or(1.0, |(_, d)| d);
    if card_blended == Some(false) {
        apply_card(&mut explanation, probe, scene);
        opaque_depth = explanation.position.map_or(opaque_depth, |(_, d)| d);
    }
    if let Some(layer) = probe.blended_layer() {
        blend_surface(&mut explanation, &layer, scene, (t, opaque_depth));
    } else if card_blended == Some(true) {
        // The probe's blended surfaces are those in front of the cards' depth.
        let hidden = layers::blended_layers_in_front(scene, t, probe, opaque_depth);
        if hidden > 0 {
            explanation.drawn_after.push(format!(
                "blended surfaces behind the blended card ({hidden} along the pixel's ray)"
            ));
        }
    }
    if card_blended == Some(true) {
        apply_card(&mut explanation, probe, scene);
    }
    if let Some(drawn) = particle_states.and_then(|states| {
        let hdr = !data.tone_mapping.is_identity();
        let below = (explanation.predicted_linear, opaque_depth);
        particles::predict(probe, data, states, below, hdr)
    }) {
        explanation.steps.extend(drawn.steps);
        explanation.predicted_linear = drawn.color;
        explanation.particle_fragments = drawn.fragments;
    }
    // The frame's last stages, in their order: the flare added, the sprites over it.
    if let Some((color, step)) = flare::predict(probe, data, t, explanation.predicted_linear) {
        explanation.steps.push(step);
        explanation.predicted_linear = color;
    }
    if let Some(over) = sprites::predict(data, probe.pixel, explanation.predicted_linear) {
        explanation.steps.extend(over.steps);
        explanation.predicted_linear = over.color;
        explanation.sprite = Some(over.top);
    }
    if !data.tone_mapping.is_identity() {
        explanation.steps.push(tone_mapping_step(
            data.tone_mapping,
            explanation.predicted_linear,
        ));
    }
    explanation.predicted = encode(data, explanation.predicted_linear, probe.srgb);
    explanation
}

/// §14, the frame's last pass: the HDR colour the stages left, exposed and mapped.
fn tone_mapping_step(mapping: crate::techniques::tonemap::ToneMapping, c: Vec4) -> Step {
    Step::new(
        "14",
        "Tone mapping",
        "c_display = clamp(tonemap(2^EV · c), 0, 1), then sRGB-encoded into the 8-bit target",
        vec![
            ("c (HDR)".into(), chain::v4(c)),
            (
                "EV, 2^EV".into(),
                format!("{:+.2}, {:.4}", mapping.exposure, mapping.scale()),
            ),
            ("tone mapper".into(), mapping.mapper.name().into()),
            (
                "c_display (linear)".into(),
                chain::v4(mapping.map(c.xyz()).extend(c.w)),
            ),
        ],
    )
}

/// A surface's explanation at a probed pixel: what it is, where, and the chain's stages.
struct SurfaceExplained {
    covered: Covered,
    position: (Vec3, f32),
    prediction: chain::Prediction,
}

/// The chain of the surface `probe`'s records belong to.
fn explain_surface(probe: &PixelProbe, scene: &GpuScene, t: f32) -> Option<SurfaceExplained> {
    let data = &scene.data;
    let s = probe.surface?;
    let object = data.objects.get(s.object)?;
    let model = object.model_matrix(t);
    let normal_matrix = glam::Mat3::from_mat4(model).inverse().transpose();
    let prediction = chain::predict(
        probe,
        &s,
        &chain::Lighting {
            lights: &data.lights_at(t),
            ambient: data.ambient,
            shadows: &data.light_shadows,
        },
        data.camera_at(t).position,
        normal_matrix,
        chain::Reflected {
            // The scene's cube, which every object but a probe's own reflects.
            cube: data
                .environment
                .as_ref()
                .filter(|_| object.probe.is_none())
                .map(|e| &e.cube),
            own_probe: object.probe.is_some(),
        },
    );
    let material = data
        .materials
        .get(object.material)
        .map_or_else(String::new, |m| m.name.clone());
    Some(SurfaceExplained {
        covered: Covered::Surface {
            object: s.object,
            name: object.name.clone(),
            material,
        },
        position: (
            probe.get(record::POSITION).xyz(),
            probe.get(record::FRAGMENT).z,
        ),
        prediction,
    })
}

/// The billboard or impostor card of `probe` over what `e` predicts so far.
fn apply_card(e: &mut Explanation, probe: &PixelProbe, scene: &GpuScene) {
    let Some(card) = probe
        .card
        .as_ref()
        .and_then(|b| cards::predict(probe, b, scene, e.predicted_linear))
    else {
        return;
    };
    if cards::cards_of_tag(scene, card_tag(probe)).is_some_and(|(group, _)| group.blend) {
        // What lies behind stays: it is c_behind.
        e.steps.extend(card.steps);
    } else {
        e.steps = card.steps;
        e.face = None;
        e.cube_lookup = None;
        e.shadows.clear();
    }
    if card.layers_behind {
        e.drawn_after
            .push("billboard layers behind the nearest blended card (§7)".into());
    }
    e.covered = card.covered;
    e.position = Some(card.position);
    e.vectors = card.vectors;
    e.predicted_linear = card.color;
    e.card_uv = Some(card.uv);
    e.atlas_cell = card.cell;
}

/// An object's name for a step's values.
fn covered_name(covered: &Covered) -> String {
    match covered {
        Covered::Surface { object, name, .. } => format!("object {object} \"{name}\""),
        other => format!("{other:?}"),
    }
}

fn card_tag(probe: &PixelProbe) -> usize {
    probe.card.as_ref().map_or(usize::MAX, |b| b.tag)
}

/// The nearest blended surface `layer` (its own probe) blended over what `e` predicts so
/// far, where it lies in front of the opaque stage's depth; more blended layers along the
/// pixel's ray (counted on the scene's triangles) are named among what is left out.
fn blend_surface(
    e: &mut Explanation,
    layer: &PixelProbe,
    scene: &GpuScene,
    (t, opaque_depth): (f32, f32),
) {
    let Some(surface) = explain_surface(layer, scene, t) else {
        return;
    };
    if surface.position.1 >= opaque_depth {
        return;
    }
    let eye = Vec4::from_array(layer.frame.camera_pos).xyz();
    let layers = layers::blended_layers_in_front(scene, t, layer, opaque_depth);
    let c = surface.prediction.color;
    let below = e.predicted_linear;
    let a = c.w;
    let out = (c.xyz() * a + below.xyz() * (1.0 - a)).extend(a + below.w * (1.0 - a));
    e.steps.extend(surface.prediction.steps);
    e.steps.push(Step::new(
        "",
        "Blended surface over what lies behind",
        "c_out = α·c + (1 − α)·c_behind (blended surfaces drawn after the opaque ones, back to front, without depth writes)",
        vec![
            ("blended surface".into(), covered_name(&surface.covered)),
            ("α".into(), format!("{a:.4}")),
            ("c_behind".into(), chain::v4(below)),
            ("c_out".into(), chain::v4(out)),
            (
                "distance from the eye".into(),
                format!("{:.4}", surface.position.0.distance(eye)),
            ),
            ("blended layers along the ray".into(), layers.to_string()),
        ],
    ));
    if layers > 1 {
        e.drawn_after.push(format!(
            "blended surfaces behind the nearest ({layers} layers along the pixel's ray)"
        ));
    }
    e.covered = surface.covered;
    e.position = Some(surface.position);
    e.vectors = surface.prediction.vectors;
    e.shadows.extend(surface.prediction.shadows);
    if surface.prediction.reflection.is_some() {
        e.face = surface.prediction.reflection.map(|l| l.face);
        e.cube_lookup = surface.prediction.reflection;
    }
    e.predicted_linear = out;
    // The twins held together on the nearest surface: the blended one.
    e.surface_linear = Some(c);
    e.gpu_linear = Some(layer.get(record::COLOR));
    e.blended_surface = true;
}

impl std::fmt::Display for Explanation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (x, y) = self.pixel;
        writeln!(
            f,
            "pixel {x},{y} of a {}x{} frame at t = {} s",
            self.size.0, self.size.1, self.time
        )?;
        match &self.covered {
            Covered::Surface {
                object,
                name,
                material,
            } => {
                writeln!(
                    f,
                    "covered by object {object} \"{name}\", material \"{material}\""
                )?;
            }
            Covered::Billboard { group, instance } => {
                writeln!(f, "covered by billboard group {group}, instance {instance}")?;
            }
            Covered::Impostor {
                group,
                object,
                name,
                instance,
            } => {
                writeln!(
                    f,
                    "covered by impostor group {group}'s card of instance {instance} of object {object} \"{name}\""
                )?;
            }
            Covered::Skybox => writeln!(f, "covered by no surface: the skybox")?,
            Covered::Background => writeln!(f, "covered by no surface: the background colour")?,
        }
        if self.particle_fragments > 0 {
            writeln!(f, "under {} particle fragment(s)", self.particle_fragments)?;
        }
        if let Some(k) = self.sprite {
            writeln!(f, "under sprite {k}")?;
        }
        if let Some((p, depth)) = self.position {
            writeln!(f, "  world position {}, depth {depth:.6}", chain::v3(p))?;
        }
        for step in &self.steps {
            let section = if step.section.is_empty() {
                String::new()
            } else {
                format!("§{} ", step.section)
            };
            let link = step.link().map(|l| format!("  [{l}]")).unwrap_or_default();
            writeln!(f, "\n{section}{}{link}", step.title)?;
            writeln!(f, "  {}", step.formula)?;
            for (k, v) in &step.values {
                writeln!(f, "    {k} = {v}")?;
            }
        }
        writeln!(f)?;
        if let (Some(c), Some(g)) = (self.surface_linear, self.gpu_linear) {
            writeln!(
                f,
                "the surface's colour before tone mapping: CPU {}  GPU {}",
                chain::v4(c),
                chain::v4(g)
            )?;
        }
        writeln!(
            f,
            "the pixel's colour before tone mapping (CPU): {}",
            chain::v4(self.predicted_linear)
        )?;
        let [r, g, b, _] = self.predicted;
        let [wr, wg, wb, _] = self.written;
        writeln!(
            f,
            "tone mapping {}; stored by {}; the CPU predicts sRGB ({r}, {g}, {b}), the GPU wrote ({wr}, {wg}, {wb}): {} step(s) apart",
            self.tone_mapping,
            self.srgb.name(),
            self.difference()
        )?;
        if let (Some([r, g, b, _]), Some(d)) = (self.msaa_frame, self.msaa_difference()) {
            let why = if d > 2 {
                " (its four samples do not all meet what covers the pixel's centre: an edge)"
            } else {
                ""
            };
            writeln!(
                f,
                "the 4x MSAA frame holds sRGB ({r}, {g}, {b}): {d} step(s) from the single-sampled one{why}"
            )?;
        }
        if !self.drawn_after.is_empty() {
            writeln!(
                f,
                "drawn after the surfaces in this scene, and not in the prediction: {}",
                self.drawn_after.join(", ")
            )?;
        }
        Ok(())
    }
}

impl Explanation {
    /// The explanation as JSON (`mappa explain --json`).
    pub fn to_json(&self) -> serde_json::Value {
        let covered = match &self.covered {
            Covered::Surface {
                object,
                name,
                material,
            } => serde_json::json!({
                "kind": "surface", "object": object, "name": name, "material": material,
            }),
            Covered::Billboard { group, instance } => serde_json::json!({
                "kind": "billboard", "group": group, "instance": instance,
            }),
            Covered::Impostor {
                group,
                object,
                name,
                instance,
            } => serde_json::json!({
                "kind": "impostor", "group": group, "object": object, "name": name,
                "instance": instance,
            }),
            Covered::Skybox => serde_json::json!({ "kind": "skybox" }),
            Covered::Background => serde_json::json!({ "kind": "background" }),
        };
        let steps: Vec<serde_json::Value> = self
            .steps
            .iter()
            .map(|s| {
                let values: serde_json::Map<String, serde_json::Value> = s
                    .values
                    .iter()
                    .map(|(k, v)| (k.clone(), serde_json::Value::from(v.as_str())))
                    .collect();
                serde_json::json!({
                    "section": s.section, "title": s.title, "formula": s.formula,
                    "docs": s.link(), "values": values,
                })
            })
            .collect();
        serde_json::json!({
            "pixel": [self.pixel.0, self.pixel.1],
            "size": [self.size.0, self.size.1],
            "time": self.time,
            "covered": covered,
            "position": self.position.map(|(p, _)| p.to_array()),
            "depth": self.position.map(|(_, d)| d),
            "face": self.face,
            "steps": steps,
            "predicted_linear": self.predicted_linear.to_array(),
            "surface_linear": self.surface_linear.map(|g| g.to_array()),
            "gpu_linear": self.gpu_linear.map(|g| g.to_array()),
            "card_uv": self.card_uv.map(|(cpu, gpu)| serde_json::json!({
                "cpu": cpu.map(|c| c.to_array()), "gpu": gpu.to_array(),
            })),
            "atlas_cell": self.atlas_cell.map(|(cpu, gpu)| serde_json::json!({
                "cpu": cpu.to_array(), "gpu": gpu.to_array(),
            })),
            "tone_mapping": self.tone_mapping,
            "srgb_store": self.srgb.name(),
            "predicted": self.predicted,
            "written": self.written,
            "difference": self.difference(),
            "sprite": self.sprite,
            "particle_fragments": self.particle_fragments,
            "blended_surface": self.blended_surface,
            "drawn_after": self.drawn_after,
            "msaa_frame": self.msaa_frame,
            "msaa_difference": self.msaa_difference(),
        })
    }
}
