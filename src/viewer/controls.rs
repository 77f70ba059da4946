//! What the viewer's panel can change, as data: a [`Controls`] value applied to the scene as
//! loaded gives the scene drawn ([`apply`]). The panel edits a `Controls`; tests call the same
//! function, so toggling a technique off and on again gives back the scene exactly.

use crate::scene::{EnvMapping, SceneData};
use crate::techniques::billboard::BillboardMode;
use crate::techniques::dynamic_cube::RefreshPolicy;
use crate::techniques::impostor::ImpostorAtlas;

/// A technique that can be switched off in the viewer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Technique {
    /// The skybox (techniques.md §3).
    Skybox,
    /// Cube, sphere and matcap environment mapping (techniques.md §2a, 2b).
    EnvironmentMaps,
    /// Dynamic cube maps (techniques.md §2c).
    Probes,
    /// Planar mirrors (techniques.md §2d).
    Mirrors,
    /// Texture splatting (techniques.md §1).
    Splatting,
    /// Bump mapping (techniques.md §4).
    Bump,
    /// Normal mapping (techniques.md §5).
    NormalMaps,
    /// Displacement mapping (techniques.md §6).
    Displacement,
    /// Billboards (techniques.md §7).
    Billboards,
    /// Sprites (techniques.md §7).
    Sprites,
    /// Impostors (techniques.md §8).
    Impostors,
    /// The lens flare (techniques.md §9).
    LensFlare,
    /// Particle systems (techniques.md §10).
    Particles,
}

impl Technique {
    /// Every technique, in panel order.
    pub const ALL: [Technique; 13] = [
        Technique::Skybox,
        Technique::EnvironmentMaps,
        Technique::Probes,
        Technique::Mirrors,
        Technique::Splatting,
        Technique::Bump,
        Technique::NormalMaps,
        Technique::Displacement,
        Technique::Billboards,
        Technique::Sprites,
        Technique::Impostors,
        Technique::LensFlare,
        Technique::Particles,
    ];

    /// Its label in the panel.
    pub fn label(self) -> &'static str {
        match self {
            Technique::Skybox => "skybox",
            Technique::EnvironmentMaps => "environment maps",
            Technique::Probes => "dynamic cube maps",
            Technique::Mirrors => "planar mirrors",
            Technique::Splatting => "texture splatting",
            Technique::Bump => "bump mapping",
            Technique::NormalMaps => "normal mapping",
            Technique::Displacement => "displacement mapping",
            Technique::Billboards => "billboards",
            Technique::Sprites => "sprites",
            Technique::Impostors => "impostors",
            Technique::LensFlare => "lens flare",
            Technique::Particles => "particles",
        }
    }

    /// Its name in [`crate::techniques::registry::REGISTRY`] (`switch`).
    pub fn id(self) -> &'static str {
        match self {
            Technique::Skybox => "skybox",
            Technique::EnvironmentMaps => "environment-maps",
            Technique::Probes => "probes",
            Technique::Mirrors => "mirrors",
            Technique::Splatting => "splatting",
            Technique::Bump => "bump",
            Technique::NormalMaps => "normal-maps",
            Technique::Displacement => "displacement",
            Technique::Billboards => "billboards",
            Technique::Sprites => "sprites",
            Technique::Impostors => "impostors",
            Technique::LensFlare => "lens-flare",
            Technique::Particles => "particles",
        }
    }

    /// Whether `data` uses it.
    pub fn present_in(self, data: &SceneData) -> bool {
        let materials = || data.materials.iter();
        match self {
            Technique::Skybox => data.environment.as_ref().is_some_and(|e| e.skybox),
            Technique::EnvironmentMaps => materials().any(|m| {
                matches!(
                    m.environment,
                    EnvMapping::Cube | EnvMapping::Sphere | EnvMapping::Matcap
                )
            }),
            Technique::Probes => data.objects.iter().any(|o| o.probe.is_some()),
            Technique::Mirrors => data.objects.iter().any(|o| o.mirror.is_some()),
            Technique::Splatting => materials().any(|m| m.detail.splat.is_some()),
            Technique::Bump => materials().any(|m| m.detail.bump_strength != 0.0),
            Technique::NormalMaps => materials().any(|m| m.detail.normal_map.is_some()),
            Technique::Displacement => materials().any(|m| m.detail.displacement.is_some()),
            Technique::Billboards => !data.billboards.is_empty(),
            Technique::Sprites => !data.sprites.is_empty(),
            Technique::Impostors => !data.impostors.is_empty(),
            Technique::LensFlare => data.lens_flare.is_some(),
            Technique::Particles => !data.particles.is_empty(),
        }
    }
}

/// What the panel sets. Multipliers are relative to the scene file (1 = as loaded); `None`
/// keeps the scene's own setting.
#[derive(Debug, Clone, PartialEq)]
pub struct Controls {
    /// Techniques switched off.
    pub off: Vec<Technique>,
    /// Bump strength multiplier.
    pub bump_strength: f32,
    /// Displacement scale multiplier.
    pub displacement_scale: f32,
    /// Refresh policy of every dynamic cube map.
    pub probe_refresh: Option<RefreshPolicy>,
    /// Mirror reuse thresholds (eye distance, view angle in degrees).
    pub mirror_reuse: Option<(f32, f32)>,
    /// Orientation of every billboard group.
    pub billboard_mode: Option<BillboardMode>,
    /// Impostor re-capture angle, degrees.
    pub impostor_angle: Option<f32>,
    /// Impostor views: one re-captured view (0 or 1) or an octahedral atlas of that many
    /// cells per side, for every group (`None`: as the scene says).
    pub impostor_atlas: Option<u32>,
    /// Particle emission multiplier (rates and bursts; capacities grow to fit).
    pub particle_rate: f32,
    /// What the view shows: the shaded scene or a technique's math (set on the renderer,
    /// not on the scene).
    pub debug: crate::render::DebugView,
}

impl Default for Controls {
    fn default() -> Self {
        Controls {
            off: Vec::new(),
            bump_strength: 1.0,
            displacement_scale: 1.0,
            probe_refresh: None,
            mirror_reuse: None,
            billboard_mode: None,
            impostor_angle: None,
            impostor_atlas: None,
            particle_rate: 1.0,
            debug: crate::render::DebugView::None,
        }
    }
}

impl Controls {
    /// Whether `t` is on.
    pub fn is_on(&self, t: Technique) -> bool {
        !self.off.contains(&t)
    }

    /// Switches `t` on or off.
    pub fn set(&mut self, t: Technique, on: bool) {
        self.off.retain(|x| *x != t);
        if !on {
            self.off.push(t);
        }
    }
}

/// The scene drawn: `base` (as loaded) with `controls` applied. A function of its inputs, so
/// the same controls always give the same scene.
pub fn apply(base: &SceneData, controls: &Controls) -> SceneData {
    let mut data = base.clone();
    let on = |t| controls.is_on(t);
    if !on(Technique::Skybox)
        && let Some(env) = &mut data.environment
    {
        env.skybox = false;
    }
    for m in &mut data.materials {
        if !on(Technique::EnvironmentMaps)
            && matches!(
                m.environment,
                EnvMapping::Cube | EnvMapping::Sphere | EnvMapping::Matcap
            )
        {
            m.environment = EnvMapping::None;
        }
        let d = &mut m.detail;
        if !on(Technique::Splatting) {
            d.splat = None;
        }
        d.bump_strength *= if on(Technique::Bump) {
            controls.bump_strength
        } else {
            0.0
        };
        if !on(Technique::NormalMaps) {
            d.normal_map = None;
        }
        d.displacement = match d.displacement {
            Some((scale, bias)) if on(Technique::Displacement) => Some((
                scale * controls.displacement_scale,
                bias * controls.displacement_scale,
            )),
            _ => None,
        };
    }
    for o in &mut data.objects {
        if !on(Technique::Probes) {
            o.probe = None;
        } else if let (Some(p), Some(policy)) = (&mut o.probe, controls.probe_refresh) {
            p.refresh = policy;
        }
        if !on(Technique::Mirrors) {
            o.mirror = None;
        } else if let (Some(m), Some((distance, angle))) = (&mut o.mirror, controls.mirror_reuse) {
            m.reuse.max_distance = distance;
            m.reuse.max_angle_deg = angle;
        }
    }
    if !on(Technique::Billboards) {
        data.billboards.clear();
    } else if let Some(mode) = controls.billboard_mode {
        for g in &mut data.billboards {
            g.mode = mode;
            g.quads = if mode == BillboardMode::CrossedAxial {
                g.quads.max(2)
            } else {
                1
            };
        }
    }
    if !on(Technique::Sprites) {
        data.sprites.clear();
    }
    if !on(Technique::Impostors) {
        data.impostors.clear();
    } else {
        for g in &mut data.impostors {
            if let Some(angle) = controls.impostor_angle {
                g.settings.max_angle_deg = angle;
            }
            if let Some(cells) = controls.impostor_atlas {
                let layout = g.settings.atlas.map(|a| a.layout).unwrap_or_default();
                g.settings.atlas = (cells >= 2).then_some(ImpostorAtlas {
                    cells: cells.min(16),
                    layout,
                });
            }
        }
    }
    if !on(Technique::LensFlare) {
        data.lens_flare = None;
    }
    for p in &mut data.particles {
        if !on(Technique::Particles) {
            p.visible = false;
        }
        if controls.particle_rate != 1.0 {
            crate::techniques::particles::presets::scale_amount(p, controls.particle_rate);
        }
    }
    data
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_controls_leave_the_scene_as_loaded_and_set_round_trips() {
        let base = crate::scenes::load_builtin("bump-normal-displace").expect("scene");
        assert_eq!(
            format!("{:?}", apply(&base, &Controls::default()).materials),
            format!("{:?}", base.materials)
        );
        let mut c = Controls::default();
        c.set(Technique::Bump, false);
        assert!(!c.is_on(Technique::Bump));
        assert!(!Technique::Bump.present_in(&apply(&base, &c)));
        c.set(Technique::Bump, true);
        assert_eq!(c, Controls::default());
    }

    #[test]
    fn the_impostor_views_control_switches_between_one_view_and_an_atlas() {
        let base = crate::scenes::load_builtin("impostor-atlas").expect("scene");
        assert_eq!(base.impostors[0].settings.atlas, None);
        assert!(base.impostors[1].settings.atlas.is_some());
        let c = Controls {
            impostor_atlas: Some(8),
            ..Controls::default()
        };
        for g in apply(&base, &c).impostors {
            assert_eq!(g.settings.atlas.map(|a| a.cells), Some(8));
        }
        let c = Controls {
            impostor_atlas: Some(0),
            ..Controls::default()
        };
        assert!(
            apply(&base, &c)
                .impostors
                .iter()
                .all(|g| g.settings.atlas.is_none())
        );
    }
}
