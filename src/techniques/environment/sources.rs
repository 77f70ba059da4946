//! Environment sources, all turned into one six-face [`CubeImage`]: six images, a cross
//! image, an equirectangular (lat-long) image, or a procedural sky.

use std::f32::consts::PI;

use glam::{Vec2, Vec3};

use super::{CubeFace, cube_face_direction};
use crate::assets::{ColorSpace, Image, Pixels, procedural};

/// Six square faces of one size, in [`CubeFace`] (layer) order, each seen from the cube's
/// centre with `u` along the face's `sc` axis and `v` along `tc` (the Vulkan table).
#[derive(Debug, Clone, PartialEq)]
pub struct CubeImage {
    /// Face side in texels.
    pub size: u32,
    /// +X, -X, +Y, -Y, +Z, -Z.
    pub faces: [Image; 6],
}

/// Where a cube map comes from (the scene's `[environment]`).
#[derive(Debug, Clone, PartialEq)]
pub enum CubeSource {
    /// Six images, +X, -X, +Y, -Y, +Z, -Z.
    Faces(Box<[Image; 6]>),
    /// One cross image: horizontal (4:3) or vertical (3:4).
    Cross(Image),
    /// A 2:1 lat-long image, resampled to faces of `face_size`.
    Equirect {
        /// The image.
        image: Image,
        /// Side of the faces made from it.
        face_size: u32,
    },
    /// A procedural sky evaluated per texel.
    Sky {
        /// The sky.
        sky: ProceduralSky,
        /// Face side.
        face_size: u32,
    },
}

impl CubeSource {
    /// Builds the cube faces.
    pub fn build(&self) -> std::result::Result<CubeImage, String> {
        match self {
            CubeSource::Faces(faces) => CubeImage::from_image_faces((**faces).clone()),
            CubeSource::Cross(image) => CubeImage::from_cross(image),
            CubeSource::Equirect { image, face_size } => {
                CubeImage::from_equirect(image, *face_size)
            }
            CubeSource::Sky { sky, face_size } => Ok(CubeImage::from_sky(sky, *face_size)),
        }
    }
}

fn crop(image: &Image, x0: u32, y0: u32, size: u32, rotate_180: bool) -> Image {
    let texel = |x: u32, y: u32| {
        let (sx, sy) = if rotate_180 {
            (x0 + size - 1 - x, y0 + size - 1 - y)
        } else {
            (x0 + x, y0 + y)
        };
        ((sy * image.width + sx) * 4) as usize
    };
    let pixels = match &image.pixels {
        Pixels::Rgba8(d) => Pixels::Rgba8(
            (0..size * size)
                .flat_map(|i| {
                    let o = texel(i % size, i / size);
                    [d[o], d[o + 1], d[o + 2], d[o + 3]]
                })
                .collect(),
        ),
        Pixels::RgbaF32(d) => Pixels::RgbaF32(
            (0..size * size)
                .flat_map(|i| {
                    let o = texel(i % size, i / size);
                    [d[o], d[o + 1], d[o + 2], d[o + 3]]
                })
                .collect(),
        ),
    };
    Image {
        width: size,
        height: size,
        pixels,
        color_space: image.color_space,
    }
}

/// The image mirrored left to right (column `x` becomes `width - 1 - x`).
fn mirror_left_right(image: &Image) -> Image {
    let (w, h) = (image.width as usize, image.height as usize);
    fn flip<T: Copy>(d: &[T], w: usize, h: usize) -> Vec<T> {
        (0..h)
            .flat_map(|y| (0..w).rev().map(move |x| (y, x)))
            .flat_map(|(y, x)| d[(y * w + x) * 4..(y * w + x) * 4 + 4].to_vec())
            .collect()
    }
    let pixels = match &image.pixels {
        Pixels::Rgba8(d) => Pixels::Rgba8(flip(d, w, h)),
        Pixels::RgbaF32(d) => Pixels::RgbaF32(flip(d, w, h)),
    };
    Image {
        pixels,
        ..image.clone()
    }
}

/// Where direction `d` falls in an equirectangular image: the centre column looks down
/// -Z, `u` grows towards +X, the top row is +Y:
/// `u = ½ + atan2(d_x, -d_z)/(2π)`, `v = arccos(d_y)/π`.
pub fn equirect_uv(d: Vec3) -> Vec2 {
    let d = d.normalize_or(Vec3::NEG_Z);
    Vec2::new(
        0.5 + d.x.atan2(-d.z) / (2.0 * PI),
        d.y.clamp(-1.0, 1.0).acos() / PI,
    )
}

impl CubeImage {
    /// Six faces; all must be square, of one size and one pixel type.
    pub fn from_faces(faces: [Image; 6]) -> std::result::Result<Self, String> {
        let size = faces[0].width;
        for (face, img) in CubeFace::ALL.iter().zip(&faces) {
            if img.width != img.height {
                return Err(format!(
                    "cube face {} is {}x{}; faces must be square",
                    face.name(),
                    img.width,
                    img.height
                ));
            }
            if img.width != size {
                return Err(format!(
                    "cube faces differ in size: +x is {size}x{size} but {} is {}x{}",
                    face.name(),
                    img.width,
                    img.height
                ));
            }
            if std::mem::discriminant(&img.pixels) != std::mem::discriminant(&faces[0].pixels) {
                return Err("cube faces mix 8-bit and HDR images".into());
            }
        }
        Ok(CubeImage { size, faces })
    }

    /// Six face images in the OpenGL/Vulkan cube-map convention (`px`, `nx`, `py`, `ny`,
    /// `pz`, `nz`, each laid out for the specification's face table), as image sets are
    /// authored and exported by cube-map tools. That table is left-handed: sampled with
    /// mappa's right-handed world directions, such a set appears mirrored. mappa does what
    /// three.js does for cube textures made from images (it negates the lookup's x): the
    /// environment seen along world direction `d` is the set's texel at `(-d.x, d.y, d.z)`.
    /// The faces are rearranged once here so that the renderer samples them with the plain
    /// table like every other cube: stored +X is the file `nx` and stored -X the file `px`,
    /// each face mirrored left to right (an exact permutation of texels). So `px` appears
    /// towards world -X, `nx` towards +X, `py`/`ny` up/down, `pz` towards +Z and `nz`
    /// towards -Z, every one unmirrored; mappa's own probes keep the plain table.
    pub fn from_image_faces(files: [Image; 6]) -> std::result::Result<Self, String> {
        let checked = Self::from_faces(files)?;
        let [px, nx, py, ny, pz, nz] = checked.faces;
        Ok(CubeImage {
            size: checked.size,
            faces: [nx, px, py, ny, pz, nz].map(|f| mirror_left_right(&f)),
        })
    }

    /// A cross image in the same convention as [`CubeImage::from_image_faces`]. Horizontal
    /// (4:3): row 1 holds -X, +Z, +X, -Z; +Y is above +Z and -Y below it. Vertical (3:4):
    /// rows hold +Y; -X, +Z, +X; -Y; and -Z stored upside down (rotated 180°), as vertical
    /// crosses usually are.
    pub fn from_cross(image: &Image) -> std::result::Result<Self, String> {
        let (w, h) = (image.width, image.height);
        let (s, tiles): (u32, [(u32, u32, bool); 6]) = if w * 3 == h * 4 && w % 4 == 0 {
            let s = w / 4;
            // +X, -X, +Y, -Y, +Z, -Z as (column, row, rotated).
            (
                s,
                [
                    (2, 1, false),
                    (0, 1, false),
                    (1, 0, false),
                    (1, 2, false),
                    (1, 1, false),
                    (3, 1, false),
                ],
            )
        } else if w * 4 == h * 3 && w % 3 == 0 {
            let s = w / 3;
            (
                s,
                [
                    (2, 1, false),
                    (0, 1, false),
                    (1, 0, false),
                    (1, 2, false),
                    (1, 1, false),
                    (1, 3, true),
                ],
            )
        } else {
            return Err(format!(
                "a cross image must be 4:3 (horizontal) or 3:4 (vertical) with whole square tiles; got {w}x{h}"
            ));
        };
        let faces = tiles.map(|(c, r, rot)| crop(image, c * s, r * s, s, rot));
        Self::from_image_faces(faces)
    }

    /// Resamples a 2:1 equirectangular image (see [`equirect_uv`]) to faces of `size`.
    pub fn from_equirect(image: &Image, size: u32) -> std::result::Result<Self, String> {
        if image.width != image.height * 2 {
            return Err(format!(
                "an equirectangular image must be 2:1 (width = 2 × height); got {}x{}",
                image.width, image.height
            ));
        }
        if !(1..=4096).contains(&size) {
            return Err(format!("cube face size must be 1..=4096, got {size}"));
        }
        let faces = CubeFace::ALL.map(|face| {
            let texels = (0..size * size).flat_map(|i| {
                let uv = Vec2::new(
                    ((i % size) as f32 + 0.5) / size as f32,
                    ((i / size) as f32 + 0.5) / size as f32,
                );
                image.sample_bilinear(equirect_uv(cube_face_direction(face, uv)), true)
            });
            match image.pixels {
                Pixels::RgbaF32(_) => Image {
                    width: size,
                    height: size,
                    pixels: Pixels::RgbaF32(texels.collect()),
                    color_space: ColorSpace::Linear,
                },
                Pixels::Rgba8(_) => {
                    let lin: Vec<f32> = texels.collect();
                    Image::from_fn(size, size, image.color_space, |x, y| {
                        let o = ((y * size + x) * 4) as usize;
                        [lin[o], lin[o + 1], lin[o + 2], lin[o + 3]]
                    })
                }
            }
        });
        Self::from_faces(faces)
    }

    /// Evaluates `sky` at every texel direction: 8-bit sRGB faces, or linear float ones
    /// when the sky is HDR ([`ProceduralSky::is_hdr`]).
    pub fn from_sky(sky: &ProceduralSky, size: u32) -> Self {
        let size = size.clamp(1, 4096);
        let at = |face, x: u32, y: u32| {
            let uv = Vec2::new(
                (x as f32 + 0.5) / size as f32,
                (y as f32 + 0.5) / size as f32,
            );
            let c = sky.radiance(cube_face_direction(face, uv));
            [c.x, c.y, c.z, 1.0]
        };
        let (float, space) = if sky.is_hdr() {
            (true, ColorSpace::Linear)
        } else {
            (false, ColorSpace::Srgb)
        };
        let faces =
            CubeFace::ALL.map(|face| face_image(size, (float, space), |x, y| at(face, x, y)));
        CubeImage { size, faces }
    }

    /// The same surroundings turned by `degrees` about +Y (counter-clockwise seen from
    /// above, so what was seen along `d` is seen along `R·d`): each texel of direction
    /// `d` reads this cube along `R⁻¹·d` ([`CubeImage::sample`], bilinear). Quarter turns
    /// map texel centres onto texel centres and so move texels unchanged. Float faces stay
    /// float, 8-bit ones 8-bit.
    pub fn rotated_about_y(&self, degrees: f32) -> Self {
        let back = glam::Quat::from_rotation_y(-degrees.to_radians());
        let size = self.size;
        let at = |face: CubeFace, x: u32, y: u32| {
            let uv = Vec2::new(
                (x as f32 + 0.5) / size as f32,
                (y as f32 + 0.5) / size as f32,
            );
            self.sample(back * cube_face_direction(face, uv))
        };
        let faces = CubeFace::ALL.map(|face| {
            let source = &self.faces[face as usize];
            let float = matches!(source.pixels, Pixels::RgbaF32(_));
            face_image(size, (float, source.color_space), |x, y| at(face, x, y))
        });
        CubeImage { size, faces }
    }

    /// A debug cube: each face a distinct base colour with `u` in red and `v` in green
    /// gradients, so a sample tells both the face and the coordinates. Linear 8-bit.
    pub fn debug(size: u32) -> Self {
        let faces = CubeFace::ALL.map(|face| {
            Image::from_fn(size, size, ColorSpace::Linear, |x, y| {
                let u = (x as f32 + 0.5) / size as f32;
                let v = (y as f32 + 0.5) / size as f32;
                [u, v, debug_face_blue(face), 1.0]
            })
        });
        CubeImage { size, faces }
    }

    /// The texel of `face` at `(x, y)`, linear.
    pub fn texel(&self, face: CubeFace, x: u32, y: u32) -> [f32; 4] {
        self.faces[face as usize].texel_linear(x, y)
    }

    /// Bilinear sample along direction `d` (within the face [`super::cube_face_uv`] picks,
    /// clamped at its edges), linear RGBA.
    pub fn sample(&self, d: Vec3) -> [f32; 4] {
        let (face, uv) = super::cube_face_uv(d);
        self.faces[face as usize].sample_bilinear(uv, false)
    }
}

/// A `size`² face whose texel `(x, y)` is `at(x, y)` (linear RGBA): float texels when
/// `float`, else 8-bit ones stored in `color_space`.
fn face_image(
    size: u32,
    (float, color_space): (bool, ColorSpace),
    at: impl Fn(u32, u32) -> [f32; 4],
) -> Image {
    if !float {
        return Image::from_fn(size, size, color_space, at);
    }
    Image {
        width: size,
        height: size,
        pixels: Pixels::RgbaF32(
            (0..size * size)
                .flat_map(|i| at(i % size, i / size))
                .collect(),
        ),
        color_space,
    }
}

/// Blue channel that identifies a face in [`CubeImage::debug`]: (layer + ½)/6.
pub fn debug_face_blue(face: CubeFace) -> f32 {
    (face.layer() as f32 + 0.5) / 6.0
}

/// A simple analytic sky: a zenith-to-horizon gradient, a darker ground, a sun disc with a
/// glow, and fractal-noise clouds projected on a plane above the viewer.
#[derive(Debug, Clone, PartialEq)]
pub struct ProceduralSky {
    /// Colour straight up (linear).
    pub zenith: Vec3,
    /// Colour at the horizon.
    pub horizon: Vec3,
    /// Colour below the horizon.
    pub ground: Vec3,
    /// Direction towards the sun (normalised on use).
    pub sun_direction: Vec3,
    /// Sun colour.
    pub sun_color: Vec3,
    /// Angular radius of the sun disc, degrees.
    pub sun_size_deg: f32,
    /// Cloud cover, 0 (clear) to 1 (overcast).
    pub clouds: f32,
    /// Noise seed of the clouds.
    pub seed: u32,
}

impl Default for ProceduralSky {
    fn default() -> Self {
        ProceduralSky {
            zenith: Vec3::new(0.10, 0.25, 0.65),
            horizon: Vec3::new(0.65, 0.75, 0.90),
            ground: Vec3::new(0.18, 0.16, 0.14),
            sun_direction: Vec3::new(0.4, 0.5, -0.75),
            sun_color: Vec3::new(1.0, 0.92, 0.75),
            sun_size_deg: 2.5,
            clouds: 0.4,
            seed: 1,
        }
    }
}

impl ProceduralSky {
    /// Whether any of its colours is above 1: its faces are then float (HDR) images and
    /// its radiance is not clamped, so a bright sun keeps its value through the HDR frame
    /// and the prefiltered light (techniques.md §14).
    pub fn is_hdr(&self) -> bool {
        [self.zenith, self.horizon, self.ground, self.sun_color]
            .iter()
            .any(|c| c.max_element() > 1.0)
    }

    /// Linear radiance seen along direction `d` (clamped to 1 unless the sky
    /// [`ProceduralSky::is_hdr`], for 8-bit faces).
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        let d = d.normalize_or(Vec3::Y);
        let mut c = if d.y >= 0.0 {
            let t = d.y.powf(0.5);
            self.horizon.lerp(self.zenith, t)
        } else {
            let t = (-d.y * 4.0).min(1.0);
            self.horizon.lerp(self.ground, t)
        };
        if d.y > 0.02 && self.clouds > 0.0 {
            let p = Vec2::new(d.x, d.z) / d.y * 0.25;
            let n = procedural::fbm(p.x.rem_euclid(1.0), p.y.rem_euclid(1.0), 4, 5, self.seed);
            let cover = ((n - (1.0 - self.clouds)) / 0.2).clamp(0.0, 1.0) * (d.y * 8.0).min(1.0);
            c = c.lerp(Vec3::splat(0.95), cover * 0.85);
        }
        let sun = self.sun_direction.normalize_or(Vec3::Y);
        let angle = d.dot(sun).clamp(-1.0, 1.0).acos().to_degrees();
        if angle < self.sun_size_deg {
            c = self.sun_color;
        } else {
            let glow = (-(angle - self.sun_size_deg) / 6.0).exp() * 0.5;
            c += self.sun_color * glow;
        }
        if self.is_hdr() { c } else { c.min(Vec3::ONE) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solid(size: u32, c: u8) -> Image {
        Image::from_rgba8(
            size,
            size,
            vec![c; (size * size * 4) as usize],
            ColorSpace::Srgb,
        )
    }

    #[test]
    fn faces_of_different_sizes_are_rejected() {
        let mut faces = std::array::from_fn(|_| solid(4, 0));
        faces[3] = solid(8, 0);
        let e = CubeImage::from_faces(faces).unwrap_err();
        assert!(e.contains("differ in size") && e.contains("-y"), "{e}");
    }

    #[test]
    fn horizontal_cross_tiles_land_on_their_faces() {
        // Paint each tile of a 4x3 cross with its column*16 + row.
        let s = 2;
        let img = Image::from_fn(4 * s, 3 * s, ColorSpace::Linear, |x, y| {
            let v = ((x / s) * 16 + (y / s)) as f32 / 255.0;
            [v, 0.0, 0.0, 1.0]
        });
        let cube = CubeImage::from_cross(&img).unwrap();
        let id = |f: CubeFace| (cube.texel(f, 0, 0)[0] * 255.0).round() as u32;
        // The +X tile of the (left-handed) set is seen towards world -X, and -X towards +X.
        assert_eq!(id(CubeFace::PosX), 1);
        assert_eq!(id(CubeFace::NegX), 2 * 16 + 1);
        assert_eq!(id(CubeFace::PosY), 16);
        assert_eq!(id(CubeFace::NegY), 16 + 2);
        assert_eq!(id(CubeFace::PosZ), 16 + 1);
        assert_eq!(id(CubeFace::NegZ), 3 * 16 + 1);
        assert!(CubeImage::from_cross(&solid(5, 0)).is_err());
    }

    #[test]
    fn vertical_cross_rotates_negative_z() {
        let s = 2;
        let img = Image::from_fn(3 * s, 4 * s, ColorSpace::Linear, |x, y| {
            [x as f32 / 10.0, y as f32 / 10.0, 0.0, 1.0]
        });
        let cube = CubeImage::from_cross(&img).unwrap();
        // -Z tile is column 1, rows 6..8, stored rotated: its (0,0) is the tile's last texel
        // (3, 7) and its (1, 0) is (2, 7); mirrored left to right, the face starts with (2, 7).
        let t = cube.texel(CubeFace::NegZ, 0, 0);
        assert!(
            (t[0] - 0.2).abs() < 0.005 && (t[1] - 0.7).abs() < 0.005,
            "{t:?}"
        );
    }

    #[test]
    fn equirect_must_be_two_to_one_and_maps_directions() {
        assert!(
            CubeImage::from_equirect(&solid(4, 0), 4)
                .unwrap_err()
                .contains("2:1")
        );
        let fwd = equirect_uv(Vec3::NEG_Z);
        assert!((fwd - Vec2::new(0.5, 0.5)).length() < 1e-6);
        assert!((equirect_uv(Vec3::X).x - 0.75).abs() < 1e-6);
        assert!(equirect_uv(Vec3::Y).y.abs() < 1e-6);
        // A lat-long image bright only in its top half lights only the upper directions.
        let img = Image::from_fn(64, 32, ColorSpace::Linear, |_, y| {
            let v = if y < 16 { 1.0 } else { 0.0 };
            [v, v, v, 1.0]
        });
        let cube = CubeImage::from_equirect(&img, 8).unwrap();
        assert!(cube.texel(CubeFace::PosY, 4, 4)[0] > 0.99);
        assert!(cube.texel(CubeFace::NegY, 4, 4)[0] < 0.01);
    }

    #[test]
    fn a_rotated_environment_shows_along_r_d_what_was_along_d() {
        // An HDR sun towards +X: turned 90° about +Y (counter-clockwise from above) it is
        // towards -Z, and every direction d of the old cube is R·d of the new one.
        let sky = ProceduralSky {
            sun_direction: Vec3::X,
            sun_color: Vec3::splat(8.0),
            clouds: 0.0,
            ..ProceduralSky::default()
        };
        let cube = CubeImage::from_sky(&sky, 32);
        for degrees in [90.0f32, -90.0, 37.0] {
            let turned = cube.rotated_about_y(degrees);
            let r = glam::Quat::from_rotation_y(degrees.to_radians());
            for d in [
                Vec3::X,
                Vec3::new(0.3, 0.4, -0.8),
                Vec3::new(-0.5, -0.2, 0.6),
            ] {
                let (a, b) = (cube.sample(d), turned.sample(r * d));
                let tolerance = if degrees % 90.0 == 0.0 { 1e-4 } else { 0.15 };
                for k in 0..3 {
                    assert!(
                        (a[k] - b[k]).abs() <= tolerance * a[k].max(1.0),
                        "{degrees}°, {d}: {a:?} against {b:?}"
                    );
                }
            }
        }
        let quarter = cube.rotated_about_y(90.0);
        assert!(quarter.sample(Vec3::NEG_Z)[0] > 4.0, "the sun moved to -Z");
        assert!(quarter.sample(Vec3::X)[0] < 2.0);
    }

    #[test]
    fn sky_is_brighter_at_the_sun_and_darker_below_the_horizon() {
        let sky = ProceduralSky {
            clouds: 0.0,
            ..ProceduralSky::default()
        };
        let sun = sky.radiance(sky.sun_direction);
        assert!((sun - sky.sun_color).length() < 1e-6);
        assert!(sky.radiance(Vec3::NEG_Y).length() < sky.radiance(Vec3::Y).length());
    }
}
