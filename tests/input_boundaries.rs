//! Every input boundary of issue 30: each malformed file or absurd flag ends in a clear
//! error that names the file, line or field, or is held, counted and warned about; nothing
//! aborts, hangs or writes a file tryon cannot read back. The inputs are written here by
//! the test (or by the project's own writers), so no asset is needed.

mod bvh_text;
mod gate;

use std::path::{Path, PathBuf};
use std::process::Command;

use tryon::import::{self, ImportError};
use tryon::pose::{PoseFrame, TrackingState};
use tryon::recording::{read_recording, write_recording, RecordingError, RecordingMeta};
use tryon::skeleton::JOINT_COUNT;
use tryon::synth::{synthesize, Motion, SynthOptions};

// ---------------------------------------------------------------------------------------
// Inputs

/// The test BVH (`tests/bvh_text`): `rows` motion lines of zeros (root at 95 cm),
/// `frame_time` as given.
fn bvh(frame_time: &str, rows: usize) -> String {
    bvh_text::text(frame_time, &vec![bvh_text::row(&[]); rows])
}

use bvh_text::row as bvh_row;

/// The line (1-based) of the `n`-th motion row of [`bvh`]'s text.
fn bvh_row_line(n: usize) -> usize {
    bvh_text::hierarchy().lines().count() + 3 + n + 1
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn walk(frames_s: f32) -> Vec<PoseFrame> {
    synthesize(Motion::Walk, frames_s, 30.0, &SynthOptions::default())
}

/// KERAAL text of `frames`: per line 25 × `x y z qx qy qz qw`.
fn keraal(frames: &[PoseFrame]) -> String {
    frames
        .iter()
        .map(|f| {
            let v: Vec<String> = f
                .joints
                .iter()
                .flat_map(|s| {
                    let q = s
                        .orientation
                        .unwrap_or(glam::Quat::from_xyzw(0.0, 0.0, 0.0, 0.0));
                    [s.position.x, s.position.y, s.position.z, q.x, q.y, q.z, q.w]
                })
                .map(|x| x.to_string())
                .collect();
            v.join(" ") + "\n"
        })
        .collect()
}

/// Kinect v2 CSV of `frames` with the given tick per line.
fn kinect_csv(frames: &[PoseFrame], ticks: impl Fn(usize) -> String) -> String {
    frames
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let mut v = vec![ticks(i)];
            for s in &f.joints {
                v.extend([
                    s.position.x.to_string(),
                    s.position.y.to_string(),
                    s.position.z.to_string(),
                    "2".to_string(),
                ]);
            }
            v.join(",") + ",\n"
        })
        .collect()
}

/// Runs `tryon ARGS` in `dir`: (exit success, stderr).
fn tryon(dir: &Path, args: &[&str]) -> (bool, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args(args)
        .current_dir(dir)
        .env_remove("TRYON_ASSETS")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        !stderr.contains("panicked"),
        "tryon {}: {stderr}",
        args.join(" ")
    );
    assert!(
        o.status.code().is_some(),
        "tryon {}: killed by a signal",
        args.join(" ")
    );
    (o.status.success(), stderr)
}

/// Runs `tryon ARGS` and expects a refusal whose stderr holds every one of `needles`.
fn refused(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let (ok, err) = tryon(dir, args);
    assert!(!ok, "tryon {} was accepted: {err}", args.join(" "));
    for n in needles {
        assert!(
            err.contains(n),
            "tryon {}: no `{n}` in: {err}",
            args.join(" ")
        );
    }
    err
}

// ---------------------------------------------------------------------------------------
// BVH

#[test]
fn a_bvh_with_a_huge_frame_time_is_refused_naming_the_field_its_line_and_the_bound() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "slow.bvh", &bvh("10000", 3));
    let e = import::bvh::import(&p, 30.0, None).unwrap_err().to_string();
    let line = bvh_text::hierarchy().lines().count() + 3;
    assert!(e.contains(&format!("slow.bvh:{line}:")), "{e}");
    assert!(e.contains("Frame Time") && e.contains("0.0001..=1"), "{e}");
}

#[test]
fn a_bvh_with_a_frame_time_of_1e30_is_refused_rather_than_written_with_no_frames() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "tiny-rate.bvh", &bvh("1e30", 3));
    let e = import::bvh::import(&p, 30.0, None).unwrap_err().to_string();
    assert!(e.contains("Frame Time") && e.contains("outside"), "{e}");
}

#[test]
fn a_bvh_with_a_nan_or_inf_rotation_is_refused_naming_the_joint_channel_and_line() {
    let d = tempfile::tempdir().unwrap();
    // Channel 6 is Spine's Zrotation (after the root's six).
    for tok in ["nan", "inf", "-inf", "NaN"] {
        let mut text = bvh("0.04", 2);
        text.push_str(&bvh_row(&[(6, tok)]));
        text = text.replace("Frames: 2", "Frames: 3");
        let p = write(d.path(), "bad.bvh", &text);
        let e = import::bvh::import(&p, 30.0, None).unwrap_err().to_string();
        assert!(
            e.contains(&format!("bad.bvh:{}:", bvh_row_line(2))),
            "{tok}: {e}"
        );
        assert!(e.contains("Spine.Zrotation") && e.contains("finite"), "{e}");
    }
}

#[test]
fn a_bvh_whose_values_overflow_the_forward_kinematics_is_refused_at_its_line() {
    let d = tempfile::tempdir().unwrap();
    let mut text = bvh("0.04", 1);
    text.push_str(&bvh_row(&[(0, "3e38"), (1, "3e38")]));
    let p = write(
        d.path(),
        "huge.bvh",
        &text.replace("Frames: 1", "Frames: 2"),
    );
    let e = import::bvh::import(&p, 30.0, None).unwrap_err().to_string();
    assert!(e.contains(&format!("huge.bvh:{}:", bvh_row_line(1))), "{e}");
    assert!(e.contains("non-finite"), "{e}");
}

#[test]
fn a_bvh_whose_braces_do_not_balance_is_refused_at_its_motion_line() {
    let d = tempfile::tempdir().unwrap();
    let text = bvh("0.04", 2);
    // The last `}` of the hierarchy closes the root.
    let i = text.find("MOTION").unwrap();
    let close = text[..i].rfind('}').unwrap();
    let text = format!("{}{}", &text[..close], &text[close + 1..]);
    let p = write(d.path(), "open.bvh", &text);
    let e = import::bvh::import(&p, 30.0, None).unwrap_err().to_string();
    let motion_line = text.lines().position(|l| l == "MOTION").unwrap() + 1;
    assert!(e.contains(&format!("open.bvh:{motion_line}:")), "{e}");
    assert!(e.contains("do not balance") && e.contains("Hips"), "{e}");
}

#[test]
fn a_bvh_root_inside_another_joint_is_refused_rather_than_re_parented() {
    let d = tempfile::tempdir().unwrap();
    let text = bvh("0.04", 1).replacen("JOINT Spine\n", "ROOT Spine\n", 1);
    let p = write(d.path(), "two-roots.bvh", &text);
    let e = import::bvh::import(&p, 30.0, None).unwrap_err().to_string();
    assert!(e.contains("ROOT Spine inside"), "{e}");
}

#[test]
fn a_bvh_error_after_the_hierarchy_names_a_real_line_never_line_0() {
    let d = tempfile::tempdir().unwrap();
    let text = bvh("0.04", 2).replace("Frame Time: 0.04\n", "");
    let p = write(d.path(), "no-time.bvh", &text);
    let e = import::bvh::import(&p, 30.0, None).unwrap_err().to_string();
    assert!(!e.contains(":0:"), "{e}");
    let motion_line = text.lines().position(|l| l == "MOTION").unwrap() + 1;
    assert!(e.contains(&format!("no-time.bvh:{motion_line}:")), "{e}");
    assert!(e.contains("Frame Time"), "{e}");
    let p = write(
        d.path(),
        "bad-count.bvh",
        &bvh("0.04", 2).replace("Frames: 2", "Frames: x"),
    );
    let e = import::bvh::import(&p, 30.0, None).unwrap_err().to_string();
    assert!(e.contains("Frames: `x` is not a count"), "{e}");
}

#[test]
fn a_bvh_whose_frame_count_disagrees_is_imported_with_a_warning() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "count.bvh",
        &bvh("0.04", 3).replace("Frames: 3", "Frames: 9"),
    );
    let imp = import::bvh::import(&p, 30.0, None).unwrap();
    assert!(
        imp.warnings.iter().any(|w| w.contains("9 frames, found 3")),
        "{:?}",
        imp.warnings
    );
}

// ---------------------------------------------------------------------------------------
// KERAAL and Kinect CSV

#[test]
fn a_keraal_quaternion_with_an_inf_is_imported_as_no_orientation_counted_in_a_warning() {
    let d = tempfile::tempdir().unwrap();
    let text = keraal(&walk(0.2));
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut v: Vec<&str> = lines[2].split(' ').collect();
    v[7 + 3] = "inf"; // SpineMid.qx
    lines[2] = v.join(" ");
    let p = write(d.path(), "q.txt", &(lines.join("\n") + "\n"));
    let imp = import::keraal::import(&p, 30.0).unwrap();
    assert_eq!(imp.frames[2].joints[1].orientation, None);
    assert!(
        imp.warnings
            .iter()
            .any(|w| w.contains("q.txt") && w.contains("1 non-finite quaternion")),
        "{:?}",
        imp.warnings
    );
    // What it wrote reads back (no `null` inside a quaternion).
    let out = d.path().join("q.mcap");
    write_recording(&out, &imp.frames, &RecordingMeta::default()).unwrap();
    assert_eq!(read_recording(&out).unwrap().0.len(), imp.frames.len());
}

#[test]
fn a_keraal_position_with_a_nan_is_imported_as_not_tracked_with_a_warning() {
    let d = tempfile::tempdir().unwrap();
    let text = keraal(&walk(0.2)).replacen(' ', " nan ", 1);
    // The first value became `x nan` (two tokens): put it back to 175 values.
    let text = text.replacen(" nan ", " ", 1);
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut v: Vec<&str> = lines[0].split(' ').collect();
    v[0] = "nan";
    lines[0] = v.join(" ");
    let p = write(d.path(), "p.txt", &(lines.join("\n") + "\n"));
    let imp = import::keraal::import(&p, 30.0).unwrap();
    assert_eq!(imp.frames[0].joints[0].state, TrackingState::NotTracked);
    assert!(
        imp.warnings.iter().any(|w| w.contains("not tracked")),
        "{:?}",
        imp.warnings
    );
}

#[test]
fn a_keraal_file_of_all_nan_or_all_zero_poses_is_refused_as_unusable() {
    let d = tempfile::tempdir().unwrap();
    for (name, tok) in [("nan.txt", "nan"), ("zero.txt", "0")] {
        let line = vec![tok; 7 * JOINT_COUNT].join(" ") + "\n";
        let p = write(d.path(), name, &line.repeat(5));
        let e = import::keraal::import(&p, 30.0).unwrap_err();
        assert!(matches!(e, ImportError::Unusable { frames: 5, .. }), "{e}");
        assert!(e.to_string().contains(name), "{e}");
    }
}

#[test]
fn a_kinect_csv_whose_ticks_overflow_nanoseconds_is_refused_naming_the_line() {
    let d = tempfile::tempdir().unwrap();
    let text = kinect_csv(&walk(0.1), |i| {
        if i == 0 {
            "0".into()
        } else {
            (u64::MAX - 10 + i as u64).to_string()
        }
    });
    let p = write(d.path(), "ticks.csv", &text);
    let e = import::kinect_csv::import(&p).unwrap_err().to_string();
    assert!(e.contains("ticks.csv:2:") && e.contains("u64"), "{e}");
}

#[test]
fn a_kinect_csv_whose_timestamps_are_all_equal_is_refused_and_one_repeat_is_a_warning() {
    let d = tempfile::tempdir().unwrap();
    let frames = walk(0.2);
    let p = write(
        d.path(),
        "same.csv",
        &kinect_csv(&frames, |_| "1000".into()),
    );
    let e = import::kinect_csv::import(&p).unwrap_err().to_string();
    assert!(
        e.contains("same.csv") && e.contains("same timestamp"),
        "{e}"
    );
    // One repeat among rising ticks: imported, counted.
    let p = write(
        d.path(),
        "repeat.csv",
        &kinect_csv(&frames, |i| (333_333 * i.max(1) as u64).to_string()),
    );
    let imp = import::kinect_csv::import(&p).unwrap();
    assert!(
        imp.warnings.iter().any(|w| w.contains("1 lines repeat")),
        "{:?}",
        imp.warnings
    );
}

#[test]
fn a_kinect_csv_with_an_inf_coordinate_imports_the_joint_as_not_tracked_with_a_warning() {
    let d = tempfile::tempdir().unwrap();
    let text = kinect_csv(&walk(0.2), |i| (333_333 * i as u64).to_string());
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut v: Vec<&str> = lines[1].split(',').collect();
    v[1 + 4 * 3 + 1] = "inf"; // Head.y
    lines[1] = v.join(",");
    let p = write(d.path(), "inf.csv", &(lines.join("\n") + "\n"));
    let imp = import::kinect_csv::import(&p).unwrap();
    assert_eq!(imp.frames[1].joints[3].state, TrackingState::NotTracked);
    assert!(
        imp.warnings.iter().any(|w| w.contains("1 joints")),
        "{:?}",
        imp.warnings
    );
}

// ---------------------------------------------------------------------------------------
// MCAP recordings

#[test]
fn a_recording_with_a_non_finite_orientation_is_refused_before_anything_is_written() {
    let d = tempfile::tempdir().unwrap();
    let mut frames = walk(0.1);
    frames[1].joints[4].orientation = Some(glam::Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0));
    let out = d.path().join("nan.mcap");
    let e = write_recording(&out, &frames, &RecordingMeta::default()).unwrap_err();
    assert!(
        matches!(e, RecordingError::NonFinite { index: 1, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("ShoulderLeft"), "{e}");
    assert!(!out.exists());
}

/// Byte offsets of the records of an MCAP file's data section: (opcode, start, body length).
fn records(data: &[u8]) -> Vec<(u8, usize, usize)> {
    let mut out = Vec::new();
    let mut i = 8;
    while i + 9 <= data.len() {
        let op = data[i];
        let len = u64::from_le_bytes(data[i + 1..i + 9].try_into().unwrap()) as usize;
        if op == 0x02 {
            break; // data end
        }
        out.push((op, i, len));
        i += 9 + len;
    }
    out
}

#[test]
fn a_flipped_byte_in_any_chunk_is_found_by_inspect_even_one_without_pose_messages() {
    let d = tempfile::tempdir().unwrap();
    let src = d.path().join("walk.mcap");
    write_recording(&src, &walk(0.5), &RecordingMeta::default()).unwrap();
    let data = std::fs::read(&src).unwrap();
    let chunks: Vec<_> = records(&data).into_iter().filter(|r| r.0 == 0x06).collect();
    // One chunk of poses, one of transforms (the pose reader skips the second).
    assert!(chunks.len() >= 2, "{chunks:?}");
    for (k, (_, start, _)) in chunks.iter().enumerate() {
        // Chunk body: start, end, uncompressed size (u64 each), CRC (u32), compression
        // string (u32 length + bytes), records length (u64), records.
        let mut j = start + 9 + 28;
        let cl = u32::from_le_bytes(data[j..j + 4].try_into().unwrap()) as usize;
        j += 4 + cl;
        let rl = u64::from_le_bytes(data[j..j + 8].try_into().unwrap()) as usize;
        j += 8;
        let mut bad = data.clone();
        bad[j + rl / 2] ^= 0x5A;
        let p = d.path().join(format!("flip{k}.mcap"));
        std::fs::write(&p, &bad).unwrap();
        let e = tryon::recording::inspect::inspect_file(&p)
            .err()
            .unwrap_or_else(|| panic!("chunk {k}: a flipped byte was not noticed"));
        assert!(
            matches!(e, RecordingError::CorruptChunk { .. }),
            "chunk {k}: {e}"
        );
        assert!(e.to_string().contains(&format!("flip{k}.mcap")), "{e}");
    }
}

#[test]
fn a_chunk_that_claims_a_terabyte_uncompressed_is_refused_not_allocated() {
    let d = tempfile::tempdir().unwrap();
    let src = d.path().join("walk.mcap");
    write_recording(&src, &walk(0.2), &RecordingMeta::default()).unwrap();
    let mut data = std::fs::read(&src).unwrap();
    let (_, start, _) = records(&data)
        .into_iter()
        .find(|r| r.0 == 0x06)
        .expect("a chunk");
    // Chunk body: start time, end time, then the uncompressed size (u64 each).
    let at = start + 9 + 16;
    data[at..at + 8].copy_from_slice(&(1u64 << 40).to_le_bytes());
    let p = d.path().join("huge.mcap");
    std::fs::write(&p, &data).unwrap();
    let e = read_recording(&p).unwrap_err().to_string();
    assert!(e.contains("huge.mcap") && e.contains("uncompressed"), "{e}");
}

#[test]
fn a_bad_pose_message_names_its_seq_as_a_number() {
    let d = tempfile::tempdir().unwrap();
    let src = d.path().join("good.mcap");
    let frames = walk(0.2);
    write_recording(&src, &frames, &RecordingMeta::default()).unwrap();
    // Rewrite message 3 with a tracking state of 7, through mcap's own writer.
    let (back, _) = read_recording(&src).unwrap();
    let p = d.path().join("bad.mcap");
    let mut w = mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(std::fs::File::create(&p).unwrap()))
        .unwrap();
    let schema = w
        .add_schema(
            tryon::recording::POSE_SCHEMA_NAME,
            "jsonschema",
            b"{\"type\":\"object\"}",
        )
        .unwrap();
    let ch = w
        .add_channel(
            schema,
            tryon::recording::POSE_TOPIC,
            "json",
            &Default::default(),
        )
        .unwrap();
    for (i, f) in back.iter().enumerate() {
        let mut json = String::from_utf8(tryon::recording::frame_to_json(f)).unwrap();
        if i == 3 {
            json = json.replace("\"states\":[2,", "\"states\":[7,");
        }
        let h = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: i as u32,
            log_time: f.timestamp_ns,
            publish_time: f.timestamp_ns,
        };
        w.write_to_known_channel(&h, json.as_bytes()).unwrap();
    }
    w.finish().unwrap();
    drop(w);
    let e = read_recording(&p).unwrap_err().to_string();
    assert!(e.contains("seq 3)") && !e.contains("Some("), "{e}");
    assert!(e.contains("SpineBase"), "{e}");
}

// ---------------------------------------------------------------------------------------
// Scenes, meshes, garments, bodies, measurements

#[test]
fn a_scene_with_a_gravity_of_1e30_is_refused_up_front_naming_the_field_and_the_bound() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "g.toml",
        "[solver]\ngravity = [0.0, -1e30, 0.0]\n",
    );
    let e = tryon::scene::Scene::from_file(&p).unwrap_err().to_string();
    assert!(e.contains("g.toml") && e.contains("solver.gravity"), "{e}");
    assert!(e.contains("at most 100"), "{e}");
}

#[test]
fn every_solver_setting_out_of_its_range_is_refused_naming_it_rather_than_reset() {
    let d = tempfile::tempdir().unwrap();
    for (line, field) in [
        ("[solver]\ndt = 5.0", "solver.dt"),
        ("[solver]\nsubsteps = 100000", "solver.substeps"),
        ("[solver]\niterations = 0", "solver.iterations"),
        ("[solver]\nstrain_limit = [0.1, 0.1]", "solver.strain_limit"),
        ("[solver]\nbending = 3.0", "solver.bending"),
        ("[solver]\ndamping = -1.0", "solver.damping"),
        ("[solver]\nfriction = 1e9", "solver.friction"),
        ("[solver]\nthickness = 0.5", "solver.thickness"),
        ("frames = 0", "frames"),
    ] {
        let p = write(d.path(), "s.toml", &format!("{line}\n"));
        let e = tryon::scene::Scene::from_file(&p).unwrap_err().to_string();
        assert!(e.contains(&format!("`{field}`")), "{line}: {e}");
    }
    let p = write(
        d.path(),
        "ok.toml",
        "[solver]\ngravity = [0.0, -9.81, 0.0]\n",
    );
    assert!(tryon::scene::Scene::from_file(&p).is_ok());
}

#[test]
fn a_scene_body_mesh_that_is_degenerate_or_empty_is_refused_naming_body_file() {
    let d = tempfile::tempdir().unwrap();
    for (name, obj) in [
        ("flat.obj", "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n"),
        ("empty.obj", ""),
    ] {
        let mesh = write(d.path(), name, obj);
        let p = write(
            d.path(),
            "s.toml",
            &format!(
                "[body]\nfile = \"{}\"\nmotion = \"static\"\n",
                mesh.display()
            ),
        );
        let s = tryon::scene::Scene::from_file(&p).unwrap();
        let e = tryon::simulate::Prepared::new(&s)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("body.file") && e.contains(name), "{e}");
    }
}

#[test]
fn mhclo_vertex_indices_that_are_negative_or_fractional_are_refused_with_their_line() {
    let d = tempfile::tempdir().unwrap();
    for (bad, tok) in [("-3 1 2", "-3"), ("0 12.5 2", "12.5")] {
        let text =
            format!("obj_file x.obj\nverts 0\n0 1 2 0.3 0.3 0.4 0 0 0\n{bad} 0.3 0.3 0.4 0 0 0\n");
        let p = write(d.path(), "g.mhclo", &text);
        let e = tryon::garment::mhclo::read_mhclo(&p)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("g.mhclo:4:") && e.contains(&format!("`{tok}`")),
            "{e}"
        );
    }
    let p = write(d.path(), "one.mhclo", "obj_file x.obj\nverts 0\n-1\n");
    assert!(tryon::garment::mhclo::read_mhclo(&p).is_err());
}

#[test]
fn a_garbage_glb_is_refused_as_not_a_gltf_binary_not_as_bad_json() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "body.glb", "garbage, not a glb");
    let e = tryon::avatar::io::load(&p).err().unwrap().to_string();
    assert!(e.contains("body.glb") && e.contains("glTF"), "{e}");
    assert!(!e.contains("line 1 column 1"), "{e}");
}

#[test]
fn measurements_of_nan_or_a_negative_height_are_refused_naming_height() {
    for text in ["height=nan", "height=-3", "height=inf"] {
        let e = tryon::measurements::Measurements::parse(text)
            .unwrap_err()
            .to_string();
        assert!(e.contains("height") && !e.contains("null"), "{text}: {e}");
    }
}

#[test]
fn a_fit_of_a_recording_whose_pose_is_unusable_is_refused_rather_than_fitting_the_rest_pose() {
    use tryon::fit::sources::PoseSpec;
    let d = tempfile::tempdir().unwrap();
    let rest = tryon::measurements::Measurements::preset(tryon::measurements::Preset::Standard)
        .rest_joints(tryon::measurements::RestPose::A);
    // All joints at the origin (the writer keeps them; they read back as written).
    let mut zero = PoseFrame::default();
    for s in zero.joints.iter_mut() {
        s.state = TrackingState::Tracked;
    }
    // Every joint not tracked.
    let lost = PoseFrame::default();
    for (name, f) in [("zero.mcap", zero), ("lost.mcap", lost)] {
        let p = d.path().join(name);
        write_recording(&p, &[f], &RecordingMeta::default()).unwrap();
        let spec = PoseSpec::parse(p.to_str().unwrap()).unwrap();
        let e = spec.resolve(&rest).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains("not a usable pose"), "{e}");
    }
    // A real frame still resolves.
    let p = d.path().join("walk.mcap");
    write_recording(&p, &walk(0.1), &RecordingMeta::default()).unwrap();
    assert!(PoseSpec::parse(p.to_str().unwrap())
        .unwrap()
        .resolve(&rest)
        .is_ok());
}

// ---------------------------------------------------------------------------------------
// Through the binary: flags, messages, exit status

#[test]
fn count_flags_beyond_their_bound_are_refused_naming_the_bound_and_never_run() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let out = out.to_str().unwrap();
    refused(
        d.path(),
        &[
            "fit",
            "--garment",
            "tshirt",
            "--target-body",
            "slim",
            "--restore-steps",
            "1000000000",
            "--out",
            out,
        ],
        &["--restore-steps", "1..=3000"],
    );
    refused(
        d.path(),
        &["snapshot", "--frame", "1000000000", "--out", "s.png"],
        &["--frame", "0..=10000"],
    );
    refused(
        d.path(),
        &["simulate", "--frames", "1000001"],
        &["1..=100000"],
    );
    refused(
        d.path(),
        &["bench", "avatar", "--runs", "1000"],
        &["1..=100"],
    );
    refused(d.path(), &["demo", "--frames", "0"], &["1..=1000000"]);
}

#[test]
fn a_negative_flag_value_is_refused_by_the_flags_bound_not_as_an_unknown_argument() {
    let d = tempfile::tempdir().unwrap();
    let e = refused(d.path(), &["demo", "--frames", "-3"], &["--frames", "`-3`"]);
    assert!(!e.contains("unexpected argument"), "{e}");
    let e = refused(
        d.path(),
        &[
            "record",
            "synth",
            "--motion",
            "walk",
            "--seconds",
            "-3",
            "--out",
            "w.mcap",
        ],
        &["--seconds -3", "outside"],
    );
    assert!(!e.contains("unexpected argument"), "{e}");
}

#[test]
fn an_import_that_cleans_its_input_says_so_on_stderr_with_a_warning_line() {
    let d = tempfile::tempdir().unwrap();
    let text = keraal(&walk(0.2));
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut v: Vec<&str> = lines[1].split(' ').collect();
    v[7 + 6] = "inf"; // SpineMid.qw
    lines[1] = v.join(" ");
    let p = write(d.path(), "q.txt", &(lines.join("\n") + "\n"));
    let out = d.path().join("q.mcap");
    let (ok, err) = tryon(
        d.path(),
        &[
            "import",
            "keraal",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(ok, "{err}");
    assert!(
        err.lines()
            .any(|l| l.starts_with("warning:") && l.contains("quaternion")),
        "{err}"
    );
    let (ok, err) = tryon(d.path(), &["inspect", out.to_str().unwrap()]);
    assert!(ok, "inspect cannot read what import wrote: {err}");
}

#[test]
fn an_error_with_a_cause_is_printed_once() {
    let d = tempfile::tempdir().unwrap();
    for args in [
        &["simulate", "--scene", "missing.toml", "--frames", "1"][..],
        &["import", "bvh", "missing.bvh", "--out", "x.mcap"][..],
    ] {
        let (ok, err) = tryon(d.path(), args);
        assert!(!ok);
        assert_eq!(err.matches("No such file").count(), 1, "{err}");
    }
}

#[test]
fn fit_of_a_mhclo_without_the_makehuman_body_names_the_flags_to_give_not_a_scene() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "g.mhclo", "obj_file g.obj\nverts 0\n0\n");
    let e = refused(
        d.path(),
        &[
            "fit",
            "--garment",
            "g.mhclo",
            "--reference-body",
            "standard",
            "--target-body",
            "slim",
            "--out",
            "o",
        ],
        &["--reference-body makehuman", "--assets"],
    );
    assert!(!e.contains("scene"), "{e}");
}

#[test]
fn a_demo_of_a_recording_without_a_usable_pose_exits_non_zero_saying_why() {
    let d = tempfile::tempdir().unwrap();
    let rec = d.path().join("lost.mcap");
    let lost: Vec<PoseFrame> = (0..10)
        .map(|i| PoseFrame {
            seq: i,
            timestamp_ns: i * 33_333_333,
            ..PoseFrame::default()
        })
        .collect();
    write_recording(&rec, &lost, &RecordingMeta::default()).unwrap();
    refused(
        d.path(),
        &[
            "demo",
            "--in-process",
            "--headless",
            "--recording",
            rec.to_str().unwrap(),
            "--frames",
            "3",
            "--width",
            "64",
            "--height",
            "36",
            "--png-every",
            "0",
            "--out",
            "demo-out",
        ],
        &["lost.mcap", "usable pose"],
    );
}

#[test]
fn a_one_frame_demo_steps_and_draws_the_pose_that_came_with_the_end_of_the_stream() {
    if !gate::adapter() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    // `--frames 1`: capture publishes one pose and the end of the stream, which reach the
    // sim together; it steps the pose before it ends (it used to end at once: the renderer
    // drew nothing and the demo failed with "capture published 1 frames, sim 0").
    let (ok, err) = tryon(
        d.path(),
        &[
            "demo",
            "--in-process",
            "--headless",
            "--frames",
            "1",
            "--width",
            "64",
            "--height",
            "36",
            "--png-every",
            "0",
            "--out",
            "demo-out",
        ],
    );
    assert!(ok, "{err}");
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(d.path().join("demo-out/report.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(report["stages"]["sim"]["frames_published"], 1, "{report}");
    assert_eq!(
        report["stages"]["render"]["draw"]["frames_drawn"], 1,
        "{report}"
    );
}
