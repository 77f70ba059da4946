//! The project's own OBJ and glTF test assets load with everything the renderer needs.

use std::path::Path;

use glam::Vec3;
use mappa::assets::{AssetRoot, load_gltf, load_obj};

fn assets() -> AssetRoot {
    AssetRoot::Dir {
        root: Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/assets"),
        allow_outside: false,
    }
}

#[test]
fn gem_obj_has_flat_outward_normals() {
    let root = assets();
    let bytes = root.read("gem.obj").unwrap();
    let mesh = load_obj(&bytes, Path::new("gem.obj")).unwrap();
    assert_eq!(mesh.triangle_count(), 16);
    for t in mesh.indices.chunks_exact(3) {
        let v = [t[0], t[1], t[2]].map(|i| mesh.vertices[i as usize]);
        let centroid = v.iter().map(|v| Vec3::from(v.position)).sum::<Vec3>() / 3.0;
        for vert in &v {
            let n = Vec3::from(vert.normal);
            assert!(n.dot(centroid) > 0.0, "normal points inward");
            let t = Vec3::from_slice(&vert.tangent[..3]);
            assert!(
                t.dot(n).abs() < 1e-3,
                "tangent not perpendicular to the normal"
            );
        }
    }
}

#[test]
fn crate_glb_applies_its_node_transform_and_carries_its_texture() {
    let root = assets();
    let bytes = root.read("crate.glb").unwrap();
    let model = load_gltf(&bytes, &root, "crate.glb").unwrap();
    assert_eq!(model.parts.len(), 1);
    let mesh = &model.parts[0].mesh;
    let (lo, hi) = mesh.bounds();
    // Unit cube scaled by 0.8 and lifted by 0.5: y spans 0.1..0.9.
    assert!((lo - Vec3::new(-0.4, 0.1, -0.4)).length() < 1e-5, "{lo}");
    assert!((hi - Vec3::new(0.4, 0.9, 0.4)).length() < 1e-5, "{hi}");
    let material = &model.materials[model.parts[0].material];
    let tex = material.base_color_texture.expect("base colour texture");
    let image = &model.images[tex.image];
    assert_eq!((image.width, image.height), (64, 64));
    assert_eq!(material.base_color, [1.0; 4]);
    // The file has no tangents: MikkTSpace made them, perpendicular to the normals and
    // following +u (on the +Z face, u runs along +X).
    for v in &mesh.vertices {
        let n = Vec3::from(v.normal);
        let t = Vec3::from_slice(&v.tangent[..3]);
        assert!(t.dot(n).abs() < 1e-4 && (t.length() - 1.0).abs() < 1e-4);
        if n.z > 0.99 {
            assert!(t.x > 0.99, "+Z face tangent {t}");
        }
    }
}

#[test]
fn gltf_external_references_obey_the_folder_rule() {
    let dir = tempfile::tempdir().unwrap();
    let gltf = r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"../secret.bin","byteLength":4}]}"#;
    std::fs::write(dir.path().join("m.gltf"), gltf).unwrap();
    let root = AssetRoot::Dir {
        root: dir.path().to_path_buf(),
        allow_outside: false,
    };
    let err = load_gltf(gltf.as_bytes(), &root, "m.gltf")
        .unwrap_err()
        .to_string();
    assert!(err.contains("leaves the scene's folder"), "{err}");
}

/// Two quads side by side, each with its own `.mtl` material.
const TWO_QUADS_OBJ: &str = "mtllib quads.mtl\n\
    v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 3 0 0\nv 3 1 0\nv 2 1 0\n\
    vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
    usemtl red\nf 1/1 2/2 3/3 4/4\nusemtl glass\nf 5/1 6/2 7/3 8/4\n";

const QUADS_MTL: &str = "newmtl red\nKd 1 0.5 0\nKs 0.5 0.5 0.5\nNs 64\nmap_Kd tex/tiles.png\n\
    illum 2\nKa 0.1 0.1 0.1\n\
    newmtl glass\nKd 0.2 0.4 1\nd 0.5\nKe 0.1 0 0\n";

fn obj_folder(mtl: Option<&str>) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("quads.obj"), TWO_QUADS_OBJ).unwrap();
    if let Some(mtl) = mtl {
        std::fs::write(dir.path().join("quads.mtl"), mtl).unwrap();
    }
    std::fs::create_dir(dir.path().join("tex")).unwrap();
    mappa::gpu::RgbaImage::from_pixel(4, 4, image_pixel())
        .save(dir.path().join("tex/tiles.png"))
        .unwrap();
    dir
}

fn image_pixel() -> ::image::Rgba<u8> {
    ::image::Rgba([200, 100, 50, 255])
}

#[test]
fn an_obj_keeps_its_mtl_materials_one_part_each() {
    let dir = obj_folder(Some(QUADS_MTL));
    let data = mappa::scene::load_model_file(&dir.path().join("quads.obj"), false, None)
        .expect("OBJ with its .mtl");
    assert_eq!(data.objects.len(), 2, "one object per material");
    let material = |name: &str| {
        data.materials
            .iter()
            .find(|m| m.name.ends_with(name))
            .unwrap_or_else(|| panic!("no material {name}"))
    };
    let red = material("red");
    let lin = mappa::assets::srgb_to_linear;
    // Kd is sRGB, as three.js's MTLLoader reads it.
    assert!((red.base_color - glam::Vec4::new(1.0, lin(0.5), 0.0, 1.0)).length() < 1e-5);
    assert!(red.texture.is_some(), "map_Kd beside the .mtl");
    assert_eq!(red.shininess, 64.0);
    assert!((red.specular - Vec3::splat(lin(0.5))).length() < 1e-5);
    assert!(!red.blended());
    let glass = material("glass");
    assert_eq!(glass.base_color.w, 0.5);
    assert!(glass.blended(), "d < 1 blends");
    assert!((glass.emissive - Vec3::new(lin(0.1), 0.0, 0.0)).length() < 1e-5);
    let said = data.warnings.join("\n");
    assert!(said.contains("Ka") && said.contains("illum"), "{said}");
}

#[test]
fn an_obj_mtllib_obeys_the_folder_rule_and_must_exist() {
    let dir = obj_folder(None);
    let e = mappa::scene::load_model_file(&dir.path().join("quads.obj"), false, None)
        .expect_err("missing .mtl")
        .to_string();
    assert!(
        e.contains("quads.obj") && e.contains("mtllib quads.mtl"),
        "{e}"
    );
    std::fs::write(
        dir.path().join("quads.obj"),
        TWO_QUADS_OBJ.replace("mtllib quads.mtl", "mtllib ../outside.mtl"),
    )
    .unwrap();
    std::fs::write(dir.path().parent().unwrap().join("outside.mtl"), QUADS_MTL).ok();
    let e = mappa::scene::load_model_file(&dir.path().join("quads.obj"), false, None)
        .expect_err("a .mtl outside the folder")
        .to_string();
    assert!(e.contains("../outside.mtl"), "{e}");
    std::fs::write(
        dir.path().join("quads.mtl"),
        QUADS_MTL.replace("tex/tiles.png", "../../etc/passwd"),
    )
    .unwrap();
    std::fs::write(dir.path().join("quads.obj"), TWO_QUADS_OBJ).unwrap();
    let e = mappa::scene::load_model_file(&dir.path().join("quads.obj"), false, None)
        .expect_err("a texture outside the folder")
        .to_string();
    assert!(e.contains("map_Kd") && e.contains("etc/passwd"), "{e}");
}
