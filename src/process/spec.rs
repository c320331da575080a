//! The typed flags of each pipeline process, and [`PipelineSpec`], which builds every
//! child process's arguments in one place.
//!
//! `tryon capture | sim | render` parse exactly these structs (flattened into their
//! command lines), and `tryon demo` / `tryon bench latency` turn one [`PipelineSpec`]
//! into them and back into argv with `to_args`. A renamed flag therefore fails the
//! round-trip tests, not a demo at run time.

use std::path::PathBuf;

use crate::capture::Pace;

/// Flags every process of the pipeline takes.
#[derive(clap::Args, Debug, Clone, PartialEq)]
pub struct ProcessArgs {
    /// Session name, part of every shared-memory service name: two demos with different
    /// sessions on one machine do not see each other.
    #[arg(long, default_value = "tryon")]
    pub session: String,
    /// Write this process's report as JSON to this file when it ends.
    #[arg(long)]
    pub report_out: Option<PathBuf>,
    /// Stop after this many frames.
    #[arg(long, value_parser = count::<u64, 1, 1000000>)]
    pub frames: Option<u64>,
}

impl Default for ProcessArgs {
    fn default() -> Self {
        ProcessArgs {
            session: "tryon".into(),
            report_out: None,
            frames: None,
        }
    }
}

impl ProcessArgs {
    fn push_args(&self, v: &mut Vec<String>) {
        v.extend(["--session".into(), self.session.clone()]);
        if let Some(p) = &self.report_out {
            v.extend(["--report-out".into(), p.display().to_string()]);
        }
        if let Some(n) = self.frames {
            v.extend(["--frames".into(), n.to_string()]);
        }
    }
}

/// `tryon capture`: what to replay or listen to, and how fast.
#[derive(clap::Args, Debug, Clone, PartialEq)]
pub struct CaptureSpec {
    #[command(flatten)]
    pub process: ProcessArgs,
    /// Recording to replay (default: the synthetic walk in recordings/).
    #[arg(long, visible_alias = "recording", conflicts_with = "listen")]
    pub replay: Option<PathBuf>,
    /// Listen for JSON pose datagrams, e.g. udp://127.0.0.1:9870.
    #[arg(long)]
    pub listen: Option<String>,
    /// Replay pace: `recorded` (at the recording's timestamps × `--speed`) or `fast`.
    #[arg(long, default_value = "recorded", value_parser = Pace::NAMES)]
    pub pace: String,
    /// Replay speed factor for `--pace recorded`.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Start over at the end of the recording.
    #[arg(long = "loop")]
    pub looping: bool,
    /// Stop after this many seconds (0 = until the source ends or Ctrl-C).
    #[arg(long, default_value_t = 0.0)]
    pub seconds: f64,
    /// Publish without waiting for a sim to subscribe (frames may be lost at the start).
    #[arg(long)]
    pub no_wait_for_sim: bool,
}

impl Default for CaptureSpec {
    fn default() -> Self {
        CaptureSpec {
            process: ProcessArgs::default(),
            replay: None,
            listen: None,
            pace: "recorded".into(),
            speed: 1.0,
            looping: false,
            seconds: 0.0,
            no_wait_for_sim: false,
        }
    }
}

impl CaptureSpec {
    /// The replay pace these flags ask for (a speed outside (0, 1000] is refused).
    pub fn pace(&self) -> Result<Pace, String> {
        Pace::from_name(&self.pace, self.speed)
    }

    /// Sets `--pace` and `--speed` from a pace.
    pub fn set_pace(&mut self, pace: Pace) {
        let (name, speed) = pace.name_and_speed();
        self.pace = name.into();
        self.speed = speed;
    }

    /// The flags that give back this spec when parsed.
    pub fn to_args(&self) -> Vec<String> {
        let mut v = Vec::new();
        self.process.push_args(&mut v);
        if let Some(r) = &self.replay {
            v.extend(["--replay".into(), r.display().to_string()]);
        }
        if let Some(l) = &self.listen {
            v.extend(["--listen".into(), l.clone()]);
        }
        v.extend(["--pace".into(), self.pace.clone()]);
        v.extend(["--speed".into(), self.speed.to_string()]);
        if self.looping {
            v.push("--loop".into());
        }
        v.extend(["--seconds".into(), self.seconds.to_string()]);
        if self.no_wait_for_sim {
            v.push("--no-wait-for-sim".into());
        }
        v
    }
}

/// `tryon sim`: the scene and body it simulates, and how it steps.
#[derive(clap::Args, Debug, Clone, PartialEq)]
pub struct SimSpec {
    #[command(flatten)]
    pub process: ProcessArgs,
    /// Scene: a built-in name or a TOML file.
    #[arg(long, default_value = "tshirt")]
    pub scene: String,
    /// Body measurements (a preset name or key=value list).
    #[arg(long)]
    pub measurements: Option<String>,
    /// A garment file instead of the scene's garment (Berkeley OBJ or `-m.obj`,
    /// MakeHuman `.mhclo`, any OBJ).
    #[arg(long)]
    pub garment: Option<PathBuf>,
    /// Step every pose in order (deterministic replay) instead of always the newest.
    #[arg(long)]
    pub every_pose: bool,
    /// Retarget by swing alone, ignoring the sensor's joint orientations (no twist
    /// compensation: the paper's Fig. 12 without it).
    #[arg(long)]
    pub no_twist: bool,
    /// Run the sim at this fixed rate, interpolating between the last two poses.
    #[arg(long)]
    pub rate: Option<f64>,
    /// Start stepping without waiting for a renderer.
    #[arg(long)]
    pub no_wait_for_render: bool,
    /// Write the poses used, joint transforms and garment to this MCAP file.
    #[arg(long)]
    pub record_out: Option<PathBuf>,
    /// Serve the same channels live to the Foxglove app (Foxglove WebSocket protocol) on
    /// ADDR:PORT, or on loopback given only PORT.
    #[arg(long, value_name = "ADDR:PORT")]
    pub foxglove_ws: Option<String>,
    /// Real-time scheduling (SCHED_FIFO) for the sim's loop on its own core, where the
    /// OS permits it and the machine has a core to spare (a kiosk; `bench latency`).
    #[arg(long)]
    pub realtime: bool,
}

impl Default for SimSpec {
    fn default() -> Self {
        SimSpec {
            process: ProcessArgs::default(),
            scene: "tshirt".into(),
            measurements: None,
            garment: None,
            every_pose: false,
            no_twist: false,
            rate: None,
            no_wait_for_render: false,
            record_out: None,
            foxglove_ws: None,
            realtime: false,
        }
    }
}

impl SimSpec {
    /// The flags that give back this spec when parsed.
    pub fn to_args(&self) -> Vec<String> {
        let mut v = Vec::new();
        self.process.push_args(&mut v);
        v.extend(["--scene".into(), self.scene.clone()]);
        if let Some(m) = &self.measurements {
            v.extend(["--measurements".into(), m.clone()]);
        }
        if let Some(g) = &self.garment {
            v.extend(["--garment".into(), g.display().to_string()]);
        }
        if self.every_pose {
            v.push("--every-pose".into());
        }
        if self.no_twist {
            v.push("--no-twist".into());
        }
        if let Some(r) = self.rate {
            v.extend(["--rate".into(), r.to_string()]);
        }
        if self.no_wait_for_render {
            v.push("--no-wait-for-render".into());
        }
        if let Some(f) = &self.record_out {
            v.extend(["--record-out".into(), f.display().to_string()]);
        }
        if let Some(a) = &self.foxglove_ws {
            v.extend(["--foxglove-ws".into(), a.clone()]);
        }
        if self.realtime {
            v.push("--realtime".into());
        }
        v
    }
}

/// `tryon render`: where and how frames are drawn. The body it skins comes with the
/// garment's topology from the sim (no scene or measurement flags to match).
#[derive(clap::Args, Debug, Clone, PartialEq)]
pub struct RenderSpec {
    #[command(flatten)]
    pub process: ProcessArgs,
    /// Render in a window (default when a display is present).
    #[arg(long, conflicts_with = "headless")]
    pub window: bool,
    /// Render off-screen, writing PNG frames to `--out`.
    #[arg(long)]
    pub headless: bool,
    /// Folder for headless frames.
    #[arg(long, default_value = "frames")]
    pub out: PathBuf,
    /// Show every frame in order instead of the newest (frame dumps, tests).
    #[arg(long)]
    pub every_frame: bool,
    #[arg(long, default_value_t = 1280)]
    pub width: u32,
    #[arg(long, default_value_t = 720)]
    pub height: u32,
    /// Headless: write every n-th drawn frame as PNG (0 = only the contact sheet).
    #[arg(long, default_value_t = 1, value_parser = count::<u64, 0, 1000000>)]
    pub png_every: u64,
    /// Plain fabric shading instead of the stress map.
    #[arg(long)]
    pub no_stress: bool,
    /// Draw the skeleton overlay.
    #[arg(long)]
    pub skeleton: bool,
    /// A line stamped at the bottom of every frame: the acknowledgment a garment's
    /// license asks for (`tryon demo` sets the UC Berkeley Garment Library's for its
    /// garments; give it when running `tryon render` beside a sim with such a garment).
    #[arg(long)]
    pub acknowledgment: Option<String>,
}

impl Default for RenderSpec {
    fn default() -> Self {
        RenderSpec {
            process: ProcessArgs::default(),
            window: false,
            headless: false,
            out: PathBuf::from("frames"),
            every_frame: false,
            width: 1280,
            height: 720,
            png_every: 1,
            no_stress: false,
            skeleton: false,
            acknowledgment: None,
        }
    }
}

impl RenderSpec {
    /// Headless when asked, or when no display is present and no window was asked for.
    pub fn is_headless(&self) -> bool {
        self.headless || (!self.window && !display_present())
    }

    /// The flags that give back this spec when parsed.
    pub fn to_args(&self) -> Vec<String> {
        let mut v = Vec::new();
        self.process.push_args(&mut v);
        if self.window {
            v.push("--window".into());
        }
        if self.headless {
            v.push("--headless".into());
        }
        v.extend(["--out".into(), self.out.display().to_string()]);
        if self.every_frame {
            v.push("--every-frame".into());
        }
        v.extend(["--width".into(), self.width.to_string()]);
        v.extend(["--height".into(), self.height.to_string()]);
        v.extend(["--png-every".into(), self.png_every.to_string()]);
        if self.no_stress {
            v.push("--no-stress".into());
        }
        if self.skeleton {
            v.push("--skeleton".into());
        }
        if let Some(a) = &self.acknowledgment {
            v.extend(["--acknowledgment".into(), a.clone()]);
        }
        v
    }
}

/// True when a window can be opened (X11 or Wayland).
pub fn display_present() -> bool {
    std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some()
}

/// One run of the three processes: what `tryon demo` and `tryon bench latency` start.
#[derive(Debug, Clone, PartialEq)]
pub struct PipelineSpec {
    /// The shared-memory session all three join.
    pub session: String,
    /// Folder for the reports (`capture.json`, `sim.json`, `render.json`) and `frames/`.
    pub out: PathBuf,
    /// Pose recording to replay (default: the synthetic walk in recordings/).
    pub recording: Option<PathBuf>,
    /// Scene: a built-in name or a TOML file.
    pub scene: String,
    /// Body measurements (a preset name or key=value list) over the scene's.
    pub measurements: Option<String>,
    /// A garment file over the scene's garment.
    pub garment: Option<PathBuf>,
    /// Frames to run (the recording loops where it is shorter); `None`: the recording once.
    pub frames: Option<u64>,
    /// Capture as fast as possible (looping for as long as `frames` take at 30 Hz), the
    /// sim taking the newest pose each step; otherwise at the recorded pace.
    pub fast: bool,
    /// The sim steps every pose in order.
    pub every_pose: bool,
    /// Swing-only retargeting (`--no-twist`).
    pub no_twist: bool,
    /// Real-time scheduling for the sim.
    pub realtime: bool,
    /// Write what the sim produced to this MCAP file.
    pub record_out: Option<PathBuf>,
    /// Serve it live to the Foxglove app on this address (`SimSpec::foxglove_ws`).
    pub foxglove_ws: Option<String>,
    /// How the renderer draws (its `out` and `process` are set from the above).
    pub render: RenderSpec,
}

impl PipelineSpec {
    /// A run of the built-in defaults on `session` into `out`.
    pub fn new(session: &str, out: &std::path::Path) -> Self {
        PipelineSpec {
            session: session.into(),
            out: out.to_path_buf(),
            recording: None,
            scene: "tshirt".into(),
            measurements: None,
            garment: None,
            frames: None,
            fast: false,
            every_pose: false,
            no_twist: false,
            realtime: false,
            record_out: None,
            foxglove_ws: None,
            render: RenderSpec {
                headless: true,
                ..RenderSpec::default()
            },
        }
    }

    fn process(&self, name: &str) -> ProcessArgs {
        ProcessArgs {
            session: self.session.clone(),
            report_out: Some(self.report_path(name)),
            // As fast as possible, capture stops by time and the others at its end.
            frames: self.frames.filter(|_| !self.fast),
        }
    }

    /// Where process `name` (capture, sim, render) writes its report.
    pub fn report_path(&self, name: &str) -> PathBuf {
        self.out.join(format!("{name}.json"))
    }

    pub fn capture(&self) -> CaptureSpec {
        let mut c = CaptureSpec {
            process: self.process("capture"),
            replay: self.recording.clone(),
            ..CaptureSpec::default()
        };
        if self.fast {
            c.set_pace(Pace::AsFastAsPossible);
            if let Some(n) = self.frames {
                c.looping = true;
                c.seconds = n as f64 / 30.0;
            }
        } else if self.frames.is_some() {
            // At the recorded pace too: `frames` frames, the recording looped where it is
            // shorter (the built-in walk is 120 frames; a p99 of 115 is the second worst).
            c.looping = true;
        }
        c
    }

    pub fn sim(&self) -> SimSpec {
        SimSpec {
            process: self.process("sim"),
            scene: self.scene.clone(),
            measurements: self.measurements.clone(),
            garment: self.garment.clone(),
            every_pose: self.every_pose,
            no_twist: self.no_twist,
            record_out: self.record_out.clone(),
            foxglove_ws: self.foxglove_ws.clone(),
            realtime: self.realtime,
            ..SimSpec::default()
        }
    }

    pub fn render(&self) -> RenderSpec {
        RenderSpec {
            process: self.process("render"),
            out: self.out.join("frames"),
            acknowledgment: self
                .render
                .acknowledgment
                .clone()
                .or_else(|| self.garment_acknowledgment()),
            ..self.render.clone()
        }
    }

    /// The acknowledgment the sim's garment asks of every image (`--garment`, else the
    /// scene's garment file): the UC Berkeley Garment Library's, or none.
    pub fn garment_acknowledgment(&self) -> Option<String> {
        let file = match &self.garment {
            Some(g) => Some(g.clone()),
            None => crate::scene::Scene::resolve(&self.scene)
                .ok()
                .and_then(|s| s.garment.file),
        };
        file.as_deref().and_then(crate::render::acknowledgment_for)
    }
}

/// A clap value parser for a count-like flag: a whole number in `LO..=HI`. A value beyond
/// the bound is refused with the bound named, never clamped into a long run.
pub fn count<T: TryFrom<u64>, const LO: u64, const HI: u64>(s: &str) -> Result<T, String> {
    let v: u64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a whole number in {LO}..={HI}"))?;
    if !(LO..=HI).contains(&v) {
        return Err(format!("{v} is outside {LO}..={HI}"));
    }
    T::try_from(v).map_err(|_| format!("{v} does not fit this flag's type"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser, Debug)]
    struct Capture {
        #[command(flatten)]
        s: CaptureSpec,
    }
    #[derive(Parser, Debug)]
    struct Sim {
        #[command(flatten)]
        s: SimSpec,
    }
    #[derive(Parser, Debug)]
    struct Render {
        #[command(flatten)]
        s: RenderSpec,
    }

    fn argv(name: &str, args: Vec<String>) -> Vec<String> {
        std::iter::once(name.to_string()).chain(args).collect()
    }

    #[test]
    fn every_process_spec_of_a_pipeline_round_trips_through_its_arguments() {
        for fast in [false, true] {
            let mut p = PipelineSpec::new("s-1", std::path::Path::new("out dir"));
            p.recording = Some("a b.mcap".into());
            p.scene = "pants-walk".into();
            p.measurements = Some("height=1.8,chest=0.95".into());
            p.garment = Some("garments/berkeley/Garments/tshirt/isotropic/tshirt-iso.obj".into());
            p.frames = Some(90);
            p.fast = fast;
            p.every_pose = true;
            p.realtime = true;
            p.record_out = Some("rec.mcap".into());
            p.render.width = 640;
            p.render.png_every = 30;
            p.render.skeleton = true;
            let c = p.capture();
            assert_eq!(Capture::parse_from(argv("capture", c.to_args())).s, c);
            let s = p.sim();
            assert_eq!(Sim::parse_from(argv("sim", s.to_args())).s, s);
            let r = p.render();
            assert_eq!(Render::parse_from(argv("render", r.to_args())).s, r);
            // A Berkeley garment's images carry the library's line.
            assert_eq!(
                r.acknowledgment.as_deref(),
                Some(crate::render::BERKELEY_ACKNOWLEDGMENT)
            );
        }
    }

    #[test]
    fn every_flag_of_each_spec_round_trips_when_set() {
        let c = CaptureSpec {
            process: ProcessArgs {
                session: "x".into(),
                report_out: Some("r.json".into()),
                frames: Some(7),
            },
            replay: None,
            listen: Some("udp://127.0.0.1:9870".into()),
            pace: "fast".into(),
            speed: 2.5,
            looping: true,
            seconds: 1.5,
            no_wait_for_sim: true,
        };
        assert_eq!(Capture::parse_from(argv("capture", c.to_args())).s, c);
        let s = SimSpec {
            process: ProcessArgs::default(),
            scene: "a.toml".into(),
            measurements: Some("slim".into()),
            garment: Some("my shirt.mhclo".into()),
            every_pose: true,
            no_twist: true,
            rate: Some(60.0),
            no_wait_for_render: true,
            record_out: Some("o.mcap".into()),
            foxglove_ws: Some("127.0.0.1:8765".into()),
            realtime: true,
        };
        assert_eq!(Sim::parse_from(argv("sim", s.to_args())).s, s);
        let r = RenderSpec {
            process: ProcessArgs::default(),
            window: true,
            headless: false,
            out: "f".into(),
            every_frame: true,
            width: 320,
            height: 200,
            png_every: 0,
            no_stress: true,
            skeleton: true,
            acknowledgment: Some("Clothing models from somewhere".into()),
        };
        assert_eq!(Render::parse_from(argv("render", r.to_args())).s, r);
    }

    #[test]
    fn the_defaults_parse_from_no_flags() {
        assert_eq!(Capture::parse_from(["capture"]).s, CaptureSpec::default());
        assert_eq!(Sim::parse_from(["sim"]).s, SimSpec::default());
        assert_eq!(Render::parse_from(["render"]).s, RenderSpec::default());
    }

    #[test]
    fn a_fast_pipeline_loops_the_capture_for_its_frames_and_leaves_the_others_unbounded() {
        let mut p = PipelineSpec::new("s", std::path::Path::new("o"));
        p.frames = Some(300);
        p.fast = true;
        let c = p.capture();
        assert_eq!(c.pace().unwrap(), Pace::AsFastAsPossible);
        assert!(c.looping && (c.seconds - 10.0).abs() < 1e-9);
        assert_eq!(p.sim().process.frames, None);
        p.fast = false;
        assert_eq!(p.capture().pace().unwrap(), Pace::Recorded { speed: 1.0 });
        assert_eq!(p.sim().process.frames, Some(300));
    }
}
