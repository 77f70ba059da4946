//! # mappa
//!
//! A real-time renderer (wgpu) that implements the techniques of a computer-graphics lecture
//! on textures, each with a pure-Rust CPU reference of its formula, a WGSL twin, and tests
//! that hold the two against each other.
//!
//! ## Data flow
//! scene file (TOML, [`scene`]) → assets (CPU meshes and images, [`assets`]) → GPU objects
//! ([`render::GpuScene`]) → a [`frame::FrameContext`] each technique reads → passes in
//! [`render::FRAME_ORDER`] → a target
//! ([`gpu::OffscreenTarget`] or a window) → PNG.
//!
//! ## Techniques
//! [`techniques::registry::REGISTRY`] lists every technique once (its docs/techniques.md
//! section, formula, built-in scenes and the switch that turns it off); `mappa list` prints
//! it. Each lives in its folder under `techniques`, with its WGSL beside its Rust. Captures
//! (probes, mirrors, impostors) hand the core [`frame::CaptureJob`]s; everything plugs into
//! a stage of [`frame::FrameStage`].
//!
//! ## Example
//! ```no_run
//! let gpu = mappa::gpu::GpuContext::new(None)?;
//! let mut renderer = mappa::render::Renderer::new(&gpu)?;
//! let data = mappa::scenes::load_builtin("basics")?;
//! let mut scene = renderer.prepare(data)?;
//! let image = renderer.render_image(&mut scene, 0.0, 640, 384, true)?;
//! mappa::output::write_png_atomic(&image, std::path::Path::new("basics.png"))?;
//! # Ok::<(), mappa::Error>(())
//! ```

pub mod assets;
#[cfg(not(target_arch = "wasm32"))]
pub mod bench;
pub mod error;
pub mod explain;
pub mod frame;
pub mod gallery;
pub mod gpu;
pub mod math;
pub mod mathml;
pub mod output;
pub mod render;
pub mod scene;
pub mod scenes;
pub mod shaders;
pub mod techniques;
pub mod viewer;

pub use error::{Error, Result};
