//! What the viewer's panel can change, as data: a [`Controls`] value applied to the scene as
//! loaded gives the scene drawn ([`apply`]). The panel edits a `Controls`; tests call the same
//! function, so toggling a technique off and on again gives back the scene exactly.

use crate::scene::SceneData;
use crate::techniques::billboard::BillboardMode;
use crate::techniques::dynamic_cube::RefreshPolicy;
use crate::techniques::impostor::ImpostorAtlas;
pub use crate::techniques::registry::{Switch, switch, switches};

/// What the panel sets. Multipliers are relative to the scene file (1 = as loaded); `None`
/// keeps the scene's own setting.
#[derive(Debug, Clone, PartialEq)]
pub struct Controls {
    /// Techniques switched off ([`Switch::id`]s).
    pub off: Vec<&'static str>,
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
    /// Shadow settings replacing a casting light's: (light index, settings).
    pub shadows: Vec<(usize, crate::techniques::shadows::ShadowSettings)>,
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
            shadows: Vec::new(),
            debug: crate::render::DebugView::None,
        }
    }
}

impl Controls {
    /// Whether `t` is on.
    pub fn is_on(&self, t: &Switch) -> bool {
        !self.off.contains(&t.id)
    }

    /// Switches `t` on or off.
    pub fn set(&mut self, t: &Switch, on: bool) {
        self.off.retain(|x| *x != t.id);
        if !on {
            self.off.push(t.id);
        }
    }
}

/// The scene drawn: `base` (as loaded) with `controls` applied. A function of its inputs, so
/// the same controls always give the same scene.
pub fn apply(base: &SceneData, controls: &Controls) -> SceneData {
    let mut data = base.clone();
    // The parameters first, then the registry's switches turn off what is off (a switched
    // off technique ignores its parameters).
    for m in &mut data.materials {
        let d = &mut m.detail;
        d.bump_strength *= controls.bump_strength;
        if let Some((scale, bias)) = &mut d.displacement {
            *scale *= controls.displacement_scale;
            *bias *= controls.displacement_scale;
        }
    }
    for o in &mut data.objects {
        if let (Some(p), Some(policy)) = (&mut o.probe, controls.probe_refresh) {
            p.refresh = policy;
        }
        if let (Some(m), Some((distance, angle))) = (&mut o.mirror, controls.mirror_reuse) {
            m.reuse.max_distance = distance;
            m.reuse.max_angle_deg = angle;
        }
    }
    if let Some(mode) = controls.billboard_mode {
        for g in &mut data.billboards {
            g.mode = mode;
            g.quads = if mode == BillboardMode::CrossedAxial {
                g.quads.max(2)
            } else {
                1
            };
        }
    }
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
    for &(i, settings) in &controls.shadows {
        if let Some(Some(s)) = data.light_shadows.get_mut(i) {
            *s = settings;
        }
    }
    if controls.particle_rate != 1.0 {
        for p in &mut data.particles {
            crate::techniques::particles::presets::scale_amount(p, controls.particle_rate);
        }
    }
    for s in switches() {
        if !controls.is_on(s) {
            s.turn_off(&mut data);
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
        let bump = switch("bump").expect("a bump switch");
        let mut c = Controls::default();
        c.set(bump, false);
        assert!(!c.is_on(bump));
        assert!(!bump.present_in(&apply(&base, &c)));
        c.set(bump, true);
        assert_eq!(c, Controls::default());
    }

    #[test]
    fn the_shadow_controls_replace_a_casting_lights_settings_only() {
        use crate::techniques::shadows::ShadowFilter;
        let base = crate::scenes::load_builtin("shadows").expect("scene");
        let mut s = base.light_shadows[0].expect("the sun casts");
        s.bias = 0.0;
        s.filter = ShadowFilter::Hard;
        let c = Controls {
            shadows: vec![(0, s), (7, s)],
            ..Controls::default()
        };
        let data = apply(&base, &c);
        assert_eq!(data.light_shadows[0], Some(s));
        assert_eq!(data.light_shadows[1..], base.light_shadows[1..]);
        // Switched off, no light casts, whatever the settings.
        let mut off = c.clone();
        off.set(switch("shadows").expect("a shadows switch"), false);
        assert!(apply(&base, &off).light_shadows.iter().all(Option::is_none));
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
