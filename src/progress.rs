//! Progress bars for the library's long loops (the accuracy sweep, the stability cases, the
//! fit's case runs), drawn with `indicatif` on stderr.
//!
//! A bar is drawn only when stderr is a terminal and the process has not said it is quiet
//! ([`set_quiet`], which the CLI calls under `--json`); otherwise it draws nothing. Result
//! lines that CI logs need go through [`log`] / [`Progress::println`]: printed above a
//! drawn bar, or as plain stderr lines when no bar is drawn (so a log without a terminal
//! reads as before the bars, and under `--json` the lines still go to stderr, not stdout).

use std::borrow::Cow;
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;
use std::time::Duration;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

static QUIET: AtomicBool = AtomicBool::new(false);

/// Every drawn bar belongs to this one set, so [`log`] can print above all of them.
fn bars() -> &'static MultiProgress {
    static BARS: OnceLock<MultiProgress> = OnceLock::new();
    BARS.get_or_init(|| MultiProgress::with_draw_target(ProgressDrawTarget::stderr()))
}

/// Hides every bar made from now on (machine-read output: `--json`).
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

/// Whether [`set_quiet`] was last called with `true`.
pub fn is_quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// Whether a bar made now would be drawn.
pub fn drawn() -> bool {
    shown(is_quiet(), std::io::stderr().is_terminal())
}

fn shown(quiet: bool, stderr_is_terminal: bool) -> bool {
    !quiet && stderr_is_terminal
}

/// Prints `line` on stderr, above the bars being drawn, if any.
pub fn log(line: impl AsRef<str>) {
    bars().suspend(|| eprintln!("{}", line.as_ref()));
}

/// A progress bar over `len` steps of one piece of work.
#[derive(Debug)]
pub struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// A bar of `len` steps labelled `what` (e.g. "bench accuracy"); hidden when stderr is
    /// not a terminal or the process is quiet.
    pub fn new(len: u64, what: &str) -> Progress {
        if !drawn() {
            return Progress {
                bar: ProgressBar::hidden(),
            };
        }
        let style = ProgressStyle::with_template(
            "{prefix:.bold} [{bar:30.cyan/blue}] {pos}/{len} {elapsed_precise} (eta {eta}) {wide_msg}",
        )
        .expect("the template is valid")
        .progress_chars("=> ");
        let bar = bars().add(
            ProgressBar::new(len)
                .with_style(style)
                .with_prefix(what.to_string()),
        );
        // Ticks while one long step runs, so the elapsed time moves.
        bar.enable_steady_tick(Duration::from_millis(250));
        Progress { bar }
    }

    /// A bar that never draws (work run without progress output).
    pub fn hidden() -> Progress {
        Progress {
            bar: ProgressBar::hidden(),
        }
    }

    /// One step done.
    pub fn inc(&self) {
        self.bar.inc(1);
    }

    /// Steps done so far.
    pub fn position(&self) -> u64 {
        self.bar.position()
    }

    /// What is running now, shown after the bar.
    pub fn set_message(&self, msg: impl Into<Cow<'static, str>>) {
        self.bar.set_message(msg);
    }

    /// A result line (see [`log`]).
    pub fn println(&self, line: impl AsRef<str>) {
        log(line);
    }

    /// Whether this bar draws anything.
    pub fn is_hidden(&self) -> bool {
        self.bar.is_hidden()
    }

    /// Stops the bar and leaves it on screen, full, with the time taken.
    pub fn finish(self) {
        if !self.bar.is_hidden() {
            self.bar.set_style(
                ProgressStyle::with_template(
                    "{prefix:.bold} [{bar:30.cyan/blue}] {pos}/{len} in {elapsed}",
                )
                .expect("the template is valid")
                .progress_chars("=> "),
            );
        }
        self.bar.finish();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quiet_process_draws_no_bar_but_still_counts_steps() {
        set_quiet(true);
        let p = Progress::new(3, "test");
        assert!(p.is_hidden());
        p.inc();
        p.inc();
        p.set_message("step 3");
        assert_eq!(p.position(), 2);
        p.finish();
        set_quiet(false);
        assert!(!is_quiet());
    }

    #[test]
    fn a_bar_is_drawn_only_on_a_terminal_and_only_when_not_quiet() {
        assert!(shown(false, true));
        assert!(!shown(false, false), "CI logs: no bar");
        assert!(!shown(true, true), "--json: no bar");
        assert!(!shown(true, false));
    }
}
