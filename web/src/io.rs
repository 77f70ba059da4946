//! The page's edges with the browser: fetching files from its server, reading pixels back
//! without blocking, and reports to a test's server.

use base64::Engine as _;
use mappa::gpu::GpuContext;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

pub fn js_text(v: JsValue) -> String {
    v.as_string().unwrap_or_else(|| format!("{v:?}"))
}

pub fn element(id: &str) -> Option<web_sys::Element> {
    web_sys::window()?.document()?.get_element_by_id(id)
}

/// Shows `text` in the page's status line (and the console).
pub fn status(text: &str) {
    web_sys::console::log_1(&text.into());
    if let Some(e) = element("status") {
        e.set_text_content(Some(text));
    }
}

/// Milliseconds since the page started (`performance.now()`), or since 1970 without it.
pub fn now_ms() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map_or_else(js_sys::Date::now, |p| p.now())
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
pub async fn fetch_bytes(window: &web_sys::Window, url: &str) -> Result<Vec<u8>, String> {
    let response = fetch(window, url).await?;
    let buffer = wasm_bindgen_futures::JsFuture::from(response.array_buffer().map_err(js_text)?)
        .await
        .map_err(js_text)?;
    Ok(js_sys::Uint8Array::new(&buffer).to_vec())
}

/// The text at `url`.
pub async fn fetch_text(window: &web_sys::Window, url: &str) -> Result<String, String> {
    let response = fetch(window, url).await?;
    let text = wasm_bindgen_futures::JsFuture::from(response.text().map_err(js_text)?)
        .await
        .map_err(js_text)?;
    text.as_string().ok_or_else(|| format!("{url}: not text"))
}

/// A promise and the function that resolves it.
fn promise() -> Result<(js_sys::Promise, js_sys::Function), String> {
    let mut slot: Option<js_sys::Function> = None;
    let promise = js_sys::Promise::new(&mut |resolve, _| slot = Some(resolve));
    Ok((promise, slot.ok_or("no promise")?))
}

/// Waits until the GPU has finished the work submitted so far.
pub async fn work_done(gpu: &GpuContext) -> Result<(), String> {
    let (promise, resolve) = promise()?;
    gpu.queue.on_submitted_work_done(move || {
        resolve.call0(&JsValue::NULL).ok();
    });
    wasm_bindgen_futures::JsFuture::from(promise)
        .await
        .map(|_| ())
        .map_err(js_text)
}

/// Reads a readback's pixels without blocking: the buffer is mapped asynchronously and
/// the future resolves when the browser has the bytes. `bgra`: the texture's bytes are
/// blue, green, red, alpha (a canvas's preferred format on many systems).
pub async fn read_image(
    gpu: &GpuContext,
    readback: mappa::gpu::Readback,
    bgra: bool,
) -> Result<mappa::gpu::RgbaImage, String> {
    let bytes = map_buffer(gpu, &readback.buffer).await?;
    let mut image = readback.image(&bytes).map_err(|e| e.to_string())?;
    if bgra {
        for p in image.pixels_mut() {
            p.0.swap(0, 2);
        }
    }
    Ok(image)
}

/// The bytes of a `MAP_READ` buffer whose copies were submitted, mapped without blocking.
pub async fn map_buffer(gpu: &GpuContext, buffer: &wgpu::Buffer) -> Result<Vec<u8>, String> {
    let slice = buffer.slice(..);
    let (promise, resolve) = promise()?;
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
    let bytes = slice
        .get_mapped_range()
        .map_err(|e| e.to_string())?
        .to_vec();
    buffer.unmap();
    Ok(bytes)
}

/// `image` as a PNG data URL.
pub fn png_data_url(image: &mappa::gpu::RgbaImage) -> Result<String, String> {
    let mut png = Vec::new();
    image
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    Ok(format!(
        "data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(png)
    ))
}

/// Hands `body` to the page's `window.mappaReport(kind, body)`, which a test's page
/// (`&report`) defines to post it to the server; without it, nothing happens.
pub fn report(kind: &str, body: &str) {
    let Some(window) = web_sys::window() else {
        return;
    };
    let Ok(f) = js_sys::Reflect::get(&window, &"mappaReport".into()) else {
        return;
    };
    if let Some(f) = f.dyn_ref::<js_sys::Function>() {
        f.call2(&JsValue::NULL, &kind.into(), &body.into()).ok();
    }
}
