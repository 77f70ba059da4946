//! Procedural textures, so built-in scenes need no image files.

use super::{ColorSpace, Image};

/// A two-colour checkerboard of `cells`×`cells` squares (colours linear RGB).
pub fn checker(size: u32, cells: u32, a: [f32; 3], b: [f32; 3]) -> Image {
    let cells = cells.max(1);
    Image::from_fn(size, size, ColorSpace::Srgb, |x, y| {
        let cx = x * cells / size;
        let cy = y * cells / size;
        let c = if (cx + cy).is_multiple_of(2) { a } else { b };
        [c[0], c[1], c[2], 1.0]
    })
}

/// Integer hash → [0, 1) (deterministic, platform independent).
pub fn hash2(x: i32, y: i32, seed: u32) -> f32 {
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ seed.wrapping_mul(0xcb1a_b31f);
    h ^= h >> 13;
    h = h.wrapping_mul(0x5bd1_e995);
    h ^= h >> 15;
    (h >> 8) as f32 / (1u32 << 24) as f32
}

/// Smooth value noise at `(x, y)` in lattice units, tiling with period `period`.
fn value_noise(x: f32, y: f32, period: i32, seed: u32) -> f32 {
    let (xi, yi) = (x.floor() as i32, y.floor() as i32);
    let (fx, fy) = (x - x.floor(), y - y.floor());
    let s = |t: f32| t * t * (3.0 - 2.0 * t);
    let h = |i: i32, j: i32| hash2(i.rem_euclid(period), j.rem_euclid(period), seed);
    let (a, b, c, d) = (h(xi, yi), h(xi + 1, yi), h(xi, yi + 1), h(xi + 1, yi + 1));
    let (u, v) = (s(fx), s(fy));
    a + (b - a) * u + (c - a) * v + (a - b - c + d) * u * v
}

/// Tiling fractal value noise in [0, 1]: `octaves` layers starting at `base_cells` cells.
pub fn fbm(u: f32, v: f32, base_cells: u32, octaves: u32, seed: u32) -> f32 {
    let (mut sum, mut amp, mut total, mut cells) = (0.0, 0.5, 0.0, base_cells.max(1) as i32);
    for o in 0..octaves.max(1) {
        sum += amp
            * value_noise(
                u * cells as f32,
                v * cells as f32,
                cells,
                seed.wrapping_add(o),
            );
        total += amp;
        amp *= 0.5;
        cells *= 2;
    }
    sum / total
}

/// Greyscale-tinted fractal noise texture between colours `a` and `b`.
pub fn noise(size: u32, base_cells: u32, seed: u32, a: [f32; 3], b: [f32; 3]) -> Image {
    Image::from_fn(size, size, ColorSpace::Srgb, |x, y| {
        let t = fbm(
            x as f32 / size as f32,
            y as f32 / size as f32,
            base_cells,
            5,
            seed,
        );
        let c = [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * t);
        [c[0], c[1], c[2], 1.0]
    })
}

/// Running-bond bricks: `rows` rows of bricks two units long, mortar of `mortar` (fraction
/// of a row), with per-brick tint variation.
pub fn bricks(size: u32, rows: u32, brick: [f32; 3], mortar_color: [f32; 3], mortar: f32) -> Image {
    let rows = rows.max(1);
    Image::from_fn(size, size, ColorSpace::Srgb, |x, y| {
        let fy = y as f32 / size as f32 * rows as f32;
        let row = fy.floor() as i32;
        let shift = if row % 2 == 0 { 0.0 } else { 0.5 };
        let fx = x as f32 / size as f32 * (rows as f32 / 2.0) + shift;
        let col = fx.floor() as i32;
        let (lx, ly) = (fx - fx.floor(), fy - fy.floor());
        let edge = ly.min(1.0 - ly).min((lx.min(1.0 - lx)) * 2.0);
        if edge < mortar * 0.5 {
            [mortar_color[0], mortar_color[1], mortar_color[2], 1.0]
        } else {
            let tint = 0.8 + 0.4 * hash2(col, row, 7);
            let grain = 0.9 + 0.2 * fbm(x as f32 / size as f32, y as f32 / size as f32, 16, 3, 11);
            let c = brick.map(|v| (v * tint * grain).min(1.0));
            [c[0], c[1], c[2], 1.0]
        }
    })
}

/// Height field of running-bond bricks (linear, red = height): brick faces at 1 with a
/// bevel that falls to the mortar at 0, the same layout as [`bricks`].
pub fn bricks_height(size: u32, rows: u32, mortar: f32) -> Image {
    let rows = rows.max(1);
    Image::from_fn(size, size, ColorSpace::Linear, |x, y| {
        let fy = y as f32 / size as f32 * rows as f32;
        let row = fy.floor() as i32;
        let shift = if row % 2 == 0 { 0.0 } else { 0.5 };
        let fx = x as f32 / size as f32 * (rows as f32 / 2.0) + shift;
        let (lx, ly) = (fx - fx.floor(), fy - fy.floor());
        let edge = ly.min(1.0 - ly).min((lx.min(1.0 - lx)) * 2.0);
        let bevel = 0.12;
        let h = ((edge - mortar * 0.5) / bevel).clamp(0.0, 1.0);
        let h = h * h * (3.0 - 2.0 * h);
        [h, h, h, 1.0]
    })
}

/// Tiling fractal-noise height field (linear, red = height in 0..1).
pub fn fbm_height(size: u32, cells: u32, octaves: u32, seed: u32) -> Image {
    Image::from_fn(size, size, ColorSpace::Linear, |x, y| {
        let h = fbm(
            x as f32 / size as f32,
            y as f32 / size as f32,
            cells,
            octaves,
            seed,
        );
        [h, h, h, 1.0]
    })
}

/// A stylised tree on a transparent background: a trunk and a canopy of noisy clumps.
pub fn tree(size: u32, seed: u32) -> Image {
    let s = size as f32;
    Image::from_fn(size, size, ColorSpace::Srgb, |x, y| {
        let (u, v) = ((x as f32 + 0.5) / s, (y as f32 + 0.5) / s);
        // Canopy: a blobby disc centred at (0.5, 0.38).
        let (dx, dy) = (u - 0.5, (v - 0.38) * 1.15);
        let wobble = 0.06 * fbm(u, v, 6, 3, seed);
        let r = (dx * dx + dy * dy).sqrt();
        if r < 0.32 + wobble {
            let shade = 0.55 + 0.45 * fbm(u, v, 12, 3, seed.wrapping_add(5));
            let light = 0.8 + 0.4 * (0.38 - v).max(-0.3);
            let g = [
                0.12 * shade * light,
                0.42 * shade * light,
                0.1 * shade * light,
            ];
            return [g[0], g[1], g[2], 1.0];
        }
        // Trunk.
        if (u - 0.5).abs() < 0.045 + 0.02 * v && v > 0.55 && v < 0.98 {
            return [0.3, 0.18, 0.08, 1.0];
        }
        [0.0, 0.0, 0.0, 0.0]
    })
}

/// A white disc with alpha `(1 - r²)²` (0 outside the unit radius).
pub fn soft_disc(size: u32) -> Image {
    let s = size as f32;
    Image::from_fn(size, size, ColorSpace::Srgb, |x, y| {
        let dx = (x as f32 + 0.5) / s * 2.0 - 1.0;
        let dy = (y as f32 + 0.5) / s * 2.0 - 1.0;
        let a = (1.0 - (dx * dx + dy * dy)).max(0.0).powi(2);
        [1.0, 1.0, 1.0, a]
    })
}

/// A tuft of grass on a transparent background: `blades` tapering blades rising from the
/// bottom edge, leaning by a random amount, darker at the root.
pub fn grass(size: u32, blades: u32, seed: u32) -> Image {
    let s = size as f32;
    let blades: Vec<(f32, f32, f32, f32)> = (0..blades.max(1))
        .map(|k| {
            let r = |n: u32| hash2(k as i32, n as i32, seed);
            // Root position, lean, height, half-width at the root.
            (
                0.15 + 0.7 * r(1),
                (r(2) - 0.5) * 0.5,
                0.55 + 0.45 * r(3),
                0.025 + 0.02 * r(4),
            )
        })
        .collect();
    Image::from_fn(size, size, ColorSpace::Srgb, |x, y| {
        let u = (x as f32 + 0.5) / s;
        // h: 0 at the bottom row, 1 at the top.
        let h = 1.0 - (y as f32 + 0.5) / s;
        for (k, &(root, lean, height, width)) in blades.iter().enumerate() {
            if h > height {
                continue;
            }
            let t = h / height;
            let centre = root + lean * t * t;
            if (u - centre).abs() < width * (1.0 - t) {
                let shade = 0.55 + 0.45 * t;
                let tone = 0.85 + 0.3 * hash2(k as i32, 7, seed);
                return [0.16 * shade * tone, 0.42 * shade * tone, 0.08 * shade, 1.0];
            }
        }
        [0.0, 0.0, 0.0, 0.0]
    })
}

/// A flame sprite: a teardrop (round base, pointed top), white, its alpha falling from the
/// base towards the tip and the rim.
pub fn flame(size: u32) -> Image {
    let s = size as f32;
    Image::from_fn(size, size, ColorSpace::Srgb, |x, y| {
        let u = (x as f32 + 0.5) / s * 2.0 - 1.0;
        // v: 0 at the bottom row, 1 at the top.
        let v = 1.0 - (y as f32 + 0.5) / s;
        // Half-width of the teardrop at height v: widest at v = 0.3, zero at 0 and 1.
        let width = if v < 0.3 {
            (1.0 - ((0.3 - v) / 0.3).powi(2)).max(0.0).sqrt()
        } else {
            1.0 - (v - 0.3) / 0.7
        } * 0.9;
        let across = if width > 0.0 { u.abs() / width } else { 2.0 };
        let a = (1.0 - across * across).max(0.0) * (1.0 - v).powf(0.7);
        [1.0, 1.0, 1.0, a.clamp(0.0, 1.0)]
    })
}

/// A smoke puff: a soft disc whose alpha is broken up by fBm noise.
pub fn smoke_puff(size: u32, seed: u32) -> Image {
    let s = size as f32;
    Image::from_fn(size, size, ColorSpace::Srgb, |x, y| {
        let (u, v) = ((x as f32 + 0.5) / s, (y as f32 + 0.5) / s);
        let (dx, dy) = (u * 2.0 - 1.0, v * 2.0 - 1.0);
        let disc = (1.0 - (dx * dx + dy * dy)).max(0.0);
        let n = fbm(u, v, 4, 4, seed);
        let a = disc * disc * (0.35 + 0.65 * n) * 1.3;
        [1.0, 1.0, 1.0, a.clamp(0.0, 1.0)]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grass_blades_rise_from_the_bottom_on_a_transparent_background() {
        let img = grass(64, 10, 3);
        let alpha = |x, y| img.texel_linear(x, y)[3];
        let bottom = (0..64).filter(|&x| alpha(x, 63) > 0.5).count();
        let top = (0..64).filter(|&x| alpha(x, 0) > 0.5).count();
        assert!(bottom > 8, "blades have roots ({bottom} texels)");
        assert!(top < bottom / 2, "blades taper ({top} at the top)");
        assert_eq!(alpha(0, 0), 0.0, "transparent background");
    }

    #[test]
    fn checker_alternates_cells() {
        let img = checker(8, 2, [1.0; 3], [0.0; 3]);
        assert_eq!(img.texel_linear(0, 0)[0], 1.0);
        assert_eq!(img.texel_linear(4, 0)[0], 0.0);
        assert_eq!(img.texel_linear(4, 4)[0], 1.0);
    }

    #[test]
    fn noise_is_deterministic_bounded_and_tiles() {
        for i in 0..50 {
            let (u, v) = (i as f32 * 0.137 % 1.0, i as f32 * 0.311 % 1.0);
            let n = fbm(u, v, 4, 5, 1);
            assert!((0.0..=1.0).contains(&n));
            assert_eq!(n, fbm(u, v, 4, 5, 1));
            assert!((fbm(u, 0.0, 4, 5, 1) - fbm(u, 1.0, 4, 5, 1)).abs() < 1e-5);
        }
    }
}
