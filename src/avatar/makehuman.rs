//! The MakeHuman base mesh ("hm08", CC0) with an MPFB2 rig and its skin weights.
//!
//! Files (in `bodies/makehuman/` of the assets folder, [`crate::assets`]): `base.obj` (decimetres, Y up, facing +Z,
//! left at +X, A-pose; group `body` = the skin, 13,380 vertices, quads), `rig.<name>.json`
//! (bone → parent, head/tail given by joint cubes of base.obj: position = mean of that
//! group's vertices) and `weights.<name>.json` (`{"weights": {bone: [[vertex, weight]...]}}`,
//! up to 7 influences). Loading: keep group `body` only, decimetres → metres (× 0.1, no
//! translation, so MakeHuman garments line up after the same scaling: feet are at
//! y ≈ −0.82 m, not 0), quads split into two triangles, 4 largest weights renormalised.

use super::rig::{Rig, SkinWeights, KINECT_TO_CMU_MB, KINECT_TO_GAME_ENGINE};
use super::{Avatar, AvatarError, Result};
use crate::geometry::TriMesh;
use glam::Vec3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

pub use crate::geometry::MAKEHUMAN_TO_METRES;

/// The MPFB2 rigs shipped with the data.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MakeHumanRig {
    /// 31 bones, CMU MotionBuilder names (matches the CMU BVH clips).
    CmuMb,
    /// 53 bones, Unreal-style names.
    GameEngine,
}

impl MakeHumanRig {
    pub fn file_stem(self) -> &'static str {
        match self {
            MakeHumanRig::CmuMb => "cmu_mb",
            MakeHumanRig::GameEngine => "game_engine",
        }
    }
}

/// `bodies/makehuman` of the assets folder ([`crate::assets`]), or an error that says how
/// to point `tryon` at it.
pub fn default_dir() -> Result<PathBuf> {
    Ok(crate::assets::makehuman_body_dir()?)
}

struct Obj {
    positions: Vec<Vec3>,
    /// Faces (0-based vertex indices) per group.
    faces: HashMap<String, Vec<Vec<u32>>>,
}

fn parse_obj(path: &Path) -> Result<Obj> {
    let text = std::fs::read_to_string(path).map_err(|e| AvatarError::Io {
        path: path.display().to_string(),
        why: e.to_string(),
    })?;
    let bad = |line: usize, why: String| AvatarError::Malformed {
        path: path.display().to_string(),
        what: "OBJ",
        why: format!("line {line}: {why}"),
    };
    let mut positions = Vec::new();
    let mut faces: HashMap<String, Vec<Vec<u32>>> = HashMap::new();
    let mut group = String::from("default");
    for (ln, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f32> = it
                    .take(3)
                    .map(|t| t.parse::<f32>())
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|e| bad(ln + 1, e.to_string()))?;
                if c.len() != 3 || c.iter().any(|x| !x.is_finite()) {
                    return Err(bad(ln + 1, "a vertex needs 3 finite coordinates".into()));
                }
                positions.push(Vec3::new(c[0], c[1], c[2]));
            }
            Some("g") => group = it.next().unwrap_or("default").to_string(),
            Some("f") => {
                let mut f = Vec::new();
                for t in it {
                    let i: i64 = t
                        .split('/')
                        .next()
                        .unwrap_or("")
                        .parse()
                        .map_err(|_| bad(ln + 1, format!("bad face index `{t}`")))?;
                    if i < 1 || i as usize > positions.len() {
                        return Err(bad(ln + 1, format!("face index {i} out of range")));
                    }
                    f.push((i - 1) as u32);
                }
                if f.len() < 3 {
                    return Err(bad(ln + 1, "a face needs 3 vertices".into()));
                }
                faces.entry(group.clone()).or_default().push(f);
            }
            _ => {}
        }
    }
    Ok(Obj { positions, faces })
}

/// Loads the MakeHuman body from `dir` with the chosen rig and its MPFB2 weights.
pub fn load(dir: &Path, rig_kind: MakeHumanRig) -> Result<Avatar> {
    let obj_path = dir.join("base.obj");
    let obj = parse_obj(&obj_path)?;
    let body = obj
        .faces
        .get("body")
        .ok_or_else(|| AvatarError::Malformed {
            path: obj_path.display().to_string(),
            what: "OBJ",
            why: "no group `body`".into(),
        })?;
    // Body vertices, renumbered densely in their original order.
    let mut remap = vec![u32::MAX; obj.positions.len()];
    let mut used: Vec<u32> = body.iter().flatten().copied().collect();
    used.sort_unstable();
    used.dedup();
    let positions: Vec<Vec3> = used
        .iter()
        .map(|&v| obj.positions[v as usize] * MAKEHUMAN_TO_METRES)
        .collect();
    for (k, &v) in used.iter().enumerate() {
        remap[v as usize] = k as u32;
    }
    let mut triangles = Vec::with_capacity(body.len() * 2);
    for f in body {
        for k in 1..f.len() - 1 {
            triangles.push([
                remap[f[0] as usize],
                remap[f[k] as usize],
                remap[f[k + 1] as usize],
            ]);
        }
    }
    let mut mesh = TriMesh {
        positions,
        triangles,
    };
    if super::measure::signed_volume(&mesh) < 0.0 {
        mesh.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    }
    // Joint cubes: mean of the vertices of each `joint-*` group, metres.
    let cube = |name: &str| -> Option<Vec3> {
        let f = obj.faces.get(name)?;
        let mut v: Vec<u32> = f.iter().flatten().copied().collect();
        v.sort_unstable();
        v.dedup();
        Some(
            v.iter().map(|&i| obj.positions[i as usize]).sum::<Vec3>() / v.len() as f32
                * MAKEHUMAN_TO_METRES,
        )
    };

    let stem = rig_kind.file_stem();
    let rig_path = dir.join(format!("rig.{stem}.json"));
    let rig_json = read_json(&rig_path)?;
    let bad_rig = |why: String| AvatarError::Malformed {
        path: rig_path.display().to_string(),
        what: "rig",
        why,
    };
    let obj_map = rig_json
        .as_object()
        .ok_or_else(|| bad_rig("not a JSON object".into()))?;
    let end = |bone: &str, v: &serde_json::Value, which: &str| -> Result<Vec3> {
        let e = &v[which];
        if let Some(p) = e["cube_name"].as_str().and_then(cube) {
            return Ok(p);
        }
        // Fallback: Blender's default position (Z up, metres) → Y up.
        let d = e["default_position"]
            .as_array()
            .ok_or_else(|| bad_rig(format!("bone `{bone}`: no {which} position")))?;
        let c: Vec<f32> = d
            .iter()
            .filter_map(|x| x.as_f64())
            .map(|x| x as f32)
            .collect();
        if c.len() != 3 {
            return Err(bad_rig(format!(
                "bone `{bone}`: {which} position is not 3 numbers"
            )));
        }
        Ok(Vec3::new(c[0], c[2], -c[1]))
    };
    let mut bones = Vec::new();
    for (name, v) in obj_map {
        let parent = v["parent"]
            .as_str()
            .filter(|p| !p.is_empty())
            .map(str::to_string);
        bones.push((
            name.clone(),
            parent,
            end(name, v, "head")?,
            end(name, v, "tail")?,
        ));
    }
    let table = match rig_kind {
        MakeHumanRig::CmuMb => &KINECT_TO_CMU_MB,
        MakeHumanRig::GameEngine => &KINECT_TO_GAME_ENGINE,
    };
    let rig = Rig::new(bones, table).map_err(bad_rig)?;
    if let Some(j) = table
        .iter()
        .enumerate()
        .find(|(j, n)| n.is_some() && rig.kinect[*j].is_none())
    {
        return Err(bad_rig(format!(
            "the mapping names bone `{}` which the rig lacks",
            j.1.unwrap()
        )));
    }

    let w_path = dir.join(format!("weights.{stem}.json"));
    let wj = read_json(&w_path)?;
    let bad_w = |why: String| AvatarError::Malformed {
        path: w_path.display().to_string(),
        what: "weights",
        why,
    };
    let groups = wj["weights"]
        .as_object()
        .ok_or_else(|| bad_w("no `weights` object".into()))?;
    let n = mesh.positions.len();
    let mut per_vertex: Vec<Vec<(u16, f32)>> = vec![Vec::new(); n];
    for (bone, list) in groups {
        let b = rig
            .bone(bone)
            .ok_or_else(|| bad_w(format!("bone `{bone}` is not in the rig")))?
            as u16;
        for pair in list
            .as_array()
            .ok_or_else(|| bad_w(format!("bone `{bone}`: not a list")))?
        {
            let (v, w) = (pair[0].as_u64(), pair[1].as_f64());
            let (Some(v), Some(w)) = (v, w) else {
                return Err(bad_w(format!(
                    "bone `{bone}`: entry {pair} is not [vertex, weight]"
                )));
            };
            if (v as usize) < remap.len()
                && remap[v as usize] != u32::MAX
                && w.is_finite()
                && w > 0.0
            {
                per_vertex[remap[v as usize] as usize].push((b, w as f32));
            }
        }
    }
    let root = rig.kinect[0].unwrap_or(0) as u16;
    let mut weights = SkinWeights::default();
    for inf in &mut per_vertex {
        weights.push_top4(inf, root);
    }
    let avatar = Avatar {
        mesh,
        rig,
        weights,
        measurements: None,
    };
    avatar.check()?;
    Ok(avatar)
}

fn read_json(path: &Path) -> Result<serde_json::Value> {
    let text = std::fs::read_to_string(path).map_err(|e| AvatarError::Io {
        path: path.display().to_string(),
        why: e.to_string(),
    })?;
    serde_json::from_str(&text).map_err(|e| AvatarError::Malformed {
        path: path.display().to_string(),
        what: "JSON",
        why: e.to_string(),
    })
}
