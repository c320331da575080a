//! `tryon record | import | inspect | capture | bench pose`: the pose-stream commands.

use crate::import;
use crate::process::source::{ReplaySource, UdpSource};
use crate::process::spec::CaptureSpec;
use crate::recording::{write_recording, RecordingMeta};
use crate::synth::{synthesize, Motion, SynthOptions};
use anyhow::bail;
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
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
    /// BVH only: where the motion goes in camera space: in-view (the whole motion in
    /// front of the sensor, every joint at least 1 m away) or first-frame (the first
    /// frame's root 2.5 m in front, the rest following it).
    #[arg(long, value_enum, default_value_t = import::bvh::Placement::InView)]
    placement: import::bvh::Placement,
}

pub fn import(argv: Vec<String>) -> anyhow::Result<()> {
    let a: ImportArgs = super::parse(argv)?;
    check_range("rate", a.rate, 1.0, 1000.0)?;
    let mut naming = None;
    let imp = match a.format {
        Format::KinectCsv => import::kinect_csv::import(&a.input)?,
        Format::Keraal => import::keraal::import(&a.input, a.rate)?,
        Format::Bvh => {
            let o = import::bvh::BvhOptions {
                rate_hz: a.rate,
                unit: a.unit,
                placement: a.placement,
            };
            let b = import::bvh::import_with(&a.input, &o)?;
            eprintln!("BVH joint naming: {}", b.naming);
            naming = Some(b.naming);
            b.imported
        }
    };
    imp.print_warnings();
    let mut source = format!(
        "{} {}",
        a.format
            .to_possible_value()
            .map(|v| v.get_name().to_string())
            .unwrap_or_default(),
        a.input.display()
    );
    if let Some(n) = naming {
        source.push_str(&format!(" ({n} joint names)"));
    }
    let meta = RecordingMeta {
        source,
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

pub fn inspect(argv: Vec<String>) -> anyhow::Result<()> {
    let a: InspectArgs = super::parse(argv)?;
    let i = crate::recording::inspect::inspect_file(&a.file)?;
    if a.json {
        println!("{}", serde_json::to_string(&i)?);
    } else {
        println!("{}", i.file);
        println!("  source            {}", i.source);
        println!("  frames            {}", i.frames);
        println!("  duration          {:.3} s", i.duration_s);
        println!("  rate              {:.2} Hz", i.rate_hz);
        println!("  joints            {}", i.joints);
        if let Some(z) = i.min_z {
            println!("  nearest joint     z = {z:.2} m");
        }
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
    #[arg(long, default_value_t = 5, value_parser = super::count::<usize, 1, 100>)]
    runs: usize,
    /// Seconds of synthetic 30 Hz motion per run.
    #[arg(long, default_value_t = 60.0)]
    seconds: f32,
    #[arg(long)]
    json: bool,
}

/// `tryon bench pose`
pub fn bench_pose(argv: Vec<String>) -> anyhow::Result<()> {
    let a: BenchArgs = super::parse(argv)?;
    check_range("seconds", a.seconds, 1.0, 3600.0)?;
    let r = crate::bench::pose::run(a.runs, a.seconds)?;
    if a.json {
        println!("{r}");
    } else {
        println!(
            "MCAP read:        {:.0} frames/s of CPU time ({:.0} per wall second), target >= 100000\n\
             clean + retarget: {:.2} µs CPU per frame ({:.2} µs wall), target <= 20\n\
             ({} frames of noisy arm-swing, median of {} runs)",
            r["mcap_read_frames_per_s"].as_f64().unwrap_or(f64::NAN),
            r["mcap_read_frames_per_wall_s"].as_f64().unwrap_or(f64::NAN),
            r["clean_retarget_us_per_frame"].as_f64().unwrap_or(f64::NAN),
            r["clean_retarget_wall_us_per_frame"].as_f64().unwrap_or(f64::NAN),
            r["frames"],
            a.runs
        );
    }
    Ok(())
}
