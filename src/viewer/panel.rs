//! The panel's technique controls, shared by the window (`mappa view`) and the browser
//! page: the registry's switches as checkboxes, the debug views that apply, and each
//! technique's parameters, all editing a [`Controls`].

use std::sync::Arc;

use super::controls::{self, Controls};
use super::session;
use crate::scene::SceneData;

/// Where each technique switch's checkbox is (its registry id and rectangle, in points).
pub type SwitchRects = Vec<(&'static str, egui::Rect)>;

/// The panel's technique toggles and parameters for one side of the view; returns where
/// the switches were placed.
pub fn technique_controls(
    ui: &mut egui::Ui,
    base: &SceneData,
    c: &mut Controls,
    side: usize,
) -> SwitchRects {
    let uses = |id: &str| controls::switch(id).is_some_and(|s| s.present_in(base));
    let mut rects = Vec::new();
    for t in controls::switches() {
        if !t.present_in(base) {
            continue;
        }
        let mut on = c.is_on(t);
        let response = ui
            .checkbox(&mut on, t.label)
            .on_hover_text("switch the technique off to compare (the scene is re-prepared)");
        rects.push((t.id, response.rect));
        if response.changed() {
            c.set(t, on);
        }
    }
    let id = |name: &str| format!("{name} {side}");
    if !session::debug_applies(c.debug, base) {
        c.debug = crate::render::DebugView::None;
    }
    egui::ComboBox::new(id("debug"), "debug view")
        .selected_text(session::debug_label(c.debug))
        .show_ui(ui, |ui| {
            for d in crate::render::DebugView::ALL {
                if session::debug_applies(d, base) {
                    ui.selectable_value(&mut c.debug, d, session::debug_label(d))
                        .on_hover_text(session::debug_legend(d).1);
                }
            }
        })
        .response
        .on_hover_text("the math behind the techniques instead of the shaded image");
    let (swatches, meaning) = session::debug_legend(c.debug);
    if c.debug != crate::render::DebugView::None {
        ui.small(meaning);
        if !swatches.is_empty() {
            ui.horizontal_wrapped(|ui| {
                for (rgb, name) in swatches {
                    let (rect, _) =
                        ui.allocate_exact_size(egui::vec2(12.0, 12.0), egui::Sense::hover());
                    ui.painter().rect_filled(
                        rect,
                        2.0,
                        egui::Color32::from_rgb(rgb[0], rgb[1], rgb[2]),
                    );
                    ui.small(*name);
                }
            });
        }
    }
    tone_controls(ui, base, c, side);
    if uses("pbr") {
        override_slider(
            ui,
            &mut c.metallic,
            "metallic",
            "replaces every physically based material's metallic (0 dielectric, 1 metal)",
        );
        override_slider(
            ui,
            &mut c.roughness,
            "roughness",
            "replaces every physically based material's roughness (α = roughness²)",
        );
    }
    if uses("bump") {
        ui.add(egui::Slider::new(&mut c.bump_strength, 0.0..=4.0).text("bump strength ×"))
            .on_hover_text("multiplies each material's bump: n' = n − b_v(n×p_u) + b_u(n×p_v)");
    }
    if uses("displacement") {
        ui.add(egui::Slider::new(&mut c.displacement_scale, 0.0..=3.0).text("displacement ×"))
            .on_hover_text("multiplies each material's displacement: p' = p + n (scale·h + bias)");
    }
    if uses("particles") {
        ui.add(egui::Slider::new(&mut c.particle_rate, 0.1..=3.0).text("emission ×"))
            .on_hover_text("multiplies every emitter's rate and bursts");
    }
    if uses("impostors") {
        let mut angle = c.impostor_angle.unwrap_or(10.0);
        if ui
            .add(egui::Slider::new(&mut angle, 0.5..=60.0).text("impostor re-capture °"))
            .on_hover_text(
                "an impostor is captured again when the view direction turns by more than this",
            )
            .changed()
        {
            c.impostor_angle = Some(angle);
        }
        let mut cells = c.impostor_atlas.unwrap_or_else(|| {
            base.impostors
                .iter()
                .find_map(|g| g.settings.atlas)
                .map_or(0, |a| a.cells)
        });
        if ui
            .add(egui::Slider::new(&mut cells, 0..=16).text("impostor atlas cells (0 = one view)"))
            .on_hover_text("N × N octahedral views captured once; each instance shows the nearest")
            .changed()
        {
            c.impostor_atlas = Some(cells);
        }
    }
    if uses("shadows") {
        shadow_controls(ui, base, c, side);
    }
    if uses("mirrors") {
        let (mut d, mut a) = c.mirror_reuse.unwrap_or((0.0, 0.0));
        let moved = ui
            .add(egui::Slider::new(&mut d, 0.0..=2.0).text("mirror reuse distance"))
            .on_hover_text("the mirror's image is reused while the eye moved less than this and nothing it shows changed")
            .changed()
            | ui.add(egui::Slider::new(&mut a, 0.0..=20.0).text("mirror reuse °"))
                .on_hover_text("… and the view turned less than this")
                .changed();
        if moved {
            c.mirror_reuse = Some((d, a));
        }
    }
    if uses("probes") {
        use crate::techniques::dynamic_cube::RefreshPolicy;
        scene_or_choice(
            ui,
            id("refresh"),
            "probe refresh",
            &mut c.probe_refresh,
            &[
                RefreshPolicy::EveryFrame,
                RefreshPolicy::EveryNFrames,
                RefreshPolicy::OneFacePerFrame,
                RefreshPolicy::OnDemand,
            ],
        );
    }
    if uses("billboards") {
        use crate::techniques::billboard::BillboardMode;
        scene_or_choice(
            ui,
            id("billboard"),
            "billboard mode",
            &mut c.billboard_mode,
            &[
                BillboardMode::ScreenAligned,
                BillboardMode::ViewPlane,
                BillboardMode::Viewpoint,
                BillboardMode::Axial,
                BillboardMode::CrossedAxial,
            ],
        );
    }
    // What the scene's files say that mappa does not draw (the CLI prints the same lines).
    if !base.warnings.is_empty() {
        egui::CollapsingHeader::new(format!(
            "{} warning(s) about the files",
            base.warnings.len()
        ))
        .id_salt(id("warnings"))
        .show(ui, |ui| {
            for w in &base.warnings {
                ui.small(w);
            }
        });
    }
    rects
}

/// Each casting light's shadow settings (techniques.md §12), in a section of its own: the
/// biases (acne and peter-panning come and go with them), the filter and its radius, the
/// map's resolution and a directional light's cascades.
fn shadow_controls(ui: &mut egui::Ui, base: &SceneData, c: &mut Controls, side: usize) {
    use crate::techniques::shadows::{
        MAX_CASCADES, MAX_RADIUS, MAX_RESOLUTION, MIN_RESOLUTION, ShadowFilter,
    };
    for (i, scene) in base.light_shadows.iter().enumerate() {
        let Some(scene) = scene else { continue };
        let kind = match base.lights.get(i) {
            Some(crate::math::Light::Directional { .. }) => "directional",
            Some(crate::math::Light::Spot { .. }) => "spot",
            _ => "point",
        };
        let current = c
            .shadows
            .iter()
            .find(|(l, _)| *l == i)
            .map_or(*scene, |(_, s)| *s);
        let mut s = current;
        egui::CollapsingHeader::new(format!("light {i} ({kind}) shadows"))
            .id_salt(format!("shadows {i} {side}"))
            .show(ui, |ui| {
                ui.add(egui::Slider::new(&mut s.bias, 0.0..=0.5).text("bias"))
                    .on_hover_text("lit = z(p′) − bias ≤ stored: too little shows acne, too much peter-panning");
                ui.add(egui::Slider::new(&mut s.slope_bias, 0.0..=8.0).text("slope bias"))
                    .on_hover_text("added to each caster's depth, times its depth change per map texel");
                ui.add(egui::Slider::new(&mut s.normal_bias, 0.0..=4.0).text("normal offset"))
                    .on_hover_text("the lookup moves along the surface's normal by this many map texels");
                egui::ComboBox::new(format!("shadow filter {i} {side}"), "filter")
                    .selected_text(format!("{:?}", s.filter))
                    .show_ui(ui, |ui| {
                        for f in [ShadowFilter::Hard, ShadowFilter::Pcf, ShadowFilter::Pcss] {
                            ui.selectable_value(&mut s.filter, f, format!("{f:?}"));
                        }
                    });
                ui.add(egui::Slider::new(&mut s.radius, 0.5..=MAX_RADIUS).text("radius"))
                    .on_hover_text("the PCF disc's radius in map texels (PCSS: the blocker search's)");
                if s.filter == ShadowFilter::Pcss {
                    ui.add(egui::Slider::new(&mut s.light_size, 0.0..=5.0).text("light size"))
                        .on_hover_text("PCSS: world units (spot, point), angular diameter in degrees (directional)");
                }
                ui.add(
                    egui::Slider::new(&mut s.resolution, MIN_RESOLUTION..=MAX_RESOLUTION)
                        .logarithmic(true)
                        .text("resolution"),
                );
                if kind == "directional" {
                    ui.add(egui::Slider::new(&mut s.cascades, 1..=MAX_CASCADES).text("cascades"));
                    ui.add(egui::Slider::new(&mut s.blend, 0.0..=0.5).text("cascade blend"))
                        .on_hover_text("the band at a cascade's edge, as a share of its side, in which pixels pass to the next cascade");
                }
            });
        if s != current {
            c.shadows.retain(|(l, _)| *l != i);
            c.shadows.push((i, s));
        }
    }
}

/// The HDR frame's exposure and tone mapper (techniques.md §14), for every scene: a Phong
/// scene drawn at `none` can be tone mapped to compare.
fn tone_controls(ui: &mut egui::Ui, base: &SceneData, c: &mut Controls, side: usize) {
    use crate::techniques::tonemap::{MAX_EXPOSURE, ToneMapper};
    let mut ev = c.exposure.unwrap_or(base.tone_mapping.exposure);
    if ui
        .add(egui::Slider::new(&mut ev, -MAX_EXPOSURE..=MAX_EXPOSURE).text("exposure (EV)"))
        .on_hover_text("c = T(2^EV · L): each stop doubles the light before the tone mapper")
        .changed()
    {
        c.exposure = Some(ev);
    }
    let shown = c.tonemap.unwrap_or(base.tone_mapping.mapper);
    egui::ComboBox::new(format!("tonemap {side}"), "tone mapper")
        .selected_text(shown.name())
        .show_ui(ui, |ui| {
            for mapper in ToneMapper::ALL {
                if ui
                    .selectable_label(shown == mapper, mapper.name())
                    .clicked()
                {
                    c.tonemap = Some(mapper);
                }
            }
        })
        .response
        .on_hover_text("none clips at 1; aces, khronos-neutral and agx map any brightness under 1");
}

/// A slider for a 0..=1 value that replaces the scene's once moved (`None` until then,
/// and again after "scene's").
fn override_slider(ui: &mut egui::Ui, value: &mut Option<f32>, label: &str, hover: &str) {
    ui.horizontal(|ui| {
        let mut v = value.unwrap_or(0.5);
        let slider = egui::Slider::new(&mut v, 0.0..=1.0).text(label);
        let slider = if value.is_none() {
            slider.custom_formatter(|_, _| "scene's".into())
        } else {
            slider
        };
        if ui.add(slider).on_hover_text(hover).changed() {
            *value = Some(v);
        }
        if value.is_some() && ui.small_button("scene's").clicked() {
            *value = None;
        }
    });
}

/// A list choosing one of `choices` for `value`, or "scene's" (`None`: what the scene file
/// says).
fn scene_or_choice<T: Copy + PartialEq + std::fmt::Debug>(
    ui: &mut egui::Ui,
    id: String,
    label: &str,
    value: &mut Option<T>,
    choices: &[T],
) {
    egui::ComboBox::new(id, label)
        .selected_text(value.map_or("scene's".to_string(), |v| format!("{v:?}")))
        .show_ui(ui, |ui| {
            ui.selectable_value(value, None, "scene's");
            for &choice in choices {
                ui.selectable_value(value, Some(choice), format!("{choice:?}"));
            }
        });
}

/// The panel: `width` points wide at the left, not resizable (so the views keep their
/// place as its content changes), its content (`add`) scrolling.
pub fn side_panel(ui: &mut egui::Ui, width: f32, add: impl FnOnce(&mut egui::Ui)) {
    egui::Panel::left("controls")
        .resizable(false)
        .exact_size(width)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, add);
        });
}

/// The panel's first line: the name, "hide (H)" (clears `visible`) and "keys (F1)"
/// (flips `help`).
pub fn header(ui: &mut egui::Ui, visible: &mut bool, help: &mut bool) {
    ui.horizontal(|ui| {
        ui.heading("mappa");
        if ui
            .small_button("hide (H)")
            .on_hover_text("hide the panel")
            .clicked()
        {
            *visible = false;
        }
        if ui.small_button("keys (F1)").clicked() {
            *help = !*help;
        }
    });
}

/// The shortcut list (F1), open while `open`: the rows of [`session::SHORTCUTS`] that
/// `shown` keeps (the page has no flying, for one).
pub fn shortcuts_window(ctx: &egui::Context, open: &mut bool, shown: impl Fn(&str) -> bool) {
    if !*open {
        return;
    }
    egui::Window::new("Keyboard shortcuts")
        .collapsible(false)
        .resizable(false)
        .open(open)
        .show(ctx, |ui| {
            egui::Grid::new("shortcuts").striped(true).show(ui, |ui| {
                for (keys, what) in session::SHORTCUTS.iter().filter(|(k, _)| shown(k)) {
                    ui.strong(*keys);
                    ui.label(*what);
                    ui.end_row();
                }
            });
        });
}

/// The panel's fonts: one TrueType font (`bytes`) for text and monospace (egui's own fonts
/// are not in this build; the window reads a system font, the page fetches one).
pub fn fonts(bytes: Vec<u8>) -> egui::FontDefinitions {
    let mut fonts = egui::FontDefinitions::empty();
    fonts
        .font_data
        .insert("panel".into(), Arc::new(egui::FontData::from_owned(bytes)));
    for family in [egui::FontFamily::Proportional, egui::FontFamily::Monospace] {
        fonts
            .families
            .entry(family)
            .or_default()
            .push("panel".into());
    }
    fonts
}

/// Draws egui's `paint` over what `view` already holds, in one pass of its own (the window
/// and the page both draw their views first, then the panel on top).
pub fn paint_over(
    renderer: &egui_wgpu::Renderer,
    encoder: &mut wgpu::CommandEncoder,
    view: &wgpu::TextureView,
    paint: &[egui::ClippedPrimitive],
    screen: &egui_wgpu::ScreenDescriptor,
) {
    let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("panel pass"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Load,
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    });
    renderer.render(&mut pass.forget_lifetime(), paint, screen);
}
