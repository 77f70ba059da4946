//! The Khronos glTF 2.0 sample models (tests/assets/khronos, CC-BY 4.0 / CC0) as outside
//! references: each is opened as a scene the way `mappa render model.gltf` opens it, seen
//! from the front by an orthographic camera, and checked by pixels at the places its own
//! README names (its marks, arrows and colour squares), not against an image of mappa's.

mod common;

use std::path::{Path, PathBuf};

use glam::Vec3;
use mappa::gpu::RgbaImage;
use mappa::math::{Camera, Projection};
use mappa::render::DebugView;
use mappa::scene::{SceneData, load_model_file};

const W: u32 = 512;
const H: u32 = 512;

fn model_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/assets/khronos")
        .join(name)
        .join(format!("{name}.gltf"))
}

/// The model as `mappa render` opens it.
fn model(name: &str) -> SceneData {
    load_model_file(&model_path(name), false, None)
        .unwrap_or_else(|e| panic!("{name} does not load: {e}"))
}

/// An orthographic camera on +Z looking at `centre`, showing `height` world units.
fn front_camera(centre: Vec3, height: f32) -> Camera {
    Camera {
        position: centre + Vec3::Z * 20.0,
        target: centre,
        up: Vec3::Y,
        projection: Projection::Orthographic { height },
        near: 1.0,
        far: 40.0,
    }
}

/// The pixel where the front camera shows world point `(x, y)` (a square image).
fn pixel(camera: &Camera, x: f32, y: f32) -> (u32, u32) {
    let Projection::Orthographic { height } = camera.projection else {
        panic!("front cameras are orthographic")
    };
    let px = (x - camera.target.x) / height * W as f32 + W as f32 / 2.0;
    let py = H as f32 / 2.0 - (y - camera.target.y) / height * H as f32;
    (px.floor() as u32, py.floor() as u32)
}

fn render_view(data: SceneData, debug: DebugView) -> RgbaImage {
    common::render_view(data, debug, 0.0, W, H)
}

/// Saves `image` under target/gltf-models/ for a person to look at.
fn keep(name: &str, image: &RgbaImage) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/gltf-models");
    std::fs::create_dir_all(&dir).expect("output folder");
    image.save(dir.join(format!("{name}.png"))).expect("save");
}

/// Pixels of `image` inside the world rectangle `(x0, y0)..(x1, y1)` seen by `camera`.
fn pixels_in(
    image: &RgbaImage,
    camera: &Camera,
    (x0, y0): (f32, f32),
    (x1, y1): (f32, f32),
) -> Vec<[u8; 3]> {
    let (a, b) = (pixel(camera, x0, y1), pixel(camera, x1, y0));
    let mut out = Vec::new();
    for y in a.1..b.1.min(H) {
        for x in a.0..b.0.min(W) {
            let p = image.get_pixel(x, y);
            out.push([p[0], p[1], p[2]]);
        }
    }
    out
}

fn is_red(p: &[u8; 3]) -> bool {
    p[0] > 150 && p[1] < 100 && p[2] < 100
}

fn is_green(p: &[u8; 3]) -> bool {
    p[1] > 120 && p[0] < 120 && p[2] < 120
}

fn count(pixels: &[[u8; 3]], f: fn(&[u8; 3]) -> bool) -> usize {
    pixels.iter().filter(|p| f(p)).count()
}

#[test]
fn texture_coordinate_test_gives_each_square_its_own_material_and_upright_corners() {
    // Four squares, each its own primitive and material: yellow top left, red top right,
    // blue bottom left, green bottom right; each has its checker marks at its outer corner
    // (the README: "the corner marks should be in the corners named by the labels").
    let mut data = model("TextureCoordinateTest");
    let camera = front_camera(Vec3::ZERO, 2.6);
    data.camera = camera;
    let image = render_view(data, DebugView::None);
    keep("TextureCoordinateTest", &image);
    let mean = |(x, y): (f32, f32)| {
        let px = pixels_in(&image, &camera, (x - 0.05, y - 0.05), (x + 0.05, y + 0.05));
        let n = px.len() as f32;
        px.iter().fold([0.0; 3], |mut s, p| {
            (0..3).for_each(|k| s[k] += p[k] as f32 / n);
            s
        })
    };
    // Sampled away from the labels (the squares' centres hold text).
    let squares = [
        ("top left", (-0.45, 0.95), "yellow"),
        ("top right", (0.45, 0.95), "red"),
        ("bottom left", (-0.45, -0.45), "blue"),
        ("bottom right", (0.45, -0.45), "green"),
    ];
    for (name, at, colour) in squares {
        let [r, g, b] = mean(at);
        let ok = match colour {
            "yellow" => r > 150.0 && g > 150.0 && b < 110.0,
            "red" => r > 150.0 && g < 130.0 && b < 110.0,
            "blue" => b > 150.0 && r < 110.0,
            _ => g > 150.0 && r < 120.0 && b < 110.0,
        };
        assert!(ok, "{name} square is ({r}, {g}, {b}), expected {colour}");
    }
    // Dark checker texels: many in each square's outer corner, none in its inner one.
    let dark = |(x, y): (f32, f32)| {
        let px = pixels_in(&image, &camera, (x - 0.12, y - 0.12), (x + 0.12, y + 0.12));
        px.iter().filter(|p| p.iter().all(|&c| c < 60)).count()
    };
    for (name, sx, sy) in [
        ("top left", -1.0, 1.0),
        ("top right", 1.0, 1.0),
        ("bottom left", -1.0, -1.0),
        ("bottom right", 1.0, -1.0),
    ] {
        let outer = dark((sx * 1.05, sy * 1.05));
        let inner = dark((sx * 0.35, sy * 0.35));
        assert!(
            outer > 40 && inner == 0,
            "{name}: {outer} dark pixels at the outer corner, {inner} at the inner one"
        );
    }
}

#[test]
fn texture_settings_test_shows_every_check_and_no_cross() {
    // The README: every "Test" cell looks like its "Sample pass" cell, green check marks
    // (solid green for the two clamp rows); a wrong wrap mode or a culled double-sided
    // polygon shows a red X or a red block instead.
    let mut data = model("TextureSettingsTest");
    let camera = front_camera(Vec3::new(0.0, -1.0, 0.0), 10.4);
    data.camera = camera;
    let image = render_view(data, DebugView::None);
    keep("TextureSettingsTest", &image);
    let rows = [
        ("single-sided", 2.09, 2.99),
        ("double-sided", 1.07, 1.97),
        ("clamp s", 0.02, 0.92),
        ("clamp t", -1.02, -0.12),
        ("repeat s", -2.05, -1.15),
        ("repeat t", -3.09, -2.19),
        ("mirror s", -4.13, -3.23),
        ("mirror t", -5.16, -4.26),
    ];
    for (name, y0, y1) in rows {
        let cells = pixels_in(&image, &camera, (0.0, y0), (3.05, y1));
        let (red, green) = (count(&cells, is_red), count(&cells, is_green));
        assert!(
            red * 500 < cells.len() && green * 20 > cells.len(),
            "{name}: {red} red and {green} green pixels of {}",
            cells.len()
        );
    }
}

#[test]
fn alpha_blend_mode_test_cuts_at_its_arrows_and_blends_its_blend_panel() {
    let mut data = model("AlphaBlendModeTest");
    let camera = front_camera(Vec3::new(-1.5, 1.05, 0.0), 2.4);
    data.camera = camera;
    let mut wide = data.clone();
    wide.camera = front_camera(Vec3::new(0.0, 1.05, 0.0), 8.8);
    let whole = render_view(wide.clone(), DebugView::None);
    keep("AlphaBlendModeTest", &whole);
    let wide_camera = wide.camera;
    // Each MASK panel (x = 0, 1.5, 3: cutoffs 0.25, default 0.5, 0.75) shows its green
    // stripes from the bottom up to where alpha falls below the cutoff; the file marks
    // that height with a green arrow just right of the panel.
    // The highest row that starts five rows of stripes (the panels' opaque border is a
    // line of one or two rows, which the README says to expect).
    let top_of = |f: &dyn Fn(&[u8; 3]) -> bool, x0: f32, x1: f32| -> Option<f32> {
        let (a, b) = (pixel(&wide_camera, x0, 2.1), pixel(&wide_camera, x1, 0.0));
        let striped = |y: u32| {
            let hits = (a.0..b.0)
                .filter(|&x| {
                    let p = whole.get_pixel(x, y);
                    f(&[p[0], p[1], p[2]])
                })
                .count();
            hits * 3 > (b.0 - a.0) as usize
        };
        (a.1..b.1.saturating_sub(5))
            .find(|&y| (y..y + 5).all(striped))
            .map(|y| {
                let Projection::Orthographic { height } = wide_camera.projection else {
                    unreachable!()
                };
                wide_camera.target.y + (H as f32 / 2.0 - y as f32) / H as f32 * height
            })
    };
    let stripes = |p: &[u8; 3]| p[1] > 90 && u16::from(p[1]) > u16::from(p[0]) + 20;
    let mut heights = Vec::new();
    for (panel, x) in [
        ("cutoff 0.25", 0.0),
        ("cutoff default", 1.5),
        ("cutoff 0.75", 3.0),
    ] {
        let fill = top_of(&stripes, x - 0.3, x + 0.3)
            .unwrap_or_else(|| panic!("{panel}: no green stripes"));
        heights.push(fill);
        // The arrow's tip: the column just right of the panel.
        let arrow = |p: &[u8; 3]| p[1] > 120 && p[0] < 110 && p[2] < 110;
        let (a, b) = (
            pixel(&wide_camera, x + 0.56, 2.1),
            pixel(&wide_camera, x + 0.64, 0.0),
        );
        let rows: Vec<u32> = (a.1..b.1)
            .filter(|&y| {
                (a.0..b.0).any(|xx| {
                    let p = whole.get_pixel(xx, y);
                    arrow(&[p[0], p[1], p[2]])
                })
            })
            .collect();
        assert!(!rows.is_empty(), "{panel}: no arrow found");
        let mid = (rows[0] + rows[rows.len() - 1]) as f32 / 2.0;
        let Projection::Orthographic { height } = wide_camera.projection else {
            unreachable!()
        };
        let arrow_y = wide_camera.target.y + (H as f32 / 2.0 - mid) / H as f32 * height;
        assert!(
            (fill - arrow_y).abs() < 0.12,
            "{panel}: the stripes end at y = {fill:.2}, the file's arrow points at {arrow_y:.2}"
        );
    }
    assert!(
        heights[0] > heights[1] && heights[1] > heights[2],
        "a higher cutoff must cut lower: {heights:?}"
    );
    // The blend panel (x = -1.5) is see-through where its alpha is low (its top) and
    // covers what is behind it where alpha is high (its bottom): compared with the same
    // view without the blended part.
    let close = render_view(data.clone(), DebugView::None);
    let mut without = data.clone();
    without
        .objects
        .retain(|o| !data.materials[o.material].blended());
    assert!(
        without.objects.len() < data.objects.len(),
        "no blended part"
    );
    let behind = render_view(without, DebugView::None);
    keep("AlphaBlendModeTest-blend", &close);
    keep("AlphaBlendModeTest-behind", &behind);
    let at = |img: &RgbaImage, x: f32, y: f32| {
        let (px, py) = pixel(&camera, x, y);
        let p = img.get_pixel(px, py);
        Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)
    };
    let top = (at(&close, -1.5, 1.85) - at(&behind, -1.5, 1.85))
        .abs()
        .max_element();
    let bottom = (at(&close, -1.5, 0.3) - at(&behind, -1.5, 0.3))
        .abs()
        .max_element();
    assert!(
        top < 16.0 && bottom > 40.0,
        "the blend panel changes what is behind it by {top} at its top and {bottom} at its \
         bottom; expected see-through at the top and covering at the bottom"
    );
}

#[test]
fn normal_tangent_mirror_test_is_lit_as_its_geometry_with_given_and_generated_tangents() {
    // Each row of the model holds a real hemisphere ("Geometry") and three flat squares
    // whose normal maps (plain, mirrored in u, mirrored in v) must look the same. With
    // the file's TANGENT attribute and with it removed (mappa generates the frame), the
    // world-normal view of every mapped hemisphere must be a dome like its geometry twin:
    // x of the normal rising to the right, y rising upwards.
    let (_dir, src, stripped) = normal_tangent_variants();
    let camera = front_camera(Vec3::new(0.0, -0.08, 0.0), 3.0);
    let view = |path: &Path| {
        let mut data = load_model_file(path, false, None).expect("model");
        data.camera = camera;
        // A background that reads as the normal +Z: only the hemispheres lean.
        data.environment = None;
        data.background = Vec3::new(0.5, 0.5, 1.0);
        render_view(data, DebugView::WorldNormals)
    };
    let given = view(&src);
    let generated = view(&stripped);
    keep("NormalTangentMirrorTest-given", &given);
    keep("NormalTangentMirrorTest-generated", &generated);

    // The two frames must light the model alike.
    let mut differ = 0;
    for (a, b) in given.pixels().zip(generated.pixels()) {
        if (0..3).any(|k| (a[k] as i32 - b[k] as i32).abs() > 24) {
            differ += 1;
        }
    }
    assert!(
        differ * 200 < (W * H) as usize,
        "{differ} pixels differ between the file's tangents and generated ones"
    );
    for (label, image) in [("given", &given), ("generated", &generated)] {
        let domes = domes(image);
        assert!(
            domes.len() >= 36,
            "{label}: found {} hemispheres, expected 40",
            domes.len()
        );
        for d in &domes {
            assert!(
                d.x_slope > 0.0 && d.y_slope > 0.0,
                "{label}: the hemisphere at pixel {:?} is not a dome: normal x changes by \
                 {:.3} a pixel to the right, y by {:.3} a pixel upwards",
                d.centre,
                d.x_slope,
                d.y_slope
            );
        }
    }
}

/// NormalTangentMirrorTest as published, and a copy without its TANGENT attribute (so
/// mappa generates the frame), in a temporary folder with the model's buffers and images.
fn normal_tangent_variants() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().expect("temp dir");
    let src = model_path("NormalTangentMirrorTest");
    let folder = src.parent().expect("folder");
    for f in std::fs::read_dir(folder).expect("model folder") {
        let f = f.expect("entry").path();
        std::fs::copy(&f, dir.path().join(f.file_name().expect("name"))).expect("copy");
    }
    let mut doc: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&src).expect("gltf")).expect("json");
    for mesh in doc["meshes"].as_array_mut().expect("meshes") {
        for prim in mesh["primitives"].as_array_mut().expect("primitives") {
            prim["attributes"]
                .as_object_mut()
                .expect("attributes")
                .remove("TANGENT");
        }
    }
    let stripped = dir.path().join("Stripped.gltf");
    std::fs::write(&stripped, serde_json::to_vec(&doc).expect("json")).expect("write");
    (dir, src, stripped)
}

#[test]
fn normal_tangent_mirror_test_reflects_a_level_horizon_in_every_cell() {
    // Every surface a mirror of the default sky (unlit, reflectivity 1), seen from the
    // front at the horizon's height: in each hemisphere, real or normal-mapped, the sky
    // is reflected above its centre and the ground below, left and right alike. A green
    // channel read upside down puts the ground on top; a wrong frame on mirrored UVs
    // tilts the horizon.
    let (_dir, src, stripped) = normal_tangent_variants();
    let camera = front_camera(Vec3::new(0.0, -0.08, 0.0), 3.0);
    for (label, path) in [("given", &src), ("generated", &stripped)] {
        let mut data = load_model_file(path, false, None).expect("model");
        data.camera = camera;
        let mut normals = data.clone();
        normals.environment = None;
        normals.background = Vec3::new(0.5, 0.5, 1.0);
        let domes = domes(&render_view(normals, DebugView::WorldNormals));
        for m in data.materials.iter_mut() {
            m.environment = mappa::scene::EnvMapping::Cube;
            m.reflectivity = 1.0;
            m.unlit = true;
            m.texture = None;
            m.base_color = glam::Vec4::ONE;
            m.metallic_roughness = None;
        }
        let image = render_view(data, DebugView::None);
        keep(
            &format!("NormalTangentMirrorTest-reflection-{label}"),
            &image,
        );
        assert!(domes.len() >= 36, "{label}: {} hemispheres", domes.len());
        for d in &domes {
            let (cx, cy) = (d.centre.0.round() as i32, d.centre.1.round() as i32);
            let mean = |dx0: i32, dy0: i32, dx1: i32, dy1: i32| {
                let mut sum = Vec3::ZERO;
                let mut n = 0.0;
                for y in cy + dy0..cy + dy1 {
                    for x in cx + dx0..cx + dx1 {
                        let p = image.get_pixel(
                            x.clamp(0, W as i32 - 1) as u32,
                            y.clamp(0, H as i32 - 1) as u32,
                        );
                        sum += Vec3::new(common::lin(p[0]), common::lin(p[1]), common::lin(p[2]));
                        n += 1.0;
                    }
                }
                sum / n
            };
            // In image rows y grows downwards: "above" is negative dy.
            let (above, below) = (mean(-3, -9, 4, -5), mean(-3, 6, 4, 10));
            let (left, right) = (mean(-9, -2, -5, 3), mean(6, -2, 10, 3));
            let sky = |c: Vec3| c.z > c.x;
            assert!(
                sky(above) && !sky(below),
                "{label}: the hemisphere at {:?} reflects {above} above and {below} below; \
                 expected sky above and ground below",
                d.centre
            );
            assert!(
                (left - right).abs().max_element() < 0.08,
                "{label}: the hemisphere at {:?} reflects {left} on its left and {right} on \
                 its right; a level horizon is the same on both sides",
                d.centre
            );
        }
    }
}

/// A hemisphere of the world-normal view: where it is, and how its normal's x and y
/// change across it (per pixel, least squares).
struct Dome {
    centre: (f32, f32),
    x_slope: f32,
    y_slope: f32,
}

/// The hemispheres of a world-normal view: connected regions whose normal leans away from
/// the plates' +Z (|n.xy| > 0.25), big enough to be one.
fn domes(image: &RgbaImage) -> Vec<Dome> {
    let normal = |x: u32, y: u32| {
        let p = image.get_pixel(x, y);
        // The view writes n · 0.5 + 0.5 into an sRGB target.
        let c = |v: u8| common::lin(v) * 2.0 - 1.0;
        Vec3::new(c(p[0]), c(p[1]), c(p[2]))
    };
    let leaning = |x: u32, y: u32| {
        let n = normal(x, y);
        n.z > 0.2 && (n.x * n.x + n.y * n.y).sqrt() > 0.25
    };
    let mut seen = vec![false; (W * H) as usize];
    let mut out = Vec::new();
    for y0 in 0..H {
        for x0 in 0..W {
            if seen[(y0 * W + x0) as usize] || !leaning(x0, y0) {
                continue;
            }
            let mut region = Vec::new();
            let mut stack = vec![(x0, y0)];
            seen[(y0 * W + x0) as usize] = true;
            while let Some((x, y)) = stack.pop() {
                region.push((x, y));
                for (dx, dy) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)] {
                    let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                    if nx < 0 || ny < 0 || nx >= W as i32 || ny >= H as i32 {
                        continue;
                    }
                    let (nx, ny) = (nx as u32, ny as u32);
                    if !seen[(ny * W + nx) as usize] && leaning(nx, ny) {
                        seen[(ny * W + nx) as usize] = true;
                        stack.push((nx, ny));
                    }
                }
            }
            if region.len() < 60 {
                continue;
            }
            let n = region.len() as f32;
            let cx = region.iter().map(|p| p.0 as f32).sum::<f32>() / n;
            let cy = region.iter().map(|p| p.1 as f32).sum::<f32>() / n;
            let (mut sxx, mut syy, mut sx_nx, mut sy_ny) = (0.0, 0.0, 0.0, 0.0);
            for &(x, y) in &region {
                let (dx, dy) = (x as f32 - cx, cy - y as f32);
                let nrm = normal(x, y);
                sxx += dx * dx;
                syy += dy * dy;
                sx_nx += dx * nrm.x;
                sy_ny += dy * nrm.y;
            }
            out.push(Dome {
                centre: (cx, cy),
                x_slope: sx_nx / sxx.max(1e-6),
                y_slope: sy_ny / syy.max(1e-6),
            });
        }
    }
    out
}

#[test]
fn vertex_color_test_matches_its_sample_row() {
    // The README: the "Test" row's checks take their colour from COLOR_0 and must look
    // like the "Sample pass" row's, which are textured: red, green, blue from the left.
    let mut data = model("VertexColorTest");
    let camera = front_camera(Vec3::ZERO, 2.2);
    data.camera = camera;
    let image = render_view(data, DebugView::None);
    keep("VertexColorTest", &image);
    let dominant = |p: &[u8; 3], k: usize| p[k] > 140 && (0..3).all(|j| j == k || p[j] < 110);
    for (k, (name, x)) in [("red", -0.62), ("green", 0.0), ("blue", 0.62)]
        .iter()
        .enumerate()
    {
        let cell = |y: f32| {
            let px = pixels_in(&image, &camera, (x - 0.28, y - 0.28), (x + 0.28, y + 0.28));
            px.iter().filter(|p| dominant(p, k)).count()
        };
        let (test, sample) = (cell(0.35), cell(-0.45));
        assert!(
            sample > 200 && test * 10 > sample * 7 && test * 10 < sample * 13,
            "{name} check: {test} {name} pixels in the Test row, {sample} in the Sample row"
        );
    }
}

#[test]
fn multi_uv_test_reads_its_emissive_map_through_the_second_uv_set() {
    // Its emissive texture is read with TEXCOORD_1: through it the faces show the glTF
    // logo; through TEXCOORD_0 they would show the white words "Multiple UVs not
    // supported in this viewer".
    let data = model("MultiUVTest");
    let image = render_view(data, DebugView::None);
    keep("MultiUVTest", &image);
    let px: Vec<[u8; 3]> = image.pixels().map(|p| [p[0], p[1], p[2]]).collect();
    let white = px.iter().filter(|p| p.iter().all(|&c| c > 235)).count();
    let logo = px
        .iter()
        .filter(|p| p[1] > 160 && u16::from(p[1]) > u16::from(p[2]) + 30 && p[0] < 225)
        .count();
    assert!(
        white < 20 && logo > 500,
        "{white} white text pixels and {logo} logo pixels"
    );
}

#[test]
fn box_textured_shows_its_logo_upright_and_unmirrored_on_the_front() {
    // The front (+Z) face of the reference: the sun (a white disc) in the upper left,
    // sky above, green hills below.
    let mut data = model("BoxTextured");
    let camera = front_camera(Vec3::ZERO, 1.2);
    data.camera = camera;
    let image = render_view(data, DebugView::None);
    keep("BoxTextured", &image);
    let region =
        |(x0, y0): (f32, f32), (x1, y1): (f32, f32)| pixels_in(&image, &camera, (x0, y0), (x1, y1));
    let green =
        |p: &[u8; 3]| u16::from(p[1]) > u16::from(p[0]) + 30 && p[1] > u16::from(p[2]) as u8;
    let blue = |p: &[u8; 3]| u16::from(p[2]) > u16::from(p[0]) + 40;
    let white = |p: &[u8; 3]| p.iter().all(|&c| c > 200);
    let (top, bottom) = (
        region((-0.4, 0.1), (0.4, 0.4)),
        region((-0.4, -0.4), (0.4, -0.1)),
    );
    assert!(
        count(&bottom, green) > 3 * count(&top, green)
            && count(&top, blue) > 3 * count(&bottom, blue),
        "hills below and sky above: green {} / {}, blue {} / {}",
        count(&top, green),
        count(&bottom, green),
        count(&top, blue),
        count(&bottom, blue)
    );
    // The sun's disc where the reference has it, sky where a mirrored image would put it.
    let (left, right) = (
        region((-0.19, 0.18), (-0.11, 0.26)),
        region((0.11, 0.18), (0.19, 0.26)),
    );
    assert!(
        count(&left, white) * 2 > left.len() && count(&right, blue) * 2 > right.len(),
        "the sun is on the left: {} of {} white pixels there, {} of {} blue on the right",
        count(&left, white),
        left.len(),
        count(&right, blue),
        right.len()
    );
}
