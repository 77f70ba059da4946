//! The view area shared by the window (`mappa view`) and the browser page: one side, or two
//! side by side (the split view), each with its own [`Controls`], its own prepared scene
//! and its own offscreen target; egui lays their rectangles out and takes their pointer
//! input, and [`SplitViews::draw`] blits their images under egui's pass.

use crate::gpu::{GpuContext, OffscreenTarget};
use crate::render::{FrameTarget, GpuScene, Renderer};
use crate::scene::SceneData;
use crate::{Error, Result};

use super::blit::ViewBlit;
use super::controls::{Controls, apply};
use super::panel::{SwitchRects, technique_controls};
use super::session::ViewCamera;

/// The margin around the view area, in points.
pub const MARGIN: f32 = 8.0;
/// The gap between the two sides of a split view, in points.
pub const GAP: f32 = 8.0;

/// One side of the (possibly split) view.
pub struct ViewSide {
    /// What the panel set for this side.
    pub controls: Controls,
    applied: Option<Controls>,
    scene: Option<GpuScene>,
    target: Option<OffscreenTarget>,
    /// The target's image for the blit.
    image: Option<wgpu::BindGroup>,
    /// Where egui placed the side this frame (points).
    pub rect: Option<egui::Rect>,
}

impl ViewSide {
    pub fn new(controls: Controls) -> Self {
        ViewSide {
            controls,
            applied: None,
            scene: None,
            target: None,
            image: None,
            rect: None,
        }
    }

    /// Re-prepares the scene from `base` when the controls changed since (or the scene
    /// was forgotten).
    fn refresh(&mut self, renderer: &Renderer, base: &SceneData) -> Result<()> {
        if self.applied.as_ref() == Some(&self.controls) && self.scene.is_some() {
            return Ok(());
        }
        // Exposure and tone mapper are read by each frame: no re-preparing for them.
        if let (Some(applied), Some(scene)) = (&self.applied, &mut self.scene)
            && applied.same_but_tone_mapping(&self.controls)
        {
            scene.data.tone_mapping = self.controls.tone_mapping(base.tone_mapping);
            self.applied = Some(self.controls.clone());
            return Ok(());
        }
        self.scene = Some(renderer.prepare(apply(base, &self.controls))?);
        self.applied = Some(self.controls.clone());
        Ok(())
    }

    /// The side's target, once it has drawn.
    pub fn target(&self) -> Option<&OffscreenTarget> {
        self.target.as_ref()
    }

    /// The side's prepared scene, once it has drawn.
    pub fn scene(&self) -> Option<&GpuScene> {
        self.scene.as_ref()
    }

    /// The same, to draw it again (the page's pixel probe).
    pub fn scene_mut(&mut self) -> Option<&mut GpuScene> {
        self.scene.as_mut()
    }

    /// Takes `scene`, prepared from the scene as loaded with `controls` applied.
    pub fn install(&mut self, scene: GpuScene, controls: Controls) {
        self.scene = Some(scene);
        self.applied = Some(controls.clone());
        self.controls = controls;
    }
}

/// What a side draws with: the renderer, the scene as loaded, the camera and time.
pub struct ViewFrame<'a> {
    pub gpu: &'a GpuContext,
    pub renderer: &'a mut Renderer,
    pub blit: &'a ViewBlit,
    /// The scene as loaded (each side applies its controls to it).
    pub base: &'a SceneData,
    /// The user's camera; `None` gives the scene's own (animated) one.
    pub camera: Option<&'a ViewCamera>,
    pub time: f32,
    pub msaa: bool,
}

/// The sides and whether the view is split.
pub struct SplitViews {
    pub sides: Vec<ViewSide>,
    pub split: bool,
    /// Explain-this-pixel mode (P): a click pins a pixel of a side.
    pub probe: ProbeMode,
}

impl Default for SplitViews {
    fn default() -> Self {
        SplitViews {
            sides: vec![ViewSide::new(Controls::default())],
            split: false,
            probe: ProbeMode::default(),
        }
    }
}

/// The probe mode's state: whether a click pins a pixel, the pinned one (a side and where
/// in it, 0..1 across and down, so it stays put when the render scale changes) and its
/// latest explanation, redone every frame the side renders, so it follows the animation.
/// Off, it costs nothing; on with a pixel pinned, one single-sampled frame of the side more
/// a displayed frame, and the pixel probe's passes (`render::probe`).
#[derive(Default)]
pub struct ProbeMode {
    pub on: bool,
    pub pinned: Option<(usize, egui::Vec2)>,
    pub explanation: Option<crate::explain::Explanation>,
    pub error: Option<String>,
    /// The view-projection the explained frame was drawn with (the overlay's vectors).
    view_proj: Option<glam::Mat4>,
    /// The last explanation announced on stderr (its pixel and side).
    announced: Option<(usize, (u32, u32))>,
}

impl ProbeMode {
    /// Probe mode on or off; off forgets the pinned pixel.
    pub fn toggle(&mut self) {
        self.on = !self.on;
        if !self.on {
            *self = ProbeMode::default();
        }
    }

    /// The pixel pinned on side `k` drawn at `size`, while the mode is on.
    pub fn pixel(&self, k: usize, size: (u32, u32)) -> Option<(u32, u32)> {
        let (side, rel) = self.pinned.filter(|_| self.on)?;
        (side == k).then(|| {
            (
                ((rel.x * size.0 as f32) as u32).min(size.0.saturating_sub(1)),
                ((rel.y * size.1 as f32) as u32).min(size.1.saturating_sub(1)),
            )
        })
    }

    /// Takes side `k`'s explanation (or the error that stopped it) of a frame drawn with
    /// `view_proj`; the first one of a pinned pixel is also said on stderr natively (in the
    /// browser, the page's report carries it).
    pub fn explained(
        &mut self,
        k: usize,
        result: Result<Option<crate::explain::Explanation>>,
        view_proj: glam::Mat4,
    ) {
        match result {
            Ok(e) => {
                if let Some(e) = &e
                    && self.announced != Some((k, e.pixel))
                {
                    #[cfg(not(target_arch = "wasm32"))]
                    eprintln!("probe: view {k} {}", e.summary());
                    self.announced = Some((k, e.pixel));
                }
                self.explanation = e;
                self.error = None;
            }
            Err(err) => self.error = Some(err.to_string()),
        }
        self.view_proj = Some(view_proj);
    }

    /// A token for a test's report: `object{N}`, `billboard{G}`, `impostor{G}`, `skybox`
    /// or `background`, then `:{steps}` (the CPU's colour from the GPU's) and
    /// `:{fragments}` (the particle fragments blended), or `none` while nothing is
    /// explained.
    pub fn report_token(&self) -> String {
        let Some(e) = &self.explanation else {
            return "none".into();
        };
        let what = match &e.covered {
            crate::explain::Covered::Surface { object, .. } => format!("object{object}"),
            crate::explain::Covered::Billboard { group, .. } => format!("billboard{group}"),
            crate::explain::Covered::Impostor { group, .. } => format!("impostor{group}"),
            crate::explain::Covered::Skybox => "skybox".into(),
            crate::explain::Covered::Background => "background".into(),
        };
        format!("{what}:{}:{}", e.difference(), e.particle_fragments)
    }
}

impl SplitViews {
    /// How many sides are shown: two when split, else one.
    pub fn shown(&self) -> usize {
        if self.split { 2 } else { 1 }.min(self.sides.len())
    }

    /// Split view on or off; a new right side starts with the left side's controls.
    pub fn toggle_split(&mut self) {
        self.split = !self.split;
        if self.split && self.sides.len() < 2 {
            let left = self.sides[0].controls.clone();
            self.sides.push(ViewSide::new(left));
        }
    }

    /// Forgets every side's prepared scene (a new or reloaded scene).
    pub fn forget_scenes(&mut self) {
        for s in &mut self.sides {
            s.applied = None;
            s.scene = None;
        }
    }

    /// The split view checkbox.
    pub fn split_checkbox(&mut self, ui: &mut egui::Ui) {
        let mut split = self.split;
        if ui
            .checkbox(&mut split, "split view (V): left | right")
            .on_hover_text("two sides with their own settings, side by side")
            .changed()
        {
            self.toggle_split();
        }
    }

    /// The technique controls of each shown side (headed "left side" and "right side"
    /// when split), and where each side's switches are.
    pub fn side_controls(&mut self, ui: &mut egui::Ui, base: &SceneData) -> Vec<SwitchRects> {
        let shown = self.shown();
        let mut rects = Vec::new();
        for (k, side) in self.sides.iter_mut().take(shown).enumerate() {
            ui.separator();
            if shown > 1 {
                ui.strong(if k == 0 { "left side" } else { "right side" });
            }
            rects.push(technique_controls(ui, base, &mut side.controls, k));
        }
        rects
    }

    /// The central area beside the panel: the shown sides with [`MARGIN`] around (see
    /// [`SplitViews::layout`]), and a "show panel (H)" button while the panel is hidden
    /// (`panel_visible`).
    pub fn central_area(
        &mut self,
        ui: &mut egui::Ui,
        panel_visible: &mut bool,
        scale: f32,
    ) -> Vec<((u32, u32), egui::Response)> {
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE.inner_margin(MARGIN))
            .show(ui, |ui| {
                if !*panel_visible && ui.button("show panel (H)").clicked() {
                    *panel_visible = true;
                }
                let ppp = ui.ctx().pixels_per_point();
                self.layout(ui, ppp, scale)
            })
            .inner
    }

    /// Lays the shown sides out side by side in `ui` (the central area, with [`GAP`]
    /// between); returns each side's size in pixels at `scale` of its
    /// size on screen, and egui's response for it (drags and the wheel move the camera).
    pub fn layout(
        &mut self,
        ui: &mut egui::Ui,
        ppp: f32,
        scale: f32,
    ) -> Vec<((u32, u32), egui::Response)> {
        let shown = self.shown();
        let avail = ui.available_size();
        let gaps = GAP * (shown as f32 - 1.0);
        let each = egui::vec2(
            ((avail.x - gaps) / shown as f32).max(16.0),
            avail.y.max(16.0),
        );
        let mut out = Vec::new();
        ui.horizontal(|ui| {
            ui.spacing_mut().item_spacing.x = GAP;
            for side in self.sides.iter_mut().take(shown) {
                let px = (
                    ((each.x * ppp * scale) as u32).max(16),
                    ((each.y * ppp * scale) as u32).max(16),
                );
                // The image itself is drawn under egui's pass ([`SplitViews::draw`]); egui
                // only lays the rectangle out and takes its pointer input.
                let (rect, response) = ui.allocate_exact_size(each, egui::Sense::click_and_drag());
                side.rect = Some(rect);
                out.push((px, response));
            }
        });
        self.probe_input(ui, &out);
        for side in self.sides.iter_mut().skip(shown) {
            side.rect = None;
        }
        out
    }

    /// Probe mode's input and overlay: a click on a side pins the pixel under it; the
    /// pinned point gets a marker and its vectors (`n`, `v`, `r`, each light's `l` and
    /// `h`), projected with the camera the explained frame had.
    fn probe_input(&mut self, ui: &egui::Ui, responses: &[((u32, u32), egui::Response)]) {
        if !self.probe.on {
            return;
        }
        for (k, (_, response)) in responses.iter().enumerate() {
            if response.clicked()
                && let Some(at) = response.interact_pointer_pos()
            {
                let r = response.rect;
                let rel = (at - r.min) / r.size();
                self.probe.pinned =
                    Some((k, rel.clamp(egui::Vec2::ZERO, egui::Vec2::splat(0.999))));
                self.probe.explanation = None;
            }
        }
        let Some((k, rel)) = self.probe.pinned else {
            return;
        };
        let Some(rect) = self.sides.get(k).and_then(|s| s.rect) else {
            return;
        };
        let painter = ui.painter_at(rect);
        let at = rect.min + rel * rect.size();
        painter.circle_stroke(at, 5.0, egui::Stroke::new(2.0, egui::Color32::YELLOW));
        let (Some(e), Some(view_proj)) = (&self.probe.explanation, self.probe.view_proj) else {
            return;
        };
        let Some((p, _)) = e.position else {
            return;
        };
        let to_screen = |w: glam::Vec3| {
            let c = view_proj * w.extend(1.0);
            (c.w > 1e-6).then(|| {
                let ndc = c.truncate() / c.w;
                rect.min + egui::vec2((ndc.x + 1.0) * 0.5, (1.0 - ndc.y) * 0.5) * rect.size()
            })
        };
        let eye = view_proj
            .inverse()
            .project_point3(glam::Vec3::new(0.0, 0.0, 0.0));
        let length = 0.25 * (eye - p).length().max(1e-3);
        for (name, v) in &e.vectors {
            let colour = match name.chars().next() {
                Some('n') => egui::Color32::from_rgb(90, 160, 255),
                Some('l') => egui::Color32::from_rgb(255, 220, 80),
                Some('h') => egui::Color32::from_rgb(255, 150, 60),
                Some('r') => egui::Color32::from_rgb(120, 230, 140),
                _ => egui::Color32::WHITE,
            };
            if let (Some(a), Some(b)) = (to_screen(p), to_screen(p + *v * length)) {
                painter.arrow(a, b - a, egui::Stroke::new(2.0, colour));
                painter.text(
                    b,
                    egui::Align2::LEFT_BOTTOM,
                    name,
                    egui::FontId::proportional(13.0),
                    colour,
                );
            }
        }
    }

    /// The probe's panel section: the switch (P) and, for a pinned pixel, its explanation
    /// (each stage's formula and values, its heading linking to docs/techniques.md).
    pub fn probe_panel(&mut self, ui: &mut egui::Ui) {
        let mut on = self.probe.on;
        if ui
            .checkbox(&mut on, "explain a pixel (P): click the view")
            .on_hover_text(
                "the formulas behind the pixel you click, evaluated by the CPU reference from \
                 what the GPU had there, beside the colour the GPU wrote (mappa explain)",
            )
            .changed()
        {
            self.probe.toggle();
        }
        if !self.probe.on {
            return;
        }
        if let Some(err) = &self.probe.error {
            ui.colored_label(egui::Color32::from_rgb(255, 110, 100), err);
        }
        let Some(e) = &self.probe.explanation else {
            ui.label("click a pixel of the view");
            return;
        };
        egui::ScrollArea::vertical()
            .id_salt("probe explanation")
            .max_height(320.0)
            .show(ui, |ui| probe_text(ui, e));
    }

    /// Renders side `k` at `size` pixels into its target (made or remade at that size).
    pub fn render(&mut self, k: usize, size: (u32, u32), f: &mut ViewFrame) -> Result<()> {
        let side = self
            .sides
            .get_mut(k)
            .ok_or_else(|| Error::InvalidArgument(format!("no view side {k}")))?;
        side.refresh(f.renderer, f.base)?;
        if side.target.as_ref().map(|t| (t.width, t.height)) != Some(size) {
            let target = OffscreenTarget::new(f.gpu, size.0, size.1, f.msaa)?;
            side.image = Some(f.blit.bind(&f.gpu.device, &target.unorm_view()));
            side.target = Some(target);
        }
        let (Some(scene), Some(target)) = (side.scene.as_mut(), side.target.as_ref()) else {
            return Ok(());
        };
        f.renderer.set_debug_view(side.controls.debug);
        match f.camera {
            Some(cam) => (scene.data.camera, scene.data.camera_orbit_speed) = (cam.camera, 0.0),
            None => {
                (scene.data.camera, scene.data.camera_orbit_speed) =
                    (f.base.camera, f.base.camera_orbit_speed)
            }
        }
        f.renderer
            .render(scene, f.time, &FrameTarget::offscreen(target))?;
        // The window explains the pinned pixel here; the page maps its readback
        // asynchronously and hands the result to `ProbeMode::explained` itself.
        #[cfg(not(target_arch = "wasm32"))]
        if let Some(pixel) = self.probe.pixel(k, size) {
            let aspect = size.0 as f32 / size.1 as f32;
            let view_proj = scene.data.camera_at(f.time).view_projection(aspect);
            let result = crate::explain::explain_pixels(f.renderer, scene, f.time, size, &[pixel])
                .map(|mut e| e.pop());
            self.probe.explained(k, result, view_proj);
        }
        Ok(())
    }

    /// Clears `view` (`size` pixels) to `fill` (egui's panel colour) and blits each shown
    /// side's image into its rectangle; egui's pass goes on top
    /// ([`super::panel::paint_over`]).
    pub fn draw(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        view: &wgpu::TextureView,
        blit: &ViewBlit,
        fill: egui::Color32,
        ppp: f32,
        size: (u32, u32),
    ) {
        let fill = fill.to_array();
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("views pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: fill[0] as f64 / 255.0,
                        g: fill[1] as f64 / 255.0,
                        b: fill[2] as f64 / 255.0,
                        a: 1.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let (sw, sh) = (size.0 as f32, size.1 as f32);
        for side in self.sides.iter().take(self.shown()) {
            let (Some(group), Some(rect)) = (&side.image, side.rect) else {
                continue;
            };
            let (x, y) = ((rect.min.x * ppp).max(0.0), (rect.min.y * ppp).max(0.0));
            let width = (rect.width() * ppp).min(sw - x);
            let height = (rect.height() * ppp).min(sh - y);
            if width >= 1.0 && height >= 1.0 {
                blit.draw(&mut pass, group, [x, y, width, height]);
            }
        }
    }
}

/// An explanation in the panel: what covers the pixel, each stage (its heading a link to
/// its docs section), and the CPU's colour beside the GPU's.
fn probe_text(ui: &mut egui::Ui, e: &crate::explain::Explanation) {
    ui.label(e.summary());
    if let Some((p, depth)) = e.position {
        ui.monospace(format!(
            "p = ({:.3}, {:.3}, {:.3}), depth {depth:.5}",
            p.x, p.y, p.z
        ));
    }
    for step in &e.steps {
        let title = if step.section.is_empty() {
            step.title.to_string()
        } else {
            format!("§{} {}", step.section, step.title)
        };
        match step.link() {
            Some(link) => {
                ui.hyperlink_to(egui::RichText::new(title).strong(), link);
            }
            None => {
                ui.strong(title);
            }
        }
        ui.label(egui::RichText::new(step.formula).italics());
        for (k, v) in &step.values {
            ui.monospace(format!("{k} = {v}"));
        }
    }
}

/// The orbit camera's input from a side's `response`: a drag turns about the target, the
/// wheel over the side zooms (50 points a step), a double click gives the scene its camera
/// back (`camera` becomes `None`). `take` makes the user's camera on first use. Returns
/// whether anything moved.
pub fn orbit_input(
    response: &egui::Response,
    camera: &mut Option<ViewCamera>,
    take: impl FnOnce() -> ViewCamera,
) -> bool {
    if response.double_clicked() {
        *camera = None;
        return true;
    }
    let scroll = if response.hovered() {
        response.ctx.input(|i| i.smooth_scroll_delta.y)
    } else {
        0.0
    };
    let drag = response.drag_delta();
    if drag == egui::Vec2::ZERO && scroll == 0.0 {
        return false;
    }
    let cam = camera.get_or_insert_with(take);
    cam.orbit(drag.x, drag.y);
    cam.zoom(scroll / 50.0);
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_split_starts_its_right_side_with_the_left_side_s_controls() {
        let mut v = SplitViews::default();
        assert_eq!(v.shown(), 1);
        let mirrors = crate::viewer::controls::switch("mirrors").unwrap();
        v.sides[0].controls.set(mirrors, false);
        v.toggle_split();
        assert_eq!(v.shown(), 2);
        assert_eq!(v.sides[1].controls, v.sides[0].controls);
        // Off and on again: the right side keeps what it was given.
        v.sides[1].controls.set(mirrors, true);
        v.toggle_split();
        assert_eq!(v.shown(), 1);
        v.toggle_split();
        assert!(v.sides[1].controls.is_on(mirrors));
    }

    #[test]
    fn the_sides_share_the_area_with_a_margin_and_a_gap() {
        let ctx = egui::Context::default();
        let mut v = SplitViews::default();
        v.toggle_split();
        let mut sizes = Vec::new();
        let screen = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(816.0, 616.0));
        let mut output = ctx.run_ui(
            egui::RawInput {
                screen_rect: Some(screen),
                ..Default::default()
            },
            |ui| {
                // The panel shown: no "show panel" button above the sides.
                let mut panel_visible = true;
                sizes = v
                    .central_area(ui, &mut panel_visible, 1.0)
                    .into_iter()
                    .map(|(s, _)| s)
                    .collect();
            },
        );
        output.textures_delta.clear();
        assert_eq!(sizes, vec![(396, 600), (396, 600)]);
        let (l, r) = (v.sides[0].rect.unwrap(), v.sides[1].rect.unwrap());
        assert_eq!((l.min.x, l.min.y), (MARGIN, MARGIN));
        assert_eq!(r.min.x - l.max.x, GAP);
        assert_eq!(r.max.x, 816.0 - MARGIN);
    }
}
