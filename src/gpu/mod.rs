//! GPU access: adapter choice, device creation, validation-error capture, offscreen targets,
//! readback and texture uploads.
//!
//! Everything that renders takes a [`GpuContext`]; nothing here knows about scenes.

mod capture;
pub mod layout;
mod mipmaps;
mod quads;
mod srgb_store;
mod target;
mod texture;

pub use capture::{CaptureShape, CaptureTarget};
pub use mipmaps::{MipGenerator, cell_mip_levels, downsample_alpha_weighted};
pub use quads::QuadIndices;
pub use srgb_store::SrgbStore;
pub use target::{
    MSAA_BLANK_ON_GL, OffscreenTarget, Readback, RgbaImage, attachment_view, begin_color_pass,
    capture_texture, depth_view, map_read, msaa_resolves, plain_color_pipeline, plain_pipeline,
    read_buffer, readback_texture, readback_texture_layer, readback_texture_level, staging_copy,
};
pub use texture::{
    GpuCubeTexture, GpuTexture, SamplerOptions, TextureFilter, TextureWrap, array_layers_for_gl,
    generate_mip_chain,
};

use std::sync::{Arc, Mutex};

use crate::error::{Error, Result};

/// The colour format of every offscreen target: 8-bit sRGB, so shaders write linear values
/// and the readback bytes are ready for a PNG.
pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// The depth format of every target.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Environment variable naming the adapter to use (same meaning as `--adapter`).
pub const ADAPTER_ENV: &str = "MAPPA_ADAPTER";

/// A short description of one adapter, as `mappa list --adapters` prints it.
#[derive(Debug, Clone)]
pub struct AdapterSummary {
    /// Adapter name as the driver reports it.
    pub name: String,
    /// Backend (Vulkan, Metal, Dx12, Gl).
    pub backend: wgpu::Backend,
    /// Discrete, integrated, virtual, CPU or other.
    pub device_type: wgpu::DeviceType,
    /// Driver name and version.
    pub driver: String,
}

impl std::fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ({:?}, {:?}, driver: {})",
            self.name, self.backend, self.device_type, self.driver
        )
    }
}

impl From<&wgpu::AdapterInfo> for AdapterSummary {
    fn from(info: &wgpu::AdapterInfo) -> Self {
        let driver = format!("{} {}", info.driver, info.driver_info)
            .trim()
            .to_string();
        AdapterSummary {
            name: info.name.clone(),
            backend: info.backend,
            device_type: info.device_type,
            driver,
        }
    }
}

/// Ranks adapters: real GPUs before software ones, native backends before GL.
#[cfg(not(target_arch = "wasm32"))]
fn adapter_rank(info: &wgpu::AdapterInfo) -> (u8, u8) {
    let kind = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    };
    let backend = match info.backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        _ => 1,
    };
    (kind, backend)
}

#[cfg(not(target_arch = "wasm32"))]
fn new_instance(backends: wgpu::Backends) -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = backends;
    // WGPU_BACKEND and the other wgpu variables still override.
    let mut desc = desc.with_env();
    // Validation layers are not installed on most machines; wgpu's own validation is
    // always on and is what mappa checks.
    desc.flags.remove(wgpu::InstanceFlags::VALIDATION);
    wgpu::Instance::new(desc)
}

#[cfg(not(target_arch = "wasm32"))]
/// Lists every adapter wgpu can see, best first.
pub fn list_adapters() -> Vec<AdapterSummary> {
    enumerate(true)
        .1
        .iter()
        .map(|a| AdapterSummary::from(&a.get_info()))
        .collect()
}

#[cfg(not(target_arch = "wasm32"))]
/// The adapters of the native backends (Vulkan, Metal, DX12), best first, with the instance
/// that owns them. GL adapters come from a second instance, used when `with_gl` is set or
/// when no native adapter exists: initialising GL through EGL is slow and prints warnings
/// on headless machines, so it is only the fallback.
fn enumerate(with_gl: bool) -> (wgpu::Instance, Vec<wgpu::Adapter>) {
    let native = new_instance(wgpu::Backends::PRIMARY);
    let mut adapters = pollster::block_on(native.enumerate_adapters(wgpu::Backends::all()));
    let instance = if with_gl || adapters.is_empty() {
        let gl = new_instance(wgpu::Backends::SECONDARY);
        let gl_adapters = pollster::block_on(gl.enumerate_adapters(wgpu::Backends::all()));
        if adapters.is_empty() {
            adapters = gl_adapters;
            gl
        } else {
            // Listing only: the GL adapters are shown but the native instance is kept.
            adapters.extend(gl_adapters);
            native
        }
    } else {
        native
    };
    adapters.sort_by_key(|a| adapter_rank(&a.get_info()));
    (instance, adapters)
}

/// The device, queue and the errors wgpu reported on them.
///
/// Cloning is cheap (the wgpu handles are reference counted) and clones share the error log.
#[derive(Clone)]
pub struct GpuContext {
    /// The wgpu instance the adapter came from (needed to create window surfaces).
    pub instance: wgpu::Instance,
    /// The chosen adapter.
    pub adapter: wgpu::Adapter,
    /// The logical device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    errors: Arc<Mutex<Vec<String>>>,
}

impl std::fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuContext")
            .field("adapter", &self.summary().to_string())
            .finish()
    }
}

impl GpuContext {
    #[cfg(not(target_arch = "wasm32"))]
    /// Opens a device. `wanted` (or, when `None`, the `MAPPA_ADAPTER` variable) selects an
    /// adapter by case-insensitive substring of its name or backend; otherwise the best one
    /// is taken: a hardware GPU when present, a software rasteriser (lavapipe) otherwise.
    pub fn new(wanted: Option<&str>) -> Result<Self> {
        let env_choice = std::env::var(ADAPTER_ENV).ok().filter(|s| !s.is_empty());
        let wanted = wanted.map(str::to_string).or(env_choice);
        let wants_gl = wanted.as_deref().is_some_and(|w| {
            let w = w.to_lowercase();
            w == "gl" || w == "opengl" || w == "gles"
        });
        let (instance, mut adapters) = if wants_gl {
            let gl = new_instance(wgpu::Backends::SECONDARY);
            let adapters = pollster::block_on(gl.enumerate_adapters(wgpu::Backends::all()));
            (gl, adapters)
        } else {
            enumerate(false)
        };
        if adapters.is_empty() {
            return Err(Error::NoAdapter {
                details: "wgpu enumerated no adapters on any backend".into(),
            });
        }
        let adapter = match &wanted {
            Some(name) => {
                let needle = name.to_lowercase();
                let found = adapters.iter().position(|a| {
                    let info = a.get_info();
                    info.name.to_lowercase().contains(&needle)
                        || format!("{:?}", info.backend).to_lowercase() == needle
                });
                match found {
                    Some(i) => adapters.swap_remove(i),
                    None => {
                        let available = adapters
                            .iter()
                            .map(|a| AdapterSummary::from(&a.get_info()).to_string())
                            .collect::<Vec<_>>()
                            .join("; ");
                        return Err(Error::AdapterNotFound {
                            wanted: name.clone(),
                            available,
                        });
                    }
                }
            }
            None => adapters.remove(0),
        };
        Self::from_adapter(instance, adapter)
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn from_adapter(instance: wgpu::Instance, adapter: wgpu::Adapter) -> Result<Self> {
        pollster::block_on(Self::from_adapter_async(instance, adapter))
    }

    /// Opens a device in the browser: WebGPU's adapter (`navigator.gpu`), asked for
    /// without blocking. Fails when the browser has no WebGPU.
    #[cfg(target_arch = "wasm32")]
    pub async fn new_web() -> Result<Self> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::BROWSER_WEBGPU;
        let instance = wgpu::Instance::new(desc);
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions::default())
            .await
            .map_err(|e| Error::NoAdapter {
                details: format!("the browser gave no WebGPU adapter: {e}"),
            })?;
        Self::from_adapter_async(instance, adapter).await
    }

    /// The device and queue of `adapter`, with the features and limits mappa uses.
    async fn from_adapter_async(instance: wgpu::Instance, adapter: wgpu::Adapter) -> Result<Self> {
        let adapter_limits = adapter.limits();
        let mut features = wgpu::Features::empty();
        for wanted in [
            wgpu::Features::TIMESTAMP_QUERY,
            wgpu::Features::FLOAT32_FILTERABLE,
        ] {
            if adapter.features().contains(wanted) {
                features |= wanted;
            }
        }
        let limits = wgpu::Limits {
            max_texture_dimension_2d: adapter_limits.max_texture_dimension_2d,
            max_buffer_size: adapter_limits.max_buffer_size,
            max_storage_buffer_binding_size: adapter_limits.max_storage_buffer_binding_size,
            ..wgpu::Limits::default()
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("mappa device"),
                required_features: features,
                required_limits: limits,
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| Error::Device(e.to_string()))?;
        let errors = Arc::new(Mutex::new(Vec::new()));
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut log) = sink.lock() {
                log.push(e.to_string());
            }
        }));
        Ok(GpuContext {
            instance,
            adapter,
            device,
            queue,
            errors,
        })
    }

    /// The adapter in use.
    pub fn summary(&self) -> AdapterSummary {
        AdapterSummary::from(&self.adapter.get_info())
    }

    /// Waits for all submitted work to finish.
    pub fn wait_idle(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| Error::Device(e.to_string()))
    }

    /// Returns an error holding every validation error wgpu reported since the last call.
    pub fn check_validation(&self) -> Result<()> {
        let errors = match self.errors.lock() {
            Ok(mut log) => std::mem::take(&mut *log),
            Err(_) => Vec::new(),
        };
        if errors.is_empty() {
            Ok(())
        } else {
            Err(Error::Validation(errors.join("\n")))
        }
    }

    /// Largest 2D texture side this device accepts.
    pub fn max_texture_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }
}

/// A pipeline looked up at draw time that the renderer's prepare step must have built. A
/// missing one is a bug (the draw would silently leave geometry out): a debug build stops
/// on it (every GPU test draws through these lookups), a release build logs it and skips
/// the draw.
pub fn prepared<'a, T>(pipeline: Option<&'a T>, what: &str) -> Option<&'a T> {
    debug_assert!(
        pipeline.is_some(),
        "no {what} pipeline was prepared for this draw"
    );
    if pipeline.is_none() {
        log::error!("no {what} pipeline was prepared for this draw; it is skipped");
    }
    pipeline
}

/// The depth state of a pipeline drawing over the frame's depth buffer ([`DEPTH_FORMAT`]):
/// written or not, compared with `compare` (`Always` declares the attachment and ignores it).
pub fn depth_state(write: bool, compare: wgpu::CompareFunction) -> Option<wgpu::DepthStencilState> {
    Some(wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(write),
        depth_compare: Some(compare),
        stencil: Default::default(),
        bias: Default::default(),
    })
}

/// Multisampling with `samples` samples a pixel (1: none).
pub fn multisample(samples: u32) -> wgpu::MultisampleState {
    wgpu::MultisampleState {
        count: samples,
        ..Default::default()
    }
}

/// Pipelines with no vertex buffers that draw over the frame, its depth neither tested
/// nor written (the skybox, sprites, the lens flare, the shadow-map view): one shader's
/// entry points, one colour target, triangles seen from both sides; one pipeline per
/// target kind (colour format, samples a pixel), built by [`OverFramePipelines::prepare`].
pub struct OverFramePipelines {
    label: &'static str,
    layout: Option<wgpu::PipelineLayout>,
    shader: wgpu::ShaderModule,
    entry_points: (&'static str, &'static str),
    blend: Option<wgpu::BlendState>,
    built: std::collections::HashMap<(wgpu::TextureFormat, u32), wgpu::RenderPipeline>,
}

impl OverFramePipelines {
    /// The pipelines of `shader`'s `entry_points` (vertex, fragment) under `layout`
    /// (`None`: derived from the shader), their colour blended by `blend` (`None`:
    /// replaced), labelled `label`.
    pub fn new(
        label: &'static str,
        layout: Option<wgpu::PipelineLayout>,
        shader: wgpu::ShaderModule,
        entry_points: (&'static str, &'static str),
        blend: Option<wgpu::BlendState>,
    ) -> Self {
        OverFramePipelines {
            label,
            layout,
            shader,
            entry_points,
            blend,
            built: std::collections::HashMap::new(),
        }
    }

    /// Builds (once) the pipeline for a target of `format` with `samples` samples a pixel.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        (format, samples): (wgpu::TextureFormat, u32),
    ) {
        let OverFramePipelines {
            label,
            layout,
            shader,
            entry_points: (vs, fs),
            blend,
            built,
        } = self;
        built.entry((format, samples)).or_insert_with(|| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: layout.as_ref(),
                vertex: wgpu::VertexState {
                    module: shader,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: depth_state(false, wgpu::CompareFunction::Always),
                multisample: multisample(samples),
                fragment: Some(wgpu::FragmentState {
                    module: shader,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: *blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        });
    }

    /// The pipeline for a target kind, which [`OverFramePipelines::prepare`] must have
    /// built ([`prepared`]).
    pub fn get(&self, target: (wgpu::TextureFormat, u32)) -> Option<&wgpu::RenderPipeline> {
        prepared(self.built.get(&target), self.label)
    }
}
