//! MCAP pose recordings: round trip and bad files.

use std::collections::BTreeMap;
use tryon::recording::{
    read_recording, write_recording, PoseReader, RecordingError, RecordingMeta,
};
use tryon::synth::{synthesize, Motion, SynthOptions};

fn walk_file(dir: &std::path::Path) -> (std::path::PathBuf, Vec<tryon::pose::PoseFrame>) {
    let frames = synthesize(
        Motion::Walk,
        1.0,
        30.0,
        &SynthOptions {
            noise: 0.01,
            dropouts: 0.05,
            seed: 3,
        },
    );
    let p = dir.join("walk.mcap");
    let meta = RecordingMeta {
        source: "test".into(),
        rate_hz: 30.0,
    };
    write_recording(&p, &frames, &meta).unwrap();
    (p, frames)
}

#[test]
fn a_recording_reads_back_frame_for_frame_with_its_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let (p, frames) = walk_file(dir.path());
    let (back, meta) = read_recording(&p).unwrap();
    assert_eq!(back, frames);
    assert_eq!(meta.source, "test");
    assert_eq!(meta.rate_hz, 30.0);
    let r = PoseReader::open(&p).unwrap();
    assert_eq!(r.announced_frames, Some(frames.len() as u64));
}

#[test]
fn the_file_is_chunked_and_zstd_compressed_with_both_topics_and_json_schemas() {
    let dir = tempfile::tempdir().unwrap();
    let (p, frames) = walk_file(dir.path());
    let bytes = std::fs::read(&p).unwrap();
    let s = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(!s.chunk_indexes.is_empty());
    assert!(s.chunk_indexes.iter().all(|c| c.compression == "zstd"));
    let mut topics: Vec<(String, String, String)> = s
        .channels
        .values()
        .map(|c| {
            let sc = c.schema.as_ref().unwrap();
            (c.topic.clone(), sc.name.clone(), sc.encoding.clone())
        })
        .collect();
    topics.sort();
    assert_eq!(
        topics,
        vec![
            (
                "/pose".into(),
                "tryon.PoseFrame".into(),
                "jsonschema".into()
            ),
            (
                "/tf".into(),
                "foxglove.FrameTransforms".into(),
                "jsonschema".into()
            ),
        ]
    );
    // The transforms message has one transform per joint.
    let msg = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .find(|m| m.channel.topic == "/tf")
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
    // The fixed transform from the Z-up root to the camera, then one per joint.
    assert_eq!(v["transforms"].as_array().unwrap().len(), 26);
    assert_eq!(v["transforms"][0]["parent_frame_id"], "ground");
    assert_eq!(v["transforms"][0]["child_frame_id"], "kinect_camera");
    assert_eq!(v["transforms"][1]["parent_frame_id"], "kinect_camera");
    let raw: usize = frames
        .iter()
        .map(|f| {
            tryon::recording::frame_to_record_json(f).len()
                + tryon::recording::frame_transforms_json(f).len()
        })
        .sum();
    assert!(
        bytes.len() < raw * 7 / 10,
        "compressed: {} of {raw} bytes",
        bytes.len()
    );
}

#[test]
fn a_truncated_file_is_rejected_with_its_name() {
    let dir = tempfile::tempdir().unwrap();
    let (p, _) = walk_file(dir.path());
    let bytes = std::fs::read(&p).unwrap();
    for cut in [bytes.len() / 2, bytes.len() - 3, 20] {
        let t = dir.path().join(format!("trunc{cut}.mcap"));
        std::fs::write(&t, &bytes[..cut]).unwrap();
        let e = PoseReader::open(&t).and_then(|r| r.read_all()).unwrap_err();
        assert!(matches!(e, RecordingError::Truncated { .. }), "{e}");
        assert!(e.to_string().contains(&format!("trunc{cut}.mcap")), "{e}");
    }
}

#[test]
fn a_corrupt_pose_chunk_is_rejected_not_panicked_on() {
    let dir = tempfile::tempdir().unwrap();
    let (p, _) = walk_file(dir.path());
    let bytes = std::fs::read(&p).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let pose_id = summary
        .channels
        .values()
        .find(|c| c.topic == "/pose")
        .unwrap()
        .id;
    let chunk = summary
        .chunk_indexes
        .iter()
        .find(|c| c.message_index_offsets.contains_key(&pose_id))
        .unwrap();
    let (start, len) = (
        chunk.chunk_start_offset as usize,
        chunk.chunk_length as usize,
    );
    // Flip bytes in the compressed payload (past the chunk header) at several places.
    for at in [start + len / 3, start + len / 2, start + len - 10] {
        let mut b = bytes.clone();
        b[at] ^= 0x5A;
        let c = dir.path().join("corrupt.mcap");
        std::fs::write(&c, &b).unwrap();
        match PoseReader::open(&c).and_then(|r| r.read_all()) {
            Ok(_) => panic!("flipped byte {at} went unnoticed"),
            Err(e) => {
                assert!(
                    matches!(e, RecordingError::CorruptChunk { .. }),
                    "byte {at}: {e}"
                );
                assert!(e.to_string().contains("corrupt.mcap"), "{e}");
            }
        }
    }
}

#[test]
fn a_file_with_an_unknown_schema_is_rejected_and_the_error_lists_what_it_has() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("other.mcap");
    let mut w =
        mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&p).unwrap())).unwrap();
    let s = w.add_schema("other.Thing", "jsonschema", b"{}").unwrap();
    let ch = w.add_channel(s, "/pose", "json", &BTreeMap::new()).unwrap();
    w.write_to_known_channel(
        &mcap::records::MessageHeader {
            channel_id: ch,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        },
        b"{}",
    )
    .unwrap();
    w.finish().unwrap();
    drop(w);
    let e = PoseReader::open(&p).err().unwrap();
    assert!(matches!(e, RecordingError::UnknownSchema { .. }), "{e}");
    let m = e.to_string();
    assert!(m.contains("other.mcap") && m.contains("other.Thing"), "{m}");
}

#[test]
fn a_file_that_is_not_mcap_or_missing_gives_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("text.mcap");
    std::fs::write(&p, "hello, this is not an MCAP file at all").unwrap();
    assert!(matches!(
        PoseReader::open(&p),
        Err(RecordingError::NotMcap { .. })
    ));
    let e = PoseReader::open(dir.path().join("nope.mcap"))
        .err()
        .unwrap();
    assert!(e.to_string().contains("nope.mcap"));
}
