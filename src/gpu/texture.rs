//! Texture upload with a CPU-generated mip chain, and sampler options.

use serde::Deserialize;

use super::GpuContext;
use crate::assets::{ColorSpace, Image, Pixels, linear_to_srgb};
use crate::error::{Error, Result};

/// Minification/magnification filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TextureFilter {
    /// Nearest texel (pixel-exact, blocky).
    Nearest,
    /// Bilinear (trilinear with mipmaps).
    #[default]
    Linear,
}

/// What happens outside 0..1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TextureWrap {
    /// Tile.
    #[default]
    Repeat,
    /// Clamp to the edge texel.
    Clamp,
    /// Tile, mirroring every other copy.
    Mirror,
}

/// How a texture is sampled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SamplerOptions {
    /// Filter for magnification (and minification and between mip levels unless
    /// `minify` says otherwise).
    pub filter: TextureFilter,
    /// Wrap mode along u (and v unless `wrap_v` says otherwise).
    pub wrap: TextureWrap,
    /// Wrap mode along v when it differs (glTF's `wrapT`).
    pub wrap_v: Option<TextureWrap>,
    /// Minification and mip filters when they differ from `filter` (glTF's `minFilter`).
    pub minify: Option<(TextureFilter, TextureFilter)>,
    /// Generate and use a mip chain.
    pub mipmaps: bool,
    /// Anisotropic filtering clamp, 1 (off) to 16; needs the linear filter.
    pub anisotropy: u16,
}

impl Default for SamplerOptions {
    fn default() -> Self {
        SamplerOptions {
            filter: TextureFilter::Linear,
            wrap: TextureWrap::Repeat,
            wrap_v: None,
            minify: None,
            mipmaps: true,
            anisotropy: 1,
        }
    }
}

impl SamplerOptions {
    /// Pixel-exact sampling: nearest, clamped, no mipmaps.
    pub fn nearest_exact() -> Self {
        SamplerOptions {
            filter: TextureFilter::Nearest,
            wrap: TextureWrap::Clamp,
            wrap_v: None,
            minify: None,
            mipmaps: false,
            anisotropy: 1,
        }
    }

    /// Checks the combination is one wgpu accepts.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if !(1..=16).contains(&self.anisotropy) {
            return Err(format!(
                "anisotropy must be 1..=16, got {}",
                self.anisotropy
            ));
        }
        let all_linear = self.filter == TextureFilter::Linear
            && self.minify.is_none_or(|(min, mip)| {
                min == TextureFilter::Linear && mip == TextureFilter::Linear
            });
        if self.anisotropy > 1 && !all_linear {
            return Err("anisotropy > 1 needs filter = \"linear\"".into());
        }
        Ok(())
    }

    /// The wgpu sampler descriptor.
    pub fn descriptor<'a>(&self, label: &'a str) -> wgpu::SamplerDescriptor<'a> {
        let address = |wrap| match wrap {
            TextureWrap::Repeat => wgpu::AddressMode::Repeat,
            TextureWrap::Clamp => wgpu::AddressMode::ClampToEdge,
            TextureWrap::Mirror => wgpu::AddressMode::MirrorRepeat,
        };
        let filter = |f| match f {
            TextureFilter::Nearest => wgpu::FilterMode::Nearest,
            TextureFilter::Linear => wgpu::FilterMode::Linear,
        };
        let (min, mip) = self.minify.unwrap_or((self.filter, self.filter));
        wgpu::SamplerDescriptor {
            label: Some(label),
            address_mode_u: address(self.wrap),
            address_mode_v: address(self.wrap_v.unwrap_or(self.wrap)),
            address_mode_w: address(self.wrap),
            mag_filter: filter(self.filter),
            min_filter: filter(min),
            mipmap_filter: match mip {
                TextureFilter::Nearest => wgpu::MipmapFilterMode::Nearest,
                TextureFilter::Linear => wgpu::MipmapFilterMode::Linear,
            },
            anisotropy_clamp: self.anisotropy,
            ..Default::default()
        }
    }
}

/// Builds the mip chain of `image` down to 1×1 with a 2×2 box filter, averaging in linear
/// space (so sRGB textures do not darken with distance). Level 0 is `image` itself.
pub fn generate_mip_chain(image: &Image) -> Vec<Image> {
    let mut levels = vec![image.clone()];
    while let Some(prev) = levels.last() {
        if prev.width == 1 && prev.height == 1 {
            break;
        }
        let w = (prev.width / 2).max(1);
        let h = (prev.height / 2).max(1);
        let mut out = vec![0.0f32; w as usize * h as usize * 4];
        for y in 0..h {
            for x in 0..w {
                let mut acc = [0.0f32; 4];
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let sx = (2 * x + dx).min(prev.width - 1);
                    let sy = (2 * y + dy).min(prev.height - 1);
                    let t = prev.texel_linear(sx, sy);
                    for k in 0..4 {
                        acc[k] += t[k] * 0.25;
                    }
                }
                out[(y as usize * w as usize + x as usize) * 4..][..4].copy_from_slice(&acc);
            }
        }
        let next = match &image.pixels {
            Pixels::RgbaF32(_) => Image {
                width: w,
                height: h,
                pixels: Pixels::RgbaF32(out),
                color_space: image.color_space,
            },
            Pixels::Rgba8(_) => {
                let bytes = out
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| {
                        let v = if i % 4 < 3 && image.color_space == ColorSpace::Srgb {
                            linear_to_srgb(v)
                        } else {
                            v.clamp(0.0, 1.0)
                        };
                        (v * 255.0 + 0.5) as u8
                    })
                    .collect();
                Image::from_rgba8(w, h, bytes, image.color_space)
            }
        };
        levels.push(next);
    }
    levels
}

/// A sampled 2D texture with its view and sampler.
pub struct GpuTexture {
    /// The texture.
    pub texture: wgpu::Texture,
    /// A view of all its mips.
    pub view: wgpu::TextureView,
    /// Its sampler.
    pub sampler: wgpu::Sampler,
}

/// The format float images upload to: full 32-bit precision when this device can filter
/// it (16-bit PNG heights keep every level), half floats otherwise.
fn float_format(gpu: &GpuContext) -> wgpu::TextureFormat {
    if gpu
        .device
        .features()
        .contains(wgpu::Features::FLOAT32_FILTERABLE)
    {
        wgpu::TextureFormat::Rgba32Float
    } else {
        wgpu::TextureFormat::Rgba16Float
    }
}

fn texture_format(image: &Image, float: wgpu::TextureFormat) -> wgpu::TextureFormat {
    match (&image.pixels, image.color_space) {
        (Pixels::RgbaF32(_), _) => float,
        (Pixels::Rgba8(_), ColorSpace::Srgb) => wgpu::TextureFormat::Rgba8UnormSrgb,
        (Pixels::Rgba8(_), ColorSpace::Linear) => wgpu::TextureFormat::Rgba8Unorm,
    }
}

fn level_bytes(level: &Image, format: wgpu::TextureFormat) -> (Vec<u8>, u32) {
    match &level.pixels {
        Pixels::Rgba8(d) => (d.clone(), 4),
        Pixels::RgbaF32(d) if format == wgpu::TextureFormat::Rgba32Float => {
            (bytemuck::cast_slice(d).to_vec(), 16)
        }
        Pixels::RgbaF32(d) => {
            let halves: Vec<half::f16> = d.iter().map(|&v| half::f16::from_f32(v)).collect();
            (bytemuck::cast_slice(&halves).to_vec(), 8)
        }
    }
}

impl GpuTexture {
    /// Its view and sampler, as a bind group takes them.
    pub fn binding(&self) -> (&wgpu::TextureView, &wgpu::Sampler) {
        (&self.view, &self.sampler)
    }

    /// Uploads `image` (and its mip chain when `sampler.mipmaps`) and creates its sampler.
    pub fn new(
        gpu: &GpuContext,
        image: &Image,
        sampler: &SamplerOptions,
        label: &str,
    ) -> Result<Self> {
        Self::new_layers(
            gpu,
            &[image],
            sampler,
            label,
            wgpu::TextureViewDimension::D2,
        )
    }

    /// A 2D texture array of `layers` (all of one size and pixel type), viewed as
    /// `D2Array`, with one sampler.
    ///
    /// A single layer is stored twice: wgpu's GL backend makes a one-layer texture a
    /// `GL_TEXTURE_2D`, which a shader's `texture_2d_array` cannot read (it samples white),
    /// so every array has at least two layers on every backend.
    pub fn new_array(
        gpu: &GpuContext,
        layers: &[&Image],
        sampler: &SamplerOptions,
        label: &str,
    ) -> Result<Self> {
        let doubled;
        let layers = match layers {
            [one] => {
                doubled = [*one, *one];
                &doubled[..]
            }
            more => more,
        };
        Self::new_layers(
            gpu,
            layers,
            sampler,
            label,
            wgpu::TextureViewDimension::D2Array,
        )
    }

    /// Uploads `layers` (one size and pixel type; six for a cube) with their mip chains
    /// and views them as `dimension`.
    pub fn new_layers(
        gpu: &GpuContext,
        layers: &[&Image],
        sampler: &SamplerOptions,
        label: &str,
        dimension: wgpu::TextureViewDimension,
    ) -> Result<Self> {
        sampler
            .validate()
            .map_err(|m| Error::InvalidArgument(format!("texture {label}: {m}")))?;
        let first = layers
            .first()
            .ok_or_else(|| Error::InvalidArgument(format!("texture {label} has no layers")))?;
        let max = gpu.max_texture_side();
        if first.width == 0 || first.height == 0 || first.width > max || first.height > max {
            return Err(Error::InvalidArgument(format!(
                "texture {label} is {}x{}; this GPU accepts 1..={max} per side",
                first.width, first.height
            )));
        }
        let float = float_format(gpu);
        let format = texture_format(first, float);
        if layers.iter().any(|l| {
            (l.width, l.height) != (first.width, first.height) || texture_format(l, float) != format
        }) {
            return Err(Error::InvalidArgument(format!(
                "texture array {label}: layers differ in size or pixel type"
            )));
        }
        let chains: Vec<Vec<Image>> = layers
            .iter()
            .map(|l| {
                if sampler.mipmaps {
                    generate_mip_chain(l)
                } else {
                    vec![(*l).clone()]
                }
            })
            .collect();
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: first.width,
                height: first.height,
                depth_or_array_layers: layers.len() as u32,
            },
            mip_level_count: chains[0].len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for (layer, chain) in chains.iter().enumerate() {
            for (mip, level) in chain.iter().enumerate() {
                let (bytes, texel_size) = level_bytes(level, format);
                gpu.queue.write_texture(
                    wgpu::TexelCopyTextureInfo {
                        texture: &texture,
                        mip_level: mip as u32,
                        origin: wgpu::Origin3d {
                            x: 0,
                            y: 0,
                            z: layer as u32,
                        },
                        aspect: wgpu::TextureAspect::All,
                    },
                    &bytes,
                    wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(level.width * texel_size),
                        rows_per_image: Some(level.height),
                    },
                    wgpu::Extent3d {
                        width: level.width,
                        height: level.height,
                        depth_or_array_layers: 1,
                    },
                );
            }
        }
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some(label),
            dimension: Some(dimension),
            ..Default::default()
        });
        let sampler = gpu.device.create_sampler(&sampler.descriptor(label));
        Ok(GpuTexture {
            texture,
            view,
            sampler,
        })
    }
}

/// The layer count to give a 2D array texture that should hold `n` layers, so that wgpu's GL
/// backend makes it an array: that backend picks a texture's GL target from its layer count
/// when the texture is made (1 layer: 2D, 6: cube, a larger multiple of 6: cube array) and
/// cannot bind it as an array otherwise (the lookups then read nothing). At least 2, never
/// a multiple of 6; the extra layer is left unused. Other backends do not need it.
pub fn array_layers_for_gl(n: u32) -> u32 {
    let n = n.max(2);
    if n.is_multiple_of(6) { n + 1 } else { n }
}

/// A cube texture on the GPU (6 layers, a mip chain each) with a trilinear, clamp-to-edge
/// sampler: a scene's environment, and the stand-in a scene without one binds. Its faces are
/// in layer order +X, −X, +Y, −Y, +Z, −Z, each as the Vulkan cube-map table lays it out
/// (`techniques::environment::CubeImage` makes them from the sources a scene names).
pub struct GpuCubeTexture {
    /// The texture (6 array layers).
    pub texture: wgpu::Texture,
    /// A `Cube` view of it.
    pub view: wgpu::TextureView,
    /// Trilinear, clamp-to-edge sampler.
    pub sampler: wgpu::Sampler,
    /// Face side.
    pub size: u32,
}

impl GpuCubeTexture {
    /// Its cube view and sampler, as a bind group takes them.
    pub fn binding(&self) -> (&wgpu::TextureView, &wgpu::Sampler) {
        (&self.view, &self.sampler)
    }

    /// Uploads six square faces of one size with a mip chain each.
    pub fn new(gpu: &GpuContext, faces: &[Image; 6], label: &str) -> Result<Self> {
        let side = faces[0].width;
        if faces.iter().any(|f| f.width != side || f.height != side) {
            return Err(Error::InvalidArgument(format!(
                "cube texture {label}: its six faces must be squares of one size"
            )));
        }
        let layers: Vec<&Image> = faces.iter().collect();
        let sampler = SamplerOptions {
            filter: TextureFilter::Linear,
            wrap: TextureWrap::Clamp,
            wrap_v: None,
            minify: None,
            mipmaps: true,
            anisotropy: 1,
        };
        let t = GpuTexture::new_layers(
            gpu,
            &layers,
            &sampler,
            label,
            wgpu::TextureViewDimension::Cube,
        )?;
        Ok(GpuCubeTexture {
            texture: t.texture,
            view: t.view,
            sampler: t.sampler,
            size: side,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_layer_counts_avoid_the_gl_backends_2d_and_cube_targets() {
        // Never one layer or a multiple of six, never fewer than asked, and the least such
        // count (what the GL heuristics would take for 2D, cube or cube array is skipped).
        let takes_as_array = |k: u32| k >= 2 && !k.is_multiple_of(6);
        for n in 0..64 {
            let k = array_layers_for_gl(n);
            assert!(takes_as_array(k) && k >= n, "{n} -> {k}");
            assert!(
                (n..k).all(|j| !takes_as_array(j)),
                "{n} -> {k} is not the least"
            );
        }
    }
    use crate::assets::srgb_to_linear;

    #[test]
    fn mip_chain_reaches_one_by_one_and_averages_in_linear_space() {
        // Black/white checker: its average is 0.5 linear, which is 188 in sRGB, not 128.
        let img = Image::from_fn(4, 2, ColorSpace::Srgb, |x, y| {
            let v = ((x + y) % 2) as f32;
            [v, v, v, 1.0]
        });
        let chain = generate_mip_chain(&img);
        let sizes: Vec<_> = chain.iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(sizes, vec![(4, 2), (2, 1), (1, 1)]);
        let last = chain.last().unwrap();
        let Pixels::Rgba8(d) = &last.pixels else {
            panic!("expected 8-bit")
        };
        assert_eq!(d[0], (linear_to_srgb(0.5) * 255.0 + 0.5) as u8);
        assert!((srgb_to_linear(d[0] as f32 / 255.0) - 0.5).abs() < 0.01);
    }
}
