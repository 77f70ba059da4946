//! The CPU reference of the lens flare at a pixel (techniques.md §9): where the light is
//! on screen, each element's centre `P_i = L + t_i (C − L)` and quad, its shape's coverage
//! at the pixel, and the sum added to the frame, weighted by the visibility the GPU
//! counted (read back with the probe) and the fade near the screen's edges.

use glam::{Mat4, Vec2, Vec4, Vec4Swizzles};

use super::Step;
use super::chain::{v2, v4};
use crate::render::probe::PixelProbe;
use crate::scene::SceneData;
use crate::techniques::lens_flare::{
    EDGE_MARGIN, VISIBILITY_READING, edge_fade, element_alpha, element_radius, flare_centre,
    light_screen_position,
};

/// The flare added over `below` (the linear colour the chain predicts under it) at the
/// probed pixel, with its step; `None` where the scene has no flare, its light is behind
/// the camera, or no element reaches the pixel.
pub fn predict(probe: &PixelProbe, data: &SceneData, t: f32, below: Vec4) -> Option<(Vec4, Step)> {
    let flare = data.lens_flare.as_ref()?;
    let visibility = probe.reading(VISIBILITY_READING)?.clamp(0.0, 1.0);
    let lights = data.lights_at(t);
    let view_proj = Mat4::from_cols_array_2d(&probe.frame.view_proj);
    let (l, _) = light_screen_position(view_proj, lights.get(flare.light)?)?;
    let (w, h) = (probe.size.0.max(1) as f32, probe.size.1.max(1) as f32);
    let ndc = Vec2::new(
        (probe.pixel.0 as f32 + 0.5) / w * 2.0 - 1.0,
        1.0 - (probe.pixel.1 as f32 + 0.5) / h * 2.0,
    );
    let fade = edge_fade(l, EDGE_MARGIN);
    let weight = flare.intensity * visibility * fade;
    let mut values = vec![
        ("L (the light, NDC)".into(), v2(l)),
        ("pixel (NDC)".into(), v2(ndc)),
        (
            "visibility (GPU's count of 64 depth samples)".into(),
            format!("{visibility:.4}"),
        ),
        ("edge fade".into(), format!("{fade:.4}")),
        (
            "weight = intensity·visibility·fade".into(),
            format!("{weight:.4}"),
        ),
    ];
    let mut added = glam::Vec3::ZERO;
    for (i, e) in flare.elements.iter().enumerate() {
        let centre = flare_centre(l, e.t);
        let local = (ndc - centre) / element_radius(e.size, w / h);
        if local.abs().max_element() > 1.0 {
            continue;
        }
        let a = element_alpha(e.shape, local);
        if a <= 0.0 {
            continue;
        }
        let c = e.color * weight * a;
        added += c;
        values.push((
            format!("element {i} ({:?}, t = {:.2})", e.shape, e.t).to_lowercase(),
            format!(
                "P = {}, local = {}, a = {a:.4}, a·weight·colour = {}",
                v2(centre),
                v2(local),
                super::chain::v3(c)
            ),
        ));
    }
    if added == glam::Vec3::ZERO {
        return None;
    }
    let out = (below.xyz() + added).extend(below.w);
    values.push(("c_frame".into(), v4(below)));
    values.push(("c_out = c_frame + Σ".into(), v4(out)));
    Some((
        out,
        Step::new(
            "9",
            "Lens flare",
            "P_i = L + t_i (C − L); local = (pixel − P_i)/radius_i; c_out = c_frame + Σ_i colour_i·shape_i(local)·intensity·visibility·fade(L)",
            values,
        ),
    ))
}
