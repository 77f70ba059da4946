//! `mappa explain` as a test (issue 29): at a grid of pixels of every built-in scene and of
//! a glTF sample model, the CPU chain's colour equals the GPU's, and what the explanation
//! says covers the pixel is what the scene's geometry says (a ray cast through the
//! pixel centre against the scene's triangles, not the renderer's own code).

mod common;

use common::gpu;
use glam::Vec3;
use mappa::explain::{Covered, DOCS_HEADINGS, Explanation, anchor, explain_pixels};
use mappa::render::Renderer;
use mappa::scene::SceneData;

/// 12 × 8 pixels spread evenly over a `w`×`h` frame.
fn grid(w: u32, h: u32) -> Vec<(u32, u32)> {
    let mut pixels = Vec::new();
    for j in 0..8 {
        for i in 0..12 {
            pixels.push(((2 * i + 1) * w / 24, (2 * j + 1) * h / 16));
        }
    }
    pixels
}

fn explain_scene(mut data: SceneData, pixels: &[(u32, u32)], size: (u32, u32)) -> Vec<Explanation> {
    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).expect("renderer");
    let mut msaa = false;
    let _ = renderer.fit_to_adapter(&mut data, &mut msaa);
    let t = data.preview_time;
    let mut scene = renderer.prepare(data).expect("prepare");
    let out = explain_pixels(&mut renderer, &mut scene, t, size, pixels).expect("explain");
    gpu.check_validation().expect("no wgpu validation errors");
    out
}

/// Every drawn object's (and instance's) nearest triangle along the ray, nearest first:
/// (distance, object, (placement, triangle)).
fn ray_hits(data: &SceneData, t: f32, o: Vec3, d: Vec3) -> Vec<(f32, usize, (usize, usize))> {
    let mut hits = Vec::new();
    for (i, object) in data.objects.iter().enumerate() {
        if !object.visible {
            continue;
        }
        let mesh = &data.meshes[object.mesh];
        for (k, m) in object.placements(t).into_iter().enumerate() {
            let p: Vec<Vec3> = mesh
                .vertices
                .iter()
                .map(|v| m.transform_point3(Vec3::from(v.position)))
                .collect();
            let nearest = mesh
                .indices
                .chunks_exact(3)
                .enumerate()
                .filter_map(|(n, tri)| {
                    let [a, b, c] = [0, 1, 2].map(|k| p[tri[k] as usize]);
                    common::ray_triangle(o, d, a, b, c, f32::INFINITY).map(|h| (h, n))
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((h, n)) = nearest {
                hits.push((h, i, (k, n)));
            }
        }
    }
    hits.sort_by(|a, b| a.0.total_cmp(&b.0));
    hits
}

/// The nearest triangle of any drawn object along the ray: (distance, object), and the
/// distance of the nearest hit of any other object (to skip pixels where two surfaces
/// meet within a hair).
fn ray_cast(data: &SceneData, t: f32, o: Vec3, d: Vec3) -> Option<(f32, usize, f32)> {
    let hits = ray_hits(data, t, o, d);
    let &(t0, first, _) = hits.first()?;
    let other = hits
        .iter()
        .find(|(_, i, _)| *i != first)
        .map_or(f32::INFINITY, |h| h.0);
    Some((t0, first, other))
}

/// Whether the scene's geometry as the CPU has it is where the GPU draws `object`: not
/// displaced in the vertex stage, not cut out by alpha, not an impostor's model.
fn geometry_is_exact(data: &SceneData, object: usize) -> bool {
    let o = &data.objects[object];
    let m = &data.materials[o.material];
    m.detail.displacement.is_none()
        && !matches!(m.alpha, mappa::scene::AlphaMode::Mask { .. })
        && !m.blended()
        && !data.impostors.iter().any(|g| g.object == object)
}

#[derive(Default)]
struct Tally {
    surfaces: usize,
    compared_written: usize,
    ray_checked: usize,
    sky: usize,
    /// |CPU texel − GPU sample| of each cube-mapped reflection the CPU can read.
    cube_differences: Vec<f32>,
    /// Each shadow-map comparison explained.
    shadows: Vec<mappa::explain::ShadowTest>,
    /// Billboard and impostor cards explained, and those held to the ray cast.
    cards: usize,
    cards_ray_checked: usize,
    /// Impostor atlas cells compared, and those where the CPU's equals the GPU's.
    cells: usize,
    cells_equal: usize,
    /// Pixels under the lens flare or a sprite held to the frame.
    flare: usize,
    sprites: usize,
    /// Under particles: the steps between the chain and the frame, and how many
    /// fragments the chain blended there.
    particles: Vec<(u8, usize, String)>,
}

fn check(
    name: &str,
    data: &SceneData,
    size: (u32, u32),
    explanations: &[Explanation],
    tally: &mut Tally,
) {
    let t = data.preview_time;
    let camera = data.camera_at(t);
    for e in explanations {
        let (x, y) = e.pixel;
        let at = format!("{name} pixel {x},{y}");
        if let Some(diff) = e.surface_difference() {
            tally.surfaces += 1;
            assert!(
                diff <= 2,
                "{at}: the CPU chain's colour {:?} is {diff} steps from the GPU fragment's {:?}\n{e}",
                e.predicted,
                e.gpu_encoded
            );
        }
        if e.drawn_after.is_empty() && e.particle_fragments > 0 {
            tally
                .particles
                .push((e.difference(), e.particle_fragments, at.clone()));
        } else if e.drawn_after.is_empty() {
            tally.compared_written += 1;
            tally.flare += usize::from(e.steps.iter().any(|s| s.title == "Lens flare"));
            tally.sprites += usize::from(e.sprite.is_some());
            assert!(
                e.difference() <= 2,
                "{at}: predicted {:?}, the frame holds {:?}\n{e}",
                e.predicted,
                e.written
            );
        }
        if e.covered == Covered::Skybox {
            tally.sky += 1;
        }
        tally.shadows.extend(&e.shadows);
        if let Some(mappa::explain::CubeLookup {
            cpu: Some(cpu),
            gpu,
            ..
        }) = e.cube_lookup
        {
            tally.cube_differences.push((cpu - gpu).abs().max_element());
        }
        // §7: the uv where the pixel ray meets the card by the CPU's basis is the GPU's
        // (a basis turned wrong, or a flipped v, lands elsewhere on the card).
        if let Some((cpu, gpu)) = e.card_uv {
            tally.cards += 1;
            let cpu = cpu.unwrap_or_else(|| panic!("{at}: the pixel ray misses the card\n{e}"));
            assert!(
                (cpu - gpu).abs().max_element() <= 2e-3,
                "{at}: the CPU finds the card at uv {cpu}, the GPU drew uv {gpu}\n{e}"
            );
        }
        if let Some((cpu, gpu)) = e.atlas_cell {
            tally.cells += 1;
            tally.cells_equal += usize::from(cpu == gpu);
        }
        let (o, d) = mappa::math::pixel_ray(&camera, x as f32, y as f32, size.0, size.1);
        let hit = ray_cast(data, t, o, d);
        match (&e.covered, hit) {
            (Covered::Billboard { .. } | Covered::Impostor { .. }, hit) => {
                // The card's fragment lies on the pixel ray, nearer than the first
                // surface the ray meets.
                let (p, _) = e.position.expect("a card has a position");
                let along = (p - o).dot(d);
                assert!(
                    (p - (o + d * along)).length() <= 2e-3 * along.max(1.0),
                    "{at}: the card's fragment {p} is off the pixel ray\n{e}"
                );
                if let Some((dist, first, _)) = hit.filter(|h| geometry_is_exact(data, h.1)) {
                    tally.cards_ray_checked += 1;
                    assert!(
                        along <= dist * (1.0 + 1e-3),
                        "{at}: the card at distance {along} lies behind object {first} at {dist}\n{e}"
                    );
                }
            }
            (Covered::Surface { object, .. }, Some((dist, first, other))) => {
                let exact = geometry_is_exact(data, *object) && geometry_is_exact(data, first);
                if exact && (other - dist) > 1e-3 * dist {
                    tally.ray_checked += 1;
                    assert_eq!(
                        *object, first,
                        "{at}: explained as object {object}, the ray meets object {first} first\n{e}"
                    );
                    let (p, _) = e.position.expect("a surface has a position");
                    let expected = o + d * dist;
                    assert!(
                        p.distance(expected) <= 2e-3 * dist.max(1.0),
                        "{at}: the fragment is at {p}, the ray meets the surface at {expected}"
                    );
                }
            }
            (Covered::Surface { object, .. }, None) => {
                assert!(
                    !geometry_is_exact(data, *object),
                    "{at}: explained as object {object}, the ray meets nothing\n{e}"
                );
            }
            (_, Some((_, first, _))) => {
                assert!(
                    !geometry_is_exact(data, first),
                    "{at}: explained as {:?}, the ray meets object {first}",
                    e.covered
                );
            }
            (_, None) => {}
        }
    }
}

#[test]
fn at_every_builtin_scene_the_cpu_chain_predicts_the_gpu() {
    let size = (320, 180);
    let pixels = grid(size.0, size.1);
    let mut tally = Tally::default();
    let mut titles_seen = std::collections::BTreeSet::new();
    let mut sections_seen = std::collections::BTreeSet::new();
    let mut explained = 0;
    for scene in mappa::scenes::BUILTIN_SCENES {
        if std::env::var("ONLY").is_ok_and(|o| o != scene.name) {
            continue;
        }
        eprintln!("scene {}", scene.name);
        let data = scene.load().expect("built-in scene");
        let explanations = explain_scene(data.clone(), &pixels, size);
        explained += explanations.len();
        check(scene.name, &data, size, &explanations, &mut tally);
        for e in &explanations {
            for s in &e.steps {
                titles_seen.insert(s.title);
                sections_seen.insert(s.section);
            }
        }
    }
    eprintln!(
        "{} surface pixels held to the GPU's fragment, {} to the frame, {} to the ray cast, {} sky pixels",
        tally.surfaces, tally.compared_written, tally.ray_checked, tally.sky
    );
    // Nothing the built-in scenes draw is left out of the prediction: every pixel of the
    // grid, with its particles or without, is held to the frame.
    assert_eq!(
        tally.compared_written + tally.particles.len(),
        explained,
        "pixels explained with something drawn after them left out"
    );
    eprintln!(
        "{} cards explained ({} held to the ray cast), atlas cells: {} of {} equal; {} flare and {} sprite pixels held to the frame",
        tally.cards,
        tally.cards_ray_checked,
        tally.cells_equal,
        tally.cells,
        tally.flare,
        tally.sprites
    );
    let mut steps: Vec<u8> = tally.particles.iter().map(|p| p.0).collect();
    steps.sort_unstable();
    let within = steps.iter().filter(|&&d| d <= 2).count();
    let fragments: usize = tally.particles.iter().map(|p| p.1).sum();
    eprintln!(
        "particles: {} pixels ({fragments} fragments) held to the frame, {within} within 2 steps, median {:?}, worst {:?}, {} with at most 8 fragments",
        steps.len(),
        steps.get(steps.len() / 2),
        tally.particles.iter().max_by_key(|p| p.0),
        tally.particles.iter().filter(|p| p.1 <= 8).count()
    );
    // §10: every particle fragment at the pixel, walked in the order drawn, blended and
    // stored as the frame's target stores it, by the adapter's own sRGB conversions
    // (`gpu::SrgbStore`): with the exact transfer function instead, lavapipe's pixels
    // under dozens of faint fragments drift up to 6 steps away (50 of the 64 pixels of the
    // five smaller particle scenes within 2). particles-million's million slots are walked
    // too.
    for (d, n, at) in &tally.particles {
        assert!(
            *d <= 2,
            "{at}: {n} particle fragments, {d} steps from the frame"
        );
    }
    assert!(
        steps.len() >= 100 && tally.particles.iter().filter(|p| p.1 > 8).count() >= 40,
        "particle pixels: {} in all, {} under more than 8 fragments",
        steps.len(),
        tally.particles.iter().filter(|p| p.1 > 8).count()
    );
    // The flare and the sprites are the frame's last stages: at their pixels the whole
    // chain is held to what the frame holds.
    assert!(
        tally.flare >= 5 && tally.sprites >= 5,
        "flare pixels {}, sprite pixels {}",
        tally.flare,
        tally.sprites
    );
    assert!(
        tally.cards >= 20,
        "only {} card pixels explained",
        tally.cards
    );
    // The CPU picks the cell nearest the direction from the card's centre to the eye; the
    // GPU picks it per vertex from the same direction: they differ only on a cell border.
    assert!(
        tally.cells >= 3 && tally.cells_equal * 10 >= tally.cells * 9,
        "atlas cells: {} of {} equal",
        tally.cells_equal,
        tally.cells
    );
    // The grid reaches every stage the chain explains.
    for title in [
        "Texture splatting",
        "Displacement mapping",
        "Bump mapping",
        "Normal mapping (tangent space)",
        "Normal mapping (object space)",
        "Parallax occlusion mapping",
        "Cube environment map",
        "Sphere map (the slide's)",
        "Sphere map (view space, matcap)",
        "Planar mirror",
        "Blinn-Phong",
        "Physically based shading",
        "Skybox",
        "Reflection mixed in",
        "Billboard basis",
        "Billboard texel",
        "Impostor (octahedral atlas)",
        "Impostor (one capture)",
        "Lens flare",
        "Sprite",
        "Particles",
        "Shadow maps",
        "Shadow filter: PCF",
        "Shadow filter: PCSS",
        "Dynamic cube map (the object's own probe)",
        "Tone mapping",
    ] {
        assert!(
            titles_seen.contains(title),
            "no grid pixel of any built-in scene explains {title:?}: {titles_seen:?}"
        );
    }
    // Every registered technique is explained at some grid pixel, under its own section.
    if std::env::var("ONLY").is_err() {
        for t in mappa::techniques::registry::REGISTRY {
            assert!(
                sections_seen.contains(t.section),
                "no grid pixel explains §{} ({}): sections seen {sections_seen:?}",
                t.section,
                t.name
            );
        }
    }
    assert!(
        tally.ray_checked >= 200,
        "only {} pixels held to the ray cast",
        tally.ray_checked
    );
    // The CPU's cube lookup (the Vulkan table, bilinear at level 0) against the GPU
    // sampler's own face selection: the same texels but where the GPU's mip level blurs
    // (curved reflectors minify the sky); a face or an orientation wrong would be a
    // different part of the sky or the ground.
    let d = &mut tally.cube_differences;
    d.sort_by(f32::total_cmp);
    let near = d.iter().filter(|&&x| x <= 0.05).count();
    eprintln!(
        "cube lookups: {} compared, {near} within 0.05, median {:?}, worst {:?}",
        d.len(),
        d.get(d.len() / 2),
        d.last()
    );
    assert!(d.len() >= 20, "only {} cube lookups compared", d.len());
    // §12: the lecture's comparison at the point's texel, z − bias ≤ stored, against what
    // the GPU's filter let through (away from a hair's breadth of the stored depth). A
    // hard filter is that comparison; PCF and PCSS average a disc around it, so they agree
    // with it but at shadow edges.
    let clear: Vec<_> = tally
        .shadows
        .iter()
        .filter(|s| (s.depth - s.stored).abs() > 1e-3)
        .collect();
    let agree = clear
        .iter()
        .filter(|s| (s.visibility > 0.5) == s.lit_at_centre)
        .count();
    let shadowed = clear.iter().filter(|s| !s.lit_at_centre).count();
    eprintln!(
        "shadow comparisons: {} explained, {} clear of the stored depth, {agree} agree with the filter, {shadowed} in shadow",
        tally.shadows.len(),
        clear.len()
    );
    assert!(
        clear.len() >= 20 && shadowed >= 3,
        "too few shadow comparisons"
    );
    for s in clear.iter().filter(|s| s.filter == "hard") {
        assert_eq!(s.visibility, f32::from(u8::from(s.lit_at_centre)), "{s:?}");
    }
    assert!(
        agree * 100 >= clear.len() * 85,
        "{agree} of {} agree",
        clear.len()
    );
    // §12's filters, tap by tap (check_filter_taps); the penumbrae are rare on the grid,
    // and crossed on purpose in a_shadow_filter_s_taps_give_its_penumbra.
    let (filtered, partial, pcss) = check_filter_taps(&tally.shadows);
    eprintln!(
        "shadow filters: {filtered} explained tap by tap ({pcss} PCSS with blockers), {partial} in a penumbra"
    );
    assert!(
        filtered >= 20 && pcss >= 1,
        "too few filtered shadow lookups"
    );
    assert!(
        near * 10 >= d.len() * 9,
        "{near} of {} cube lookups within 0.05: {d:?}",
        d.len()
    );
}

/// §12's PCF and PCSS filters, tap by tap, at every lookup of `shadows` that the shading
/// took: the disc the CPU turns (2π × the pixel's gradient noise) and sizes (the light's
/// radius; PCSS: the penumbra of the blockers found) is the one the GPU took, and what the
/// CPU makes of the 16 comparisons (the rim's early out, else their mean) is what the GPU's
/// filter let through. Returns how many were checked, how many lie in a penumbra (neither
/// 0 nor 1) and how many are PCSS lookups that found blockers.
fn check_filter_taps(shadows: &[mappa::explain::ShadowTest]) -> (usize, usize, usize) {
    let filtered: Vec<_> = shadows
        .iter()
        .filter(|s| s.looked_up)
        .filter_map(|s| s.taps.map(|t| (s, t)))
        .collect();
    let tau = std::f32::consts::TAU;
    for (s, t) in &filtered {
        let turn = (t.angle.0 - t.angle.1).rem_euclid(tau);
        assert!(
            turn.min(tau - turn) < 1e-3,
            "disc turn {:?}: {s:?}",
            t.angle
        );
        assert!(
            (t.radius.0 - t.radius.1).abs() <= 1e-3 * t.radius.1.abs().max(1.0),
            "disc radius {:?}: {s:?}",
            t.radius
        );
        assert!(
            (t.visibility - s.visibility).abs() <= 1e-5,
            "taps give {}, the filter {}: {s:?}",
            t.visibility,
            s.visibility
        );
    }
    let partial = filtered
        .iter()
        .filter(|(_, t)| t.visibility > 0.0 && t.visibility < 1.0)
        .count();
    let pcss = filtered.iter().filter(|(_, t)| t.blocker.is_some()).count();
    (filtered.len(), partial, pcss)
}

/// Rows of `shadows` that cross the spot light's PCSS shadow of the cube and the point
/// light's PCF shadows of the columns: every filtered lookup there explained tap by tap
/// (`check_filter_taps`), dozens of them in a penumbra.
#[test]
fn a_shadow_filter_s_taps_give_its_penumbra() {
    let data = mappa::scenes::load_builtin("shadows").expect("shadows");
    let size = (960, 540);
    let pixels: Vec<(u32, u32)> = [335, 345, 355, 390, 400]
        .into_iter()
        .flat_map(|y| (440..900).step_by(2).map(move |x| (x, y)))
        .collect();
    let explained = explain_scene(data, &pixels, size);
    let shadows: Vec<_> = explained.iter().flat_map(|e| e.shadows.clone()).collect();
    let (filtered, partial, pcss) = check_filter_taps(&shadows);
    let by_light = |light: usize| {
        shadows
            .iter()
            .filter(|s| s.light == light && s.looked_up && s.taps.is_some())
            .filter(|s| s.visibility > 0.0 && s.visibility < 1.0)
            .count()
    };
    eprintln!(
        "{filtered} filtered lookups across penumbrae: {partial} in a penumbra ({pcss} PCSS \
         with blockers); in a penumbra, by light: {:?}",
        (0..3).map(by_light).collect::<Vec<_>>()
    );
    assert!(partial >= 20, "only {partial} lookups in a penumbra");
    assert!(pcss >= 20, "only {pcss} PCSS lookups found blockers");
}

/// Probe mode off costs the frame nothing: the probe's record writes are compiled only
/// into pipelines with `features::PIXEL_PROBE` (a pipeline constant), and frames, with or
/// without MSAA, build none of them; explaining a pixel builds them beside the frame's,
/// and a frame after it builds nothing more.
#[test]
fn frames_draw_with_no_probe_pipeline_until_a_pixel_is_explained() {
    let probe = mappa::render::features::PIXEL_PROBE;
    let gpu = gpu();
    for name in [
        "basics",
        "shadows",
        "pbr",
        "billboards",
        "fire",
        "terrain-splat",
    ] {
        let data = mappa::scenes::load_builtin(name).expect("built-in");
        let t = data.preview_time;
        let mut renderer = Renderer::new(&gpu).expect("renderer");
        let mut scene = renderer.prepare(data).expect("prepare");
        let probes = |r: &Renderer| {
            r.surface_pipeline_keys()
                .iter()
                .filter(|k| k.features & probe != 0)
                .count()
        };
        for msaa in [false, true] {
            renderer
                .render_image(&mut scene, t, 160, 90, msaa)
                .expect("render");
        }
        let frame_pipelines = renderer.surface_pipeline_keys().len();
        assert!(frame_pipelines > 0, "{name}: no surface pipeline");
        assert_eq!(
            probes(&renderer),
            0,
            "{name}: a frame built a probe pipeline"
        );
        explain_pixels(&mut renderer, &mut scene, t, (160, 90), &[(80, 45)]).expect("explain");
        assert!(
            probes(&renderer) > 0,
            "{name}: the probe built no probe pipeline"
        );
        let after = renderer.surface_pipeline_keys().len();
        renderer
            .render_image(&mut scene, t, 160, 90, false)
            .expect("render");
        assert_eq!(
            renderer.surface_pipeline_keys().len(),
            after,
            "{name}: the frame after the probe built another pipeline"
        );
    }
    gpu.check_validation().expect("no wgpu validation errors");
}

#[test]
fn a_glb_sample_model_is_explained_as_the_gpu_draws_it() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/assets/khronos");
    for model in [
        "NormalTangentMirrorTest",
        "VertexColorTest",
        "TextureCoordinateTest",
    ] {
        let folder = root.join(model);
        let file = std::fs::read_dir(&folder)
            .expect("model folder")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .find(|p| p.extension().is_some_and(|x| x == "gltf" || x == "glb"))
            .expect("a glTF file");
        let data = mappa::scene::load_model_file(&file, false, None).expect("model");
        let size = (256, 256);
        let pixels = grid(size.0, size.1);
        let explanations = explain_scene(data.clone(), &pixels, size);
        let mut tally = Tally::default();
        check(model, &data, size, &explanations, &mut tally);
        assert!(
            tally.surfaces >= 10,
            "{model}: only {} surface pixels",
            tally.surfaces
        );
    }
}

/// §7's blended cards (no built-in scene has one): the billboards scene with every group
/// `alpha = "blend"` and a translucent tint. Where one card lies over the ground, the
/// chain's `α·c + (1 − α)·c_behind` is what the frame holds.
#[test]
fn a_blended_billboard_is_explained_as_its_blend_over_the_ground() {
    let scenes = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let text = std::fs::read_to_string(scenes.join("billboards.toml"))
        .expect("billboards.toml")
        .replace(
            "texture = \"tree\"\n",
            "texture = \"tree\"\nalpha = \"blend\"\ntint = [1.0, 0.9, 0.8, 0.6]\n",
        );
    let data = mappa::scene::load_scene_str(
        &text,
        &scenes.join("blended-billboards.toml"),
        &mappa::assets::AssetRoot::Dir {
            root: scenes.clone(),
            allow_outside: false,
        },
    )
    .expect("the blended billboards scene");
    assert!(data.billboards.iter().all(|g| g.blend));
    let size = (320, 180);
    let mut pixels = grid(size.0, size.1);
    // Around the five single trees' canopies, left to right.
    for x in [64, 112, 160, 208, 255] {
        pixels.extend((0..5).map(|k| (x + k % 2 * 4, 70 + 4 * k)));
    }
    let explanations = explain_scene(data.clone(), &pixels, size);
    let mut tally = Tally::default();
    check("blended billboards", &data, size, &explanations, &mut tally);
    let blended: Vec<_> = explanations
        .iter()
        .filter(|e| {
            e.steps
                .iter()
                .any(|s| s.title == "Alpha blending over what lies behind")
        })
        .collect();
    let alone = blended.iter().filter(|e| e.drawn_after.is_empty()).count();
    eprintln!(
        "{} blended card pixels, {alone} with one card over the ground (held to the frame)",
        blended.len()
    );
    assert!(
        alone >= 10,
        "only {alone} pixels of one blended card over the ground"
    );
}

/// glTF's blended materials (AlphaBlendModeTest's MatBlend panel, the Khronos sample): where
/// one blended surface lies over the opaque bed, the chain's `α·c + (1 − α)·c_behind` of
/// the two surfaces' chains is what the frame holds, and the blended fragment's own colour
/// is the GPU's.
#[test]
fn a_blended_gltf_surface_is_explained_over_what_lies_behind_it() {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/assets/khronos/AlphaBlendModeTest/AlphaBlendModeTest.gltf");
    let data = mappa::scene::load_model_file(&file, false, None).expect("model");
    let size = (960, 540);
    // The blend panel (the second from the left in the default view) and the grid.
    let mut pixels = grid(size.0, size.1);
    for y in (240..310).step_by(7) {
        for x in (390..425).step_by(7) {
            pixels.push((x, y));
        }
    }
    let explanations = explain_scene(data.clone(), &pixels, size);
    let mut tally = Tally::default();
    check("AlphaBlendModeTest", &data, size, &explanations, &mut tally);
    let blended: Vec<_> = explanations.iter().filter(|e| e.blended_surface).collect();
    let alone = blended.iter().filter(|e| e.drawn_after.is_empty()).count();
    let translucent = blended
        .iter()
        .filter(|e| {
            e.steps.iter().any(|s| {
                s.title == "Blended surface over what lies behind"
                    && s.values.iter().any(|(k, v)| {
                        k == "α" && v.parse::<f32>().is_ok_and(|a| a > 0.05 && a < 0.95)
                    })
            })
        })
        .count();
    eprintln!(
        "{} blended pixels, {alone} over the bed alone (held to the frame), {translucent} translucent",
        blended.len()
    );
    assert!(
        alone >= 20 && translucent >= 10,
        "{alone} blended pixels alone, {translucent} translucent"
    );
}

/// A sphere's point whose normal bisects the view direction and `axis` reflects the view
/// ray along `axis`: the explanation there must name that face of the cube, as the docs'
/// table does (the face is the major axis of r, its sign the face's).
#[test]
fn the_chrome_sphere_reports_the_face_its_reflection_points_at() {
    let data = mappa::scenes::load_builtin("env-cube").expect("env-cube");
    let t = data.preview_time;
    let camera = data.camera_at(t);
    let sphere = data
        .objects
        .iter()
        .find(|o| o.name == "chrome sphere")
        .expect("chrome sphere");
    let centre = sphere.model_matrix(t).transform_point3(Vec3::ZERO);
    let radius = 0.9 * sphere.scale.x;
    let size = (640, 480);
    let view_proj = camera.view_projection(size.0 as f32 / size.1 as f32);
    let mut pixels = Vec::new();
    let axes = [(Vec3::X, "+x"), (Vec3::NEG_X, "-x"), (Vec3::Y, "+y")];
    for (axis, _) in axes {
        // Fixed point: n = normalize(v + axis), v from the point to the eye.
        let mut p = centre + radius * (camera.position - centre).normalize();
        for _ in 0..20 {
            let v = (camera.position - p).normalize();
            p = centre + radius * (v + axis).normalize();
        }
        let ndc = view_proj.project_point3(p);
        pixels.push((
            ((ndc.x * 0.5 + 0.5) * size.0 as f32) as u32,
            ((0.5 - ndc.y * 0.5) * size.1 as f32) as u32,
        ));
    }
    let explanations = explain_scene(data, &pixels, size);
    for ((_, face), e) in axes.iter().zip(&explanations) {
        assert!(
            matches!(&e.covered, Covered::Surface { name, .. } if name == "chrome sphere"),
            "pixel {:?} is not on the chrome sphere:\n{e}",
            e.pixel
        );
        assert_eq!(e.face, Some(*face), "pixel {:?}:\n{e}", e.pixel);
    }
}

#[test]
fn every_section_an_explanation_links_to_is_a_heading_of_the_docs() {
    let docs = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/techniques.md"),
    )
    .expect("docs/techniques.md");
    for (number, heading) in DOCS_HEADINGS {
        assert!(
            docs.lines()
                .any(|l| l == format!("## {heading}") || l == format!("### {heading}")),
            "docs/techniques.md has no heading \"{heading}\" (§{number})"
        );
    }
    assert_eq!(
        anchor("13. Physically based shading"),
        "13-physically-based-shading"
    );
    assert_eq!(
        anchor("1. Texture splatting (multitexturing)"),
        "1-texture-splatting-multitexturing"
    );
}

/// Vulkan's standard locations of a pixel's 4 samples, from its top-left corner (the
/// Vulkan specification's table "Standard sample locations"; D3D's are the same).
const STANDARD_4_SAMPLES: [(f32, f32); 4] = [
    (0.375, 0.125),
    (0.875, 0.375),
    (0.125, 0.625),
    (0.625, 0.875),
];

#[test]
fn the_msaa_frame_is_the_explained_one_wherever_the_samples_meet_one_surface() {
    let size = (320, 180);
    let pixels: Vec<(u32, u32)> = (0..size.1 / 8)
        .flat_map(|j| (0..size.0 / 8).map(move |i| (8 * i + 3, 8 * j + 3)))
        .collect();
    let (mut inside, mut inside_equal, mut edges, mut edges_apart) = (0, 0, 0, 0);
    for name in ["basics", "shadows"] {
        let mut data = mappa::scenes::load_builtin(name).expect("built-in scene");
        let gpu = gpu();
        let mut renderer = Renderer::new(&gpu).expect("renderer");
        let mut msaa = true;
        let _ = renderer.fit_to_adapter(&mut data, &mut msaa);
        assert!(msaa, "{name}: this adapter resolves no MSAA");
        let t = data.preview_time;
        let mut scene = renderer.prepare(data).expect("prepare");
        let mut explanations =
            explain_pixels(&mut renderer, &mut scene, t, size, &pixels).expect("explain");
        mappa::explain::add_msaa_frame(&mut renderer, &mut scene, (t, size), &mut explanations)
            .expect("the MSAA frame");
        gpu.check_validation().expect("no wgpu validation errors");
        let geometry = &scene.data;
        let camera = geometry.camera_at(t);
        for e in &explanations {
            let (x, y) = e.pixel;
            let msaa = e.msaa_frame.expect("every pixel has its MSAA colour");
            let steps = e.msaa_difference().expect("and its difference");
            // The triangle each sample's ray meets first: (object, (placement, triangle));
            // None where it meets none, or two within a hair.
            let triangle_at = |sx: f32, sy: f32| {
                let (o, d) = mappa::math::pixel_ray(
                    &camera,
                    x as f32 + sx - 0.5,
                    y as f32 + sy - 0.5,
                    size.0,
                    size.1,
                );
                let hits = ray_hits(geometry, t, o, d);
                let &(t0, object, triangle) = hits.first()?;
                let apart = hits.get(1).is_none_or(|h| h.0 - t0 > 1e-3 * t0.max(1.0));
                apart.then_some((object, triangle))
            };
            let centre = triangle_at(0.5, 0.5);
            let samples = STANDARD_4_SAMPLES.map(|(sx, sy)| triangle_at(sx, sy));
            let one_surface = matches!(&e.covered, Covered::Surface { object, .. }
                if Some(*object) == centre.map(|c| c.0) && geometry_is_exact(geometry, *object))
                && samples.iter().all(|s| *s == centre)
                && e.drawn_after.is_empty()
                && e.difference() <= 2;
            if one_surface {
                inside += 1;
                // The resolved colour is the one shading of the pixel's centre, which the
                // chain predicts.
                let predicted = (0..3).map(|c| msaa[c].abs_diff(e.predicted[c])).max();
                inside_equal += usize::from(steps <= 2 && predicted <= Some(3));
            } else if samples.iter().any(|s| *s != samples[0]) {
                edges += 1;
                edges_apart += usize::from(steps > 2);
            }
        }
    }
    eprintln!(
        "{inside} pixels whose samples meet one surface, {inside_equal} within 2/255; \
         {edges} on edges, {edges_apart} more than 2/255 apart"
    );
    assert!(inside >= 500, "only {inside} pixels inside one surface");
    // Measured: 824 of 825; the one apart lies by the displaced sphere's silhouette in
    // `shadows`, whose displaced samples the ray cast of its flat triangles cannot see.
    assert!(
        inside_equal as f64 >= 0.995 * inside as f64,
        "the MSAA frame differs from the explained one inside surfaces: {inside_equal} of {inside}"
    );
    // Where the samples meet different surfaces the resolve mixes them: the frame is
    // multisampled, and the explanation of the centre alone does not predict it.
    assert!(
        edges_apart >= 10,
        "only {edges_apart} of {edges} edge pixels differ: was the MSAA frame multisampled?"
    );
}
