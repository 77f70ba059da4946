//! The material model glTF files and TOML scenes share: emissive light, ambient occlusion,
//! alpha modes (mask, blend sorted back to front), double sides, the normal map's scale and
//! green convention. Each checked against what the formula gives analytically, with the
//! scene written in TOML as a user writes it.

mod common;

use common::{lin, render, scene_from_toml};
use glam::Vec3;
use mappa::gpu::RgbaImage;
use mappa::math::{occlusion_factor, texture_transform};

const SIZE: u32 = 64;

/// A 2×2 quad facing +Z filling the view of an orthographic camera on +Z, with
/// `material` (TOML lines of `[materials.m]`) and the rest of the scene `extra`.
fn quad(material: &str, extra: &str) -> String {
    format!(
        "[scene]\nbackground = [0, 0, 0]\nambient = [0, 0, 0]\n\
         [camera]\nposition = [0, 0, 5]\ntarget = [0, 0, 0]\nprojection = \"orthographic\"\n\
         ortho_height = 2\n\
         [textures.checker]\nprocedural = {{ kind = \"checker\", size = 64, cells = 2 }}\n\
         color_space = \"linear\"\nfilter = \"nearest\"\nmipmaps = false\n\
         [materials.m]\n{material}\n\
         [[objects]]\nmesh = {{ kind = \"plane\", size = [2, 2] }}\nrotation = [90, 0, 0]\n\
         material = \"m\"\n{extra}"
    )
}

fn linear(image: &RgbaImage, x: u32, y: u32) -> Vec3 {
    let p = image.get_pixel(x, y);
    Vec3::new(lin(p[0]), lin(p[1]), lin(p[2]))
}

fn shot(text: &str) -> RgbaImage {
    render(scene_from_toml(text), 0.0, SIZE, SIZE, false)
}

#[test]
fn emissive_light_is_added_where_no_lamp_shines() {
    // No light, no ambient: the quad shows exactly its emissive colour; with an emissive
    // map (a 2×2 checker) only the white cells emit.
    let image = shot(&quad("emissive = [0.2, 0.4, 0.6]", ""));
    let c = linear(&image, 32, 32);
    assert!(
        (c - Vec3::new(0.2, 0.4, 0.6)).abs().max_element() < 0.01,
        "{c}"
    );
    let image = shot(&quad(
        "emissive = [0.2, 0.4, 0.6]\nemissive_map = \"checker\"",
        "",
    ));
    let (a, b) = (linear(&image, 16, 16), linear(&image, 48, 16));
    let (lit, dark) = if a.x > b.x { (a, b) } else { (b, a) };
    assert!(
        (lit - Vec3::new(0.2, 0.4, 0.6)).abs().max_element() < 0.01,
        "{lit}"
    );
    assert!(dark.max_element() < 0.005, "{dark}");
}

#[test]
fn occlusion_scales_the_ambient_term_and_leaves_direct_light_alone() {
    // Ambient light only: cells of the occlusion map at 0 and 1 give
    // ambient · albedo · (1 + s (r − 1)) for r = 0 and r = 1.
    let s = 0.6;
    let material = format!(
        "base_color = [0.8, 0.8, 0.8, 1]\nocclusion_map = \"checker\"\nocclusion_strength = {s}"
    );
    let image =
        shot(&quad(&material, "").replace("ambient = [0, 0, 0]", "ambient = [0.5, 0.5, 0.5]"));
    let (a, b) = (linear(&image, 16, 16).x, linear(&image, 48, 16).x);
    let (open, occluded) = (a.max(b), a.min(b));
    let expected = |r: f32| 0.5 * 0.8 * occlusion_factor(r, s);
    assert!((open - expected(1.0)).abs() < 0.01, "open cell {open}");
    assert!(
        (occluded - expected(0.0)).abs() < 0.01,
        "occluded cell {occluded}, expected {}",
        expected(0.0)
    );
    // A light and no ambient: the occlusion map changes nothing.
    let light = "[[lights]]\nkind = \"directional\"\ndirection = [0, -0.3, -1]\n";
    let with = shot(&quad(
        "base_color = [0.8, 0.8, 0.8, 1]\nocclusion_map = \"checker\"",
        light,
    ));
    let without = shot(&quad("base_color = [0.8, 0.8, 0.8, 1]", light));
    assert!(with == without, "occlusion must not darken direct light");
}

#[test]
fn alpha_mask_keeps_or_drops_whole_fragments_at_the_cutoff() {
    // Base alpha 0.4: dropped under a cutoff of 0.5, kept (opaque: no blending with the
    // background) under 0.3.
    let unlit = "unlit = true\nbase_color = [1, 0, 0, 0.4]\nalpha = \"mask\"";
    let dropped = shot(&quad(&format!("{unlit}\nalpha_cutoff = 0.5"), ""));
    assert!(linear(&dropped, 32, 32).max_element() < 0.001);
    let kept = shot(&quad(&format!("{unlit}\nalpha_cutoff = 0.3"), ""));
    let c = linear(&kept, 32, 32);
    assert!((c - Vec3::X).abs().max_element() < 0.01, "kept opaque: {c}");
    // Blending the same material mixes it with the black background instead.
    let blended = shot(&quad(
        "unlit = true\nbase_color = [1, 0, 0, 0.4]\nalpha = \"blend\"",
        "",
    ));
    assert!((linear(&blended, 32, 32).x - 0.4).abs() < 0.01);
}

#[test]
fn blended_surfaces_are_drawn_back_to_front_whatever_their_order_in_the_file() {
    // A half-transparent red quad in front of a half-transparent blue one: over black,
    // c = 0.5 red + 0.5 (0.5 blue) when the far one is drawn first.
    let scene = |near_first: bool| {
        let near = "[[objects]]\nmesh = { kind = \"plane\", size = [2, 2] }\nrotation = [90, 0, 0]\n\
                    position = [0, 0, 1]\nmaterial = \"red\"\n";
        let far = "[[objects]]\nmesh = { kind = \"plane\", size = [2, 2] }\nrotation = [90, 0, 0]\n\
                   position = [0, 0, -1]\nmaterial = \"blue\"\n";
        let objects = if near_first {
            format!("{near}{far}")
        } else {
            format!("{far}{near}")
        };
        format!(
            "[scene]\nbackground = [0, 0, 0]\n\
             [camera]\nposition = [0, 0, 5]\ntarget = [0, 0, 0]\nprojection = \"orthographic\"\n\
             ortho_height = 2\n\
             [materials.red]\nunlit = true\nbase_color = [1, 0, 0, 0.5]\n\
             [materials.blue]\nunlit = true\nbase_color = [0, 0, 1, 0.5]\n{objects}"
        )
    };
    let a = shot(&scene(true));
    let b = shot(&scene(false));
    assert!(a == b, "the order in the file must not matter");
    let c = linear(&a, 32, 32);
    assert!(
        (c - Vec3::new(0.5, 0.0, 0.25)).abs().max_element() < 0.01,
        "red over blue expected, got {c}"
    );
}

#[test]
fn double_sided_surfaces_show_their_back_lit_through_the_reversed_normal() {
    // The quad turned away from the camera (its normal along −Z), a light from the
    // camera's side: single-sided it is culled; double-sided its back shades as a front
    // facing the light would, n·l with n reversed.
    let light = "[[lights]]\nkind = \"directional\"\ndirection = [0, 0, -1]\n";
    let away = |material: &str| {
        quad(material, light).replace("rotation = [90, 0, 0]", "rotation = [-90, 0, 0]")
    };
    let culled = shot(&away(
        "base_color = [0.8, 0.8, 0.8, 1]\nspecular = [0, 0, 0]",
    ));
    assert!(linear(&culled, 32, 32).max_element() < 0.001);
    let shown = shot(&away(
        "base_color = [0.8, 0.8, 0.8, 1]\nspecular = [0, 0, 0]\ndouble_sided = true",
    ));
    let c = linear(&shown, 32, 32);
    assert!(
        (c - Vec3::splat(0.8)).abs().max_element() < 0.01,
        "back face lit: {c}"
    );
}

#[test]
fn material_fields_that_need_another_are_refused_by_name() {
    for (material, field) in [
        ("alpha_cutoff = 0.5", "alpha_cutoff"),
        ("normal_scale = 2", "normal_scale"),
        ("occlusion_strength = 0.5", "occlusion_strength"),
        (
            "normal_map_convention = \"directx\"",
            "normal_map_convention",
        ),
        (
            "occlusion_strength = 2\nocclusion_map = \"checker\"",
            "occlusion_strength",
        ),
        // Physically based materials derive their specular from metallic and roughness.
        ("shading = \"pbr\"\nshininess = 40", "shininess"),
        ("shading = \"pbr\"\nspecular = [0.5, 0.5, 0.5]", "specular"),
        ("shading = \"pbr\"\nunlit = true", "shading"),
        ("shading = \"pbr\"\nmetallic = 1.5", "metallic"),
        ("roughness = -0.1", "roughness"),
        (
            "shading = \"pbr\"\nmetallic_roughness_map = \"nothing\"",
            "metallic_roughness_map",
        ),
    ] {
        let text = quad(material, "");
        let e = mappa::scene::load_scene_str(
            &text,
            std::path::Path::new("m.toml"),
            &mappa::assets::AssetRoot::Embedded(&[]),
        )
        .expect_err(material)
        .to_string();
        assert!(
            e.contains(&format!("materials.m.{field}")),
            "{material}: {e}"
        );
    }
}

#[test]
fn the_uv_transform_turns_scales_and_moves_the_lookup_as_its_formula_says() {
    // A 2×2 checker (nearest) on the quad, unlit, with scale, rotation and offset: every
    // pixel shows the checker cell that `texture_transform` of its UV names.
    let material = "unlit = true\ntexture = \"checker\"\nuv_scale = [1.5, 0.75]\n\
                    uv_rotation = 30\nuv_offset = [0.1, 0.3]";
    let text = quad(material, "").replace("color_space = \"linear\"", "color_space = \"srgb\"");
    let image = shot(&text);
    let (mut same, mut total) = (0, 0);
    for y in 0..SIZE {
        for x in 0..SIZE {
            // The quad's UV at the pixel centre: u along +x, v down the image.
            let uv = glam::Vec2::new(
                (x as f32 + 0.5) / SIZE as f32,
                (y as f32 + 0.5) / SIZE as f32,
            );
            let t = texture_transform(
                uv,
                glam::Vec2::new(1.5, 0.75),
                30f32.to_radians(),
                glam::Vec2::new(0.1, 0.3),
            );
            let white = common::on_white_cell(t);
            let shown = image.get_pixel(x, y)[0] > 127;
            total += 1;
            same += usize::from(white == shown);
        }
    }
    // Pixels on a cell edge may round either way.
    assert!(
        same * 100 > total * 97,
        "{same} of {total} pixels show the expected cell"
    );
}

#[test]
fn a_directx_normal_map_is_its_opengl_twin_with_green_flipped() {
    use mappa::assets::{ColorSpace, Image};
    use mappa::scene::{NormalMapData, NormalSpace, TextureData};
    // A bumpy height field baked to an OpenGL map, and the same map with green negated
    // (what a DirectX tool writes): each with its convention must shade identically.
    let height = Image::from_fn(64, 64, ColorSpace::Linear, |x, y| {
        let v = ((x as f32 * 0.3).sin() * (y as f32 * 0.2).cos()) * 0.5 + 0.5;
        [v, v, v, 1.0]
    });
    let opengl = mappa::techniques::normal_map::bake_normal_map(&height, 4.0);
    let directx = Image::from_fn(64, 64, ColorSpace::Linear, |x, y| {
        let t = opengl.texel_linear(x, y);
        [t[0], 1.0 - t[1], t[2], 1.0]
    });
    let shot = |map: Image, green_down: bool| {
        let mut data = scene_from_toml(&quad(
            "specular = [0, 0, 0]",
            "[[lights]]\nkind = \"directional\"\ndirection = [0.6, -0.5, -1]\n",
        ));
        data.textures.push(TextureData {
            name: "map".into(),
            image: map,
            sampler: mappa::gpu::SamplerOptions::nearest_exact(),
        });
        let m = data.materials.len() - 1;
        data.materials[m].detail.normal_map = Some(NormalMapData {
            texture: data.textures.len() - 1,
            space: NormalSpace::Tangent,
            two_channel: false,
            scale: 1.0,
            green_down,
        });
        render(data, 0.0, SIZE, SIZE, false)
    };
    let a = shot(opengl.clone(), false);
    let b = shot(directx.clone(), true);
    let differ = a
        .pixels()
        .zip(b.pixels())
        .filter(|(p, q)| (0..3).any(|k| (p[k] as i32 - q[k] as i32).abs() > 1))
        .count();
    assert_eq!(differ, 0, "{differ} pixels differ");
    // Read with the wrong convention the same map lights differently.
    let wrong = shot(directx, false);
    assert!(a != wrong, "the convention must matter");
}

#[test]
fn a_texture_can_wrap_its_two_axes_differently() {
    // uv_scale 2 over the quad: u runs 0..2 and repeats, v runs 0..2 and clamps, so the
    // lower half (v > 1) repeats the image's last row down each column while the right
    // half repeats the left one.
    let text = quad("unlit = true\ntexture = \"checker\"\nuv_scale = [2, 2]", "").replace(
        "color_space = \"linear\"",
        "color_space = \"srgb\"\nwrap_v = \"clamp\"",
    );
    let image = shot(&text);
    let row = |y: u32| {
        (0..SIZE)
            .map(|x| image.get_pixel(x, y).0)
            .collect::<Vec<_>>()
    };
    let last = row(SIZE / 2 + 1);
    for y in SIZE / 2 + 1..SIZE {
        assert!(row(y) == last, "row {y} differs from the clamped edge row");
    }
    let left: Vec<_> = (0..SIZE / 2).map(|x| image.get_pixel(x, 8).0).collect();
    let right: Vec<_> = (SIZE / 2..SIZE).map(|x| image.get_pixel(x, 8).0).collect();
    assert!(left == right, "u repeats");
    // And without wrap_v, v repeats as u does: the lower half is the upper half again.
    let image = shot(
        &quad("unlit = true\ntexture = \"checker\"\nuv_scale = [2, 2]", "")
            .replace("color_space = \"linear\"", "color_space = \"srgb\""),
    );
    let (upper, lower) = (image.get_pixel(8, 8).0, image.get_pixel(8, SIZE / 2 + 8).0);
    assert_eq!(upper, lower);
}

#[test]
fn an_alpha_mask_edge_is_antialiased_under_msaa() {
    // A soft disc's alpha cut at 0.5: single-sampled every pixel is the surface or the
    // background; with 4× MSAA alpha becomes coverage and the circle's edge gets
    // in-between pixels, as a triangle's edge does.
    let text = quad(
        "unlit = true\nbase_color = [1, 0, 0, 1]\ntexture = \"disc\"\nalpha = \"mask\"\nalpha_cutoff = 0.5",
        "",
    )
    .replace(
        "[textures.checker]",
        "[textures.disc]\nprocedural = { kind = \"soft_disc\", size = 64 }\n[textures.checker]",
    );
    let between = |msaa: bool| {
        let image = render(scene_from_toml(&text), 0.0, SIZE, SIZE, msaa);
        let reds: Vec<u8> = image.pixels().map(|p| p[0]).collect();
        (
            reds.iter().filter(|&&r| r > 250).count(),
            reds.iter().filter(|&&r| (30..220).contains(&r)).count(),
        )
    };
    let (inside_1x, edge_1x) = between(false);
    let (inside_4x, edge_4x) = between(true);
    assert!(
        inside_1x > 500 && inside_4x > 500,
        "{inside_1x} {inside_4x} disc pixels"
    );
    assert_eq!(
        edge_1x, 0,
        "single-sampled, the test keeps or drops whole pixels"
    );
    assert!(
        edge_4x > 40,
        "only {edge_4x} antialiased edge pixels under MSAA"
    );
}

#[test]
fn a_metallic_roughness_map_half_metal_half_dielectric_shades_each_half_as_its_texel_says() {
    // glTF's channels: blue multiplies metallic, green roughness. A checker of metal
    // (metallic 1, roughness 0.5) and dielectric (0, 1) texels on a red quad, seen head-on
    // by an orthographic camera under one sun: every pixel is one of the two colours
    // `pbr::shade_pbr` gives, and each covers half the quad.
    use mappa::techniques::pbr::{PbrSurface, shade_pbr};
    let text = quad(
        "shading = \"pbr\"\nbase_color = [0.8, 0.1, 0.1, 1]\nmetallic = 1\nroughness = 1\n\
         metallic_roughness_map = \"mr\"",
        "[[lights]]\nkind = \"directional\"\ndirection = [-0.2, -0.1, -1.0]\n",
    )
    .replace(
        "[materials.m]",
        "[textures.mr]\nprocedural = { kind = \"checker\", size = 64, cells = 2, a = [0.0, 0.5, 1.0], b = [0.0, 1.0, 0.0] }\n\
         color_space = \"linear\"\nfilter = \"nearest\"\nmipmaps = false\n[materials.m]",
    );
    let data = scene_from_toml(&text);
    let image = render(data.clone(), 0.0, SIZE, SIZE, false);
    let base = Vec3::new(0.8, 0.1, 0.1);
    // The point each pixel shows on the quad (the orthographic view is 2 units high), seen
    // from the camera at (0, 0, 5).
    let colour = |x: u32, y: u32, metallic, roughness| {
        let to = |c: u32| (c as f32 + 0.5) / SIZE as f32 * 2.0 - 1.0;
        let p = Vec3::new(to(x), -to(y), 0.0);
        let s = PbrSurface {
            base,
            metallic,
            roughness,
        };
        shade_pbr(
            Vec3::Z,
            p,
            Vec3::new(0.0, 0.0, 5.0),
            &data.lights,
            Vec3::ZERO,
            None,
            1.0,
            &s,
        )
        .min(Vec3::ONE)
    };
    let (mut metal_px, mut dielectric_px, mut other) = (0, 0, 0);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let (metal, dielectric) = (colour(x, y, 1.0, 0.5), colour(x, y, 0.0, 1.0));
            assert!(
                (metal - dielectric).abs().max_element() > 0.05,
                "{metal} vs {dielectric}"
            );
            let c = linear(&image, x, y);
            if (c - metal).abs().max_element() < 0.01 {
                metal_px += 1;
            } else if (c - dielectric).abs().max_element() < 0.01 {
                dielectric_px += 1;
            } else {
                other += 1;
            }
        }
    }
    let half = (SIZE * SIZE / 2) as i32;
    eprintln!("metal {metal_px}, dielectric {dielectric_px}, neither {other}");
    assert!((metal_px - half).abs() < half / 20 && (dielectric_px - half).abs() < half / 20);
}
