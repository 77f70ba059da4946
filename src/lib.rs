//! # mappa
//!
//! A real-time renderer (wgpu) that implements the techniques of a computer-graphics lecture
//! on textures, each with a pure-Rust CPU reference of its formula, a WGSL twin, and tests
//! that hold the two against each other.
//!
//! ## Data flow
//! scene file (TOML, [`scene`]) → assets (CPU meshes and images, [`assets`]) → GPU objects
//! ([`render::GpuScene`]) → passes in [`render::FRAME_ORDER`] → a target
//! ([`gpu::OffscreenTarget`] or a window) → PNG.
//!
//! ## Technique index
//! | docs/techniques.md | technique | module |
//! |---|---|---|
//! | conventions | camera, Blinn-Phong lighting | [`math`], `render/lit.wgsl` |
//! | 2a, 2b | sphere, matcap and cube environment mapping | [`techniques::environment`] |
//! | 2c | dynamic cube maps | [`techniques::dynamic_cube`] |
//! | 2d | planar mirrors | [`techniques::mirror`] |
//! | 3 | skybox | [`techniques::skybox`] |
//! | 1 | texture splatting | [`techniques::splatting`] |
//! | 4, 5, 6 | bump, normal and displacement mapping | [`techniques::bump`], [`techniques::normal_map`], [`techniques::displacement`] |
//! | 7 | billboards and sprites | [`techniques::billboard`] |
//! | 8 | impostors | [`techniques::impostor`] |
//! | 9 | lens flares | [`techniques::lens_flare`] |
//! | 10 | particle systems | [`techniques::particles`] |
//!
//! Every technique plugs into a stage of [`render::FrameStage`].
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
pub mod bench;
pub mod error;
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
