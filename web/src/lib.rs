//! mappa in the browser: the library's `Renderer`, built-in scenes, techniques and WGSL,
//! unchanged, drawing into a canvas through WebGPU, with the viewer's panel
//! (`viewer::panel`) and orbit camera (`viewer::session::ViewCamera`).
//!
//! What the browser lacks is handled here, at the edge: the device is opened
//! asynchronously (`GpuContext::new_web`), frames are driven by `requestAnimationFrame`,
//! pixels are read back with an asynchronous map (no blocking wait on the main thread), and
//! a user's scene comes with its files from a picker, a drop or a URL (`AssetRoot::Files`).
//!
//! The page reads its URL: `?scene=NAME` (a built-in scene), `&src=URL` (a scene file from
//! the page's own server), `&time=T` (seconds; otherwise the scene's preview time, then
//! running), `&size=WxH` (default 800x600), `&off=ID,ID` (technique switches off),
//! `&orbit=DX,DY` (a camera drag before the first frame). Tests add `&still` (one frame at
//! `time`, handed back as a PNG data URL in `#pixels` and shown as an image), `&panel` (the
//! panel in that frame), `&click=X,Y;X,Y` (clicks into the panel first) and `&frames=N`
//! (time N frames). Without `navigator.gpu` the page says so and names browsers that have
//! WebGPU; a lost device is reported in the status line.

use std::cell::RefCell;
use std::rc::Rc;

use base64::Engine as _;
use mappa::gpu::{GpuContext, OffscreenTarget};
use mappa::render::{FrameTarget, GpuScene, Renderer};
use mappa::viewer::blit::ViewBlit;
use mappa::viewer::controls::{Controls, apply, switch};
use mappa::viewer::session::{ViewCamera, has_floor_below};
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

/// What the URL asks for.
struct PageOptions {
    scene: String,
    time: Option<f32>,
    size: (u32, u32),
    still: bool,
    off: Vec<String>,
    frames: u32,
    /// A scene file to fetch from the page's own server instead of a built-in scene.
    src: Option<String>,
    /// Draw the panel into a still frame too.
    panel: bool,
    /// Clicks into the panel (`x,y;x,y` pixels) before the frame is read back, as a mouse
    /// would give them (tests drive the panel this way).
    clicks: Vec<(f32, f32)>,
    /// A drag of the orbit camera (`dx,dy` pixels) before the first frame, as a mouse
    /// would give it.
    orbit: Option<(f32, f32)>,
}

fn options(window: &web_sys::Window) -> Result<PageOptions, String> {
    let search = window.location().search().map_err(js_text)?;
    let params = web_sys::UrlSearchParams::new_with_str(&search).map_err(js_text)?;
    let size = match params.get("size") {
        Some(s) => {
            let (w, h) = s
                .split_once('x')
                .ok_or_else(|| format!("size={s}: expected WIDTHxHEIGHT"))?;
            let parse = |v: &str| {
                v.parse::<u32>()
                    .ok()
                    .filter(|n| (1..=4096).contains(n))
                    .ok_or_else(|| format!("size={s}: expected sides 1..=4096"))
            };
            (parse(w)?, parse(h)?)
        }
        None => (800, 600),
    };
    let time = match params.get("time") {
        Some(t) => Some(
            t.parse::<f32>()
                .ok()
                .filter(|v| v.is_finite() && (0.0..=1.0e4).contains(v))
                .ok_or_else(|| format!("time={t}: expected seconds 0..=10000"))?,
        ),
        None => None,
    };
    Ok(PageOptions {
        scene: params.get("scene").unwrap_or_else(|| "basics".into()),
        time,
        size,
        still: params.has("still"),
        src: params.get("src"),
        panel: params.has("panel"),
        clicks: match params.get("click") {
            Some(c) => c
                .split(';')
                .map(|p| {
                    p.split_once(',')
                        .and_then(|(x, y)| Some((x.parse::<f32>().ok()?, y.parse::<f32>().ok()?)))
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .ok_or_else(|| format!("click={c}: expected X,Y;X,Y"))
                })
                .collect::<Result<Vec<_>, _>>()
                .and_then(|clicks| {
                    (clicks.len() <= 100)
                        .then_some(clicks)
                        .ok_or_else(|| format!("click={c}: at most 100 clicks"))
                })?,
            None => Vec::new(),
        },
        orbit: match params.get("orbit") {
            Some(o) => {
                let parsed = o.split_once(',').and_then(|(x, y)| {
                    let (x, y) = (x.parse::<f32>().ok()?, y.parse::<f32>().ok()?);
                    (x.is_finite() && y.is_finite()).then_some((x, y))
                });
                Some(parsed.ok_or_else(|| format!("orbit={o}: expected DX,DY"))?)
            }
            None => None,
        },
        frames: match params.get("frames") {
            Some(n) => n
                .parse::<u32>()
                .ok()
                .filter(|n| (1..=1000).contains(n))
                .ok_or_else(|| format!("frames={n}: expected 1..=1000"))?,
            None => 0,
        },
        off: params
            .get("off")
            .map(|o| o.split(',').map(str::to_string).collect())
            .unwrap_or_default(),
    })
}

fn js_text(v: JsValue) -> String {
    v.as_string().unwrap_or_else(|| format!("{v:?}"))
}

fn element(id: &str) -> Option<web_sys::Element> {
    web_sys::window()?.document()?.get_element_by_id(id)
}

/// Shows `text` in the page's status line (and the console).
fn status(text: &str) {
    web_sys::console::log_1(&text.into());
    if let Some(e) = element("status") {
        e.set_text_content(Some(text));
    }
}

/// Entry point: runs the page, and shows any failure instead of a blank canvas.
#[wasm_bindgen(start)]
pub fn start() {
    wasm_bindgen_futures::spawn_local(async {
        if let Err(e) = run().await {
            status(&e);
            if let Some(p) = element("pixels") {
                p.set_attribute("data-error", &e).ok();
            }
        }
    });
}

/// The page's state between animation frames.
struct Page {
    gpu: GpuContext,
    renderer: Renderer,
    scene: GpuScene,
    target: OffscreenTarget,
    surface: wgpu::Surface<'static>,
    blit: ViewBlit,
    image: wgpu::BindGroup,
    size: (u32, u32),
    /// The user's orbit camera once they drag (until then the scene's own, animated one).
    user_camera: Option<ViewCamera>,
    /// The scene's camera and its orbit speed as loaded (a reset goes back to them).
    scene_camera: (mappa::math::Camera, f32),
    /// The time of the last frame drawn.
    last_time: f32,
    /// The scene as loaded and the panel's controls over it (`controls::apply`).
    base: mappa::scene::SceneData,
    controls: Controls,
    /// The viewer's panel, when the page has its font.
    panel: Option<Panel>,
}

/// The viewer's egui panel in the page: the same `viewer::panel::technique_controls`, fed
/// with the page's pointer events and drawn over the view.
struct Panel {
    ctx: egui::Context,
    renderer: egui_wgpu::Renderer,
    events: Vec<egui::Event>,
    to_free: Vec<egui::TextureId>,
}

/// The still mode's composite (view and panel): plain bytes, as the canvas holds them.
const COMPOSITE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Width of the panel in CSS pixels.
const PANEL_WIDTH: f32 = 250.0;

impl Panel {
    fn new(gpu: &GpuContext, format: wgpu::TextureFormat, font: Vec<u8>) -> Self {
        let ctx = egui::Context::default();
        ctx.set_fonts(mappa::viewer::panel::fonts(font));
        let renderer = egui_wgpu::Renderer::new(
            &gpu.device,
            format,
            egui_wgpu::RendererOptions {
                dithering: false,
                ..Default::default()
            },
        );
        Panel {
            ctx,
            renderer,
            events: Vec::new(),
            to_free: Vec::new(),
        }
    }

    /// A click at (`x`, `y`): move, press, release, as a mouse gives it.
    fn click(&mut self, x: f32, y: f32) {
        let pos = egui::pos2(x, y);
        self.events.push(egui::Event::PointerMoved(pos));
        for pressed in [true, false] {
            self.events.push(egui::Event::PointerButton {
                pos,
                button: egui::PointerButton::Primary,
                pressed,
                modifiers: egui::Modifiers::NONE,
            });
        }
    }
}

impl Page {
    /// Runs the panel once (its queued events), re-preparing the scene when a control
    /// changed; returns what to paint.
    fn panel_pass(&mut self) -> Result<Option<(Vec<egui::ClippedPrimitive>, f32)>, String> {
        let Some(panel) = &mut self.panel else {
            return Ok(None);
        };
        let (w, h) = self.size;
        let raw = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(w as f32, h as f32),
            )),
            events: std::mem::take(&mut panel.events),
            ..Default::default()
        };
        let mut controls = self.controls.clone();
        let base = &self.base;
        let output = panel.ctx.run_ui(raw, |ui| {
            egui::Panel::left("controls")
                .resizable(false)
                .exact_size(PANEL_WIDTH)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| {
                        ui.heading(&base.title);
                        ui.separator();
                        mappa::viewer::panel::technique_controls(ui, base, &mut controls, 0);
                    });
                });
        });
        for (id, deltas) in &output.textures_delta.set {
            for delta in deltas {
                panel
                    .renderer
                    .update_texture(&self.gpu.device, &self.gpu.queue, *id, delta);
            }
        }
        // Freed once this frame's paint is drawn (egui's rule).
        panel
            .to_free
            .extend(output.textures_delta.free.iter().copied());
        let paint = panel.ctx.tessellate(output.shapes, output.pixels_per_point);
        if controls != self.controls {
            self.controls = controls;
            self.renderer.set_debug_view(self.controls.debug);
            let data = apply(&self.base, &self.controls);
            self.scene = self.renderer.prepare(data).map_err(|e| e.to_string())?;
        }
        Ok(Some((paint, output.pixels_per_point)))
    }

    /// Draws the panel's `paint` over `view` (the composite or the canvas).
    fn draw_panel(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        view: &wgpu::TextureView,
        (paint, ppp): &(Vec<egui::ClippedPrimitive>, f32),
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(panel) = &mut self.panel else {
            return Vec::new();
        };
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [self.size.0, self.size.1],
            pixels_per_point: *ppp,
        };
        let extra = panel.renderer.update_buffers(
            &self.gpu.device,
            &self.gpu.queue,
            encoder,
            paint,
            &screen,
        );
        mappa::viewer::panel::paint_over(&panel.renderer, encoder, view, paint, &screen);
        for id in std::mem::take(&mut panel.to_free) {
            panel.renderer.free_texture(&id);
        }
        extra
    }

    /// Renders time `t` into the offscreen target and, when `show`, into the canvas with the
    /// panel over it; otherwise returns the panel's paint for a composite.
    fn frame(
        &mut self,
        t: f32,
        show: bool,
    ) -> Result<Option<(Vec<egui::ClippedPrimitive>, f32)>, String> {
        let paint = self.panel_pass()?;
        self.last_time = t;
        let data = &mut self.scene.data;
        match &self.user_camera {
            Some(cam) => (data.camera, data.camera_orbit_speed) = (cam.camera, 0.0),
            None => (data.camera, data.camera_orbit_speed) = self.scene_camera,
        }
        self.renderer
            .render(&mut self.scene, t, &FrameTarget::offscreen(&self.target))
            .map_err(|e| e.to_string())?;
        if !show {
            self.gpu.check_validation().map_err(|e| e.to_string())?;
            return Ok(paint);
        }
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            other => return Err(format!("the canvas gave no frame: {other:?}")),
        };
        let view = frame.texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("canvas view"),
            ..Default::default()
        });
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("canvas encoder"),
            });
        {
            let mut pass = mappa::gpu::begin_color_pass(&mut encoder, "canvas pass", &view);
            let (w, h) = self.size;
            self.blit
                .draw(&mut pass, &self.image, [0.0, 0.0, w as f32, h as f32]);
        }
        let extra = match &paint {
            Some(p) => self.draw_panel(&mut encoder, &view, p),
            None => Vec::new(),
        };
        self.gpu
            .queue
            .submit(extra.into_iter().chain([encoder.finish()]));
        self.gpu.queue.present(frame);
        self.gpu.check_validation().map_err(|e| e.to_string())?;
        Ok(None)
    }

    /// The view with the panel's `paint` over it, in a texture of its own (the still mode's
    /// screenshot of the page's canvas).
    fn composite(&mut self, paint: &(Vec<egui::ClippedPrimitive>, f32)) -> wgpu::Texture {
        let (w, h) = self.size;
        let texture = self.gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("page composite"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COMPOSITE_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let blit = ViewBlit::new(&self.gpu.device, COMPOSITE_FORMAT);
        let image = blit.bind(&self.gpu.device, &self.target.unorm_view());
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("page composite encoder"),
            });
        {
            let mut pass = mappa::gpu::begin_color_pass(&mut encoder, "composite pass", &view);
            blit.draw(&mut pass, &image, [0.0, 0.0, w as f32, h as f32]);
        }
        let extra = self.draw_panel(&mut encoder, &view, paint);
        self.gpu
            .queue
            .submit(extra.into_iter().chain([encoder.finish()]));
        texture
    }
}

async fn run() -> Result<(), String> {
    let window = web_sys::window().ok_or("no window")?;
    let opts = options(&window)?;
    let gpu_api = js_sys::Reflect::get(&window.navigator(), &"gpu".into()).map_err(js_text)?;
    if gpu_api.is_undefined() {
        return Err(
            "This page needs WebGPU, which this browser does not offer. \
                    Chrome and Edge (113 or later), Firefox (141 or later on Windows) and \
                    Safari (26 or later) have it."
                .into(),
        );
    }
    status(&format!("mappa: opening WebGPU for {} …", opts.scene));
    let gpu = GpuContext::new_web().await.map_err(|e| e.to_string())?;
    gpu.device.set_device_lost_callback(|reason, message| {
        status(&format!(
            "the WebGPU device was lost ({reason:?}): {message}"
        ));
    });
    let document = window.document().ok_or("no document")?;
    let canvas: web_sys::HtmlCanvasElement = document
        .get_element_by_id("view")
        .ok_or("the page has no canvas #view")?
        .dyn_into()
        .map_err(|_| "#view is not a canvas")?;
    let (w, h) = opts.size;
    canvas.set_width(w);
    canvas.set_height(h);
    let surface = gpu
        .instance
        .create_surface(wgpu::SurfaceTarget::Canvas(canvas))
        .map_err(|e| e.to_string())?;
    let caps = surface.get_capabilities(&gpu.adapter);
    let format = caps
        .formats
        .iter()
        .copied()
        .find(|f| !f.is_srgb())
        .ok_or("the canvas offers no format")?;
    surface.configure(
        &gpu.device,
        &wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: w,
            height: h,
            present_mode: wgpu::PresentMode::Fifo,
            desired_maximum_frame_latency: 2,
            alpha_mode: wgpu::CompositeAlphaMode::Opaque,
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        },
    );
    let base = match &opts.src {
        Some(src) => {
            let text = fetch_text(&window, src).await?;
            let name = src.rsplit('/').next().unwrap_or(src).to_string();
            scene_from_files(vec![(name, text.into_bytes())])?
        }
        None => mappa::scenes::load_builtin(&opts.scene).map_err(|e| e.to_string())?,
    };
    let mut controls = Controls::default();
    for id in &opts.off {
        let s = switch(id).ok_or_else(|| format!("off={id}: no technique switch {id:?}"))?;
        controls.set(s, false);
    }
    let data = apply(&base, &controls);
    let debug = controls.debug;
    let time = opts.time.unwrap_or(data.preview_time);
    let mut renderer = Renderer::new(&gpu).map_err(|e| e.to_string())?;
    renderer.set_debug_view(debug);
    let scene = renderer.prepare(data).map_err(|e| e.to_string())?;
    let target = OffscreenTarget::new(&gpu, w, h, true).map_err(|e| e.to_string())?;
    let blit = ViewBlit::new(&gpu.device, format);
    let image = blit.bind(&gpu.device, &target.unorm_view());
    let scene_camera = (scene.data.camera, scene.data.camera_orbit_speed);
    // The panel: always on a live page, in a still frame only when asked for (`&panel`),
    // and only with its font (`panel.ttf`, which scripts/web ships).
    let wants_panel = !opts.still || opts.panel;
    let panel = match wants_panel {
        true => match fetch_bytes(&window, "panel.ttf").await {
            Ok(font) => Some(Panel::new(
                &gpu,
                if opts.still { COMPOSITE_FORMAT } else { format },
                font,
            )),
            Err(e) => {
                status(&format!("no panel: {e}"));
                None
            }
        },
        false => None,
    };
    let mut page = Page {
        gpu,
        renderer,
        scene,
        target,
        surface,
        blit,
        image,
        size: (w, h),
        user_camera: None,
        scene_camera,
        last_time: time,
        base,
        controls,
        panel,
    };
    if let Some((dx, dy)) = opts.orbit {
        let base = page.scene.data.camera_at(time);
        let mut cam = ViewCamera::from(base, has_floor_below(&page.scene.data, base.target));
        cam.orbit(dx, dy);
        page.user_camera = Some(cam);
    }
    let started = js_sys::Date::now();
    // A still frame is read back and shown as an image, not presented: this machine's
    // Chromium (SwiftShader, no GPU, headless or under Xvfb) destroys the device at the
    // first canvas present, so the canvas path is the one not tested here.
    if opts.still && page.panel.is_some() {
        // Lay the panel out once, then deliver the clicks, one pass each (a click lands on
        // the widget the previous pass placed there).
        page.panel_pass()?;
        for &(x, y) in &opts.clicks {
            if let Some(panel) = &mut page.panel {
                panel.click(x, y);
            }
            page.panel_pass()?;
        }
    }
    let paint = page.frame(time, !opts.still)?;
    let first = js_sys::Date::now() - started;
    if let Some(e) = element("pixels") {
        e.set_attribute("data-first-frame-ms", &format!("{first:.0}"))
            .ok();
    }
    if opts.still {
        let png = match &paint {
            Some(paint) => {
                let texture = page.composite(paint);
                read_png(&page.gpu, &texture, (w, h)).await?
            }
            None => read_png(&page.gpu, &page.target.color, (w, h)).await?,
        };
        let url = format!(
            "data:image/png;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(png)
        );
        if opts.frames > 0 {
            let times = time_frames(&mut page, time, opts.frames).await?;
            if let Some(e) = element("pixels") {
                e.set_attribute("data-frames", &times).ok();
            }
        }
        if let Some(e) = element("still") {
            e.set_attribute("src", &url).ok();
        }
        if let Some(e) = element("pixels") {
            e.set_text_content(Some(&url));
        }
        status(&format!("{}: one frame at t = {time} s", opts.scene));
        return Ok(());
    }
    status(&format!("{}: running", opts.scene));
    animate(page, time);
    Ok(())
}

/// The scene among `files` (the first `.toml`), its asset paths resolving only among the
/// same files. An error reads as the command line's: `file:line:column: what was expected`.
fn scene_from_files(files: Vec<(String, Vec<u8>)>) -> Result<mappa::scene::SceneData, String> {
    let (name, bytes) = files
        .iter()
        .find(|(n, _)| n.ends_with(".toml"))
        .ok_or("none of the files is a scene (.toml)")?;
    let text = std::str::from_utf8(bytes).map_err(|e| format!("{name}: not UTF-8 text: {e}"))?;
    let name = std::path::PathBuf::from(name);
    let root = mappa::assets::AssetRoot::Files(std::sync::Arc::new(files.clone()));
    mappa::scene::load_scene_str(text, &name, &root).map_err(|e| e.to_string())
}

/// The response to `url` (relative to the page), fetched without blocking; an HTTP error
/// status is an error naming the URL.
async fn fetch(window: &web_sys::Window, url: &str) -> Result<web_sys::Response, String> {
    let response = wasm_bindgen_futures::JsFuture::from(window.fetch_with_str(url))
        .await
        .map_err(js_text)?;
    let response: web_sys::Response = response.dyn_into().map_err(js_text)?;
    if !response.ok() {
        return Err(format!("{url}: HTTP {}", response.status()));
    }
    Ok(response)
}

/// The bytes at `url`.
async fn fetch_bytes(window: &web_sys::Window, url: &str) -> Result<Vec<u8>, String> {
    let response = fetch(window, url).await?;
    let buffer = wasm_bindgen_futures::JsFuture::from(response.array_buffer().map_err(js_text)?)
        .await
        .map_err(js_text)?;
    Ok(js_sys::Uint8Array::new(&buffer).to_vec())
}

/// The text at `url`.
async fn fetch_text(window: &web_sys::Window, url: &str) -> Result<String, String> {
    let response = fetch(window, url).await?;
    let text = wasm_bindgen_futures::JsFuture::from(response.text().map_err(js_text)?)
        .await
        .map_err(js_text)?;
    text.as_string().ok_or_else(|| format!("{url}: not text"))
}

thread_local! {
    /// The running page, for the file picker and drops (`open_files`).
    static CURRENT: RefCell<Option<Rc<RefCell<Page>>>> = const { RefCell::new(None) };
}

/// Opens the scene a user dropped or picked (with its asset files): on success it replaces
/// the running scene, on an error the page shows the message and keeps the last good scene.
/// Returns whether the scene was opened.
#[wasm_bindgen]
pub fn open_files(names: Vec<String>, contents: Vec<js_sys::Uint8Array>) -> bool {
    let files: Vec<(String, Vec<u8>)> = names
        .into_iter()
        .zip(contents.iter().map(|c| c.to_vec()))
        .collect();
    let data = match scene_from_files(files) {
        Ok(d) => d,
        Err(e) => {
            status(&e);
            return false;
        }
    };
    let Some(page) = CURRENT.with(|c| c.borrow().clone()) else {
        status("the page is not running a scene yet");
        return false;
    };
    let mut page = page.borrow_mut();
    let title = data.title.clone();
    // The panel's switches start over for the new scene; its parameters keep their values.
    let mut controls = page.controls.clone();
    controls.off.clear();
    match page.renderer.prepare(apply(&data, &controls)) {
        Ok(scene) => {
            page.scene_camera = (scene.data.camera, scene.data.camera_orbit_speed);
            page.user_camera = None;
            page.scene = scene;
            page.base = data;
            page.controls = controls;
            status(&format!("{title}: running"));
            true
        }
        Err(e) => {
            status(&e.to_string());
            false
        }
    }
}

/// The running page's orbit camera, taken over from the scene's camera at this time on
/// first use (the viewer's `ViewCamera`, shared).
fn with_camera(f: impl FnOnce(&mut ViewCamera)) {
    let Some(page) = CURRENT.with(|c| c.borrow().clone()) else {
        return;
    };
    let mut page = page.borrow_mut();
    let page = &mut *page;
    let cam = page.user_camera.get_or_insert_with(|| {
        let data = &mut page.scene.data;
        (data.camera, data.camera_orbit_speed) = page.scene_camera;
        let base = data.camera_at(page.last_time);
        ViewCamera::from(base, has_floor_below(data, base.target))
    });
    f(cam);
}

/// Orbits the camera by a drag of (`dx`, `dy`) CSS pixels (mouse, touch or pen).
#[wasm_bindgen]
pub fn orbit(dx: f32, dy: f32) {
    with_camera(|c| c.orbit(dx, dy));
}

/// Zooms by `steps` wheel steps (positive: closer).
#[wasm_bindgen]
pub fn zoom(steps: f32) {
    with_camera(|c| c.zoom(steps));
}

/// Gives the camera back to the scene.
#[wasm_bindgen]
pub fn reset_camera() {
    if let Some(page) = CURRENT.with(|c| c.borrow().clone()) {
        page.borrow_mut().user_camera = None;
    }
}

/// Times `n` frames at 30 steps a second from `t`, each until the GPU has finished it
/// (`onSubmittedWorkDone`): "median,p95" in milliseconds.
async fn time_frames(page: &mut Page, t: f32, n: u32) -> Result<String, String> {
    let mut ms = Vec::new();
    for i in 0..n {
        let start = js_sys::Date::now();
        page.frame(t + i as f32 / 30.0, false)?;
        let mut slot: Option<js_sys::Function> = None;
        let promise = js_sys::Promise::new(&mut |resolve, _| slot = Some(resolve));
        let resolve = slot.ok_or("no promise")?;
        page.gpu.queue.on_submitted_work_done(move || {
            resolve.call0(&JsValue::NULL).ok();
        });
        wasm_bindgen_futures::JsFuture::from(promise)
            .await
            .map_err(js_text)?;
        ms.push(js_sys::Date::now() - start);
    }
    ms.sort_by(f64::total_cmp);
    let at = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
    Ok(format!("{:.1},{:.1}", at(0.5), at(0.95)))
}

/// The animation-frame callback, which asks for the next frame itself.
type FrameCallback = Rc<RefCell<Option<Closure<dyn FnMut(f64)>>>>;

/// Runs the scene's time forward with the browser's animation frames.
fn animate(page: Page, start_time: f32) {
    let page = Rc::new(RefCell::new(page));
    CURRENT.with(|c| *c.borrow_mut() = Some(page.clone()));
    let callback: FrameCallback = Rc::new(RefCell::new(None));
    let next = callback.clone();
    let origin = js_sys::Date::now();
    *callback.borrow_mut() = Some(Closure::new(move |_: f64| {
        let t = start_time + ((js_sys::Date::now() - origin) / 1000.0) as f32;
        if let Err(e) = page.borrow_mut().frame(t, true) {
            status(&e);
            return;
        }
        if let (Some(window), Some(cb)) = (web_sys::window(), next.borrow().as_ref()) {
            window
                .request_animation_frame(cb.as_ref().unchecked_ref())
                .ok();
        }
    }));
    if let (Some(window), Some(cb)) = (web_sys::window(), callback.borrow().as_ref()) {
        window
            .request_animation_frame(cb.as_ref().unchecked_ref())
            .ok();
    }
}

/// Reads the target's resolved colour back without blocking: the buffer is mapped
/// asynchronously and the future resolves when the browser has the bytes. Returns a PNG.
async fn read_png(
    gpu: &GpuContext,
    texture: &wgpu::Texture,
    (w, h): (u32, u32),
) -> Result<Vec<u8>, String> {
    let readback = mappa::gpu::Readback::submit(gpu, texture, (0, 0), (w, h));
    let buffer = &readback.buffer;
    let slice = buffer.slice(..);
    let mut resolve_slot: Option<js_sys::Function> = None;
    let promise = js_sys::Promise::new(&mut |resolve, _reject| resolve_slot = Some(resolve));
    let resolve = resolve_slot.ok_or("no promise")?;
    slice.map_async(wgpu::MapMode::Read, move |result| {
        let outcome = match result {
            Ok(()) => JsValue::TRUE,
            Err(e) => JsValue::from_str(&e.to_string()),
        };
        resolve.call1(&JsValue::NULL, &outcome).ok();
    });
    let mapped = wasm_bindgen_futures::JsFuture::from(promise)
        .await
        .map_err(js_text)?;
    if mapped != JsValue::TRUE {
        let reported = gpu.check_validation().err().map(|e| e.to_string());
        return Err(format!(
            "the readback buffer could not be mapped: {}; WebGPU reported: {}",
            js_text(mapped),
            reported.as_deref().unwrap_or("nothing")
        ));
    }
    let data = slice.get_mapped_range().map_err(|e| e.to_string())?;
    let image = readback.image(&data).map_err(|e| e.to_string())?;
    drop(data);
    buffer.unmap();
    let mut png = Vec::new();
    image
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    Ok(png)
}

/// The built-in scenes, for the page's list.
#[wasm_bindgen]
pub fn scene_names() -> Vec<String> {
    mappa::scenes::BUILTIN_SCENES
        .iter()
        .map(|s| s.name.to_string())
        .collect()
}
