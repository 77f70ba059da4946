//! Shadow maps (techniques.md §12) against the outside world: a CPU ray caster that
//! intersects the scene's own triangles decides, for the point each pixel shows, whether
//! anything lies between it and the light. The GPU's hard-filtered shadow mask (the
//! `shadow-mask` debug view) must agree with it away from shadow edges, for every light
//! kind; and the artefacts the technique is known for (acne, peter-panning) must not show
//! with the default biases.

mod common;

use glam::Vec3;
use mappa::gpu::RgbaImage;
use mappa::math::{Light, pixel_ray};
use mappa::render::{DebugView, Renderer};
use mappa::scene::SceneData;
use mappa::techniques::shadows::{ShadowFilter, ShadowView, light_views};

const SIZE: u32 = 256;

/// The scene's triangles in world space, by object, with each object's bounds.
struct RayCaster {
    objects: Vec<(Vec<[Vec3; 3]>, Vec3, Vec3)>,
}

impl RayCaster {
    fn new(data: &SceneData) -> Self {
        let objects = data
            .objects
            .iter()
            .filter(|o| o.visible)
            .map(|o| {
                let mesh = &data.meshes[o.mesh];
                let models = o.placements(0.0);
                let mut tris = Vec::new();
                for m in models {
                    for t in mesh.indices.chunks_exact(3) {
                        let p = |k: usize| {
                            m.transform_point3(Vec3::from(mesh.vertices[t[k] as usize].position))
                        };
                        tris.push([p(0), p(1), p(2)]);
                    }
                }
                let lo = tris.iter().flatten().fold(Vec3::INFINITY, |a, p| a.min(*p));
                let hi = tris
                    .iter()
                    .flatten()
                    .fold(Vec3::NEG_INFINITY, |a, p| a.max(*p));
                (tris, lo, hi)
            })
            .collect();
        RayCaster { objects }
    }

    /// The nearest hit along the ray within `t_max`: distance and the triangle's unit
    /// normal.
    fn hit(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<(f32, Vec3)> {
        let mut best: Option<(f32, Vec3)> = None;
        for (tris, lo, hi) in &self.objects {
            if !ray_box(
                origin,
                dir,
                *lo - Vec3::splat(1e-3),
                *hi + Vec3::splat(1e-3),
                t_max,
            ) {
                continue;
            }
            for [a, b, c] in tris {
                let limit = best.map_or(t_max, |b| b.0);
                if let Some(t) = common::ray_triangle(origin, dir, *a, *b, *c, limit) {
                    best = Some((t, (*b - *a).cross(*c - *a).normalize_or_zero()));
                }
            }
        }
        best
    }

    /// Whether the light reaches `p` (nothing between them).
    fn lit(&self, p: Vec3, light: &Light) -> bool {
        let (dir, dist) = match *light {
            Light::Directional { direction, .. } => (-direction.normalize(), 1e4),
            Light::Point { position, .. } | Light::Spot { position, .. } => {
                let d = position - p;
                (d.normalize(), d.length())
            }
        };
        self.hit(p + dir * 2e-3, dir, dist - 4e-3).is_none()
    }
}

/// Shadow maps `scene` has drawn so far, as its shadows' lighting part counts them.
fn maps_drawn(scene: &mappa::render::GpuScene) -> u64 {
    scene
        .lighting_part::<mappa::techniques::shadows::gpu::GpuShadows>()
        .expect("the shadow maps are a lighting input")
        .maps_drawn
}

fn ray_box(o: Vec3, d: Vec3, lo: Vec3, hi: Vec3, t_max: f32) -> bool {
    let inv = d.recip();
    let (a, b) = ((lo - o) * inv, (hi - o) * inv);
    let near = a.min(b).max_element();
    let far = a.max(b).min_element();
    far >= near.max(0.0) && near <= t_max
}

/// A floor, a cube resting on it, a sphere and a tilted slab above it, lit by `light`
/// (TOML) alone, with no ambient light.
fn scene(light: &str) -> SceneData {
    common::scene_from_toml(&format!(
        "[camera]\nposition = [0.0, 7.0, 7.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 50\nfar = 40\n\n\
         {light}\n\
         [[objects]]\nmesh = {{ kind = \"plane\", size = [12.0, 12.0] }}\n\n\
         [[objects]]\nmesh = {{ kind = \"cube\", size = 1.0 }}\nposition = [-1.5, 0.5, 0.5]\nrotation = [0.0, 30.0, 0.0]\n\n\
         [[objects]]\nmesh = {{ kind = \"sphere\", radius = 0.6, segments = 32, rings = 16 }}\nposition = [1.2, 1.1, -0.8]\n\n\
         [[objects]]\nmesh = {{ kind = \"cube\", size = 1.0 }}\nposition = [0.3, 1.6, 1.6]\nscale = [1.6, 0.1, 0.8]\nrotation = [20.0, 10.0, 0.0]\n"
    ))
}

fn render(data: SceneData, debug: DebugView) -> RgbaImage {
    common::render_view(data, debug, 0.0, SIZE, SIZE)
}

fn keep(name: &str, image: &RgbaImage) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/shadows");
    std::fs::create_dir_all(&dir).expect("output folder");
    image.save(dir.join(format!("{name}.png"))).expect("save");
}

/// The bounds of every object, as the renderer fits the maps to them.
fn scene_bounds(data: &SceneData) -> (Vec3, Vec3) {
    let caster = RayCaster::new(data);
    caster.objects.iter().fold(
        (Vec3::INFINITY, Vec3::NEG_INFINITY),
        |(a, b), (_, lo, hi)| (a.min(*lo), b.max(*hi)),
    )
}

/// Light 0's maps as the renderer fits them to `data`'s camera (square images).
fn views_of(data: &SceneData) -> Vec<ShadowView> {
    let settings = data.light_shadows[0].expect("light 0 casts");
    light_views(
        &data.lights[0],
        &settings,
        &data.camera,
        1.0,
        scene_bounds(data),
    )
}

/// The world size of a shadow-map texel at `p`, in the map that holds it.
fn texel_at(views: &[ShadowView], light: &Light, p: Vec3, resolution: u32) -> f32 {
    if let Light::Point { .. } = light {
        return views[0].texel_at(p);
    }
    let margin = 4.0 / resolution as f32;
    views
        .iter()
        .find(|v| {
            let (uv, front) = v.uv(p);
            front && uv.min_element() >= margin && uv.max_element() <= 1.0 - margin
        })
        .map_or(f32::INFINITY, |v| v.texel_at(p))
}

/// How many of the pixels more than two texels from a shadow edge (per the ray caster)
/// the GPU's hard shadow mask classifies as the ray caster does: `(agree, compared)`.
fn agreement(data: &SceneData, mask: &RgbaImage) -> (usize, usize) {
    let caster = RayCaster::new(data);
    let light = data.lights[0];
    let settings = data.light_shadows[0].expect("the light casts");
    let views = views_of(data);
    let (mut agree, mut compared) = (0, 0);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let (o, d) = pixel_ray(&data.camera, x as f32, y as f32, SIZE, SIZE);
            let Some((t, n)) = caster.hit(o, d, 1e4) else {
                continue;
            };
            let p = o + d * t;
            let n = if n.dot(d) > 0.0 { -n } else { n };
            let to_light = match light {
                Light::Directional { direction, .. } => -direction,
                Light::Point { position, .. } | Light::Spot { position, .. } => {
                    (position - p).normalize()
                }
            };
            // The terminator of a curved surface is a shadow edge of its own.
            if n.dot(to_light).abs() < 0.15 {
                continue;
            }
            if let Light::Spot {
                direction,
                outer_deg,
                ..
            } = light
                && direction.dot(-to_light) < outer_deg.to_radians().cos() + 0.02
            {
                continue;
            }
            let texel = texel_at(&views, &light, p, settings.resolution);
            if !texel.is_finite() {
                continue;
            }
            let lit = caster.lit(p, &light);
            // Two texels around p across the light's rays, moved along them back onto
            // p's tangent plane.
            let u = to_light.any_orthonormal_vector();
            let w = to_light.cross(u);
            let near_edge = (0..8).any(|k| {
                let a = k as f32 * std::f32::consts::FRAC_PI_4;
                let q = p + (u * a.cos() + w * a.sin()) * 2.0 * texel;
                let q = q - to_light * (n.dot(q - p) / n.dot(to_light));
                caster.lit(q, &light) != lit
            });
            if near_edge {
                continue;
            }
            compared += 1;
            let gpu_lit = mask.get_pixel(x, y)[0] > 127;
            agree += usize::from(gpu_lit == lit);
        }
    }
    (agree, compared)
}

const SUN: &str = "[[lights]]\nkind = \"directional\"\ndirection = [-0.5, -1.0, -0.3]\n\
                   shadows = { filter = \"hard\", cascades = 2 }\n";
const SPOT: &str = "[[lights]]\nkind = \"spot\"\nposition = [-2.0, 5.0, 2.0]\n\
                    direction = [0.35, -1.0, -0.35]\ninner_angle = 40\nouter_angle = 55\n\
                    shadows = { filter = \"hard\" }\n";
const POINT: &str = "[[lights]]\nkind = \"point\"\nposition = [0.2, 2.6, 0.3]\n\
                     shadows = { filter = \"hard\" }\n";

#[test]
fn hard_shadows_agree_with_a_ray_caster_for_every_light_kind() {
    for (name, light) in [("directional", SUN), ("spot", SPOT), ("point", POINT)] {
        let data = scene(light);
        let mask = render(data.clone(), DebugView::ShadowMask);
        keep(&format!("mask-{name}"), &mask);
        keep(
            &format!("shaded-{name}"),
            &render(data.clone(), DebugView::None),
        );
        let (agree, compared) = agreement(&data, &mask);
        let share = agree as f64 / compared.max(1) as f64;
        eprintln!(
            "{name}: {agree} of {compared} pixels agree ({:.3} %)",
            share * 100.0
        );
        assert!(
            compared > (SIZE * SIZE / 3) as usize,
            "{name}: only {compared} compared"
        );
        assert!(share >= 0.995, "{name}: {agree} of {compared} pixels agree");
    }
}

/// The shadow-map debug view shows, on each map's tile, the depth of the surface the light
/// sees through that texel: found here by casting the texel's ray from the light into the
/// scene's triangles (nothing hit: 1, the cleared map). A wrong tile order, a flipped v or
/// another depth convention fails it.
#[test]
fn the_shadow_map_view_shows_what_the_light_sees() {
    use mappa::techniques::shadows::map_view::map_view_tile;
    for (name, light, layers) in [
        ("directional", SUN, 2),
        ("spot", SPOT, 1),
        ("point", POINT, 6),
    ] {
        let data = scene(light);
        let image = render(data.clone(), DebugView::ShadowMap);
        keep(&format!("map-{name}"), &image);
        let caster = RayCaster::new(&data);
        let views = views_of(&data);
        assert_eq!(views.len(), layers, "{name}: maps");
        let size = glam::Vec2::splat(SIZE as f32);
        let (mut agree, mut compared, mut nearer) = (0, 0, 0);
        for y in 0..SIZE {
            for x in 0..SIZE {
                let pixel = glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                // The view writes the depth itself as the sRGB byte.
                let shown = f32::from(image.get_pixel(x, y)[0]) / 255.0;
                let Some((k, uv)) = map_view_tile(pixel, size, layers as u32) else {
                    // Off the tiles: the dark blue background.
                    let [r, _, b, _] = image.get_pixel(x, y).0;
                    assert!(b > r + 20, "{name}: ({x}, {y}) is off the tiles");
                    continue;
                };
                let view = &views[k as usize];
                let ndc = glam::Vec2::new(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);
                let inverse = view.view_proj.inverse();
                let a = inverse.project_point3(ndc.extend(0.0));
                let b = inverse.project_point3(ndc.extend(1.0));
                let dir = (b - a).normalize();
                let expected = match caster.hit(a, dir, (b - a).length()) {
                    // Steep surfaces store their slope bias too: not compared.
                    Some((_, n)) if n.dot(dir).abs() < 0.3 => continue,
                    Some((t, _)) => view.shown_depth(a + dir * t),
                    None => 1.0,
                };
                compared += 1;
                agree += usize::from((shown - expected).abs() < 0.02);
                nearer += usize::from(expected < 0.99);
            }
        }
        let share = agree as f64 / compared.max(1) as f64;
        eprintln!("{name}: {agree} of {compared} map pixels show the ray-cast depth");
        assert!(
            nearer > compared / 8,
            "{name}: the maps show little ({nearer})"
        );
        assert!(share > 0.98, "{name}: {agree} of {compared}");
    }
}

#[test]
fn shadow_settings_reach_the_renderer() {
    let data = scene(SUN);
    let s = data.light_shadows[0].expect("shadows");
    assert_eq!(s.filter, ShadowFilter::Hard);
    assert_eq!(s.cascades, 2);
}

/// A top-down orthographic view of `height` world units centred on the origin, with the
/// given lights and objects.
fn top_down(height: f32, body: &str) -> SceneData {
    common::scene_from_toml(&format!(
        "[scene]\nambient = [0.0, 0.0, 0.0]\n\n\
         [camera]\nposition = [0.0, 10.0, 0.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, -1.0]\n\
         projection = \"orthographic\"\northo_height = {height}\nnear = 1\nfar = 30\n\n{body}"
    ))
}

/// The world point (on y = 0) of pixel `(x, y)` of a [`top_down`] view `height` wide.
fn ground_of(height: f32, x: u32, y: u32) -> (f32, f32) {
    let s = height / SIZE as f32;
    (
        (x as f32 + 0.5) * s - height / 2.0,
        (y as f32 + 0.5) * s - height / 2.0,
    )
}

/// The mask's red channel (light 0) as 0..1.
fn visibility(mask: &RgbaImage, x: u32, y: u32) -> f32 {
    f32::from(mask.get_pixel(x, y)[0]) / 255.0
}

#[test]
fn a_plane_tilted_up_to_80_degrees_from_its_light_has_no_acne() {
    // A floor alone, lit from ever lower angles: nothing casts on it, so every pixel of
    // it must be lit, with the default biases and filter and with the hard one. With
    // every bias at zero the same floor shadows itself (acne): the test sees acne.
    let acne_at = |direction: Vec3, shadows: &str| {
        let light = format!(
            "[[lights]]\nkind = \"directional\"\ndirection = [{}, {}, {}]\nshadows = {{ {shadows} }}\n\n\
             [[objects]]\nmesh = {{ kind = \"plane\", size = [8.0, 8.0] }}\n",
            direction.x, direction.y, direction.z
        );
        let mask = render(top_down(6.0, &light), DebugView::ShadowMask);
        mask.pixels().filter(|p| p[0] < 250).count()
    };
    for angle in [0.0f32, 30.0, 60.0, 70.0, 80.0] {
        let a = angle.to_radians();
        let direction = Vec3::new(a.sin(), -a.cos(), 0.3 * a.sin()).normalize();
        for shadows in ["", "filter = \"hard\"", "filter = \"pcss\""] {
            let shadowed = acne_at(direction, shadows);
            assert_eq!(
                shadowed, 0,
                "{angle}° from the normal, {{ {shadows} }}: {shadowed} pixels in shadow"
            );
        }
    }
    let none = "filter = \"hard\", bias = 0, slope_bias = 0, normal_bias = 0";
    let direction = Vec3::new(0.7f32.sin(), -0.7f32.cos(), 0.2).normalize();
    assert!(
        acne_at(direction, none) > (SIZE * SIZE / 20) as usize,
        "without any bias the floor shadows itself"
    );
}

#[test]
fn a_cube_on_the_floor_casts_a_shadow_that_touches_its_base() {
    // Light from the +x side at 45°: the cube's shadow lies on the -x side of its base.
    // Along the row through the cube's centre, the floor is in shadow from the base's
    // edge on (a gap of at most one shadow-map texel: no peter-panning), for every filter.
    let height = 4.0;
    for shadows in ["filter = \"hard\"", "", "filter = \"pcss\""] {
        let data = top_down(
            height,
            &format!(
                "[[lights]]\nkind = \"directional\"\ndirection = [-1.0, -1.0, 0.0]\n\
                 shadows = {{ resolution = 1024, cascades = 1, {shadows} }}\n\n\
                 [[objects]]\nmesh = {{ kind = \"plane\", size = [8.0, 8.0] }}\n\n\
                 [[objects]]\nmesh = {{ kind = \"cube\", size = 1.0 }}\nposition = [0.0, 0.5, 0.0]\n"
            ),
        );
        let texel = views_of(&data)[0].texel;
        let mask = render(data, DebugView::ShadowMask);
        let row = SIZE / 2;
        // The first floor pixel left of the base (x < -0.5) and the first in shadow.
        let first_floor = (0..SIZE)
            .rev()
            .find(|&x| ground_of(height, x, row).0 < -0.5)
            .expect("floor left of the cube");
        let first_dark = (0..=first_floor)
            .rev()
            .find(|&x| visibility(&mask, x, row) < 0.5)
            .expect("a shadow left of the cube");
        let gap = ground_of(height, first_floor, row).0 - ground_of(height, first_dark, row).0;
        let pixel = height / SIZE as f32;
        assert!(
            gap <= texel + pixel,
            "{{ {shadows} }}: the shadow starts {gap} from the base (texel {texel})"
        );
        // And it reaches one cube height out (45° light), as far as its far edge.
        let (far_x, _) = ground_of(height, first_floor - (0.8 / pixel) as u32, row);
        assert!(far_x > -1.5);
        assert!(visibility(&mask, first_floor - (0.8 / pixel) as u32, row) < 0.5);
    }
}

/// The width (world units) over which light 0's visibility goes from 0.1 to 0.9 along the
/// row through the image's centre, leftwards from the first fully dark pixel.
fn penumbra_width(mask: &RgbaImage, height: f32) -> f32 {
    let row = SIZE / 2;
    let v: Vec<f32> = (0..SIZE).map(|x| visibility(mask, x, row)).collect();
    let soft = v.iter().filter(|&&a| a > 0.1 && a < 0.9).count();
    soft as f32 * height / SIZE as f32
}

#[test]
fn pcf_penumbrae_widen_with_the_radius_and_pcss_with_the_distance_to_the_caster() {
    let height = 4.0;
    let edge = |shadows: &str, lift: f32| {
        let data = top_down(
            height,
            &format!(
                "[[lights]]\nkind = \"directional\"\ndirection = [0.0, -1.0, 0.0]\n\
                 shadows = {{ resolution = 256, cascades = 1, {shadows} }}\n\n\
                 [[objects]]\nmesh = {{ kind = \"plane\", size = [8.0, 8.0] }}\n\n\
                 [[objects]]\nmesh = {{ kind = \"cube\", size = 1.0 }}\nposition = [-1.0, {lift}, 0.0]\n\
                 scale = [2.0, 0.05, 6.0]\n"
            ),
        );
        penumbra_width(&render(data, DebugView::ShadowMask), height)
    };
    let widths: Vec<f32> = [1.0, 3.0, 6.0]
        .iter()
        .map(|r| edge(&format!("filter = \"pcf\", radius = {r}"), 1.0))
        .collect();
    eprintln!("pcf penumbra widths for radius 1, 3, 6: {widths:?}");
    assert!(widths[0] < widths[1] && widths[1] < widths[2], "{widths:?}");
    let hard = edge("filter = \"hard\"", 1.0);
    assert!(hard < widths[0], "hard {hard} vs pcf {widths:?}");
    // PCSS: a caster higher above the floor casts a wider penumbra.
    let pcss: Vec<f32> = [0.3, 1.0, 2.0]
        .iter()
        .map(|&lift| edge("filter = \"pcss\", light_size = 20, radius = 8", lift))
        .collect();
    eprintln!("pcss penumbra widths for casters 0.3, 1 and 2 above the floor: {pcss:?}");
    assert!(pcss[0] < pcss[1] && pcss[1] < pcss[2], "{pcss:?}");
}

#[test]
fn a_spot_lights_pcss_penumbra_follows_similar_triangles() {
    // A spot light 5 above the floor, looking straight down, of size 0.5; a thin slab's
    // straight edge 2 to its side, `lift` above the floor, so that the edge's shadow falls
    // beyond the slab, in view from above. By similar triangles its penumbra on the floor is
    // 0.5 · lift / (5 − lift) wide. The spot map stores the perspective depth:
    // the blocker search must find the slab's distance through it, not a depth's (which
    // crowds near 1 and would put the blockers near the light).
    let height = 4.0;
    let measured: Vec<(f32, f32)> = [0.5f32, 1.0, 2.0]
        .iter()
        .map(|&lift| {
            let data = top_down(
                height,
                &format!(
                    "[[lights]]\nkind = \"spot\"\nposition = [-2.0, 5.0, 0.0]\ndirection = [0.0, -1.0, 0.0]\n\
                     outer_angle = 40\ninner_angle = 39\n\
                     shadows = {{ resolution = 1024, filter = \"pcss\", light_size = 0.5, radius = 8 }}\n\n\
                     [[objects]]\nmesh = {{ kind = \"plane\", size = [8.0, 8.0] }}\n\n\
                     [[objects]]\nmesh = {{ kind = \"cube\", size = 1.0 }}\nposition = [-1.0, {lift}, 0.0]\n\
                     scale = [2.0, 0.02, 3.0]\n"
                ),
            );
            let soft = penumbra_width(&render(data, DebugView::ShadowMask), height);
            (soft, 0.5 * lift / (5.0 - lift))
        })
        .collect();
    eprintln!("spot pcss penumbra (measured soft band, similar triangles): {measured:?}");
    for w in measured.windows(2) {
        assert!(
            w[0].0 < w[1].0,
            "the penumbra widens with the lift: {measured:?}"
        );
    }
    for &(soft, expected) in &measured {
        // The soft band (visibility 0.1..0.9) is the middle of the penumbra: about 0.7 of
        // it for a disc's cover of a straight edge (less where the disc's radius reaches its
        // 16-texel limit), within a pixel.
        let pixel = height / SIZE as f32;
        assert!(
            soft > 0.35 * expected && soft < expected + pixel,
            "{soft} against {expected}: {measured:?}"
        );
    }
}

#[test]
fn a_caster_behind_the_spot_light_casts_nothing() {
    let height = 6.0;
    let shadowed = |y: f32| {
        let data = top_down(
            height,
            &format!(
                "[[lights]]\nkind = \"spot\"\nposition = [0.0, 3.0, 0.0]\ndirection = [0.0, -1.0, 0.0]\n\
                 inner_angle = 50\nouter_angle = 60\nshadows = {{ filter = \"hard\" }}\n\n\
                 [[objects]]\nmesh = {{ kind = \"plane\", size = [8.0, 8.0] }}\n\n\
                 [[objects]]\nmesh = {{ kind = \"cube\", size = 1.0 }}\nposition = [0.5, {y}, 0.0]\nscale = [3.0, 0.1, 3.0]\n\
                 cast_shadows = true\n"
            ),
        );
        let mask = render(data, DebugView::ShadowMask);
        mask.pixels().filter(|p| p[0] < 128).count()
    };
    // In front of the light (between it and the floor) it casts; behind it (above the
    // light, out of the frustum) nothing.
    assert!(shadowed(1.5) > 1000, "a slab below the light casts");
    let behind = shadowed(4.0);
    assert_eq!(
        behind, 0,
        "{behind} pixels shadowed by a slab behind the light"
    );
}

#[test]
fn a_still_scene_draws_its_maps_once_and_a_moving_camera_refits_its_cascades() {
    let gpu = common::gpu();
    let mut renderer = Renderer::new(&gpu).expect("renderer");
    let data = scene(&format!("{SUN}{POINT}").replace(
        "[[lights]]\nkind = \"point\"",
        "[[lights]]\nkind = \"point\"",
    ));
    let mut still = renderer.prepare(data.clone()).expect("prepare");
    renderer
        .render_image(&mut still, 0.0, 64, 64, false)
        .expect("render");
    let first = maps_drawn(&still);
    assert_eq!(first, 2 + 6, "two cascades and six cube faces");
    for t in [0.0, 0.5, 1.0] {
        renderer
            .render_image(&mut still, t, 64, 64, false)
            .expect("render");
    }
    assert_eq!(maps_drawn(&still), first, "a still scene reuses its maps");
    // An orbiting camera: the sun's cascades follow the view, the point light's faces do
    // not (nothing they see moved).
    let mut orbiting = data;
    orbiting.camera_orbit_speed = 30.0;
    let mut scene = renderer.prepare(orbiting).expect("prepare");
    for t in [0.0, 1.0, 2.0] {
        renderer
            .render_image(&mut scene, t, 64, 64, false)
            .expect("render");
    }
    assert_eq!(maps_drawn(&scene), 8 + 2 + 2);
    gpu.check_validation().expect("no validation errors");
}

#[test]
fn a_displaced_sphere_casts_its_displaced_silhouette() {
    // A constant height field displaces a sphere of radius 1 by s·1 + b = 0.4 along its
    // normals: its shadow must be that of a plain sphere of radius 1.4, not of radius 1.
    // The light comes in at 45° so the shadow lies beside the sphere, not under it.
    let height = 12.0;
    let light = "[[lights]]\nkind = \"directional\"\ndirection = [-1.0, -1.0, 0.0]\n\
                 shadows = { filter = \"hard\", cascades = 1 }\n\n\
                 [[objects]]\nmesh = { kind = \"plane\", size = [16.0, 16.0] }\n\n";
    let white = "[textures.white]\nprocedural = { kind = \"checker\", size = 8, cells = 2, a = [1.0, 1.0, 1.0], b = [1.0, 1.0, 1.0] }\n\
                 color_space = \"linear\"\n\n\
                 [materials.displaced]\nheight_map = \"white\"\ndisplacement = { scale = 0.3, bias = 0.1 }\n\n";
    let sphere = |radius: f32, material: &str| {
        let mask = render(
            top_down(
                height,
                &format!(
                    "{white}{light}[[objects]]\n\
                     mesh = {{ kind = \"sphere\", radius = {radius}, segments = 64, rings = 32 }}\n\
                     {material}position = [2.0, 3.0, 0.0]\nreceive_shadows = false\n"
                ),
            ),
            DebugView::ShadowMask,
        );
        mask.pixels().map(|p| p[0] < 128).collect::<Vec<bool>>()
    };
    let displaced = sphere(1.0, "material = \"displaced\"\n");
    let (big, small) = (sphere(1.4, ""), sphere(1.0, ""));
    let count = |m: &[bool]| m.iter().filter(|&&s| s).count();
    let differ = |a: &[bool], b: &[bool]| a.iter().zip(b).filter(|(x, y)| x != y).count();
    eprintln!(
        "shadowed pixels: displaced {}, radius 1.4 {}, radius 1 {}; displaced vs 1.4 differ in {}",
        count(&displaced),
        count(&big),
        count(&small),
        differ(&displaced, &big)
    );
    assert!(
        count(&big) > count(&small) * 3 / 2,
        "the two spheres' shadows differ"
    );
    assert!(
        differ(&displaced, &big) * 50 < count(&big),
        "the displaced sphere's shadow is the radius-1.4 sphere's"
    );
}

/// The cascade the shadow-texels view's tint names (red, green, blue, yellow).
fn cascade_tint(p: &image::Rgba<u8>) -> Option<u32> {
    let c = [p[0], p[1], p[2]].map(f32::from);
    let max = c.iter().copied().fold(0.0, f32::max);
    match c.map(|v| v > 0.75 * max) {
        [true, false, false] => Some(0),
        [false, true, false] => Some(1),
        [false, false, true] => Some(2),
        [true, true, false] => Some(3),
        _ => None,
    }
}

#[test]
fn the_cascades_blend_band_passes_pixels_on_as_its_twin_draws_them() {
    // The long floor of the test above with two cascades: in the band at cascade 0's edge
    // the share of its pixels looked up in cascade 1 falls from 1 at the edge to 0 at the
    // band's inner side (`takes_next_cascade`'s chance, 1 − edge / band); outside the
    // band and with no band, none is.
    let scene_with = |blend: f32| {
        common::scene_from_toml(&format!(
            "[camera]\nposition = [0.0, 2.0, 0.0]\ntarget = [0.0, 1.2, -10.0]\nfov_y = 60\nfar = 60\n\n\
             [[lights]]\nkind = \"directional\"\ndirection = [-0.3, -1.0, -0.2]\n\
             shadows = {{ cascades = 2, resolution = 512, blend = {blend} }}\n\n\
             [[objects]]\nmesh = {{ kind = \"plane\", size = [40.0, 120.0] }}\n"
        ))
    };
    for blend in [0.3f32, 0.0] {
        let data = scene_with(blend);
        let settings = data.light_shadows[0].expect("casts");
        let views = views_of(&data);
        let image = render(data.clone(), DebugView::ShadowTexels);
        keep(&format!("cascade-blend-{blend}"), &image);
        let margin = (settings.radius * 2.0 + 1.5) / settings.resolution as f32;
        // Per tenth of the chance: pixels, and those in cascade 1; and the band's outside.
        let mut bins = [(0usize, 0usize); 10];
        let (mut outside, mut outside_next) = (0, 0);
        for y in 0..SIZE {
            for x in 0..SIZE {
                let (o, d) = pixel_ray(&data.camera, x as f32, y as f32, SIZE, SIZE);
                if d.y > -1e-3 {
                    continue;
                }
                let p = o + d * (-o.y / d.y);
                let moved = p + Vec3::Y * settings.normal_bias * views[0].texel;
                let (uv, _) = views[0].uv(moved);
                let edge = (uv.min_element() - margin).min(1.0 - margin - uv.max_element());
                let Some(k) = cascade_tint(image.get_pixel(x, y)) else {
                    continue;
                };
                if edge < 0.0 {
                    continue;
                }
                let chance = if edge < blend {
                    1.0 - edge / blend
                } else {
                    0.0
                };
                if chance == 0.0 {
                    outside += 1;
                    outside_next += usize::from(k == 1);
                } else {
                    let bin = &mut bins[((chance * 10.0) as usize).min(9)];
                    bin.0 += 1;
                    bin.1 += usize::from(k == 1);
                }
            }
        }
        eprintln!(
            "blend {blend}: outside the band {outside_next} of {outside} in cascade 1; bins {bins:?}"
        );
        assert!(
            outside > 2000,
            "blend {blend}: {outside} pixels of cascade 0"
        );
        assert!(
            outside_next * 500 <= outside,
            "blend {blend}: {outside_next} of {outside} pixels passed on outside the band"
        );
        if blend == 0.0 {
            assert!(bins.iter().all(|b| b.0 == 0));
            continue;
        }
        let mut checked = 0;
        for (i, (n, next)) in bins.iter().enumerate() {
            if *n < 150 {
                continue;
            }
            checked += 1;
            let share = *next as f32 / *n as f32;
            let expected = (i as f32 + 0.5) / 10.0;
            assert!(
                (share - expected).abs() < 0.1,
                "blend {blend}: chance {expected}: {next} of {n} passed on"
            );
        }
        assert!(
            checked >= 5,
            "blend {blend}: only {checked} bins filled: {bins:?}"
        );
    }
}

#[test]
fn cascades_split_the_view_along_its_depth() {
    // A long floor seen from a low camera: up the image's middle column (from near to
    // far) the shadow-texels view names cascades 0, 1, 2, 3 in order, each of them, and
    // the texels grow from one cascade to the next.
    let data = common::scene_from_toml(
        "[camera]\nposition = [0.0, 2.0, 0.0]\ntarget = [0.0, 1.2, -10.0]\nfov_y = 60\nfar = 60\n\n\
         [[lights]]\nkind = \"directional\"\ndirection = [-0.3, -1.0, -0.2]\n\
         shadows = { cascades = 4, resolution = 512, blend = 0 }\n\n\
         [[objects]]\nmesh = { kind = \"plane\", size = [40.0, 120.0] }\n",
    );
    let views = views_of(&data);
    assert!(
        views.windows(2).all(|w| w[0].texel < w[1].texel),
        "texels grow"
    );
    let image = render(data, DebugView::ShadowTexels);
    keep("cascades", &image);
    let column: Vec<u32> = (0..SIZE)
        .rev()
        .filter_map(|y| cascade_tint(image.get_pixel(SIZE / 2, y)))
        .collect();
    assert!(
        column.windows(2).all(|w| w[0] <= w[1]),
        "cascades in order: {column:?}"
    );
    for k in 0..4 {
        assert!(column.contains(&k), "cascade {k} is used: {column:?}");
    }
}

#[test]
fn the_panels_bias_controls_bring_acne_and_take_it_away() {
    // The viewer's sliders are `Controls::shadows`: on the built-in scene, the sun's biases
    // at zero stripe the floor with its own shadow (many more pixels in the sun's shadow);
    // back at the scene's values the image is the scene's again.
    use mappa::viewer::controls::{Controls, apply};
    let base = mappa::scenes::load_builtin("shadows").expect("scene");
    let in_shadow = |data: SceneData| {
        render(data, DebugView::ShadowMask)
            .pixels()
            .filter(|p| p[0] < 128)
            .count()
    };
    let scene = base.light_shadows[0].expect("the sun casts");
    let none = mappa::techniques::shadows::ShadowSettings {
        bias: 0.0,
        slope_bias: 0.0,
        normal_bias: 0.0,
        filter: ShadowFilter::Hard,
        ..scene
    };
    let with = |s| {
        apply(
            &base,
            &Controls {
                shadows: vec![(0, s)],
                ..Controls::default()
            },
        )
    };
    let (acne, clean) = (in_shadow(with(none)), in_shadow(with(scene)));
    eprintln!("pixels in the sun's shadow: {acne} without bias, {clean} with the scene's");
    assert!(
        acne > clean + (SIZE * SIZE / 10) as usize,
        "{acne} vs {clean}"
    );
    assert_eq!(clean, in_shadow(base));
}

#[test]
fn a_billboard_casts_its_cut_out_shape() {
    // A viewpoint-oriented card of the procedural tree, 3 units above the floor, lit at
    // 45°: from the light it faces the light, so its shadow is its alpha-tested shape
    // stretched by 1/cos 45° on the floor (the share of its texels at or above the cutoff,
    // times its area, times √2). The camera looks straight down; the shadow lies 3 units to
    // the card's left, where nothing else is.
    let height = 8.0;
    let data = top_down(
        height,
        "[[lights]]\nkind = \"directional\"\ndirection = [-1.0, -1.0, 0.0]\n\
         shadows = { filter = \"hard\", cascades = 1, resolution = 2048 }\n\n\
         [textures.tree]\nprocedural = { kind = \"tree\", size = 256, seed = 2 }\n\n\
         [[objects]]\nmesh = { kind = \"plane\", size = [16.0, 16.0] }\n\n\
         [[billboards]]\ntexture = \"tree\"\nmode = \"viewpoint\"\nsize = [1.6, 1.6]\ncutoff = 0.5\n\
         positions = [[0.0, 3.0, 0.0]]\n",
    );
    let image = &data.textures[data.billboards[0].texture].image;
    let (w, h) = (image.width, image.height);
    let opaque = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| image.texel_linear(x, y)[3] >= 0.5)
        .count();
    let share = opaque as f32 / (w * h) as f32;
    let expected_area = share * 1.6 * 1.6 * std::f32::consts::SQRT_2;
    let shadowed = |data: SceneData| {
        let mask = render(data, DebugView::ShadowMask);
        keep("billboard-caster", &mask);
        (0..SIZE)
            .flat_map(|y| (0..SIZE).map(move |x| (x, y)))
            .filter(|&(x, y)| ground_of(height, x, y).0 < -1.2 && visibility(&mask, x, y) < 0.5)
            .count()
    };
    // `cast_shadows = false` on the group: no shadow at all.
    let mut silent = data.clone();
    silent.billboards[0].cast_shadows = false;
    assert_eq!(shadowed(silent), 0, "a group that casts none");
    let pixel = height / SIZE as f32;
    let area = shadowed(data) as f32 * pixel * pixel;
    eprintln!(
        "the card's shadow: {area:.3} world units² against {expected_area:.3} ({share:.3} of its texels opaque)"
    );
    assert!(share > 0.2 && share < 0.9, "the tree is a cut-out: {share}");
    assert!(
        (area / expected_area - 1.0).abs() < 0.12,
        "shadow {area} vs cut-out shape {expected_area}"
    );
}

#[test]
fn shadow_maps_are_charged_to_the_scene_before_anything_is_drawn() {
    // Every number of `shadows = { ... }` has a range, refused by name with its line; and
    // eight point lights of six 4096² maps each (3 GiB of depth) are past the scene's memory
    // limit, refused naming the shadow maps before anything is uploaded.
    let refused = |text: &str| {
        mappa::scene::load_scene_str(
            text,
            std::path::Path::new("s.toml"),
            &mappa::assets::AssetRoot::Embedded(&[]),
        )
        .expect_err(text)
        .to_string()
    };
    let e = refused(
        "[[lights]]\nkind = \"point\"\nposition = [0, 1, 0]\nshadows = { resolution = 8192 }\n",
    );
    assert!(e.contains("s.toml:4") && e.contains("resolution"), "{e}");
    let e = refused(
        "[[lights]]\nkind = \"directional\"\ndirection = [0, -1, 0]\nshadows = { cascades = 5 }\n",
    );
    assert!(e.contains("cascades"), "{e}");
    let e = refused(
        "[[lights]]\nkind = \"spot\"\nposition = [0, 1, 0]\ndirection = [0, -1, 0]\ninner_angle = 40\nouter_angle = 30\n",
    );
    assert!(
        e.contains("inner_angle") && e.contains("outer_angle"),
        "{e}"
    );
    let lights: String = (0..8)
        .map(|i| format!("[[lights]]\nkind = \"point\"\nposition = [{i}, 1, 0]\nshadows = {{ resolution = 4096 }}\n"))
        .collect();
    let e = refused(&lights);
    assert!(e.contains("shadow maps") && e.contains("MiB"), "{e}");
}

/// A spot light straight down on a floor and a tilted torus, seen from straight above at
/// `camera_height`: the torus itself at `(1.2, 0.9, 0.3)`, or with `impostors` hidden at
/// the origin behind an impostor group of one instance there (drawn as the real mesh nearer
/// than 8 units to the eye, as a card further away).
fn impostor_shadow_scene(camera_height: f32, impostors: bool) -> SceneData {
    let (model_position, group) = if impostors {
        (
            "[0.0, 0.9, 0.0]",
            "[[impostors]]\nobject = \"model\"\nnear_distance = 8\npositions = [[1.2, 0.9, 0.3]]\n",
        )
    } else {
        ("[1.2, 0.9, 0.3]", "")
    };
    let mut data = top_down(
        6.0,
        &format!(
            "[[lights]]\nkind = \"spot\"\nposition = [0.0, 4.0, 0.0]\ndirection = [0.0, -1.0, 0.0]\n\
             inner_angle = 50\nouter_angle = 60\nshadows = {{ filter = \"hard\" }}\n\n\
             [[objects]]\nmesh = {{ kind = \"plane\", size = [8.0, 8.0] }}\n\n\
             [[objects]]\nname = \"model\"\nmesh = {{ kind = \"torus\", major = 0.6, minor = 0.22 }}\n\
             position = {model_position}\nrotation = [60.0, 20.0, 0.0]\n\n{group}"
        ),
    );
    data.camera.position.y = camera_height;
    data
}

/// The pixels of a [`top_down`] shadow mask in light 0's shadow.
fn in_shadow_count(mask: &RgbaImage) -> usize {
    mask.pixels().filter(|p| p[0] < 128).count()
}

#[test]
fn an_impostors_near_instances_cast_the_real_meshs_shadow_and_refresh_the_map_as_they_switch() {
    // Near the eye an impostor instance is the real mesh (a card technique's
    // `CardMeshes`): it casts as the mesh does, the same shadow as the object itself placed
    // there. And a spot light's map depends on nothing the camera does but which instances
    // are cards: when the eye comes near enough to switch one, the map is drawn again.
    let real = render(impostor_shadow_scene(6.0, false), DebugView::ShadowMask);
    let near = render(impostor_shadow_scene(6.0, true), DebugView::ShadowMask);
    keep("impostor-near-caster", &near);
    let (a, b) = (in_shadow_count(&real), in_shadow_count(&near));
    assert!(a > 1000, "the torus casts ({a} pixels)");
    let differing = real
        .pixels()
        .zip(near.pixels())
        .filter(|(p, q)| (p[0] < 128) != (q[0] < 128))
        .count();
    assert!(
        differing * 50 < a,
        "the near instance's shadow against the object's: {b} vs {a} pixels, {differing} differ"
    );
    // From afar the instance is a card, casting its capture's cut-out; coming near, the map
    // follows: the same mask as a scene first drawn from near.
    let gpu = common::gpu();
    let mut renderer = Renderer::new(&gpu).expect("renderer");
    renderer.set_debug_view(DebugView::ShadowMask);
    let mut scene = renderer
        .prepare(impostor_shadow_scene(12.0, true))
        .expect("prepare");
    let far = renderer
        .render_image(&mut scene, 0.0, SIZE, SIZE, false)
        .expect("render");
    let drawn = maps_drawn(&scene);
    keep("impostor-far-caster", &far);
    assert!(
        in_shadow_count(&far) > 1000,
        "the card casts ({} pixels)",
        in_shadow_count(&far)
    );
    scene.data.camera.position.y = 6.0;
    let came_near = renderer
        .render_image(&mut scene, 0.0, SIZE, SIZE, false)
        .expect("render");
    assert!(maps_drawn(&scene) > drawn, "the map is drawn again");
    assert_eq!(
        came_near, near,
        "the mask after coming near is the one drawn from near"
    );
    gpu.check_validation().expect("no validation errors");
}

#[test]
fn a_directional_maps_rasterised_slope_bias_is_the_one_its_cut_out_casters_compute() {
    // A directional map's opaque casters are drawn with no fragment stage, the slope bias
    // added by the rasteriser (`wgpu::DepthBiasState`); alpha-tested ones write the same
    // `z + slope_bias · max(|∂z/∂x|, |∂z/∂y|)` from their fragment stage
    // (`shadow_caster_depth`). A floor lit at 70° with the slope bias alone, too small to
    // take all its acne away: the opaque floor and the same floor alpha-tested (its alpha 1,
    // so nothing is cut) shadow themselves on the same pixels, and less than with no slope
    // bias and more than with the default one.
    let acne = |slope_bias: f32, material: &str| {
        let a = 70.0f32.to_radians();
        let body = format!(
            "[[lights]]\nkind = \"directional\"\ndirection = [{}, {}, 0.2]\n\
             shadows = {{ resolution = 512, cascades = 1, filter = \"hard\", bias = 0, \
             normal_bias = 0, slope_bias = {slope_bias} }}\n\n\
             [materials.floor]\n{material}\n\n\
             [[objects]]\nmesh = {{ kind = \"plane\", size = [8.0, 8.0] }}\nmaterial = \"floor\"\n",
            a.sin(),
            -a.cos()
        );
        let mask = render(top_down(6.0, &body), DebugView::ShadowMask);
        mask.pixels().map(|p| p[0] < 128).collect::<Vec<bool>>()
    };
    let opaque = "base_color = [0.8, 0.8, 0.8, 1.0]";
    let masked = "base_color = [0.8, 0.8, 0.8, 1.0]\nalpha = \"mask\"";
    let count = |m: &[bool]| m.iter().filter(|&&d| d).count();
    let pixels = (SIZE * SIZE) as usize;
    let (none, partial, full) = (acne(0.0, opaque), acne(0.3, opaque), acne(1.5, opaque));
    let partial_masked = acne(0.3, masked);
    let differ = partial
        .iter()
        .zip(&partial_masked)
        .filter(|(a, b)| a != b)
        .count();
    eprintln!(
        "acne pixels: {} (no slope bias), {} (0.3, opaque), {} (0.3, alpha-tested; {differ} \
         pixels differ), {} (1.5)",
        count(&none),
        count(&partial),
        count(&partial_masked),
        count(&full)
    );
    assert!(count(&none) > pixels / 4, "no slope bias: acne");
    assert!(
        count(&partial) < count(&none) * 3 / 4 && count(&partial) > pixels / 20,
        "a slope bias of 0.3 takes some acne away, not all"
    );
    assert_eq!(count(&full), 0, "the default slope bias takes it all away");
    assert!(
        differ <= pixels / 100,
        "the rasteriser's bias and the fragment stage's differ on {differ} pixels"
    );
}
