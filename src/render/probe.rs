//! A pixel probe: what the surface shader read and computed at one pixel of the main view,
//! read back so that `explain` can evaluate the CPU reference from the same inputs.
//!
//! The frame is rendered as usual (single-sampled, so one fragment makes the pixel); then
//! the main view's opaque surfaces are drawn again [`RECORDS`] times, each pass scissored
//! to the pixels, into an RGBA32Uint target (each record's bits), with the pipelines'
//! `features::PIXEL_PROBE` bit; each pass writes one record of `lit.wgsl`'s `probe` array
//! (the frame uniform's `light_count.z` says which). Depth-tested like the main view, the
//! nearest opaque surface's fragment is the one each record comes from. The frame's own
//! passes never carry the bit, so a frame that is not probed pays nothing for it.

use super::passes::{DrawSpec, extra_stream, material_feature_sets, shadow_bit};
use super::{FrameTarget, FrameUniform, GpuScene, MaterialUniform, Renderer, SurfacePipelineKey};
use super::{features, light_features, pass_features};
use crate::error::{Error, Result};
use crate::frame::SceneView;
use crate::frame::cards::{
    CARD_COUNT_FORMAT, CARD_RECORD_FORMAT, CardPass, CardProbe, card_record,
};
use crate::gpu::OffscreenTarget;

/// How many records a probe reads back (`lit.wgsl`'s `PROBE_RECORDS`): 26 of the surface,
/// two of each light's shadow map, then five of each light's shadow filter.
pub const RECORDS: usize = record::FILTER_0 + 5 * crate::scene::MAX_LIGHTS;

/// Where pixel `i`'s slots lie in the readback: the surface records, the frame's colour,
/// the card records (`frame::cards::card_record`), how many card fragments cover the pixel,
/// then the nearest blended surface's records.
const COLOUR_SLOT: usize = RECORDS;
const CARD_SLOT: usize = RECORDS + 1;
const LAYERS_SLOT: usize = CARD_SLOT + card_record::COUNT;
const BLENDED_SLOT: usize = LAYERS_SLOT + 1;
const SLOTS: usize = BLENDED_SLOT + RECORDS;

/// The records of `lit.wgsl`'s `probe` array, by what each holds.
pub mod record {
    /// World position (xyz), object-buffer entry (w; -1 where no surface covers the pixel).
    pub const POSITION: usize = 0;
    /// The interpolated normal as interpolated (xyz), 1 for a front face (w).
    pub const NORMAL: usize = 1;
    /// The interpolated tangent (xyz) and its bitangent sign (w).
    pub const TANGENT: usize = 2;
    /// The material's UV (xy) and the mesh's own UV (zw), as interpolated.
    pub const UV: usize = 3;
    /// The base texture's filtered sample (white without one; the splatted layers' blend).
    pub const BASE_TEXEL: usize = 4;
    /// The shading normal after every technique that changes it (xyz), occlusion (w).
    pub const SHADING_NORMAL: usize = 5;
    /// The emitted light (rgb), the alpha mask's coverage (w).
    pub const EMITTED: usize = 6;
    /// The environment's sample (rgb), the environment mode (w).
    pub const ENVIRONMENT: usize = 7;
    /// Metallic and roughness after their map (xy), the UV after parallax (zw).
    pub const METALLIC_ROUGHNESS: usize = 8;
    /// What reaches the point from lights 0–3 through their shadow maps.
    pub const VISIBILITY_LO: usize = 9;
    /// The same for lights 4–7.
    pub const VISIBILITY_HI: usize = 10;
    /// The colour the fragment wrote (linear, before tone mapping).
    pub const COLOR: usize = 11;
    /// The height field's slope sample (xy, per texel).
    pub const HEIGHT_SLOPE: usize = 12;
    /// The normal map's filtered sample.
    pub const NORMAL_TEXEL: usize = 13;
    /// The fragment's window position (xy), depth (z) and clip w.
    pub const FRAGMENT: usize = 14;
    /// The light around a physically based surface: diffuse `A(n)` (rgb).
    pub const IRRADIANCE: usize = 15;
    /// Its prefiltered specular light along `r` (rgb).
    pub const PREFILTERED: usize = 16;
    /// The split-sum table's `(A, B)` at `(n·v, roughness)`.
    pub const SPLIT_SUM: usize = 17;
    /// The splat control map's weights.
    pub const SPLAT_CONTROL: usize = 18;
    /// The four splat layers' samples (18 + 1 ..= 18 + 4).
    pub const SPLAT_LAYER_0: usize = 19;
    /// The displaced surface's derivatives `p_u` (xyz) ...
    pub const DERIVATIVE_U: usize = 23;
    /// ... and `p_v` (xyz).
    pub const DERIVATIVE_V: usize = 24;
    /// The vertex colour (`COLOR_0`; white without one).
    pub const VERTEX_COLOR: usize = 25;
    /// Light 0's shadow map at the point: uv (xy), layer (z), light depth (w); light `i`'s
    /// at `SHADOW_0 + 2i`.
    pub const SHADOW_0: usize = 26;
    /// Light 0's comparison: depth less the bias (x), the stored depth at the texel's
    /// centre (y), a texel's world size (z), 1 where the point is in its maps (w); light
    /// `i`'s at `SHADOW_TEST_0 + 2i`.
    pub const SHADOW_TEST_0: usize = 27;
    /// Light 0's PCF / PCSS disc: its turn (radians, x), its radius (texels, y; −1 where
    /// PCSS found no blocker), the blockers' and the receiver's distance from the light
    /// (PCSS, z and w; −1 for PCF); light `i`'s at `FILTER_0 + 5i`.
    pub const FILTER_0: usize = SHADOW_0 + 2 * crate::scene::MAX_LIGHTS;
    /// Light 0's 16 taps' comparisons, four a record (`FILTER_0 + 1` to `FILTER_0 + 4`).
    pub const TAPS_0: usize = FILTER_0 + 1;
}

/// What a pixel probe found at one pixel.
#[derive(Debug, Clone)]
pub struct PixelProbe {
    /// The pixel (x right, y down).
    pub pixel: (u32, u32),
    /// The frame's size.
    pub size: (u32, u32),
    /// The records (`record::*`); all zero but `POSITION.w = -1` where no surface covers the pixel.
    pub records: [[f32; 4]; RECORDS],
    /// The colour the frame wrote there (sRGB, 8 bits).
    pub written: [u8; 4],
    /// The surface that covers the pixel, if one does.
    pub surface: Option<ProbedSurface>,
    /// The main view's frame uniform (camera, lights) as the shader read it.
    pub frame: FrameUniform,
    /// The nearest card fragment (a billboard's, an impostor's) in front of the surface, if
    /// any.
    pub card: Option<ProbedCard>,
    /// The stage participants' readings in this frame (`frame::stage::StageReading`), by
    /// name, copied in the same submission as the records.
    pub readings: Vec<(&'static str, f32)>,
    /// The nearest blended surface in front of the opaque ones, if any.
    pub blended: Option<ProbedLayer>,
    /// How the frame's 8-bit sRGB target converts what it stores and blending reads.
    pub srgb: crate::gpu::SrgbStore,
}

/// A blended surface's fragment at a probed pixel: its records (as `PixelProbe::records`)
/// and what it belongs to.
#[derive(Debug, Clone)]
pub struct ProbedLayer {
    pub records: [[f32; 4]; RECORDS],
    pub surface: ProbedSurface,
}

impl PixelProbe {
    /// The probe of the pixel's nearest blended surface: these records, that surface.
    pub fn blended_layer(&self) -> Option<PixelProbe> {
        let layer = self.blended.as_ref()?;
        Some(PixelProbe {
            records: layer.records,
            surface: Some(layer.surface),
            blended: None,
            ..self.clone()
        })
    }
}

/// The nearest card fragment (of a card technique's group: billboards, an impostor's cards)
/// in front of the opaque surfaces at a probed pixel.
#[derive(Debug, Clone, Copy)]
pub struct ProbedCard {
    /// The group's tag (`card_record::IDS`; `GpuScene::card_part_of_tag`).
    pub tag: usize,
    /// The records (`card_record::*`).
    pub records: [[f32; 4]; card_record::COUNT],
    /// How many card fragments in front of the opaque surfaces cover the pixel (this one
    /// among them).
    pub layers: u32,
}

impl ProbedCard {
    /// Record `k`.
    pub fn get(&self, k: usize) -> glam::Vec4 {
        glam::Vec4::from_array(self.records[k])
    }
}

/// The surface a probe's fragment belongs to.
#[derive(Debug, Clone, Copy)]
pub struct ProbedSurface {
    /// The scene object (`SceneData::objects`).
    pub object: usize,
    /// The object-buffer entry (an instance of it, or an impostor's near copy).
    pub entry: u32,
    /// The material bind group it drew with in the main view (a scene material, or the
    /// probe's or mirror's own surface).
    pub material: usize,
    /// The material's uniform as uploaded.
    pub uniform: MaterialUniform,
    /// The pipeline's features (material, lights, shadows, second vertex stream).
    pub features: u64,
    /// The lights' shadow kinds and filters (`frame::lighting::light_code`, 4 bits a light).
    pub shadow_lights: u32,
}

impl PixelProbe {
    /// Record `k`.
    pub fn get(&self, k: usize) -> glam::Vec4 {
        glam::Vec4::from_array(self.records[k])
    }

    /// The stage reading named `name` in this frame, when the scene has it.
    pub fn reading(&self, name: &str) -> Option<f32> {
        self.readings
            .iter()
            .find(|(n, _)| *n == name)
            .map(|&(_, v)| v)
    }
}

impl Renderer {
    /// Renders `scene` at `t` once into a `size` frame without MSAA and probes each of
    /// `pixels` in it.
    pub fn probe_pixels(
        &mut self,
        scene: &mut GpuScene,
        t: f32,
        size: (u32, u32),
        pixels: &[(u32, u32)],
    ) -> Result<Vec<PixelProbe>> {
        let pending = self.submit_probe(scene, t, size, pixels)?;
        let bytes = crate::gpu::map_read(&self.gpu, &pending.buffer)?;
        Ok(pending.finish(scene, &bytes))
    }

    /// [`Renderer::probe_pixels`] up to its readback: the frame and the probe passes
    /// submitted, each pixel's records and its colour in the frame copied into
    /// [`PendingProbe::buffer`], which the caller maps (blocking natively, awaited in the
    /// browser) and hands to [`PendingProbe::finish`].
    pub fn submit_probe(
        &mut self,
        scene: &mut GpuScene,
        t: f32,
        size: (u32, u32),
        pixels: &[(u32, u32)],
    ) -> Result<PendingProbe> {
        let (width, height) = size;
        if let Some(&(x, y)) = pixels.iter().find(|(x, y)| *x >= width || *y >= height) {
            return Err(Error::InvalidArgument(format!(
                "pixel {x},{y} is outside the {width}x{height} frame (x must be 0..{width}, y 0..{height})"
            )));
        }
        let target = OffscreenTarget::new(&self.gpu, width, height, false)?;
        let frame_target = FrameTarget::offscreen(&target);
        self.render(scene, t, &frame_target)?;
        let ctx = self.frame_context(scene, t, &frame_target);
        let buffer = self.record_probe(scene, &ctx, size, pixels, &target.color)?;
        Ok(PendingProbe {
            buffer,
            pixels: pixels.to_vec(),
            size,
            frame: ctx.frame,
            light_bits: light_features(&ctx.lights),
            blended: scene.draws_blended_surfaces(),
            srgb: crate::gpu::SrgbStore::of(&self.gpu),
            readings: self.stage_readings(scene).iter().map(|r| r.name).collect(),
        })
    }

    /// Draws the probe passes (one a record, scissored to the pixels' bounds) and copies
    /// each pixel's records, then its colour in `frame`, into a new readback buffer.
    fn record_probe(
        &mut self,
        scene: &GpuScene,
        ctx: &crate::frame::FrameContext,
        (width, height): (u32, u32),
        pixels: &[(u32, u32)],
        frame: &wgpu::Texture,
    ) -> Result<wgpu::Buffer> {
        // The records' bits: RGBA32Float is not renderable on wgpu's GL backend.
        const FORMAT: wgpu::TextureFormat = CARD_RECORD_FORMAT;
        let gpu = self.gpu.clone();
        let lights = light_features(&ctx.lights);
        let shadow_lights = scene.lighting_code;
        let readings = self.stage_readings(scene);
        // Every material's probe pipeline (opaque and blended).
        for (material, blended) in material_feature_sets(scene) {
            self.pipeline(SurfacePipelineKey {
                format: FORMAT,
                sample_count: 1,
                mirrored: false,
                blended,
                features: pass_features(material, lights, false)
                    | shadow_bit(shadow_lights)
                    | features::PIXEL_PROBE,
                caster: None,
                shadow_lights,
            });
        }
        let at_size = (width, height, 1);
        let color_view = crate::gpu::attachment_view(
            &gpu,
            "pixel probe records",
            at_size,
            (FORMAT, wgpu::TextureUsages::COPY_SRC),
        );
        let depth_view = crate::gpu::attachment_view(
            &gpu,
            "pixel probe depth",
            at_size,
            (crate::gpu::DEPTH_FORMAT, wgpu::TextureUsages::empty()),
        );
        // One frame uniform a record: the main view's, with the record's number in
        // light_count.z.
        let views: Vec<SceneView> = (0..RECORDS)
            .map(|k| {
                let view = SceneView::new(&gpu, &self.layouts.frame, &format!("pixel probe {k}"));
                let mut frame = ctx.frame;
                frame.light_count[2] = k as u32;
                view.write(&gpu, &frame);
                view
            })
            .collect();
        let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("pixel probe readback"),
            // Every pixel's slots, then one row a stage participant's reading.
            size: ROW * (SLOTS * pixels.len() + readings.len()) as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("pixel probe encoder"),
            });
        // The pixels' bounds: each pass shades only there.
        let (x0, y0) = pixels
            .iter()
            .fold((u32::MAX, u32::MAX), |(a, b), p| (a.min(p.0), b.min(p.1)));
        let (x1, y1) = pixels
            .iter()
            .fold((0, 0), |(a, b), p| (a.max(p.0), b.max(p.1)));
        let targets = ProbeTargets {
            views: &views,
            records: &color_view,
            depth: &depth_view,
            scissor: (x0, y0, x1, y1),
        };
        let shading = (lights, shadow_lights);
        self.record_surface_probe(
            scene,
            &mut encoder,
            &targets,
            shading,
            false,
            (pixels, &readback),
        );
        // The frame's colour of each pixel, after its records.
        for (i, &pixel) in pixels.iter().enumerate() {
            copy_texel(
                &mut encoder,
                (frame, pixel),
                (&readback, slot(i, COLOUR_SLOT)),
            );
        }
        // The cards write their depth, so the blended surfaces found next are those in
        // front of the opaque stage's depth, alpha-tested cards included (a blended surface
        // behind a blended card is missed; the explanation counts it on the triangles).
        self.record_card_probe(scene, &mut encoder, &targets, pixels, &readback);
        if scene.draws_blended_surfaces() {
            self.record_surface_probe(
                scene,
                &mut encoder,
                &targets,
                shading,
                true,
                (pixels, &readback),
            );
        }
        for (k, reading) in readings.iter().enumerate() {
            let at = reading_slot(pixels.len(), k);
            encoder.copy_buffer_to_buffer(reading.buffer, 0, &readback, at, 4);
        }
        gpu.queue.submit([encoder.finish()]);
        gpu.check_validation()?;
        Ok(readback)
    }

    /// One pass a record over the opaque surfaces (the depth cleared, the nearest
    /// fragment's records into slots `0..RECORDS`) or, `blended`, over the blended ones in
    /// front of the depth the earlier passes left (depth-tested less-or-equal and written,
    /// so each pass finds the same nearest fragment again; its records into
    /// `BLENDED_SLOT..`).
    fn record_surface_probe(
        &self,
        scene: &GpuScene,
        encoder: &mut wgpu::CommandEncoder,
        targets: &ProbeTargets<'_>,
        (lights, shadow_lights): (u32, u32),
        blended: bool,
        (pixels, readback): (&[(u32, u32)], &wgpu::Buffer),
    ) {
        let (x0, y0, x1, y1) = targets.scissor;
        let first = if blended { BLENDED_SLOT } else { 0 };
        for (k, view) in targets.views.iter().enumerate() {
            if !record_drawn(k, shadow_lights) {
                continue;
            }
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("pixel probe pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: targets.records,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        // w = -1.0 in record 0: no surface.
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: 0.0,
                            g: 0.0,
                            b: 0.0,
                            a: f64::from((-1.0f32).to_bits()),
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: targets.depth,
                    // Kept: the card passes test against the surfaces' depth.
                    depth_ops: Some(wgpu::Operations {
                        load: if blended {
                            wgpu::LoadOp::Load
                        } else {
                            wgpu::LoadOp::Clear(1.0)
                        },
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if !pixels.is_empty() {
                pass.set_scissor_rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
            }
            let spec = DrawSpec {
                frame_group: &view.group,
                format: CARD_RECORD_FORMAT,
                sample_count: 1,
                mirrored: false,
                exclude: None,
                clip: false,
                lights,
                capture: false,
                only: None,
                depth_sampled: None,
                debug: 0,
                shadow_lights,
                caster: None,
                probe: true,
                stages_drawn: &[],
            };
            self.draw_surfaces(&mut pass, scene, &spec, blended);
            drop(pass);
            for (i, &pixel) in pixels.iter().enumerate() {
                copy_texel(
                    encoder,
                    (targets.records.texture(), pixel),
                    (readback, slot(i, first + k)),
                );
            }
        }
    }

    /// The card techniques' cards in front of the surfaces' depth (`depth`, which the
    /// surface passes left; the records go through their target `records`): one pass
    /// counts the fragments that cover each pixel, then one pass a record finds the
    /// nearest of them (depth-tested and written, so each later pass finds the same one
    /// again) and writes that record; each pixel's records and count go into `readback`.
    fn record_card_probe(
        &mut self,
        scene: &GpuScene,
        encoder: &mut wgpu::CommandEncoder,
        targets: &ProbeTargets<'_>,
        pixels: &[(u32, u32)],
        readback: &wgpu::Buffer,
    ) {
        let &ProbeTargets {
            views,
            records,
            depth,
            scissor: (x0, y0, x1, y1),
        } = targets;
        if scene.card_parts.iter().all(Option::is_none) || pixels.is_empty() {
            return;
        }
        for output in [CardProbe::Count, CardProbe::Record] {
            self.prepare_cards(scene, &CardPass::Probe(output));
        }
        let size = depth.texture().size();
        let at_size = (size.width, size.height, 1);
        let layers = crate::gpu::attachment_view(
            &self.gpu,
            "card probe layers",
            at_size,
            (CARD_COUNT_FORMAT, wgpu::TextureUsages::COPY_SRC),
        );
        let passes = std::iter::once((&layers, CardProbe::Count, &views[0], LAYERS_SLOT)).chain(
            views
                .iter()
                .take(card_record::COUNT)
                .enumerate()
                .map(|(k, v)| (records, CardProbe::Record, v, CARD_SLOT + k)),
        );
        for (target, output, view, at) in passes {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("card probe pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        // Zeros: no card (card_record::UV's w is 0).
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Load,
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_scissor_rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
            self.draw_cards(&mut pass, scene, &view.group, &CardPass::Probe(output));
            drop(pass);
            for (i, &pixel) in pixels.iter().enumerate() {
                copy_texel(encoder, (target.texture(), pixel), (readback, slot(i, at)));
            }
        }
    }
}

/// Whether the probe draws record `k`: every surface record, the shadow-map records of the
/// lights that cast shadows and the filter records of those that filter (`shadow_lights`,
/// `frame::lighting::light_code`: 4 bits a light, its map's kind in the low two, its filter
/// in the high two); the others stay zero, "not in its maps".
fn record_drawn(k: usize, shadow_lights: u32) -> bool {
    use crate::frame::lighting::{code_filter, code_kind};
    if k < record::SHADOW_0 {
        true
    } else if k < record::FILTER_0 {
        code_kind(shadow_lights, (k - record::SHADOW_0) / 2) != 0
    } else {
        let light = (k - record::FILTER_0) / 5;
        code_kind(shadow_lights, light) != 0 && code_filter(shadow_lights, light) != 0
    }
}

/// What the probe's passes draw with: one frame uniform a record (its number in
/// `light_count.z`), the records target and the depth, and the scissor around the pixels
/// (inclusive).
struct ProbeTargets<'a> {
    views: &'a [SceneView],
    records: &'a wgpu::TextureView,
    depth: &'a wgpu::TextureView,
    scissor: (u32, u32, u32, u32),
}

/// The readback buffer's offset of pixel `i`'s slot `k`.
const ROW: u64 = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as u64;

fn slot(i: usize, k: usize) -> u64 {
    ROW * (i * SLOTS + k) as u64
}

/// The readback buffer's offset of the `k`th stage reading, after `pixels` pixels.
fn reading_slot(pixels: usize, k: usize) -> u64 {
    ROW * (pixels * SLOTS + k) as u64
}

/// Copies the texel at `pixel` of `texture` to `offset` in `buffer`.
fn copy_texel(
    encoder: &mut wgpu::CommandEncoder,
    (texture, (x, y)): (&wgpu::Texture, (u32, u32)),
    (buffer, offset): (&wgpu::Buffer, u64),
) {
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d { x, y, z: 0 },
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset,
                bytes_per_row: Some(ROW as u32),
                rows_per_image: Some(1),
            },
        },
        wgpu::Extent3d {
            width: 1,
            height: 1,
            depth_or_array_layers: 1,
        },
    );
}

/// A pixel probe whose passes are submitted and whose readback is still to be mapped
/// ([`Renderer::submit_probe`]).
pub struct PendingProbe {
    /// The `MAP_READ` buffer the records and colours land in.
    pub buffer: wgpu::Buffer,
    pixels: Vec<(u32, u32)>,
    size: (u32, u32),
    frame: FrameUniform,
    light_bits: u32,
    /// Whether the blended surfaces' records were drawn (`GpuScene::draws_blended_surfaces`).
    blended: bool,
    srgb: crate::gpu::SrgbStore,
    /// The names of the stage readings copied after the pixels' slots, in order.
    readings: Vec<&'static str>,
}

impl PendingProbe {
    /// The probes, from `bytes` (the mapped [`PendingProbe::buffer`]) and the `scene` it
    /// was submitted for.
    pub fn finish(self, scene: &GpuScene, bytes: &[u8]) -> Vec<PixelProbe> {
        let word = |at: usize| {
            let b = bytes.get(at..at + 4).unwrap_or(&[0; 4]);
            [b[0], b[1], b[2], b[3]]
        };
        let readings: Vec<(&'static str, f32)> = self
            .readings
            .iter()
            .enumerate()
            .map(|(k, &name)| {
                let at = reading_slot(self.pixels.len(), k) as usize;
                (name, f32::from_le_bytes(word(at)))
            })
            .collect();
        self.pixels
            .iter()
            .enumerate()
            .map(|(i, &pixel)| {
                let record = |k: usize| -> [f32; 4] {
                    let at = slot(i, k) as usize;
                    std::array::from_fn(|c| f32::from_bits(u32::from_le_bytes(word(at + 4 * c))))
                };
                let records: [[f32; 4]; RECORDS] = std::array::from_fn(record);
                let card: [[f32; 4]; card_record::COUNT] =
                    std::array::from_fn(|k| record(CARD_SLOT + k));
                let at = slot(i, LAYERS_SLOT) as usize;
                let [a, b, ..] = word(at);
                let layers = half::f16::from_le_bytes([a, b]).to_f32();
                let card = (card[card_record::UV][3] == 1.0).then(|| ProbedCard {
                    tag: card[card_record::IDS][0] as usize,
                    records: card,
                    layers: layers.round().max(1.0) as u32,
                });
                let entry = records[record::POSITION][3];
                let surface = (entry >= 0.0)
                    .then(|| probed_surface(scene, self.light_bits, entry as u32))
                    .flatten();
                let layer: [[f32; 4]; RECORDS] = std::array::from_fn(|k| record(BLENDED_SLOT + k));
                let entry = layer[record::POSITION][3];
                let blended = (self.blended && entry >= 0.0)
                    .then(|| probed_surface(scene, self.light_bits, entry as u32))
                    .flatten()
                    .map(|surface| ProbedLayer {
                        records: layer,
                        surface,
                    });
                PixelProbe {
                    pixel,
                    size: self.size,
                    records,
                    written: word(slot(i, COLOUR_SLOT) as usize),
                    surface,
                    frame: self.frame,
                    card,
                    readings: readings.clone(),
                    blended,
                    srgb: self.srgb,
                }
            })
            .collect()
    }
}

/// The surface whose fragment wrote object-buffer entry `entry`'s records.
fn probed_surface(scene: &GpuScene, light_bits: u32, entry: u32) -> Option<ProbedSurface> {
    let object = scene.object_of_entry(entry)?;
    let material = *scene.object_materials.get(object)?;
    let m = scene.materials.get(material)?;
    let mesh = scene.meshes.get(scene.data.objects.get(object)?.mesh)?;
    let extra_bit = if extra_stream(mesh, m.features).is_some() {
        features::VERTEX_EXTRA
    } else {
        0
    };
    let features =
        pass_features(m.features | extra_bit, light_bits, false) | shadow_bit(scene.lighting_code);
    Some(ProbedSurface {
        object,
        entry,
        material,
        uniform: m.uniform,
        features,
        shadow_lights: scene.lighting_code,
    })
}

impl GpuScene {
    /// Whether a visible object draws with a blended material.
    pub fn draws_blended_surfaces(&self) -> bool {
        self.data
            .objects
            .iter()
            .zip(&self.object_materials)
            .any(|(o, &m)| o.visible && self.materials.get(m).is_some_and(|m| m.blended))
    }

    /// The scene object whose draw fills object-buffer entry `entry`: its own, one of its
    /// instances, or a copy a card technique drew as the real mesh (an impostor's near
    /// instance).
    pub fn object_of_entry(&self, entry: u32) -> Option<usize> {
        if let Some(i) = self.object_entries.iter().position(|r| r.contains(&entry)) {
            return Some(i);
        }
        self.card_meshes
            .iter()
            .find(|m| m.entries.contains(&entry))
            .map(|m| m.object)
    }
}
