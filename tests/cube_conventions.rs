//! Cube maps made from images follow the convention the world uses: the OpenGL/Vulkan face
//! table (left-handed) for the files, and three.js's embedding of it in a right-handed world
//! (the lookup's x negated for cube textures made from images). The face directions below
//! are written from the OpenGL specification's table (4.6, table 8.19), not from mappa's
//! `cube_face_direction`, and the equirectangular convention from docs/scene-format.md.

mod common;

use common::render;
use glam::Vec3;
use mappa::assets::{ColorSpace, Image, Mesh};
use mappa::gpu::RgbaImage;
use mappa::math::{Camera, Projection};
use mappa::scene::{EnvMapping, EnvironmentData, MaterialData, SceneData};
use mappa::techniques::environment::{CubeImage, CubeSource};

/// File order of a cube-map image set: px, nx, py, ny, pz, nz.
const FILES: [&str; 6] = ["px", "nx", "py", "ny", "pz", "nz"];

/// The direction of texel `(s, t)` (0..1, t down the image) of the file face `k`, from the
/// OpenGL table: +X: sc = -rz, tc = -ry; -X: sc = rz, tc = -ry; +Y: sc = rx, tc = rz;
/// -Y: sc = rx, tc = -rz; +Z: sc = rx, tc = -ry; -Z: sc = -rx, tc = -ry.
fn gl_direction(k: usize, s: f32, t: f32) -> Vec3 {
    let (a, b) = (2.0 * s - 1.0, 2.0 * t - 1.0);
    match k {
        0 => Vec3::new(1.0, -b, -a),
        1 => Vec3::new(-1.0, -b, a),
        2 => Vec3::new(a, 1.0, b),
        3 => Vec3::new(a, -1.0, -b),
        4 => Vec3::new(a, -b, 1.0),
        _ => Vec3::new(-a, -b, -1.0),
    }
}

/// three.js: the world direction `d` reads the set at `(-d.x, d.y, d.z)`, so a set texel
/// of direction `g` is seen along `(-g.x, g.y, g.z)`.
fn world_of_gl(g: Vec3) -> Vec3 {
    Vec3::new(-g.x, g.y, g.z)
}

/// Where each file is seen from the cube's centre, upright: (forward, up) of a camera whose
/// square 90° view is exactly that file (its top row at the top, its left column at the
/// left). This is docs/scene-format.md's statement of the convention.
const VIEWS: [(Vec3, Vec3); 6] = [
    (Vec3::NEG_X, Vec3::Y),
    (Vec3::X, Vec3::Y),
    (Vec3::Y, Vec3::NEG_Z),
    (Vec3::NEG_Y, Vec3::Z),
    (Vec3::Z, Vec3::Y),
    (Vec3::NEG_Z, Vec3::Y),
];

fn centre_camera(forward: Vec3, up: Vec3) -> Camera {
    Camera {
        position: Vec3::ZERO,
        target: forward,
        up,
        projection: Projection::Perspective { fov_y_deg: 90.0 },
        near: 0.1,
        far: 10.0,
    }
}

fn skybox(cube: CubeImage, cam: Camera, size: u32) -> RgbaImage {
    let mut data = SceneData::empty("cube");
    data.camera = cam;
    data.environment = Some(EnvironmentData {
        cube,
        skybox: true,
        lighting: true,
        intensity: 1.0,
    });
    render(data, 0.0, size, size, false)
}

/// A 32×32 face that reads differently mirrored or turned: hashed colours per texel.
fn glyph_face(k: usize) -> Image {
    Image::from_fn(32, 32, ColorSpace::Srgb, |x, y| {
        let h = (x * 73 + y * 151 + k as u32 * 977).wrapping_mul(2_654_435_761) >> 8;
        [
            (h & 255) as f32 / 255.0,
            ((h >> 8) & 255) as f32 / 255.0,
            ((h >> 16) & 255) as f32 / 255.0,
            1.0,
        ]
    })
}

fn bytes(img: &Image) -> &[u8] {
    match &img.pixels {
        mappa::assets::Pixels::Rgba8(d) => d,
        mappa::assets::Pixels::RgbaF32(_) => panic!("8-bit faces expected"),
    }
}

/// Mean absolute difference (0..255) between a render and an image's RGB, optionally
/// comparing with the image mirrored left to right.
fn mean_difference(render: &RgbaImage, face: &Image, mirrored: bool) -> f32 {
    let w = face.width;
    let mut sum = 0u64;
    for (x, y, p) in render.enumerate_pixels() {
        let fx = if mirrored { w - 1 - x } else { x };
        let o = ((y * w + fx) * 4) as usize;
        for c in 0..3 {
            sum += (p[c] as i32 - bytes(face)[o + c] as i32).unsigned_abs() as u64;
        }
    }
    sum as f32 / (3 * render.width() * render.height()) as f32
}

#[test]
fn image_faces_read_unmirrored_from_the_centre_in_all_six_directions() {
    let files: [Image; 6] = std::array::from_fn(glyph_face);
    let cube = CubeSource::Faces(Box::new(files.clone())).build().unwrap();
    for (k, (forward, up)) in VIEWS.iter().enumerate() {
        let img = skybox(cube.clone(), centre_camera(*forward, *up), 32);
        let straight = mean_difference(&img, &files[k], false);
        let mirrored = mean_difference(&img, &files[k], true);
        println!(
            "{}: {straight:.3} levels from the file, {mirrored:.1} from its mirror",
            FILES[k]
        );
        assert!(
            straight < 1.0,
            "{}: the view differs from the file by {straight:.2} levels",
            FILES[k]
        );
        assert!(mirrored > 40.0, "{}: {mirrored}", FILES[k]);
    }
}

/// An asymmetric environment as a lat-long image: smooth bands in longitude and latitude
/// plus a bright spot towards (1, 0.5, -0.5).
fn environment(d: Vec3) -> [f32; 4] {
    let d = d.normalize();
    let spot = (d.dot(Vec3::new(1.0, 0.5, -0.5).normalize()) - 0.9).max(0.0) * 8.0;
    [
        (0.5 + 0.45 * (3.0 * d.x.atan2(-d.z)).sin() + spot).min(1.0),
        (0.5 + 0.45 * (4.0 * d.y).sin()).min(1.0),
        (0.5 + 0.4 * d.z + spot).min(1.0),
        1.0,
    ]
}

/// docs/scene-format.md: the centre column looks down -Z, u grows towards +X, the top row
/// is +Y. Texel (x, y) of a `2n × n` image looks along this direction.
fn equirect_direction(x: u32, y: u32, n: u32) -> Vec3 {
    let u = (x as f32 + 0.5) / (2 * n) as f32;
    let v = (y as f32 + 0.5) / n as f32;
    let (lon, lat) = ((u - 0.5) * std::f32::consts::TAU, v * std::f32::consts::PI);
    Vec3::new(lat.sin() * lon.sin(), lat.cos(), -lat.sin() * lon.cos())
}

/// A horizontal cross of six file faces: row 1 holds nx, pz, px, nz; py above pz, ny
/// below it (docs/scene-format.md).
fn cross_of(files: &[Image; 6]) -> Image {
    let s = files[0].width;
    let place = [(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (3, 1)];
    let mut data = vec![0u8; (16 * s * s * 3) as usize];
    for (k, (c, r)) in place.iter().enumerate() {
        for y in 0..s {
            for x in 0..s {
                let o = (((r * s + y) * 4 * s + c * s + x) * 4) as usize;
                let i = ((y * s + x) * 4) as usize;
                data[o..o + 4].copy_from_slice(&bytes(&files[k])[i..i + 4]);
            }
        }
    }
    Image::from_rgba8(4 * s, 3 * s, data, ColorSpace::Srgb)
}

#[test]
fn one_environment_as_faces_cross_and_equirect_renders_the_same() {
    let n = 256;
    let equirect = Image::from_fn(2 * n, n, ColorSpace::Srgb, |x, y| {
        environment(equirect_direction(x, y, n))
    });
    // The six files made from the same environment by the OpenGL table, as a cube-map
    // tool would export them.
    let size = 64;
    let files: [Image; 6] = std::array::from_fn(|k| {
        Image::from_fn(size, size, ColorSpace::Srgb, |x, y| {
            let (s, t) = (
                (x as f32 + 0.5) / size as f32,
                (y as f32 + 0.5) / size as f32,
            );
            environment(world_of_gl(gl_direction(k, s, t)))
        })
    });
    let sources = [
        CubeSource::Faces(Box::new(files.clone())),
        CubeSource::Cross(cross_of(&files)),
        CubeSource::Equirect {
            image: equirect,
            face_size: size,
        },
    ];
    let cubes: Vec<CubeImage> = sources.iter().map(|s| s.build().unwrap()).collect();
    let looks = [
        (Vec3::NEG_Z, Vec3::Y),
        (Vec3::X, Vec3::Y),
        (Vec3::new(1.0, 0.5, -0.5), Vec3::Y),
        (Vec3::new(-0.6, -0.3, 0.8), Vec3::Y),
        (Vec3::Y, Vec3::NEG_Z),
    ];
    for (forward, up) in looks {
        let cam = Camera {
            projection: Projection::Perspective { fov_y_deg: 70.0 },
            ..centre_camera(forward, up)
        };
        let images: Vec<RgbaImage> = cubes.iter().map(|c| skybox(c.clone(), cam, 96)).collect();
        assert_eq!(
            images[0], images[1],
            "faces and cross differ looking {forward}"
        );
        let (flip, _) = common::flip_mean(&images[2], &images[0]);
        println!("looking {forward}: faces vs equirect, mean FLIP {flip:.4}");
        assert!(
            flip < 0.03,
            "faces vs equirect looking {forward}: FLIP {flip}"
        );
        // The convention matters: the faces' mirror image is far from the equirect's view.
        let mirrored = RgbaImage::from_fn(96, 96, |x, y| *images[0].get_pixel(95 - x, y));
        let (wrong, _) = common::flip_mean(&images[2], &mirrored);
        println!("looking {forward}: the faces mirrored vs equirect, mean FLIP {wrong:.4}");
        assert!(
            wrong > 3.0 * flip.max(0.01),
            "looking {forward}: {wrong} vs {flip}"
        );
    }
}

fn solid(c: [f32; 3]) -> Image {
    Image::from_fn(8, 8, ColorSpace::Srgb, |_, _| [c[0], c[1], c[2], 1.0])
}

/// A chrome sphere (reflectivity 1, lit or unlit) reflects at its right edge what the
/// skybox shows towards +X: at the point whose normal is halfway between +X and the
/// direction to a distant eye on +Z, `r = 2(n·v)n − v = +X`.
#[test]
fn a_chrome_sphere_reflects_what_the_skybox_shows() {
    let colours = [
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 1.0],
        [1.0, 0.0, 1.0],
    ];
    let cube = CubeSource::Faces(Box::new(colours.map(solid)))
        .build()
        .unwrap();
    let towards_x = skybox(cube.clone(), centre_camera(Vec3::X, Vec3::Y), 16);
    let towards_neg_x = skybox(cube.clone(), centre_camera(Vec3::NEG_X, Vec3::Y), 16);
    let sky_x = *towards_x.get_pixel(8, 8);
    assert_ne!(sky_x, *towards_neg_x.get_pixel(8, 8));
    // The nx file is the one seen towards +X.
    assert_eq!([sky_x[0], sky_x[1], sky_x[2]], [0, 255, 0]);
    for unlit in [false, true] {
        let cam = Camera {
            position: Vec3::new(0.0, 0.0, 60.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            projection: Projection::Perspective { fov_y_deg: 2.5 },
            near: 1.0,
            far: 100.0,
        };
        let mut data = SceneData::empty("chrome");
        data.camera = cam;
        data.environment = Some(EnvironmentData {
            cube: cube.clone(),
            skybox: false,
            lighting: true,
            intensity: 1.0,
        });
        let chrome = MaterialData {
            name: "chrome".into(),
            environment: EnvMapping::Cube,
            reflectivity: 1.0,
            unlit,
            ..MaterialData::default()
        };
        data.push_object("ball", Mesh::uv_sphere(1.0, 128, 64), chrome);
        let size = 128;
        let img = render(data, 0.0, size, size, false);
        // The point at x = sin 45°: its pixel column, from the camera's projection.
        let p = Vec3::new(
            std::f32::consts::FRAC_1_SQRT_2,
            0.0,
            std::f32::consts::FRAC_1_SQRT_2,
        );
        let clip = cam.projection_matrix(1.0) * cam.view() * p.extend(1.0);
        let x = ((clip.x / clip.w * 0.5 + 0.5) * size as f32) as u32;
        let c = *img.get_pixel(x, size / 2);
        assert_eq!(c, sky_x, "unlit = {unlit}: the reflection towards +X");
        // and the left edge reflects -X.
        let c = *img.get_pixel(size - 1 - x, size / 2);
        assert_eq!(
            c,
            *towards_neg_x.get_pixel(8, 8),
            "unlit = {unlit}: towards -X"
        );
    }
}
