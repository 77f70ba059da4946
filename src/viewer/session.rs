//! The viewer's decisions that do not need a window, as pure functions the tests call:
//! where a screenshot goes, what a key does (and when the panel takes it), what the scene
//! list and path box show, how the automatic render scale moves, and which debug views
//! apply to a scene and what their colours mean.

use std::path::{Path, PathBuf};

#[cfg(not(target_arch = "wasm32"))]
use winit::keyboard::KeyCode;

use glam::Vec3;

use crate::math::Camera;
use crate::render::DebugView;
use crate::scene::{EnvMapping, SceneData};
use crate::scenes::BUILTIN_SCENES;

/// The first `mappa-NNNN.png` in `dir` after the highest one already there, so a
/// screenshot never replaces an earlier one (of this run or of an earlier one).
pub fn next_screenshot_path(dir: &Path) -> PathBuf {
    let highest = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name();
            let name = name.to_str()?;
            name.strip_prefix("mappa-")?
                .strip_suffix(".png")?
                .parse::<u32>()
                .ok()
        })
        .max()
        .unwrap_or(0);
    dir.join(format!("mappa-{:04}.png", highest + 1))
}

/// What a key press asks the viewer to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyAction {
    /// Nothing (the key is the panel's, or has no meaning).
    None,
    /// Hold for flying (W, A, S, D, Q, E, Shift): the key joins the held keys.
    Hold,
    /// F12: save the left view.
    Screenshot,
    /// F1: show or hide the shortcut list.
    Help,
    /// Esc: leave fly mode, or close the viewer when orbiting.
    Escape,
    /// R: back to the scene's own camera.
    ResetCamera,
    /// H: hide or show the panel.
    TogglePanel,
    /// V: split view on or off.
    ToggleSplit,
    /// P: explain-this-pixel mode on or off (a click pins a pixel).
    ToggleProbe,
}

/// The particle steps one displayed frame may simulate at most (the page; a frame that
/// took long would otherwise make the next one simulate more steps, and take longer still).
/// Past it, the scene's time runs slower than real time.
pub const MAX_STEPS_PER_FRAME: u32 = 4;

/// What the window's and the page's panels say while frames are held back by
/// [`paced_time`].
pub fn slowed_time_note() -> String {
    format!(
        "time runs slower than real time: particles take at most {MAX_STEPS_PER_FRAME} steps a \
         frame"
    )
}

/// The most scene time one displayed frame may advance: [`MAX_STEPS_PER_FRAME`] steps of
/// the scene's finest particle time step; no limit for a scene without particles.
pub fn max_frame_advance(data: &crate::scene::SceneData) -> Option<f32> {
    data.particles
        .iter()
        .map(|p| p.time_step)
        .reduce(f32::min)
        .map(|dt| dt * MAX_STEPS_PER_FRAME as f32)
}

/// This frame's scene time: `wanted` (the real clock's), but at most `max` past the last
/// frame's `last`. Returns it and whether it was held back (time runs slower than real
/// time). Going back (a restart) is never held.
pub fn paced_time(last: Option<f32>, wanted: f32, max: Option<f32>) -> (f32, bool) {
    match (last, max) {
        (Some(last), Some(max)) if wanted > last + max => (last + max, true),
        _ => (wanted, false),
    }
}

/// The average and the slowest of `times` (ms), 0 for none: the frame statistics line of
/// the window and the page.
pub fn frame_time_summary(times: &std::collections::VecDeque<f32>) -> (f32, f32) {
    let mean = times.iter().sum::<f32>() / times.len().max(1) as f32;
    (mean, times.iter().copied().fold(0.0, f32::max))
}

/// The keyboard shortcuts, as the help overlay and `mappa view --help` list them.
pub const SHORTCUTS: &[(&str, &str)] = &[
    ("drag / wheel", "orbit about the target / zoom (orbit mode)"),
    (
        "W A S D",
        "fly forward, left, back, right (fly mode); drag looks",
    ),
    ("Q / E", "fly down / up"),
    ("Shift", "fly four times faster"),
    (
        "R, double click, middle button",
        "give the scene its own camera back",
    ),
    ("F12", "save the left view to the next free mappa-NNNN.png"),
    ("H", "hide or show the panel"),
    ("V", "split view on or off"),
    (
        "P",
        "explain a pixel: a click pins it, the panel shows its formulas",
    ),
    ("F1", "show or hide this list"),
    ("Esc", "leave fly mode; in orbit mode, close the viewer"),
];

/// The keys with an action, by their `KeyboardEvent.code` name (W3C UI Events, "Keyboard
/// Event code Values": the physical key, whatever the layout). The browser hands these
/// names to the page; winit's `KeyCode` variants carry the same names.
pub const KEYS: &[(&str, KeyAction)] = &[
    ("KeyW", KeyAction::Hold),
    ("KeyA", KeyAction::Hold),
    ("KeyS", KeyAction::Hold),
    ("KeyD", KeyAction::Hold),
    ("KeyQ", KeyAction::Hold),
    ("KeyE", KeyAction::Hold),
    ("ShiftLeft", KeyAction::Hold),
    ("ShiftRight", KeyAction::Hold),
    ("F12", KeyAction::Screenshot),
    ("F1", KeyAction::Help),
    ("Escape", KeyAction::Escape),
    ("KeyR", KeyAction::ResetCamera),
    ("KeyH", KeyAction::TogglePanel),
    ("KeyV", KeyAction::ToggleSplit),
    ("KeyP", KeyAction::ToggleProbe),
];

/// The action of the key named `code` (its `KeyboardEvent.code`) pressed (`repeat`: held
/// down). While the panel has keyboard focus (a text box), every key is the panel's:
/// nothing flies, nothing is saved. A held key repeats only as a held key.
pub fn key_action(code: &str, repeat: bool, panel_has_keyboard: bool) -> KeyAction {
    if panel_has_keyboard {
        return KeyAction::None;
    }
    match KEYS.iter().find(|(name, _)| *name == code) {
        Some((_, KeyAction::Hold)) => KeyAction::Hold,
        Some((_, action)) if !repeat => *action,
        _ => KeyAction::None,
    }
}

#[cfg(not(target_arch = "wasm32"))]
/// [`key_action`] for winit's physical key.
pub fn winit_key_action(code: KeyCode, repeat: bool, panel_has_keyboard: bool) -> KeyAction {
    key_action(&format!("{code:?}"), repeat, panel_has_keyboard)
}

/// The scene list's selection and the path box's text once the scene `name` is shown,
/// whichever of the two opened it: a built-in name selects itself and empties the box; a
/// file leaves the list on "(file)" and puts its path in the box.
pub fn scene_fields(name: &str) -> (String, String) {
    if BUILTIN_SCENES.iter().any(|s| s.name == name) {
        (name.to_string(), String::new())
    } else {
        (String::new(), name.to_string())
    }
}

/// The automatic render scale of the 3D views: while the user interacts and frames are
/// slower than [`AutoScale::TARGET_MS`], the views render at fewer pixels (the cost of a
/// frame is about proportional to its pixels, so the side scales with the square root of
/// the time ratio); once nothing happened for [`AutoScale::STILL_FRAMES`] frames they
/// render at full resolution again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutoScale {
    /// Whether the scale follows the frame times (else it stays at `scale`).
    pub enabled: bool,
    /// The side of the rendered views relative to their size on screen, in
    /// [`AutoScale::MIN`]..=1.
    pub scale: f32,
    still: u32,
}

impl AutoScale {
    /// The frame time aimed at while interacting: 10 frames a second.
    pub const TARGET_MS: f32 = 100.0;
    /// The smallest scale.
    pub const MIN: f32 = 0.2;
    /// Frames without input after which full resolution returns.
    pub const STILL_FRAMES: u32 = 6;

    /// Starts at `scale` (full resolution on a GPU; lower on a software rasteriser).
    pub fn new(scale: f32) -> Self {
        AutoScale {
            enabled: true,
            scale: scale.clamp(Self::MIN, 1.0),
            still: 0,
        }
    }

    /// The scale for the next frame, given the last frame's time and whether the user
    /// interacted with it (dragging, flying, using the panel).
    pub fn update(&mut self, frame_ms: f32, interacting: bool) -> f32 {
        if !self.enabled {
            return self.scale;
        }
        if interacting {
            self.still = 0;
            // Outside a band around the target (a dead zone, so the scale does not hunt).
            if !(Self::TARGET_MS * 0.6..=Self::TARGET_MS * 1.1).contains(&frame_ms) {
                let ratio = (Self::TARGET_MS / frame_ms.max(1.0)).sqrt();
                // Smoothed: a third of the way to the scale that would meet the target.
                let wanted = (self.scale * ratio).clamp(Self::MIN, 1.0);
                self.scale += (wanted - self.scale) / 3.0;
            }
        } else {
            self.still += 1;
            if self.still >= Self::STILL_FRAMES {
                self.scale = 1.0;
            }
        }
        self.scale
    }
}

/// A debug view's name in the panel.
pub fn debug_label(view: DebugView) -> &'static str {
    match view {
        DebugView::None => "shaded",
        DebugView::WorldNormals => "world normals",
        DebugView::TangentNormals => "tangent-space normals",
        DebugView::CubeFace => "cube face",
        DebugView::SphereMapUv => "sphere-map UV",
        DebugView::SplatWeights => "splat weights",
        DebugView::ParticleCells => "particle grid cells",
        DebugView::BillboardBases => "billboard bases",
        DebugView::ImpostorCells => "impostor atlas cells",
        DebugView::ShadowMask => "shadow mask",
        DebugView::ShadowTexels => "shadow-map texels",
        DebugView::ShadowMap => "the light's depth maps",
        DebugView::Roughness => "roughness",
        DebugView::Metallic => "metallic",
        DebugView::DiffuseLight => "diffuse light around (IBL)",
        DebugView::SpecularLight => "specular light around (IBL)",
        DebugView::BrdfTable => "split-sum table (A, B)",
    }
}

/// Whether `view` shows anything in `scene` (the panel lists only those).
pub fn debug_applies(view: DebugView, scene: &SceneData) -> bool {
    let materials = || scene.materials.iter();
    match view {
        DebugView::None | DebugView::WorldNormals => true,
        DebugView::TangentNormals => !scene.objects.is_empty(),
        DebugView::CubeFace | DebugView::SphereMapUv => {
            materials().any(|m| m.environment != EnvMapping::None)
        }
        DebugView::SplatWeights => materials().any(|m| m.detail.splat.is_some()),
        DebugView::ParticleCells => !scene.particles.is_empty(),
        DebugView::BillboardBases => !scene.billboards.is_empty(),
        DebugView::ImpostorCells => scene.impostors.iter().any(|g| g.settings.atlas.is_some()),
        DebugView::ShadowMask | DebugView::ShadowTexels | DebugView::ShadowMap => {
            scene.casts_shadows()
        }
        DebugView::Roughness
        | DebugView::Metallic
        | DebugView::DiffuseLight
        | DebugView::SpecularLight
        | DebugView::BrdfTable => materials().any(|m| m.pbr),
    }
}

/// What the colours of `view` encode: (colour as sRGB bytes, meaning) rows for a legend,
/// and a sentence.
pub fn debug_legend(view: DebugView) -> (&'static [([u8; 3], &'static str)], &'static str) {
    const FACES: &[([u8; 3], &str)] = &[
        ([255, 0, 0], "+X"),
        ([160, 0, 0], "−X"),
        ([0, 255, 0], "+Y"),
        ([0, 160, 0], "−Y"),
        ([0, 0, 255], "+Z"),
        ([0, 0, 160], "−Z"),
    ];
    match view {
        DebugView::None => (&[], "the shaded scene"),
        DebugView::WorldNormals => (&[], "colour = n · 0.5 + 0.5 (x red, y green, z blue)"),
        DebugView::TangentNormals => (
            &[],
            "the shading normal in the surface's tangent frame: flat is (0.5, 0.5, 1), pale blue",
        ),
        DebugView::CubeFace => (FACES, "the face the reflected ray r = 2(n·v)n − v indexes"),
        DebugView::SphereMapUv => (
            &[],
            "(u, v) of the slide's sphere map of r: u = atan2(r_y, r_x)/2π + ½ in red, v = arccos(r_z)/π in green",
        ),
        DebugView::SplatWeights => (
            &[],
            "weights of layers 0, 1, 2 in red, green, blue; layer 3 adds grey",
        ),
        DebugView::ParticleCells => (
            &[],
            "each particle coloured by the neighbour-grid cell it falls in",
        ),
        DebugView::BillboardBases => (
            &[],
            "left half: the quad's right vector r, right half: its up vector u' (as n · 0.5 + 0.5)",
        ),
        DebugView::ImpostorCells => (
            &[],
            "each impostor coloured by the atlas cell it shows: red = column, green = row",
        ),
        DebugView::ShadowMask => (
            &[
                ([255, 0, 0], "light 0 reaches"),
                ([0, 255, 0], "light 1 reaches"),
                ([0, 0, 255], "light 2 reaches"),
            ],
            "what each light's shadow map lets through: lit = z(p′) − bias ≤ depth_map(proj(p′))",
        ),
        DebugView::ShadowTexels => (
            &[
                ([255, 90, 90], "cascade 0 / face +X"),
                ([90, 255, 90], "cascade 1 / face −X"),
                ([90, 90, 255], "cascade 2 / face +Y"),
                ([255, 255, 90], "cascade 3 / face −Y"),
            ],
            "the first shadow-casting light's texels as a checker: squares larger than a pixel mean the map is coarse there",
        ),
        DebugView::ShadowMap => (
            &[
                ([0, 0, 0], "at the light"),
                ([255, 255, 255], "nothing drawn"),
            ],
            "the first shadow-casting light's maps as it sees the scene, stored depth as grey: cascades left to right, or cube faces +X −X +Y / −Y +Z −Z",
        ),
        DebugView::Roughness => (
            &[([0, 0, 0], "smooth (0)"), ([255, 255, 255], "rough (1)")],
            "each physically based surface's roughness ρ (α = ρ²), its map applied; Blinn-Phong surfaces are black",
        ),
        DebugView::Metallic => (
            &[
                ([0, 0, 0], "dielectric (0)"),
                ([255, 255, 255], "metal (1)"),
            ],
            "each physically based surface's metallic, its map applied; Blinn-Phong surfaces are black",
        ),
        DebugView::DiffuseLight => (
            &[],
            "the environment's diffuse light alone: ao · c_diff · A(n), A from nine spherical harmonics (no lights, not tone mapped)",
        ),
        DebugView::SpecularLight => (
            &[],
            "the environment's specular light alone: ao · S · L_pre(r, ρ), the cube prefiltered at level 5ρ (no lights, not tone mapped)",
        ),
        DebugView::BrdfTable => (
            &[
                ([255, 0, 0], "A: F0's share"),
                ([0, 255, 0], "B: the Fresnel bias"),
            ],
            "the split-sum table at each pixel's (n·v, roughness): the lobe's albedo is F0·A + B",
        ),
    }
}

/// The user's camera once they touch it (until then the scene's own, animated one).
#[derive(Debug, Clone, Copy)]
pub struct ViewCamera {
    /// The camera drawn.
    pub camera: Camera,
    yaw: f32,
    pitch: f32,
    distance: f32,
    /// The lowest orbit elevation: just above the target's horizon when the scene has a
    /// floor below it (a one-sided plane vanishes seen from under it).
    min_pitch: f32,
}

/// Whether the scene has a floor under `target`: an object whose mesh is flat in y (a
/// plane), at or below the target's height.
pub fn has_floor_below(scene: &SceneData, target: Vec3) -> bool {
    scene.objects.iter().any(|o| {
        let Some(mesh) = scene.meshes.get(o.mesh) else {
            return false;
        };
        let (lo, hi) = mesh.bounds();
        let model = o.model_matrix(0.0);
        let (lo, hi) = (model.transform_point3(lo), model.transform_point3(hi));
        (hi.y - lo.y).abs() < 1e-4 && lo.y <= target.y
    })
}

/// The user's camera when they first move it: the scene's camera at time `t`, orbiting its
/// target, kept above the floor when the scene has one below it.
pub fn take_over(scene: &SceneData, t: f32) -> ViewCamera {
    let camera = scene.camera_at(t);
    ViewCamera::from(camera, has_floor_below(scene, camera.target))
}

impl ViewCamera {
    /// Takes over `camera`, orbiting its target (above the floor when `floor`).
    pub fn from(camera: Camera, floor: bool) -> Self {
        let d = camera.position - camera.target;
        let distance = d.length().max(1e-3);
        let min_pitch = if floor { 0.03 } else { -1.5 };
        ViewCamera {
            camera,
            yaw: d.x.atan2(d.z),
            pitch: (d.y / distance).clamp(-1.0, 1.0).asin().max(min_pitch),
            distance,
            min_pitch,
        }
    }

    /// The unit direction from the target to the eye.
    pub fn direction(&self) -> Vec3 {
        Vec3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        )
    }

    /// Orbits the target by a drag of (`dx`, `dy`) pixels.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.01;
        self.pitch = (self.pitch + dy * 0.01).clamp(self.min_pitch, 1.5);
        self.camera.position = self.camera.target + self.direction() * self.distance;
    }

    /// Moves towards the target by `steps` wheel steps (10 % each).
    pub fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * (1.0 - steps * 0.1)).clamp(0.05, 1e5);
        self.camera.position = self.camera.target + self.direction() * self.distance;
    }

    /// Turns the view about the eye (fly mode).
    pub fn look(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.005;
        self.pitch = (self.pitch + dy * 0.005).clamp(-1.5, 1.5);
        self.camera.target = self.camera.position - self.direction() * self.distance;
    }

    /// Moves eye and target together (fly mode), `dt` seconds at the scene's scale.
    pub fn fly(&mut self, forward: f32, right: f32, up: f32, dt: f32, fast: bool) {
        let speed = self.distance.max(1.0) * dt * if fast { 4.0 } else { 1.0 };
        let f = -self.direction();
        let r = f.cross(Vec3::Y).normalize_or(Vec3::X);
        let step = (f * forward + r * right + Vec3::Y * up) * speed;
        self.camera.position += step;
        self.camera.target += step;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slow_frame_holds_scene_time_to_four_particle_steps() {
        let fire = crate::scenes::load_builtin("fire").unwrap();
        let dt = fire
            .particles
            .iter()
            .map(|p| p.time_step)
            .fold(f32::INFINITY, f32::min);
        let max = max_frame_advance(&fire);
        assert_eq!(max, Some(4.0 * dt));
        // A second-long frame advances four steps, and the next starts from there.
        let (t, held) = paced_time(Some(1.0), 2.0, max);
        assert!(held && (t - (1.0 + 4.0 * dt)).abs() < 1e-6, "{t}");
        // A quick frame, the first frame, a restart and a scene without particles: as asked.
        assert_eq!(paced_time(Some(1.0), 1.0 + dt, max), (1.0 + dt, false));
        assert_eq!(paced_time(None, 5.0, max), (5.0, false));
        assert_eq!(paced_time(Some(5.0), 0.0, max), (0.0, false));
        let basics = crate::scenes::load_builtin("basics").unwrap();
        assert_eq!(max_frame_advance(&basics), None);
        let times = std::collections::VecDeque::from([10.0, 30.0]);
        assert_eq!(frame_time_summary(&times), (20.0, 30.0));
        assert_eq!(frame_time_summary(&Default::default()), (0.0, 0.0));
    }

    #[test]
    fn screenshots_continue_after_the_highest_existing_number() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(
            next_screenshot_path(dir.path()),
            dir.path().join("mappa-0001.png")
        );
        for name in [
            "mappa-0001.png",
            "mappa-0007.png",
            "other.png",
            "mappa-x.png",
        ] {
            std::fs::write(dir.path().join(name), b"").unwrap();
        }
        assert_eq!(
            next_screenshot_path(dir.path()),
            dir.path().join("mappa-0008.png")
        );
    }

    #[test]
    fn keys_are_the_panels_while_it_has_the_keyboard() {
        for code in ["KeyW", "KeyA", "F12", "KeyR", "Escape"] {
            assert_eq!(key_action(code, false, true), KeyAction::None, "{code}");
        }
        assert_eq!(key_action("KeyW", false, false), KeyAction::Hold);
        assert_eq!(key_action("KeyW", true, false), KeyAction::Hold);
        assert_eq!(key_action("F12", false, false), KeyAction::Screenshot);
        assert_eq!(key_action("F12", true, false), KeyAction::None, "held F12");
        assert_eq!(key_action("F1", false, false), KeyAction::Help);
        assert_eq!(key_action("KeyV", false, false), KeyAction::ToggleSplit);
        assert_eq!(key_action("KeyX", false, false), KeyAction::None);
    }

    /// winit names its physical keys as the browser's `KeyboardEvent.code` does (the W3C
    /// table), so the window and the page read one key table.
    #[cfg(not(target_arch = "wasm32"))]
    #[test]
    fn winit_s_key_codes_carry_the_w3c_code_names() {
        use winit::keyboard::KeyCode as K;
        let winit = [
            K::KeyW,
            K::KeyA,
            K::KeyS,
            K::KeyD,
            K::KeyQ,
            K::KeyE,
            K::ShiftLeft,
            K::ShiftRight,
            K::F12,
            K::F1,
            K::Escape,
            K::KeyR,
            K::KeyH,
            K::KeyV,
            K::KeyP,
        ];
        assert_eq!(winit.len(), KEYS.len());
        for (code, (name, action)) in winit.into_iter().zip(KEYS) {
            assert_eq!(format!("{code:?}"), *name);
            assert_eq!(winit_key_action(code, false, false), *action, "{name}");
        }
    }

    #[test]
    fn either_route_to_a_scene_updates_both_fields() {
        assert_eq!(scene_fields("fire"), ("fire".into(), String::new()));
        assert_eq!(
            scene_fields("my/scene.toml"),
            (String::new(), "my/scene.toml".into())
        );
    }

    #[test]
    fn the_automatic_scale_lowers_under_slow_frames_and_returns_when_still() {
        let mut s = AutoScale::new(1.0);
        for _ in 0..30 {
            s.update(400.0, true);
        }
        assert!(s.scale < 0.6, "{}", s.scale);
        // With a frame costing 400 ms at full size (time ∝ pixels), it settles near the
        // target.
        for _ in 0..40 {
            let ms = 400.0 * s.scale * s.scale;
            s.update(ms, true);
        }
        let ms = 400.0 * s.scale * s.scale;
        assert!((60.0..=110.0).contains(&ms), "{ms} ms at {}", s.scale);
        for _ in 0..AutoScale::STILL_FRAMES {
            s.update(400.0, false);
        }
        assert_eq!(s.scale, 1.0);
        let mut fixed = AutoScale {
            enabled: false,
            ..AutoScale::new(0.5)
        };
        assert_eq!(fixed.update(1000.0, true), 0.5);
    }

    #[test]
    fn debug_views_apply_only_where_their_technique_is() {
        let basics = crate::scenes::load_builtin("basics").unwrap();
        assert!(debug_applies(DebugView::WorldNormals, &basics));
        assert!(!debug_applies(DebugView::SplatWeights, &basics));
        let splat = crate::scenes::load_builtin("terrain-splat").unwrap();
        assert!(debug_applies(DebugView::SplatWeights, &splat));
        for v in DebugView::ALL {
            assert!(!debug_label(v).is_empty() && !debug_legend(v).1.is_empty());
        }
    }
}
