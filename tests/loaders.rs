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
    let (lo, hi) = model.mesh.bounds();
    // Unit cube scaled by 0.8 and lifted by 0.5: y spans 0.1..0.9.
    assert!((lo - Vec3::new(-0.4, 0.1, -0.4)).length() < 1e-5, "{lo}");
    assert!((hi - Vec3::new(0.4, 0.9, 0.4)).length() < 1e-5, "{hi}");
    let tex = model.base_color_texture.expect("base colour texture");
    assert_eq!((tex.width, tex.height), (64, 64));
    assert_eq!(model.base_color, [1.0; 4]);
    // The file has no tangents: MikkTSpace made them, perpendicular to the normals and
    // following +u (on the +Z face, u runs along +X).
    for v in &model.mesh.vertices {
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
