//! Splatting, bump, normal and displacement mapping on the GPU (techniques.md §1, 4, 5, 6).

mod common;

use common::{gpu, lin, render};
use glam::{Vec3, Vec4};
use mappa::assets::{ColorSpace, Image, Mesh, Pixels, procedural};
use mappa::gpu::{
    GpuTexture, RgbaImage, SamplerOptions, TextureFilter, TextureWrap, readback_texture,
};
use mappa::math::{Camera, Light, PhongMaterial, Projection, blinn_phong};
use mappa::render::Renderer;
use mappa::scene::{
    MaterialData, NormalMapData, NormalSpace, SceneData, SplatData, SurfaceDetail, TextureData,
};
use mappa::techniques::bump::{SlopeMapBuilder, bump_normal, height_slopes};
use mappa::techniques::normal_map::{bake_normal_map, encode_normal};

const N: u32 = 64;

fn light() -> Light {
    Light::Directional {
        direction: Vec3::new(0.4, -1.0, 0.3).normalize(),
        color: Vec3::ONE,
        intensity: 1.0,
    }
}

/// An orthographic camera looking straight down at the 2×2 XZ plane, which fills the image.
fn top_camera() -> Camera {
    Camera {
        position: Vec3::new(0.0, 5.0, 0.0),
        target: Vec3::ZERO,
        up: Vec3::NEG_Z,
        projection: Projection::Orthographic { height: 2.0 },
        near: 0.1,
        far: 10.0,
    }
}

fn front_camera() -> Camera {
    Camera {
        position: Vec3::new(0.0, 0.0, 4.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 40.0 },
        near: 0.1,
        far: 20.0,
    }
}

fn matte() -> MaterialData {
    MaterialData {
        name: "matte".into(),
        base_color: Vec4::new(0.8, 0.8, 0.8, 1.0),
        specular: Vec3::ZERO,
        ..MaterialData::default()
    }
}

fn data_texture(name: &str, image: Image, filter: TextureFilter) -> TextureData {
    TextureData {
        name: name.into(),
        image,
        sampler: SamplerOptions {
            filter,
            wrap: TextureWrap::Repeat,
            wrap_v: None,
            minify: None,
            mipmaps: false,
            anisotropy: 1,
        },
    }
}

/// A lit scene with one mesh whose material gets `detail`; `textures` are pushed first.
fn lit_scene(
    camera: Camera,
    mesh: Mesh,
    textures: Vec<TextureData>,
    detail: SurfaceDetail,
) -> SceneData {
    let mut data = SceneData::empty("detail");
    data.camera = camera;
    // Magenta: no lit grey surface produces it, so it marks the silhouette.
    data.background = Vec3::new(1.0, 0.0, 1.0);
    data.lights = vec![light()];
    data.ambient = Vec3::ZERO;
    data.textures = textures;
    let material = MaterialData { detail, ..matte() };
    data.push_object("surface", mesh, material);
    data
}

/// Renders [`lit_scene`] at N×N.
fn shade(
    camera: Camera,
    mesh: Mesh,
    textures: Vec<TextureData>,
    detail: SurfaceDetail,
) -> RgbaImage {
    render(lit_scene(camera, mesh, textures, detail), 0.0, N, N, false)
}

/// The CPU shading of the matte plane seen by [`top_camera`] with normal `n`.
fn top_shading(n: Vec3) -> Vec3 {
    let m = PhongMaterial {
        albedo: Vec3::splat(0.8),
        specular: Vec3::ZERO,
        shininess: 32.0,
    };
    blinn_phong(
        n,
        Vec3::ZERO,
        top_camera().position,
        &[light()],
        Vec3::ZERO,
        &m,
    )
}

fn float_image(w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 4]) -> Image {
    let mut px = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        for x in 0..w {
            px.extend(f(x, y));
        }
    }
    Image {
        width: w,
        height: h,
        pixels: Pixels::RgbaF32(px),
        color_space: ColorSpace::Linear,
    }
}

fn max_diff(a: &RgbaImage, b: &RgbaImage) -> u8 {
    a.pixels()
        .zip(b.pixels())
        .flat_map(|(p, q)| {
            p.0.iter()
                .zip(q.0)
                .map(|(x, y)| x.abs_diff(y))
                .collect::<Vec<_>>()
        })
        .max()
        .unwrap_or(0)
}

/// Pixels covered by geometry (not the magenta background).
fn mask(img: &RgbaImage) -> Vec<bool> {
    img.pixels().map(|p| p.0 != [255, 0, 255, 255]).collect()
}

#[test]
fn constant_height_bump_is_identical_to_no_bump() {
    let flat = float_image(16, 16, |_, _| [0.5, 0.5, 0.5, 1.0]);
    let plain = shade(
        top_camera(),
        Mesh::plane(2.0, 2.0, 1),
        vec![],
        SurfaceDetail::default(),
    );
    let detail = SurfaceDetail {
        height_map: Some(0),
        bump_strength: 10.0,
        ..SurfaceDetail::default()
    };
    let bumped = shade(
        top_camera(),
        Mesh::plane(2.0, 2.0, 1),
        vec![data_texture("h", flat, TextureFilter::Linear)],
        detail,
    );
    assert_eq!(max_diff(&plain, &bumped), 0);
}

#[test]
fn a_height_ramp_along_u_tilts_the_shading_as_the_formula_says() {
    // h = x / 64 along u: central differences give b_u = strength · (2/64) / 2.
    let strength = 16.0;
    let ramp = float_image(64, 64, |x, _| {
        let v = x as f32 / 64.0;
        [v, v, v, 1.0]
    });
    let detail = SurfaceDetail {
        height_map: Some(0),
        bump_strength: strength,
        ..SurfaceDetail::default()
    };
    let img = shade(
        top_camera(),
        Mesh::plane(2.0, 2.0, 1),
        vec![data_texture("h", ramp, TextureFilter::Nearest)],
        detail,
    );
    let b_u = strength / 64.0;
    // The plane: n = +Y, p_u = +X, p_v = +Z.
    let n = bump_normal(Vec3::Y, Vec3::X, Vec3::Z, b_u, 0.0);
    assert!(n.x < 0.0, "height rising along +X tilts the normal to -X");
    let expected = top_shading(n);
    let flat = top_shading(Vec3::Y);
    assert!(
        (expected - flat).length() > 0.05,
        "the test must see the tilt"
    );
    for y in 4..N - 4 {
        for x in 4..N - 4 {
            let p = img.get_pixel(x, y);
            let got = Vec3::new(lin(p[0]), lin(p[1]), lin(p[2]));
            assert!(
                (got - expected).abs().max_element() < 0.01,
                "pixel {x},{y}: {got} vs {expected}"
            );
        }
    }
}

#[test]
fn the_gpu_slope_map_is_the_cpu_central_differences_for_each_wrap() {
    // A field with detail at every scale, 16-bit-ish values, 37 x 23 (odd, non-square).
    let (w, h) = (37u32, 23u32);
    let field = float_image(w, h, |x, y| {
        let v = 0.5
            + 0.3 * (x as f32 * 0.9).sin() * (y as f32 * 0.55).cos()
            + 0.15 * ((x * 7 + y * 13) % 11) as f32 / 11.0;
        [v, v, v, 1.0]
    });
    let gpu = gpu();
    let builder = SlopeMapBuilder::new(&gpu);
    for wrap in [TextureWrap::Repeat, TextureWrap::Clamp, TextureWrap::Mirror] {
        let options = SamplerOptions {
            wrap,
            ..SamplerOptions::nearest_exact()
        };
        let texture = GpuTexture::new(&gpu, &field, &options, "slope test height").unwrap();
        let slopes = builder
            .build(&gpu, &texture, &options, "slope test")
            .unwrap();
        let bytes = readback_texture(&gpu, &slopes.texture, w, h)
            .unwrap()
            .into_raw();
        let expected = height_slopes(&field, wrap);
        let mut worst = 0.0f32;
        for (texel, want) in bytes.chunks_exact(4).zip(&expected) {
            for (k, want) in want.iter().enumerate() {
                let got = half::f16::from_le_bytes([texel[2 * k], texel[2 * k + 1]]).to_f32();
                // Rg16Float keeps 11 significant bits.
                worst = worst.max((got - want).abs() / want.abs().max(1e-3));
            }
        }
        assert!(worst < 1.5e-3, "{wrap:?}: worst relative error {worst}");
        // The edges: repeat reads the far side, clamp and mirror the edge texel itself.
        let h_at = |x: u32, y: u32| field.texel_linear(x, y)[0];
        let left = expected[(5 * w) as usize][0];
        let far = (h_at(1, 5) - h_at(w - 1, 5)) * 0.5;
        let edge = (h_at(1, 5) - h_at(0, 5)) * 0.5;
        let want = if wrap == TextureWrap::Repeat {
            far
        } else {
            edge
        };
        assert!((left - want).abs() < 1e-6, "{wrap:?}: {left} vs {want}");
    }
    gpu.check_validation().unwrap();
}

#[test]
fn bump_mapping_keeps_the_silhouette() {
    let rock = procedural::fbm_height(128, 8, 5, 3);
    let detail = SurfaceDetail {
        height_map: Some(0),
        bump_strength: 40.0,
        ..SurfaceDetail::default()
    };
    let tex = || vec![data_texture("h", rock.clone(), TextureFilter::Linear)];
    let sphere = || Mesh::uv_sphere(1.0, 64, 32);
    let plain = shade(front_camera(), sphere(), tex(), SurfaceDetail::default());
    let bumped = shade(front_camera(), sphere(), tex(), detail);
    let (a, b) = (mask(&plain), mask(&bumped));
    let moved = a.iter().zip(&b).filter(|(p, q)| p != q).count();
    assert_eq!(moved, 0, "{moved} silhouette pixels changed");
    assert!(a.iter().filter(|&&m| m).count() > 500);
    assert!(
        max_diff(&plain, &bumped) > 20,
        "the bumps must change the shading"
    );
}

fn normal_detail(space: NormalSpace, two_channel: bool) -> SurfaceDetail {
    SurfaceDetail {
        normal_map: Some(NormalMapData {
            texture: 0,
            space,
            two_channel,
            scale: 1.0,
            green_down: false,
        }),
        ..SurfaceDetail::default()
    }
}

#[test]
fn a_flat_tangent_space_map_is_identical_to_no_map() {
    let flat = float_image(8, 8, |_, _| [0.5, 0.5, 1.0, 1.0]);
    let sphere = || Mesh::uv_sphere(1.0, 48, 24);
    let plain = shade(front_camera(), sphere(), vec![], SurfaceDetail::default());
    let mapped = shade(
        front_camera(),
        sphere(),
        vec![data_texture("n", flat, TextureFilter::Linear)],
        normal_detail(NormalSpace::Tangent, false),
    );
    assert!(
        max_diff(&plain, &mapped) <= 1,
        "{}",
        max_diff(&plain, &mapped)
    );
}

#[test]
fn an_object_space_map_of_the_mesh_normals_is_identical_to_no_map() {
    // The UV sphere's normal at (u, v) is (sinθ sinφ, cosθ, sinθ cosφ), φ = 2πu, θ = πv.
    let size = 256;
    let map = float_image(size, size, |x, y| {
        let (u, v) = (
            (x as f32 + 0.5) / size as f32,
            (y as f32 + 0.5) / size as f32,
        );
        let (phi, theta) = (u * std::f32::consts::TAU, v * std::f32::consts::PI);
        let n = Vec3::new(
            theta.sin() * phi.sin(),
            theta.cos(),
            theta.sin() * phi.cos(),
        );
        let e = encode_normal(n);
        [e[0], e[1], e[2], 1.0]
    });
    let sphere = || Mesh::uv_sphere(1.0, 96, 48);
    let plain = shade(front_camera(), sphere(), vec![], SurfaceDetail::default());
    let mapped = shade(
        front_camera(),
        sphere(),
        vec![data_texture("n", map, TextureFilter::Linear)],
        normal_detail(NormalSpace::Object, false),
    );
    assert!(
        max_diff(&plain, &mapped) <= 3,
        "{}",
        max_diff(&plain, &mapped)
    );
}

#[test]
fn two_and_three_channel_maps_render_the_same() {
    // Nearest sampling: the property is the z reconstruction, not how filtering treats
    // (x, y) versus (x, y, z) between texels.
    let height = procedural::fbm_height(128, 4, 4, 2);
    let three = bake_normal_map(&height, 6.0);
    let mut two = three.clone();
    if let Pixels::Rgba8(d) = &mut two.pixels {
        for px in d.chunks_exact_mut(4) {
            px[2] = 0; // drop z: it must be rebuilt from x and y
        }
    }
    let sphere = || Mesh::uv_sphere(1.0, 64, 32);
    let img3 = shade(
        front_camera(),
        sphere(),
        vec![data_texture("n", three, TextureFilter::Nearest)],
        normal_detail(NormalSpace::Tangent, false),
    );
    let img2 = shade(
        front_camera(),
        sphere(),
        vec![data_texture("n", two, TextureFilter::Nearest)],
        normal_detail(NormalSpace::Tangent, true),
    );
    assert!(max_diff(&img3, &img2) <= 3, "{}", max_diff(&img3, &img2));
    let flat = shade(front_camera(), sphere(), vec![], SurfaceDetail::default());
    assert!(
        max_diff(&flat, &img3) > 20,
        "the map must change the shading"
    );
}

#[test]
fn a_normal_map_baked_from_a_height_field_matches_bump_mapping() {
    let height = procedural::fbm_height(128, 4, 4, 9);
    let strength = 8.0;
    let baked = bake_normal_map(&height, strength);
    let plane = || Mesh::plane(2.0, 2.0, 1);
    let bump = SurfaceDetail {
        height_map: Some(0),
        bump_strength: strength,
        ..SurfaceDetail::default()
    };
    let a = render(
        lit_scene(
            top_camera(),
            plane(),
            vec![data_texture("h", height, TextureFilter::Linear)],
            bump,
        ),
        0.0,
        128,
        128,
        false,
    );
    let b = render(
        lit_scene(
            top_camera(),
            plane(),
            vec![data_texture("n", baked, TextureFilter::Linear)],
            normal_detail(NormalSpace::Tangent, false),
        ),
        0.0,
        128,
        128,
        false,
    );
    let diffs: Vec<f32> = a
        .pixels()
        .zip(b.pixels())
        .map(|(p, q)| (lin(p[0]) - lin(q[0])).abs())
        .collect();
    let mean = diffs.iter().sum::<f32>() / diffs.len() as f32;
    assert!(mean < 0.01, "mean difference {mean}");
    let plain = render(
        lit_scene(top_camera(), plane(), vec![], SurfaceDetail::default()),
        0.0,
        128,
        128,
        false,
    );
    assert!(max_diff(&plain, &a) > 20, "the height field must show");
}

#[test]
fn displacement_moves_the_silhouette_only_where_the_height_is_not_zero() {
    // h = max(0, sin 2π(u - ½)): zero on u < ½ (the sphere's +X half, screen right), a bulge
    // on the -X half; continuous across the UV seam.
    let size = 256;
    let bulge = float_image(size, 4, |x, _| {
        let u = (x as f32 + 0.5) / size as f32;
        let h = (std::f32::consts::TAU * (u - 0.5)).sin().max(0.0);
        [h, h, h, 1.0]
    });
    let detail = SurfaceDetail {
        height_map: Some(0),
        displacement: Some((0.3, 0.0)),
        ..SurfaceDetail::default()
    };
    let tex = || vec![data_texture("h", bulge.clone(), TextureFilter::Linear)];
    let sphere = Mesh::uv_sphere(0.8, 128, 64);
    let plain = shade(
        front_camera(),
        sphere.clone(),
        tex(),
        SurfaceDetail::default(),
    );

    let gpu = gpu();
    let mut renderer = Renderer::new(&gpu).unwrap();
    let mut scene = renderer
        .prepare(lit_scene(front_camera(), sphere.clone(), tex(), detail))
        .unwrap();
    let displaced = renderer.render_image(&mut scene, 0.0, N, N, false).unwrap();
    gpu.check_validation().unwrap();
    assert_eq!(scene.data.meshes[0], sphere, "the CPU mesh must not change");

    let (a, b) = (mask(&plain), mask(&displaced));
    let (mut left, mut right) = (0, 0);
    for y in 0..N {
        for x in 0..N {
            let i = (y * N + x) as usize;
            if a[i] != b[i] {
                if x < N / 2 - 2 {
                    left += 1;
                } else if x > N / 2 + 2 {
                    right += 1;
                }
            }
        }
    }
    assert!(
        left > 40,
        "the bulge must grow the silhouette ({left} pixels)"
    );
    assert_eq!(right, 0, "where h = 0 the silhouette must not move");
}

/// Four distinct layer textures (checkers of different colours and cell counts).
fn layers() -> Vec<TextureData> {
    let colours = [
        ([0.9, 0.8, 0.5], [0.6, 0.5, 0.3]),
        ([0.2, 0.7, 0.2], [0.1, 0.4, 0.1]),
        ([0.5, 0.5, 0.5], [0.2, 0.2, 0.25]),
        ([1.0, 1.0, 1.0], [0.8, 0.85, 0.9]),
    ];
    colours
        .iter()
        .enumerate()
        .map(|(k, (a, b))| TextureData {
            name: format!("layer{k}"),
            image: procedural::checker(64, 2 + 2 * k as u32, *a, *b),
            sampler: SamplerOptions::default(),
        })
        .collect()
}

const TILING: [f32; 4] = [1.0, 2.0, 3.0, 0.5];

/// The unlit plane splatted by `control` (texture 4).
fn splat_scene(control: Image) -> SceneData {
    let mut data = SceneData::empty("splat");
    data.camera = top_camera();
    data.textures = layers();
    data.textures
        .push(data_texture("control", control, TextureFilter::Nearest));
    let material = MaterialData {
        name: "splat".into(),
        unlit: true,
        detail: SurfaceDetail {
            splat: Some(SplatData {
                control: 4,
                layers: [0, 1, 2, 3],
                tiling: TILING,
                height_blend: false,
            }),
            ..SurfaceDetail::default()
        },
        ..MaterialData::default()
    };
    data.push_object("terrain", Mesh::plane(2.0, 2.0, 1), material);
    data
}

/// The plane showing layer `k` alone as its base texture, with the layer's tiling.
fn layer_alone(k: usize) -> RgbaImage {
    let mut data = SceneData::empty("layer");
    data.camera = top_camera();
    data.textures = layers();
    let material = MaterialData {
        name: "layer".into(),
        unlit: true,
        texture: Some(k),
        uv_scale: glam::Vec2::splat(TILING[k]),
        ..MaterialData::default()
    };
    data.push_object("plane", Mesh::plane(2.0, 2.0, 1), material);
    render(data, 0.0, N, N, false)
}

fn control(texels: [[f32; 4]; 4]) -> Image {
    float_image(2, 2, |x, y| texels[(y * 2 + x) as usize])
}

#[test]
fn a_pure_channel_control_texel_gives_exactly_that_layer() {
    let ctrl = control([
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]);
    let img = render(splat_scene(ctrl), 0.0, N, N, false);
    let half = N / 2;
    for (k, (x0, y0)) in [(0, 0), (half, 0), (0, half), (half, half)]
        .into_iter()
        .enumerate()
    {
        let reference = layer_alone(k);
        for y in y0 + 1..y0 + half - 1 {
            for x in x0 + 1..x0 + half - 1 {
                assert_eq!(
                    img.get_pixel(x, y),
                    reference.get_pixel(x, y),
                    "layer {k} at {x},{y}"
                );
            }
        }
    }
}

#[test]
fn a_fifty_fifty_texel_is_the_average_and_weights_are_normalised() {
    let even = render(
        splat_scene(control([[0.5, 0.5, 0.0, 0.0]; 4])),
        0.0,
        N,
        N,
        false,
    );
    let unnormalised = render(
        splat_scene(control([[0.2, 0.2, 0.0, 0.0]; 4])),
        0.0,
        N,
        N,
        false,
    );
    assert!(max_diff(&even, &unnormalised) <= 1);
    let (l0, l1) = (layer_alone(0), layer_alone(1));
    for (x, y, p) in even.enumerate_pixels() {
        for c in 0..3 {
            let expected = 0.5 * (lin(l0.get_pixel(x, y)[c]) + lin(l1.get_pixel(x, y)[c]));
            assert!(
                (lin(p[c]) - expected).abs() < 0.01,
                "{x},{y}: {} vs {expected}",
                lin(p[c])
            );
        }
    }
}

#[test]
fn displaced_surfaces_are_lit_with_normals_recomputed_from_the_height_field() {
    // h = u on a 2×2 plane, displaced by `scale`: the surface rises by scale/2 per unit of x,
    // so its normal is normalize(-scale/2, 1, 0).
    let scale = 0.8;
    let ramp = float_image(64, 4, |x, _| {
        let v = (x as f32 + 0.5) / 64.0;
        [v, v, v, 1.0]
    });
    let texture = TextureData {
        sampler: SamplerOptions {
            wrap: TextureWrap::Clamp,
            ..data_texture("h", ramp.clone(), TextureFilter::Linear).sampler
        },
        ..data_texture("h", ramp, TextureFilter::Linear)
    };
    let detail = SurfaceDetail {
        height_map: Some(0),
        displacement: Some((scale, 0.0)),
        ..SurfaceDetail::default()
    };
    let img = shade(
        top_camera(),
        Mesh::plane(2.0, 2.0, 8),
        vec![texture],
        detail,
    );
    let n = Vec3::new(-scale / 2.0, 1.0, 0.0).normalize();
    let expected = top_shading(n);
    let flat = top_shading(Vec3::Y);
    assert!((expected - flat).length() > 0.05);
    for y in 8..N - 8 {
        for x in 8..N - 8 {
            let p = img.get_pixel(x, y);
            let got = Vec3::new(lin(p[0]), lin(p[1]), lin(p[2]));
            assert!(
                (got - expected).abs().max_element() < 0.01,
                "pixel {x},{y}: {got} vs {expected}"
            );
        }
    }
}
