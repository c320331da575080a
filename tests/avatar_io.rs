//! Avatar files: glTF save → load round trip, OBJ output, and a clear error for rig-less meshes.

use tryon::avatar::body::build_parametric;
use tryon::avatar::io::{load, save, save_obj};
use tryon::avatar::AvatarError;
use tryon::measurements::{Measurements, Preset, RestPose};

#[test]
fn a_saved_glb_loads_back_with_the_same_mesh_rig_weights_and_kinect_mapping() {
    let a = build_parametric(&Measurements::preset(Preset::Child), RestPose::T, 2000).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("body.glb");
    save(&a, &path).unwrap();
    let b = load(&path).unwrap();
    assert_eq!(b.mesh.positions, a.mesh.positions);
    assert_eq!(b.mesh.triangles, a.mesh.triangles);
    assert_eq!(b.rig.bones.len(), a.rig.bones.len());
    for (x, y) in a.rig.bones.iter().zip(&b.rig.bones) {
        assert_eq!(x.name, y.name);
        assert_eq!(x.parent, y.parent);
        assert!(
            x.head.distance(y.head) < 1e-5,
            "{}: {} vs {}",
            x.name,
            x.head,
            y.head
        );
    }
    assert_eq!(b.rig.kinect, a.rig.kinect);
    assert_eq!(b.weights.joints, a.weights.joints);
    for (x, y) in a.weights.weights.iter().zip(&b.weights.weights) {
        assert!(x.iter().zip(y).all(|(p, q)| (p - q).abs() < 1e-6));
    }
    // The gltf crate validates the file as glTF 2.0.
    let doc = gltf::Gltf::open(&path).unwrap();
    assert_eq!(doc.skins().count(), 1);
}

#[test]
fn an_obj_or_a_glb_without_skin_is_refused_because_a_rig_is_needed() {
    let a = build_parametric(&Measurements::preset(Preset::Standard), RestPose::A, 2000).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("body.obj");
    save_obj(&a.mesh, &obj).unwrap();
    let e = load(&obj).unwrap_err();
    assert!(matches!(e, AvatarError::NoRig { .. }));
    assert!(e.to_string().contains("rig is needed"), "{e}");
    // A glTF mesh with no skin.
    let glb = dir.path().join("plain.glb");
    save(&a, &glb).unwrap();
    let bytes = std::fs::read(&glb).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let mut doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    doc["nodes"]
        .as_array_mut()
        .unwrap()
        .last_mut()
        .unwrap()
        .as_object_mut()
        .unwrap()
        .remove("skin");
    doc.as_object_mut().unwrap().remove("skins");
    let mut js = serde_json::to_vec(&doc).unwrap();
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let bin = &bytes[20 + json_len..];
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + js.len() + bin.len()) as u32).to_le_bytes());
    out.extend((js.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&js);
    out.extend(bin);
    std::fs::write(&glb, out).unwrap();
    let e = load(&glb).unwrap_err();
    assert!(matches!(e, AvatarError::NoRig { .. }), "{e}");
}

#[test]
fn a_truncated_glb_is_rejected_with_its_name() {
    let a = build_parametric(&Measurements::preset(Preset::Standard), RestPose::A, 2000).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.glb");
    save(&a, &path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let e = load(&path).unwrap_err().to_string();
    assert!(e.contains("cut.glb"), "{e}");
}
