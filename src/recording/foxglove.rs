//! What the MCAP files need so that the Foxglove app shows them: the official JSON
//! schemas of the `foxglove.*` types they use, the Z-up root frame, base64 for `bytes`
//! fields, and the small binary glTF that carries a garment frame in a `ModelPrimitive`.
//!
//! The schemas in `schemas/` are the official ones of `@foxglove/schemas` 2.1 (MIT),
//! unchanged: the app validates messages of a `foxglove.*` schema against them.

use glam::{Quat, Vec3};

/// `foxglove.FrameTransforms`, official JSON schema.
pub const FRAME_TRANSFORMS_SCHEMA: &str = include_str!("schemas/foxglove.FrameTransforms.json");
/// `foxglove.SceneUpdate`, official JSON schema.
pub const SCENE_UPDATE_SCHEMA: &str = include_str!("schemas/foxglove.SceneUpdate.json");

/// The `foxglove.SceneUpdate` schema as tryon's files declare it: the official one with
/// `ModelPrimitive.data` a plain string. tryon leaves it empty and embeds the model in
/// `url` ([`glb_model`]): the app's parser would turn a base64 `data` into bytes, which
/// the official schema, that the message must also pass, refuses (it wants a string).
pub fn scene_update_schema() -> String {
    let mut v: serde_json::Value =
        serde_json::from_str(SCENE_UPDATE_SCHEMA).expect("the official schema is JSON");
    let data = &mut v["properties"]["entities"]["items"]["properties"]["models"]["items"]
        ["properties"]["data"];
    if let Some(d) = data.as_object_mut() {
        d.remove("contentEncoding");
        d.insert(
            "description".into(),
            "Empty: tryon embeds the model in `url` as a data: URL".into(),
        );
    }
    v.to_string()
}

/// The root frame: Z up, origin on the floor, as Foxglove's 3D panel and grid expect.
/// Every file carries a fixed transform from it to its Y-up frames.
pub const ROOT_FRAME: &str = "ground";

/// Turns a Y-up frame upright in [`ROOT_FRAME`]: its +Y becomes +Z (and its +Z, −Y).
pub fn y_up_to_z_up() -> Quat {
    Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)
}

/// `{"sec", "nsec"}` of a time in ns.
pub fn time_json(ns: u64) -> serde_json::Value {
    serde_json::json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// One `foxglove.FrameTransform` (official field set).
pub fn transform_json(ns: u64, parent: &str, child: &str, t: Vec3, r: Quat) -> serde_json::Value {
    serde_json::json!({
        "timestamp": time_json(ns), "parent_frame_id": parent, "child_frame_id": child,
        "translation": {"x": t.x, "y": t.y, "z": t.z},
        "rotation": {"x": r.x, "y": r.y, "z": r.z, "w": r.w},
    })
}

/// The fixed transform from [`ROOT_FRAME`] to the Y-up frame `child` whose floor is at
/// y = `floor_y`.
pub fn root_transform_json(ns: u64, child: &str, floor_y: f32) -> serde_json::Value {
    transform_json(
        ns,
        ROOT_FRAME,
        child,
        Vec3::new(0.0, 0.0, -floor_y),
        y_up_to_z_up(),
    )
}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 with padding (what JSON `bytes` fields hold: `contentEncoding: base64`).
pub fn base64_encode(data: &[u8]) -> String {
    let mut s = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(B64[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// Decodes standard base64 (padding optional); the error names the first bad character.
pub fn base64_decode(s: &str) -> Result<Vec<u8>, String> {
    let s = s.trim_end_matches('=');
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0u32);
    for (i, ch) in s.bytes().enumerate() {
        let v = match ch {
            b'A'..=b'Z' => ch - b'A',
            b'a'..=b'z' => ch - b'a' + 26,
            b'0'..=b'9' => ch - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return Err(format!("not base64 at character {i}")),
        };
        acc = acc << 6 | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    Ok(out)
}

/// A binary glTF of one triangle mesh: float32 positions, 16-bit indices (32-bit above
/// 65,535 vertices) and a normalised 8-bit RGBA colour per vertex, unlit-looking (rough,
/// not metallic). Positions are glTF's Y up, as the garment's own frame is.
pub fn mesh_glb(positions: &[Vec3], triangles: &[[u32; 3]], colors: &[[u8; 4]]) -> Vec<u8> {
    let n = positions.len();
    let wide = n > u16::MAX as usize;
    let mut bin = Vec::with_capacity(n * 16 + triangles.len() * 6 + 8);
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for p in positions {
        lo = lo.min(*p);
        hi = hi.max(*p);
        for x in p.to_array() {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    if n == 0 {
        (lo, hi) = (Vec3::ZERO, Vec3::ZERO);
    }
    let col_off = bin.len();
    for c in colors.iter().take(n) {
        bin.extend_from_slice(c);
    }
    bin.resize(col_off + 4 * n, 255);
    let idx_off = bin.len();
    for &i in triangles.iter().flatten() {
        if wide {
            bin.extend_from_slice(&i.to_le_bytes());
        } else {
            bin.extend_from_slice(&(i as u16).to_le_bytes());
        }
    }
    let idx_len = bin.len() - idx_off;
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let json = serde_json::json!({
        "asset": {"version": "2.0", "generator": "tryon"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "COLOR_0": 1}, "indices": 2, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 1.0}, "doubleSided": true}],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 12 * n, "target": 34962},
            {"buffer": 0, "byteOffset": col_off, "byteLength": 4 * n, "target": 34962},
            {"buffer": 0, "byteOffset": idx_off, "byteLength": idx_len, "target": 34963},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
             "min": lo.to_array(), "max": hi.to_array()},
            {"bufferView": 1, "componentType": 5121, "normalized": true, "count": n, "type": "VEC4"},
            {"bufferView": 2, "componentType": if wide { 5125 } else { 5123 },
             "count": 3 * triangles.len(), "type": "SCALAR"},
        ],
    });
    let mut j = serde_json::to_vec(&json).expect("plain JSON");
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// The positions and triangles of a GLB written by [`mesh_glb`] (any binary glTF whose
/// first primitive has float32 positions and indices); the error says what is missing.
pub fn read_mesh_glb(glb: &[u8]) -> Result<(Vec<Vec3>, Vec<[u32; 3]>), String> {
    let g = gltf::Gltf::from_slice(glb).map_err(|e| format!("not a binary glTF: {e}"))?;
    let blob = g.blob.as_deref().ok_or("the glTF has no binary chunk")?;
    let prim = g
        .meshes()
        .next()
        .and_then(|m| m.primitives().next())
        .ok_or("the glTF has no mesh")?;
    let r = prim.reader(|b| (b.index() == 0).then_some(blob));
    let positions: Vec<Vec3> = r
        .read_positions()
        .ok_or("the mesh has no positions")?
        .map(Vec3::from_array)
        .collect();
    let idx: Vec<u32> = r
        .read_indices()
        .ok_or("the mesh has no indices")?
        .into_u32()
        .collect();
    if !idx.len().is_multiple_of(3) || idx.iter().any(|&i| i as usize >= positions.len()) {
        return Err("triangle indices out of range".into());
    }
    Ok((
        positions,
        idx.chunks(3).map(|c| [c[0], c[1], c[2]]).collect(),
    ))
}

/// A `foxglove.SceneEntity` with every field the official schema requires, empty but for
/// `models` (set by the caller) and what is given.
pub fn scene_entity(ns: u64, frame: &str, id: &str) -> serde_json::Value {
    serde_json::json!({
        "timestamp": time_json(ns), "frame_id": frame, "id": id,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": false, "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": [],
    })
}

/// The prefix of a `data:` URL holding a binary glTF.
pub const GLB_DATA_URL: &str = "data:model/gltf-binary;base64,";

/// A `foxglove.ModelPrimitive` holding `glb` at the entity's origin, as a `data:` URL in
/// `url`, which the app fetches as it fetches any model URL ([`scene_update_schema`]
/// says why not in `data`).
pub fn glb_model(glb: &[u8]) -> serde_json::Value {
    serde_json::json!({
        "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
        "scale": {"x": 1.0, "y": 1.0, "z": 1.0},
        "color": {"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0},
        "override_color": false, "media_type": "model/gltf-binary",
        "url": format!("{GLB_DATA_URL}{}", base64_encode(glb)), "data": "",
    })
}

/// The binary glTF of a [`glb_model`] (in its `data:` URL, or its `data`).
pub fn model_glb(model: &serde_json::Value) -> Result<Vec<u8>, String> {
    let url = model["url"].as_str().unwrap_or("");
    match url.strip_prefix(GLB_DATA_URL) {
        Some(b) => base64_decode(b),
        None if url.is_empty() => base64_decode(model["data"].as_str().unwrap_or("")),
        None => Err(format!(
            "the model is not embedded (url `{}`)",
            url.chars().take(60).collect::<String>()
        )),
    }
}

/// `data` stored byte plane by byte plane (every value's byte 0, then every byte 1, …, of
/// `width`-byte values): float arrays compress about a third better so.
pub fn byte_planes(data: &[u8], width: usize) -> Vec<u8> {
    let n = data.len() / width;
    let mut out = Vec::with_capacity(data.len());
    for b in 0..width {
        out.extend((0..n).map(|i| data[i * width + b]));
    }
    out.extend_from_slice(&data[n * width..]);
    out
}

/// The inverse of [`byte_planes`].
pub fn from_byte_planes(planes: &[u8], width: usize) -> Vec<u8> {
    let n = planes.len() / width;
    let mut out = vec![0u8; planes.len()];
    for b in 0..width {
        for i in 0..n {
            out[i * width + b] = planes[b * n + i];
        }
    }
    out[n * width..].copy_from_slice(&planes[n * width..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_every_length_and_refuses_other_characters() {
        for n in 0..20usize {
            let d: Vec<u8> = (0..n).map(|i| (i * 37 + 11) as u8).collect();
            let s = base64_encode(&d);
            assert_eq!(s.len() % 4, 0);
            assert_eq!(base64_decode(&s).unwrap(), d);
        }
        assert_eq!(base64_encode(b"Man"), "TWFu");
        assert_eq!(base64_encode(b"Ma"), "TWE=");
        assert!(base64_decode("TW*u").is_err());
    }

    #[test]
    fn byte_planes_round_trip_and_a_model_gives_back_its_glb() {
        let d: Vec<u8> = (0..41u8).collect();
        let p = byte_planes(&d, 4);
        assert_eq!(&p[..3], &[0, 4, 8]);
        assert_eq!(from_byte_planes(&p, 4), d);
        let m = glb_model(b"glTF1234");
        assert_eq!(model_glb(&m).unwrap(), b"glTF1234");
        assert!(model_glb(&serde_json::json!({"url": "http://x/y.glb"})).is_err());
    }

    #[test]
    fn a_mesh_glb_reads_back_its_positions_and_triangles() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.5)];
        let t = vec![[0, 1, 2], [1, 3, 2]];
        let glb = mesh_glb(&p, &t, &[[255, 0, 0, 255]; 4]);
        assert_eq!(glb.len() % 4, 0);
        assert_eq!(read_mesh_glb(&glb).unwrap(), (p, t));
        assert!(read_mesh_glb(b"glTF not really").is_err());
    }
}
