//! The shadow-map debug view: the first casting light's depth maps drawn over the frame,
//! as the light sees the scene. One square tile per map, laid out by [`map_view_grid`]
//! (a directional light's cascades in order, a spot light's one map, a point light's six
//! faces in [`crate::techniques::environment::CubeFace`] order), each texel's depth as
//! grey: 0 (black) at the light, 1 (white) where nothing was drawn; a spot or point map's
//! view depth over its far distance (`super::ShadowView::shown_depth`), since its stored
//! perspective depth crowds near 1. The depth is found by bisection from comparisons
//! ([`stored_depth_by_bisection`]), since the maps are only ever compared. WGSL twin:
//! `shadow_map_view.wgsl`.

use glam::{UVec2, Vec2};

use crate::error::Result;
use crate::frame::stage::{
    SceneInputs, StageParticipant, StagePass, StagePlace, StageSetup, StageTarget,
};
use crate::frame::{DebugView, FrameContext, FrameStage};
use crate::gpu::{GpuContext, OverFramePipelines};
use crate::shaders;

/// Bisection steps of what the view shows of a texel (`MAP_VIEW_STEPS` in the WGSL): 2^−12,
/// finer than its 8-bit grey.
pub const MAP_VIEW_STEPS: u32 = 12;

/// Bisection steps of a texel's stored depth where it is reported as a number (`mappa
/// explain`; `STORED_DEPTH_STEPS` in the WGSL): 2^−24, a float's precision near 1, where a
/// perspective map's depths crowd.
pub const STORED_DEPTH_STEPS: u32 = 24;

/// Columns and rows of the tiles of `layers` maps (1–6): one row of up to three tiles,
/// four as 2 × 2, five and six as 3 × 2.
pub fn map_view_grid(layers: u32) -> UVec2 {
    const COLUMNS: [u32; 6] = [1, 2, 3, 2, 3, 3];
    let c = COLUMNS[layers.clamp(1, 6) as usize - 1];
    UVec2::new(c, layers.div_ceil(c))
}

/// The side of the tiles in pixels and the top-left corner of the first, on a target of
/// `size` pixels: the largest square tiles the grid allows, the grid centred.
pub fn map_view_layout(size: Vec2, layers: u32) -> (f32, Vec2) {
    let grid = map_view_grid(layers).as_vec2();
    let side = (size / grid).min_element().floor();
    (side, (0.5 * (size - side * grid)).floor())
}

/// The map (0-based among the light's `layers`) and the 0..1 coordinates in it (v down)
/// that pixel position `pixel` (a pixel's centre is at +0.5) shows; `None` off the tiles.
pub fn map_view_tile(pixel: Vec2, size: Vec2, layers: u32) -> Option<(u32, Vec2)> {
    let grid = map_view_grid(layers);
    let (side, origin) = map_view_layout(size, layers);
    let at = (pixel - origin) / side;
    if at.min_element() < 0.0 {
        return None;
    }
    let cell = at.floor().as_uvec2();
    let k = cell.y * grid.x + cell.x;
    (cell.x < grid.x && cell.y < grid.y && k < layers).then(|| (k, at - at.floor()))
}

/// The pixel that shows map `k`'s coordinates `uv`: [`map_view_tile`]'s inverse.
pub fn map_view_pixel(k: u32, uv: Vec2, size: Vec2, layers: u32) -> Vec2 {
    let grid = map_view_grid(layers);
    let (side, origin) = map_view_layout(size, layers);
    origin + (UVec2::new(k % grid.x, k / grid.x).as_vec2() + uv) * side
}

/// A stored depth in 0..1 found from the comparisons `lit(z) = z ≤ stored` alone: each of
/// `steps` halves the interval that holds it, so the result is within 2^−(steps+1).
pub fn stored_depth_by_bisection(lit: impl Fn(f32) -> bool, steps: u32) -> f32 {
    let (mut lo, mut hi) = (0.0f32, 1.0f32);
    for _ in 0..steps {
        let mid = 0.5 * (lo + hi);
        if lit(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The view's shader and its pipelines, one per target kind. It reads the frame uniform
/// (group 0) and the shadow maps (group 3, the surfaces' own bind group); groups 1 and 2
/// are empty.
pub struct ShadowMapView {
    empty: wgpu::BindGroup,
    pipelines: OverFramePipelines,
}

impl ShadowMapView {
    /// Creates the shader and layout over the frame and lighting layouts.
    pub fn new(setup: &StageSetup) -> Self {
        let device = &setup.gpu.device;
        let (frame, lighting) = (setup.frame_layout, setup.lighting_layout);
        let empty_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow-map view empty layout"),
            entries: &[],
        });
        let empty = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow-map view empty group"),
            layout: &empty_layout,
            entries: &[],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("shadow-map view layout"),
            bind_group_layouts: &[
                Some(frame),
                Some(&empty_layout),
                Some(&empty_layout),
                Some(lighting),
            ],
            immediate_size: 0,
        });
        ShadowMapView {
            empty,
            pipelines: OverFramePipelines::new(
                "shadow-map view pipeline",
                Some(layout),
                shaders::module(device, "shadow-map view shader", "shadow_map_view"),
                ("vs_map_view", "fs_map_view"),
                None,
            ),
        }
    }
}

/// The view at [`FrameStage::Overlay`], over everything the frame drew, when the main view
/// shows [`DebugView::ShadowMap`] and a light of the scene casts shadows.
impl StageParticipant for ShadowMapView {
    /// The scene's group 3 (the maps among its lighting).
    type Part = wgpu::BindGroup;

    const PLACE: StagePlace = StagePlace {
        id: "shadows",
        stage: FrameStage::Overlay,
        in_captures: false,
    };

    fn upload(&self, inputs: &SceneInputs) -> Result<Option<wgpu::BindGroup>> {
        Ok(inputs
            .data
            .casts_shadows()
            .then(|| inputs.lighting_group.clone()))
    }

    fn prepare(&mut self, device: &wgpu::Device, _part: &Self::Part, target: &StageTarget) {
        let target = (target.format, target.sample_count);
        self.pipelines.prepare(device, target);
    }

    fn update(&self, _gpu: &GpuContext, _part: &wgpu::BindGroup, ctx: &FrameContext) -> bool {
        ctx.debug_view == DebugView::ShadowMap
    }

    /// Draws the maps over the whole target.
    fn draw(
        &self,
        _gpu: &GpuContext,
        pass: &mut wgpu::RenderPass<'_>,
        lighting: &wgpu::BindGroup,
        view: &StagePass,
    ) {
        let Some(pipeline) = self.pipelines.get((view.format, view.sample_count)) else {
            return;
        };
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, view.frame_group, &[]);
        pass.set_bind_group(1, &self.empty, &[]);
        pass.set_bind_group(2, &self.empty, &[]);
        pass.set_bind_group(3, lighting, &[]);
        pass.draw(0..3, 0..1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_and_pixels_are_each_others_inverse() {
        let size = Vec2::new(800.0, 600.0);
        for layers in 1..=6 {
            for k in 0..layers {
                let uv = Vec2::new(0.3, 0.8);
                let p = map_view_pixel(k, uv, size, layers);
                let (k2, uv2) = map_view_tile(p, size, layers).expect("on a tile");
                assert_eq!(k2, k);
                assert!((uv2 - uv).abs().max_element() < 1e-4, "{uv2} vs {uv}");
            }
        }
        // A point light's faces: three a row, +X at the top left, −Z at the bottom right.
        assert_eq!(map_view_grid(6), UVec2::new(3, 2));
        assert_eq!(
            map_view_tile(Vec2::new(1.0, 1.0), size, 6).map(|t| t.0),
            None
        );
        let (side, origin) = map_view_layout(size, 6);
        assert_eq!((side, origin), (266.0, Vec2::new(1.0, 34.0)));
    }

    #[test]
    fn bisection_finds_the_stored_depth() {
        for stored in [0.0, 0.1234, 0.5, 0.999, 1.0] {
            let d = stored_depth_by_bisection(|z| z <= stored, MAP_VIEW_STEPS);
            assert!((d - stored).abs() <= 0.5f32.powi(MAP_VIEW_STEPS as i32 + 1) + 1e-7);
        }
    }
}
