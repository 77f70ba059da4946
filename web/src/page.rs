//! The running page: the viewer's view area (`viewer::views`: one side or a split view,
//! each with its own controls), its egui panel, the orbit camera and the clock, drawn into
//! the canvas each animation frame, or once into a texture of its own (the still mode).

use mappa::gpu::GpuContext;
use mappa::render::Renderer;
use mappa::scene::SceneData;
use mappa::techniques::particles::gpu::ParticleRenderer;
use mappa::viewer::blit::ViewBlit;
use mappa::viewer::controls::{Controls, apply};
use mappa::viewer::panel::{SwitchRects, header, shortcuts_window, side_panel};
use mappa::viewer::session::{
    KeyAction, ViewCamera, frame_time_summary, key_action, max_frame_advance, paced_time,
    slowed_time_note, take_over,
};
use mappa::viewer::views::{SplitViews, ViewFrame, orbit_input};

use crate::io::now_ms;

/// Width of the panel in CSS pixels (the window's, so labels fit as there).
pub const PANEL_WIDTH: f32 = 290.0;

/// The shortcuts the page has (no flying, screenshots or closing in a tab).
const PAGE_KEYS: &[&str] = &[
    "drag / wheel",
    "R, double click, middle button",
    "H",
    "V",
    "P",
    "F1",
];

/// The scene's time: from `start` at the page's clock, or held; paced so that one
/// displayed frame never simulates more than
/// [`MAX_STEPS_PER_FRAME`](mappa::viewer::session::MAX_STEPS_PER_FRAME) particle steps.
pub struct Clock {
    start: f32,
    origin_ms: f64,
    paused_at: Option<f32>,
    /// The last frame's time ([`Clock::tick`]).
    pub last: Option<f32>,
    /// The last frame was held back: time runs slower than real time.
    pub slowed: bool,
}

impl Clock {
    pub fn new(start: f32, paused: bool) -> Self {
        Clock {
            start,
            origin_ms: now_ms(),
            paused_at: paused.then_some(start),
            last: None,
            slowed: false,
        }
    }

    /// The time of the frame about to be drawn: [`Clock::now`], held to `max` past the
    /// last frame's (`session::paced_time`); a held frame restarts the clock from there, so
    /// a slow frame never makes the next one simulate more.
    pub fn tick(&mut self, max: Option<f32>) -> f32 {
        let wanted = self.now();
        let (t, held) = if self.paused_at.is_some() {
            (wanted, false)
        } else {
            paced_time(self.last, wanted, max)
        };
        if held {
            (self.start, self.origin_ms) = (t, now_ms());
        }
        (self.last, self.slowed) = (Some(t), held);
        t
    }

    pub fn now(&self) -> f32 {
        self.paused_at
            .unwrap_or_else(|| self.start + ((now_ms() - self.origin_ms) / 1000.0) as f32)
    }

    fn set_paused(&mut self, paused: bool) {
        let t = self.now();
        self.paused_at = paused.then_some(t);
        if !paused {
            (self.start, self.origin_ms) = (t, now_ms());
        }
    }
}

/// egui in the page: its context and renderer, and the input events the page's listeners
/// queued since the last frame.
pub struct PageUi {
    pub ctx: egui::Context,
    renderer: egui_wgpu::Renderer,
    pub events: Vec<egui::Event>,
    to_free: Vec<egui::TextureId>,
}

impl PageUi {
    pub fn new(gpu: &GpuContext, format: wgpu::TextureFormat, font: Vec<u8>) -> Self {
        let ctx = egui::Context::default();
        ctx.set_fonts(mappa::viewer::panel::fonts(font));
        // No dithering, as in the window: it costs every panel pixel on a CPU rasteriser.
        let renderer = egui_wgpu::Renderer::new(
            &gpu.device,
            format,
            egui_wgpu::RendererOptions {
                dithering: false,
                ..Default::default()
            },
        );
        PageUi {
            ctx,
            renderer,
            events: Vec::new(),
            to_free: Vec::new(),
        }
    }
}

/// Where the last frame put things, in canvas pixels (what a test's report gives).
#[derive(Default)]
pub struct Layout {
    /// Each shown side's rectangle and its target's size.
    pub sides: Vec<(egui::Rect, (u32, u32))>,
    /// Each shown side's technique switches.
    pub switches: Vec<SwitchRects>,
}

/// What one egui pass gives a frame: the paint, its scale and the shown sides' sizes.
struct UiFrame {
    paint: Vec<egui::ClippedPrimitive>,
    ppp: f32,
    sizes: Vec<(u32, u32)>,
}

/// The page's state between animation frames.
pub struct Page {
    pub gpu: GpuContext,
    renderer: Renderer,
    /// The size of what frames are drawn into (the canvas, or the still mode's texture).
    pub size: (u32, u32),
    blit: ViewBlit,
    pub views: SplitViews,
    /// The scene as loaded (each side applies its controls to it).
    pub base: SceneData,
    /// The user's orbit camera once they drag (until then the scene's own, animated one).
    pub user_camera: Option<ViewCamera>,
    pub clock: Clock,
    /// The panel, when the page has its font and shows one.
    pub ui: Option<PageUi>,
    pub panel_visible: bool,
    help_open: bool,
    /// The last message (an error in red), shown in the panel.
    message: Option<(String, bool)>,
    /// Frames drawn so far.
    pub frames: u64,
    pub layout: Layout,
    /// The last frames' times, ms (the panel's statistics), and when the last one began.
    frame_times: std::collections::VecDeque<f32>,
    last_frame_ms: Option<f64>,
    /// A pixel probe's readback is being mapped (one at a time).
    probe_in_flight: std::rc::Rc<std::cell::Cell<bool>>,
}

/// The frames the panel's statistics average over.
const FRAME_HISTORY: usize = 60;

impl Page {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        gpu: GpuContext,
        renderer: Renderer,
        format: wgpu::TextureFormat,
        size: (u32, u32),
        base: SceneData,
        controls: Controls,
        clock: Clock,
        ui: Option<PageUi>,
    ) -> Self {
        let blit = ViewBlit::new(&gpu.device, format);
        let mut views = SplitViews::default();
        views.sides[0].controls = controls;
        Page {
            gpu,
            renderer,
            size,
            blit,
            views,
            base,
            user_camera: None,
            clock,
            ui,
            panel_visible: true,
            help_open: false,
            message: None,
            frames: 0,
            layout: Layout::default(),
            frame_times: std::collections::VecDeque::with_capacity(FRAME_HISTORY),
            last_frame_ms: None,
            probe_in_flight: Default::default(),
        }
    }

    /// Orbits the camera by a drag of (`dx`, `dy`) pixels.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        let (scene, t) = (&self.base, self.clock.now());
        self.user_camera
            .get_or_insert_with(|| take_over(scene, t))
            .orbit(dx, dy);
    }

    /// What the key named `code` (`KeyboardEvent.code`) does, when the panel does not have
    /// the keyboard; the window's table (`session::key_action`).
    pub fn shortcut(&mut self, code: &str, repeat: bool, panel_has_keyboard: bool) {
        match key_action(code, repeat, panel_has_keyboard) {
            KeyAction::Help => self.help_open = !self.help_open,
            KeyAction::ResetCamera => self.user_camera = None,
            KeyAction::TogglePanel => self.panel_visible = !self.panel_visible,
            KeyAction::ToggleSplit => self.views.toggle_split(),
            KeyAction::ToggleProbe => self.views.probe.toggle(),
            // Flying, screenshots and closing are the window's.
            KeyAction::Hold | KeyAction::Screenshot | KeyAction::Escape | KeyAction::None => {}
        }
    }

    /// Replaces the scene with `data` if it prepares; the switches start over (the
    /// parameters keep their values). Otherwise the last good scene stays.
    pub fn open(&mut self, data: SceneData) -> Result<(), String> {
        let mut controls = self.views.sides[0].controls.clone();
        controls.off.clear();
        let scene = self
            .renderer
            .prepare(apply(&data, &controls))
            .map_err(|e| e.to_string())?;
        self.views.forget_scenes();
        for side in &mut self.views.sides {
            side.controls.off.clear();
        }
        self.views.sides[0].install(scene, controls);
        self.base = data;
        self.user_camera = None;
        Ok(())
    }

    /// Shows `text` in the panel (in red when `error`) and the status line.
    pub fn say(&mut self, text: &str, error: bool) {
        crate::io::status(text);
        self.message = Some((text.to_string(), error));
    }

    /// The panel and the view area; returns the shown sides' sizes in pixels.
    fn ui(&mut self, ui: &mut egui::Ui) -> Vec<(u32, u32)> {
        let mut switch_to = None;
        if self.panel_visible {
            side_panel(ui, PANEL_WIDTH, |ui| switch_to = self.panel(ui));
        }
        shortcuts_window(ui.ctx(), &mut self.help_open, |k| PAGE_KEYS.contains(&k));
        let mut sizes = Vec::new();
        for (px, response) in self.views.central_area(ui, &mut self.panel_visible, 1.0) {
            sizes.push(px);
            // The scene's camera is taken over only when the input moves it.
            let (scene, t) = (&self.base, self.clock.now());
            orbit_input(&response, &mut self.user_camera, || take_over(scene, t));
            if response.middle_clicked() {
                self.user_camera = None;
            }
        }
        if let Some(name) = switch_to {
            match mappa::scenes::load_builtin(&name)
                .map_err(|e| e.to_string())
                .and_then(|d| self.open(d))
            {
                Ok(()) => self.say(&format!("{name}: running"), false),
                Err(e) => self.say(&e, true),
            }
        }
        sizes
    }

    /// The panel's content; returns a built-in scene picked from its list.
    fn panel(&mut self, ui: &mut egui::Ui) -> Option<String> {
        let mut pick = None;
        header(ui, &mut self.panel_visible, &mut self.help_open);
        ui.label(&self.base.title);
        egui::ComboBox::from_label("built-in scene")
            .selected_text("open …")
            .show_ui(ui, |ui| {
                for s in mappa::scenes::BUILTIN_SCENES {
                    if ui
                        .selectable_label(false, s.name)
                        .on_hover_text(s.techniques)
                        .clicked()
                    {
                        pick = Some(s.name.to_string());
                    }
                }
            });
        ui.horizontal(|ui| {
            ui.label("drag: orbit, wheel: zoom");
            if ui
                .small_button("reset (R)")
                .on_hover_text("the scene's own camera")
                .clicked()
            {
                self.user_camera = None;
            }
        });
        let mut paused = self.clock.paused_at.is_some();
        if ui.checkbox(&mut paused, "pause time").changed() {
            self.clock.set_paused(paused);
        }
        self.views.split_checkbox(ui);
        self.layout.switches = self.views.side_controls(ui, &self.base);
        ui.separator();
        self.views.probe_panel(ui);
        // What the scene shows and its formula, as the gallery has them, and how fast.
        ui.separator();
        ui.label(&self.base.description);
        if !self.base.formula.is_empty() {
            ui.label(egui::RichText::new(&self.base.formula).italics());
        }
        let (mean, worst) = frame_time_summary(&self.frame_times);
        ui.label(format!(
            "frame {mean:.1} ms average ({:.1} fps), slowest {worst:.1} ms",
            1000.0 / mean.max(1e-3)
        ));
        if self.clock.slowed {
            ui.colored_label(egui::Color32::from_rgb(255, 200, 120), slowed_time_note());
        }
        if let Some((text, error)) = &self.message {
            ui.separator();
            let colour = if *error {
                egui::Color32::from_rgb(255, 110, 100)
            } else {
                egui::Color32::from_rgb(140, 220, 140)
            };
            ui.colored_label(colour, text);
        }
        pick
    }

    /// Runs egui once over the queued events (when the page has a panel).
    fn run_ui(&mut self) -> Option<UiFrame> {
        let ui = self.ui.as_mut()?;
        let ctx = ui.ctx.clone();
        let (w, h) = self.size;
        let raw = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(w as f32, h as f32),
            )),
            time: Some(now_ms() / 1000.0),
            events: std::mem::take(&mut ui.events),
            ..Default::default()
        };
        let mut sizes = Vec::new();
        let mut output = ctx.run_ui(raw, |ui| sizes = self.ui(ui));
        let ui = self.ui.as_mut()?;
        for (id, deltas) in &output.textures_delta.set {
            for delta in deltas {
                ui.renderer
                    .update_texture(&self.gpu.device, &self.gpu.queue, *id, delta);
            }
        }
        // Freed once this frame's paint is drawn (egui's rule).
        ui.to_free
            .extend(output.textures_delta.free.iter().copied());
        // Applied above (egui checks that no delta is dropped unapplied).
        output.textures_delta.clear();
        let paint = ctx.tessellate(output.shapes, output.pixels_per_point);
        Some(UiFrame {
            paint,
            ppp: output.pixels_per_point,
            sizes,
        })
    }

    /// Renders the shown sides at `sizes` (time `t`).
    fn render_sides(&mut self, sizes: &[(u32, u32)], t: f32) -> Result<(), String> {
        for (k, size) in sizes.iter().enumerate() {
            self.views
                .render(
                    k,
                    *size,
                    &mut ViewFrame {
                        gpu: &self.gpu,
                        renderer: &mut self.renderer,
                        blit: &self.blit,
                        base: &self.base,
                        camera: self.user_camera.as_ref(),
                        time: t,
                        msaa: true,
                    },
                )
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    }

    /// Draws one frame into `view` (the canvas's texture or the still mode's): the panel
    /// (when there is one) runs over the queued input, each shown side renders, and egui
    /// paints over them. Without a panel the one side fills `view`.
    pub fn frame(&mut self, view: &wgpu::TextureView) -> Result<(), String> {
        let t = self.clock.tick(max_frame_advance(&self.base));
        let now = now_ms();
        if let Some(last) = self.last_frame_ms {
            if self.frame_times.len() == FRAME_HISTORY {
                self.frame_times.pop_front();
            }
            self.frame_times.push_back((now - last) as f32);
        }
        self.last_frame_ms = Some(now);
        let (w, h) = self.size;
        let ui_out = self.run_ui();
        let sizes = match &ui_out {
            Some(f) => f.sizes.clone(),
            None => {
                self.views.sides[0].rect = Some(egui::Rect::from_min_size(
                    egui::Pos2::ZERO,
                    egui::vec2(w as f32, h as f32),
                ));
                vec![(w, h)]
            }
        };
        let ppp = ui_out.as_ref().map_or(1.0, |f| f.ppp);
        self.render_sides(&sizes, t)?;
        self.start_probe(&sizes, t)?;
        self.layout.sides = self
            .views
            .sides
            .iter()
            .zip(&sizes)
            .filter_map(|(s, size)| Some((s.rect?, *size)))
            .collect();
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("page encoder"),
            });
        let fill = self
            .ui
            .as_ref()
            .map_or(egui::Visuals::dark().panel_fill, |u| {
                u.ctx.global_style().visuals.panel_fill
            });
        self.views
            .draw(&mut encoder, view, &self.blit, fill, ppp, self.size);
        let mut extra = Vec::new();
        if let (Some(ui), Some(UiFrame { paint, ppp, .. })) = (&mut self.ui, &ui_out) {
            let screen = egui_wgpu::ScreenDescriptor {
                size_in_pixels: [w, h],
                pixels_per_point: *ppp,
            };
            extra = ui.renderer.update_buffers(
                &self.gpu.device,
                &self.gpu.queue,
                &mut encoder,
                paint,
                &screen,
            );
            mappa::viewer::panel::paint_over(&ui.renderer, &mut encoder, view, paint, &screen);
        }
        self.gpu
            .queue
            .submit(extra.into_iter().chain([encoder.finish()]));
        if let Some(ui) = &mut self.ui {
            for id in std::mem::take(&mut ui.to_free) {
                ui.renderer.free_texture(&id);
            }
        }
        self.frames += 1;
        self.gpu.check_validation().map_err(|e| e.to_string())
    }

    /// Probe mode: the pinned pixel's probe submitted (when none is in flight), its
    /// readback mapped asynchronously and explained when it lands ([`Page::finish_probe`]).
    fn start_probe(&mut self, sizes: &[(u32, u32)], t: f32) -> Result<(), String> {
        if self.probe_in_flight.get() {
            return Ok(());
        }
        for (k, &size) in sizes.iter().enumerate() {
            let Some(pixel) = self.views.probe.pixel(k, size) else {
                continue;
            };
            let Some(scene) = self.views.sides[k].scene_mut() else {
                continue;
            };
            let aspect = size.0 as f32 / size.1 as f32;
            let view_proj = scene.data.camera_at(t).view_projection(aspect);
            let pending = self
                .renderer
                .submit_probe(scene, t, size, &[pixel])
                .map_err(|e| e.to_string())?;
            // The particles' slots as this frame drew them, mapped with the probe's records.
            let particles = self
                .renderer
                .stage_part::<ParticleRenderer>(scene)
                .map(|(_, systems)| {
                    systems.submit_reads(
                        self.renderer.gpu(),
                        mappa::explain::particles::MAX_EXPLAINED_SLOTS_IN_PAGE,
                    )
                })
                .unwrap_or_default();
            self.probe_in_flight.set(true);
            let (gpu, in_flight) = (self.gpu.clone(), self.probe_in_flight.clone());
            wasm_bindgen_futures::spawn_local(async move {
                let bytes = crate::io::map_buffer(&gpu, &pending.buffer).await;
                let mut slots = Vec::new();
                for buffer in particles.buffers() {
                    match crate::io::map_buffer(&gpu, buffer).await {
                        Ok(b) => slots.push(b),
                        Err(e) => web_sys::console::warn_1(
                            &format!("particle slots not read back: {e}").into(),
                        ),
                    }
                }
                let states = particles.finish(&slots);
                crate::with_page(|p| p.finish_probe(k, (t, view_proj), (pending, bytes), &states));
                in_flight.set(false);
            });
        }
        Ok(())
    }

    /// Explains a pixel probe of side `k` (drawn at `t` with `view_proj`) from its mapped
    /// readback and the particle systems' slots read back with it.
    fn finish_probe(
        &mut self,
        k: usize,
        (t, view_proj): (f32, glam::Mat4),
        (pending, bytes): (mappa::render::probe::PendingProbe, Result<Vec<u8>, String>),
        particles: &[mappa::techniques::particles::readback::ParticleState],
    ) {
        let Some(scene) = self.views.sides.get(k).and_then(|s| s.scene()) else {
            return;
        };
        let result = bytes.map_err(mappa::Error::Device).map(|bytes| {
            let probes = pending.finish(scene, &bytes);
            probes
                .first()
                .map(|p| mappa::explain::explain_probe(p, scene, t, Some(particles)))
        });
        self.views.probe.explained(k, result, view_proj);
    }

    /// Renders the shown sides at time `t` without drawing them anywhere (frame timing).
    pub fn render_only(&mut self, t: f32) -> Result<(), String> {
        let sizes: Vec<(u32, u32)> = self.layout.sides.iter().map(|(_, size)| *size).collect();
        self.render_sides(&sizes, t)?;
        self.gpu.check_validation().map_err(|e| e.to_string())
    }

    /// One line on the layout for a test's report: the frames drawn, whether the view is
    /// split, each side's rectangle and each switch's, as `x,y,w,h` in canvas pixels, and
    /// last the panel's message.
    pub fn layout_line(&self) -> String {
        let rect = |r: &egui::Rect| {
            format!(
                "{:.0},{:.0},{:.0},{:.0}",
                r.min.x,
                r.min.y,
                r.width(),
                r.height()
            )
        };
        let sides: Vec<String> = self
            .layout
            .sides
            .iter()
            .map(|(r, (w, h))| format!("{}@{w}x{h}", rect(r)))
            .collect();
        let switches: Vec<String> = self
            .layout
            .switches
            .iter()
            .enumerate()
            .flat_map(|(k, s)| s.iter().map(move |(id, r)| format!("{k}:{id}={}", rect(r))))
            .collect();
        let off: Vec<String> = self
            .views
            .sides
            .iter()
            .take(self.views.shown())
            .map(|s| s.controls.off.join("+"))
            .collect();
        format!(
            "frames={} t={:.3} frame_t={:.3} slowed={} probe={} split={} panel={} camera={} \
             sides={} switches={} off={} title={:?} message={:?}",
            self.frames,
            self.clock.now(),
            self.clock.last.unwrap_or_else(|| self.clock.now()),
            self.clock.slowed,
            self.views.probe.report_token(),
            self.views.split,
            self.panel_visible,
            if self.user_camera.is_some() {
                "user"
            } else {
                "scene"
            },
            sides.join(";"),
            switches.join(";"),
            off.join("|"),
            self.base.title,
            self.message.as_ref().map_or("", |(m, _)| m.as_str()),
        )
    }
}
