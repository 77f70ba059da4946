//! CPU images: decoded files and procedural textures, before upload.

use std::path::Path;

use crate::error::{Error, Result};

/// How the stored values are to be interpreted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ColorSpace {
    /// Colour data, sRGB-encoded; the GPU decodes it to linear when sampling.
    Srgb,
    /// Data (heights, normals, weights) or already-linear colour; never decoded.
    Linear,
}

/// Texel storage.
#[derive(Debug, Clone, PartialEq)]
pub enum Pixels {
    /// 8 bits per channel, RGBA, row-major, top row first.
    Rgba8(Vec<u8>),
    /// 32-bit float per channel, RGBA (HDR images), linear.
    RgbaF32(Vec<f32>),
}

/// A 2D image on the CPU.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// The texels.
    pub pixels: Pixels,
    /// How the texels are to be sampled.
    pub color_space: ColorSpace,
}

/// Bytes of `width × height` RGBA8 texels, computed in `usize` (in `u32` the product
/// overflows past 32768 × 32768).
fn texel_bytes(width: u32, height: u32) -> usize {
    width as usize * height as usize * 4
}

/// Largest side accepted for a loaded image (keeps absurd files from exhausting memory).
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// The most a decoder may allocate for one image outside a scene's budget (`mappa
/// bake-normal`, glTF images before the scene charges them): the scene limit,
/// [`crate::scene::MAX_SCENE_BYTES`].
pub const MAX_DECODE_BYTES: u64 = 2 << 30;

/// What an image file's header declares, read before any texel is decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageHeader {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// The file's format.
    pub format: image::ImageFormat,
    /// Whether the texels decode to 32-bit floats (HDR files, and 16-bit data images read
    /// as linear) rather than 8-bit RGBA.
    pub float: bool,
}

impl ImageHeader {
    /// Bytes per decoded RGBA texel: 16 for floats, else 4.
    pub fn bytes_per_texel(&self) -> u64 {
        if self.float { 16 } else { 4 }
    }

    /// Bytes of the decoded RGBA image.
    pub fn decoded_bytes(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height) * self.bytes_per_texel()
    }

    /// The refusal of an image that needs more than `limit` bytes once decoded.
    pub fn over_limit(&self, limit: u64) -> String {
        format!(
            "the {:?} image is {}x{} and needs {} once decoded, over the image limit of {} \
             (what is left of the scene's memory limit); use a smaller image",
            self.format,
            self.width,
            self.height,
            crate::scene::size_text(self.decoded_bytes()),
            crate::scene::size_text(limit)
        )
    }
}

fn header(bytes: &[u8], name: &Path, color_space: ColorSpace) -> Result<ImageHeader> {
    use image::ImageDecoder;
    let reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| Error::asset(name, format!("cannot read image: {e}")))?;
    let format = reader
        .format()
        .ok_or_else(|| Error::asset(name, "not a PNG, JPEG or HDR image (unrecognised header)"))?;
    let decoder = reader
        .into_decoder()
        .map_err(|e| Error::asset(name, format!("corrupt {format:?} image: {e}")))?;
    let (w, h) = decoder.dimensions();
    if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
        return Err(Error::asset(
            name,
            format!("image is {w}x{h}; expected each side in 1..={MAX_IMAGE_SIDE}"),
        ));
    }
    let sixteen_bit = decoder.color_type().bytes_per_pixel() > decoder.color_type().channel_count();
    Ok(ImageHeader {
        width: w,
        height: h,
        format,
        float: format == image::ImageFormat::Hdr
            || (sixteen_bit && color_space == ColorSpace::Linear),
    })
}

impl Image {
    /// An 8-bit RGBA image from raw bytes (`width * height * 4` of them).
    pub fn from_rgba8(width: u32, height: u32, data: Vec<u8>, color_space: ColorSpace) -> Self {
        debug_assert_eq!(data.len(), texel_bytes(width, height));
        Image {
            width,
            height,
            pixels: Pixels::Rgba8(data),
            color_space,
        }
    }

    /// Builds an 8-bit image by evaluating `f(x, y)` (linear RGBA in 0..1) at each texel;
    /// values are stored sRGB-encoded when `color_space` is [`ColorSpace::Srgb`].
    pub fn from_fn(
        width: u32,
        height: u32,
        color_space: ColorSpace,
        mut f: impl FnMut(u32, u32) -> [f32; 4],
    ) -> Self {
        let mut data = Vec::with_capacity(texel_bytes(width, height));
        for y in 0..height {
            for x in 0..width {
                let c = f(x, y);
                for (i, v) in c.iter().enumerate() {
                    let v = if i < 3 && color_space == ColorSpace::Srgb {
                        linear_to_srgb(*v)
                    } else {
                        v.clamp(0.0, 1.0)
                    };
                    data.push((v * 255.0 + 0.5) as u8);
                }
            }
        }
        Image::from_rgba8(width, height, data, color_space)
    }

    /// Decodes PNG, JPEG or Radiance HDR bytes. `name` is used in error messages. A panic
    /// inside the decoders (a bug a file could trigger) becomes an error naming the file.
    /// The decoder may allocate at most [`MAX_DECODE_BYTES`]; see [`Image::decode_within`].
    pub fn decode(bytes: &[u8], name: &Path, color_space: ColorSpace) -> Result<Self> {
        Self::decode_within(bytes, name, color_space, MAX_DECODE_BYTES)
    }

    /// [`Image::decode`] with the decoder's allocations held to `max_alloc` bytes: an image
    /// whose header declares more is refused, with its size and the limit named, before any
    /// texel is decoded.
    pub fn decode_within(
        bytes: &[u8],
        name: &Path,
        color_space: ColorSpace,
        max_alloc: u64,
    ) -> Result<Self> {
        super::guard_parser(name, "image", || {
            Self::decode_unguarded(bytes, name, color_space, max_alloc)
        })
    }

    /// Reads what an image's header declares (format, size, texel type) without decoding a
    /// texel; sides outside `1..=`[`MAX_IMAGE_SIDE`] are refused.
    pub fn read_header(bytes: &[u8], name: &Path, color_space: ColorSpace) -> Result<ImageHeader> {
        super::guard_parser(name, "image", || header(bytes, name, color_space))
    }

    fn decode_unguarded(
        bytes: &[u8],
        name: &Path,
        color_space: ColorSpace,
        max_alloc: u64,
    ) -> Result<Self> {
        let header = header(bytes, name, color_space)?;
        let format = header.format;
        let needed = header.decoded_bytes();
        if needed > max_alloc {
            return Err(Error::asset(name, header.over_limit(max_alloc)));
        }
        let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_IMAGE_SIDE);
        limits.max_image_height = Some(MAX_IMAGE_SIDE);
        limits.max_alloc = Some(max_alloc);
        reader.limits(limits);
        let decoded = reader.decode().map_err(|e| match e {
            image::ImageError::Limits(_) => Error::asset(name, header.over_limit(max_alloc)),
            e => Error::asset(name, format!("corrupt {format:?} image: {e}")),
        })?;
        let sixteen_bit = matches!(
            decoded.color(),
            image::ColorType::L16
                | image::ColorType::La16
                | image::ColorType::Rgb16
                | image::ColorType::Rgba16
        );
        if sixteen_bit && color_space == ColorSpace::Linear {
            // Data textures (heights) keep their 16 bits: stored as floats.
            let rgba = decoded.into_rgba32f();
            return Ok(Image {
                width: rgba.width(),
                height: rgba.height(),
                pixels: Pixels::RgbaF32(rgba.into_raw()),
                color_space: ColorSpace::Linear,
            });
        }
        if format == image::ImageFormat::Hdr {
            let rgba = decoded.into_rgba32f();
            return Ok(Image {
                width: rgba.width(),
                height: rgba.height(),
                pixels: Pixels::RgbaF32(rgba.into_raw()),
                color_space: ColorSpace::Linear,
            });
        }
        let rgba = decoded.into_rgba8();
        Ok(Image::from_rgba8(
            rgba.width(),
            rgba.height(),
            rgba.into_raw(),
            color_space,
        ))
    }

    /// Reads and decodes an image file: a regular file of at most
    /// [`super::MAX_ASSET_BYTES`] (a FIFO or a device is refused, not read).
    pub fn load(path: &Path, color_space: ColorSpace) -> Result<Self> {
        let bytes = super::read_regular_file(path)?;
        Self::decode(&bytes, path, color_space)
    }

    /// Bytes of the texels as stored.
    pub fn byte_len(&self) -> u64 {
        match &self.pixels {
            Pixels::Rgba8(p) => p.len() as u64,
            Pixels::RgbaF32(p) => p.len() as u64 * 4,
        }
    }

    /// Texel `(x, y)` as linear RGBA floats (sRGB decoded when applicable).
    pub fn texel_linear(&self, x: u32, y: u32) -> [f32; 4] {
        let i = (y as usize * self.width as usize + x as usize) * 4;
        match &self.pixels {
            Pixels::Rgba8(d) => {
                let mut c = [0.0; 4];
                for k in 0..4 {
                    let v = d[i + k] as f32 / 255.0;
                    c[k] = if k < 3 && self.color_space == ColorSpace::Srgb {
                        srgb_to_linear(v)
                    } else {
                        v
                    };
                }
                c
            }
            Pixels::RgbaF32(d) => [d[i], d[i + 1], d[i + 2], d[i + 3]],
        }
    }
}

impl Image {
    /// Bilinear sample at `uv` (texel centres at `(i + ½)/size`) as linear RGBA; `v` is
    /// clamped to the edge, `u` wraps when `wrap_u` (lat-long images) and clamps otherwise.
    pub fn sample_bilinear(&self, uv: glam::Vec2, wrap_u: bool) -> [f32; 4] {
        let (w, h) = (self.width as f32, self.height as f32);
        let x = uv.x * w - 0.5;
        let y = (uv.y * h - 0.5).clamp(0.0, h - 1.0);
        let x = if wrap_u { x } else { x.clamp(0.0, w - 1.0) };
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let column = |k: i64| {
            let c = x0 as i64 + k;
            if wrap_u {
                c.rem_euclid(self.width as i64) as u32
            } else {
                c.clamp(0, self.width as i64 - 1) as u32
            }
        };
        let row = |k: u32| (y0 as u32 + k).min(self.height - 1);
        let (a, b) = (
            self.texel_linear(column(0), row(0)),
            self.texel_linear(column(1), row(0)),
        );
        let (c, d) = (
            self.texel_linear(column(0), row(1)),
            self.texel_linear(column(1), row(1)),
        );
        std::array::from_fn(|k| {
            let top = a[k] + (b[k] - a[k]) * fx;
            let bottom = c[k] + (d[k] - c[k]) * fx;
            top + (bottom - top) * fy
        })
    }
}

/// The sRGB transfer function, decode direction (IEC 61966-2-1).
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The sRGB transfer function, encode direction.
pub fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trip_is_exact_on_8_bit_values() {
        for v in 0..=255u8 {
            let lin = srgb_to_linear(v as f32 / 255.0);
            let back = (linear_to_srgb(lin) * 255.0 + 0.5) as u8;
            assert_eq!(back, v);
        }
    }

    #[test]
    fn jpeg_and_hdr_files_decode() {
        let grey = image::RgbImage::from_pixel(8, 8, image::Rgb([120, 120, 120]));
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 95)
            .encode_image(&grey)
            .unwrap();
        let img = Image::decode(&jpeg, Path::new("g.jpg"), ColorSpace::Srgb).unwrap();
        assert_eq!((img.width, img.height), (8, 8));
        let Pixels::Rgba8(d) = &img.pixels else {
            panic!("JPEG decodes to 8 bits")
        };
        assert!(d.chunks(4).all(|p| p[0].abs_diff(120) <= 2 && p[3] == 255));

        let bright = vec![image::Rgb([4.0f32, 0.5, 0.25]); 4 * 2];
        let mut hdr = Vec::new();
        image::codecs::hdr::HdrEncoder::new(&mut hdr)
            .encode(&bright, 4, 2)
            .unwrap();
        let img = Image::decode(&hdr, Path::new("sky.hdr"), ColorSpace::Srgb).unwrap();
        assert_eq!(
            img.color_space,
            ColorSpace::Linear,
            "HDR is linear whatever was asked"
        );
        let t = img.texel_linear(3, 1);
        assert!(
            (t[0] - 4.0).abs() < 0.05 && (t[1] - 0.5).abs() < 0.01,
            "{t:?}"
        );
    }

    #[test]
    fn sixteen_bit_height_pngs_keep_their_precision() {
        let img = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(4, 1, |x, _| {
            image::Luma([1000 + x as u16])
        });
        let mut png = Vec::new();
        image::DynamicImage::ImageLuma16(img)
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        let h = Image::decode(&png, Path::new("h.png"), ColorSpace::Linear).unwrap();
        for x in 0..4 {
            let v = h.texel_linear(x, 0)[0];
            assert!((v - (1000 + x) as f32 / 65535.0).abs() < 1e-7, "{x}: {v}");
        }
        // Adjacent 16-bit levels stay distinct (8 bits would merge them).
        assert_ne!(h.texel_linear(0, 0)[0], h.texel_linear(1, 0)[0]);
    }

    #[test]
    fn corrupt_bytes_name_the_file() {
        let err = Image::decode(
            b"\x89PNG\r\n\x1a\nxxxx",
            Path::new("bad.png"),
            ColorSpace::Srgb,
        )
        .unwrap_err()
        .to_string();
        assert!(err.starts_with("bad.png:"), "{err}");
    }
}
