//! Dynamic (real-time) cube maps (techniques.md §2c): the environment of a reflective object is
//! rendered six times from its centre (90° field of view, square faces, the object itself
//! hidden) into a cube target that its material then samples with `r = reflect(-v, n)`.
//!
//! Refresh policies trade freshness for cost: every frame (6 extra views), every N frames,
//! one face per frame (1 extra view, the whole cube renewed every 6 frames) or on demand.
//!
//! Face cameras: the face image must match the Vulkan table of
//! [`crate::techniques::environment::cube_face_uv`], where `u` runs along `sc` and `v` along
//! `tc` as seen from the centre. A camera whose screen right is `sc` and screen up is `-tc`
//! looks down the face axis with a *left-handed* basis, so [`face_view`] is a rotation
//! composed with a reflection (determinant -1) and triangle winding flips: capture passes
//! use pipelines whose front faces are the clockwise ones.
//!
//! A physically based object carrying a probe is lit by it (techniques.md §13): whenever
//! faces were redrawn, the cube's mip chain is rebuilt and the cube prefiltered per
//! roughness ([`GpuProbe::record_light`], the scene environment's prefilter passes on
//! the probe's cube, level 0 at most [`MAX_LIGHT_SIDE`]), and its specular light reads
//! that cube instead of the scene's, so a rough object reflects its moving neighbours
//! blurred.
//!
//! Limits: the map is exact only at the probe's centre (no parallax across the object), and
//! the object does not reflect itself; a probe's diffuse light is still the scene
//! environment's harmonics.

pub mod capture;

use glam::{Mat3, Mat4, Vec3, Vec4};
use serde::Deserialize;

use crate::frame::{
    CAPTURE_STAGES, CaptureJob, CaptureView, FrameContext, FrameUniform, SceneView,
};
use crate::gpu::{CaptureShape, CaptureTarget, GpuContext};
use crate::techniques::environment::CubeFace;
use crate::techniques::pbr::gpu::{PrefilterPasses, PrefilteredCube};

/// When a probe re-renders its faces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RefreshPolicy {
    /// All six faces every frame.
    #[default]
    EveryFrame,
    /// All six faces every `every` frames (the first frame included).
    EveryNFrames,
    /// One face per frame, in layer order: the whole cube every six frames.
    OneFacePerFrame,
    /// All six faces on the first frame and whenever [`ProbeState::request`] is called.
    OnDemand,
}

/// The faces to render at frame `frame` (0-based) under `policy`; `every` is N for
/// [`RefreshPolicy::EveryNFrames`]; `requested` is an on-demand request.
pub fn faces_to_render(
    policy: RefreshPolicy,
    every: u32,
    frame: u64,
    requested: bool,
) -> Vec<CubeFace> {
    match policy {
        RefreshPolicy::EveryFrame => CubeFace::ALL.to_vec(),
        RefreshPolicy::EveryNFrames => {
            if frame.is_multiple_of(every.max(1) as u64) {
                CubeFace::ALL.to_vec()
            } else {
                Vec::new()
            }
        }
        RefreshPolicy::OneFacePerFrame => vec![CubeFace::ALL[(frame % 6) as usize]],
        RefreshPolicy::OnDemand => {
            if frame == 0 || requested {
                CubeFace::ALL.to_vec()
            } else {
                Vec::new()
            }
        }
    }
}

/// The world → view matrix that renders `face` of a cube centred at `centre` so that the
/// image matches the Vulkan face orientation: rows `sc`, `-tc`, `-axis` (a reflection,
/// determinant -1; see the module docs).
pub fn face_view(face: CubeFace, centre: Vec3) -> Mat4 {
    let (sc, tc) = face.sc_tc();
    let rows = Mat3::from_cols(sc, -tc, -face.axis()).transpose();
    Mat4::from_mat3(rows) * Mat4::from_translation(-centre)
}

/// The 90°, square projection of every face (near/far in world units).
pub fn face_projection(near: f32, far: f32) -> Mat4 {
    Mat4::perspective_rh(std::f32::consts::FRAC_PI_2, 1.0, near, far)
}

/// Per-probe settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbeSettings {
    /// Refresh policy.
    pub refresh: RefreshPolicy,
    /// N for [`RefreshPolicy::EveryNFrames`].
    pub every: u32,
    /// Face side in texels.
    pub size: u32,
}

/// Refresh bookkeeping of one probe.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ProbeState {
    /// Frames seen so far.
    pub frame: u64,
    /// Face renders done so far, total.
    pub faces_rendered: u64,
    /// Frame at which each face was last rendered.
    pub last_refresh: [Option<u64>; 6],
    requested: bool,
}

impl ProbeState {
    /// Asks an on-demand probe to refresh at the next frame.
    pub fn request(&mut self) {
        self.requested = true;
    }

    /// The faces of this frame; advances the frame counter.
    pub fn next_frame(&mut self, settings: &ProbeSettings) -> Vec<CubeFace> {
        let faces = faces_to_render(settings.refresh, settings.every, self.frame, self.requested);
        self.requested = false;
        for f in &faces {
            self.last_refresh[f.layer() as usize] = Some(self.frame);
        }
        self.faces_rendered += faces.len() as u64;
        self.frame += 1;
        faces
    }
}

/// A dynamic cube map on an object: its six-layer capture target, settings and refresh
/// bookkeeping, and one frame uniform per face.
pub struct GpuProbe {
    /// The object that carries it.
    pub object: usize,
    /// The cube target (six layers, sampled as a cube).
    pub target: CaptureTarget,
    /// Settings (the size as clamped to the device).
    pub settings: ProbeSettings,
    /// Refresh bookkeeping.
    pub state: ProbeState,
    /// One frame uniform per face, in layer order.
    pub views: Vec<SceneView>,
    /// The faces due this frame ([`GpuProbe::schedule`]).
    due: Vec<CubeFace>,
    /// The cube prefiltered per roughness, and its passes, when the object is
    /// physically based.
    light: Option<(PrefilteredCube, PrefilterPasses)>,
}

/// The largest level-0 face side of a probe's prefiltered cube: every refresh draws all
/// its levels (6 faces × 6 levels, 64 samples a texel), so it stays small.
pub const MAX_LIGHT_SIDE: u32 = 64;

impl GpuProbe {
    /// Creates the targets and face views for `settings`; `lights` (a physically based
    /// object) adds the cube's mip chain and its prefiltered cube.
    pub fn new(
        gpu: &GpuContext,
        object: usize,
        settings: ProbeSettings,
        frame_layout: &wgpu::BindGroupLayout,
        (label, lights): (&str, bool),
    ) -> Self {
        let size = settings.size.clamp(1, gpu.max_texture_side());
        // Without per-face mips (wgpu's GL backend) the prefilter reads the faces' level
        // 0 for every lobe: noisier rough levels, the same light on average.
        let mipped = lights && crate::gpu::MipGenerator::mips_layers(gpu);
        let shape = CaptureShape {
            width: size,
            height: size,
            layers: 6,
            cube: true,
            mips: if mipped { 32 - size.leading_zeros() } else { 1 },
        };
        let views = CubeFace::ALL
            .iter()
            .map(|f| SceneView::new(gpu, frame_layout, &format!("{label} face {}", f.name())))
            .collect();
        let target = CaptureTarget::new(gpu, shape, &format!("{label} cube"));
        let light = lights.then(|| {
            let base = size.clamp(1, MAX_LIGHT_SIDE);
            PrefilteredCube::of_dynamic(gpu, (&target.sampled, &target.sampler, size), base)
        });
        GpuProbe {
            object,
            target,
            settings: ProbeSettings { size, ..settings },
            state: ProbeState::default(),
            views,
            due: Vec::new(),
            light,
        }
    }

    /// Reads back its face `face` (tests).
    pub fn read_face(
        &self,
        gpu: &GpuContext,
        face: CubeFace,
    ) -> crate::error::Result<crate::gpu::RgbaImage> {
        let size = self.settings.size;
        crate::gpu::readback_texture_layer(gpu, &self.target.texture, face.layer(), size, size)
    }

    /// The prefiltered cube a physically based object reads its specular light from.
    pub fn light(&self) -> Option<&PrefilteredCube> {
        self.light.as_ref().map(|(cube, _)| cube)
    }

    /// After this frame's face passes: when faces were redrawn and the object is lit by
    /// its probe, rebuilds the cube's mip chain (the prefilter reads coarser levels for
    /// wider lobes) and prefilters it again.
    pub fn record_light(
        &self,
        gpu: &GpuContext,
        mips: &crate::gpu::MipGenerator,
        encoder: &mut wgpu::CommandEncoder,
    ) {
        if let (Some((_, passes)), false) = (&self.light, self.due.is_empty()) {
            // A one-level target (no per-face mips on this adapter) records no mip pass.
            mips.record(gpu, encoder, &self.target.texture);
            passes.record(encoder);
        }
    }

    /// Decides which faces this frame renders under the refresh policy and uploads their
    /// cameras (90° views from the object's centre, far plane the main camera's).
    pub fn schedule(&mut self, gpu: &GpuContext, ctx: &FrameContext) {
        let centre = ctx.models[self.object].transform_point3(Vec3::ZERO);
        self.due = self.state.next_frame(&self.settings);
        for face in &self.due {
            let view = face_view(*face, centre);
            let proj = face_projection(0.05, ctx.camera.far.max(1.0));
            let u = FrameUniform::from_matrices(centre, view, proj, ctx.ambient, &ctx.lights);
            self.views[face.layer() as usize].write(gpu, &u);
        }
    }

    /// One capture pass per face due, the object itself left out.
    pub fn jobs(&self, background: Vec4) -> impl Iterator<Item = CaptureJob<'_>> {
        self.due.iter().map(move |face| {
            let layer = face.layer() as usize;
            CaptureJob {
                label: "probe face pass",
                color: &self.target.attachments[layer],
                depth: &self.target.depth_view,
                clear: background,
                views: vec![CaptureView {
                    frame_group: &self.views[layer].group,
                    viewport: None,
                }],
                stages: &CAPTURE_STAGES,
                mirrored: true,
                clip: false,
                exclude: Some(self.object),
                only: None,
                mips: None,
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::techniques::environment::cube_face_direction;
    use glam::Vec2;

    #[test]
    fn face_cameras_reproduce_the_vulkan_face_layout() {
        let centre = Vec3::new(1.0, -2.0, 0.5);
        let proj = face_projection(0.1, 10.0);
        for face in CubeFace::ALL {
            let vp = proj * face_view(face, centre);
            assert!(face_view(face, centre).determinant() < 0.0, "a reflection");
            for (u, v) in [(0.5, 0.5), (0.2, 0.3), (0.9, 0.7)] {
                let d = cube_face_direction(face, Vec2::new(u, v));
                let ndc = vp.project_point3(centre + d * 3.0);
                // Pixel (u, v) of the image is NDC (2u - 1, 1 - 2v).
                assert!((ndc.x - (2.0 * u - 1.0)).abs() < 1e-4, "{face:?} {ndc}");
                assert!((ndc.y - (1.0 - 2.0 * v)).abs() < 1e-4, "{face:?} {ndc}");
                assert!((0.0..=1.0).contains(&ndc.z));
            }
        }
    }

    #[test]
    fn policies_pick_the_right_faces() {
        let all = |p, n, f, r| faces_to_render(p, n, f, r).len();
        assert_eq!(all(RefreshPolicy::EveryFrame, 1, 7, false), 6);
        assert_eq!(all(RefreshPolicy::EveryNFrames, 3, 0, false), 6);
        assert_eq!(all(RefreshPolicy::EveryNFrames, 3, 1, false), 0);
        assert_eq!(all(RefreshPolicy::EveryNFrames, 3, 3, false), 6);
        assert_eq!(all(RefreshPolicy::OnDemand, 1, 0, false), 6);
        assert_eq!(all(RefreshPolicy::OnDemand, 1, 5, false), 0);
        assert_eq!(all(RefreshPolicy::OnDemand, 1, 5, true), 6);
    }

    #[test]
    fn one_face_per_frame_refreshes_every_face_in_six_frames() {
        let settings = ProbeSettings {
            refresh: RefreshPolicy::OneFacePerFrame,
            every: 1,
            size: 8,
        };
        let mut state = ProbeState::default();
        for _ in 0..6 {
            assert_eq!(state.next_frame(&settings).len(), 1);
        }
        assert!(state.last_refresh.iter().all(Option::is_some));
        assert_eq!(state.faces_rendered, 6);
    }
}
