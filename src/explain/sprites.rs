//! The CPU reference of the sprites over a pixel (techniques.md §7): each sprite whose
//! rectangle holds the pixel's centre, in the order they are drawn, its texel there read
//! with the texture's own filter, blended over what the frame held (wgpu's
//! `ALPHA_BLENDING`, in the frame's linear colour, before tone mapping).

use glam::{Vec2, Vec4, Vec4Swizzles};

use super::Step;
use super::chain::v4;
use crate::assets::Image;
use crate::gpu::{SamplerOptions, TextureFilter, TextureWrap};
use crate::scene::SceneData;

/// What the sprite chain found over a pixel.
pub struct SpritePrediction {
    /// The last sprite drawn over the pixel (its index in `SceneData::sprites`).
    pub top: usize,
    /// The colour after the sprites (linear, alpha).
    pub color: Vec4,
    /// One step a sprite.
    pub steps: Vec<Step>,
}

/// The texel a filter reads at `uv` of `image` (one mip level: sprites are drawn 1:1 or
/// magnified, so their sampler never minifies): the nearest texel, or the bilinear mix of
/// the four around it, each axis wrapped by the sampler's mode.
pub(super) fn sample_image(image: &Image, options: &SamplerOptions, uv: Vec2) -> Vec4 {
    let (w, h) = (image.width.max(1) as i64, image.height.max(1) as i64);
    let wrap = |i: i64, n: i64, mode: TextureWrap| -> u32 {
        (match mode {
            TextureWrap::Repeat => i.rem_euclid(n),
            TextureWrap::Clamp => i.clamp(0, n - 1),
            TextureWrap::Mirror => {
                let m = i.rem_euclid(2 * n);
                if m < n { m } else { 2 * n - 1 - m }
            }
        }) as u32
    };
    let (wrap_u, wrap_v) = (options.wrap, options.wrap_v.unwrap_or(options.wrap));
    let texel =
        |x: i64, y: i64| Vec4::from(image.texel_linear(wrap(x, w, wrap_u), wrap(y, h, wrap_v)));
    let p = uv * Vec2::new(w as f32, h as f32);
    match options.filter {
        TextureFilter::Nearest => texel(p.x.floor() as i64, p.y.floor() as i64),
        TextureFilter::Linear => {
            let q = p - Vec2::splat(0.5);
            let (x0, y0) = (q.x.floor(), q.y.floor());
            let f = q - Vec2::new(x0, y0);
            let (x0, y0) = (x0 as i64, y0 as i64);
            let top = texel(x0, y0).lerp(texel(x0 + 1, y0), f.x);
            let bottom = texel(x0, y0 + 1).lerp(texel(x0 + 1, y0 + 1), f.x);
            top.lerp(bottom, f.y)
        }
    }
}

/// The sprites over `pixel`, drawn over `below` (the linear colour the chain predicts for
/// the frame under them); `None` where none covers the pixel.
pub fn predict(data: &SceneData, pixel: (u32, u32), below: Vec4) -> Option<SpritePrediction> {
    let centre = Vec2::new(pixel.0 as f32 + 0.5, pixel.1 as f32 + 0.5);
    let mut color = below;
    let mut steps = Vec::new();
    let mut top = None;
    for (k, sprite) in data.sprites.iter().enumerate() {
        let Some(texture) = data.textures.get(sprite.texture) else {
            continue;
        };
        let scale = sprite.scale.max(1) as f32;
        let size = Vec2::new(texture.image.width as f32, texture.image.height as f32) * scale;
        let uv = (centre - sprite.position) / size.max(Vec2::ONE);
        if uv.cmplt(Vec2::ZERO).any() || uv.cmpge(Vec2::ONE).any() {
            continue;
        }
        let s = sample_image(&texture.image, &texture.sampler, uv);
        let a = s.w;
        let out = (s.xyz() * a + color.xyz() * (1.0 - a)).extend(a + color.w * (1.0 - a));
        let texel =
            (uv * Vec2::new(texture.image.width as f32, texture.image.height as f32)).floor();
        steps.push(Step::new(
            "7",
            "Sprite",
            "uv = (pixel + ½ − position) / (size·scale), texel = texture(uv) at level 0; c_out = α·texel + (1 − α)·c_frame",
            vec![
                ("sprite".into(), format!("{k} (texture \"{}\")", texture.name)),
                (
                    "position, size·scale".into(),
                    format!(
                        "({:.1}, {:.1}), {}×{}",
                        sprite.position.x, sprite.position.y, size.x, size.y
                    ),
                ),
                ("uv".into(), format!("({:.4}, {:.4})", uv.x, uv.y)),
                (
                    "texel index".into(),
                    format!("({}, {})", texel.x as u32, texel.y as u32),
                ),
                (
                    "filter".into(),
                    format!("{:?}", texture.sampler.filter).to_lowercase(),
                ),
                ("texel (CPU)".into(), v4(s)),
                ("c_frame".into(), v4(color)),
                ("c_out".into(), v4(out)),
            ],
        ));
        color = out;
        top = Some(k);
    }
    Some(SpritePrediction {
        top: top?,
        color,
        steps,
    })
}
