//! `[[particles]]` → [`ParticleSystem`]s: a preset's systems (or one default system), the
//! given fields laid over them, then scale, amount, position, capacity and seed.

use glam::{Vec3, Vec4};
use toml::Spanned;

use super::desc::{EmitterDesc, ParticlesDesc};
use super::{Locator, TextureData};
use crate::assets::procedural;
use crate::error::Result;
use crate::gpu::SamplerOptions;
use crate::techniques::particles::presets::{ParticleSprite, scale_amount, scale_space};
use crate::techniques::particles::{
    Attractor, Burst, Emitter, NeighbourRule, ParticleSystem, Turbulence,
};

/// Side of the procedural particle sprites.
const SPRITE_SIZE: u32 = 64;

fn sprite_kind(name: &str) -> Option<ParticleSprite> {
    match name {
        "soft_disc" => Some(ParticleSprite::SoftDisc),
        "flame" => Some(ParticleSprite::Flame),
        "smoke" => Some(ParticleSprite::Smoke),
        _ => None,
    }
}

/// The name of a procedural sprite's texture.
fn sprite_name(kind: ParticleSprite) -> String {
    format!("particle sprite {kind:?}")
}

/// The texture index of a procedural sprite, generating it the first time.
fn sprite_texture(kind: ParticleSprite, textures: &mut Vec<TextureData>) -> usize {
    let name = sprite_name(kind);
    if let Some(i) = textures.iter().position(|t| t.name == name) {
        return i;
    }
    let image = match kind {
        ParticleSprite::SoftDisc => procedural::soft_disc(SPRITE_SIZE),
        ParticleSprite::Flame => procedural::flame(SPRITE_SIZE),
        ParticleSprite::Smoke => procedural::smoke_puff(SPRITE_SIZE, 7),
    };
    textures.push(TextureData {
        name,
        image,
        sampler: SamplerOptions::default(),
    });
    textures.len() - 1
}

fn emitter(d: &EmitterDesc) -> Emitter {
    Emitter {
        shape: d.shape,
        position: Vec3::from(d.position),
        direction: Vec3::from(d.direction),
        angle: d.angle,
        radius: d.radius,
        half_size: Vec3::from(d.half_size),
        speed: d.speed,
        lifetime: d.lifetime,
        rate: d.rate,
        bursts: d
            .bursts
            .iter()
            .map(|b| Burst {
                time: b.time,
                count: b.count,
            })
            .collect(),
    }
}

/// Lays the fields given in `d` over `s`.
fn apply_overrides(d: &ParticlesDesc, s: &mut ParticleSystem) {
    if let Some(b) = d.blend {
        s.blend = b;
    }
    if let Some(c) = &d.color {
        s.color = c
            .iter()
            .map(|c| (c[0], Vec4::new(c[1], c[2], c[3], c[4])))
            .collect();
    }
    if let Some(z) = &d.size {
        s.size = z.iter().map(|z| (z[0], z[1])).collect();
    }
    if let Some(spin) = d.spin {
        s.spin = spin.to_radians();
    }
    if let Some(soft) = d.soft {
        s.soft = soft;
    }
    if let Some(dt) = d.time_step {
        s.time_step = dt;
    }
    if let Some(v) = d.visible {
        s.visible = v;
    }
    let f = &mut s.forces;
    if let Some(g) = d.gravity {
        f.gravity = Vec3::from(g);
    }
    if let Some(k) = d.drag {
        f.drag = k;
    }
    if let Some(w) = d.wind {
        f.wind = Vec3::from(w);
    }
    if let Some(a) = &d.attractor {
        f.attractor = (a.strength != 0.0).then(|| Attractor {
            position: Vec3::from(a.position),
            strength: a.strength,
        });
    }
    if let Some(t) = &d.turbulence {
        f.turbulence = (t.strength != 0.0).then_some(Turbulence {
            strength: t.strength,
            frequency: t.frequency,
            speed: t.speed,
        });
    }
    if let Some(n) = &d.neighbours {
        s.neighbours = (n.strength != 0.0).then_some(NeighbourRule {
            radius: n.radius,
            strength: n.strength,
        });
    }
}

/// Builds the systems of `[[particles]]` entry `i`.
pub(super) fn build_particles(
    p: &Spanned<ParticlesDesc>,
    i: usize,
    names: &[String],
    textures: &mut Vec<TextureData>,
    loc: &Locator,
) -> Result<Vec<ParticleSystem>> {
    let d = p.get_ref();
    let field = format!("particles[{i}]");
    let err = |m: String| loc.error(p.span(), format!("{field}: {m}"));
    // `position`, `scale` and `amount` are held to their ranges at parse time (`ranges`).
    let mut systems = match d.preset {
        Some(preset) => preset.systems(),
        None => {
            if d.emitters.as_ref().is_none_or(|e| e.is_empty()) {
                return Err(err(
                    "expected a `preset` or at least one [[particles.emitters]]".into(),
                ));
            }
            vec![(ParticleSystem::default(), ParticleSprite::SoftDisc)]
        }
    };
    let sprite = match &d.sprite {
        Some(s) => Some(match names.iter().position(|n| n == s.get_ref()) {
            Some(t) => t,
            None => match sprite_kind(s.get_ref()) {
                Some(kind) => sprite_texture(kind, textures),
                None => {
                    return Err(loc.error(
                        s.span(),
                        format!(
                            "{field}.sprite: expected \"soft_disc\", \"flame\", \"smoke\" or a texture name, got {:?}",
                            s.get_ref()
                        ),
                    ));
                }
            },
        }),
        None => None,
    };
    let count = systems.len();
    let mut out = Vec::with_capacity(count);
    for (k, (mut s, kind)) in systems.drain(..).enumerate() {
        apply_overrides(d, &mut s);
        if k == 0
            && let Some(emitters) = &d.emitters
        {
            s.emitters = emitters.iter().map(emitter).collect();
        }
        scale_space(&mut s, d.scale);
        scale_amount(&mut s, d.amount);
        let offset = Vec3::from(d.position);
        for e in &mut s.emitters {
            e.position += offset;
        }
        if let Some(a) = &mut s.forces.attractor {
            a.position += offset;
        }
        if let Some(c) = d.capacity {
            s.capacity = c;
        }
        if let Some(seed) = d.seed {
            s.seed = seed.wrapping_add(k as u32);
        }
        if let Some(name) = &d.name {
            s.name = if count > 1 {
                format!("{name} {k}")
            } else {
                name.clone()
            };
        }
        s.texture = sprite.unwrap_or_else(|| sprite_texture(kind, textures));
        s.disc = textures[s.texture].name == sprite_name(ParticleSprite::SoftDisc);
        s.validate().map_err(|m| {
            if count > 1 {
                err(format!("{} (system {k} of the preset): {m}", s.name))
            } else {
                err(m)
            }
        })?;
        out.push(s);
    }
    Ok(out)
}
