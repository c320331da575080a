//! Child processes of `tryon demo` and `tryon bench latency`: each stage a `tryon`
//! process of its own, its stderr forwarded with a `[name]` prefix, all stopped together.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::{stop_flag, ProcessError, Result};

/// A child `tryon` process whose stderr is forwarded with a `[name]` prefix.
pub struct ChildStage {
    name: &'static str,
    child: Child,
    tail: Arc<Mutex<Vec<String>>>,
}

impl ChildStage {
    /// Starts `tryon NAME ARGS...` (this executable).
    pub fn spawn(name: &'static str, args: &[String]) -> Result<ChildStage> {
        let exe = std::env::current_exe().map_err(|source| ProcessError::Io {
            path: PathBuf::from("tryon"),
            op: "locate the executable",
            source,
        })?;
        let mut child = Command::new(&exe)
            .arg(name)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|source| ProcessError::Io {
                path: exe.clone(),
                op: "start",
                source,
            })?;
        let tail = Arc::new(Mutex::new(Vec::new()));
        let (t, err) = (tail.clone(), child.stderr.take().expect("piped"));
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(|l| l.ok()) {
                eprintln!("[{name}] {line}");
                let mut t = t.lock().unwrap_or_else(|p| p.into_inner());
                t.push(line);
                if t.len() > 20 {
                    t.remove(0);
                }
            }
        });
        Ok(ChildStage { name, child, tail })
    }

    fn last_line(&self) -> String {
        let t = self.tail.lock().unwrap_or_else(|p| p.into_inner());
        t.iter()
            .rev()
            .find(|l| !l.trim().is_empty())
            .cloned()
            .unwrap_or_default()
    }

    fn signal(&self, sig: i32) {
        // SAFETY: kill(2) on the pid of a child we started and have not reaped yet.
        unsafe { libc::kill(self.child.id() as i32, sig) };
    }
}

/// Runs the stages until they all exit. Ctrl-C, a failed stage, or `deadline` stops the
/// others (SIGINT, then SIGKILL after 3 s). The first failure is the error.
pub fn supervise(stages: &mut [ChildStage], deadline: Duration) -> Result<()> {
    let stop = stop_flag();
    let start = Instant::now();
    let mut done = vec![None; stages.len()];
    let mut stopping: Option<Instant> = None;
    let mut failure: Option<ProcessError> = None;
    let mut capture_done_since: Option<Instant> = None;
    loop {
        for (i, s) in stages.iter_mut().enumerate() {
            if done[i].is_none() {
                let waited = s.child.try_wait().map_err(|source| ProcessError::Io {
                    path: PathBuf::from(s.name),
                    op: "wait for",
                    source,
                })?;
                if let Some(st) = waited {
                    done[i] = Some(st);
                    if !st.success() && failure.is_none() && stopping.is_none() {
                        failure = Some(ProcessError::Child {
                            name: s.name,
                            status: st.to_string(),
                            last_line: s.last_line(),
                        });
                    }
                }
            }
        }
        if done.iter().all(|d| d.is_some()) {
            break;
        }
        // Capture ended: sim and render end on its end-of-stream message; if that was
        // lost (a stage restarted at the wrong moment) they are stopped after 15 s.
        let capture_done = matches!(done[0], Some(st) if st.success());
        let capture_done_at = *capture_done_since.get_or_insert_with(Instant::now);
        if !capture_done {
            capture_done_since = None;
        }
        let overdue = capture_done && capture_done_at.elapsed() > Duration::from_secs(15);
        let should_stop = stop.load(Ordering::Relaxed)
            || failure.is_some()
            || start.elapsed() > deadline
            || overdue;
        match stopping {
            None if should_stop => {
                for (s, d) in stages.iter().zip(&done) {
                    if d.is_none() {
                        s.signal(libc::SIGINT);
                    }
                }
                stopping = Some(Instant::now());
            }
            Some(t) if t.elapsed() > Duration::from_secs(3) => {
                for (s, d) in stages.iter_mut().zip(&done) {
                    if d.is_none() {
                        let _ = s.child.kill();
                    }
                }
            }
            _ => {}
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    if let Some(f) = failure {
        return Err(f);
    }
    if start.elapsed() > deadline {
        return Err(ProcessError::Setup(format!(
            "the pipeline did not finish within {} s",
            deadline.as_secs()
        )));
    }
    Ok(())
}
