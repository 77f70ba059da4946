//! An impostor group on the GPU: its capture target, one frame uniform per captured view,
//! and the per-frame work (which instances are near enough to be real meshes, when the
//! capture is re-made).

use glam::{Mat4, Vec3, Vec4};

use super::{ImpostorSettings, ImpostorState, capture_camera, silhouette_rect, split_near_far};
use crate::assets::Mesh;
use crate::frame::{
    CaptureJob, CaptureView, FrameContext, FrameStage, FrameUniform, ObjectUniform, SceneView,
};
use crate::gpu::{CaptureShape, CaptureTarget, GpuContext, cell_mip_levels};
use crate::techniques::billboard::GpuBillboards;

/// An impostor group: the object captured, its settings, the capture (`cells × cells`
/// square views of `cell` texels, one without an atlas, with a mip chain that stops before
/// the box filter would mix two cells) and the near/far split of its instances. Its
/// billboards are a [`GpuBillboards`] kept beside it.
pub struct GpuImpostor {
    /// The object (its mesh and material) the instances copy.
    pub object: usize,
    /// Settings (the atlas as clamped).
    pub settings: ImpostorSettings,
    /// The capture.
    pub target: CaptureTarget,
    /// Side of one cell in texels.
    pub cell: u32,
    /// Cells per side.
    pub cells: u32,
    /// One frame uniform per captured view (atlas cells row by row).
    pub views: Vec<SceneView>,
    /// Bounding-sphere centre relative to the model's position, and radius.
    pub offset: Vec3,
    /// Bounding-sphere radius.
    pub radius: f32,
    /// Centre of the instances (where the view direction is measured from).
    pub centre: Vec3,
    /// Capture bookkeeping.
    pub state: ImpostorState,
    /// Instance positions (of the model's position).
    pub positions: Vec<Vec3>,
    /// Instances nearer than this are drawn as the real mesh.
    pub near_distance: f32,
    /// Where this group's near instances' transforms start in the object buffer.
    pub near_base: u32,
    /// How many instances are near this frame.
    pub near_count: u32,
    /// The eye position the instances were last split and sorted for, and the near ones.
    arranged_for: Option<Vec3>,
    near: Vec<Vec3>,
    /// Whether this frame re-captures ([`GpuImpostor::schedule`]).
    due: bool,
}

/// What [`GpuImpostor::new`] needs besides the GPU.
pub struct ImpostorParts {
    /// The object.
    pub object: usize,
    /// Settings, atlas already clamped.
    pub settings: ImpostorSettings,
    /// Texels of one cell.
    pub cell: u32,
    /// Cells per side.
    pub cells: u32,
    /// Bounding sphere relative to the model's position, and radius.
    pub offset: Vec3,
    /// Radius.
    pub radius: f32,
    /// Instance positions.
    pub positions: Vec<Vec3>,
    /// Real-mesh distance.
    pub near_distance: f32,
}

impl GpuImpostor {
    /// Creates the capture target and views.
    pub fn new(
        gpu: &GpuContext,
        parts: ImpostorParts,
        frame_layout: &wgpu::BindGroupLayout,
        label: &str,
    ) -> Self {
        let side = parts.cell * parts.cells;
        let shape = CaptureShape {
            width: side,
            height: side,
            layers: 1,
            cube: false,
            mips: cell_mip_levels(parts.cell),
        };
        let n = parts.positions.len().max(1) as f32;
        GpuImpostor {
            object: parts.object,
            settings: parts.settings,
            target: CaptureTarget::new(gpu, shape, &format!("{label} capture")),
            cell: parts.cell,
            cells: parts.cells,
            views: (0..parts.cells * parts.cells)
                .map(|c| SceneView::new(gpu, frame_layout, &format!("{label} view {c}")))
                .collect(),
            offset: parts.offset,
            radius: parts.radius,
            centre: parts.positions.iter().sum::<Vec3>() / n + parts.offset,
            state: ImpostorState::default(),
            positions: parts.positions,
            near_distance: parts.near_distance,
            near_base: 0,
            near_count: 0,
            arranged_for: None,
            near: Vec::new(),
            due: false,
        }
    }

    /// Side of the whole capture in texels.
    pub fn side(&self) -> u32 {
        self.cell * self.cells
    }

    /// Instances near the eye become real meshes (their transforms written after the
    /// scene's objects in `objects`, receiving shadows as the object does), the rest stay
    /// billboards, drawn front to back (alpha-tested quads overlap: lavapipe tests depth
    /// before the shader and skips what is hidden). Both depend on the eye only, so they
    /// are redone when it moves.
    pub fn arrange(
        &mut self,
        gpu: &GpuContext,
        ctx: &FrameContext,
        (model_position, receive_shadows): (Vec3, bool),
        billboards: &mut GpuBillboards,
        objects: &wgpu::Buffer,
    ) {
        let eye = ctx.camera.position;
        if self.arranged_for != Some(eye) {
            let (near, far) = split_near_far(&self.positions, eye, self.near_distance);
            let far: Vec<Vec3> = far.iter().map(|p| *p + self.offset).collect();
            billboards.set_centres(gpu, &far);
            // Which instances are real meshes changed (the first split counts as one).
            if near != self.near || self.arranged_for.is_none() {
                self.state.switches += 1;
            }
            self.near = near;
            self.arranged_for = Some(eye);
        }
        let model = ctx.models[self.object];
        let near_models: Vec<ObjectUniform> = self
            .near
            .iter()
            .map(|p| {
                ObjectUniform::new(Mat4::from_translation(*p - model_position) * model)
                    .receiving_shadows(receive_shadows)
            })
            .collect();
        if !near_models.is_empty() {
            let offset = self.near_base as u64 * std::mem::size_of::<ObjectUniform>() as u64;
            gpu.queue
                .write_buffer(objects, offset, bytemuck::cast_slice(&near_models));
        }
        self.near_count = near_models.len() as u32;
    }

    /// A new capture when the view turned or moved too far from the last one: uploads the
    /// capture cameras and trims the billboards' cards to the silhouette in each view.
    pub fn schedule(
        &mut self,
        gpu: &GpuContext,
        ctx: &FrameContext,
        (mesh, model_position): (&Mesh, Vec3),
        billboards: &GpuBillboards,
    ) {
        let to_eye = ctx.camera.position - self.centre;
        let (dir, distance) = (to_eye.normalize_or(Vec3::Z), to_eye.length());
        self.due = self.state.needs_capture(dir, distance, &self.settings);
        if !self.due {
            return;
        }
        self.state.captured = Some((dir, distance));
        self.state.captures += 1;
        let sphere_centre = model_position + self.offset;
        let directions: Vec<Vec3> = match self.settings.atlas {
            Some(atlas) => atlas.cells().map(|c| atlas.cell_direction(c)).collect(),
            None => vec![dir],
        };
        // Cards trimmed to the object's silhouette in each view, 1.5 texels wider.
        let margin = 1.5 / self.cell as f32;
        let model = ctx.models[self.object];
        let rects: Vec<[f32; 4]> = directions
            .iter()
            .map(|d| silhouette_rect(mesh, model, (sphere_centre, self.radius), *d, margin))
            .collect();
        billboards.set_card_rects(gpu, &rects);
        for (view, dir) in self.views.iter().zip(directions) {
            let cam = capture_camera(sphere_centre, self.radius, dir);
            // Shade for the real viewing distance (specular and reflections depend on it);
            // the capture camera itself sits just outside the bounding sphere.
            let shading_eye = sphere_centre + dir * distance;
            let u = FrameUniform::from_matrices(
                shading_eye,
                cam.view(),
                cam.projection_matrix(1.0),
                ctx.ambient,
                &ctx.lights,
            );
            view.write(gpu, &u);
        }
    }

    /// The capture pass when this frame re-captures: only the object, unreflected, one
    /// square viewport per atlas cell (row by row like `views`), then the mip chain.
    pub fn job(&self) -> Option<CaptureJob<'_>> {
        const STAGES: [FrameStage; 2] = [FrameStage::Opaque, FrameStage::Blended];
        if !self.due {
            return None;
        }
        let side = self.cell as f32;
        let views = self
            .views
            .iter()
            .enumerate()
            .map(|(c, view)| {
                let (col, row) = (
                    (c as u32 % self.cells) as f32,
                    (c as u32 / self.cells) as f32,
                );
                CaptureView {
                    frame_group: &view.group,
                    viewport: Some([col * side, row * side, side, side]),
                }
            })
            .collect();
        Some(CaptureJob {
            label: "impostor capture pass",
            color: self.target.attachment(),
            depth: &self.target.depth_view,
            clear: Vec4::ZERO,
            views,
            stages: &STAGES,
            mirrored: false,
            clip: false,
            exclude: None,
            only: Some(self.object),
            mips: Some(&self.target.texture),
        })
    }
}
