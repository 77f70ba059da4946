//! `mappa view`: a window (winit) showing a scene through the same [`Renderer`] as the
//! headless commands, with an egui panel to toggle techniques and change their parameters,
//! a split view comparing two settings, orbit and fly cameras, screenshots and live reload.
//!
//! Each view renders into an [`OffscreenTarget`] exactly as `mappa render` does; egui shows
//! that image in its central panel and draws the controls around it. A screenshot is the
//! view's image read back, so it matches a headless render of the same scene and time.

pub mod controls;
pub mod reload;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use glam::Vec3;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

use crate::error::{Error, Result};
use crate::gpu::{GpuContext, OffscreenTarget};
use crate::math::Camera;
use crate::render::{FrameTarget, GpuScene, Renderer};
use crate::scene::SceneData;
use crate::scenes::{BUILTIN_SCENES, load_builtin};
use controls::{Controls, Technique, apply};
use reload::{Reload, SceneWatcher};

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

/// The user's camera once they touch it (until then the scene's own, animated one).
#[derive(Debug, Clone, Copy)]
struct ViewCamera {
    camera: Camera,
    yaw: f32,
    pitch: f32,
    distance: f32,
}

impl ViewCamera {
    fn from(camera: Camera) -> Self {
        let d = camera.position - camera.target;
        let distance = d.length().max(1e-3);
        ViewCamera {
            camera,
            yaw: d.x.atan2(d.z),
            pitch: (d.y / distance).clamp(-1.0, 1.0).asin(),
            distance,
        }
    }

    fn direction(&self) -> Vec3 {
        Vec3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        )
    }

    fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.01;
        self.pitch = (self.pitch + dy * 0.01).clamp(-1.5, 1.5);
        self.camera.position = self.camera.target + self.direction() * self.distance;
    }

    fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * (1.0 - steps * 0.1)).clamp(0.05, 1e5);
        self.camera.position = self.camera.target + self.direction() * self.distance;
    }

    fn look(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.005;
        self.pitch = (self.pitch + dy * 0.005).clamp(-1.5, 1.5);
        self.camera.target = self.camera.position - self.direction() * self.distance;
    }

    fn fly(&mut self, forward: f32, right: f32, dt: f32) {
        let speed = self.distance.max(1.0) * dt;
        let f = -self.direction();
        let r = f.cross(Vec3::Y).normalize_or(Vec3::X);
        let step = (f * forward + r * right) * speed;
        self.camera.position += step;
        self.camera.target += step;
    }
}

/// One side of the (possibly split) view.
struct View {
    controls: Controls,
    applied: Option<Controls>,
    scene: Option<GpuScene>,
    target: Option<OffscreenTarget>,
    texture: Option<egui::TextureId>,
}

impl View {
    fn new(controls: Controls) -> Self {
        View {
            controls,
            applied: None,
            scene: None,
            target: None,
            texture: None,
        }
    }
}

/// Everything that lives with the window.
struct Windowed {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
}

/// The viewer's state.
struct Viewer {
    gpu: GpuContext,
    renderer: Renderer,
    options: ViewOptions,
    shown: Shown,
    views: Vec<View>,
    split: bool,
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
    message: Option<String>,
    last_poll: Instant,
    screenshots: u32,
    /// The time the views were last drawn at (what a screenshot shows).
    drawn_at: f32,
    result: Result<()>,
}

fn load_named(name: &str, allow_outside: bool) -> Result<Shown> {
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
    let watcher = SceneWatcher::new(&path, allow_outside);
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

    fn show(&mut self, shown: Shown) {
        self.shown = shown;
        self.user_camera = None;
        self.start = Instant::now();
        for v in &mut self.views {
            v.applied = None;
            v.scene = None;
        }
        self.message = None;
    }

    /// Re-uploads a view's scene when its controls changed.
    fn refresh_view(&mut self, k: usize) -> Result<()> {
        let v = &mut self.views[k];
        if v.applied.as_ref() == Some(&v.controls) && v.scene.is_some() {
            return Ok(());
        }
        let data = apply(&self.shown.base, &v.controls);
        v.scene = Some(self.renderer.prepare(data)?);
        v.applied = Some(v.controls.clone());
        Ok(())
    }

    /// Renders view `k` at `size` pixels into its target.
    fn render_view(&mut self, k: usize, size: (u32, u32), w: &mut Windowed) -> Result<()> {
        self.refresh_view(k)?;
        let t = self.time();
        self.drawn_at = t;
        let gpu = self.gpu.clone();
        let msaa = self.options.msaa;
        let v = &mut self.views[k];
        if v.target.as_ref().map(|t| (t.width, t.height)) != Some(size) {
            let target = OffscreenTarget::new(&gpu, size.0, size.1, msaa)?;
            let view = target.unorm_view();
            match v.texture {
                Some(id) => w.egui_renderer.update_egui_texture_from_wgpu_texture(
                    &gpu.device,
                    &view,
                    wgpu::FilterMode::Nearest,
                    id,
                ),
                None => {
                    v.texture = Some(w.egui_renderer.register_native_texture(
                        &gpu.device,
                        &view,
                        wgpu::FilterMode::Nearest,
                    ))
                }
            }
            v.target = Some(target);
        }
        let (Some(scene), Some(target)) = (v.scene.as_mut(), v.target.as_ref()) else {
            return Ok(());
        };
        self.renderer.set_debug_view(v.controls.debug);
        if let Some(cam) = &self.user_camera {
            scene.data.camera = cam.camera;
            scene.data.camera_orbit_speed = 0.0;
        } else {
            scene.data.camera = self.shown.base.camera;
            scene.data.camera_orbit_speed = self.shown.base.camera_orbit_speed;
        }
        self.renderer
            .render(scene, t, &FrameTarget::offscreen(target))
    }

    fn save_screenshot(&self, path: &std::path::Path) -> Result<()> {
        let target = self.views[0]
            .target
            .as_ref()
            .ok_or_else(|| Error::InvalidArgument("nothing drawn yet to save".into()))?;
        let image = target.read(&self.gpu)?;
        crate::output::write_png_atomic(&image, path)?;
        eprintln!(
            "wrote {} ({}x{}, t = {:.4} s)",
            path.display(),
            image.width(),
            image.height(),
            self.drawn_at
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
                for v in &mut self.views {
                    v.applied = None;
                }
                self.message = Some("reloaded".into());
            }
            Reload::Failed(e) => {
                self.message = Some(format!("reload failed, keeping the last good scene: {e}"));
            }
        }
    }

    /// The panel; returns the view rectangle sizes wanted, in pixels.
    fn ui(&mut self, ui: &mut egui::Ui, ppp: f32) -> Vec<(u32, u32)> {
        let mut switch_to: Option<String> = None;
        egui::Panel::left("controls")
            .default_size(270.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    ui.heading("mappa");
                    ui.label(format!("{:.2} ms / frame", self.frame_ms));
                    ui.label(&self.shown.base.title);
                    egui::ComboBox::from_label("scene")
                        .selected_text(self.scene_choice.clone())
                        .show_ui(ui, |ui| {
                            for s in BUILTIN_SCENES {
                                if ui
                                    .selectable_label(self.scene_choice == s.name, s.name)
                                    .clicked()
                                {
                                    self.scene_choice = s.name.to_string();
                                    switch_to = Some(s.name.to_string());
                                }
                            }
                        });
                    ui.horizontal(|ui| {
                        ui.text_edit_singleline(&mut self.path_text);
                        if ui.button("open").clicked() {
                            switch_to = Some(self.path_text.clone());
                        }
                    });
                    if let Some(m) = &self.message {
                        ui.colored_label(egui::Color32::from_rgb(255, 170, 90), m);
                    }
                    ui.separator();
                    ui.horizontal(|ui| {
                        ui.radio_value(&mut self.camera_mode, CameraMode::Orbit, "orbit");
                        ui.radio_value(&mut self.camera_mode, CameraMode::Fly, "fly (WASD)");
                    });
                    let mut paused = self.paused_at.is_some();
                    if ui.checkbox(&mut paused, "pause").changed() {
                        self.paused_at = if paused { Some(self.time()) } else { None };
                        if !paused {
                            self.start = Instant::now();
                        }
                    }
                    let split_changed = ui
                        .checkbox(&mut self.split, "split view (left | right)")
                        .changed();
                    if split_changed && self.split && self.views.len() < 2 {
                        self.views.push(View::new(self.views[0].controls.clone()));
                    }
                    let sides = if self.split { 2 } else { 1 };
                    for k in 0..sides.min(self.views.len()) {
                        ui.separator();
                        if sides > 1 {
                            ui.strong(if k == 0 { "left" } else { "right" });
                        }
                        technique_controls(ui, &self.shown.base, &mut self.views[k].controls, k);
                    }
                });
            });
        let mut sizes = Vec::new();
        egui::CentralPanel::default().show(ui, |ui| {
            let avail = ui.available_size();
            let sides = if self.split { 2 } else { 1 };
            let each = egui::vec2((avail.x / sides as f32 - 4.0).max(16.0), avail.y.max(16.0));
            ui.horizontal(|ui| {
                for k in 0..sides.min(self.views.len()) {
                    let px = (
                        ((each.x * ppp) as u32).max(16),
                        ((each.y * ppp) as u32).max(16),
                    );
                    sizes.push(px);
                    let response = match self.views[k].texture {
                        Some(id) => ui.add(
                            egui::Image::new(egui::load::SizedTexture::new(id, each))
                                .sense(egui::Sense::click_and_drag()),
                        ),
                        None => ui.allocate_response(each, egui::Sense::click_and_drag()),
                    };
                    self.camera_input(ui, &response);
                }
            });
        });
        if let Some(name) = switch_to {
            match load_named(&name, self.options.allow_outside_assets) {
                Ok(shown) => self.show(shown),
                Err(e) => self.message = Some(e.to_string()),
            }
        }
        sizes
    }

    fn camera_input(&mut self, ui: &egui::Ui, response: &egui::Response) {
        let scroll = if response.hovered() {
            ui.input(|i| i.smooth_scroll_delta.y)
        } else {
            0.0
        };
        let drag = response.drag_delta();
        if drag == egui::Vec2::ZERO && scroll == 0.0 {
            return;
        }
        let mode = self.camera_mode;
        let cam = self.user_camera_mut();
        match mode {
            CameraMode::Orbit => {
                cam.orbit(drag.x, drag.y);
                cam.zoom(scroll / 50.0);
            }
            CameraMode::Fly => cam.look(drag.x, drag.y),
        }
    }

    fn fly_keys(&mut self, dt: f32) {
        if self.camera_mode != CameraMode::Fly {
            return;
        }
        let held = |k| self.keys_down.contains(&k);
        let forward = f32::from(held(KeyCode::KeyW)) - f32::from(held(KeyCode::KeyS));
        let right = f32::from(held(KeyCode::KeyD)) - f32::from(held(KeyCode::KeyA));
        if forward == 0.0 && right == 0.0 {
            return;
        }
        self.user_camera_mut().fly(forward, right, dt);
    }

    /// The user's camera, taken over from the scene's camera at this time on first use.
    fn user_camera_mut(&mut self) -> &mut ViewCamera {
        let base = self.shown.base.camera_at(self.time());
        self.user_camera
            .get_or_insert_with(|| ViewCamera::from(base))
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
        self.poll_reload();
        self.fly_keys(dt.min(0.1));
        let input = w.egui_state.take_egui_input(&w.window);
        let ctx = w.egui_ctx.clone();
        let ppp = ctx.pixels_per_point();
        let mut sizes = Vec::new();
        let mut output = ctx.run_ui(input, |ui| sizes = self.ui(ui, ppp));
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
        for (k, size) in sizes.iter().enumerate() {
            if let Err(e) = self.render_view(k, *size, w) {
                self.message = Some(e.to_string());
            }
        }
        self.frames += 1;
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
        {
            let pass = crate::gpu::begin_color_pass(&mut encoder, "viewer ui pass", &view);
            w.egui_renderer
                .render(&mut pass.forget_lifetime(), &paint, &screen);
        }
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
        let egui_renderer = egui_wgpu::Renderer::new(
            &self.gpu.device,
            format,
            egui_wgpu::RendererOptions::default(),
        );
        window.request_redraw();
        self.windowed = Some(Windowed {
            window,
            surface,
            config,
            egui_ctx,
            egui_state,
            egui_renderer,
        });
        Ok(())
    }
}

/// The panel's technique toggles and parameters for one side of the view.
fn technique_controls(ui: &mut egui::Ui, base: &SceneData, c: &mut Controls, side: usize) {
    for t in Technique::ALL {
        if !t.present_in(base) {
            continue;
        }
        let mut on = c.is_on(t);
        if ui.checkbox(&mut on, t.label()).changed() {
            c.set(t, on);
        }
    }
    let id = |name: &str| format!("{name} {side}");
    egui::ComboBox::from_id_salt(id("debug"))
        .selected_text(format!("view: {:?}", c.debug))
        .show_ui(ui, |ui| {
            for d in crate::render::DebugView::ALL {
                ui.selectable_value(&mut c.debug, d, format!("{d:?}"));
            }
        });
    if Technique::Bump.present_in(base) {
        ui.add(egui::Slider::new(&mut c.bump_strength, 0.0..=4.0).text("bump strength ×"));
    }
    if Technique::Displacement.present_in(base) {
        ui.add(egui::Slider::new(&mut c.displacement_scale, 0.0..=3.0).text("displacement ×"));
    }
    if Technique::Particles.present_in(base) {
        ui.add(egui::Slider::new(&mut c.particle_rate, 0.1..=3.0).text("emission ×"));
    }
    if Technique::Impostors.present_in(base) {
        let mut angle = c.impostor_angle.unwrap_or(10.0);
        if ui
            .add(egui::Slider::new(&mut angle, 0.5..=60.0).text("impostor re-capture °"))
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
            .changed()
        {
            c.impostor_atlas = Some(cells);
        }
    }
    if Technique::Mirrors.present_in(base) {
        let (mut d, mut a) = c.mirror_reuse.unwrap_or((0.0, 0.0));
        let moved = ui
            .add(egui::Slider::new(&mut d, 0.0..=2.0).text("mirror reuse distance"))
            .changed()
            | ui.add(egui::Slider::new(&mut a, 0.0..=20.0).text("mirror reuse °"))
                .changed();
        if moved {
            c.mirror_reuse = Some((d, a));
        }
    }
    if Technique::Probes.present_in(base) {
        use crate::techniques::dynamic_cube::RefreshPolicy;
        egui::ComboBox::from_id_salt(id("refresh"))
            .selected_text(format!("{:?}", c.probe_refresh))
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut c.probe_refresh, None, "scene's");
                for p in [
                    RefreshPolicy::EveryFrame,
                    RefreshPolicy::EveryNFrames,
                    RefreshPolicy::OneFacePerFrame,
                    RefreshPolicy::OnDemand,
                ] {
                    ui.selectable_value(&mut c.probe_refresh, Some(p), format!("{p:?}"));
                }
            });
    }
    if Technique::Billboards.present_in(base) {
        use crate::techniques::billboard::BillboardMode;
        egui::ComboBox::from_id_salt(id("billboard"))
            .selected_text(format!("{:?}", c.billboard_mode))
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut c.billboard_mode, None, "scene's");
                for m in [
                    BillboardMode::ScreenAligned,
                    BillboardMode::ViewPlane,
                    BillboardMode::Viewpoint,
                    BillboardMode::Axial,
                    BillboardMode::CrossedAxial,
                ] {
                    ui.selectable_value(&mut c.billboard_mode, Some(m), format!("{m:?}"));
                }
            });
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
    Ok(fonts)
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
                if let PhysicalKey::Code(code) = event.physical_key {
                    match event.state {
                        ElementState::Pressed => {
                            if !self.keys_down.contains(&code) {
                                self.keys_down.push(code);
                            }
                            if code == KeyCode::F12 && !event.repeat {
                                self.screenshots += 1;
                                let path =
                                    PathBuf::from(format!("mappa-{:04}.png", self.screenshots));
                                if let Err(e) = self.save_screenshot(&path) {
                                    self.message = Some(e.to_string());
                                }
                            }
                        }
                        ElementState::Released => self.keys_down.retain(|k| *k != code),
                    }
                }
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
    let shown = load_named(&options.scene, options.allow_outside_assets)?;
    let event_loop = EventLoop::new().map_err(|e| {
        Error::Window(format!(
            "cannot open one ({e}); set DISPLAY (e.g. `Xvfb :99 & DISPLAY=:99 mappa view`)"
        ))
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut viewer = Viewer {
        gpu: gpu.clone(),
        renderer: Renderer::new(gpu)?,
        scene_choice: shown.name.clone(),
        path_text: String::from("scene.toml"),
        shown,
        views: vec![View::new(Controls::default())],
        split: false,
        camera_mode: CameraMode::Orbit,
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
        screenshots: 0,
        drawn_at: 0.0,
        result: Ok(()),
        options,
    };
    event_loop
        .run_app(&mut viewer)
        .map_err(|e| Error::Window(format!("event loop: {e}")))?;
    viewer.result
}
