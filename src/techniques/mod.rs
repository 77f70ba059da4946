//! The lecture's techniques, one folder each with its WGSL beside its Rust.
//!
//! Each module states its formula and limits, holds the CPU reference, and plugs into a
//! [`crate::frame::FrameStage`]. [`registry::REGISTRY`] lists them all.

pub mod billboard;
pub mod bump;
pub mod displacement;
pub mod dynamic_cube;
pub mod environment;
pub mod impostor;
pub mod lens_flare;
pub mod mirror;
pub mod normal_map;
pub mod parallax;
pub mod particles;
pub mod pbr;
pub mod registry;
pub mod shadows;
pub mod skybox;
pub mod splatting;
pub mod tonemap;
