//! The CPU reference of the particles over a pixel (techniques.md §10), from the systems'
//! slots as the GPU's simulation left them for the frame (read back: position, velocity,
//! age, lifetime, and an alpha system's back-to-front order): for each slot in the order
//! the frame draws it, its view-plane quad (`quad_corners`), where the pixel ray meets it
//! and the uv there, the depth test against the scene, the sprite × the colour over life,
//! the soft fade, and the blend, each fragment's result stored as the frame's format
//! stores it (an 8-bit sRGB target rounds every blend, by the adapter's own conversions,
//! `gpu::SrgbStore`; the HDR frame rounds to half floats).

use glam::{Mat4, Vec2, Vec3, Vec4, Vec4Swizzles};

use super::Step;
use super::cards::{camera_view, pixel_ray};
use super::chain::{v3, v4};
use crate::gpu::SrgbStore;
use crate::render::probe::PixelProbe;
use crate::scene::{SceneData, TextureData};
use crate::techniques::particles::readback::ParticleState;
use crate::techniques::particles::{ParticleBlend, ParticleSystem, gradient, quad_corners};

/// The most slots of one system the CPU walks for a pixel (`particles-million`'s million
/// among them: 32 MB read back and walked in about a second); a larger system is named
/// among what the explanation leaves out.
pub const MAX_EXPLAINED_SLOTS: u32 = 1 << 20;

/// The browser page's bound: it reads the slots back every probed frame, on a software
/// GPU, so it walks systems of at most 131,072 slots.
pub const MAX_EXPLAINED_SLOTS_IN_PAGE: u32 = 1 << 17;

/// What the particle chain found over a pixel.
pub struct ParticlePrediction {
    pub color: Vec4,
    /// One step a system that reaches the pixel.
    pub steps: Vec<Step>,
    /// Particle fragments blended at the pixel.
    pub fragments: usize,
}

/// How the frame's target stores a colour after each blend: an 8-bit sRGB byte by the
/// adapter's own conversions (`srgb`: llvmpipe's approximate ones add up over dozens of
/// blends), or for the HDR frame a half float.
fn store(c: Vec4, hdr: bool, srgb: SrgbStore) -> Vec4 {
    if hdr {
        return Vec4::from_array(c.to_array().map(|v| half::f16::from_f32(v).to_f32()));
    }
    Vec4::new(
        srgb.store(c.x),
        srgb.store(c.y),
        srgb.store(c.z),
        (c.w.clamp(0.0, 1.0) * 255.0).round() / 255.0,
    )
}

/// The texel a trilinear (or nearest) sampler reads at `uv` at level of detail `lod`
/// from `levels` (the mip chain the GPU was given), each axis repeating.
fn sample_lod(texture: &TextureData, levels: &[crate::assets::Image], uv: Vec2, lod: f32) -> Vec4 {
    let nearest = texture.sampler.filter == crate::gpu::TextureFilter::Nearest;
    let at_level = |k: usize| {
        let image = &levels[k.min(levels.len() - 1)];
        super::sprites::sample_image(image, &texture.sampler, uv)
    };
    if levels.len() <= 1 || lod <= 0.0 {
        return at_level(0);
    }
    let lod = lod.min((levels.len() - 1) as f32);
    if nearest {
        return at_level(lod.round() as usize);
    }
    let k = lod.floor();
    at_level(k as usize).lerp(at_level(k as usize + 1), lod - k)
}

/// One particle fragment at the pixel.
struct Fragment {
    slot: u32,
    life_t: f32,
    uv: Vec2,
    sprite: Vec4,
    color_over_life: Vec4,
    fade: f32,
    contribution: Vec3,
}

/// Where the ray meets the quad `corners` (strip order): the corner coordinates `c` in
/// 0..1 and the point, or `None` outside it.
fn quad_hit(corners: &[Vec3; 4], (ro, rd): (Vec3, Vec3)) -> Option<(Vec2, Vec3)> {
    let right = corners[1] - corners[0];
    let up = corners[2] - corners[0];
    let n = right.cross(up);
    let facing = rd.dot(n);
    if facing.abs() < 1e-12 {
        return None;
    }
    let t = (corners[0] - ro).dot(n) / facing;
    if t <= 0.0 {
        return None;
    }
    let p = ro + rd * t;
    let d = p - corners[0];
    let c = Vec2::new(
        d.dot(right) / right.length_squared(),
        d.dot(up) / up.length_squared(),
    );
    (c.cmpge(Vec2::ZERO).all() && c.cmplt(Vec2::ONE).all()).then_some((c, p))
}

/// The sprite at `uv`: the soft disc `(1 − r²)²` or the texture at the level the quad's
/// size on screen gives (the GPU's derivatives: uv's change to the next pixel).
fn sprite_at(
    system: &ParticleSystem,
    texture: Option<(&TextureData, &[crate::assets::Image])>,
    uv: Vec2,
    uv_step: (Vec2, Vec2),
) -> Vec4 {
    match texture {
        Some((t, levels)) if !system.disc => {
            let size = Vec2::new(t.image.width as f32, t.image.height as f32);
            let rho = (uv_step.0 * size).length().max((uv_step.1 * size).length());
            sample_lod(t, levels, uv, rho.max(1e-12).log2())
        }
        _ => {
            let d = uv * 2.0 - Vec2::ONE;
            let a = (1.0 - d.dot(d)).max(0.0);
            Vec4::new(1.0, 1.0, 1.0, a * a)
        }
    }
}

/// The particles over `probe`'s pixel, blended over `below` (the linear colour the frame
/// holds there before them) in front of the window depth `scene_depth` (the opaque
/// stage's: 1 where nothing was drawn); `hdr`: the frame is half floats.
pub fn predict(
    probe: &PixelProbe,
    data: &SceneData,
    states: &[ParticleState],
    (below, scene_depth): (Vec4, f32),
    hdr: bool,
) -> Option<ParticlePrediction> {
    let view = camera_view(probe);
    let view_proj = Mat4::from_cols_array_2d(&probe.frame.view_proj);
    let ortho = probe.frame.light_count[1] == 1;
    let [_, _, p22, p32] = probe.frame.viewport;
    let view_depth = |p: Vec3| {
        let clip = view_proj * p.extend(1.0);
        if ortho { (p32 - clip.z) / p22 } else { clip.w }
    };
    let scene_view_depth = if ortho {
        (p32 - scene_depth) / p22
    } else {
        p32 / (scene_depth + p22)
    };
    let rays = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)].map(|(dx, dy)| pixel_ray(probe, (dx, dy)));
    let mut color = store(below, hdr, probe.srgb);
    let mut steps = Vec::new();
    let mut fragments = 0;
    for state in states {
        let Some(system) = data.particles.get(state.system).filter(|s| s.visible) else {
            continue;
        };
        let texture = data.textures.get(system.texture).map(|t| {
            let levels = if t.sampler.mipmaps {
                crate::gpu::generate_mip_chain(&t.image)
            } else {
                vec![t.image.clone()]
            };
            (t, levels)
        });
        let texture = texture.as_ref().map(|(t, l)| (*t, l.as_slice()));
        let n = state.particles.len() as u32;
        let drawn: Box<dyn Iterator<Item = u32>> = match &state.order {
            Some(order) => Box::new(order.iter().copied().take(n as usize)),
            None => Box::new(0..n),
        };
        let mut hits: Vec<Fragment> = Vec::new();
        for slot in drawn {
            let Some(p) = state.particles.get(slot as usize).filter(|p| p.alive()) else {
                continue;
            };
            let corners = quad_corners(system, slot, p, &view);
            let Some((c, point)) = quad_hit(&corners, rays[0]) else {
                continue;
            };
            // The depth test (less than the scene's, no writes).
            let clip = view_proj * point.extend(1.0);
            if clip.z / clip.w >= scene_depth {
                continue;
            }
            let uv = Vec2::new(c.x, 1.0 - c.y);
            let neighbour = |k: usize| {
                quad_hit(&corners, rays[k])
                    .map_or(Vec2::ZERO, |(c2, _)| Vec2::new(c2.x, 1.0 - c2.y) - uv)
            };
            let sprite = sprite_at(system, texture, uv, (neighbour(1), neighbour(2)));
            let life_t = (p.age / p.lifetime).clamp(0.0, 1.0);
            let color_over_life = gradient(&system.color, life_t);
            let fade = if system.soft > 0.0 {
                ((scene_view_depth - view_depth(point)) / system.soft).clamp(0.0, 1.0)
            } else {
                1.0
            };
            let s = sprite * color_over_life;
            let a = s.w * fade;
            let before = color;
            color = store(
                match system.blend {
                    ParticleBlend::Additive => (color.xyz() + s.xyz() * a).extend(color.w),
                    ParticleBlend::Alpha => {
                        (s.xyz() * a + color.xyz() * (1.0 - a)).extend(a + color.w * (1.0 - a))
                    }
                },
                hdr,
                probe.srgb,
            );
            hits.push(Fragment {
                slot,
                life_t,
                uv,
                sprite,
                color_over_life,
                fade,
                contribution: color.xyz() - before.xyz(),
            });
        }
        if hits.is_empty() {
            continue;
        }
        fragments += hits.len();
        let mut values = vec![
            (
                "system".into(),
                format!("{} \"{}\"", state.system, system.name),
            ),
            (
                "blend".into(),
                match system.blend {
                    ParticleBlend::Additive => "additive: c += α·c_p".into(),
                    ParticleBlend::Alpha => {
                        "alpha, back to front: c = α·c_p + (1 − α)·c".to_string()
                    }
                },
            ),
            ("fragments at the pixel".into(), hits.len().to_string()),
            (
                "each blend stored as".into(),
                if hdr {
                    "half floats (the HDR frame)".to_string()
                } else {
                    format!("8-bit sRGB by {}", probe.srgb.name())
                },
            ),
        ];
        // The strongest few, in the order drawn.
        let mut strongest: Vec<&Fragment> = hits.iter().collect();
        strongest.sort_by(|a, b| {
            b.contribution
                .abs()
                .element_sum()
                .total_cmp(&a.contribution.abs().element_sum())
        });
        strongest.truncate(4);
        strongest.sort_by_key(|f| f.slot);
        for f in strongest {
            let p = &state.particles[f.slot as usize];
            values.push((
                format!("slot {}", f.slot),
                format!(
                    "age {:.3} s of {:.3} s (t = {:.3}), position {}, velocity {}, colour at its age {}, uv ({:.3}, {:.3}), sprite {}, fade {:.3}, adds {}",
                    p.age,
                    p.lifetime,
                    f.life_t,
                    v3(Vec3::from(p.position)),
                    v3(Vec3::from(p.velocity)),
                    v4(f.color_over_life),
                    f.uv.x,
                    f.uv.y,
                    v4(f.sprite),
                    f.fade,
                    v3(f.contribution)
                ),
            ));
        }
        values.push(("c after the system".into(), v4(color)));
        steps.push(Step::new(
            "10",
            "Particles",
            "each slot alive, in draw order: its view-plane quad (size and colour over life, turned by spin·age + its start angle), c_p = sprite(uv)·colour(t), α = c_p.a·fade, fade = clamp((d_scene − d)/soft, 0, 1); blended and stored",
            values,
        ));
    }
    (fragments > 0).then_some(ParticlePrediction {
        color,
        steps,
        fragments,
    })
}
