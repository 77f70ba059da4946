//! The window of `mappa view` (winit + egui-winit): events, cameras, the views drawn into
//! offscreen targets and blitted under egui's panel, screenshots and live reload.

use super::views::{SplitViews, ViewFrame, orbit_input};
use super::{blit, reload, session};

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use glam::Vec3;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

use crate::error::{Error, Result};
use crate::gpu::GpuContext;
use crate::render::Renderer;
use crate::scene::SceneData;
use crate::scenes::{BUILTIN_SCENES, load_builtin};
use reload::{Reload, SceneWatcher};
use session::{
    AutoScale, KeyAction, MAX_STEPS_PER_FRAME, ViewCamera, max_frame_advance, next_screenshot_path,
    paced_time, scene_fields, slowed_time_note, take_over, winit_key_action,
};

/// Frames kept for the panel's statistics.
const FRAME_HISTORY: usize = 120;

/// The panel's width in points (fixed, so the views keep their place as its content changes).
const PANEL_WIDTH: f32 = 290.0;

/// Where a font for the panel is looked for (egui has none built in here).
const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

/// How `mappa view` runs.
#[derive(Debug, Clone)]
pub struct ViewOptions {
    /// A built-in scene name or a scene file.
    pub scene: String,
    /// Accept asset paths outside the scene file's folder.
    pub allow_outside_assets: bool,
    /// Initial window size in logical pixels.
    pub size: (u32, u32),
    /// Wait for the display's refresh (vsync).
    pub vsync: bool,
    /// 4× MSAA in the views.
    pub msaa: bool,
    /// Save the view's image after this many frames, then exit.
    pub screenshot: Option<(PathBuf, u32)>,
    /// Start in fly mode (WASD) instead of orbiting.
    pub fly: bool,
    /// For a glTF file: view from its camera N.
    pub camera: Option<usize>,
}

/// The scene currently shown: where it came from, as loaded, and on the GPU per view.
struct Shown {
    name: String,
    base: SceneData,
    watcher: Option<SceneWatcher>,
}

/// Orbit (drag turns about the target, wheel zooms) or fly (WASD moves, drag looks).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum CameraMode {
    Orbit,
    Fly,
}

/// Everything that lives with the window.
struct Windowed {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    blit: blit::ViewBlit,
}

/// A line in the panel: what happened last (an error in red, anything else in green);
/// each new one replaces the last.
struct Message {
    text: String,
    error: bool,
}

impl Message {
    fn info(text: impl Into<String>) -> Option<Message> {
        Some(Message {
            text: text.into(),
            error: false,
        })
    }

    fn error(text: impl Into<String>) -> Option<Message> {
        Some(Message {
            text: text.into(),
            error: true,
        })
    }
}

/// The viewer's state.
struct Viewer {
    gpu: GpuContext,
    renderer: Renderer,
    options: ViewOptions,
    shown: Shown,
    views: SplitViews,
    camera_mode: CameraMode,
    user_camera: Option<ViewCamera>,
    keys_down: Vec<KeyCode>,
    windowed: Option<Windowed>,
    frames: u32,
    start: Instant,
    last_frame: Instant,
    frame_ms: f32,
    paused_at: Option<f32>,
    scene_choice: String,
    path_text: String,
    message: Option<Message>,
    last_poll: Instant,
    /// The last frame times (ms), newest last, for the panel's statistics.
    frame_times: VecDeque<f32>,
    /// The render scale of the views (automatic or fixed).
    scale: AutoScale,
    /// When the user last touched the window (keys, pointer, wheel).
    last_input: Instant,
    panel_visible: bool,
    help_open: bool,
    /// F12 was pressed: the next frame renders at full resolution and is saved.
    screenshot_due: bool,
    /// The adapter's name when it is a software rasteriser.
    software: Option<String>,
    /// The time the views were last drawn at (what a screenshot shows).
    drawn_at: f32,
    /// The time of the last frame drawn of the scene shown ([`Viewer::pace_time`]).
    paced_last: Option<f32>,
    /// The last frame was held back (`session::paced_time`): time runs slower than real
    /// time.
    slowed: bool,
    /// How many frames were held back.
    held_frames: u32,
    result: Result<()>,
}

fn load_named(name: &str, allow_outside: bool, camera: Option<usize>) -> Result<Shown> {
    if let Some(n) = camera
        && !crate::scene::is_model_file(Path::new(name))
    {
        return Err(Error::InvalidArgument(format!(
            "--camera {n}: picks a camera of a glTF file; {name:?} is not one"
        )));
    }
    if let Ok(base) = load_builtin(name) {
        return Ok(Shown {
            name: name.to_string(),
            base,
            watcher: None,
        });
    }
    let path = PathBuf::from(name);
    if !path.exists() {
        let names: Vec<_> = BUILTIN_SCENES.iter().map(|s| s.name).collect();
        return Err(Error::InvalidArgument(format!(
            "{name}: no such scene file or built-in scene (built-in: {})",
            names.join(", ")
        )));
    }
    let watcher = SceneWatcher::new(&path, allow_outside).with_camera(camera);
    let base = watcher.load()?;
    Ok(Shown {
        name: name.to_string(),
        base,
        watcher: Some(watcher),
    })
}

impl Viewer {
    fn time(&self) -> f32 {
        if let Some(t) = self.paused_at {
            return t;
        }
        let base = self.shown.base.preview_time;
        if self.options.screenshot.is_some() {
            // Screenshots use a fixed step, so frame N is at a known time.
            base + self.frames as f32 / 60.0
        } else {
            base + self.start.elapsed().as_secs_f32()
        }
    }

    /// Restarts the clock so that [`Viewer::time`] reads `t` now.
    fn restart_clock_at(&mut self, t: f32) {
        let since = Duration::from_secs_f32((t - self.shown.base.preview_time).max(0.0));
        self.start = Instant::now()
            .checked_sub(since)
            .unwrap_or_else(Instant::now);
    }

    /// The time of the frame about to be drawn: [`Viewer::time`], held to
    /// `session::max_frame_advance` past the last drawn frame's, so that one displayed
    /// frame simulates at most `MAX_STEPS_PER_FRAME` particle steps (a slow frame must not
    /// make the next one simulate more, and be slower still). A held frame restarts the
    /// clock from its time. Paused time and `--screenshot`'s fixed steps are not held.
    fn pace_time(&mut self) -> f32 {
        let wanted = self.time();
        let (t, held) = if self.paused_at.is_some() || self.options.screenshot.is_some() {
            (wanted, false)
        } else {
            paced_time(self.paced_last, wanted, max_frame_advance(&self.shown.base))
        };
        if held {
            self.restart_clock_at(t);
        }
        (self.paced_last, self.slowed) = (Some(t), held);
        self.held_frames += u32::from(held);
        t
    }

    fn show(&mut self, shown: Shown) {
        (self.scene_choice, self.path_text) = scene_fields(&shown.name);
        if let Some(w) = &self.windowed {
            w.window.set_title(&format!("mappa — {}", shown.name));
        }
        self.shown = shown;
        self.user_camera = None;
        self.start = Instant::now();
        // The new scene's first frame is not held back to the old one's time.
        self.paced_last = None;
        self.views.forget_scenes();
        self.message = Message::info(format!("opened {}", self.shown.name));
    }

    /// Opens a built-in scene or a scene file; an error keeps the scene shown.
    fn open(&mut self, name: &str) {
        // A file opened later (the path box, a drop) starts from its own first camera.
        match load_named(name, self.options.allow_outside_assets, None) {
            Ok(shown) => self.show(shown),
            Err(e) => self.message = Message::error(e.to_string()),
        }
    }

    /// F12: the left view, rendered at full resolution in the next frame, to the next free
    /// `mappa-NNNN.png` in the working folder.
    fn screenshot(&mut self) {
        self.screenshot_due = true;
    }

    fn save_due_screenshot(&mut self) {
        self.screenshot_due = false;
        let path = next_screenshot_path(Path::new("."));
        self.message = match self.save_screenshot(&path) {
            Ok(()) => Message::info(format!("saved {}", path.display())),
            Err(e) => Message::error(e.to_string()),
        };
    }

    /// One line on the last frames: count, mean and median time, the views' pixels.
    fn frame_summary(&self) -> String {
        let mut times: Vec<f32> = self.frame_times.iter().copied().collect();
        times.sort_by(f32::total_cmp);
        let n = times.len().max(1);
        let mean = times.iter().sum::<f32>() / n as f32;
        let median = times.get(times.len() / 2).copied().unwrap_or(0.0);
        let views: Vec<String> = self
            .views
            .sides
            .iter()
            .filter_map(|v| v.target())
            .map(|t| format!("{}x{}", t.width, t.height))
            .collect();
        format!(
            "viewer: {} frames drawn ({} held back to {MAX_STEPS_PER_FRAME} particle steps); the last {}: mean {mean:.1} ms, median {median:.1} ms a frame; views {} ({})",
            self.frames,
            self.held_frames,
            times.len(),
            views.join(" + "),
            if self.options.msaa {
                "4x MSAA"
            } else {
                "no MSAA"
            }
        )
    }

    /// Renders side `k` of the view at `size` pixels into its target.
    fn render_view(&mut self, k: usize, size: (u32, u32), t: f32, w: &Windowed) -> Result<()> {
        self.drawn_at = t;
        self.views.render(
            k,
            size,
            &mut ViewFrame {
                gpu: &self.gpu,
                renderer: &mut self.renderer,
                blit: &w.blit,
                base: &self.shown.base,
                camera: self.user_camera.as_ref(),
                time: t,
                msaa: self.options.msaa,
            },
        )
    }

    fn save_screenshot(&self, path: &std::path::Path) -> Result<()> {
        let target = self.views.sides[0]
            .target()
            .ok_or_else(|| Error::InvalidArgument("nothing drawn yet to save".into()))?;
        let image = target.read(&self.gpu)?;
        crate::output::write_png_atomic(&image, path)?;
        let eye = self.views.sides[0]
            .scene()
            .map_or(Vec3::ZERO, |s| s.data.camera.position);
        eprintln!(
            "wrote {} ({}x{}, t = {:.4} s, eye at {:.4} {:.4} {:.4})",
            path.display(),
            image.width(),
            image.height(),
            self.drawn_at,
            eye.x,
            eye.y,
            eye.z
        );
        Ok(())
    }

    fn poll_reload(&mut self) {
        if self.last_poll.elapsed() < Duration::from_millis(300) {
            return;
        }
        self.last_poll = Instant::now();
        let Some(watcher) = &mut self.shown.watcher else {
            return;
        };
        match watcher.poll() {
            Reload::Unchanged => {}
            Reload::Loaded(data) => {
                self.shown.base = *data;
                self.views.forget_scenes();
                self.message = Message::info("reloaded");
            }
            Reload::Failed(e) => {
                self.message =
                    Message::error(format!("reload failed, keeping the last good scene: {e}"));
            }
        }
    }

    /// The panel; returns the view rectangle sizes wanted, in pixels (at the render scale).
    fn ui(&mut self, ui: &mut egui::Ui) -> Vec<(u32, u32)> {
        let mut switch_to: Option<String> = None;
        if self.panel_visible {
            super::panel::side_panel(ui, PANEL_WIDTH, |ui| {
                self.scene_box(ui, &mut switch_to);
                ui.separator();
                self.view_box(ui);
                self.views.side_controls(ui, &self.shown.base);
                ui.separator();
                self.views.probe_panel(ui);
                ui.separator();
                self.statistics(ui);
            });
        }
        super::panel::shortcuts_window(ui.ctx(), &mut self.help_open, |_| true);
        let mut sizes = Vec::new();
        // Screenshots (--screenshot, F12) are always full resolution.
        let full = self.screenshot_due || self.options.screenshot.is_some();
        let scale = if full { 1.0 } else { self.scale.scale };
        for (px, response) in self.views.central_area(ui, &mut self.panel_visible, scale) {
            sizes.push(px);
            self.camera_input(&response);
        }
        if let Some(name) = switch_to {
            self.open(&name);
        }
        sizes
    }

    /// The scene list, the path box and the last message.
    fn scene_box(&mut self, ui: &mut egui::Ui, switch_to: &mut Option<String>) {
        super::panel::header(ui, &mut self.panel_visible, &mut self.help_open);
        ui.label(&self.shown.base.title);
        let selected = if self.scene_choice.is_empty() {
            "(file)".to_string()
        } else {
            self.scene_choice.clone()
        };
        egui::ComboBox::from_label("built-in scene")
            .selected_text(selected)
            .show_ui(ui, |ui| {
                for s in BUILTIN_SCENES {
                    if ui
                        .selectable_label(self.scene_choice == s.name, s.name)
                        .on_hover_text(s.techniques)
                        .clicked()
                    {
                        *switch_to = Some(s.name.to_string());
                    }
                }
            });
        ui.horizontal(|ui| {
            let edit = ui.add(
                egui::TextEdit::singleline(&mut self.path_text)
                    .hint_text("path/to/scene.toml")
                    .desired_width(PANEL_WIDTH - 70.0),
            );
            let entered = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            let open = ui
                .add_enabled(!self.path_text.trim().is_empty(), egui::Button::new("open"))
                .on_hover_text(
                    "open this scene file (Enter); a file dropped on the window opens too",
                );
            if (entered || open.clicked()) && !self.path_text.trim().is_empty() {
                *switch_to = Some(self.path_text.trim().to_string());
            }
        });
        // A fixed-height line, so a message never moves the controls below it.
        let size = egui::vec2(PANEL_WIDTH - 16.0, 34.0);
        ui.allocate_ui_with_layout(size, egui::Layout::top_down(egui::Align::Min), |ui| {
            ui.set_min_size(size);
            if let Some(m) = &self.message {
                let colour = if m.error {
                    egui::Color32::from_rgb(255, 110, 100)
                } else {
                    egui::Color32::from_rgb(140, 220, 140)
                };
                egui::ScrollArea::vertical()
                    .id_salt("message")
                    .max_height(size.y)
                    .show(ui, |ui| ui.colored_label(colour, &m.text));
            }
        });
    }

    /// Camera, time, split view and render scale.
    fn view_box(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.label("camera");
            ui.radio_value(&mut self.camera_mode, CameraMode::Orbit, "orbit")
                .on_hover_text("drag turns about the target, the wheel zooms");
            ui.radio_value(&mut self.camera_mode, CameraMode::Fly, "fly")
                .on_hover_text("W A S D move, Q E down/up, Shift faster, drag looks");
            if ui
                .small_button("reset (R)")
                .on_hover_text("the scene's own camera")
                .clicked()
            {
                self.user_camera = None;
            }
        });
        let mut paused = self.paused_at.is_some();
        if ui.checkbox(&mut paused, "pause time").changed() {
            let now = self.time();
            self.paused_at = paused.then_some(now);
            if !paused {
                // Time goes on from where it was held.
                self.restart_clock_at(now);
            }
        }
        self.views.split_checkbox(ui);
        ui.horizontal(|ui| {
            ui.add_enabled(
                !self.scale.enabled,
                egui::Slider::new(&mut self.scale.scale, AutoScale::MIN..=1.0).text("render scale"),
            )
            .on_hover_text("the views' resolution relative to their size on screen");
        });
        ui.checkbox(&mut self.scale.enabled, "automatic scale")
            .on_hover_text(format!(
                "lower resolution while you interact and frames take over {} ms; full \
                 resolution once still",
                AutoScale::TARGET_MS
            ));
    }

    /// Frame times (average, slowest, a graph) and the adapter.
    fn statistics(&self, ui: &mut egui::Ui) {
        let (mean, worst) = super::session::frame_time_summary(&self.frame_times);
        ui.label(format!(
            "frame {mean:.1} ms average ({:.1} fps), slowest {worst:.1} ms; scale {:.2}",
            1000.0 / mean.max(1e-3),
            self.scale.scale
        ));
        let (rect, _) =
            ui.allocate_exact_size(egui::vec2(PANEL_WIDTH - 20.0, 40.0), egui::Sense::hover());
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 2.0, egui::Color32::from_gray(30));
        let top = worst.max(AutoScale::TARGET_MS * 1.2);
        let target_y = rect.bottom() - rect.height() * AutoScale::TARGET_MS / top;
        painter.hline(
            rect.x_range(),
            target_y,
            egui::Stroke::new(1.0, egui::Color32::from_gray(90)),
        );
        let points: Vec<egui::Pos2> = self
            .frame_times
            .iter()
            .enumerate()
            .map(|(i, ms)| {
                egui::pos2(
                    rect.left() + rect.width() * i as f32 / FRAME_HISTORY as f32,
                    rect.bottom() - rect.height() * (ms / top).min(1.0),
                )
            })
            .collect();
        painter.add(egui::Shape::line(
            points,
            egui::Stroke::new(1.5, egui::Color32::from_rgb(120, 200, 255)),
        ));
        ui.small(format!(
            "graph: the last {FRAME_HISTORY} frames; line at {} ms",
            AutoScale::TARGET_MS
        ));
        if self.slowed {
            ui.colored_label(egui::Color32::from_rgb(255, 200, 120), slowed_time_note())
                .on_hover_text("a frame that took long does not make the next one simulate more");
        }
        if let Some(name) = &self.software {
            ui.colored_label(
                egui::Color32::from_rgb(255, 200, 120),
                format!("software rendering: {name}"),
            )
            .on_hover_text("a CPU rasteriser: the automatic scale keeps the view interactive");
        }
        ui.small(self.gpu.summary().to_string());
    }

    fn camera_input(&mut self, response: &egui::Response) {
        if self.camera_mode == CameraMode::Orbit {
            // The scene's camera is taken over only when the input moves it.
            let (scene, t) = (&self.shown.base, self.time());
            if orbit_input(response, &mut self.user_camera, || take_over(scene, t)) {
                self.last_input = Instant::now();
            }
            return;
        }
        let drag = response.drag_delta();
        if drag != egui::Vec2::ZERO {
            self.last_input = Instant::now();
            self.user_camera_mut().look(drag.x, drag.y);
        }
    }

    fn fly_keys(&mut self, dt: f32) {
        if self.camera_mode != CameraMode::Fly {
            return;
        }
        let held = |k| self.keys_down.contains(&k);
        let axis = |plus, minus| f32::from(held(plus)) - f32::from(held(minus));
        let forward = axis(KeyCode::KeyW, KeyCode::KeyS);
        let right = axis(KeyCode::KeyD, KeyCode::KeyA);
        let up = axis(KeyCode::KeyE, KeyCode::KeyQ);
        let fast = held(KeyCode::ShiftLeft) || held(KeyCode::ShiftRight);
        if forward == 0.0 && right == 0.0 && up == 0.0 {
            return;
        }
        self.last_input = Instant::now();
        self.user_camera_mut().fly(forward, right, up, dt, fast);
    }

    /// The user's camera, taken over from the scene's camera at this time on first use.
    fn user_camera_mut(&mut self) -> &mut ViewCamera {
        let (scene, t) = (&self.shown.base, self.time());
        self.user_camera.get_or_insert_with(|| take_over(scene, t))
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let Some(mut w) = self.windowed.take() else {
            return Ok(());
        };
        let result = self.redraw_with(&mut w, event_loop);
        self.windowed = Some(w);
        result
    }

    fn redraw_with(&mut self, w: &mut Windowed, event_loop: &ActiveEventLoop) -> Result<()> {
        let now = Instant::now();
        let dt = now.duration_since(self.last_frame).as_secs_f32();
        self.last_frame = now;
        self.frame_ms = self.frame_ms * 0.9 + dt * 1000.0 * 0.1;
        if self.frames > 0 {
            if self.frame_times.len() == FRAME_HISTORY {
                self.frame_times.pop_front();
            }
            self.frame_times.push_back(dt * 1000.0);
        }
        // The automatic scale, except in frames that a screenshot saves.
        if self.options.screenshot.is_none() && !self.screenshot_due {
            let interacting = self.last_input.elapsed() < Duration::from_millis(400);
            self.scale.update(dt * 1000.0, interacting);
        }
        self.poll_reload();
        self.fly_keys(dt.min(0.1));
        let input = w.egui_state.take_egui_input(&w.window);
        let ctx = w.egui_ctx.clone();
        let mut sizes = Vec::new();
        let mut output = ctx.run_ui(input, |ui| sizes = self.ui(ui));
        w.egui_state
            .handle_platform_output(&w.window, std::mem::take(&mut output.platform_output));
        // egui's texture changes are applied at once (a delta must never be dropped).
        let mut textures = std::mem::take(&mut output.textures_delta);
        for (id, deltas) in &textures.set {
            for delta in deltas {
                w.egui_renderer
                    .update_texture(&self.gpu.device, &self.gpu.queue, *id, delta);
            }
        }
        let to_free = std::mem::take(&mut textures.free);
        textures.clear();
        // Both sides of a split view show the same time.
        let t = self.pace_time();
        for (k, size) in sizes.iter().enumerate() {
            if let Err(e) = self.render_view(k, *size, t, w) {
                self.message = Message::error(e.to_string());
            }
        }
        self.frames += 1;
        if self.screenshot_due {
            self.save_due_screenshot();
        }
        if let Some((path, after)) = &self.options.screenshot
            && self.frames >= *after
        {
            let path = path.clone();
            self.result = self.save_screenshot(&path);
            event_loop.exit();
            return Ok(());
        }
        let paint = ctx.tessellate(output.shapes, output.pixels_per_point);
        let frame = match w.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            other => {
                // Lost or outdated (a resize in flight): reconfigure and try next frame.
                log::debug!("surface: {other:?}");
                w.surface.configure(&self.gpu.device, &w.config);
                return Ok(());
            }
        };
        let view = frame.texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("window surface view"),
            ..Default::default()
        });
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [w.config.width, w.config.height],
            pixels_per_point: output.pixels_per_point,
        };
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("viewer ui encoder"),
            });
        let extra = w.egui_renderer.update_buffers(
            &self.gpu.device,
            &self.gpu.queue,
            &mut encoder,
            &paint,
            &screen,
        );
        // The views first, over the panels' background colour; egui's pass on top.
        self.views.draw(
            &mut encoder,
            &view,
            &w.blit,
            ctx.global_style().visuals.panel_fill,
            output.pixels_per_point,
            (w.config.width, w.config.height),
        );
        super::panel::paint_over(&w.egui_renderer, &mut encoder, &view, &paint, &screen);
        self.gpu
            .queue
            .submit(extra.into_iter().chain([encoder.finish()]));
        self.gpu.queue.present(frame);
        for id in &to_free {
            w.egui_renderer.free_texture(id);
        }
        self.gpu.check_validation()?;
        w.window.request_redraw();
        Ok(())
    }

    fn open_window(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let attributes = Window::default_attributes()
            .with_title(format!("mappa — {}", self.shown.name))
            .with_inner_size(winit::dpi::LogicalSize::new(
                self.options.size.0,
                self.options.size.1,
            ));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|e| Error::Window(format!("cannot open one: {e}")))?,
        );
        let surface = self
            .gpu
            .instance
            .create_surface(window.clone())
            .map_err(|e| Error::Window(format!("cannot draw into it: {e}")))?;
        let caps = surface.get_capabilities(&self.gpu.adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| {
                Error::Device(format!(
                    "the adapter {} cannot present to this window",
                    self.gpu.summary()
                ))
            })?;
        let size = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            color_space: wgpu::SurfaceColorSpace::Auto,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: if self.options.vsync {
                wgpu::PresentMode::AutoVsync
            } else {
                wgpu::PresentMode::AutoNoVsync
            },
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
        };
        surface.configure(&self.gpu.device, &config);
        let egui_ctx = egui::Context::default();
        egui_ctx.set_fonts(panel_fonts()?);
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(self.gpu.max_texture_side() as usize),
        );
        // No dithering: it only matters for gradients, and costs every panel pixel on a
        // CPU rasteriser.
        let egui_renderer = egui_wgpu::Renderer::new(
            &self.gpu.device,
            format,
            egui_wgpu::RendererOptions {
                dithering: false,
                ..Default::default()
            },
        );
        let blit = blit::ViewBlit::new(&self.gpu.device, format);
        window.request_redraw();
        self.windowed = Some(Windowed {
            window,
            surface,
            config,
            egui_ctx,
            egui_state,
            egui_renderer,
            blit,
        });
        Ok(())
    }
}

/// A system font for the panel (egui's own fonts are not in this build).
fn panel_fonts() -> Result<egui::FontDefinitions> {
    let bytes = FONT_PATHS
        .iter()
        .find_map(|p| std::fs::read(p).ok())
        .ok_or_else(|| {
            Error::InvalidArgument(format!(
                "the viewer needs a TrueType font for its panel; none of {} exists \
                 (apt-get install -y fonts-dejavu-core)",
                FONT_PATHS.join(", ")
            ))
        })?;
    Ok(super::panel::fonts(bytes))
}

impl ApplicationHandler for Viewer {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.windowed.is_none()
            && let Err(e) = self.open_window(event_loop)
        {
            self.result = Err(e);
            event_loop.exit();
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        if let Some(w) = &mut self.windowed {
            let response = w.egui_state.on_window_event(&w.window, &event);
            if response.repaint {
                w.window.request_redraw();
            }
        }
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if let Some(w) = &mut self.windowed {
                    w.config.width = size.width.max(1);
                    w.config.height = size.height.max(1);
                    w.surface.configure(&self.gpu.device, &w.config);
                }
            }
            WindowEvent::KeyboardInput { event, .. } => {
                self.last_input = Instant::now();
                let PhysicalKey::Code(code) = event.physical_key else {
                    return;
                };
                if event.state == ElementState::Released {
                    self.keys_down.retain(|k| *k != code);
                    return;
                }
                let panel_has_keyboard = self
                    .windowed
                    .as_ref()
                    .is_some_and(|w| w.egui_ctx.egui_wants_keyboard_input());
                match winit_key_action(code, event.repeat, panel_has_keyboard) {
                    KeyAction::None => {}
                    KeyAction::Hold => {
                        if !self.keys_down.contains(&code) {
                            self.keys_down.push(code);
                        }
                    }
                    KeyAction::Screenshot => self.screenshot(),
                    KeyAction::Help => self.help_open = !self.help_open,
                    KeyAction::Escape => {
                        if self.camera_mode == CameraMode::Fly {
                            self.camera_mode = CameraMode::Orbit;
                            self.keys_down.clear();
                        } else {
                            event_loop.exit();
                        }
                    }
                    KeyAction::ResetCamera => self.user_camera = None,
                    KeyAction::TogglePanel => self.panel_visible = !self.panel_visible,
                    KeyAction::ToggleSplit => self.views.toggle_split(),
                    KeyAction::ToggleProbe => self.views.probe.toggle(),
                }
            }
            WindowEvent::DroppedFile(path) => {
                self.last_input = Instant::now();
                self.open(&path.to_string_lossy());
            }
            WindowEvent::CursorMoved { .. } | WindowEvent::MouseWheel { .. } => {
                self.last_input = Instant::now();
            }
            WindowEvent::MouseInput {
                button: MouseButton::Middle,
                state: ElementState::Pressed,
                ..
            } => self.user_camera = None,
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw(event_loop) {
                    self.result = Err(e);
                    event_loop.exit();
                }
            }
            _ => {}
        }
    }
}

/// Opens the viewer and runs it until the window closes (or the screenshot is saved).
pub fn run(gpu: &GpuContext, options: ViewOptions) -> Result<()> {
    let shown = load_named(&options.scene, options.allow_outside_assets, options.camera)?;
    let event_loop = EventLoop::new().map_err(|e| {
        Error::Window(format!(
            "cannot open one ({e}); set DISPLAY (e.g. `Xvfb :99 & DISPLAY=:99 mappa view`)"
        ))
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let (scene_choice, path_text) = scene_fields(&shown.name);
    let info = gpu.adapter.get_info();
    let software = (info.device_type == wgpu::DeviceType::Cpu).then(|| info.name.clone());
    // A software rasteriser starts at half the side (a quarter of the pixels).
    let scale = AutoScale::new(if software.is_some() { 0.5 } else { 1.0 });
    let camera_mode = if options.fly {
        CameraMode::Fly
    } else {
        CameraMode::Orbit
    };
    let mut viewer = Viewer {
        gpu: gpu.clone(),
        renderer: Renderer::new(gpu)?,
        scene_choice,
        path_text,
        shown,
        views: SplitViews::default(),
        camera_mode,
        user_camera: None,
        keys_down: Vec::new(),
        windowed: None,
        frames: 0,
        start: Instant::now(),
        last_frame: Instant::now(),
        frame_ms: 16.0,
        paused_at: None,
        message: None,
        last_poll: Instant::now(),
        frame_times: VecDeque::with_capacity(FRAME_HISTORY),
        scale,
        last_input: Instant::now(),
        panel_visible: true,
        help_open: false,
        screenshot_due: false,
        software,
        drawn_at: 0.0,
        paced_last: None,
        slowed: false,
        held_frames: 0,
        result: Ok(()),
        options,
    };
    event_loop
        .run_app(&mut viewer)
        .map_err(|e| Error::Window(format!("event loop: {e}")))?;
    eprintln!("{}", viewer.frame_summary());
    viewer.result
}
