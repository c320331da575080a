//! `tryon record | import | inspect | capture | bench pose`: the pose-stream commands.

use crate::clean::{CleanConfig, CleanStats, Cleaner};
use crate::import;
use crate::pose::{PoseFrame, TrackingState};
use crate::process::source::{ReplaySource, UdpSource};
use crate::process::spec::CaptureSpec;
use crate::recording::{write_recording, PoseReader, RecordingMeta};
use crate::skeleton::retarget::{RestSkeleton, RetargetOptions, Retargeter};
use crate::skeleton::JOINT_COUNT;
use crate::synth::{synthesize, Motion, SynthOptions};
use anyhow::{bail, Context};
use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Parser)]
#[command(about = "Record a synthetic motion to an MCAP pose recording")]
struct RecordArgs {
    #[command(subcommand)]
    what: RecordWhat,
}

#[derive(Subcommand)]
enum RecordWhat {
    /// A built-in synthetic motion.
    Synth {
        #[arg(long, value_enum)]
        motion: Motion,
        /// Duration, seconds.
        #[arg(long, default_value_t = 5.0)]
        seconds: f32,
        #[arg(long)]
        out: PathBuf,
        /// Frame rate, Hz.
        #[arg(long, default_value_t = 30.0)]
        rate: f32,
        /// Position noise, standard deviation in metres.
        #[arg(long, default_value_t = 0.0)]
        noise: f32,
        /// Per-joint probability of a dropout (not tracked) and of an inferred joint.
        #[arg(long, default_value_t = 0.0)]
        dropouts: f32,
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
}

fn check_range(name: &str, v: f32, lo: f32, hi: f32) -> anyhow::Result<()> {
    if !(v.is_finite() && v >= lo && v <= hi) {
        bail!("--{name} {v} is outside {lo}..={hi}");
    }
    Ok(())
}

pub fn record(argv: Vec<String>) -> anyhow::Result<()> {
    let a: RecordArgs = super::parse(argv)?;
    let RecordWhat::Synth {
        motion,
        seconds,
        out,
        rate,
        noise,
        dropouts,
        seed,
    } = a.what;
    check_range("seconds", seconds, 0.01, 3600.0)?;
    check_range("rate", rate, 1.0, 1000.0)?;
    check_range("noise", noise, 0.0, 0.5)?;
    check_range("dropouts", dropouts, 0.0, 1.0)?;
    let opt = SynthOptions {
        noise,
        dropouts,
        seed,
    };
    let frames = synthesize(motion, seconds, rate, &opt);
    let meta = RecordingMeta {
        source: format!("synth {motion} seconds {seconds} rate {rate} noise {noise} dropouts {dropouts} seed {seed}"),
        rate_hz: rate,
    };
    write_recording(&out, &frames, &meta)?;
    eprintln!(
        "wrote {} frames of {motion} to {}",
        frames.len(),
        out.display()
    );
    Ok(())
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Format {
    KinectCsv,
    Keraal,
    Bvh,
}

#[derive(Parser)]
#[command(about = "Import a Kinect v2 CSV, KERAAL text or BVH capture into MCAP")]
struct ImportArgs {
    #[arg(value_enum)]
    format: Format,
    input: PathBuf,
    #[arg(long)]
    out: PathBuf,
    /// Frame rate, Hz: the rate of KERAAL files (no timestamps), the resampling rate of BVH.
    #[arg(long, default_value_t = 30.0)]
    rate: f32,
    /// BVH only: metres per file unit (default: guessed from the skeleton's height).
    #[arg(long)]
    unit: Option<f32>,
}

pub fn import(argv: Vec<String>) -> anyhow::Result<()> {
    let a: ImportArgs = super::parse(argv)?;
    check_range("rate", a.rate, 1.0, 1000.0)?;
    let imp = match a.format {
        Format::KinectCsv => import::kinect_csv::import(&a.input)?,
        Format::Keraal => import::keraal::import(&a.input, a.rate)?,
        Format::Bvh => import::bvh::import(&a.input, a.rate, a.unit)?,
    };
    let meta = RecordingMeta {
        source: format!(
            "{} {}",
            a.format
                .to_possible_value()
                .map(|v| v.get_name().to_string())
                .unwrap_or_default(),
            a.input.display()
        ),
        rate_hz: imp.rate_hz,
    };
    write_recording(&a.out, &imp.frames, &meta)?;
    eprintln!(
        "imported {} frames ({:.1} Hz) from {} to {}",
        imp.frames.len(),
        imp.rate_hz,
        a.input.display(),
        a.out.display()
    );
    Ok(())
}

#[derive(Parser)]
#[command(about = "Summarise an MCAP pose recording")]
struct InspectArgs {
    file: PathBuf,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

/// What `tryon inspect` reports.
#[derive(Debug, serde::Serialize)]
pub struct Inspection {
    pub file: String,
    pub source: String,
    pub frames: usize,
    pub duration_s: f64,
    pub rate_hz: f64,
    pub joints: usize,
    pub has_orientations: bool,
    pub frames_with_orientations: usize,
    pub tracked: u64,
    pub inferred: u64,
    pub not_tracked: u64,
    pub non_finite_values: u64,
    /// Intervals longer than 1.5 × the median frame interval.
    pub gaps: usize,
    pub longest_gap_s: f64,
    /// Frames the cleaner would drop (duplicate/out-of-order timestamps, too few joints).
    pub rejected_frames: u64,
    pub clean: CleanStats,
}

pub fn inspect_frames(file: &Path, source: &str, frames: &[PoseFrame]) -> Inspection {
    let mut dts: Vec<u64> = frames
        .windows(2)
        .map(|w| w[1].timestamp_ns.saturating_sub(w[0].timestamp_ns))
        .collect();
    let duration_ns = match (frames.first(), frames.last()) {
        (Some(a), Some(b)) => b.timestamp_ns.saturating_sub(a.timestamp_ns),
        _ => 0,
    };
    let mut sorted = dts.clone();
    sorted.sort_unstable();
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0);
    let rate_hz = if median > 0 { 1e9 / median as f64 } else { 0.0 };
    dts.retain(|&d| median > 0 && d as f64 > 1.5 * median as f64);
    let (mut tracked, mut inferred, mut not_tracked, mut nonfinite) = (0, 0, 0, 0);
    for f in frames {
        for s in &f.joints {
            match s.state {
                TrackingState::Tracked => tracked += 1,
                TrackingState::Inferred => inferred += 1,
                TrackingState::NotTracked => not_tracked += 1,
            }
            if !s.position.is_finite() {
                nonfinite += 1;
            }
        }
    }
    let mut c = Cleaner::new(CleanConfig::default());
    for f in frames {
        c.clean(*f);
    }
    let with_o = frames.iter().filter(|f| f.has_orientations()).count();
    Inspection {
        file: file.display().to_string(),
        source: source.to_string(),
        frames: frames.len(),
        duration_s: duration_ns as f64 * 1e-9,
        rate_hz,
        joints: JOINT_COUNT,
        has_orientations: with_o > 0,
        frames_with_orientations: with_o,
        tracked,
        inferred,
        not_tracked,
        non_finite_values: nonfinite,
        gaps: dts.len(),
        longest_gap_s: dts.iter().max().copied().unwrap_or(0) as f64 * 1e-9,
        rejected_frames: c.stats.dropped(),
        clean: c.stats,
    }
}

pub fn inspect(argv: Vec<String>) -> anyhow::Result<()> {
    let a: InspectArgs = super::parse(argv)?;
    let r = PoseReader::open(&a.file)?;
    let frames = r.read_all()?;
    let i = inspect_frames(&a.file, &r.meta().source, &frames);
    if a.json {
        println!("{}", serde_json::to_string(&i)?);
    } else {
        println!("{}", i.file);
        println!("  source            {}", i.source);
        println!("  frames            {}", i.frames);
        println!("  duration          {:.3} s", i.duration_s);
        println!("  rate              {:.2} Hz", i.rate_hz);
        println!("  joints            {}", i.joints);
        println!(
            "  orientations      {} ({} frames)",
            if i.has_orientations { "yes" } else { "no" },
            i.frames_with_orientations
        );
        println!(
            "  joint states      tracked {}, inferred {}, not tracked {}",
            i.tracked, i.inferred, i.not_tracked
        );
        println!("  non-finite values {}", i.non_finite_values);
        println!(
            "  gaps              {} (longest {:.3} s)",
            i.gaps, i.longest_gap_s
        );
        println!("  rejected frames   {}", i.rejected_frames);
    }
    Ok(())
}

#[derive(Parser)]
#[command(about = "Replay an MCAP pose recording or listen for UDP pose frames; clean; publish")]
struct CaptureArgs {
    #[command(flatten)]
    spec: CaptureSpec,
    /// Same as `--pace fast`.
    #[arg(long)]
    as_fast_as_possible: bool,
    /// Print the final summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

/// `tryon capture`: the capture process. Publishes cleaned poses on `--session` over
/// shared memory (waiting for a sim unless `--no-wait-for-sim`).
pub fn capture(argv: Vec<String>) -> anyhow::Result<()> {
    let mut a: CaptureArgs = super::parse(argv)?;
    if !(a.spec.seconds.is_finite() && a.spec.seconds >= 0.0) {
        bail!("--seconds {} is not a non-negative number", a.spec.seconds);
    }
    if a.as_fast_as_possible {
        a.spec.set_pace(crate::capture::Pace::AsFastAsPossible);
    }
    a.spec
        .pace()
        .map_err(|e| anyhow::anyhow!("--pace/--speed: {e}"))?;
    let t0 = Instant::now();
    let (report, clean, udp) = if let Some(addr) = &a.spec.listen {
        let mut src = UdpSource::bind(addr)?;
        eprintln!("capture: listening on udp://{}", src.listener.local_addr()?);
        if a.spec.seconds > 0.0 {
            src.stop_after(a.spec.seconds);
        }
        let r = crate::pipeline::capture_process(&a.spec, &mut src)?;
        if let Some(e) = &src.listener.last_error {
            eprintln!("capture: last rejected datagram: {e}");
        }
        (r, src.clean_stats(), Some(src.listener.stats))
    } else {
        let path = a
            .spec
            .replay
            .clone()
            .unwrap_or_else(crate::recording::default_recording);
        let mut src = ReplaySource::open(&path, a.spec.looping)?;
        if a.spec.seconds > 0.0 {
            src.stop_after(a.spec.seconds);
        }
        let r = crate::pipeline::capture_process(&a.spec, &mut src)?;
        (r, src.clean_stats(), None)
    };
    let c = &clean;
    eprintln!(
        "capture done: {} frames in, {} published in {:.2} s; cleaning: {} dropped (duplicate {}, out of order {}, too few joints {}), {} held joints, {} blended inferred, {} non-finite joints, {} bad and {} renormalised quaternions, {} body jumps{}",
        c.frames_in,
        report.frames_published,
        t0.elapsed().as_secs_f64(),
        c.dropped(),
        c.dropped_duplicate_timestamp,
        c.dropped_out_of_order,
        c.dropped_too_few_joints,
        c.held_joints,
        c.blended_inferred,
        c.non_finite_joints,
        c.bad_quaternions,
        c.renormalised_quaternions,
        c.body_jumps,
        udp.map(|u| format!("; udp: {} datagrams, {} rejected", u.datagrams, u.rejected))
            .unwrap_or_default()
    );
    if a.json {
        let summary = serde_json::json!({
            "frames_in": c.frames_in,
            "frames_published": report.frames_published,
            "seconds": t0.elapsed().as_secs_f64(),
            "clean": c,
        });
        println!(
            "{}",
            serde_json::json!({"summary": summary, "udp": udp, "capture": report})
        );
    }
    Ok(())
}

#[derive(Parser)]
#[command(about = "Pose-stream speed: MCAP read frames/s; clean + retarget µs per frame")]
struct BenchArgs {
    /// Repetitions (the median is reported).
    #[arg(long, default_value_t = 5)]
    runs: usize,
    /// Seconds of synthetic 30 Hz motion per run.
    #[arg(long, default_value_t = 60.0)]
    seconds: f32,
    #[arg(long)]
    json: bool,
}

/// CPU time of the calling thread, seconds (excludes time other processes held the core).
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own; the clock id is a constant.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Runs `f` (which returns how many frames it did), returns (wall, cpu) seconds per frame.
fn timed(mut f: impl FnMut() -> anyhow::Result<usize>) -> anyhow::Result<(f64, f64)> {
    let (t, c) = (Instant::now(), thread_cpu_s());
    let n = f()?.max(1) as f64;
    Ok((t.elapsed().as_secs_f64() / n, (thread_cpu_s() - c) / n))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

pub fn bench_pose(argv: Vec<String>) -> anyhow::Result<()> {
    let a: BenchArgs = super::parse(argv)?;
    if a.runs == 0 || a.runs > 1000 {
        bail!("--runs {} is outside 1..=1000", a.runs);
    }
    check_range("seconds", a.seconds, 1.0, 3600.0)?;
    let frames = synthesize(
        Motion::ArmSwing,
        a.seconds,
        30.0,
        &SynthOptions {
            noise: 0.005,
            dropouts: 0.01,
            seed: 1,
        },
    );
    let dir = tempfile_dir()?;
    let path = dir.join("bench.mcap");
    write_recording(&path, &frames, &RecordingMeta::default())?;
    let bytes = std::fs::read(&path)?;
    let (mut read_wall, mut read_cpu) = (Vec::new(), Vec::new());
    for _ in 0..a.runs {
        let (w, c) = timed(|| {
            let r = PoseReader::from_bytes(path.clone(), bytes.clone())?;
            let n = r.frames().try_fold(0usize, |n, f| f.map(|_| n + 1))?;
            Ok(n)
        })?;
        read_wall.push(1.0 / w);
        read_cpu.push(1.0 / c);
    }
    let rest = RestSkeleton::new(crate::synth::rest_skeleton());
    let (mut cr_wall, mut cr_cpu) = (Vec::new(), Vec::new());
    for _ in 0..a.runs {
        let mut c = Cleaner::new(CleanConfig::default());
        let mut r = Retargeter::new(rest.clone(), RetargetOptions::default());
        let (w, cpu) = timed(|| {
            let mut acc = 0.0f32;
            for f in &frames {
                if let Some(cf) = c.clean(*f) {
                    acc += r.retarget(&cf).world_positions[7].x;
                }
            }
            std::hint::black_box(acc);
            Ok(frames.len())
        })?;
        cr_wall.push(w * 1e6);
        cr_cpu.push(cpu * 1e6);
    }
    let _ = std::fs::remove_dir_all(&dir);
    let (fps_wall, fps_cpu) = (median(read_wall), median(read_cpu));
    let (us_wall, us_cpu) = (median(cr_wall), median(cr_cpu));
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "frames": frames.len(), "runs": a.runs,
                "mcap_read_frames_per_s": fps_cpu, "mcap_read_frames_per_wall_s": fps_wall,
                "mcap_read_target": 100000,
                "clean_retarget_us_per_frame": us_cpu, "clean_retarget_wall_us_per_frame": us_wall,
                "clean_retarget_target_us": 20,
                "timing": "median of runs; per frame of thread CPU time (wall time alongside)",
            })
        );
    } else {
        println!(
            "MCAP read:        {fps_cpu:.0} frames/s of CPU time ({fps_wall:.0} per wall second), target >= 100000\n\
             clean + retarget: {us_cpu:.2} µs CPU per frame ({us_wall:.2} µs wall), target <= 20\n\
             ({} frames of noisy arm-swing, median of {} runs)",
            frames.len(),
            a.runs
        );
    }
    Ok(())
}

fn tempfile_dir() -> anyhow::Result<PathBuf> {
    let d = std::env::temp_dir().join(format!("tryon-bench-pose-{}", std::process::id()));
    std::fs::create_dir_all(&d).with_context(|| format!("cannot create {}", d.display()))?;
    Ok(d)
}
