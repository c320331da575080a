//! `tryon`: one binary, one subcommand per user-facing job. Each subcommand lives in
//! `tryon::cli::*` and parses its own flags (clap), so the stages stay independent.

use std::process::ExitCode;

type Run = fn(Vec<String>) -> anyhow::Result<()>;

/// (command words, one-line description, entry point)
const COMMANDS: &[(&str, &str, Run)] = &[
    (
        "demo",
        "capture + sim + render on built-in defaults, writes frames and report.json",
        tryon::cli::demo::demo,
    ),
    (
        "capture",
        "replay an MCAP pose recording or listen for UDP pose frames, clean, publish",
        tryon::cli::pose::capture,
    ),
    (
        "sim",
        "retarget, skin, step the cloth, publish body and garment frames",
        tryon::cli::demo::sim,
    ),
    (
        "render",
        "draw body and garment frames in a window or headless to PNG",
        tryon::cli::render::render,
    ),
    (
        "snapshot",
        "render one frame of a scene to PNG without starting processes",
        tryon::cli::render::snapshot,
    ),
    (
        "record",
        "record a synthetic motion to MCAP (`record synth --motion walk ...`)",
        tryon::cli::pose::record,
    ),
    (
        "import",
        "import kinect-csv | keraal | bvh captures into MCAP",
        tryon::cli::pose::import,
    ),
    (
        "inspect",
        "summarise an MCAP pose recording",
        tryon::cli::pose::inspect,
    ),
    (
        "avatar",
        "build a parametric body from measurements, write OBJ/GLB",
        tryon::cli::avatar::avatar,
    ),
    (
        "simulate",
        "simulate a scene's garment on its moving avatar",
        tryon::cli::simulate::simulate,
    ),
    (
        "fit",
        "garment transfer with grade preservation (the paper's fitting pipeline)",
        tryon::cli::fit::fit,
    ),
    (
        "bench sim",
        "cloth solver speed on built-in scenes (and the peer solver)",
        tryon::cli::simulate::bench_sim,
    ),
    (
        "bench pose",
        "pose-stream speed: MCAP read frames/s, clean + retarget µs per frame",
        tryon::cli::pose::bench_pose,
    ),
    (
        "bench avatar",
        "scaled-LBS skinning and collision-body update speed",
        tryon::cli::avatar::bench_avatar,
    ),
    (
        "bench render",
        "headless frame time of the renderer at 1280x720",
        tryon::cli::render::bench_render,
    ),
    (
        "bench latency",
        "per-hop latency of the three processes",
        tryon::cli::demo::bench_latency,
    ),
    (
        "bench ipc",
        "IPC hop of a 2,000-vertex garment frame between two processes",
        tryon::cli::demo::bench_ipc,
    ),
    (
        "bench accuracy",
        "error against run time sweep",
        tryon::cli::bench::accuracy,
    ),
    (
        "bench stability",
        "stiff and extreme cases",
        tryon::cli::bench::stability,
    ),
    (
        "bench garments",
        "every garment on real and synthetic motion: stays on, strain, penetration, speed",
        tryon::cli::bench::garments,
    ),
    (
        "bench load",
        "10x the recorded pace for 60 s into a sim that cannot keep up: RSS, latency, drift",
        tryon::cli::bench::load,
    ),
    (
        "bench soak",
        "the in-process demo for 10 minutes: flat RSS, no NaN, no stale frame",
        tryon::cli::bench::soak,
    ),
    #[cfg(feature = "foxglove-ws")]
    (
        "bench live",
        "what the live Foxglove view costs the sim per step with no client",
        tryon::cli::bench::live,
    ),
    (
        "bench all",
        "every benchmark into one folder",
        tryon::cli::bench::all,
    ),
];

fn usage() -> String {
    let mut s = String::from("tryon: real-time motion-driven virtual try-on\n\nUsage: tryon [--assets DIR] <COMMAND> [OPTIONS]   (tryon <COMMAND> --help for its options)\n\n--assets DIR (or TRYON_ASSETS=DIR): the folder of optional assets (MakeHuman body and\nclothes, Berkeley Garment Library, captures); built-in defaults need none.\n\nCommands:\n");
    for (name, what, _) in COMMANDS {
        s.push_str(&format!("  {name:<16} {what}\n"));
    }
    s
}

/// Takes `--assets DIR` (or `--assets=DIR`) out of `args`, wherever it stands.
fn take_assets(args: &mut Vec<String>) -> Result<Option<String>, String> {
    let mut dir = None;
    let mut i = 0;
    while i < args.len() {
        if let Some(d) = args[i].strip_prefix("--assets=") {
            dir = Some(d.to_string());
            args.remove(i);
        } else if args[i] == "--assets" {
            if i + 1 >= args.len() {
                return Err("--assets needs a folder".into());
            }
            dir = Some(args.remove(i + 1));
            args.remove(i);
        } else {
            i += 1;
        }
    }
    Ok(dir)
}

fn main() -> ExitCode {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    match take_assets(&mut args) {
        Ok(Some(dir)) => {
            let d = std::path::Path::new(&dir);
            if !d.is_dir() {
                eprintln!("error: --assets {dir}: not a folder");
                return ExitCode::from(2);
            }
            tryon::assets::set_root(d);
        }
        Ok(None) => {}
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    }
    if args.is_empty() || matches!(args[0].as_str(), "-h" | "--help" | "help") {
        print!("{}", usage());
        return if args.is_empty() {
            ExitCode::from(2)
        } else {
            ExitCode::SUCCESS
        };
    }
    // Two-word commands ("bench sim") first, then one-word ones.
    let found = COMMANDS.iter().find_map(|(name, _, run)| {
        let words: Vec<&str> = name.split(' ').collect();
        (args.len() >= words.len() && args.iter().zip(&words).all(|(a, w)| a == w)).then_some((
            words.len(),
            *name,
            *run,
        ))
    });
    let Some((n, name, run)) = found else {
        eprintln!("error: unknown command '{}'\n\n{}", args.join(" "), usage());
        return ExitCode::from(2);
    };
    let mut argv = vec![format!("tryon {name}")];
    argv.extend(args.into_iter().skip(n));
    match run(argv) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // clap's own help/version/usage errors print themselves.
            if let Some(ce) = e.downcast_ref::<clap::Error>() {
                let _ = ce.print();
                return ExitCode::from(if ce.use_stderr() { 2 } else { 0 });
            }
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
