//! CPU-side assets: meshes, images, their loaders and procedural generators.
//!
//! Nothing here touches the GPU; [`crate::render`] uploads what this module produces.

mod image;
mod loaders;
mod mesh;
pub mod procedural;
mod source;

pub use image::{ColorSpace, Image, MAX_IMAGE_SIDE, Pixels, linear_to_srgb, srgb_to_linear};
pub use loaders::{LoadedModel, load_gltf, load_obj};
pub use mesh::{Mesh, MeshError, Vertex};
pub use source::{AssetRoot, MAX_ASSET_BYTES, escape_for_message, read_regular_file};
