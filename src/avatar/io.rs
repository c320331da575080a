//! Avatar files: glTF 2.0 binary (`.glb`, skinned: load and save) and Wavefront OBJ
//! (save only: an OBJ carries no rig, so loading one as an avatar is refused).
//!
//! glTF is metres, Y up, right-handed: the same frame as tryon, nothing is converted.
//! A saved `.glb` has one node per bone (translation relative to its parent), one skinned
//! mesh (POSITION, NORMAL, JOINTS_0 as u16, WEIGHTS_0) and inverse bind matrices that are
//! pure translations (−head), so the bind pose is the rest pose.

use super::rig::{Rig, SkinWeights, KINECT_TO_CMU_MB, KINECT_TO_GAME_ENGINE, KINECT_TO_PARAMETRIC};
use super::{Avatar, AvatarError, Result};
use crate::geometry::TriMesh;
use crate::skeleton::JOINT_COUNT;
use glam::{Mat4, Vec3};
use serde_json::json;
use std::path::Path;

fn io_err(path: &Path, e: impl std::fmt::Display) -> AvatarError {
    AvatarError::Io {
        path: path.display().to_string(),
        why: e.to_string(),
    }
}

/// Writes `mesh` (with normals) as OBJ.
pub fn save_obj(mesh: &TriMesh, path: &Path) -> Result<()> {
    use std::fmt::Write;
    let normals = mesh.vertex_normals();
    let mut s = String::with_capacity(mesh.positions.len() * 60);
    s.push_str("# tryon avatar, metres, Y up, facing +Z\n");
    for p in &mesh.positions {
        let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
    }
    for n in &normals {
        let _ = writeln!(s, "vn {} {} {}", n.x, n.y, n.z);
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        let _ = writeln!(s, "f {a}//{a} {b}//{b} {c}//{c}");
    }
    std::fs::write(path, s).map_err(|e| io_err(path, e))
}

/// Saves by extension: `.glb` (skinned) or `.obj` (mesh only).
pub fn save(avatar: &Avatar, path: &Path) -> Result<()> {
    match ext(path).as_str() {
        "glb" => save_glb(avatar, path),
        "obj" => save_obj(&avatar.mesh, path),
        e => Err(io_err(
            path,
            format!("unknown avatar file type `.{e}` (use .glb or .obj)"),
        )),
    }
}

/// Loads a skinned avatar: `.glb` / `.gltf`. OBJ files are refused (no rig).
pub fn load(path: &Path) -> Result<Avatar> {
    match ext(path).as_str() {
        "glb" | "gltf" => load_gltf(path),
        "obj" => Err(AvatarError::NoRig {
            path: path.display().to_string(),
        }),
        e => Err(io_err(
            path,
            format!("unknown avatar file type `.{e}` (use .glb)"),
        )),
    }
}

fn ext(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

fn pad4(v: &mut Vec<u8>, byte: u8) {
    while !v.len().is_multiple_of(4) {
        v.push(byte);
    }
}

/// The avatar moved up or down so its lowest point is at y = 0: viewers put their ground
/// at y = 0, and the MakeHuman body is loaded centred (feet at y ≈ −0.82 m) so its
/// garments line up. `None` where it already stands there (within 0.1 mm).
pub fn on_ground(avatar: &Avatar) -> Option<Avatar> {
    let lo = avatar
        .mesh
        .positions
        .iter()
        .map(|p| p.y)
        .fold(f32::INFINITY, f32::min);
    if !lo.is_finite() || lo.abs() < 1e-4 {
        return None;
    }
    let up = Vec3::new(0.0, -lo, 0.0);
    let mut a = avatar.clone();
    a.mesh.positions.iter_mut().for_each(|p| *p += up);
    for b in &mut a.rig.bones {
        b.head += up;
        b.tail += up;
    }
    Some(a)
}

/// Writes a skinned glTF binary, standing on y = 0 ([`on_ground`]).
pub fn save_glb(avatar: &Avatar, path: &Path) -> Result<()> {
    let lifted = on_ground(avatar);
    let avatar = lifted.as_ref().unwrap_or(avatar);
    avatar.check()?;
    let mesh = &avatar.mesh;
    let n = mesh.positions.len();
    let normals = mesh.vertex_normals();
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut push_view = |bin: &mut Vec<u8>, bytes: &[u8], target: Option<u32>| {
        pad4(bin, 0);
        let off = bin.len();
        bin.extend_from_slice(bytes);
        let mut v = json!({"buffer": 0, "byteOffset": off, "byteLength": bytes.len()});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        views.push(v);
        views.len() - 1
    };
    let f32s = |v: &mut Vec<u8>, x: f32| v.extend_from_slice(&x.to_le_bytes());
    let mut b = Vec::new();
    mesh.positions
        .iter()
        .for_each(|p| p.to_array().iter().for_each(|&x| f32s(&mut b, x)));
    let v_pos = push_view(&mut bin, &b, Some(34962));
    b.clear();
    normals
        .iter()
        .for_each(|p| p.to_array().iter().for_each(|&x| f32s(&mut b, x)));
    let v_nrm = push_view(&mut bin, &b, Some(34962));
    b.clear();
    avatar
        .weights
        .joints
        .iter()
        .flatten()
        .for_each(|&j| b.extend_from_slice(&j.to_le_bytes()));
    let v_jnt = push_view(&mut bin, &b, Some(34962));
    b.clear();
    avatar
        .weights
        .weights
        .iter()
        .flatten()
        .for_each(|&x| f32s(&mut b, x));
    let v_wgt = push_view(&mut bin, &b, Some(34962));
    b.clear();
    mesh.triangles
        .iter()
        .flatten()
        .for_each(|&i| b.extend_from_slice(&i.to_le_bytes()));
    let v_idx = push_view(&mut bin, &b, Some(34963));
    b.clear();
    let bones = &avatar.rig.bones;
    for bone in bones {
        Mat4::from_translation(-bone.head)
            .to_cols_array()
            .iter()
            .for_each(|&x| f32s(&mut b, x));
    }
    let v_ibm = push_view(&mut bin, &b, None);
    pad4(&mut bin, 0);
    let (lo, hi) = super::measure::bounds(&mesh.positions);
    let accessors = json!([
        {"bufferView": v_pos, "componentType": 5126, "count": n, "type": "VEC3",
         "min": lo.to_array(), "max": hi.to_array()},
        {"bufferView": v_nrm, "componentType": 5126, "count": n, "type": "VEC3"},
        {"bufferView": v_jnt, "componentType": 5123, "count": n, "type": "VEC4"},
        {"bufferView": v_wgt, "componentType": 5126, "count": n, "type": "VEC4"},
        {"bufferView": v_idx, "componentType": 5125, "count": mesh.triangles.len() * 3, "type": "SCALAR"},
        {"bufferView": v_ibm, "componentType": 5126, "count": bones.len(), "type": "MAT4"},
    ]);
    let mut nodes: Vec<serde_json::Value> = bones
        .iter()
        .enumerate()
        .map(|(i, bone)| {
            let rel = bone.head - bone.parent.map_or(Vec3::ZERO, |p| bones[p].head);
            let children: Vec<usize> = (0..bones.len())
                .filter(|&c| bones[c].parent == Some(i))
                .collect();
            let mut v = json!({"name": bone.name, "translation": rel.to_array()});
            if !children.is_empty() {
                v["children"] = json!(children);
            }
            v
        })
        .collect();
    nodes.push(json!({"name": "body", "mesh": 0, "skin": 0}));
    let roots: Vec<usize> = (0..bones.len())
        .filter(|&i| bones[i].parent.is_none())
        .chain([bones.len()])
        .collect();
    let doc = json!({
        "asset": {"version": "2.0", "generator": "tryon avatar"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "meshes": [{"name": "body", "primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "JOINTS_0": 2, "WEIGHTS_0": 3},
            "indices": 4, "mode": 4}]}],
        "skins": [{"joints": (0..bones.len()).collect::<Vec<_>>(), "inverseBindMatrices": 5,
                   "skeleton": roots[0]}],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": views,
        "accessors": accessors,
    });
    let mut js = serde_json::to_vec(&doc).map_err(|e| io_err(path, e))?;
    pad4(&mut js, b' ');
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&js);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    std::fs::write(path, out).map_err(|e| io_err(path, e))
}

/// A mesh primitive whose `POSITION` names an accessor the file does not have: gltf 1.4's
/// validation indexes the accessors with it unchecked and panics (found by the fuzzer),
/// so it is looked for first. `None` also where the JSON does not parse: gltf says why.
fn position_accessor_out_of_range(bytes: &[u8], binary: bool) -> Option<String> {
    let json: std::borrow::Cow<[u8]> = if binary {
        gltf::binary::Glb::from_slice(bytes).ok()?.json
    } else {
        bytes.into()
    };
    let root: serde_json::Value = serde_json::from_slice(&json).ok()?;
    let accessors = root["accessors"].as_array().map_or(0, Vec::len);
    let meshes = root["meshes"].as_array()?;
    for (m, mesh) in meshes.iter().enumerate() {
        let Some(primitives) = mesh["primitives"].as_array() else {
            continue;
        };
        for (k, p) in primitives.iter().enumerate() {
            let Some(i) = p["attributes"]["POSITION"].as_u64() else {
                continue;
            };
            if i as usize >= accessors {
                return Some(format!(
                    "meshes[{m}].primitives[{k}] POSITION names accessor {i} of {accessors}"
                ));
            }
        }
    }
    None
}

/// Loads the first skinned mesh of a glTF file. Bone names decide the Kinect mapping
/// (parametric / cmu_mb / game_engine); a rig with other names loads without a mapping.
pub fn load_gltf(path: &Path) -> Result<Avatar> {
    let bad = |what: &'static str, why: String| AvatarError::Malformed {
        path: path.display().to_string(),
        what,
        why,
    };
    // gltf reads anything that is not a binary glTF as JSON, so a garbage `.glb` comes
    // back as "expected value at line 1 column 1": say what the file is not instead.
    let bytes = std::fs::read(path).map_err(|e| io_err(path, e))?;
    let binary = bytes.starts_with(b"glTF");
    if ext(path) == "glb" && !binary {
        return Err(bad(
            "glTF binary",
            format!(
                "the file starts with {:?}, not the `glTF` magic of a .glb",
                String::from_utf8_lossy(&bytes[..bytes.len().min(4)])
            ),
        ));
    }
    // The header's length sizes gltf's read buffer, and gltf reads only that much of the
    // file (the rest unchecked): it must lie within the file.
    let bytes = if binary {
        let declared = bytes
            .get(8..12)
            .map_or(0, |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
        if !(12..=bytes.len()).contains(&declared) {
            return Err(bad(
                "glTF binary",
                format!(
                    "the header says {declared} bytes, the file has {}",
                    bytes.len()
                ),
            ));
        }
        &bytes[..declared]
    } else {
        &bytes[..]
    };
    if let Some(why) = position_accessor_out_of_range(bytes, binary) {
        return Err(bad("glTF mesh", why));
    }
    let (doc, buffers, _) = gltf::import(path).map_err(|e| {
        if binary {
            bad("glTF binary", e.to_string())
        } else {
            bad("glTF JSON", e.to_string())
        }
    })?;
    let Some(node) = doc
        .nodes()
        .find(|n| n.mesh().is_some() && n.skin().is_some())
    else {
        return Err(AvatarError::NoRig {
            path: path.display().to_string(),
        });
    };
    let skin = node.skin().expect("checked");
    let mesh = node.mesh().expect("checked");
    let joints: Vec<gltf::Node> = skin.joints().collect();
    if joints.is_empty() {
        return Err(AvatarError::NoRig {
            path: path.display().to_string(),
        });
    }
    // Parent of every node, then of every joint (the nearest ancestor that is a joint).
    let mut node_parent = vec![None; doc.nodes().len()];
    for n in doc.nodes() {
        for c in n.children() {
            node_parent[c.index()] = Some(n.index());
        }
    }
    let joint_of_node = |ni: usize| joints.iter().position(|j| j.index() == ni);
    let ibm: Vec<Mat4> = match skin
        .reader(|b| Some(&buffers[b.index()]))
        .read_inverse_bind_matrices()
    {
        Some(it) => it.map(|m| Mat4::from_cols_array_2d(&m)).collect(),
        None => Vec::new(),
    };
    let world = |ni: usize| {
        let mut m = Mat4::IDENTITY;
        let mut cur = Some(ni);
        while let Some(i) = cur {
            let t = doc
                .nodes()
                .nth(i)
                .expect("index in range")
                .transform()
                .matrix();
            m = Mat4::from_cols_array_2d(&t) * m;
            cur = node_parent[i];
        }
        m
    };
    let mut names: Vec<String> = joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            j.name()
                .map(str::to_string)
                .unwrap_or_else(|| format!("bone{i}"))
        })
        .collect();
    for i in 0..names.len() {
        if names[..i].contains(&names[i]) {
            names[i] = format!("{}#{i}", names[i]);
        }
    }
    let heads: Vec<Vec3> = (0..joints.len())
        .map(|i| match ibm.get(i) {
            Some(m) => m.inverse().w_axis.truncate(),
            None => world(joints[i].index()).w_axis.truncate(),
        })
        .collect();
    if heads.iter().any(|h| !h.is_finite()) {
        return Err(bad("skin", "a bind matrix is not invertible".into()));
    }
    let parent: Vec<Option<usize>> = joints
        .iter()
        .map(|j| {
            let mut cur = node_parent[j.index()];
            while let Some(p) = cur {
                if let Some(k) = joint_of_node(p) {
                    return Some(k);
                }
                cur = node_parent[p];
            }
            None
        })
        .collect();
    let bones: Vec<(String, Option<String>, Vec3, Vec3)> = (0..joints.len())
        .map(|i| {
            let child = (0..joints.len()).find(|&c| parent[c] == Some(i));
            let tail = match (child, parent[i]) {
                (Some(c), _) => heads[c],
                (None, Some(p)) => heads[i] + (heads[i] - heads[p]).normalize_or(Vec3::Y) * 0.05,
                (None, None) => heads[i] + Vec3::Y * 0.05,
            };
            (
                names[i].clone(),
                parent[i].map(|p| names[p].clone()),
                heads[i],
                tail,
            )
        })
        .collect();
    let table = mapping_for(&names);
    let rig = Rig::new(bones, table).map_err(|e| bad("skeleton", e))?;
    let remap: Vec<u16> = names
        .iter()
        .map(|n| rig.bone(n).expect("same names") as u16)
        .collect();

    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let mut weights = SkinWeights::default();
    for prim in mesh.primitives() {
        if prim.mode() != gltf::mesh::Mode::Triangles {
            continue;
        }
        let r = prim.reader(|b| Some(&buffers[b.index()]));
        let base = positions.len() as u32;
        let p: Vec<Vec3> = r
            .read_positions()
            .ok_or_else(|| bad("mesh", "a primitive has no POSITION".into()))?
            .map(Vec3::from)
            .collect();
        let j: Vec<[u16; 4]> = r
            .read_joints(0)
            .ok_or_else(|| AvatarError::NoRig {
                path: path.display().to_string(),
            })?
            .into_u16()
            .collect();
        let w: Vec<[f32; 4]> = r
            .read_weights(0)
            .ok_or_else(|| AvatarError::NoRig {
                path: path.display().to_string(),
            })?
            .into_f32()
            .collect();
        if j.len() != p.len() || w.len() != p.len() {
            return Err(bad(
                "mesh",
                "JOINTS_0 / WEIGHTS_0 counts differ from POSITION".into(),
            ));
        }
        let idx: Vec<u32> = match r.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..p.len() as u32).collect(),
        };
        if !idx.len().is_multiple_of(3) || idx.iter().any(|&i| i as usize >= p.len()) {
            return Err(bad(
                "indices",
                "not a list of triangles over the vertices".into(),
            ));
        }
        for (jv, wv) in j.iter().zip(&w) {
            let mut inf: Vec<(u16, f32)> = Vec::with_capacity(4);
            for k in 0..4 {
                let b = jv[k] as usize;
                if b >= remap.len() {
                    return Err(bad(
                        "JOINTS_0",
                        format!("bone index {b} past {} joints", remap.len()),
                    ));
                }
                inf.push((remap[b], wv[k]));
            }
            weights.push_top4(&mut inf, 0);
        }
        triangles.extend(
            idx.chunks(3)
                .map(|c| [c[0] + base, c[1] + base, c[2] + base]),
        );
        if p.iter().any(|v| !v.is_finite()) {
            return Err(bad("POSITION", "a vertex is not finite".into()));
        }
        positions.extend(p);
    }
    let avatar = Avatar {
        mesh: TriMesh {
            positions,
            triangles,
        },
        rig,
        weights,
        measurements: None,
    };
    avatar.check()?;
    Ok(avatar)
}

/// The Kinect mapping table whose bone names all appear in `names` (parametric, cmu_mb,
/// game_engine), or an empty one.
pub fn mapping_for(names: &[String]) -> &'static [Option<&'static str>; JOINT_COUNT] {
    static NONE: [Option<&str>; JOINT_COUNT] = [None; JOINT_COUNT];
    for t in [
        &KINECT_TO_PARAMETRIC,
        &KINECT_TO_CMU_MB,
        &KINECT_TO_GAME_ENGINE,
    ] {
        if t.iter().flatten().all(|n| names.iter().any(|x| x == n)) {
            return t;
        }
    }
    &NONE
}
