//! Files other tools read (issue 31): the garment OBJ as a texture tool expects it, avatar
//! GLBs on the ground, BVH files from other exporters, MCAP as the Foxglove app reads it.

mod gate;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use glam::Vec3;
use tryon::garment::procedural::{build, GarmentKind};
use tryon::garment::Grade;
use tryon::measurements::{Measurements, Preset, RestPose};
use tryon::skeleton::{Joint, JOINT_COUNT};

/// An OBJ's faces as (v, vt) corners (1-based, vt 0 where absent).
fn obj_faces(path: &Path) -> Vec<Vec<(u32, u32)>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter_map(|l| l.strip_prefix("f "))
        .map(|f| {
            f.split_whitespace()
                .map(|c| {
                    let mut k = c.split('/');
                    let v = k.next().unwrap().parse().unwrap();
                    let t = k.next().and_then(|t| t.parse().ok()).unwrap_or(0);
                    (v, t)
                })
                .collect()
        })
        .collect()
}

/// Pieces as a mesh loader makes them: faces joined where they share a (v, vt) corner.
fn pieces(faces: &[Vec<(u32, u32)>]) -> usize {
    let mut id: HashMap<(u32, u32), usize> = HashMap::new();
    let mut parent: Vec<usize> = Vec::new();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for f in faces {
        let ids: Vec<usize> = f
            .iter()
            .map(|c| {
                *id.entry(*c).or_insert_with(|| {
                    parent.push(parent.len());
                    parent.len() - 1
                })
            })
            .collect();
        for &i in &ids[1..] {
            let (a, b) = (root(&mut parent, ids[0]), root(&mut parent, i));
            parent[a] = b;
        }
    }
    let mut roots: Vec<usize> = faces.iter().map(|f| root(&mut parent, id[&f[0]])).collect();
    roots.sort_unstable();
    roots.dedup();
    roots.len()
}

#[test]
fn the_fitted_tshirt_obj_has_pattern_uvs_per_vertex_and_loads_as_one_piece_per_panel() {
    let dir = tempfile::tempdir().unwrap();
    let m = Measurements::preset(Preset::Standard);
    for kind in [GarmentKind::Tshirt, GarmentKind::LongSleeve] {
        let g = build(kind, Grade::M, &m, 2000).unwrap();
        let p = dir.path().join("g.obj");
        tryon::fit::output::write_obj(&g, &p).unwrap();
        let faces = obj_faces(&p);
        assert_eq!(faces.len(), g.triangles.len());
        assert!(faces.iter().flatten().all(|c| c.1 > 0), "every corner a vt");
        let n = pieces(&faces);
        assert!(
            n <= g.panels.len() && n <= 20,
            "{kind:?}: {n} pieces for {} panels",
            g.panels.len()
        );
        // vt is the pattern chart: where a triangle's rest is its pattern (no `#r`), vt
        // is that rest; elsewhere (the eased yoke and sleeve caps) a proper triangle of
        // the same orientation.
        let back = tryon::garment::obj::load_tryon(&p).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        let eased = text.lines().filter(|l| l.starts_with("#r ")).count();
        assert!(eased < g.triangles.len() / 2, "{eased} triangles eased");
        for (t, (vt, rest)) in back.obj_uv().iter().zip(&g.tri_uv).enumerate() {
            let area = |u: &[glam::Vec2; 3]| (u[1] - u[0]).perp_dot(u[2] - u[0]);
            assert!(area(vt) * area(rest) > 0.0, "{kind:?} triangle {t}");
        }
        let unchanged = (0..g.triangles.len())
            .filter(|&t| (0..3).all(|k| back.obj_uv()[t][k].distance(g.tri_uv[t][k]) < 1e-5))
            .count();
        assert_eq!(unchanged + eased, g.triangles.len());
        // The rest shape comes back exactly (the #r lines), so does the grade.
        for (t, (a, b)) in g.tri_uv.iter().zip(&back.tri_uv).enumerate() {
            for k in 0..3 {
                assert!(a[k].distance(b[k]) < 1e-5, "rest of triangle {t}");
            }
        }
        assert_eq!(back.panels, g.panels);
    }
}

#[test]
fn a_bad_rest_shape_line_in_a_tryon_obj_is_refused_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.obj");
    std::fs::write(
        &p,
        format!(
            "{}\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n#r 7 0 0 1 0 0 1\nf 1/1 2/2 3/3\n",
            tryon::garment::obj::TRYON_OBJ_HEADER
        ),
    )
    .unwrap();
    let e = tryon::garment::obj::load_tryon(&p).unwrap_err().to_string();
    assert!(e.contains("face 7"), "{e}");
    std::fs::write(&p, "#r 1 0 0 1\n").unwrap();
    let e = tryon::garment::obj::load_tryon(&p).unwrap_err().to_string();
    assert!(e.contains("bad.obj:1"), "{e}");
}

/// The lowest y of any mesh of a GLB (accessor bounds, as viewers place it).
fn glb_min_y(path: &Path) -> f32 {
    let b = std::fs::read(path).unwrap();
    let n = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    let j: serde_json::Value = serde_json::from_slice(&b[20..20 + n]).unwrap();
    let mut lo = f32::MAX;
    for m in j["meshes"].as_array().unwrap() {
        for p in m["primitives"].as_array().unwrap() {
            let a = &j["accessors"][p["attributes"]["POSITION"].as_u64().unwrap() as usize];
            lo = lo.min(a["min"][1].as_f64().unwrap() as f32);
        }
    }
    lo
}

#[test]
fn an_avatar_glb_stands_with_its_feet_on_y_zero_wherever_its_mesh_was() {
    let dir = tempfile::tempdir().unwrap();
    let m = Measurements::preset(Preset::Standard);
    let mut av = tryon::avatar::body::build_parametric(&m, RestPose::A, 2000).unwrap();
    // As the MakeHuman body comes: centred, feet 0.82 m below the origin.
    let down = Vec3::new(0.0, -0.82, 0.0);
    av.mesh.positions.iter_mut().for_each(|p| *p += down);
    for b in &mut av.rig.bones {
        b.head += down;
        b.tail += down;
    }
    let p = dir.path().join("a.glb");
    tryon::avatar::io::save_glb(&av, &p).unwrap();
    assert!(glb_min_y(&p).abs() < 1e-4, "{}", glb_min_y(&p));
    // It loads back standing, its joints lifted with its skin.
    let back = tryon::avatar::io::load(&p).unwrap();
    let lo = back
        .mesh
        .positions
        .iter()
        .map(|p| p.y)
        .fold(f32::MAX, f32::min);
    assert!(lo.abs() < 1e-4);
    let head = |a: &tryon::avatar::Avatar| a.rig.bones[0].head;
    assert!((head(&back) - head(&av) - Vec3::new(0.0, 0.82, 0.0)).length() < 1e-3);
}

#[test]
fn the_makehuman_glb_stands_with_its_feet_on_y_zero() {
    let Some(dir) = gate::asset("bodies/makehuman") else {
        return;
    };
    let av = tryon::avatar::makehuman::load(&dir, tryon::avatar::makehuman::MakeHumanRig::CmuMb)
        .unwrap();
    let out = tempfile::tempdir().unwrap();
    let p = out.path().join("mh.glb");
    tryon::avatar::io::save_glb(&av, &p).unwrap();
    assert!(glb_min_y(&p).abs() < 1e-3, "{}", glb_min_y(&p));
}

/// A BVH of a standing person (a T-pose from the synthetic motions) whose joints carry
/// the first name `naming` gives each Kinect joint, with `prefix` before every name; its
/// root moves `walk` m along the file's +Z over 3 frames.
fn synthetic_bvh(naming: &tryon::import::bvh::Naming, prefix: &str, walk: f32) -> String {
    let f =
        &tryon::synth::synthesize(tryon::synth::Motion::TPose, 0.1, 30.0, &Default::default())[0];
    // Camera space faces the camera: turn back to the file's convention (facing +Z).
    let p = |j: Joint| {
        let q = f.joint(j).position;
        Vec3::new(-q.x, q.y, -q.z) * 100.0 // centimetres
    };
    let name = |j: Joint| format!("{prefix}{}", naming.joints[j.index()].1[0]);
    let mut s = String::from("HIERARCHY\n");
    fn write(
        s: &mut String,
        j: Joint,
        depth: usize,
        p: &dyn Fn(Joint) -> Vec3,
        name: &dyn Fn(Joint) -> String,
    ) {
        let pad = "  ".repeat(depth);
        let off = match j.parent() {
            Some(pj) => p(j) - p(pj),
            None => Vec3::ZERO,
        };
        let kind = if depth == 0 { "ROOT" } else { "JOINT" };
        s.push_str(&format!("{pad}{kind} {}\n{pad}{{\n", name(j)));
        s.push_str(&format!("{pad}  OFFSET {} {} {}\n", off.x, off.y, off.z));
        if depth == 0 {
            s.push_str(&format!(
                "{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
            ));
        } else {
            s.push_str(&format!(
                "{pad}  CHANNELS 3 Zrotation Xrotation Yrotation\n"
            ));
        }
        let children: Vec<Joint> = Joint::ALL
            .iter()
            .copied()
            .filter(|c| c.parent() == Some(j))
            .collect();
        if children.is_empty() {
            s.push_str(&format!(
                "{pad}  End Site\n{pad}  {{\n{pad}    OFFSET 0 5 0\n{pad}  }}\n"
            ));
        }
        for c in children {
            write(s, c, depth + 1, p, name);
        }
        s.push_str(&format!("{pad}}}\n"));
    }
    write(&mut s, Joint::SpineBase, 0, &p, &name);
    let root = p(Joint::SpineBase);
    s.push_str("MOTION\nFrames: 3\nFrame Time: 0.5\n");
    for k in 0..3 {
        let z = root.z + walk * 100.0 * k as f32 / 2.0;
        s.push_str(&format!("{} {} {z}", root.x, root.y));
        s.push_str(&" 0".repeat(3 + 3 * (JOINT_COUNT - 1)));
        s.push('\n');
    }
    s
}

#[test]
fn bvh_files_in_every_naming_import_and_say_which_naming_matched() {
    use tryon::import::bvh::{import_with, BvhOptions, Placement, NAMINGS};
    let dir = tempfile::tempdir().unwrap();
    let o = BvhOptions {
        rate_hz: 30.0,
        unit: None,
        placement: Placement::InView,
    };
    for nm in &NAMINGS {
        let prefix = match nm.name {
            "Mixamo" => "mixamorig:",
            "Blender/Rigify" => "DEF-",
            _ => "",
        };
        let p = dir.path().join("n.bvh");
        std::fs::write(&p, synthetic_bvh(nm, prefix, 0.0)).unwrap();
        let imp = import_with(&p, &o).unwrap_or_else(|e| panic!("{}: {e}", nm.name));
        assert_eq!(imp.naming, nm.name);
        let f = &imp.imported.frames[0];
        let h = f.joint(Joint::Head).position.y - f.joint(Joint::FootLeft).position.y;
        assert!(
            (1.3..2.0).contains(&h),
            "{}: head {h} m above the foot",
            nm.name
        );
        assert!(
            f.joint(Joint::HandLeft).position.x < f.joint(Joint::HandRight).position.x,
            "{}: facing the camera (its left hand on the sensor's right)",
            nm.name
        );
    }
    // A file in no naming: the error names the closest one and what it lacks.
    let p = dir.path().join("odd.bvh");
    let odd = synthetic_bvh(&NAMINGS[0], "", 0.0).replace("lhand", "PalmL");
    std::fs::write(&p, odd).unwrap();
    let e = import_with(&p, &o).err().unwrap().to_string();
    assert!(e.contains("HandLeft") && e.contains("CMU/3ds Max"), "{e}");
}

#[test]
fn an_imported_walk_stays_in_front_of_the_camera_unless_placed_by_its_first_frame() {
    use tryon::import::bvh::{import_with, BvhOptions, Placement, NAMINGS};
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("walk.bvh");
    // 4 m towards the camera: from the first frame at 2.5 m it ends behind the sensor.
    std::fs::write(&p, synthetic_bvh(&NAMINGS[0], "", 4.0)).unwrap();
    let min_z = |placement| {
        let o = BvhOptions {
            rate_hz: 30.0,
            unit: None,
            placement,
        };
        import_with(&p, &o)
            .unwrap()
            .imported
            .frames
            .iter()
            .flat_map(|f| f.joints.iter().map(|s| s.position.z))
            .fold(f32::MAX, f32::min)
    };
    assert!(
        min_z(Placement::InView) >= 0.99,
        "{}",
        min_z(Placement::InView)
    );
    assert!(min_z(Placement::FirstFrame) < 0.0);
}

/// A JSON schema as the Foxglove app's parser takes it (its rules, from Lichtblick's
/// `parseJsonSchema`): objects of booleans, strings (plain or base64), numbers, integers,
/// numeric `oneOf` enums, nested objects and arrays of any of these but arrays.
fn app_can_parse(schema: &serde_json::Value, at: &str) -> Result<(), String> {
    if schema["type"] != "object" {
        return Err(format!("{at}: not an object"));
    }
    let empty = serde_json::Map::new();
    for (k, f) in schema["properties"].as_object().unwrap_or(&empty) {
        let at = format!("{at}.{k}");
        if let Some(alts) = f["oneOf"].as_array() {
            if alts.iter().all(|a| a["const"].is_number()) {
                continue;
            }
            return Err(format!("{at}: oneOf without numbers"));
        }
        match f["type"].as_str() {
            Some("boolean" | "number" | "integer") => {}
            Some("string")
                if f["contentEncoding"].is_null() || f["contentEncoding"] == "base64" => {}
            Some("object") => app_can_parse(f, &at)?,
            Some("array") => match f["items"]["type"].as_str() {
                Some("boolean" | "number" | "integer") => {}
                Some("string") if f["items"]["contentEncoding"].is_null() => {}
                Some("object") => app_can_parse(&f["items"], &at)?,
                other => return Err(format!("{at}: array of {other:?}")),
            },
            _ => return Err(format!("{at}: type {}", f["type"])),
        }
    }
    Ok(())
}

/// Every channel's schema of an MCAP file, checked by [`app_can_parse`]; the topics.
fn check_schemas(path: &Path) -> Vec<String> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut topics = Vec::new();
    for c in summary.channels.values() {
        let s = c.schema.as_ref().expect("every channel has a schema");
        assert_eq!(s.encoding, "jsonschema", "{}", c.topic);
        let v: serde_json::Value = serde_json::from_slice(&s.data).unwrap();
        app_can_parse(&v, &s.name).unwrap_or_else(|e| panic!("{}: {e}", c.topic));
        topics.push(c.topic.clone());
    }
    topics.sort();
    topics
}

#[test]
fn a_pose_recording_has_schemas_the_foxglove_app_parses_and_a_z_up_root() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("walk.mcap");
    let frames = tryon::synth::synthesize(
        tryon::synth::Motion::Walk,
        0.5,
        30.0,
        &tryon::synth::SynthOptions {
            noise: 0.01,
            dropouts: 0.1,
            seed: 3,
        },
    );
    tryon::recording::write_recording(&p, &frames, &Default::default()).unwrap();
    assert_eq!(check_schemas(&p), ["/pose", "/tf"]);
    let (back, _) = tryon::recording::read_recording(&p).unwrap();
    assert_eq!(back.len(), frames.len());
    for (a, b) in frames.iter().zip(&back) {
        for (s, t) in a.joints.iter().zip(&b.joints) {
            assert_eq!(s.state, t.state);
            assert_eq!(s.orientation, t.orientation);
            for k in 0..3 {
                let (x, y) = (s.position[k], t.position[k]);
                assert!(x == y || (x.is_nan() && y.is_nan()), "{x} vs {y}");
            }
        }
    }
    // The root: Z up, the camera's floor (1 m below it) on z = 0.
    let tf: serde_json::Value =
        serde_json::from_slice(&tryon::recording::frame_transforms_json(&frames[0])).unwrap();
    let r = &tf["transforms"][0];
    assert_eq!(r["parent_frame_id"], tryon::recording::foxglove::ROOT_FRAME);
    assert_eq!(r["child_frame_id"], "kinect_camera");
    let q = glam::Quat::from_xyzw(
        r["rotation"]["x"].as_f64().unwrap() as f32,
        r["rotation"]["y"].as_f64().unwrap() as f32,
        r["rotation"]["z"].as_f64().unwrap() as f32,
        r["rotation"]["w"].as_f64().unwrap() as f32,
    );
    assert!((q * Vec3::Y).distance(Vec3::Z) < 1e-6);
    assert_eq!(r["translation"]["z"], 1.0);
}

/// A short headless in-process demo with `--record-out`; `None` (skipped) without an adapter.
fn demo_recording(dir: &Path, frames: u32) -> Option<PathBuf> {
    if !gate::adapter() {
        return None;
    }
    let rec = dir.join("demo.mcap");
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_tryon"))
        // Every pose stepped: a loaded machine's sim may otherwise take the last poses in
        // one step and end before the renderer draws (the demo then fails, having drawn
        // nothing).
        .args([
            "demo",
            "--in-process",
            "--headless",
            "--png-every",
            "0",
            "--every-pose",
        ])
        .args(["--width", "160", "--height", "90", "--frames"])
        .arg(frames.to_string())
        .arg("--record-out")
        .arg(&rec)
        .arg("--out")
        .arg(&out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    Some(rec)
}

#[test]
fn a_demo_recording_has_schemas_the_foxglove_app_parses_and_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let Some(rec) = demo_recording(dir.path(), 6) else {
        return;
    };
    assert_eq!(
        check_schemas(&rec),
        ["/avatar/tf", "/garment", "/garment/strain", "/pose"]
    );
    // The sim may skip poses it cannot keep up with: a step per pose it simulated.
    let steps = tryon::recording::sim_output::read_steps(&rec).unwrap();
    assert!((1..=6).contains(&steps.len()), "{} steps", steps.len());
    for s in &steps {
        assert!(s.positions.len() > 1000);
        assert_eq!(s.eta.len(), s.triangles.len());
        assert!(s.joints.is_some());
    }
    let (poses, _) = tryon::recording::read_recording(&rec).unwrap();
    assert_eq!(poses.len(), steps.len());
}

/// The shared foxglove-check tool (`../shared/tools/foxglove-check/run`, or
/// `TRYON_FOXGLOVE_CHECK`), or `None` after saying why the test skips (no tool, no node).
fn foxglove_check() -> Option<PathBuf> {
    let tool = std::env::var_os("TRYON_FOXGLOVE_CHECK")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/tools/foxglove-check/run")
        });
    if !tool.is_file() {
        return gate::skip(
            "TRYON_REQUIRE_FOXGLOVE_CHECK",
            &format!("no foxglove-check tool at {}", tool.display()),
        );
    }
    let node = Command::new("node").arg("--version").output();
    if !node.is_ok_and(|o| o.status.success()) {
        return gate::skip("TRYON_REQUIRE_FOXGLOVE_CHECK", "node is not installed");
    }
    Some(tool)
}

#[test]
fn foxglove_check_accepts_every_recording_and_a_demo_recording() {
    let Some(tool) = foxglove_check() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let synth = dir.path().join("synth.mcap");
    let frames =
        tryon::synth::synthesize(tryon::synth::Motion::Squat, 0.5, 30.0, &Default::default());
    tryon::recording::write_recording(&synth, &frames, &Default::default()).unwrap();
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
            .collect();
    files.push(synth);
    files.extend(demo_recording(dir.path(), 4));
    let o = Command::new(&tool).args(&files).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.lines().last().unwrap_or("").starts_with("ok:"), "{out}");
}

/// A Python with `websockets` (`TRYON_WS_PYTHON`, else the checks' venv), or `None` after
/// saying why the test skips.
fn ws_python() -> Option<PathBuf> {
    let py = std::env::var_os("TRYON_WS_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            let cache = std::env::var_os("XDG_CACHE_HOME")
                .map(PathBuf::from)
                .unwrap_or_else(|| {
                    PathBuf::from(std::env::var_os("HOME").unwrap_or_default()).join(".cache")
                });
            cache.join("tryon-checks-venv/bin/python")
        });
    let ok = Command::new(&py)
        .args(["-c", "import websockets"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        return gate::skip(
            "TRYON_REQUIRE_WS_CLIENT",
            &format!(
                "no Python with `websockets` at {} (set TRYON_WS_PYTHON)",
                py.display()
            ),
        );
    }
    Some(py)
}

/// Connects as a Foxglove client, subscribes to every channel and decodes what comes:
/// prints one JSON line of topics and messages per topic, the garment's glTF checked.
const WS_CLIENT: &str = r#"
import asyncio, base64, json, sys, time
import websockets
async def main(port):
    ws = None
    for _ in range(240):
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.websocket.v1"], max_size=None); break
        except Exception:
            await asyncio.sleep(0.25)
    if ws is None:
        print(json.dumps({"error": "no server"})); return
    chans, got, glb, lat = {}, {}, 0, None
    t = time.time()
    while time.time() - t < 60 and min([got.get(c, 0) for c in chans] or [0]) < 3:
        m = await asyncio.wait_for(ws.recv(), timeout=20)
        if isinstance(m, str):
            j = json.loads(m)
            if j["op"] == "advertise":
                for c in j["channels"]:
                    chans[c["id"]] = c["topic"]; json.loads(c["schema"])
                await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 100 + i, "channelId": i} for i in chans]}))
        elif m[0] == 1:
            ch = int.from_bytes(m[1:5], "little") - 100
            v = json.loads(m[13:])
            if chans[ch] in ("/garment", "/body"):
                url = v["entities"][0]["models"][0]["url"]
                glb += base64.b64decode(url.split(",", 1)[1])[:4] == b"glTF"
            if chans[ch] == "/latency":
                lat = v
            got[ch] = got.get(ch, 0) + 1
    print(json.dumps({"topics": sorted(chans.values()), "messages": {chans[c]: n for c, n in got.items()}, "glb": glb, "latency": lat}))
asyncio.run(main(int(sys.argv[1])))
"#;

#[test]
fn a_foxglove_client_subscribes_to_the_live_demo_and_decodes_every_channel_body_and_latency_included(
) {
    let Some(py) = ws_python() else {
        return;
    };
    if !gate::adapter() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // A free port: bind one, let it go, give it to the demo.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut demo = Command::new(env!("CARGO_BIN_EXE_tryon"))
        .args(["demo", "--in-process", "--headless", "--png-every", "0"])
        .args(["--width", "160", "--height", "90", "--frames", "900"])
        .arg("--out")
        .arg(dir.path().join("out"))
        .args(["--foxglove-ws", &port.to_string()])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let o = Command::new(&py)
        .args(["-c", WS_CLIENT, &port.to_string()])
        .output()
        .unwrap();
    let _ = demo.kill();
    let _ = demo.wait();
    let out = String::from_utf8_lossy(&o.stdout);
    let v: serde_json::Value = serde_json::from_str(out.trim())
        .unwrap_or_else(|_| panic!("{out}{}", String::from_utf8_lossy(&o.stderr)));
    let topics = [
        "/avatar/tf",
        "/body",
        "/garment",
        "/garment/strain",
        "/latency",
        "/pose",
    ];
    assert_eq!(v["topics"], serde_json::json!(topics), "{v}");
    for t in topics {
        assert!(v["messages"][t].as_u64().unwrap_or(0) >= 3, "{t}: {v}");
    }
    // Garment and body meshes, three of each at least.
    assert!(v["glb"].as_u64().unwrap_or(0) >= 6, "{v}");
    let lat = &v["latency"];
    let (p50, max) = (
        lat["p50_ms"].as_f64().unwrap(),
        lat["max_ms"].as_f64().unwrap(),
    );
    assert!(p50 > 0.0 && p50 <= max, "{lat}");
    assert!(lat["window"].as_u64().unwrap() >= 1, "{lat}");
}

#[test]
fn a_makehuman_garment_obj_keeps_the_garments_texture_uvs() {
    let Some(p) = gate::asset("garments/makehuman/male_casualsuit02/male_casualsuit02.mhclo")
    else {
        return;
    };
    let g = tryon::garment::load(&p, None).unwrap();
    let src = tryon::garment::obj::read_obj(&p.with_extension("obj")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("mh.obj");
    tryon::fit::output::write_obj(&g, &out).unwrap();
    let back = tryon::garment::obj::load_tryon(&out).unwrap();
    // Every vt written is one of the source's texture coordinates (0..1, not metres).
    let known: Vec<glam::Vec2> = src.uvs.clone();
    for uv in back.obj_uv().iter().flatten() {
        assert!(
            known.iter().any(|k| k.distance(*uv) < 1e-5),
            "vt {uv} is not a texture coordinate of the source"
        );
    }
    // The rest state comes back as it was (its own shape, the #r lines).
    for (a, b) in g.tri_uv.iter().zip(&back.tri_uv) {
        for k in 0..3 {
            assert!(a[k].distance(b[k]) < 1e-5);
        }
    }
}
