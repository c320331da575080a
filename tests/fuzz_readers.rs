//! Fuzzed readers (issue 30): every reader and validator is fed mutations of a seed
//! corpus that the project's own writers made (`tests/fuzz-seeds/TARGET/`), and plain
//! random bytes. None may panic; what one accepts must keep its promises (finite where
//! the format says so, in range, and written back by tryon's writers into a file that
//! reads back).
//!
//! In CI each target runs a fixed number of cases from a fixed seed (a smoke run of a few
//! seconds). `.ci/fuzz` runs each for a number of seconds instead
//! (`TRYON_FUZZ_SECONDS`, random seeds) and prints how many cases each target ran. The
//! corpus is rewritten by `cargo test --test fuzz_readers -- --ignored write_the_seed_corpus`.

mod bvh_text;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

use tryon::pose::{PoseFrame, TrackingState};
use tryon::recording::{write_recording, RecordingMeta};

// ---------------------------------------------------------------------------------------
// Mutations

/// Tokens that broke readers before, or sit at a boundary.
const TOKENS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e30",
    "-1e30",
    "3e38",
    "0",
    "-0",
    "-1",
    "-3",
    "1.5",
    "12.5",
    "18446744073709551615",
    "99999999999999999999999",
    "",
    "{",
    "}",
    "ROOT Hips",
    "JOINT X",
    "End Site",
    "MOTION",
    "Frame Time: 10000",
    "Frames: 99999999",
    "CHANNELS 3 Xrotation Yrotation Zrotation",
    ",",
    "verts 0",
    "f 1 2 3",
    "f 0 -1 99999",
    "v 0 0 0",
    "[solver]",
    "gravity = [0.0, -1e30, 0.0]",
    "substeps = 4294967295",
    "\"",
    "=",
    "\n",
    "null",
    "[",
    "]",
];

#[derive(Clone, Debug)]
enum Mutation {
    Flip(u32, u8),
    Set(u32, u8),
    Insert(u32, usize),
    Delete(u32, u16),
    /// The k-th whitespace- or comma-separated token replaced by a [`TOKENS`] entry.
    Token(u32, usize),
    DuplicateLine(u32),
    DeleteLine(u32),
    Truncate(u32),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let t = 0..TOKENS.len();
    prop_oneof![
        (any::<u32>(), 0u8..8).prop_map(|(p, b)| Mutation::Flip(p, b)),
        (any::<u32>(), any::<u8>()).prop_map(|(p, b)| Mutation::Set(p, b)),
        (any::<u32>(), t.clone()).prop_map(|(p, k)| Mutation::Insert(p, k)),
        (any::<u32>(), 1u16..64).prop_map(|(p, n)| Mutation::Delete(p, n)),
        (any::<u32>(), t).prop_map(|(p, k)| Mutation::Token(p, k)),
        any::<u32>().prop_map(Mutation::DuplicateLine),
        any::<u32>().prop_map(Mutation::DeleteLine),
        any::<u32>().prop_map(Mutation::Truncate),
    ]
}

fn apply(mut b: Vec<u8>, ms: &[Mutation]) -> Vec<u8> {
    let at = |p: u32, len: usize| if len == 0 { 0 } else { p as usize % len };
    for m in ms {
        let n = b.len();
        match *m {
            Mutation::Flip(p, bit) if n > 0 => b[at(p, n)] ^= 1 << bit,
            Mutation::Set(p, v) if n > 0 => b[at(p, n)] = v,
            Mutation::Insert(p, k) => {
                let i = at(p, n + 1);
                b.splice(i..i, TOKENS[k].bytes());
            }
            Mutation::Delete(p, len) if n > 0 => {
                let i = at(p, n);
                b.drain(i..(i + len as usize).min(n));
            }
            Mutation::Token(p, k) => {
                let sep = |c: &u8| c.is_ascii_whitespace() || *c == b',';
                let starts: Vec<usize> = (0..n)
                    .filter(|&i| !sep(&b[i]) && (i == 0 || sep(&b[i - 1])))
                    .collect();
                if let Some(&s) = starts.get(at(p, starts.len())) {
                    let e = (s..n).find(|&i| sep(&b[i])).unwrap_or(n);
                    b.splice(s..e, TOKENS[k].bytes());
                }
            }
            Mutation::DuplicateLine(p) | Mutation::DeleteLine(p) => {
                let starts: Vec<usize> = std::iter::once(0)
                    .chain((0..n).filter(|&i| b[i] == b'\n').map(|i| i + 1))
                    .filter(|&i| i < n)
                    .collect();
                if let Some(&s) = starts.get(at(p, starts.len())) {
                    let e = (s..n).find(|&i| b[i] == b'\n').map_or(n, |i| i + 1);
                    if matches!(m, Mutation::DeleteLine(_)) {
                        b.drain(s..e);
                    } else {
                        let line = b[s..e].to_vec();
                        b.splice(s..s, line);
                    }
                }
            }
            Mutation::Truncate(p) => b.truncate(at(p, n + 1)),
            _ => {}
        }
    }
    b
}

/// A seed mutated 0..8 times, or (one case in eight) random bytes.
fn input(seeds: Vec<Vec<u8>>) -> impl Strategy<Value = Vec<u8>> {
    let n = seeds.len();
    prop_oneof![
        7 => (0..n, proptest::collection::vec(mutation(), 0..8))
            .prop_map(move |(i, ms)| apply(seeds[i].clone(), &ms)),
        1 => proptest::collection::vec(any::<u8>(), 0..600),
    ]
}

// ---------------------------------------------------------------------------------------
// Running

/// How long a target runs: `TRYON_FUZZ_SECONDS` each (random seeds), else
/// `TRYON_FUZZ_CASES` cases (default [`SMOKE_CASES`]) from a fixed seed.
const SMOKE_CASES: u32 = 512;

fn fuzz<S: Strategy>(target: &str, strategy: S, check: impl Fn(S::Value) -> Result<(), String>)
where
    S::Value: std::fmt::Debug,
{
    let seconds: Option<f64> = std::env::var("TRYON_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok());
    let cases = std::env::var("TRYON_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(SMOKE_CASES);
    let config = Config {
        cases: if seconds.is_some() { 256 } else { cases },
        failure_persistence: None,
        // A failing input is reported as found: shrinking a mutated 10 KB file runs long.
        max_shrink_iters: 64,
        ..Config::default()
    };
    let t0 = Instant::now();
    let deadline = seconds.map(|s| t0 + Duration::from_secs_f64(s));
    let mut ran = 0u64;
    loop {
        // A runner counts its successes across runs: a fresh one (fresh random seed when
        // timed) per round of `cases`.
        let mut runner = match seconds {
            Some(_) => TestRunner::new(config.clone()),
            None => TestRunner::new_with_rng(
                config.clone(),
                TestRng::deterministic_rng(RngAlgorithm::ChaCha),
            ),
        };
        let r = runner.run(&strategy, |v| check(v).map_err(TestCaseError::fail));
        if let Err(e) = r {
            panic!("fuzz target {target}: {e}");
        }
        ran += config.cases as u64;
        if deadline.is_none_or(|d| Instant::now() >= d) {
            break;
        }
    }
    // The fuzz script collects these lines (cargo test shows them with --nocapture).
    println!(
        "fuzz {target}: {ran} cases in {:.1} s, no crash",
        t0.elapsed().as_secs_f64()
    );
}

fn seeds_dir(target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz-seeds")
        .join(target)
}

/// The seed files of `target`: (file name, bytes). A name starting `refused-` is one of
/// issue 30's cases, which the reader must refuse; the others it must read.
fn seed_files(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = seeds_dir(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let v: Vec<(String, Vec<u8>)> = files
        .iter()
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(p).unwrap())
        })
        .collect();
    assert!(!v.is_empty(), "no seeds in {}", dir.display());
    v
}

fn seeds(target: &str) -> Vec<Vec<u8>> {
    seed_files(target).into_iter().map(|(_, b)| b).collect()
}

/// Writes `bytes` as `name` in a fresh temporary folder (the readers take paths).
fn as_file(bytes: &[u8], name: &str) -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join(name);
    std::fs::write(&p, bytes).unwrap();
    (d, p)
}

fn ensure(ok: bool, what: impl FnOnce() -> String) -> Result<(), String> {
    if ok {
        Ok(())
    } else {
        Err(what())
    }
}

/// What an importer hands on must be finite where the format promises it, and tryon's
/// writer must take it into a recording that reads back frame for frame.
fn check_imported(imp: &tryon::import::Imported, dir: &Path) -> Result<(), String> {
    ensure(!imp.frames.is_empty(), || "no frames".into())?;
    ensure(imp.frames.len() <= tryon::import::MAX_FRAMES, || {
        "too many frames".into()
    })?;
    ensure(imp.rate_hz.is_finite(), || format!("rate {}", imp.rate_hz))?;
    ensure(imp.frames.iter().any(|f| f.unusable().is_none()), || {
        "no usable frame accepted".into()
    })?;
    for f in &imp.frames {
        for s in &f.joints {
            ensure(
                s.state == TrackingState::NotTracked || s.position.is_finite(),
                || format!("a tracked joint at {}", s.position),
            )?;
            ensure(s.orientation.is_none_or(|q| q.is_finite()), || {
                format!("orientation {:?}", s.orientation)
            })?;
        }
    }
    let out = dir.join("back.mcap");
    write_recording(&out, &imp.frames, &RecordingMeta::default())
        .map_err(|e| format!("the writer refused what the importer accepted: {e}"))?;
    let (back, _) = tryon::recording::read_recording(&out)
        .map_err(|e| format!("written, not read back: {e}"))?;
    ensure(back.len() == imp.frames.len(), || "frames lost".into())
}

// ---------------------------------------------------------------------------------------
// Targets

#[test]
fn fuzz_the_mcap_pose_reader_and_inspect() {
    fuzz("mcap", input(seeds("mcap")), |b| {
        let r = match tryon::recording::PoseReader::from_bytes("fuzz.mcap".into(), b) {
            Ok(r) => r,
            Err(_) => return Ok(()),
        };
        let _ = r.verify_chunks();
        if let Ok(frames) = r.read_all() {
            let i = tryon::recording::inspect::inspect_frames(Path::new("f"), "", &frames);
            ensure(i.frames == frames.len(), || "inspect miscounted".into())?;
        }
        Ok(())
    });
}

#[test]
fn fuzz_the_pose_json_message_and_udp_datagram_parser() {
    fuzz("pose-json", input(seeds("pose-json")), |b| {
        if let Ok(f) = tryon::recording::frame_from_json(&b) {
            let again = tryon::recording::frame_from_json(&tryon::recording::frame_to_json(&f))
                .map_err(|e| format!("a parsed frame does not round-trip: {e}"))?;
            ensure(again.seq == f.seq, || "seq changed".into())?;
        }
        Ok(())
    });
}

#[test]
fn fuzz_the_kinect_csv_importer() {
    fuzz("kinect-csv", input(seeds("kinect-csv")), |b| {
        let (d, p) = as_file(&b, "f.csv");
        match tryon::import::kinect_csv::import(&p) {
            Ok(imp) => check_imported(&imp, d.path()),
            Err(_) => Ok(()),
        }
    });
}

#[test]
fn fuzz_the_keraal_importer() {
    fuzz("keraal", input(seeds("keraal")), |b| {
        let (d, p) = as_file(&b, "f.txt");
        match tryon::import::keraal::import(&p, 30.0) {
            Ok(imp) => check_imported(&imp, d.path()),
            Err(_) => Ok(()),
        }
    });
}

#[test]
fn fuzz_the_bvh_importer() {
    fuzz("bvh", input(seeds("bvh")), |b| {
        let (d, p) = as_file(&b, "f.bvh");
        match tryon::import::bvh::import(&p, 30.0, None) {
            Ok(imp) => check_imported(&imp, d.path()),
            Err(_) => Ok(()),
        }
    });
}

#[test]
fn fuzz_the_obj_reader_and_the_body_mesh_reader() {
    fuzz("obj", input(seeds("obj")), |b| {
        let (_d, p) = as_file(&b, "f.obj");
        if let Ok(o) = tryon::garment::obj::read_obj(&p) {
            ensure(o.positions.iter().all(|v| v.is_finite()), || {
                "non-finite vertex".into()
            })?;
            ensure(
                o.faces
                    .iter()
                    .flatten()
                    .all(|c| (c.0 as usize) < o.positions.len()),
                || "a face corner past the vertices".into(),
            )?;
        }
        if let Ok(m) = tryon::garment::obj::read_body_mesh(&p) {
            ensure(
                m.triangles
                    .iter()
                    .flatten()
                    .all(|&i| (i as usize) < m.positions.len()),
                || "a body triangle past the vertices".into(),
            )?;
        }
        Ok(())
    });
}

#[test]
fn fuzz_the_mhclo_reader() {
    fuzz("mhclo", input(seeds("mhclo")), |b| {
        let (_d, p) = as_file(&b, "f.mhclo");
        if let Ok((bind, _)) = tryon::garment::mhclo::read_mhclo(&p) {
            ensure(
                bind.iter()
                    .all(|b| b.weights.iter().all(|w| w.is_finite()) && b.offset.is_finite()),
                || "non-finite binding".into(),
            )?;
        }
        Ok(())
    });
}

#[test]
fn fuzz_the_glb_avatar_reader() {
    fuzz("glb", input(seeds("glb")), |b| {
        let (_d, p) = as_file(&b, "f.glb");
        if let Ok(a) = tryon::avatar::io::load(&p) {
            a.check()
                .map_err(|e| format!("loaded an avatar that fails its check: {e}"))?;
        }
        Ok(())
    });
}

#[test]
fn fuzz_the_scene_toml_reader() {
    fuzz("scene", input(seeds("scene")), |b| {
        let (_d, p) = as_file(&b, "f.toml");
        if let Ok(s) = tryon::scene::Scene::from_file(&p) {
            s.validate()
                .map_err(|e| format!("accepted, then invalid: {e}"))?;
            let _ = s.measurements();
            let _ = s.motion();
            let _ = s.load_options();
            let _ = s.legwear();
        }
        Ok(())
    });
}

#[test]
fn fuzz_the_measurements_flag_parser() {
    fuzz("measurements", input(seeds("measurements")), |b| {
        let text = String::from_utf8_lossy(&b);
        if let Ok(m) = tryon::measurements::Measurements::parse(&text) {
            m.validate()
                .map_err(|e| format!("parsed, then invalid: {e}"))?;
        }
        Ok(())
    });
}

/// A header that passes the magic and version checks most of the time.
fn header() -> impl Strategy<Value = tryon::payload::FrameHeader> {
    (
        prop_oneof![9 => Just(true), 1 => Just(false)],
        any::<u64>(),
        0u32..4,
        0u32..8,
        any::<u32>(),
        any::<u32>(),
        any::<u64>(),
        any::<u32>(),
    )
        .prop_map(|(good, seq, flags, bodies, v, t, topo, elements)| {
            let mut h = tryon::payload::FrameHeader::default();
            if !good {
                h.magic ^= elements;
                h.layout_version = elements;
            }
            h.sequence = seq;
            h.flags = flags;
            h.body_count = bodies;
            h.vertex_count = v % 4096;
            h.triangle_count = t % 4096;
            h.topology_id = topo;
            h.element_count = elements % 16;
            h
        })
}

fn some_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -3.0f32..3.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(1e30f32),
        1 => Just(0.0f32),
        1 => any::<f32>(),
    ]
}

#[test]
fn fuzz_the_ipc_payload_validation() {
    use tryon::payload::{self as validate, BodyPayload, PosePayload};
    let pose = (
        any::<u64>(),
        proptest::collection::vec(some_f32(), 25 * 7),
        proptest::collection::vec(0u8..4, 50),
    )
        .prop_map(|(id, v, t)| {
            let mut p = PosePayload {
                body_id: id,
                ..PosePayload::default()
            };
            for j in 0..25 {
                p.positions[j] = [v[7 * j], v[7 * j + 1], v[7 * j + 2]];
                p.orientations[j] = [v[7 * j + 3], v[7 * j + 4], v[7 * j + 5], v[7 * j + 6]];
                p.tracking[j] = t[j];
                p.orientation_valid[j] = t[25 + j] % 3;
            }
            p
        });
    let case = (
        header(),
        proptest::collection::vec(pose, 0..3),
        proptest::collection::vec(some_f32(), 0..64),
        proptest::collection::vec(any::<u32>(), 0..64),
        0usize..16,
        0usize..16,
    );
    fuzz("payload", case, |(mut h, poses, floats, words, v, t)| {
        h.element_count = match h.element_count % 4 {
            0 => poses.len() as u32,
            _ => h.element_count,
        };
        if validate::validate_pose(&h, &poses).is_ok() {
            for p in &poses {
                ensure(
                    p.positions.as_flattened().iter().all(|x| x.is_finite()),
                    || "a pose with a non-finite position passed".into(),
                )?;
            }
        }
        let bodies: Vec<BodyPayload> = poses
            .iter()
            .map(|p| BodyPayload {
                world_positions: p.positions,
                world_rotations: p.orientations,
                ..BodyPayload::default()
            })
            .collect();
        let _ = validate::validate_body(&h, &bodies);
        let _ = validate::validate_step_started(&h, &words);
        let topo = words.first().copied().unwrap_or(0) as u64;
        if validate::validate_garment(&h, &floats, v, t, topo).is_ok() && !h.is_end_of_stream() {
            ensure(floats.iter().all(|x| x.is_finite()), || {
                "a non-finite garment passed".into()
            })?;
        }
        let mut h2 = h;
        h2.element_count = words.len() as u32;
        if let Ok((_, tris)) = validate::validate_topology(&h2, &words) {
            ensure(tris.iter().flatten().all(|&i| i < h2.vertex_count), || {
                "a triangle past the vertices passed".into()
            })?;
        }
        Ok(())
    });
}

// ---------------------------------------------------------------------------------------
// The corpus

/// Reads one seed with `target`'s reader: `Err` where the reader refuses it.
fn read_seed(target: &str, b: &[u8], dir: &Path) -> Result<(), String> {
    let e = |e: &dyn std::fmt::Display| e.to_string();
    let file = |name: &str| as_file(b, name);
    match target {
        "mcap" => tryon::recording::PoseReader::from_bytes("s.mcap".into(), b.to_vec())
            .and_then(|r| r.verify_chunks().and(r.read_all()))
            .map(drop)
            .map_err(|x| e(&x)),
        "pose-json" => tryon::recording::frame_from_json(b).map(drop),
        "kinect-csv" | "keraal" | "bvh" => {
            let (_d, p) = file("s.in");
            let imp = match target {
                "kinect-csv" => tryon::import::kinect_csv::import(&p),
                "keraal" => tryon::import::keraal::import(&p, 30.0),
                _ => tryon::import::bvh::import(&p, 30.0, None),
            }
            .map_err(|x| e(&x))?;
            check_imported(&imp, dir)
        }
        "obj" => tryon::garment::obj::read_obj(&file("s.obj").1)
            .map(drop)
            .map_err(|x| e(&x)),
        "mhclo" => tryon::garment::mhclo::read_mhclo(&file("s.mhclo").1)
            .map(drop)
            .map_err(|x| e(&x)),
        "glb" => tryon::avatar::io::load(&file("s.glb").1)
            .map(drop)
            .map_err(|x| e(&x)),
        "scene" => tryon::scene::Scene::from_file(&file("s.toml").1)
            .map(drop)
            .map_err(|x| e(&x)),
        "measurements" => tryon::measurements::Measurements::parse(&String::from_utf8_lossy(b))
            .map(drop)
            .map_err(|x| e(&x)),
        other => panic!("no reader for {other}"),
    }
}

#[test]
fn every_seed_is_read_and_every_refused_case_of_the_corpus_is_refused() {
    let d = tempfile::tempdir().unwrap();
    for target in [
        "mcap",
        "pose-json",
        "kinect-csv",
        "keraal",
        "bvh",
        "obj",
        "mhclo",
        "glb",
        "scene",
        "measurements",
    ] {
        for (name, b) in seed_files(target) {
            let r = read_seed(target, &b, d.path());
            if name.starts_with("refused-") {
                assert!(r.is_err(), "{target}/{name} was accepted");
            } else {
                r.unwrap_or_else(|e| panic!("{target}/{name}: {e}"));
            }
        }
    }
}

fn short_walk(seconds: f32, noise: f32, dropouts: f32) -> Vec<PoseFrame> {
    tryon::synth::synthesize(
        tryon::synth::Motion::Walk,
        seconds,
        30.0,
        &tryon::synth::SynthOptions {
            noise,
            dropouts,
            seed: 3,
        },
    )
}

/// Rewrites `tests/fuzz-seeds/` with the project's own writers (small inputs: a few
/// frames, a coarse garment, the smallest parametric body).
#[test]
#[ignore = "writes the committed seed corpus"]
fn write_the_seed_corpus() {
    let put = |target: &str, name: &str, bytes: &[u8]| {
        let dir = seeds_dir(target);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(name), bytes).unwrap();
    };
    let tmp = tempfile::tempdir().unwrap();
    let clean = short_walk(0.2, 0.0, 0.0);
    let noisy = short_walk(0.2, 0.01, 0.2);
    for (name, frames) in [("walk.mcap", &clean), ("noisy-walk.mcap", &noisy)] {
        let p = tmp.path().join(name);
        write_recording(&p, frames, &RecordingMeta::default()).unwrap();
        put("mcap", name, &std::fs::read(&p).unwrap());
    }
    put(
        "pose-json",
        "frame.json",
        &tryon::recording::frame_to_json(&clean[0]),
    );
    put(
        "pose-json",
        "noisy-frame.json",
        &tryon::recording::frame_to_json(&noisy[2]),
    );
    let frames = short_walk(0.1, 0.0, 0.0);
    let mut csv = String::new();
    let mut txt = String::new();
    for (i, f) in frames.iter().enumerate() {
        csv.push_str(&(333_333 * i as u64).to_string());
        for s in &f.joints {
            let p = s.position;
            csv.push_str(&format!(",{},{},{},2", p.x, p.y, p.z));
            let q = s
                .orientation
                .unwrap_or(glam::Quat::from_xyzw(0.0, 0.0, 0.0, 0.0));
            txt.push_str(&format!(
                "{} {} {} {} {} {} {} ",
                p.x, p.y, p.z, q.x, q.y, q.z, q.w
            ));
        }
        csv.push_str(",\n");
        txt.push('\n');
    }
    put("kinect-csv", "walk.csv", csv.as_bytes());
    put("keraal", "walk.txt", txt.as_bytes());
    put("bvh", "cmu-like.bvh", cmu_like_bvh().as_bytes());
    let m = tryon::measurements::Measurements::preset(tryon::measurements::Preset::Standard);
    let g = tryon::garment::procedural::build(
        tryon::garment::procedural::GarmentKind::Tshirt,
        tryon::garment::Grade::M,
        &m,
        100,
    )
    .unwrap();
    let obj = tmp.path().join("tshirt.obj");
    tryon::fit::output::write_obj(&g, &obj).unwrap();
    put("obj", "tshirt.obj", &std::fs::read(&obj).unwrap());
    put(
        "mhclo",
        "binding.mhclo",
        b"# tryon fuzz seed\nname seed\nobj_file seed.obj\nverts 0\n0 1 2 0.3 0.3 0.4 0.0 0.1 0.0\n5\ndelete_verts\n",
    );
    let body = tryon::avatar::body::build_parametric(
        &m,
        tryon::measurements::RestPose::A,
        tryon::avatar::body::MIN_VERTICES,
    )
    .unwrap();
    let glb = tmp.path().join("body.glb");
    tryon::avatar::io::save(&body, &glb).unwrap();
    put("glb", "body.glb", &std::fs::read(&glb).unwrap());
    for name in ["tshirt-walk", "pants-walk", "tshirt-300-static"] {
        let s = tryon::scene::Scene::builtin(name).unwrap();
        put(
            "scene",
            &format!("{name}.toml"),
            toml::to_string(&s).unwrap().as_bytes(),
        );
    }
    // Issue 30's cases, each of which its reader refuses.
    let bvh = cmu_like_bvh();
    put(
        "bvh",
        "refused-huge-frame-time.bvh",
        bvh.replace("Frame Time: 0.04", "Frame Time: 10000")
            .as_bytes(),
    );
    let last = bvh.lines().last().unwrap().to_string();
    put(
        "bvh",
        "refused-nan-rotation.bvh",
        bvh.replace(&last, &last.replacen(" 0 ", " nan ", 1))
            .as_bytes(),
    );
    let close = bvh[..bvh.find("MOTION").unwrap()].rfind('}').unwrap();
    put(
        "bvh",
        "refused-unbalanced.bvh",
        format!("{}{}", &bvh[..close], &bvh[close + 1..]).as_bytes(),
    );
    let line = |tok: &str| vec![tok; 175].join(" ") + "\n";
    put(
        "keraal",
        "refused-all-zero.txt",
        line("0").repeat(3).as_bytes(),
    );
    put(
        "keraal",
        "refused-all-nan.txt",
        line("nan").repeat(3).as_bytes(),
    );
    let first_tick = |t: &str| {
        csv.lines()
            .map(|l| format!("{t}{}\n", &l[l.find(',').unwrap()..]))
            .collect::<String>()
    };
    put(
        "kinect-csv",
        "refused-equal-times.csv",
        first_tick("1000").as_bytes(),
    );
    let overflow: String = csv
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let t = if i == 0 { 0 } else { u64::MAX - 10 + i as u64 };
            format!("{t}{}\n", &l[l.find(',').unwrap()..])
        })
        .collect();
    put(
        "kinect-csv",
        "refused-tick-overflow.csv",
        overflow.as_bytes(),
    );
    put(
        "scene",
        "refused-gravity.toml",
        b"[solver]\ngravity = [0.0, -1e30, 0.0]\n",
    );
    put(
        "mhclo",
        "refused-negative-index.mhclo",
        b"obj_file seed.obj\nverts 0\n-3 1 2 0.3 0.3 0.4 0.0 0.1 0.0\n",
    );
    put("measurements", "refused-height-nan.txt", b"height=nan");
    // Found by the fuzzer: gltf 1.4 panics on a POSITION accessor the file lacks.
    put(
        "glb",
        "refused-missing-accessor.glb",
        &glb_container(MISSING_ACCESSOR),
    );
    put("measurements", "preset.txt", b"slim");
    put(
        "measurements",
        "list.txt",
        b"height=1.8,chest=0.95,waist=0.8",
    );
}

/// The test BVH (`tests/bvh_text`), 3 frames at 25 Hz: the root walking 1 cm a frame and
/// one joint turning 10 degrees a frame.
fn cmu_like_bvh() -> String {
    let rows: Vec<String> = (0..3usize)
        .map(|f| {
            let turn = (10 * f).to_string();
            bvh_text::row(&[(2, &f.to_string()), (8 + 3 * f, &turn)])
        })
        .collect();
    bvh_text::text("0.04", &rows)
}

/// A mesh whose POSITION names accessor 0 of none.
const MISSING_ACCESSOR: &str =
    r#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#;

/// A binary glTF of one JSON chunk (no binary chunk).
fn glb_container(json: &str) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = b"glTF".to_vec();
    b.extend(2u32.to_le_bytes());
    b.extend(((12 + 8 + j.len()) as u32).to_le_bytes());
    b.extend((j.len() as u32).to_le_bytes());
    b.extend(b"JSON");
    b.extend(j);
    b
}
