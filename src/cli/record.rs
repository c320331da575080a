//! `--record-out FILE.mcap` of `tryon sim` / `tryon demo`, and its reader for
//! `tryon render --replay FILE.mcap`.
//!
//! Channels (JSON encoding, jsonschema schemas, zstd chunks; log time = the sim's stream
//! time in ns from the first step):
//! * `/pose` (`tryon.PoseFrame`, the `recording` module's format): the poses the sim used;
//! * `/avatar/tf` (`foxglove.FrameTransforms`): each avatar joint's world transform,
//!   parent frame `world`, rotation = the joint-frame rotation (rest → posed);
//! * `/garment` (`foxglove.SceneUpdate`): entity `garment` with one triangle list: the
//!   vertex positions, the triangle indices and a colour per vertex (the stress-map colour
//!   of its triangles, area-unweighted mean), for Foxglove's 3D panel;
//! * `/garment/strain` (`tryon.GarmentStrain`): the exact per-triangle (η1, η2), so a
//!   replay draws the same stress map as the live run.
//!
//! Writing runs on a thread of its own: the sim only copies the step's output into a
//! channel, serialisation and compression never delay the next step.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc;

use anyhow::{bail, Context};
use glam::{Quat, Vec2, Vec3};

use crate::avatar::lbs::Skinner;
use crate::measurements::Measurements;
use crate::payload::{BodyPayload, PosePayload};
use crate::process::{GarmentLayout, SimStages, StepOutput};
use crate::render::{FrameSource, GarmentData, GarmentShading, MeshData, RenderFrame};
use crate::skeleton::{Joint, JOINT_COUNT};

pub const AVATAR_TF_TOPIC: &str = "/avatar/tf";
pub const GARMENT_TOPIC: &str = "/garment";
pub const STRAIN_TOPIC: &str = "/garment/strain";
pub const WORLD_FRAME: &str = "world";

struct Step {
    time_ns: u64,
    seq: u64,
    pose: PosePayload,
    body: BodyPayload,
    positions: Vec<Vec3>,
    strain: Vec<Vec2>,
}

/// Wraps the sim stages and records every step they produce.
pub struct RecordingStages<S: SimStages> {
    pub inner: S,
    tx: Option<mpsc::SyncSender<Step>>,
    writer: Option<std::thread::JoinHandle<anyhow::Result<u64>>>,
    clock_ns: u64,
    seq: u64,
    /// Steps the writer could not keep up with (not recorded).
    pub dropped: u64,
}

impl<S: SimStages> RecordingStages<S> {
    pub fn create(inner: S, path: &Path, strain_limit: f32) -> anyhow::Result<Self> {
        let layout = inner.layout();
        let file =
            std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
        let (tx, rx) = mpsc::sync_channel::<Step>(64);
        let p = path.to_path_buf();
        let writer = std::thread::Builder::new()
            .name("record".into())
            .spawn(move || {
                // Off the sim's core: the file is written beside the step, not in its way.
                crate::process::realtime::pin(crate::process::realtime::Cores::Others);
                write_all(file, &p, &layout, strain_limit, rx)
            })?;
        Ok(Self {
            inner,
            tx: Some(tx),
            writer: Some(writer),
            clock_ns: 0,
            seq: 0,
            dropped: 0,
        })
    }

    /// Flushes and closes the file; returns the steps written.
    pub fn finish(&mut self) -> anyhow::Result<u64> {
        self.tx.take();
        match self.writer.take() {
            Some(w) => w
                .join()
                .map_err(|_| anyhow::anyhow!("the recording thread panicked"))?,
            None => Ok(0),
        }
    }
}

impl<S: SimStages> Drop for RecordingStages<S> {
    fn drop(&mut self) {
        if let Err(e) = self.finish() {
            eprintln!("record: {e:#}");
        }
    }
}

impl<S: SimStages> SimStages for RecordingStages<S> {
    fn layout(&self) -> GarmentLayout {
        self.inner.layout()
    }

    fn stage_ms(&self) -> Vec<(String, f64)> {
        self.inner.stage_ms()
    }

    fn step(&mut self, pose: &PosePayload, dt: f32) -> StepOutput<'_> {
        if self.seq > 0 {
            self.clock_ns += (dt.max(0.0) as f64 * 1e9) as u64;
        }
        let (time_ns, seq) = (self.clock_ns, self.seq);
        self.seq += 1;
        let out = self.inner.step(pose, dt);
        if let Some(tx) = &self.tx {
            let s = Step {
                time_ns,
                seq,
                pose: *pose,
                body: out.body,
                positions: out.positions.to_vec(),
                strain: out.strain.to_vec(),
            };
            if tx.try_send(s).is_err() {
                self.dropped += 1;
            }
        }
        out
    }
}

fn time_json(ns: u64) -> serde_json::Value {
    serde_json::json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn schemas() -> [(&'static str, serde_json::Value); 3] {
    let vec3 = serde_json::json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}});
    let quat = serde_json::json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}});
    let time = serde_json::json!({"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}});
    let color = serde_json::json!({"type": "object", "properties": {"r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"}, "a": {"type": "number"}}});
    let pose = serde_json::json!({"type": "object", "properties": {"position": vec3, "orientation": quat}});
    [
        (
            "foxglove.FrameTransforms",
            serde_json::json!({"title": "foxglove.FrameTransforms", "type": "object", "properties": {
                "transforms": {"type": "array", "items": {"title": "foxglove.FrameTransform", "type": "object", "properties": {
                    "timestamp": time, "parent_frame_id": {"type": "string"}, "child_frame_id": {"type": "string"},
                    "translation": vec3, "rotation": quat}}}}}),
        ),
        (
            "foxglove.SceneUpdate",
            serde_json::json!({"title": "foxglove.SceneUpdate", "type": "object", "properties": {
                "deletions": {"type": "array"},
                "entities": {"type": "array", "items": {"title": "foxglove.SceneEntity", "type": "object", "properties": {
                    "timestamp": time, "frame_id": {"type": "string"}, "id": {"type": "string"},
                    "lifetime": time, "frame_locked": {"type": "boolean"},
                    "triangles": {"type": "array", "items": {"title": "foxglove.TriangleListPrimitive", "type": "object", "properties": {
                        "pose": pose, "points": {"type": "array", "items": vec3}, "color": color,
                        "colors": {"type": "array", "items": color}, "indices": {"type": "array", "items": {"type": "integer"}}}}}}}}}}),
        ),
        (
            "tryon.GarmentStrain",
            serde_json::json!({"title": "tryon.GarmentStrain", "description": "Per-triangle principal strains (eta1 stretch, eta2 compression) of the garment, in /garment's triangle order", "type": "object", "properties": {
                "seq": {"type": "integer"}, "limit": {"type": "number"},
                "eta": {"type": "array", "items": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}}}}),
        ),
    ]
}

fn write_all(
    file: std::fs::File,
    path: &Path,
    layout: &GarmentLayout,
    limit: f32,
    rx: mpsc::Receiver<Step>,
) -> anyhow::Result<u64> {
    let ctx = || format!("writing {}", path.display());
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .create(std::io::BufWriter::new(file))
        .with_context(ctx)?;
    let none = BTreeMap::new();
    let [tf_s, scene_s, strain_s] = schemas();
    let pose_schema = w
        .add_schema(
            crate::recording::POSE_SCHEMA_NAME,
            "jsonschema",
            br#"{"title":"tryon.PoseFrame","type":"object"}"#,
        )
        .with_context(ctx)?;
    let pose_ch = w
        .add_channel(pose_schema, crate::recording::POSE_TOPIC, "json", &none)
        .with_context(ctx)?;
    let mut ch = Vec::new();
    for (topic, (name, schema)) in [AVATAR_TF_TOPIC, GARMENT_TOPIC, STRAIN_TOPIC]
        .into_iter()
        .zip([tf_s, scene_s, strain_s])
    {
        let s = w
            .add_schema(name, "jsonschema", schema.to_string().as_bytes())
            .with_context(ctx)?;
        ch.push(w.add_channel(s, topic, "json", &none).with_context(ctx)?);
    }
    let indices: Vec<u32> = layout.triangles.iter().flatten().copied().collect();
    let mut n = 0u64;
    let mut colors = vec![[0.0f32; 4]; layout.vertex_count];
    for s in rx {
        let frame = crate::drive::pose_frame_from_payload(&s.pose, s.seq, s.time_ns);
        let msgs: [(u16, Vec<u8>); 4] = [
            (pose_ch, crate::recording::frame_to_json(&frame)),
            (
                ch[0],
                serde_json::to_vec(&transforms_json(&s.body, s.time_ns))?,
            ),
            (
                ch[1],
                serde_json::to_vec(&scene_json(&s, &indices, layout, limit, &mut colors))?,
            ),
            (
                ch[2],
                serde_json::to_vec(&serde_json::json!({
                    "seq": s.seq, "limit": limit,
                    "eta": s.strain.iter().map(|e| [e.x, e.y]).collect::<Vec<_>>(),
                }))?,
            ),
        ];
        for (c, data) in msgs {
            let header = mcap::records::MessageHeader {
                channel_id: c,
                sequence: s.seq as u32,
                log_time: s.time_ns,
                publish_time: s.time_ns,
            };
            w.write_to_known_channel(&header, &data).with_context(ctx)?;
        }
        n += 1;
    }
    w.finish().with_context(ctx)?;
    Ok(n)
}

fn transforms_json(b: &BodyPayload, ns: u64) -> serde_json::Value {
    let t: Vec<serde_json::Value> = Joint::ALL
        .iter()
        .map(|&j| {
            let p = b.position(j.index());
            let q = b.rotation(j.index());
            serde_json::json!({
                "timestamp": time_json(ns), "parent_frame_id": WORLD_FRAME,
                "child_frame_id": j.name(),
                "translation": {"x": p.x, "y": p.y, "z": p.z},
                "rotation": {"x": q.x, "y": q.y, "z": q.z, "w": q.w},
            })
        })
        .collect();
    serde_json::json!({ "transforms": t })
}

fn scene_json(
    s: &Step,
    indices: &[u32],
    layout: &GarmentLayout,
    limit: f32,
    colors: &mut [[f32; 4]],
) -> serde_json::Value {
    colors.iter_mut().for_each(|c| *c = [0.0; 4]);
    for (t, e) in layout.triangles.iter().zip(&s.strain) {
        let c = crate::stress_map::stress_color(e.x, e.y, limit);
        for &i in t {
            let d = &mut colors[i as usize];
            d[0] += c[0];
            d[1] += c[1];
            d[2] += c[2];
            d[3] += 1.0;
        }
    }
    let points: Vec<serde_json::Value> = s
        .positions
        .iter()
        .map(|p| serde_json::json!({"x": p.x, "y": p.y, "z": p.z}))
        .collect();
    let cols: Vec<serde_json::Value> = colors
        .iter()
        .map(|c| {
            let k = c[3].max(1.0);
            serde_json::json!({"r": c[0] / k, "g": c[1] / k, "b": c[2] / k, "a": 1.0})
        })
        .collect();
    serde_json::json!({
        "deletions": [],
        "entities": [{
            "timestamp": time_json(s.time_ns), "frame_id": WORLD_FRAME, "id": "garment",
            "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": false,
            "triangles": [{
                "pose": {"position": {"x": 0, "y": 0, "z": 0}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}},
                "points": points, "color": {"r": 0.8, "g": 0.8, "b": 0.8, "a": 1.0},
                "colors": cols, "indices": indices,
            }],
        }],
    })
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
pub fn read_steps(path: &Path) -> anyhow::Result<Vec<RecordedStep>> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let mut steps: BTreeMap<u64, RecordedStep> = BTreeMap::new();
    for (i, m) in mcap::MessageStream::new(&bytes)
        .with_context(|| format!("{}: not an MCAP file", path.display()))?
        .enumerate()
    {
        let m = m.with_context(|| format!("{}: message {i}", path.display()))?;
        let bad = |what: &str| {
            anyhow::anyhow!(
                "{}: {} message {i}: {what}",
                path.display(),
                m.channel.topic
            )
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
            GARMENT_TOPIC => {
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
    if steps.is_empty() {
        bail!(
            "{}: no `{GARMENT_TOPIC}` frames (is it a file written by --record-out?)",
            path.display()
        );
    }
    for s in &steps {
        if s.positions.iter().any(|p| !p.is_finite()) {
            bail!(
                "{}: garment at t = {} ns is not finite",
                path.display(),
                s.time_ns
            );
        }
    }
    Ok(steps)
}

/// `tryon render --replay FILE.mcap`: the recorded steps as frames, the avatar skinned
/// from the recorded joint transforms.
pub struct ReplayFrames {
    steps: Vec<RecordedStep>,
    next: usize,
    skinner: Skinner,
    pub path: PathBuf,
}

impl ReplayFrames {
    pub fn open(path: &Path, m: &Measurements) -> anyhow::Result<Self> {
        let steps = read_steps(path)?;
        let avatar =
            crate::avatar::body::build_parametric(m, crate::measurements::RestPose::A, 6000)?;
        Ok(Self {
            steps,
            next: 0,
            skinner: Skinner::new(&avatar)?,
            path: path.to_path_buf(),
        })
    }

    pub fn len(&self) -> usize {
        self.steps.len()
    }

    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }
}

impl FrameSource for ReplayFrames {
    fn next_frame(&mut self) -> anyhow::Result<Option<RenderFrame>> {
        let Some(s) = self.steps.get(self.next) else {
            return Ok(None);
        };
        let k = self.next;
        self.next += 1;
        let body = s.joints.map(|(p, q)| {
            let pose = crate::avatar::lbs::JointPose {
                world_positions: p,
                world_rotations: q,
            };
            self.skinner.skin_kinect(&pose);
            MeshData {
                positions: self.skinner.positions.clone(),
                normals: self.skinner.normals.clone(),
                triangles: self.skinner.triangles().to_vec(),
            }
        });
        let shading = if s.eta.len() == s.triangles.len() {
            GarmentShading::Strain {
                eta: s.eta.clone(),
                limit: s.limit,
            }
        } else {
            GarmentShading::Fabric([0.55, 0.6, 0.7])
        };
        Ok(Some(RenderFrame {
            body,
            garment: Some(GarmentData {
                positions: s.positions.clone(),
                triangles: s.triangles.clone(),
                shading,
            }),
            skeleton: s.joints.map(|(p, _)| p),
            overlay: format!(
                "REPLAY {}  FRAME {k}  T {:.2} S",
                self.path
                    .file_name()
                    .map(|f| f.to_string_lossy().to_uppercase())
                    .unwrap_or_default(),
                s.time_ns as f64 * 1e-9
            ),
            acknowledgment: None,
            captured_unix_ns: None,
        }))
    }

    fn rewind(&mut self) {
        self.next = 0;
    }
}
