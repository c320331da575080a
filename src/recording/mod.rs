//! Pose recordings as MCAP files (crate `mcap`), chunked and zstd-compressed.
//!
//! Topics (both `json` message encoding with `jsonschema` schemas that the Foxglove app
//! parses; docs/interchange.md):
//! - [`POSE_TOPIC`] `/pose`, schema [`POSE_SCHEMA_NAME`] `tryon.PoseFrame`: one message per
//!   frame, `{"seq", "timestamp_ns", "body_id", "joints": [25 × {"name", "state",
//!   "position": {"x","y","z"}, "orientation"?: {"x","y","z","w"}}]}` in Kinect v2 joint
//!   order, camera space, metres, states as Kinect's numbers (0 not tracked, 1 inferred,
//!   2 tracked). A non-finite coordinate is left out and read back as NaN (the cleaner
//!   deals with it); a joint without orientation has none. Files written before this
//!   format (arrays per field, `[x,y,z,w] | null`) are still read.
//! - [`TRANSFORMS_TOPIC`] `/tf`, schema `foxglove.FrameTransforms` (official): the fixed
//!   transform from the Z-up [`foxglove::ROOT_FRAME`] to `kinect_camera` (the floor 1 m
//!   below the sensor, as the synthetic motions stand), then per joint a transform from
//!   the parent joint's frame (root: `kinect_camera`) to the joint's frame; a joint's
//!   frame is at its position, rotated by its orientation (identity when it has none).
//!
//! Message log/publish time = the frame's `timestamp_ns`. The reader accepts only the pose
//! schema it knows and reports truncated files and corrupt chunks as [`RecordingError`]s that name
//! the file; it never panics. The UDP datagrams keep the compact array form
//! ([`frame_to_json`]).

use crate::pose::{PoseFrame, TrackingState};
use crate::skeleton::{Joint, JOINT_COUNT, JOINT_NAMES};
use glam::{Quat, Vec3};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub const POSE_TOPIC: &str = "/pose";
pub const POSE_SCHEMA_NAME: &str = "tryon.PoseFrame";
pub const TRANSFORMS_TOPIC: &str = "/tf";
pub const TRANSFORMS_SCHEMA_NAME: &str = "foxglove.FrameTransforms";
/// Frame id of the camera (parent of the root joint's frame).
pub const CAMERA_FRAME: &str = "kinect_camera";

/// What went wrong reading or writing a recording. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error("{path}: cannot {op}")]
    Io {
        path: PathBuf,
        op: &'static str,
        source: std::io::Error,
    },
    #[error("{path}: not an MCAP file (bad magic bytes)")]
    NotMcap { path: PathBuf },
    #[error("{path}: truncated MCAP file ({what})")]
    Truncated { path: PathBuf, what: String },
    #[error("{path}: corrupt chunk: {what}")]
    CorruptChunk { path: PathBuf, what: String },
    #[error("{path}: corrupt MCAP record: {what}")]
    Corrupt { path: PathBuf, what: String },
    #[error("{path}: no `{POSE_TOPIC}` channel with schema `{POSE_SCHEMA_NAME}` (found: {found})")]
    UnknownSchema { path: PathBuf, found: String },
    #[error("{path}: pose message {index} (seq {seq}): {what}")]
    BadFrame {
        path: PathBuf,
        index: usize,
        seq: u64,
        what: String,
    },
    #[error("{path}: frame {index} (seq {seq}), joint {joint}: non-finite orientation {value}: not written (the JSON would hold null, which no reader takes back)")]
    NonFinite {
        path: PathBuf,
        index: usize,
        seq: u64,
        joint: &'static str,
        value: String,
    },
    #[error("{path}: cannot write MCAP")]
    Write {
        path: PathBuf,
        source: mcap::McapError,
    },
}

pub type Result<T> = std::result::Result<T, RecordingError>;

/// Free-form facts about a recording, stored as MCAP metadata record `tryon`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordingMeta {
    /// Where the frames came from (e.g. `synth walk seed 1`, `kinect-csv Ges01.csv`).
    pub source: String,
    /// Nominal frame rate, Hz (0 = unknown).
    pub rate_hz: f32,
}

mod pose_json;
pub use pose_json::{frame_from_json, frame_from_record_json, frame_to_json, frame_to_record_json};

pub mod foxglove;
pub mod inspect;
#[cfg(feature = "foxglove-ws")]
pub mod live;
#[cfg(feature = "foxglove-ws")]
pub mod live_view;
pub mod sim_output;

/// The recording the built-in scenes and the demo move with (a synthetic walk, 4 s).
pub fn default_recording() -> PathBuf {
    recording("walk.mcap")
}

/// The walk `tryon bench latency` replays: 10 s, nine whole strides, so looping it has no
/// seam (the 4 s walk ends mid-stride: a pose jump at every loop).
pub fn seamless_walk() -> PathBuf {
    recording("walk-10s.mcap")
}

/// The checked-in recording of a built-in synthetic motion (`walk`, `turn`, `arm-swing`,
/// `squat`, `cross-arms`, `t-pose`): `recordings/NAME.mcap` (`recordings/regenerate.sh`).
pub fn builtin_recording(name: &str) -> PathBuf {
    recording(&format!("{name}.mcap"))
}

/// `recordings/NAME` from the working directory, else from the crate root.
fn recording(name: &str) -> PathBuf {
    let here = Path::new("recordings").join(name);
    if here.is_file() {
        return here;
    }
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("recordings")
        .join(name)
}

/// A fast path for the array form of `/pose` (UDP datagrams, older recordings), ~3×
/// quicker than serde: it accepts only well-formed messages of exactly this shape and
/// returns `None` for anything else, which then goes through serde_json (and its error
/// messages).
mod fast;

/// The JSON schema of [`POSE_TOPIC`] in a recording (module docs).
pub fn pose_schema() -> String {
    let num = |d: &str| serde_json::json!({"type": "number", "description": d});
    serde_json::json!({
        "title": POSE_SCHEMA_NAME,
        "description": "Kinect v2 skeleton frame: 25 joints in SDK order, camera space (metres, Y up, Z away from the sensor)",
        "type": "object",
        "properties": {
            "seq": {"type": "integer", "minimum": 0},
            "timestamp_ns": {"type": "integer", "minimum": 0},
            "body_id": {"type": "integer", "minimum": 0},
            "joints": {
                "description": format!("In order: {}", JOINT_NAMES.join(", ")),
                "type": "array", "minItems": 25, "maxItems": 25,
                "items": {
                    "type": "object",
                    "properties": {
                        "name": {"type": "string"},
                        "state": {"type": "integer", "minimum": 0, "maximum": 2, "description": "0 not tracked, 1 inferred, 2 tracked (Kinect TrackingState)"},
                        "position": {
                            "type": "object",
                            "description": "metres; a coordinate that was not finite is left out",
                            "properties": {"x": num("m"), "y": num("m"), "z": num("m")}
                        },
                        "orientation": {
                            "type": "object",
                            "description": "absolute orientation of the bone ending at the joint; absent when none",
                            "properties": {"x": num(""), "y": num(""), "z": num(""), "w": num("")},
                            "required": ["x", "y", "z", "w"]
                        }
                    },
                    "required": ["state", "position"]
                }
            }
        },
        "required": ["seq", "timestamp_ns", "body_id", "joints"]
    })
    .to_string()
}

/// The `foxglove.FrameTransforms` message of a frame (module docs).
pub fn frame_transforms_json(f: &PoseFrame) -> Vec<u8> {
    let sane = |v: Vec3| if v.is_finite() { v } else { Vec3::ZERO };
    let rot = |j: Joint| {
        f.joint(j)
            .orientation
            .filter(|q| q.is_finite() && q.length_squared() > 1e-6)
            .map(|q| q.normalize())
            .unwrap_or(Quat::IDENTITY)
    };
    let sec = f.timestamp_ns / 1_000_000_000;
    let nsec = f.timestamp_ns % 1_000_000_000;
    let root =
        foxglove::root_transform_json(f.timestamp_ns, CAMERA_FRAME, crate::synth::CAMERA_OFFSET.y);
    let transforms: Vec<serde_json::Value> = std::iter::once(root)
        .chain(Joint::ALL.iter().map(|&j| {
            let p = sane(f.joint(j).position);
            let (parent, pp, pq) = match j.parent() {
                Some(pj) => (pj.name(), sane(f.joint(pj).position), rot(pj)),
                None => (CAMERA_FRAME, Vec3::ZERO, Quat::IDENTITY),
            };
            let t = pq.inverse() * (p - pp);
            let r = pq.inverse() * rot(j);
            serde_json::json!({
                "timestamp": {"sec": sec, "nsec": nsec},
                "parent_frame_id": parent,
                "child_frame_id": j.name(),
                "translation": {"x": t.x, "y": t.y, "z": t.z},
                "rotation": {"x": r.x, "y": r.y, "z": r.z, "w": r.w},
            })
        }))
        .collect();
    serde_json::to_vec(&serde_json::json!({ "transforms": transforms }))
        .expect("serialising plain numbers cannot fail")
}

/// Writes `frames` to `path` (both topics, zstd chunks, metadata `tryon`). A non-finite
/// orientation is refused before the file is created (a non-finite position is written
/// as `null`, the format's "no value", and read back as NaN).
pub fn write_recording(path: &Path, frames: &[PoseFrame], meta: &RecordingMeta) -> Result<()> {
    for (index, f) in frames.iter().enumerate() {
        for (j, s) in f.joints.iter().enumerate() {
            if let Some(q) = s.orientation.filter(|q| !q.is_finite()) {
                return Err(RecordingError::NonFinite {
                    path: path.to_owned(),
                    index,
                    seq: f.seq,
                    joint: JOINT_NAMES[j],
                    value: format!("[{}, {}, {}, {}]", q.x, q.y, q.z, q.w),
                });
            }
        }
    }
    let io = |op, source| RecordingError::Io {
        path: path.to_owned(),
        op,
        source,
    };
    let we = |source| RecordingError::Write {
        path: path.to_owned(),
        source,
    };
    let file = std::fs::File::create(path).map_err(|e| io("create", e))?;
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .create(std::io::BufWriter::new(file))
        .map_err(we)?;
    let pose_schema = w
        .add_schema(POSE_SCHEMA_NAME, "jsonschema", pose_schema().as_bytes())
        .map_err(we)?;
    let tf_schema = w
        .add_schema(
            TRANSFORMS_SCHEMA_NAME,
            "jsonschema",
            foxglove::FRAME_TRANSFORMS_SCHEMA.as_bytes(),
        )
        .map_err(we)?;
    let none = BTreeMap::new();
    let pose_ch = w
        .add_channel(pose_schema, POSE_TOPIC, "json", &none)
        .map_err(we)?;
    let tf_ch = w
        .add_channel(tf_schema, TRANSFORMS_TOPIC, "json", &none)
        .map_err(we)?;
    // Pose messages first, then transforms, in chunks of their own: a reader of poses
    // decompresses only the pose chunks (the transforms are 2.5× larger).
    for (ch, encode) in [
        (pose_ch, frame_to_record_json as fn(&PoseFrame) -> Vec<u8>),
        (tf_ch, frame_transforms_json),
    ] {
        for (i, f) in frames.iter().enumerate() {
            let header = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: i as u32,
                log_time: f.timestamp_ns,
                publish_time: f.timestamp_ns,
            };
            w.write_to_known_channel(&header, &encode(f)).map_err(we)?;
        }
        w.flush().map_err(we)?;
    }
    let mut md = BTreeMap::new();
    md.insert("source".to_string(), meta.source.clone());
    md.insert("rate_hz".to_string(), meta.rate_hz.to_string());
    w.write_metadata(&mcap::records::Metadata {
        name: "tryon".into(),
        metadata: md,
    })
    .map_err(we)?;
    w.finish().map_err(we)?;
    let inner = w.into_inner();
    inner
        .into_inner()
        .map_err(|e| io("flush", e.into_error()))?
        .sync_all()
        .map_err(|e| io("sync", e))?;
    Ok(())
}

/// The largest uncompressed chunk read (bytes); the writer's chunks are under 1 MB.
pub const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// An opened, validated pose recording (the whole file in memory).
pub struct PoseReader {
    path: PathBuf,
    bytes: Vec<u8>,
    meta: RecordingMeta,
    pose_channel: u16,
    /// The channel's messages are the array form of files written before the Foxglove
    /// shape ([`frame_to_json`]), not [`frame_to_record_json`]'s.
    arrays: bool,
    /// Chunks holding pose messages, in file order.
    pose_chunks: Vec<mcap::records::ChunkIndex>,
    /// Every chunk the summary lists ([`PoseReader::verify_chunks`]).
    all_chunks: Vec<mcap::records::ChunkIndex>,
    /// Number of pose messages the summary announces (None without statistics).
    pub announced_frames: Option<u64>,
}

impl PoseReader {
    /// Opens `path`, checks that it is a complete MCAP with the pose schema.
    pub fn open(path: impl AsRef<Path>) -> Result<PoseReader> {
        let path = path.as_ref().to_owned();
        let bytes = std::fs::read(&path).map_err(|source| RecordingError::Io {
            path: path.clone(),
            op: "read",
            source,
        })?;
        Self::from_bytes(path, bytes)
    }

    /// As [`open`](Self::open) on bytes already in memory; `path` names them in errors.
    pub fn from_bytes(path: PathBuf, bytes: Vec<u8>) -> Result<PoseReader> {
        if bytes.len() < 8 || &bytes[..8] != mcap::MAGIC {
            return Err(RecordingError::NotMcap { path });
        }
        if !bytes.ends_with(mcap::MAGIC) {
            return Err(RecordingError::Truncated {
                path,
                what: format!(
                    "{} bytes, no end magic: the file was cut short",
                    bytes.len()
                ),
            });
        }
        let summary = mcap::Summary::read(&bytes)
            .map_err(|e| classify(&path, e))?
            .ok_or_else(|| RecordingError::Truncated {
                path: path.clone(),
                what: "no summary section".into(),
            })?;
        let found: Vec<String> = summary
            .channels
            .values()
            .map(|c| {
                format!(
                    "{} ({})",
                    c.topic,
                    c.schema
                        .as_ref()
                        .map(|s| s.name.as_str())
                        .unwrap_or("no schema")
                )
            })
            .collect();
        let pose = summary.channels.values().find(|c| {
            c.topic == POSE_TOPIC
                && c.message_encoding == "json"
                && c.schema
                    .as_ref()
                    .is_some_and(|s| s.name == POSE_SCHEMA_NAME && s.encoding == "jsonschema")
        });
        let Some(pose) = pose else {
            return Err(RecordingError::UnknownSchema {
                path,
                found: if found.is_empty() {
                    "no channels".into()
                } else {
                    found.join(", ")
                },
            });
        };
        let pose_channel = pose.id;
        // The schema says which message form: the current one has `joints`.
        let arrays = pose.schema.as_ref().is_some_and(|s| {
            serde_json::from_slice::<serde_json::Value>(&s.data)
                .ok()
                .is_some_and(|v| v["properties"].get("joints").is_none())
        });
        let announced_frames = summary
            .stats
            .as_ref()
            .and_then(|s| s.channel_message_counts.get(&pose_channel).copied());
        let mut meta = RecordingMeta::default();
        for idx in &summary.metadata_indexes {
            if idx.name == "tryon" {
                if let Ok(md) = mcap::read::metadata(&bytes, idx) {
                    meta.source = md.metadata.get("source").cloned().unwrap_or_default();
                    meta.rate_hz = md
                        .metadata
                        .get("rate_hz")
                        .and_then(|s| s.parse().ok())
                        .unwrap_or(0.0);
                }
            }
        }
        let mut pose_chunks: Vec<mcap::records::ChunkIndex> = summary
            .chunk_indexes
            .iter()
            .filter(|c| c.message_index_offsets.contains_key(&pose_channel))
            .cloned()
            .collect();
        pose_chunks.sort_by_key(|c| c.chunk_start_offset);
        if pose_chunks.is_empty() && announced_frames.unwrap_or(0) > 0 {
            return Err(RecordingError::Corrupt {
                path,
                what: "pose messages announced but no chunk index lists them (unindexed MCAP)"
                    .into(),
            });
        }
        Ok(PoseReader {
            path,
            bytes,
            meta,
            pose_channel,
            arrays,
            pose_chunks,
            all_chunks: summary.chunk_indexes.clone(),
            announced_frames,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn meta(&self) -> &RecordingMeta {
        &self.meta
    }

    /// Pose frames in file order; an error ends the iteration.
    pub fn frames(&self) -> impl Iterator<Item = Result<PoseFrame>> + '_ {
        let mut chunks = self.pose_chunks.iter();
        let mut current: std::vec::IntoIter<Result<PoseFrame>> = Vec::new().into_iter();
        let mut index = 0usize;
        let mut failed = false;
        std::iter::from_fn(move || loop {
            if failed {
                return None;
            }
            if let Some(r) = current.next() {
                failed = r.is_err();
                return Some(r);
            }
            let c = chunks.next()?;
            current = match self.decode_chunk(c, &mut index) {
                Ok(v) => v.into_iter(),
                Err(e) => vec![Err(e)].into_iter(),
            };
        })
    }

    /// Decompresses and CRC-checks every chunk the summary lists, pose messages or not
    /// (the reader of poses skips the others); returns how many. `inspect` runs it, so a
    /// corrupt byte anywhere in the file's chunks is reported.
    pub fn verify_chunks(&self) -> Result<usize> {
        for idx in &self.all_chunks {
            let mut none = 0;
            self.read_chunk(idx, &mut none, false)?;
        }
        Ok(self.all_chunks.len())
    }

    /// Decompresses one chunk (CRC-checked) and decodes its pose messages.
    fn decode_chunk(
        &self,
        idx: &mcap::records::ChunkIndex,
        index: &mut usize,
    ) -> Result<Vec<Result<PoseFrame>>> {
        self.read_chunk(idx, index, true)
    }

    /// Decompresses one chunk, checks its CRC and record framing, and decodes its pose
    /// messages when `decode` is set.
    fn read_chunk(
        &self,
        idx: &mcap::records::ChunkIndex,
        index: &mut usize,
        decode: bool,
    ) -> Result<Vec<Result<PoseFrame>>> {
        let corrupt = |what: String| RecordingError::CorruptChunk {
            path: self.path.clone(),
            what: format!("chunk at byte {}: {what}", idx.chunk_start_offset),
        };
        let start = idx.chunk_start_offset as usize;
        let end = start.saturating_add(idx.chunk_length as usize);
        if end > self.bytes.len() || start + 9 > end || self.bytes[start] != 0x06 {
            return Err(corrupt(
                "the summary's chunk index points outside any chunk".into(),
            ));
        }
        let (header, data) = match mcap::parse_record(0x06, &self.bytes[start + 9..end])
            .map_err(|e| corrupt(e.to_string()))?
        {
            mcap::records::Record::Chunk { header, data } => (header, data),
            _ => return Err(corrupt("not a chunk record".into())),
        };
        // The header's size sizes the decompression buffer (zstd here, lz4 in mcap): a
        // corrupt one must not abort the process on a huge allocation.
        if header.uncompressed_size > MAX_CHUNK_BYTES {
            return Err(corrupt(format!(
                "header says {} bytes uncompressed, at most {MAX_CHUNK_BYTES} are read",
                header.uncompressed_size
            )));
        }
        let owned;
        let plain: &[u8] = match header.compression.as_str() {
            "" => &data,
            "zstd" => {
                owned = zstd::bulk::decompress(&data, header.uncompressed_size as usize)
                    .map_err(|e| corrupt(format!("zstd: {e}")))?;
                &owned
            }
            other => {
                // Other codecs (lz4): mcap's own chunk reader, without the CRC check.
                let recs = mcap::read::ChunkReader::new(header.clone(), &data)
                    .map_err(|e| corrupt(e.to_string()))?;
                let mut out = Vec::new();
                for r in recs {
                    match r.map_err(|e| corrupt(format!("{other}: {e}")))? {
                        mcap::records::Record::Message { header: h, data }
                            if decode && h.channel_id == self.pose_channel =>
                        {
                            out.push(self.decode(&data, h.sequence, index));
                        }
                        _ => {}
                    }
                }
                return Ok(out);
            }
        };
        if plain.len() as u64 != header.uncompressed_size {
            return Err(corrupt(format!(
                "{} bytes after decompression, header says {}",
                plain.len(),
                header.uncompressed_size
            )));
        }
        if header.uncompressed_crc != 0 {
            let crc = crc32fast::hash(plain);
            if crc != header.uncompressed_crc {
                return Err(corrupt(format!(
                    "CRC {crc:08X}, header says {:08X}",
                    header.uncompressed_crc
                )));
            }
        }
        // Records: opcode u8, length u64 LE, body. A message body: channel u16,
        // sequence u32, log_time u64, publish_time u64, then the data.
        let mut out = Vec::new();
        let mut at = 0usize;
        while at < plain.len() {
            let Some(h) = plain.get(at..at + 9) else {
                return Err(corrupt(format!("record header cut at byte {at}")));
            };
            let len = u64::from_le_bytes(h[1..9].try_into().expect("8 bytes")) as usize;
            let body = plain
                .get(at + 9..(at + 9).saturating_add(len))
                .ok_or_else(|| corrupt(format!("record at byte {at} runs past the chunk")))?;
            if h[0] == 0x05 {
                if body.len() < 22 {
                    return Err(corrupt(format!("message record at byte {at} is too short")));
                }
                let ch = u16::from_le_bytes([body[0], body[1]]);
                if decode && ch == self.pose_channel {
                    let seq = u32::from_le_bytes(body[2..6].try_into().expect("4 bytes"));
                    out.push(self.decode(&body[22..], seq, index));
                }
            }
            at += 9 + len;
        }
        Ok(out)
    }

    fn decode(&self, data: &[u8], sequence: u32, index: &mut usize) -> Result<PoseFrame> {
        let i = *index;
        *index += 1;
        let parsed = if self.arrays {
            frame_from_json(data)
        } else {
            frame_from_record_json(data)
        };
        parsed.map_err(|what| RecordingError::BadFrame {
            path: self.path.clone(),
            index: i,
            seq: sequence as u64,
            what,
        })
    }

    /// All frames, or the first error.
    pub fn read_all(&self) -> Result<Vec<PoseFrame>> {
        self.frames().collect()
    }
}

/// Reads a whole recording.
pub fn read_recording(path: impl AsRef<Path>) -> Result<(Vec<PoseFrame>, RecordingMeta)> {
    let r = PoseReader::open(path)?;
    let frames = r.read_all()?;
    Ok((frames, r.meta.clone()))
}

fn classify(path: &Path, e: mcap::McapError) -> RecordingError {
    use mcap::McapError as M;
    let path = path.to_owned();
    let what = e.to_string();
    match e {
        M::UnexpectedEof | M::BadFooter => RecordingError::Truncated { path, what },
        M::BadMagic => RecordingError::NotMcap { path },
        M::BadChunkCrc { .. }
        | M::DecompressionError(_)
        | M::UnexpectedEoc
        | M::BadChunkLength { .. }
        | M::ChunkTooLarge(_)
        | M::UnsupportedCompression(_) => RecordingError::CorruptChunk { path, what },
        M::Io(io) => RecordingError::CorruptChunk {
            path,
            what: format!("decompression failed: {io}"),
        },
        _ => RecordingError::Corrupt { path, what },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fast_json_path_agrees_with_serde_and_declines_what_it_does_not_know() {
        let frames = crate::synth::synthesize(
            crate::synth::Motion::Walk,
            1.0,
            30.0,
            &crate::synth::SynthOptions {
                noise: 0.01,
                dropouts: 0.1,
                seed: 5,
            },
        );
        for f in &frames {
            let j = frame_to_json(f);
            let fast = fast::parse(&j).expect("fast path takes our own messages");
            let w: pose_json::WireFrame = serde_json::from_slice(&j).unwrap();
            assert_eq!(serde_json::to_vec(&w).unwrap(), j);
            assert_eq!(&fast, f);
        }
        let j = String::from_utf8(frame_to_json(&frames[0])).unwrap();
        let pretty =
            serde_json::to_string_pretty(&serde_json::from_str::<serde_json::Value>(&j).unwrap())
                .unwrap();
        assert_eq!(fast::parse(pretty.as_bytes()), Some(frames[0]));
        assert!(fast::parse(j.replace("\"seq\"", "\"sek\"").as_bytes()).is_none());
        assert!(fast::parse(&j.as_bytes()[..j.len() - 1]).is_none());
        assert!(fast::parse(format!("{j}x").as_bytes()).is_none());
    }

    #[test]
    fn a_frame_with_nan_survives_json_as_nan_and_a_bad_state_is_named() {
        let mut f = PoseFrame::default();
        f.joints[3].position = Vec3::new(f32::NAN, 1.0, 2.0);
        f.joints[4].orientation = Some(Quat::from_xyzw(0.0, 0.0, 0.0, 1.0));
        let back = frame_from_json(&frame_to_json(&f)).unwrap();
        assert!(back.joints[3].position.x.is_nan());
        assert_eq!(back.joints[3].position.y, 1.0);
        assert_eq!(back.joints[4].orientation, Some(Quat::IDENTITY));
        let bad = String::from_utf8(frame_to_json(&f))
            .unwrap()
            .replace("\"states\":[0,", "\"states\":[7,");
        let e = frame_from_json(bad.as_bytes()).unwrap_err();
        assert!(e.contains("SpineBase"), "{e}");
        let e = frame_from_json(b"{\"seq\": 1}").unwrap_err();
        assert!(e.contains("missing field"), "{e}");
    }
}
