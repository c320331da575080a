//! What a sim produced, as MCAP: the writer behind `--record-out FILE.mcap` of `tryon sim`
//! / `tryon demo`, and its reader behind `tryon render --replay FILE.mcap`.
//!
//! Channels (JSON encoding, jsonschema schemas the Foxglove app parses, zstd chunks; log
//! time = the sim's stream time in ns from the first step; docs/interchange.md):
//! * `/pose` (`tryon.PoseFrame`, the `recording` module's format): the poses the sim used;
//! * `/avatar/tf` (`foxglove.FrameTransforms`, official schema): the fixed transform from
//!   the Z-up root frame `ground` to the Y-up `world` (the avatar's feet on y = 0), then
//!   each avatar joint's world transform, parent frame `world`, rotation = the joint-frame
//!   rotation (rest → posed);
//! * `/garment` (`foxglove.SceneUpdate`, the official schema with `ModelPrimitive.data` a
//!   plain string): entity `garment` in frame `ground` with one `ModelPrimitive` whose
//!   `url` is a `data:` URL of a binary glTF of the garment (float32 positions in
//!   `world` coordinates, glTF's Y up, which the app turns Z up; 16-bit indices; the
//!   stress-map colour of each vertex as 8-bit RGBA, the area-unweighted mean of its
//!   triangles'). A scene update replaces an entity whole, so every frame carries the
//!   mesh: the glTF is the compact form (the official `TriangleListPrimitive` has float64
//!   points and colours, 378 KB of JSON for a 2K-vertex shirt);
//! * `/garment/strain` (`tryon.GarmentStrain`): the per-triangle (η1, η2) as base64
//!   float16 pairs stored byte plane by byte plane (they compress better so), so a replay
//!   draws the stress map of the live run: float16 rounds a strain by at most 0.05%, well
//!   under one step of the map's 8-bit colours. Float32 took 22 of the 58 KB per frame.
//!
//! Files written before this layout (`/garment` as a `TriangleListPrimitive`, strain as
//! arrays of pairs) are still read.
//!
//! Writing runs on a thread of its own ([`SimOutputWriter`]): the sim only copies the
//! step's output into a channel, serialisation and compression never delay the next step.
//! The file's `tryon.avatar` metadata record holds the avatar ([`AvatarDescriptor`]), so a
//! replay skins the same body.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc;

use glam::{Quat, Vec2, Vec3};

use crate::payload::{AvatarDescriptor, BodyPayload, PosePayload};
use crate::skeleton::{Joint, JOINT_COUNT};

pub const AVATAR_TF_TOPIC: &str = "/avatar/tf";
pub const GARMENT_TOPIC: &str = "/garment";
pub const STRAIN_TOPIC: &str = "/garment/strain";
pub const WORLD_FRAME: &str = "world";
/// The metadata record that names the avatar.
pub const AVATAR_METADATA: &str = "tryon.avatar";

/// Why a sim-output file could not be written or read. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum SimOutputError {
    #[error("{path}: cannot {op}")]
    Io {
        path: PathBuf,
        op: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: MCAP")]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("{path}: {what}")]
    Content { path: PathBuf, what: String },
    #[error("{path}: the recording thread {what}")]
    Thread { path: PathBuf, what: &'static str },
}

pub type Result<T> = std::result::Result<T, SimOutputError>;

/// What a recording needs to know of the garment and the avatar, once.
#[derive(Debug, Clone)]
pub struct SimOutputLayout {
    pub vertex_count: usize,
    pub triangles: Vec<[u32; 3]>,
    pub avatar: AvatarDescriptor,
}

/// One sim step to record.
pub struct Step {
    /// The sim's stream time from its first step, ns (the messages' log time).
    pub time_ns: u64,
    pub seq: u64,
    pub pose: PosePayload,
    pub body: BodyPayload,
    pub positions: Vec<Vec3>,
    pub strain: Vec<Vec2>,
}

impl Step {
    /// The step that produced `out` from `poses` (the newest is the step's pose).
    pub fn of(
        time_ns: u64,
        seq: u64,
        poses: &[PosePayload],
        out: &crate::process::StepOutput,
    ) -> Step {
        Step {
            time_ns,
            seq,
            pose: poses.last().copied().unwrap_or_default(),
            body: out.body,
            positions: out.positions.to_vec(),
            strain: out.strain.to_vec(),
        }
    }
}

/// The recording thread: steps go in through a bounded channel and never wait for the
/// disk; a step the thread cannot keep up with is dropped and counted.
pub struct SimOutputWriter {
    tx: Option<mpsc::SyncSender<Step>>,
    writer: Option<std::thread::JoinHandle<Result<u64>>>,
    path: PathBuf,
    /// Steps the writer could not keep up with (not recorded).
    pub dropped: u64,
}

impl SimOutputWriter {
    pub fn create(path: &Path, layout: SimOutputLayout) -> Result<Self> {
        let file = std::fs::File::create(path).map_err(|source| SimOutputError::Io {
            path: path.to_path_buf(),
            op: "create",
            source,
        })?;
        let (tx, rx) = mpsc::sync_channel::<Step>(64);
        let p = path.to_path_buf();
        let writer = std::thread::Builder::new()
            .name("record".into())
            .spawn(move || {
                // Off the sim's core: the file is written beside the step, not in its way.
                crate::process::realtime::pin(crate::process::realtime::Cores::Others);
                write_all(file, &p, &layout, rx)
            })
            .map_err(|source| SimOutputError::Io {
                path: path.to_path_buf(),
                op: "start the recording thread for",
                source,
            })?;
        Ok(Self {
            tx: Some(tx),
            writer: Some(writer),
            path: path.to_path_buf(),
            dropped: 0,
        })
    }

    /// Hands a step to the recording thread (dropped and counted when it is behind).
    pub fn push(&mut self, s: Step) {
        if let Some(tx) = &self.tx {
            if tx.try_send(s).is_err() {
                self.dropped += 1;
            }
        }
    }

    /// Flushes and closes the file; returns the steps written.
    pub fn finish(&mut self) -> Result<u64> {
        self.tx.take();
        match self.writer.take() {
            Some(w) => w.join().map_err(|_| SimOutputError::Thread {
                path: self.path.clone(),
                what: "panicked",
            })?,
            None => Ok(0),
        }
    }
}

impl Drop for SimOutputWriter {
    fn drop(&mut self) {
        if let Err(e) = self.finish() {
            eprintln!("record: {e}");
        }
    }
}

use super::foxglove;

fn strain_schema() -> serde_json::Value {
    serde_json::json!({"title": "tryon.GarmentStrain", "description": "Per-triangle principal strains of the garment, in /garment's triangle order", "type": "object", "properties": {
        "seq": {"type": "integer", "minimum": 0}, "limit": {"type": "number"},
        "triangles": {"type": "integer", "minimum": 0},
        "eta": {"type": "string", "contentEncoding": "base64", "description": "IEEE float16 little-endian pairs (eta1 stretch, eta2 compression), one per triangle, stored byte plane by byte plane: every value's low byte, then every high byte"}},
        "required": ["seq", "limit", "triangles", "eta"]})
}

/// The channels of a sim's output, in [`StepEncoder::encode`]'s order: topic, schema
/// name, JSON schema (what a file and the live Foxglove view carry).
pub fn channels() -> [(&'static str, &'static str, String); 4] {
    [
        (
            crate::recording::POSE_TOPIC,
            crate::recording::POSE_SCHEMA_NAME,
            crate::recording::pose_schema(),
        ),
        (
            AVATAR_TF_TOPIC,
            "foxglove.FrameTransforms",
            foxglove::FRAME_TRANSFORMS_SCHEMA.to_string(),
        ),
        (
            GARMENT_TOPIC,
            "foxglove.SceneUpdate",
            foxglove::scene_update_schema(),
        ),
        (
            STRAIN_TOPIC,
            "tryon.GarmentStrain",
            strain_schema().to_string(),
        ),
    ]
}

/// Turns a step into its four JSON messages ([`channels`]).
pub struct StepEncoder {
    triangles: Vec<[u32; 3]>,
    limit: f32,
    colors: Vec<[f32; 4]>,
}

impl StepEncoder {
    pub fn new(layout: &SimOutputLayout) -> Self {
        Self {
            triangles: layout.triangles.clone(),
            limit: layout.avatar.strain_limit[1],
            colors: vec![[0.0; 4]; layout.vertex_count],
        }
    }

    /// `/pose`, `/avatar/tf`, `/garment`, `/garment/strain` of `s`.
    pub fn encode(&mut self, s: &Step) -> [Vec<u8>; 4] {
        let frame = crate::drive::pose_frame_from_payload(&s.pose, s.seq, s.time_ns);
        let json = |v: serde_json::Value| serde_json::to_vec(&v).expect("plain JSON");
        let eta: Vec<u8> = s
            .strain
            .iter()
            .flat_map(|e| [e.x, e.y])
            .flat_map(|x| half::f16::from_f32(x).to_le_bytes())
            .collect();
        [
            crate::recording::frame_to_record_json(&frame),
            json(transforms_json(&s.body, s.time_ns)),
            json(scene_json(s, &self.triangles, self.limit, &mut self.colors)),
            json(serde_json::json!({
                "seq": s.seq, "limit": self.limit, "triangles": s.strain.len(),
                "eta": foxglove::base64_encode(&foxglove::byte_planes(&eta, 2)),
            })),
        ]
    }
}

fn write_all(
    file: std::fs::File,
    path: &Path,
    layout: &SimOutputLayout,
    rx: mpsc::Receiver<Step>,
) -> Result<u64> {
    let ctx = |source| SimOutputError::Mcap {
        path: path.to_path_buf(),
        source,
    };
    let json = |e: serde_json::Error| SimOutputError::Content {
        path: path.to_path_buf(),
        what: e.to_string(),
    };
    // Chunks of 4 MB: the triangle indices, the same in every frame's glTF, are
    // compressed once per chunk (about 30 frames of the 2K shirt).
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(4 << 20))
        .profile("")
        .create(std::io::BufWriter::new(file))
        .map_err(ctx)?;
    let a = &layout.avatar;
    let meta = BTreeMap::from([
        (
            "measurements".to_string(),
            serde_json::to_string(&a.measurements()).map_err(json)?,
        ),
        ("body_vertices".to_string(), a.body_vertices.to_string()),
        ("rest_pose".to_string(), a.rest_pose.to_string()),
        (
            "strain_limit".to_string(),
            serde_json::to_string(&a.strain_limit).map_err(json)?,
        ),
    ]);
    w.write_metadata(&mcap::records::Metadata {
        name: AVATAR_METADATA.into(),
        metadata: meta,
    })
    .map_err(ctx)?;
    let none = BTreeMap::new();
    let mut ch = Vec::new();
    for (topic, name, schema) in channels() {
        let s = w
            .add_schema(name, "jsonschema", schema.as_bytes())
            .map_err(ctx)?;
        ch.push(w.add_channel(s, topic, "json", &none).map_err(ctx)?);
    }
    let mut n = 0u64;
    let mut enc = StepEncoder::new(layout);
    for s in rx {
        for (c, data) in ch.iter().zip(enc.encode(&s)) {
            let header = mcap::records::MessageHeader {
                channel_id: *c,
                sequence: s.seq as u32,
                log_time: s.time_ns,
                publish_time: s.time_ns,
            };
            w.write_to_known_channel(&header, &data).map_err(ctx)?;
        }
        n += 1;
    }
    w.finish().map_err(ctx)?;
    Ok(n)
}

fn transforms_json(b: &BodyPayload, ns: u64) -> serde_json::Value {
    let t: Vec<serde_json::Value> =
        std::iter::once(foxglove::root_transform_json(ns, WORLD_FRAME, 0.0))
            .chain(Joint::ALL.iter().map(|&j| {
                let (p, q) = (b.position(j.index()), b.rotation(j.index()));
                foxglove::transform_json(ns, WORLD_FRAME, j.name(), p, q)
            }))
            .collect();
    serde_json::json!({ "transforms": t })
}

fn scene_json(
    s: &Step,
    triangles: &[[u32; 3]],
    limit: f32,
    colors: &mut [[f32; 4]],
) -> serde_json::Value {
    colors.iter_mut().for_each(|c| *c = [0.0; 4]);
    for (t, e) in triangles.iter().zip(&s.strain) {
        let c = crate::stress_map::stress_color(e.x, e.y, limit);
        for &i in t {
            let d = &mut colors[i as usize];
            d[0] += c[0];
            d[1] += c[1];
            d[2] += c[2];
            d[3] += 1.0;
        }
    }
    let rgba: Vec<[u8; 4]> = colors
        .iter()
        .map(|c| {
            let k = c[3].max(1.0);
            let b = |x: f32| (x / k * 255.0).round().clamp(0.0, 255.0) as u8;
            [b(c[0]), b(c[1]), b(c[2]), 255]
        })
        .collect();
    let glb = foxglove::mesh_glb(&s.positions, triangles, &rgba);
    // The glTF is Y up, which the app turns Z up itself: the entity sits in the Z-up root.
    let mut e = foxglove::scene_entity(s.time_ns, foxglove::ROOT_FRAME, "garment");
    e["models"] = serde_json::json!([foxglove::glb_model(&glb)]);
    serde_json::json!({"deletions": [], "entities": [e]})
}

/// One recorded step read back.
#[derive(Debug, Clone, Default)]
pub struct RecordedStep {
    pub time_ns: u64,
    pub joints: Option<([Vec3; JOINT_COUNT], [Quat; JOINT_COUNT])>,
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    pub eta: Vec<[f32; 2]>,
    pub limit: f32,
}

fn num(v: &serde_json::Value) -> f32 {
    v.as_f64().unwrap_or(f64::NAN) as f32
}

/// Reads every step of a `--record-out` file (grouped by log time).
pub fn read_steps(path: &Path) -> Result<Vec<RecordedStep>> {
    let bytes = std::fs::read(path).map_err(|source| SimOutputError::Io {
        path: path.to_path_buf(),
        op: "read",
        source,
    })?;
    let mcap_err = |source| SimOutputError::Mcap {
        path: path.to_path_buf(),
        source,
    };
    let mut steps: BTreeMap<u64, RecordedStep> = BTreeMap::new();
    for (i, m) in mcap::MessageStream::new(&bytes)
        .map_err(mcap_err)?
        .enumerate()
    {
        let m = m.map_err(mcap_err)?;
        let bad = |what: &str| SimOutputError::Content {
            path: path.to_path_buf(),
            what: format!("{} message {i}: {what}", m.channel.topic),
        };
        let topic = m.channel.topic.as_str();
        if ![AVATAR_TF_TOPIC, GARMENT_TOPIC, STRAIN_TOPIC].contains(&topic) {
            continue;
        }
        let v: serde_json::Value =
            serde_json::from_slice(&m.data).map_err(|e| bad(&e.to_string()))?;
        let s = steps.entry(m.log_time).or_default();
        s.time_ns = m.log_time;
        match topic {
            AVATAR_TF_TOPIC => {
                let mut p = [Vec3::ZERO; JOINT_COUNT];
                let mut q = [Quat::IDENTITY; JOINT_COUNT];
                let list = v["transforms"]
                    .as_array()
                    .ok_or_else(|| bad("no transforms"))?;
                for t in list {
                    let name = t["child_frame_id"].as_str().unwrap_or("");
                    if name == WORLD_FRAME {
                        continue; // the fixed transform from the Z-up root
                    }
                    let Some(j) = Joint::ALL.iter().find(|j| j.name() == name) else {
                        return Err(bad(&format!("unknown joint frame `{name}`")));
                    };
                    let (tr, r) = (&t["translation"], &t["rotation"]);
                    p[j.index()] = Vec3::new(num(&tr["x"]), num(&tr["y"]), num(&tr["z"]));
                    q[j.index()] =
                        Quat::from_xyzw(num(&r["x"]), num(&r["y"]), num(&r["z"]), num(&r["w"]));
                }
                s.joints = Some((p, q));
            }
            GARMENT_TOPIC if v["entities"][0]["models"][0].is_object() => {
                let glb = foxglove::model_glb(&v["entities"][0]["models"][0])
                    .map_err(|e| bad(&format!("garment model: {e}")))?;
                (s.positions, s.triangles) = foxglove::read_mesh_glb(&glb)
                    .map_err(|e| bad(&format!("garment model: {e}")))?;
            }
            GARMENT_TOPIC => {
                // Files before the glTF model: a TriangleListPrimitive.
                let tri = &v["entities"][0]["triangles"][0];
                let pts = tri["points"].as_array().ok_or_else(|| bad("no points"))?;
                s.positions = pts
                    .iter()
                    .map(|p| Vec3::new(num(&p["x"]), num(&p["y"]), num(&p["z"])))
                    .collect();
                let idx: Vec<u32> = tri["indices"]
                    .as_array()
                    .ok_or_else(|| bad("no indices"))?
                    .iter()
                    .map(|i| i.as_u64().unwrap_or(u64::MAX).min(u32::MAX as u64) as u32)
                    .collect();
                if !idx.len().is_multiple_of(3)
                    || idx.iter().any(|&i| i as usize >= s.positions.len())
                {
                    return Err(bad("triangle indices out of range"));
                }
                s.triangles = idx.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
            }
            _ if v["eta"].is_string() => {
                s.limit = v["limit"].as_f64().unwrap_or(0.1) as f32;
                let b = foxglove::base64_decode(v["eta"].as_str().unwrap_or(""))
                    .map_err(|e| bad(&e))?;
                let b = foxglove::from_byte_planes(&b, 2);
                if !b.len().is_multiple_of(4) {
                    return Err(bad("eta is not float16 pairs"));
                }
                let f = |c: &[u8]| half::f16::from_le_bytes([c[0], c[1]]).to_f32();
                s.eta = b.chunks(4).map(|c| [f(&c[..2]), f(&c[2..])]).collect();
            }
            _ => {
                s.limit = v["limit"].as_f64().unwrap_or(0.1) as f32;
                s.eta = v["eta"]
                    .as_array()
                    .ok_or_else(|| bad("no eta"))?
                    .iter()
                    .map(|e| [num(&e[0]), num(&e[1])])
                    .collect();
            }
        }
    }
    let steps: Vec<RecordedStep> = steps
        .into_values()
        .filter(|s| !s.positions.is_empty())
        .collect();
    let content = |what: String| SimOutputError::Content {
        path: path.to_path_buf(),
        what,
    };
    if steps.is_empty() {
        return Err(content(format!(
            "no `{GARMENT_TOPIC}` frames (is it a file written by --record-out?)"
        )));
    }
    for s in &steps {
        if s.positions.iter().any(|p| !p.is_finite()) {
            return Err(content(format!(
                "garment at t = {} ns is not finite",
                s.time_ns
            )));
        }
    }
    Ok(steps)
}

/// The avatar a file's `tryon.avatar` metadata names (`None` in a file without it).
pub fn read_avatar(path: &Path) -> Result<Option<AvatarDescriptor>> {
    let bytes = std::fs::read(path).map_err(|source| SimOutputError::Io {
        path: path.to_path_buf(),
        op: "read",
        source,
    })?;
    let bad = |what: String| SimOutputError::Content {
        path: path.to_path_buf(),
        what: format!("{AVATAR_METADATA} metadata: {what}"),
    };
    let summary = mcap::Summary::read(&bytes).map_err(|source| SimOutputError::Mcap {
        path: path.to_path_buf(),
        source,
    })?;
    let Some(summary) = summary else {
        return Ok(None);
    };
    for idx in summary.metadata_indexes.iter() {
        if idx.name != AVATAR_METADATA {
            continue;
        }
        let m = mcap::read::metadata(&bytes, idx).map_err(|source| SimOutputError::Mcap {
            path: path.to_path_buf(),
            source,
        })?;
        let get = |k: &str| m.metadata.get(k).ok_or_else(|| bad(format!("no `{k}`")));
        let measurements: crate::measurements::Measurements =
            serde_json::from_str(get("measurements")?).map_err(|e| bad(e.to_string()))?;
        let body_vertices: usize = get("body_vertices")?
            .parse()
            .map_err(|e| bad(format!("body_vertices: {e}")))?;
        let rest_pose: u32 = get("rest_pose")?
            .parse()
            .map_err(|e| bad(format!("rest_pose: {e}")))?;
        let strain_limit: [f32; 2] =
            serde_json::from_str(get("strain_limit")?).map_err(|e| bad(e.to_string()))?;
        let mut d = AvatarDescriptor::new(
            &measurements,
            body_vertices,
            crate::measurements::RestPose::A,
            strain_limit,
        );
        d.rest_pose = rest_pose.min(2);
        measurements.validate().map_err(|e| bad(e.to_string()))?;
        return Ok(Some(d));
    }
    Ok(None)
}
