//! What the viewer's panel can change, as data: a [`Controls`] value applied to the scene as
//! loaded gives the scene drawn ([`apply`]). The panel edits a `Controls`; tests call the same
//! function, so toggling a technique off and on again gives back the scene exactly.

use crate::scene::{MetallicRoughness, SceneData};
use crate::techniques::billboard::BillboardMode;
use crate::techniques::dynamic_cube::RefreshPolicy;
use crate::techniques::impostor::ImpostorAtlas;
pub use crate::techniques::registry::{Switch, switch, switches};
use crate::techniques::tonemap::{ToneMapper, ToneMapping};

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
    /// Exposure in stops, replacing the scene's (techniques.md §14).
    pub exposure: Option<f32>,
    /// Tone mapper, replacing the scene's.
    pub tonemap: Option<ToneMapper>,
    /// Metallic of every physically based material, replacing its factor (its
    /// metallic-roughness map still multiplies it).
    pub metallic: Option<f32>,
    /// Roughness of every physically based material, replacing its factor.
    pub roughness: Option<f32>,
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
            exposure: None,
            tonemap: None,
            metallic: None,
            roughness: None,
        }
    }
}

impl Controls {
    /// Whether `t` is on.
    pub fn is_on(&self, t: &Switch) -> bool {
        !self.off.contains(&t.id)
    }

    /// The frame's exposure and tone mapper for a scene loaded with `scene`'s.
    pub fn tone_mapping(&self, scene: ToneMapping) -> ToneMapping {
        if switch("tone-mapping").is_some_and(|s| !self.is_on(s)) {
            return ToneMapping::default();
        }
        ToneMapping {
            exposure: self.exposure.unwrap_or(scene.exposure),
            mapper: self.tonemap.unwrap_or(scene.mapper),
        }
    }

    /// Whether `self` and `other` differ only in what the renderer reads from the
    /// prepared scene each frame (exposure, tone mapper), so no re-preparing is needed.
    pub fn same_but_tone_mapping(&self, other: &Controls) -> bool {
        let plain = |c: &Controls| Controls {
            exposure: None,
            tonemap: None,
            ..c.clone()
        };
        plain(self) == plain(other)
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
    let replaces_factors = controls.metallic.is_some() || controls.roughness.is_some();
    for m in data
        .materials
        .iter_mut()
        .filter(|m| m.pbr && replaces_factors)
    {
        let factors = m.metallic_roughness.get_or_insert(MetallicRoughness {
            metallic: 0.0,
            roughness: 0.5,
            texture: None,
        });
        if let Some(metallic) = controls.metallic {
            factors.metallic = metallic.clamp(0.0, 1.0);
        }
        if let Some(roughness) = controls.roughness {
            factors.roughness = roughness.clamp(0.0, 1.0);
        }
    }
    data.tone_mapping = controls.tone_mapping(data.tone_mapping);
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
    fn the_tone_and_material_controls_replace_the_scenes_and_need_no_new_preparing() {
        use crate::techniques::tonemap::ToneMapper;
        let base = crate::scenes::load_builtin("pbr").expect("scene");
        assert_eq!(base.tone_mapping.mapper, ToneMapper::KhronosNeutral);
        let c = Controls {
            exposure: Some(-1.0),
            tonemap: Some(ToneMapper::Agx),
            ..Controls::default()
        };
        let data = apply(&base, &c);
        assert_eq!(data.tone_mapping.exposure, -1.0);
        assert_eq!(data.tone_mapping.mapper, ToneMapper::Agx);
        assert!(c.same_but_tone_mapping(&Controls::default()));
        // The switch off wins over the controls.
        let mut off = c.clone();
        off.set(
            switch("tone-mapping").expect("a tone-mapping switch"),
            false,
        );
        assert!(apply(&base, &off).tone_mapping.is_identity());
        assert!(off.tone_mapping(base.tone_mapping).is_identity());
        // Metallic and roughness replace every pbr material's factors, and re-prepare.
        let c = Controls {
            roughness: Some(0.9),
            ..Controls::default()
        };
        assert!(!c.same_but_tone_mapping(&Controls::default()));
        let data = apply(&base, &c);
        for (m, b) in data
            .materials
            .iter()
            .zip(&base.materials)
            .filter(|(m, _)| m.pbr)
        {
            let (f, g) = (m.metallic_roughness.expect("factors"), b.metallic_roughness);
            assert_eq!(f.roughness, 0.9);
            assert_eq!(Some(f.metallic), g.map(|g| g.metallic));
        }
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
