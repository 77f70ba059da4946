//! mappa in the browser: the library's `Renderer`, built-in scenes, techniques and WGSL,
//! unchanged, drawing into a canvas through WebGPU, with the viewer's panel and view area
//! (`viewer::panel`, `viewer::views`: technique switches and parameters, debug views, the
//! split view) and its orbit camera (`viewer::session::ViewCamera`) and key table.
//!
//! What the browser lacks is handled here, at the edge: the device is opened
//! asynchronously (`GpuContext::new_web`), frames are driven by `requestAnimationFrame`,
//! pixels are read back with an asynchronous map (no blocking wait on the main thread), and
//! a user's scene comes with its files from a picker, a drop or a URL (`AssetRoot::Files`).
//! The page's listeners hand pointer, wheel and key events to egui ([`pointer_move`],
//! [`pointer_button`], [`wheel`], [`key`]), as `mappa view`'s window does with winit's.
//!
//! The page reads its URL: `?scene=NAME` (a built-in scene), `&src=URL` (a scene file from
//! the page's own server), `&time=T` (seconds; otherwise the scene's preview time, then
//! running), `&paused` (time held at `time`), `&size=WxH` (default 800x600), `&off=ID,ID`
//! (technique switches off), `&orbit=DX,DY` (a camera drag before the first frame). Tests
//! add `&still` (one frame at `time`, without the panel, rendered offscreen and handed back
//! as a PNG data URL in `#pixels`), `&frames=N` (time N frames) and `&report` (the page
//! posts its results, and on a live page its canvas and layout every second, to its
//! server).
//! Without `navigator.gpu` the page says so and names browsers that have WebGPU; a lost
//! device is reported in the status line.

mod io;
mod page;

use std::cell::{Cell, RefCell};
use std::rc::Rc;

use mappa::gpu::{GpuContext, Readback};
use mappa::render::Renderer;
use mappa::viewer::controls::{Controls, switch};
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

use io::{element, js_text, report, status};
use page::{Clock, Page, PageUi};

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
    /// Hold the time at `time`.
    paused: bool,
    /// Post results (and a live page's canvas) to the page's server.
    report: bool,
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
        paused: params.has("paused"),
        report: params.has("report"),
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

/// The still mode's frames (view and panel): plain bytes, as the canvas holds them.
const STILL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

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
        let text = format!("the WebGPU device was lost ({reason:?}): {message}");
        status(&text);
        report("error", &text);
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
    let base = match &opts.src {
        Some(src) => {
            let text = io::fetch_text(&window, src).await?;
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
    let time = opts.time.unwrap_or(base.preview_time);
    // A live page draws into the canvas; a still one into a texture it reads back.
    let surface = match opts.still {
        true => None,
        false => Some(canvas_surface(&gpu, canvas, (w, h), opts.report)?),
    };
    let format = surface.as_ref().map_or(STILL_FORMAT, |s| s.format);
    // The panel: on a live page, with its font (`panel.ttf`, which scripts/web ships).
    let ui = match !opts.still {
        true => match io::fetch_bytes(&window, "panel.ttf").await {
            Ok(font) => Some(PageUi::new(&gpu, format, font)),
            Err(e) => {
                status(&format!("no panel: {e}"));
                None
            }
        },
        false => None,
    };
    let renderer = Renderer::new(&gpu).map_err(|e| e.to_string())?;
    let clock = Clock::new(time, opts.still || opts.paused);
    let mut page = Page::new(gpu, renderer, format, (w, h), base, controls, clock, ui);
    if let Some((dx, dy)) = opts.orbit {
        page.orbit(dx, dy);
    }
    let started = io::now_ms();
    let Some(surface) = surface else {
        return still(page, &opts, started).await;
    };
    status(&format!("{}: running", page.base.title));
    animate(page, surface, opts.report);
    Ok(())
}

/// The canvas as a surface the page draws into, and its format.
struct CanvasSurface {
    surface: wgpu::Surface<'static>,
    format: wgpu::TextureFormat,
    /// Whether frames can be copied out (for a test's report).
    copyable: bool,
}

/// The canvas configured for drawing, and for copying out when `copyable` (WebGPU's canvas
/// takes any texture usage; wgpu's web backend advertises only drawing).
fn canvas_surface(
    gpu: &GpuContext,
    canvas: web_sys::HtmlCanvasElement,
    (w, h): (u32, u32),
    copyable: bool,
) -> Result<CanvasSurface, String> {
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
    let mut usage = wgpu::TextureUsages::RENDER_ATTACHMENT;
    if copyable {
        usage |= wgpu::TextureUsages::COPY_SRC;
    }
    surface.configure(
        &gpu.device,
        &wgpu::SurfaceConfiguration {
            usage,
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
    Ok(CanvasSurface {
        surface,
        format,
        copyable,
    })
}

/// A texture the still mode draws a frame into and reads back.
fn still_texture(gpu: &GpuContext, (w, h): (u32, u32)) -> wgpu::Texture {
    gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("still frame"),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: STILL_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

/// The still mode: one frame at the given time, its view's image read back and handed
/// over as a PNG data URL.
async fn still(mut page: Page, opts: &PageOptions, started: f64) -> Result<(), String> {
    let size = page.size;
    let texture = still_texture(&page.gpu, size);
    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
    page.frame(&view)?;
    let first = io::now_ms() - started;
    if let Some(e) = element("pixels") {
        e.set_attribute("data-first-frame-ms", &format!("{first:.0}"))
            .ok();
    }
    let target = page.views.sides[0]
        .target()
        .ok_or("the view drew nothing")?;
    let readback = Readback::submit(&page.gpu, &target.color, (0, 0), size);
    let image = io::read_image(&page.gpu, readback, false).await?;
    let url = io::png_data_url(&image)?;
    if opts.frames > 0 {
        let times = time_frames(&mut page, opts.frames).await?;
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
    status(&format!(
        "{}: one frame at t = {} s",
        page.base.title,
        page.clock.now()
    ));
    Ok(())
}

/// Times `n` frames at 30 steps a second from the page's time, each until the GPU has
/// finished it (`onSubmittedWorkDone`): "median,p95" in milliseconds.
async fn time_frames(page: &mut Page, n: u32) -> Result<String, String> {
    let t = page.clock.now();
    let mut ms = Vec::new();
    for i in 0..n {
        let start = io::now_ms();
        page.render_only(t + i as f32 / 30.0)?;
        io::work_done(&page.gpu).await?;
        ms.push(io::now_ms() - start);
    }
    ms.sort_by(f64::total_cmp);
    let at = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
    Ok(format!("{:.1},{:.1}", at(0.5), at(0.95)))
}

/// The scene among `files` (the first `.toml`, else the first glTF or OBJ file, opened as
/// `mappa render model.glb` opens it), its asset paths resolving only among the same files.
/// An error reads as the command line's: `file:line:column: what was expected`.
fn scene_from_files(files: Vec<(String, Vec<u8>)>) -> Result<mappa::scene::SceneData, String> {
    let root = mappa::assets::AssetRoot::Files(std::sync::Arc::new(files.clone()));
    if !files.iter().any(|(n, _)| n.ends_with(".toml"))
        && let Some((name, bytes)) = files
            .iter()
            .find(|(n, _)| mappa::scene::is_model_file(std::path::Path::new(n)))
    {
        return mappa::scene::load_model_bytes(bytes, &root, name, None).map_err(|e| e.to_string());
    }
    let (name, bytes) = files
        .iter()
        .find(|(n, _)| n.ends_with(".toml"))
        .ok_or("none of the files is a scene (.toml) or a model (.gltf, .glb, .obj)")?;
    let text = std::str::from_utf8(bytes).map_err(|e| format!("{name}: not UTF-8 text: {e}"))?;
    let name = std::path::PathBuf::from(name);
    mappa::scene::load_scene_str(text, &name, &root).map_err(|e| e.to_string())
}

thread_local! {
    /// The running page, for the listeners and the file picker.
    static CURRENT: RefCell<Option<Rc<RefCell<Page>>>> = const { RefCell::new(None) };
}

/// Runs `f` on the running page, if there is one (and it is not drawing).
pub(crate) fn with_page<R>(f: impl FnOnce(&mut Page) -> R) -> Option<R> {
    let page = CURRENT.with(|c| c.borrow().clone())?;
    let mut page = page.try_borrow_mut().ok()?;
    Some(f(&mut page))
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
    let opened = scene_from_files(files).and_then(|data| {
        let title = data.title.clone();
        with_page(|page| page.open(data))
            .ok_or("the page is not running a scene yet")?
            .map(|()| title)
    });
    match opened {
        Ok(title) => {
            with_page(|p| p.say(&format!("{title}: running"), false));
            true
        }
        Err(e) => {
            if with_page(|p| p.say(&e, true)).is_none() {
                status(&e);
            }
            false
        }
    }
}

/// The modifier keys from the listeners' bits: 1 Shift, 2 Ctrl, 4 Alt, 8 Meta.
fn modifiers(bits: u8) -> egui::Modifiers {
    egui::Modifiers {
        shift: bits & 1 != 0,
        ctrl: bits & 2 != 0,
        alt: bits & 4 != 0,
        mac_cmd: false,
        command: bits & 2 != 0,
    }
}

/// Queues an input event for the panel's next frame.
fn queue(event: egui::Event) {
    with_page(|p| {
        if let Some(ui) = &mut p.ui {
            ui.events.push(event);
        }
    });
}

/// The pointer (mouse, finger or pen) moved to (`x`, `y`) canvas pixels.
#[wasm_bindgen]
pub fn pointer_move(x: f32, y: f32) {
    queue(egui::Event::PointerMoved(egui::pos2(x, y)));
}

/// A pointer button (`button` as the DOM numbers it: 0 primary, 1 middle, 2 secondary)
/// went down or up at (`x`, `y`).
#[wasm_bindgen]
pub fn pointer_button(x: f32, y: f32, button: u8, pressed: bool, mods: u8) {
    let button = match button {
        1 => egui::PointerButton::Middle,
        2 => egui::PointerButton::Secondary,
        _ => egui::PointerButton::Primary,
    };
    queue(egui::Event::PointerButton {
        pos: egui::pos2(x, y),
        button,
        pressed,
        modifiers: modifiers(mods),
    });
}

/// The pointer left the canvas.
#[wasm_bindgen]
pub fn pointer_leave() {
    queue(egui::Event::PointerGone);
}

/// The wheel turned by (`dx`, `dy`) in the DOM's unit `mode` (0 pixels, 1 lines, 2 pages)
/// and direction (positive: scrolling down); egui takes it as the content's movement.
#[wasm_bindgen]
pub fn wheel(dx: f32, dy: f32, mode: u32, mods: u8) {
    let unit = match mode {
        1 => egui::MouseWheelUnit::Line,
        2 => egui::MouseWheelUnit::Page,
        _ => egui::MouseWheelUnit::Point,
    };
    queue(egui::Event::MouseWheel {
        unit,
        delta: egui::vec2(-dx, -dy),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Unknown,
        modifiers: modifiers(mods),
    });
}

/// A key went down or up: `code` is its `KeyboardEvent.code` (the physical key, for the
/// shortcuts), `name` its `KeyboardEvent.key` (for the panel). Returns whether the page
/// took it (the listener then keeps the browser's own action from it).
#[wasm_bindgen]
pub fn key(code: String, name: String, pressed: bool, repeat: bool, mods: u8) -> bool {
    with_page(|p| {
        let panel_has_keyboard =
            p.ui.as_ref()
                .is_some_and(|u| u.ctx.egui_wants_keyboard_input());
        if let (Some(ui), Some(k)) = (&mut p.ui, egui::Key::from_name(&name)) {
            ui.events.push(egui::Event::Key {
                key: k,
                physical_key: egui::Key::from_name(code.trim_start_matches("Key")),
                pressed,
                repeat,
                modifiers: modifiers(mods),
            });
        }
        if !pressed || mods & 0b1110 != 0 {
            return panel_has_keyboard;
        }
        let known = mappa::viewer::session::KEYS.iter().any(|(c, _)| *c == code);
        p.shortcut(&code, repeat, panel_has_keyboard);
        panel_has_keyboard || known
    })
    .unwrap_or(false)
}

/// The built-in scenes, for the page's list.
#[wasm_bindgen]
pub fn scene_names() -> Vec<String> {
    mappa::scenes::BUILTIN_SCENES
        .iter()
        .map(|s| s.name.to_string())
        .collect()
}

/// The animation-frame callback, which asks for the next frame itself.
type FrameCallback = Rc<RefCell<Option<Closure<dyn FnMut(f64)>>>>;

/// How often a live page reports its canvas to a test (`&report`), in milliseconds.
const REPORT_EVERY_MS: f64 = 1000.0;

/// Draws a frame into the canvas at each of the browser's animation frames; with
/// `report`, hands the canvas's pixels and the layout to the test's server every second.
fn animate(page: Page, canvas: CanvasSurface, report_frames: bool) {
    let page = Rc::new(RefCell::new(page));
    CURRENT.with(|c| *c.borrow_mut() = Some(page.clone()));
    let callback: FrameCallback = Rc::new(RefCell::new(None));
    let next = callback.clone();
    let in_flight = Rc::new(Cell::new(false));
    let mut last_report = f64::NEG_INFINITY;
    let bgra = matches!(canvas.format, wgpu::TextureFormat::Bgra8Unorm);
    *callback.borrow_mut() = Some(Closure::new(move |_: f64| {
        let outcome = (|| -> Result<(), String> {
            let mut page = page.borrow_mut();
            let frame = match canvas.surface.get_current_texture() {
                wgpu::CurrentSurfaceTexture::Success(f)
                | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
                other => return Err(format!("the canvas gave no frame: {other:?}")),
            };
            let view = frame.texture.create_view(&wgpu::TextureViewDescriptor {
                label: Some("canvas view"),
                ..Default::default()
            });
            page.frame(&view)?;
            let now = io::now_ms();
            if report_frames
                && canvas.copyable
                && !in_flight.get()
                && now - last_report > REPORT_EVERY_MS
            {
                last_report = now;
                in_flight.set(true);
                // The canvas's own texture, copied before it is presented.
                let readback = Readback::submit(&page.gpu, &frame.texture, (0, 0), page.size);
                let line = format!("canvas={} {}", canvas_place(), page.layout_line());
                let (gpu, done) = (page.gpu.clone(), in_flight.clone());
                wasm_bindgen_futures::spawn_local(async move {
                    match io::read_image(&gpu, readback, bgra)
                        .await
                        .and_then(|image| io::png_data_url(&image))
                    {
                        Ok(url) => report("live", &format!("{line}\n{url}")),
                        Err(e) => report("error", &e),
                    }
                    done.set(false);
                });
            }
            page.gpu.queue.present(frame);
            Ok(())
        })();
        if let Err(e) = outcome {
            with_page(|p| p.say(&e, true));
            report("error", &e);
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

/// The canvas's top-left corner in the page's CSS pixels, as `x,y`.
fn canvas_place() -> String {
    element("view").map_or_else(
        || "?".into(),
        |e| {
            let r = e.get_bounding_client_rect();
            format!("{:.0},{:.0}", r.left(), r.top())
        },
    )
}
