//! The three process loops as real processes over iceoryx2 shared memory.
//!
//! The processes are this test binary started again with `TRYON_TEST_ROLE` set (the
//! ignored test `child_process_role` is their `main`): they run the real capture / sim /
//! render loops and the real transport, with small deterministic stages defined here in
//! place of the recording reader, the cloth and the renderer.

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use glam::{Vec2, Vec3};
use tryon::payload::*;
use tryon::process::capture::{run_capture, CaptureOptions, Pace};
use tryon::process::latency::LatencyCollector;
use tryon::process::render::{run_render, RenderOptions};
use tryon::process::sim::{run_sim, SimOptions};
use tryon::process::*;
use tryon::skeleton::joints::JOINT_COUNT;
use tryon::transport::shm::ShmTransport;
use tryon::transport::{Publish, Subscribe, Transport, POSE};

const GRID: usize = 8;

/// A garment of GRID×GRID vertices pulled towards the spine-shoulder joint: stateful and
/// deterministic, like the cloth it stands in for.
struct GridStages {
    pos: Vec<Vec3>,
    strain: Vec<Vec2>,
    tris: Vec<[u32; 3]>,
}

impl GridStages {
    fn new() -> Self {
        let mut tris = Vec::new();
        for r in 0..GRID - 1 {
            for c in 0..GRID - 1 {
                let i = (r * GRID + c) as u32;
                let g = GRID as u32;
                tris.push([i, i + 1, i + g]);
                tris.push([i + 1, i + g + 1, i + g]);
            }
        }
        Self {
            pos: vec![Vec3::ZERO; GRID * GRID],
            strain: vec![Vec2::ZERO; tris.len()],
            tris,
        }
    }
}

impl SimStages for GridStages {
    fn layout(&self) -> GarmentLayout {
        GarmentLayout {
            vertex_count: GRID * GRID,
            triangles: self.tris.clone(),
            avatar: AvatarDescriptor::default(),
        }
    }

    fn step(&mut self, pose: &PosePayload, dt: f32) -> StepOutput<'_> {
        let target = pose.position(20);
        let k = 1.0 - (-8.0 * dt).exp();
        for (i, p) in self.pos.iter_mut().enumerate() {
            let rest = Vec3::new((i % GRID) as f32 * 0.05, -((i / GRID) as f32) * 0.05, 0.1);
            *p += (target + rest - *p) * k;
        }
        for (t, s) in self.tris.iter().zip(self.strain.iter_mut()) {
            let e = self.pos[t[1] as usize].distance(self.pos[t[0] as usize]) / 0.05 - 1.0;
            *s = Vec2::new(e, -e * 0.5);
        }
        let positions: [Vec3; JOINT_COUNT] = std::array::from_fn(|j| pose.position(j));
        StepOutput {
            body: BodyPayload::from_joints(pose.body_id, &positions, &[glam::Quat::IDENTITY; 25]),
            positions: &self.pos,
            strain: &self.strain,
        }
    }
}

/// `frames` poses 1/30 s apart on the recording timeline, swaying around x = `x`.
struct SwaySource {
    i: u64,
    frames: u64,
    x: f32,
}

impl PoseSource for SwaySource {
    fn poll(&mut self) -> std::result::Result<SourcePoll, StageError> {
        if self.i >= self.frames {
            return Ok(SourcePoll::End);
        }
        let i = self.i as f32;
        let mut p = PosePayload {
            body_id: 7,
            tracking: [TRACKING_TRACKED; JOINT_COUNT],
            ..PosePayload::default()
        };
        for j in 0..JOINT_COUNT {
            let s = (0.2 * i + j as f32).sin();
            p.positions[j] = [
                self.x + 0.3 * s,
                1.0 + 0.02 * j as f32,
                0.3 * (0.2 * i).cos(),
            ];
        }
        let f = PoseFrameData {
            time_ns: self.i * 33_333_333,
            bodies: vec![p],
        };
        self.i += 1;
        Ok(SourcePoll::Frame(f))
    }
}

/// Keeps every frame shown: (sequence, positions).
#[derive(Default)]
struct Collect {
    frames: Vec<(u64, Vec<[f32; 3]>)>,
}

impl FrameSink for Collect {
    fn show(&mut self, f: &RenderFrame<'_>) -> std::result::Result<bool, StageError> {
        assert_eq!(f.triangles.len(), 2 * (GRID - 1) * (GRID - 1));
        self.frames
            .push((f.header.sequence, f.garment.positions.to_vec()));
        // The first frame shown, for tests that must act mid-stream.
        let marker = env("TRYON_TEST_SHOWN");
        if self.frames.len() == 1 && !marker.is_empty() {
            std::fs::write(marker, b"1").unwrap();
        }
        Ok(true)
    }
}

fn env(name: &str) -> String {
    std::env::var(name).unwrap_or_default()
}

fn env_num(name: &str, default: f64) -> f64 {
    env(name).parse().unwrap_or(default)
}

/// The `main` of the child processes; does nothing unless started by `spawn_role`.
#[test]
#[ignore = "entry point of the child processes the other tests start"]
fn child_process_role() {
    let role = env("TRYON_TEST_ROLE");
    if role.is_empty() {
        return;
    }
    let session = env("TRYON_TEST_SESSION");
    let out = PathBuf::from(env("TRYON_TEST_OUT"));
    let every = env("TRYON_TEST_EVERY") == "1";
    let stop = stop_flag();
    let t = ShmTransport::new(&session, &format!("{role}-{}", std::process::id())).unwrap();
    let report = match role.as_str() {
        "capture" => {
            let mut src = SwaySource {
                i: 0,
                frames: env_num("TRYON_TEST_FRAMES", 30.0) as u64,
                x: env_num("TRYON_TEST_X", 0.0) as f32,
            };
            let opts = CaptureOptions {
                pace: Pace::Recorded {
                    speed: env_num("TRYON_TEST_SPEED", 1.0),
                },
                ..CaptureOptions::default()
            };
            serde_json::to_value(run_capture(&t, &mut src, &opts, &stop).unwrap()).unwrap()
        }
        "sim" => {
            let realtime = env("TRYON_TEST_REALTIME") == "1";
            let opts = SimOptions {
                every_pose: every,
                wait_for_render: env("TRYON_TEST_NO_RENDER") != "1",
                spin_wait: realtime,
                fifo_steps: realtime,
                ..SimOptions::default()
            };
            let r = run_sim(&t, &mut GridStages::new(), &opts, &stop).unwrap();
            serde_json::to_value(r).unwrap()
        }
        "render" => {
            let mut sink = Collect::default();
            let opts = RenderOptions {
                every_frame: every,
                max_frames: None,
            };
            let mut lat = LatencyCollector::default();
            let r = run_render(&t, &mut sink, &opts, &stop, &mut lat).unwrap();
            serde_json::json!({"report": r, "frames": sink.frames, "latency": lat.report()})
        }
        other => panic!("unknown role {other}"),
    };
    std::fs::write(&out, serde_json::to_string(&report).unwrap()).unwrap();
}

struct Role {
    name: String,
    child: Child,
    out: PathBuf,
}

fn spawn_role(dir: &Path, session: &str, role: &str, tag: &str, vars: &[(&str, &str)]) -> Role {
    let out = dir.join(format!("{role}{tag}.json"));
    let child = Command::new(std::env::current_exe().unwrap())
        .args(["child_process_role", "--exact", "--ignored", "--nocapture"])
        .args(["--test-threads", "1"])
        .env("TRYON_TEST_ROLE", role)
        .env("TRYON_TEST_SESSION", session)
        .env("TRYON_TEST_OUT", &out)
        .envs(vars.iter().copied())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    Role {
        name: format!("{role}{tag}"),
        child,
        out,
    }
}

impl Role {
    /// Waits for a clean exit (status 0) and returns the report the role wrote.
    fn finish(mut self, within: Duration) -> serde_json::Value {
        let t0 = Instant::now();
        loop {
            if let Some(st) = self.child.try_wait().unwrap() {
                assert!(st.success(), "{} exited with {st}", self.name);
                break;
            }
            if t0.elapsed() > within {
                let _ = self.child.kill();
                panic!("{} did not finish within {within:?}", self.name);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let text = std::fs::read_to_string(&self.out).unwrap();
        serde_json::from_str(&text).unwrap()
    }

    fn signal(&self, sig: i32) {
        // SAFETY: kill(2) on a child this test started and has not reaped.
        unsafe { libc::kill(self.child.id() as i32, sig) };
    }
}

use libc::{SIGINT, SIGKILL};

/// Waits (up to 60 s) until the renderer started with `TRYON_TEST_SHOWN = marker` has
/// shown a frame: killing or interrupting the roles before that would test their start-up,
/// which on a loaded machine takes longer than any fixed wait.
fn wait_until_shown(marker: &Path) {
    wait_for("a frame to reach the renderer", || marker.exists());
}

/// Polls `ready` until it holds. A wait for a condition, not a timing: the limit
/// ([`WITHIN`]) only turns a hang into a failure.
fn wait_for(what: &str, mut ready: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !ready() {
        if t0.elapsed() > WITHIN {
            panic!("hung: waited {WITHIN:?} for {what}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn session(name: &str) -> String {
    format!("t-{name}-{}", std::process::id())
}

fn frames_of(render: &serde_json::Value) -> Vec<(u64, Vec<[f32; 3]>)> {
    serde_json::from_value(render["frames"].clone()).unwrap()
}

const WITHIN: Duration = Duration::from_secs(60);

#[test]
fn frames_flow_from_capture_through_sim_to_render_and_all_three_exit_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let s = session("flow");
    let every = [("TRYON_TEST_EVERY", "1")];
    // Any start order: the renderer last, the capture first.
    let capture = spawn_role(
        dir.path(),
        &s,
        "capture",
        "",
        &[("TRYON_TEST_FRAMES", "40"), ("TRYON_TEST_SPEED", "4")],
    );
    std::thread::sleep(Duration::from_millis(200));
    let sim = spawn_role(dir.path(), &s, "sim", "", &every);
    std::thread::sleep(Duration::from_millis(200));
    let render = spawn_role(dir.path(), &s, "render", "", &every);
    let c = capture.finish(WITHIN);
    let si = sim.finish(WITHIN);
    let r = render.finish(WITHIN);
    assert_eq!(c["frames_published"], 40);
    assert_eq!(si["frames_published"], 40);
    assert_eq!(si["end_of_stream"], true);
    assert_eq!(si["rejected"]["count"], 0);
    let frames = frames_of(&r);
    let seqs: Vec<u64> = frames.iter().map(|f| f.0).collect();
    assert_eq!(seqs, (0..40).collect::<Vec<_>>());
    assert_eq!(r["report"]["end_of_stream"], true);
    assert_eq!(r["latency"]["end_to_end"]["count"], 40);
    assert!(
        r["latency"]["hops"]["sim->render"]["p50_us"]
            .as_f64()
            .unwrap()
            > 0.0
    );
}

/// Runs the same source and stages through the in-process transport on threads.
fn in_process_frames(frames: u64) -> Vec<(u64, Vec<[f32; 3]>)> {
    let mut opts = PipelineOptions::default();
    opts.capture.pace = Pace::Recorded { speed: 4.0 }; // as the processes run it
    opts.sim.every_pose = true;
    opts.sim.wait_for_render = true;
    opts.render.every_frame = true;
    let mut sink = Collect::default();
    let stop = std::sync::atomic::AtomicBool::new(false);
    let r = run_pipeline_in_process(
        "inproc",
        &mut SwaySource {
            i: 0,
            frames,
            x: 0.0,
        },
        &mut GridStages::new(),
        &mut sink,
        &opts,
        &stop,
    )
    .unwrap();
    assert!(r.render.end_of_stream);
    sink.frames
}

/// The garment frames of a 30-frame run of the three processes (every frame in order);
/// `sim_env` adds to the sim's environment.
fn three_process_frames(tag: &str, sim_env: &[(&str, &str)]) -> Vec<(u64, Vec<[f32; 3]>)> {
    let dir = tempfile::tempdir().unwrap();
    let s = session(tag);
    let every = ("TRYON_TEST_EVERY", "1");
    let render = spawn_role(dir.path(), &s, "render", "", &[every]);
    let sim_env: Vec<_> = std::iter::once(every)
        .chain(sim_env.iter().copied())
        .collect();
    let sim = spawn_role(dir.path(), &s, "sim", "", &sim_env);
    let capture = spawn_role(
        dir.path(),
        &s,
        "capture",
        "",
        &[("TRYON_TEST_FRAMES", "30"), ("TRYON_TEST_SPEED", "4")],
    );
    capture.finish(WITHIN);
    sim.finish(WITHIN);
    frames_of(&render.finish(WITHIN))
}

#[test]
fn the_in_process_run_gives_the_same_garment_positions_as_the_three_processes() {
    let shm = three_process_frames("same", &[]);
    let threads = in_process_frames(30);
    assert_eq!(shm.len(), 30);
    assert_eq!(threads.len(), 30);
    // Bit-identical: the transport changes nothing, and dt comes from capture timestamps.
    assert_eq!(shm, threads);
    assert_ne!(shm[0].1, shm[29].1, "the garment moved");
}

#[test]
fn a_sim_that_busy_waits_and_steps_in_sched_fifo_gives_the_same_frames() {
    // `tryon sim --realtime`: no sleep between poses, each step in SCHED_FIFO where
    // permitted (where not, the steps run in normal scheduling: same frames).
    let shm = three_process_frames("rt", &[("TRYON_TEST_REALTIME", "1")]);
    assert_eq!(shm.len(), 30);
    assert_eq!(shm, in_process_frames(30));
}

#[test]
fn a_killed_sim_restarted_resumes_the_stream() {
    let dir = tempfile::tempdir().unwrap();
    let s = session("killsim");
    let shown = dir.path().join("shown");
    let marker = [("TRYON_TEST_SHOWN", shown.to_str().unwrap())];
    let render = spawn_role(dir.path(), &s, "render", "", &marker);
    let sim = spawn_role(dir.path(), &s, "sim", "1", &[]);
    // 120 frames at 60 Hz: 2 s.
    let capture = spawn_role(
        dir.path(),
        &s,
        "capture",
        "",
        &[("TRYON_TEST_FRAMES", "120"), ("TRYON_TEST_SPEED", "1")],
    );
    // Mid-stream: once the first sim's frames reach the renderer.
    wait_until_shown(&shown);
    sim.signal(SIGKILL);
    let mut sim = sim;
    sim.child.wait().unwrap();
    std::thread::sleep(Duration::from_millis(200));
    let sim2 = spawn_role(dir.path(), &s, "sim", "2", &[]);
    capture.finish(WITHIN);
    let s2 = sim2.finish(WITHIN);
    let r = render.finish(WITHIN);
    assert!(s2["frames_published"].as_u64().unwrap() > 10, "{s2}");
    let seqs: Vec<u64> = frames_of(&r).iter().map(|f| f.0).collect();
    let gap = seqs.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
    assert!(seqs.first().is_some_and(|&f| f < 30), "{seqs:?}");
    assert!(seqs.last().is_some_and(|&l| l > 110), "{seqs:?}");
    assert!(gap >= 5, "the kill should show as a gap: {seqs:?}");
    assert_eq!(r["report"]["end_of_stream"], true);
}

#[test]
fn a_killed_renderer_restarted_gets_the_triangle_list_again_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let s = session("killrender");
    let shown = dir.path().join("shown");
    let marker = [("TRYON_TEST_SHOWN", shown.to_str().unwrap())];
    let render = spawn_role(dir.path(), &s, "render", "1", &marker);
    let sim = spawn_role(dir.path(), &s, "sim", "", &[]);
    let capture = spawn_role(
        dir.path(),
        &s,
        "capture",
        "",
        &[("TRYON_TEST_FRAMES", "120"), ("TRYON_TEST_SPEED", "1")],
    );
    // Mid-stream: once the first renderer has shown a frame.
    wait_until_shown(&shown);
    render.signal(SIGKILL);
    let mut render = render;
    render.child.wait().unwrap();
    let render2 = spawn_role(dir.path(), &s, "render", "2", &[]);
    capture.finish(WITHIN);
    sim.finish(WITHIN);
    let r = render2.finish(WITHIN);
    let frames = frames_of(&r);
    assert!(
        frames.len() > 20,
        "{} frames after the restart",
        frames.len()
    );
    assert!(frames.last().unwrap().0 > 110);
    assert_eq!(r["report"]["frames_before_topology"], 0);
}

#[test]
fn two_sessions_side_by_side_do_not_mix() {
    let dir = tempfile::tempdir().unwrap();
    let (sa, sb) = (session("mixa"), session("mixb"));
    let ta = ShmTransport::new(&sa, "probe").unwrap();
    let tb = ShmTransport::new(&sb, "probe").unwrap();
    let mut suba = ta.subscriber(POSE, true).unwrap();
    let mut subb = tb.subscriber(POSE, true).unwrap();
    let vars = |x: &'static str| {
        [
            ("TRYON_TEST_FRAMES", "20"),
            ("TRYON_TEST_SPEED", "4"),
            ("TRYON_TEST_X", x),
        ]
    };
    let ca = spawn_role(dir.path(), &sa, "capture", "a", &vars("5"));
    let cb = spawn_role(dir.path(), &sb, "capture", "b", &vars("-5"));
    let mut seen = [Vec::new(), Vec::new()];
    let mut ended = [false, false];
    let t0 = Instant::now();
    while !(ended[0] && ended[1]) && t0.elapsed() < WITHIN {
        for (k, sub) in [&mut suba, &mut subb].into_iter().enumerate() {
            while let Some((eos, xs)) = sub
                .receive_next(|h, b| {
                    (
                        h.is_end_of_stream(),
                        b.iter().map(|p| p.positions[0][0]).collect::<Vec<_>>(),
                    )
                })
                .unwrap()
            {
                ended[k] |= eos;
                seen[k].extend(xs);
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    ca.finish(WITHIN);
    cb.finish(WITHIN);
    assert_eq!((seen[0].len(), seen[1].len()), (20, 20));
    assert!(
        seen[0].iter().all(|&x| (4.0..6.0).contains(&x)),
        "{:?}",
        seen[0]
    );
    assert!(
        seen[1].iter().all(|&x| (-6.0..-4.0).contains(&x)),
        "{:?}",
        seen[1]
    );
}

#[test]
fn malformed_poses_are_rejected_and_counted_and_the_sim_carries_on() {
    let dir = tempfile::tempdir().unwrap();
    let s = session("bad");
    let t = ShmTransport::new(&s, "forger").unwrap();
    let mut publisher = t.publisher(POSE, MAX_BODIES).unwrap();
    let sim = spawn_role(
        dir.path(),
        &s,
        "sim",
        "",
        &[("TRYON_TEST_EVERY", "1"), ("TRYON_TEST_NO_RENDER", "1")],
    );
    wait_for("the sim to subscribe", || publisher.subscriber_count() > 0);
    let good = PosePayload {
        tracking: [TRACKING_TRACKED; JOINT_COUNT],
        ..PosePayload::default()
    };
    let h = |seq: u64| FrameHeader {
        sequence: seq,
        capture_time_ns: seq * 33_000_000,
        body_count: 1,
        ..FrameHeader::default()
    };
    let mut nan = good;
    nan.positions[4][2] = f32::NAN;
    let mut state = good;
    state.tracking[3] = 9;
    let send = |p: &mut dyn Publish<PosePayload>, h: FrameHeader, b: &[PosePayload]| {
        p.send(&h, &[b]).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    };
    send(&mut publisher, h(0), &[good]);
    send(
        &mut publisher,
        FrameHeader {
            layout_version: 7,
            ..h(1)
        },
        &[good],
    );
    send(&mut publisher, h(2), &[nan]);
    send(
        &mut publisher,
        FrameHeader {
            body_count: 2,
            ..h(3)
        },
        &[good],
    );
    send(&mut publisher, h(4), &[state]);
    send(&mut publisher, FrameHeader { magic: 0, ..h(5) }, &[good]);
    for seq in 6..10 {
        send(&mut publisher, h(seq), &[good]);
    }
    let eos = FrameHeader {
        flags: FLAG_END_OF_STREAM,
        body_count: 0,
        ..h(10)
    };
    send(&mut publisher, eos, &[]);
    let r = sim.finish(WITHIN);
    assert_eq!(r["rejected"]["count"], 5, "{r}");
    assert_eq!(r["frames_published"], 5, "{r}");
    let first: Vec<String> = serde_json::from_value(r["rejected"]["first"].clone()).unwrap();
    assert!(first[0].contains("layout version 7"), "{first:?}");
    assert!(first[1].contains("positions[14]"), "{first:?}");
}

#[test]
fn ctrl_c_ends_every_process_cleanly_with_its_report() {
    let dir = tempfile::tempdir().unwrap();
    let s = session("sigint");
    let shown = dir.path().join("shown");
    let marker = [("TRYON_TEST_SHOWN", shown.to_str().unwrap())];
    let render = spawn_role(dir.path(), &s, "render", "", &marker);
    let sim = spawn_role(dir.path(), &s, "sim", "", &[]);
    let capture = spawn_role(
        dir.path(),
        &s,
        "capture",
        "",
        &[("TRYON_TEST_FRAMES", "100000")],
    );
    wait_until_shown(&shown);
    for r in [&capture, &sim, &render] {
        r.signal(SIGINT);
    }
    let quick = Duration::from_secs(5);
    let c = capture.finish(quick);
    let si = sim.finish(quick);
    let r = render.finish(quick);
    assert_eq!(c["stopped_by_signal"], true);
    assert_eq!(si["stopped_by_signal"], true);
    assert_eq!(r["report"]["stopped_by_signal"], true);
    assert!(r["report"]["frames_shown"].as_u64().unwrap() > 0, "{r}");
}

/// Starts render, sim and capture (20 frames, every one shown) in `session` and returns
/// the sequence numbers the renderer got, once all three have exited cleanly.
fn short_stream(dir: &Path, session: &str) -> Vec<u64> {
    let every = [("TRYON_TEST_EVERY", "1")];
    let render = spawn_role(dir, session, "render", "2", &every);
    let sim = spawn_role(dir, session, "sim", "2", &every);
    let short = [("TRYON_TEST_FRAMES", "20"), ("TRYON_TEST_SPEED", "4")];
    let capture = spawn_role(dir, session, "capture", "2", &short);
    capture.finish(WITHIN);
    sim.finish(WITHIN);
    let r = render.finish(WITHIN);
    frames_of(&r).iter().map(|f| f.0).collect()
}

#[test]
fn after_all_three_are_killed_a_new_start_in_the_same_session_runs_normally() {
    let dir = tempfile::tempdir().unwrap();
    let s = session("killall");
    let frames = [("TRYON_TEST_FRAMES", "100000")];
    let shown = dir.path().join("shown");
    let marker = [("TRYON_TEST_SHOWN", shown.to_str().unwrap())];
    let first = [
        spawn_role(dir.path(), &s, "render", "1", &marker),
        spawn_role(dir.path(), &s, "sim", "1", &[]),
        spawn_role(dir.path(), &s, "capture", "1", &frames),
    ];
    // Mid-stream: a process killed while it creates its services leaves them half made
    // (iceoryx2 then reports HangsInCreation to the next start; see the README).
    wait_until_shown(&shown);
    for mut r in first {
        r.signal(SIGKILL);
        r.child.wait().unwrap();
    }
    // The dead nodes' shared memory is still there; the new nodes remove it.
    let seqs = short_stream(dir.path(), &s);
    assert_eq!(seqs, (0..20).collect::<Vec<_>>());
}

#[test]
fn a_service_left_half_made_by_a_process_killed_while_creating_it_does_not_block_the_next_start() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let s = session("halfmade");
    let prefix = format!("tryon/{s}/");
    let sim = spawn_role(dir.path(), &s, "sim", "1", &[]);
    let mut files = Vec::new();
    wait_for("the sim to make its services", || {
        files = tryon::transport::shm::static_config_files(&prefix);
        files.len() >= 4
    });
    let made: Vec<(PathBuf, String)> = files
        .iter()
        .map(|f| (f.clone(), std::fs::read_to_string(f).unwrap()))
        .collect();
    sim.signal(SIGKILL);
    let mut child = sim.child;
    child.wait().unwrap();
    // A new node removes the dead sim's services; then put back what a kill inside
    // iceoryx2's service creation leaves: the static config alone (no shared memory yet),
    // still owner read-write (it turns read-only once the service is made), from a while ago.
    drop(ShmTransport::new(&s, "cleaner").unwrap());
    let then = std::time::SystemTime::now() - Duration::from_secs(5);
    for (f, text) in &made {
        std::fs::write(f, text).unwrap();
        std::fs::set_permissions(f, std::fs::Permissions::from_mode(0o600)).unwrap();
        std::fs::File::options()
            .write(true)
            .open(f)
            .unwrap()
            .set_modified(then)
            .unwrap();
    }
    let seqs = short_stream(dir.path(), &s);
    assert_eq!(
        seqs,
        (0..20).collect::<Vec<_>>(),
        "{} half-made services",
        made.len()
    );
}

#[test]
fn malformed_garment_frames_are_rejected_by_the_renderer_which_carries_on() {
    let dir = tempfile::tempdir().unwrap();
    let s = session("badgarment");
    let t = ShmTransport::new(&s, "forger").unwrap();
    let stages = GridStages::new();
    let (nv, tris) = (GRID * GRID, stages.tris.clone());
    let id = topology_id(nv, &tris);
    let mut topo = t
        .publisher(tryon::transport::TOPOLOGY, AVATAR_WORDS + 3 * tris.len())
        .unwrap();
    let len = garment_slice_len(nv, tris.len());
    let mut garment = t.publisher(tryon::transport::GARMENT, len + 8).unwrap();
    let render = spawn_role(dir.path(), &s, "render", "", &[("TRYON_TEST_EVERY", "1")]);
    wait_for("the renderer to subscribe", || {
        garment.subscriber_count() > 0
    });
    let h = |seq: u64| FrameHeader {
        sequence: seq,
        vertex_count: nv as u32,
        triangle_count: tris.len() as u32,
        topology_id: id,
        ..FrameHeader::default()
    };
    let topology = topology_slice(&AvatarDescriptor::default(), &tris);
    topo.send(&h(0), &[&topology]).unwrap();
    topo.update_connections().unwrap();
    std::thread::sleep(Duration::from_millis(50));
    let good = vec![0.25f32; len];
    let mut nan = good.clone();
    nan[3 * nv + 1] = f32::NAN; // strain of triangle 0
    let send = |p: &mut dyn Publish<f32>, h: FrameHeader, d: &[f32]| {
        p.send(&h, &[d]).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    };
    send(&mut garment, h(1), &good);
    send(&mut garment, h(2), &nan);
    send(
        &mut garment,
        FrameHeader {
            vertex_count: 3,
            ..h(3)
        },
        &good,
    );
    send(
        &mut garment,
        FrameHeader {
            topology_id: 1,
            ..h(4)
        },
        &good,
    );
    send(&mut garment, h(5), &good[..len - 2]);
    send(&mut garment, h(6), &good);
    let eos = FrameHeader {
        flags: FLAG_END_OF_STREAM,
        ..FrameHeader::default()
    };
    send(&mut garment, eos, &[]);
    let r = render.finish(WITHIN);
    assert_eq!(r["report"]["rejected"]["count"], 4, "{r}");
    let seqs: Vec<u64> = frames_of(&r).iter().map(|f| f.0).collect();
    assert_eq!(seqs, vec![1, 6]);
}

#[test]
fn a_fixed_rate_sim_steps_more_often_than_poses_arrive() {
    let mut opts = PipelineOptions::default();
    opts.capture.pace = Pace::Recorded { speed: 1.0 };
    opts.sim.rate_hz = Some(120.0);
    opts.sim.wait_for_render = true;
    let mut sink = Collect::default();
    let stop = std::sync::atomic::AtomicBool::new(false);
    let mut src = SwaySource {
        i: 0,
        frames: 15, // 0.5 s at 30 Hz
        x: 0.0,
    };
    let r = run_pipeline_in_process(
        "rate",
        &mut src,
        &mut GridStages::new(),
        &mut sink,
        &opts,
        &stop,
    )
    .unwrap();
    assert_eq!(r.capture.frames_published, 15);
    assert!(r.sim.frames_published > 20, "{:?}", r.sim);
    assert!(r.render.gaps.repeats > 0, "{:?}", r.render.gaps);
}
