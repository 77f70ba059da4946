//! Ready-made particle systems. Each preset is one or more [`ParticleSystem`]s with the
//! sprite it is drawn with; positions are relative to the preset's origin.

use glam::{Vec3, Vec4};
use serde::Deserialize;

use super::{
    Burst, Emitter, EmitterShape, Forces, NeighbourRule, ParticleBlend, ParticleSystem, Turbulence,
};

/// The procedural sprites particles can be drawn with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ParticleSprite {
    /// A round blob, `(1 − r²)²` alpha.
    #[default]
    SoftDisc,
    /// A teardrop, bright at its base.
    Flame,
    /// A noisy puff.
    Smoke,
}

/// The named presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// Rising flames (additive), curl-noise turbulence.
    Fire,
    /// A smoke column bent by the wind (alpha, sorted back to front, soft).
    Smoke,
    /// Water jets with the neighbour separation rule (alpha, sorted).
    Fountain,
    /// A burst of fire, sparks under gravity and a smoke cloud.
    Explosion,
    /// Snow falling from a box, drifting with the wind.
    Snow,
}

impl Preset {
    /// Every preset, in documentation order.
    pub const ALL: [Preset; 5] = [
        Preset::Fire,
        Preset::Smoke,
        Preset::Fountain,
        Preset::Explosion,
        Preset::Snow,
    ];

    /// Its name in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Fire => "fire",
            Preset::Smoke => "smoke",
            Preset::Fountain => "fountain",
            Preset::Explosion => "explosion",
            Preset::Snow => "snow",
        }
    }

    /// The systems of the preset (texture indices 0: the caller assigns them from the
    /// sprites).
    pub fn systems(self) -> Vec<(ParticleSystem, ParticleSprite)> {
        match self {
            Preset::Fire => vec![(fire(), ParticleSprite::Flame)],
            Preset::Smoke => vec![(smoke(), ParticleSprite::Smoke)],
            Preset::Fountain => vec![(fountain(), ParticleSprite::SoftDisc)],
            Preset::Explosion => explosion(),
            Preset::Snow => vec![(snow(), ParticleSprite::SoftDisc)],
        }
    }
}

fn rgba(r: f32, g: f32, b: f32, a: f32) -> Vec4 {
    Vec4::new(r, g, b, a)
}

fn fire() -> ParticleSystem {
    ParticleSystem {
        name: "fire".into(),
        capacity: 2048,
        emitters: vec![Emitter {
            shape: EmitterShape::Disc,
            radius: 0.35,
            angle: 15.0,
            speed: [0.4, 1.0],
            lifetime: [0.6, 1.2],
            rate: 1500.0,
            ..Emitter::default()
        }],
        forces: Forces {
            gravity: Vec3::new(0.0, 1.6, 0.0),
            drag: 1.0,
            turbulence: Some(Turbulence {
                strength: 2.0,
                frequency: 2.0,
                speed: 2.0,
            }),
            ..Forces::default()
        },
        color: vec![
            (0.0, rgba(1.0, 0.8, 0.35, 0.0)),
            (0.1, rgba(1.0, 0.6, 0.18, 0.45)),
            (0.6, rgba(0.9, 0.22, 0.05, 0.3)),
            (1.0, rgba(0.3, 0.05, 0.02, 0.0)),
        ],
        size: vec![(0.0, 0.45), (1.0, 0.12)],
        spin: 1.0,
        blend: ParticleBlend::Additive,
        ..ParticleSystem::default()
    }
}

fn smoke() -> ParticleSystem {
    ParticleSystem {
        name: "smoke".into(),
        capacity: 1024,
        emitters: vec![Emitter {
            shape: EmitterShape::Disc,
            radius: 0.3,
            angle: 20.0,
            speed: [0.4, 0.8],
            lifetime: [3.0, 5.0],
            rate: 120.0,
            ..Emitter::default()
        }],
        forces: Forces {
            gravity: Vec3::new(0.0, 0.3, 0.0),
            drag: 0.5,
            wind: Vec3::new(0.4, 0.0, 0.1),
            turbulence: Some(Turbulence {
                strength: 0.5,
                frequency: 0.8,
                speed: 0.5,
            }),
            ..Forces::default()
        },
        color: vec![
            (0.0, rgba(0.2, 0.2, 0.2, 0.0)),
            (0.12, rgba(0.22, 0.22, 0.23, 0.35)),
            (1.0, rgba(0.4, 0.4, 0.42, 0.0)),
        ],
        size: vec![(0.0, 0.35), (1.0, 1.8)],
        spin: 0.3,
        blend: ParticleBlend::Alpha,
        soft: 0.3,
        ..ParticleSystem::default()
    }
}

fn fountain() -> ParticleSystem {
    ParticleSystem {
        name: "fountain".into(),
        capacity: 4096,
        emitters: vec![Emitter {
            shape: EmitterShape::Disc,
            radius: 0.05,
            angle: 13.0,
            speed: [4.8, 5.4],
            lifetime: [1.15, 1.3],
            rate: 3000.0,
            ..Emitter::default()
        }],
        forces: Forces {
            gravity: Vec3::new(0.0, -9.81, 0.0),
            drag: 0.1,
            ..Forces::default()
        },
        neighbours: Some(NeighbourRule {
            radius: 0.08,
            strength: 0.4,
        }),
        color: vec![
            (0.0, rgba(0.55, 0.75, 1.0, 0.7)),
            (0.8, rgba(0.6, 0.8, 1.0, 0.5)),
            (1.0, rgba(0.7, 0.85, 1.0, 0.0)),
        ],
        size: vec![(0.0, 0.06), (1.0, 0.09)],
        blend: ParticleBlend::Alpha,
        ..ParticleSystem::default()
    }
}

fn explosion() -> Vec<(ParticleSystem, ParticleSprite)> {
    let fireball = ParticleSystem {
        name: "explosion fireball".into(),
        capacity: 800,
        seed: 11,
        emitters: vec![Emitter {
            shape: EmitterShape::Sphere,
            radius: 0.25,
            speed: [2.0, 6.0],
            lifetime: [0.5, 1.1],
            bursts: vec![Burst {
                time: 0.0,
                count: 800,
            }],
            ..Emitter::default()
        }],
        forces: Forces {
            gravity: Vec3::new(0.0, 1.0, 0.0),
            drag: 3.0,
            turbulence: Some(Turbulence {
                strength: 1.5,
                frequency: 1.5,
                speed: 1.0,
            }),
            ..Forces::default()
        },
        color: vec![
            (0.0, rgba(1.0, 0.9, 0.6, 0.5)),
            (0.3, rgba(1.0, 0.5, 0.12, 0.35)),
            (1.0, rgba(0.4, 0.06, 0.02, 0.0)),
        ],
        size: vec![(0.0, 0.35), (1.0, 0.9)],
        spin: 1.5,
        blend: ParticleBlend::Additive,
        ..ParticleSystem::default()
    };
    let sparks = ParticleSystem {
        name: "explosion sparks".into(),
        capacity: 600,
        seed: 12,
        emitters: vec![Emitter {
            shape: EmitterShape::Point,
            speed: [5.0, 12.0],
            lifetime: [0.8, 1.6],
            bursts: vec![Burst {
                time: 0.0,
                count: 600,
            }],
            ..Emitter::default()
        }],
        forces: Forces {
            gravity: Vec3::new(0.0, -9.81, 0.0),
            drag: 0.4,
            ..Forces::default()
        },
        color: vec![
            (0.0, rgba(1.0, 0.9, 0.5, 1.0)),
            (1.0, rgba(1.0, 0.3, 0.05, 0.0)),
        ],
        size: vec![(0.0, 0.07), (1.0, 0.03)],
        blend: ParticleBlend::Additive,
        ..ParticleSystem::default()
    };
    let smoke = ParticleSystem {
        name: "explosion smoke".into(),
        capacity: 256,
        seed: 13,
        emitters: vec![Emitter {
            shape: EmitterShape::Sphere,
            radius: 0.6,
            speed: [0.5, 2.0],
            lifetime: [2.5, 4.0],
            bursts: vec![Burst {
                time: 0.1,
                count: 220,
            }],
            ..Emitter::default()
        }],
        forces: Forces {
            gravity: Vec3::new(0.0, 0.5, 0.0),
            drag: 1.5,
            turbulence: Some(Turbulence {
                strength: 0.6,
                frequency: 0.7,
                speed: 0.5,
            }),
            ..Forces::default()
        },
        color: vec![
            (0.0, rgba(0.15, 0.13, 0.12, 0.0)),
            (0.15, rgba(0.18, 0.16, 0.15, 0.7)),
            (1.0, rgba(0.35, 0.34, 0.34, 0.0)),
        ],
        size: vec![(0.0, 0.6), (1.0, 2.2)],
        spin: 0.4,
        blend: ParticleBlend::Alpha,
        soft: 0.4,
        ..ParticleSystem::default()
    };
    vec![
        (smoke, ParticleSprite::Smoke),
        (fireball, ParticleSprite::Flame),
        (sparks, ParticleSprite::SoftDisc),
    ]
}

fn snow() -> ParticleSystem {
    ParticleSystem {
        name: "snow".into(),
        capacity: 6000,
        emitters: vec![Emitter {
            shape: EmitterShape::Box,
            position: Vec3::new(0.0, 6.0, 0.0),
            half_size: Vec3::new(6.0, 0.1, 6.0),
            direction: Vec3::NEG_Y,
            angle: 10.0,
            speed: [0.4, 0.8],
            lifetime: [7.0, 8.0],
            rate: 700.0,
            ..Emitter::default()
        }],
        forces: Forces {
            gravity: Vec3::new(0.0, -1.0, 0.0),
            drag: 1.2,
            wind: Vec3::new(0.4, 0.0, 0.1),
            turbulence: Some(Turbulence {
                strength: 0.4,
                frequency: 0.6,
                speed: 0.4,
            }),
            ..Forces::default()
        },
        color: vec![
            (0.0, rgba(1.0, 1.0, 1.0, 0.0)),
            (0.05, rgba(1.0, 1.0, 1.0, 0.9)),
            (0.9, rgba(1.0, 1.0, 1.0, 0.9)),
            (1.0, rgba(1.0, 1.0, 1.0, 0.0)),
        ],
        size: vec![(0.0, 0.07), (1.0, 0.07)],
        spin: 0.5,
        blend: ParticleBlend::Additive,
        ..ParticleSystem::default()
    }
}

/// Scales a system in space by `s` (positions, extents, speeds, accelerations, sizes; the
/// turbulence frequency by 1/s), so it looks the same, bigger or smaller.
pub fn scale_space(system: &mut ParticleSystem, s: f32) {
    for e in &mut system.emitters {
        e.position *= s;
        e.radius *= s;
        e.half_size *= s;
        e.speed = e.speed.map(|v| v * s);
    }
    let f = &mut system.forces;
    f.gravity *= s;
    f.wind *= s;
    if let Some(a) = &mut f.attractor {
        a.position *= s;
        a.strength *= s * s * s;
    }
    if let Some(t) = &mut f.turbulence {
        t.strength *= s;
        t.frequency /= s;
    }
    if let Some(n) = &mut system.neighbours {
        n.radius *= s;
        n.strength *= s;
    }
    for stop in &mut system.size {
        stop.1 *= s;
    }
    system.soft *= s;
}

/// Multiplies rates, bursts and the capacity by `k` (the capacity rounded up).
pub fn scale_amount(system: &mut ParticleSystem, k: f32) {
    for e in &mut system.emitters {
        e.rate *= k;
        for b in &mut e.bursts {
            b.count = (b.count as f32 * k).round() as u32;
        }
    }
    system.capacity = ((system.capacity as f64 * k as f64).ceil() as u32).max(1);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_is_valid_at_several_scales_and_amounts() {
        for p in Preset::ALL {
            for (s, k) in [(1.0, 1.0), (0.5, 2.0), (3.0, 0.25)] {
                for (mut sys, _) in p.systems() {
                    scale_space(&mut sys, s);
                    scale_amount(&mut sys, k);
                    sys.validate()
                        .unwrap_or_else(|e| panic!("{} ×{s} ×{k}: {e}", p.name()));
                }
            }
        }
    }
}
