//! CPU-side assets: meshes, images, their loaders and procedural generators.
//!
//! Nothing here touches the GPU; [`crate::render`] uploads what this module produces.

mod gltf_file;
mod image;
mod loaders;
mod mesh;
mod model;
pub mod procedural;
mod source;

use std::path::Path;

use crate::error::{Error, Result};

pub use gltf_file::{SUPPORTED_EXTENSIONS, load_gltf, load_gltf_within};
pub use image::{
    ColorSpace, Image, ImageHeader, MAX_DECODE_BYTES, MAX_IMAGE_SIDE, Pixels, linear_to_srgb,
    srgb_to_linear,
};
pub use loaders::{LoadLimits, load_obj, load_obj_model, load_obj_within};
pub use mesh::{Mesh, MeshError, MeshSize, Vertex, VertexExtra};
pub use model::{
    AlphaMode, LoadedModel, ModelCamera, ModelMaterial, ModelPart, ModelTexture, UvTransform,
};
pub use source::{AssetRoot, MAX_ASSET_BYTES, escape_for_message, read_regular_file};

/// Runs a third-party parser so that a panic inside it (a bug its input can trigger) becomes
/// an error naming the file instead of unwinding into mappa's caller.
pub(crate) fn guard_parser<T>(
    name: &Path,
    what: &str,
    parse: impl FnOnce() -> Result<T>,
) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(parse)).unwrap_or_else(|_| {
        Err(Error::asset(
            name,
            format!("the {what} parser failed on this file (it is malformed)"),
        ))
    })
}
