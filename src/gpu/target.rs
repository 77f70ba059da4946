//! Offscreen render targets and readback to CPU images.

use super::{COLOR_FORMAT, DEPTH_FORMAT, GpuContext};
use crate::error::{Error, Result};

/// An 8-bit RGBA image, as read back from the GPU (sRGB-encoded bytes).
pub type RgbaImage = image::RgbaImage;

/// A colour + depth target that lives only on the GPU, with optional 4× MSAA.
///
/// With MSAA, passes render into the multisampled texture and resolve into
/// [`OffscreenTarget::color`], which is what [`OffscreenTarget::read`] copies back.
pub struct OffscreenTarget {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// 1, or 4 with MSAA.
    pub sample_count: u32,
    /// The single-sampled colour texture (resolve target under MSAA).
    pub color: wgpu::Texture,
    color_view: wgpu::TextureView,
    msaa_view: Option<wgpu::TextureView>,
    depth_view: wgpu::TextureView,
}

/// The most memory one offscreen target may take (colour, depth, multisampled planes and
/// the readback buffer).
pub const MAX_TARGET_BYTES: u64 = 4 << 30;

/// Why 4x MSAA is refused where [`msaa_resolves`] is false.
pub const MSAA_BLANK_ON_GL: &str = "4x MSAA (--no-msaa turns it off) resolves to a blank image on wgpu's GL backend (Mesa's llvmpipe)";

/// Whether a 4x MSAA target resolves to what was drawn on this adapter: not on wgpu's GL
/// backend, where Mesa's llvmpipe resolves even a frame that is only cleared to white.
pub fn msaa_resolves(gpu: &GpuContext) -> bool {
    gpu.adapter.get_info().backend != wgpu::Backend::Gl
}

impl OffscreenTarget {
    /// Creates a `width`×`height` target. `msaa` asks for 4 samples per pixel.
    pub fn new(gpu: &GpuContext, width: u32, height: u32, msaa: bool) -> Result<Self> {
        let max = gpu.max_texture_side();
        if width == 0 || height == 0 || width > max || height > max {
            return Err(Error::InvalidArgument(format!(
                "image size {width}x{height} is out of range: each side must be 1..={max} pixels"
            )));
        }
        // Colour, depth and the readback copy take 4 bytes a pixel each, and with MSAA the
        // multisampled colour and depth 16 more: refused in one sentence beyond the limit,
        // before the driver runs out of memory in the middle of a frame.
        let pixels = u64::from(width) * u64::from(height);
        let target_bytes = pixels * if msaa { 12 + 32 } else { 12 };
        if target_bytes > MAX_TARGET_BYTES {
            return Err(Error::InvalidArgument(format!(
                "image size {width}x{height}{} needs about {} MiB of target memory; mappa's \
                 limit is {} MiB (try a smaller --size{})",
                if msaa { " with 4x MSAA" } else { "" },
                target_bytes >> 20,
                MAX_TARGET_BYTES >> 20,
                if msaa { " or --no-msaa" } else { "" }
            )));
        }
        // The readback copy is one buffer of 4 bytes a pixel (rows padded to 256 bytes).
        let readback = u64::from(width.next_multiple_of(64)) * u64::from(height) * 4;
        let max_buffer = gpu.device.limits().max_buffer_size;
        if readback > max_buffer {
            return Err(Error::InvalidArgument(format!(
                "image size {width}x{height} needs a {} MiB readback buffer; this GPU allows \
                 buffers of at most {} MiB (try a smaller --size)",
                readback >> 20,
                max_buffer >> 20
            )));
        }
        if msaa && !msaa_resolves(gpu) {
            return Err(Error::InvalidArgument(format!(
                "{MSAA_BLANK_ON_GL}; render with --no-msaa"
            )));
        }
        let sample_count = if msaa { 4 } else { 1 };
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let color = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("offscreen colour"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COLOR_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
            // The viewer shows the image through egui, which takes Rgba8Unorm views; GL
            // (wgpu's downlevel VIEW_FORMATS) cannot reinterpret formats, and the command
            // line's renders need no second view.
            view_formats: if gpu
                .adapter
                .get_downlevel_capabilities()
                .flags
                .contains(wgpu::DownlevelFlags::VIEW_FORMATS)
            {
                &[wgpu::TextureFormat::Rgba8Unorm]
            } else {
                &[]
            },
        });
        let msaa_view = msaa.then(|| {
            gpu.device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some("offscreen colour (4x MSAA)"),
                    size,
                    mip_level_count: 1,
                    sample_count,
                    dimension: wgpu::TextureDimension::D2,
                    format: COLOR_FORMAT,
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor {
                    label: Some("offscreen colour (4x MSAA) view"),
                    ..Default::default()
                })
        });

        let color_view = color.create_view(&wgpu::TextureViewDescriptor {
            label: Some("offscreen colour view"),
            ..Default::default()
        });
        let depth_view = depth_view(gpu, width, height, sample_count, "offscreen depth");
        Ok(OffscreenTarget {
            width,
            height,
            sample_count,
            color,
            color_view,
            msaa_view,
            depth_view,
        })
    }

    /// The view passes draw into and, under MSAA, the view it resolves to.
    pub fn color_views(&self) -> (&wgpu::TextureView, Option<&wgpu::TextureView>) {
        match &self.msaa_view {
            Some(msaa) => (msaa, Some(&self.color_view)),
            None => (&self.color_view, None),
        }
    }

    /// The depth view.
    pub fn depth_view(&self) -> &wgpu::TextureView {
        &self.depth_view
    }

    /// The resolved colour view (for sampling the result).
    pub fn resolved_view(&self) -> &wgpu::TextureView {
        &self.color_view
    }

    /// A view of the resolved colour as `Rgba8Unorm` (the sRGB bytes unconverted), the
    /// format egui displays user textures in.
    pub fn unorm_view(&self) -> wgpu::TextureView {
        self.color.create_view(&wgpu::TextureViewDescriptor {
            label: Some("offscreen colour (unorm view)"),
            format: Some(wgpu::TextureFormat::Rgba8Unorm),
            ..Default::default()
        })
    }

    /// Copies the resolved colour back to the CPU.
    pub fn read(&self, gpu: &GpuContext) -> Result<RgbaImage> {
        readback_texture(gpu, &self.color, self.width, self.height)
    }
}

/// A [`COLOR_FORMAT`] texture rendered into at run time and then sampled (mirror images,
/// probe cubes, impostor captures): `layers` array layers and `mips` levels of
/// `width`×`height`, readable back (`COPY_SRC`).
pub fn capture_texture(
    gpu: &GpuContext,
    label: &str,
    (width, height, layers): (u32, u32, u32),
    mips: u32,
) -> wgpu::Texture {
    gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: layers,
        },
        mip_level_count: mips,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: COLOR_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

/// A depth attachment of `width`×`height` with `sample_count` samples.
pub fn depth_view(
    gpu: &GpuContext,
    width: u32,
    height: u32,
    sample_count: u32,
    label: &str,
) -> wgpu::TextureView {
    // Sampled by the lens flare's visibility pass.
    attachment_view(
        gpu,
        label,
        (width, height, sample_count),
        (DEPTH_FORMAT, wgpu::TextureUsages::TEXTURE_BINDING),
    )
}

/// The view of a new one-level 2D render attachment of `width`×`height` with
/// `sample_count` samples, in `format`, usable as `usage` besides.
pub fn attachment_view(
    gpu: &GpuContext,
    label: &str,
    (width, height, sample_count): (u32, u32, u32),
    (format, usage): (wgpu::TextureFormat, wgpu::TextureUsages),
) -> wgpu::TextureView {
    gpu.device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | usage,
            view_formats: &[],
        })
        .create_view(&wgpu::TextureViewDescriptor {
            label: Some(label),
            ..Default::default()
        })
}

/// Copies mip 0, layer 0 of an RGBA8 texture (with `COPY_SRC`) into a CPU image, removing
/// the 256-byte row padding wgpu requires.
pub fn readback_texture(
    gpu: &GpuContext,
    texture: &wgpu::Texture,
    width: u32,
    height: u32,
) -> Result<RgbaImage> {
    readback_texture_layer(gpu, texture, 0, width, height)
}

/// As [`readback_texture`], for array layer `layer` (a cube face, say).
pub fn readback_texture_layer(
    gpu: &GpuContext,
    texture: &wgpu::Texture,
    layer: u32,
    width: u32,
    height: u32,
) -> Result<RgbaImage> {
    readback_texture_level(gpu, texture, (0, layer), width, height)
}

/// As [`readback_texture`], for `(mip level, array layer)` of `width`×`height` texels.
pub fn readback_texture_level(
    gpu: &GpuContext,
    texture: &wgpu::Texture,
    (mip_level, layer): (u32, u32),
    width: u32,
    height: u32,
) -> Result<RgbaImage> {
    let readback = Readback::submit(gpu, texture, (mip_level, layer), (width, height));
    let bytes = map_read(gpu, &readback.buffer)?;
    readback.image(&bytes)
}

/// A texture level copied into a mappable buffer with rows padded to wgpu's alignment:
/// submitted here, mapped by the caller (blocking natively, awaited in the browser).
pub struct Readback {
    /// The `MAP_READ` buffer the copy lands in.
    pub buffer: wgpu::Buffer,
    width: u32,
    height: u32,
    padded: usize,
}

impl Readback {
    /// Records and submits the copy of `(mip_level, layer)` of `texture`, `width`×`height`
    /// RGBA8 texels.
    pub fn submit(
        gpu: &GpuContext,
        texture: &wgpu::Texture,
        (mip_level, layer): (u32, u32),
        (width, height): (u32, u32),
    ) -> Readback {
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as usize;
        let padded = (width as usize * 4).div_ceil(align) * align;
        let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback buffer"),
            size: (padded * height as usize) as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("readback encoder"),
            });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level,
                origin: wgpu::Origin3d {
                    x: 0,
                    y: 0,
                    z: layer,
                },
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded as u32),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        gpu.queue.submit([encoder.finish()]);
        Readback {
            buffer,
            width,
            height,
            padded,
        }
    }

    /// The image in the mapped `bytes` (row padding removed).
    pub fn image(&self, bytes: &[u8]) -> Result<RgbaImage> {
        let unpadded = self.width as usize * 4;
        let mut pixels = Vec::with_capacity(unpadded * self.height as usize);
        for row in bytes.chunks_exact(self.padded).take(self.height as usize) {
            pixels.extend_from_slice(&row[..unpadded]);
        }
        RgbaImage::from_raw(self.width, self.height, pixels)
            .ok_or_else(|| Error::Device("readback produced a buffer of the wrong size".into()))
    }
}

/// Maps a `MAP_READ` buffer (after the copies into it were submitted), waits for the GPU and
/// returns its bytes.
pub fn map_read(gpu: &GpuContext, buffer: &wgpu::Buffer) -> Result<Vec<u8>> {
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    gpu.wait_idle()?;
    rx.recv()
        .map_err(|e| Error::Device(format!("readback never completed: {e}")))?
        .map_err(|e| Error::Device(format!("readback map failed: {e}")))?;
    let bytes = buffer
        .get_mapped_range(..)
        .map_err(|e| Error::Device(format!("readback map range failed: {e}")))?
        .to_vec();
    buffer.unmap();
    gpu.check_validation()?;
    Ok(bytes)
}

/// A `MAP_READ` buffer (at least 4 bytes) that `encoder` fills with the first `size` bytes
/// of a `COPY_SRC` buffer, to be mapped once the encoder is submitted.
pub fn staging_copy(
    gpu: &GpuContext,
    encoder: &mut wgpu::CommandEncoder,
    (source, size): (&wgpu::Buffer, u64),
    label: &str,
) -> wgpu::Buffer {
    let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(4),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    encoder.copy_buffer_to_buffer(source, 0, &staging, 0, size);
    staging
}

/// Copies the first `size` bytes of a `COPY_SRC` buffer back to the CPU.
pub fn read_buffer(gpu: &GpuContext, source: &wgpu::Buffer, size: u64) -> Result<Vec<u8>> {
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("buffer readback encoder"),
        });
    let staging = staging_copy(gpu, &mut encoder, (source, size), "buffer readback");
    gpu.queue.submit([encoder.finish()]);
    let mut bytes = map_read(gpu, &staging)?;
    bytes.truncate(size as usize);
    Ok(bytes)
}

/// A pipeline that draws without vertex buffers, depth or blending into one
/// [`COLOR_FORMAT`] target: `(vs, fs)` entry points of `module` (full-screen passes such
/// as mip downsampling and the benchmark floors). `layout: None` derives it from the shader.
pub fn plain_color_pipeline(
    device: &wgpu::Device,
    label: &str,
    layout: Option<&wgpu::PipelineLayout>,
    module: &wgpu::ShaderModule,
    entry_points: (&str, &str),
) -> wgpu::RenderPipeline {
    plain_pipeline(device, label, layout, module, entry_points, COLOR_FORMAT)
}

/// [`plain_color_pipeline`] drawing into a `format` target.
pub fn plain_pipeline(
    device: &wgpu::Device,
    label: &str,
    layout: Option<&wgpu::PipelineLayout>,
    module: &wgpu::ShaderModule,
    (vs, fs): (&str, &str),
    format: wgpu::TextureFormat,
) -> wgpu::RenderPipeline {
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout,
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(vs),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(fs),
            compilation_options: Default::default(),
            targets: &[Some(format.into())],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// A render pass on one colour view, cleared to black, without depth (floors, the viewer's
/// panel).
pub fn begin_color_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    view: &wgpu::TextureView,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}
