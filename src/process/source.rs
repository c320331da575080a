//! The capture stage's pose sources: a recording replayed, or JSON datagrams from a live
//! sensor bridge, each cleaned ([`crate::clean`]) before it is published.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::{PoseFrameData, PoseSource, ProcessError, Result, SourcePoll, StageError};
use crate::capture::{Pace, Replay, UdpListener};
use crate::clean::{CleanConfig, CleanStats, Cleaner};

/// A cleaned pose frame as the `pose` topic carries it.
pub fn pose_payload(f: &crate::pose::PoseFrame) -> crate::payload::PosePayload {
    let pos = f.joints.map(|s| s.position);
    let ori = f.joints.map(|s| s.orientation);
    let tracking = f.joints.map(|s| s.state as u8);
    crate::payload::PosePayload::from_joints(f.body_id, &pos, Some(&ori), &tracking)
}

/// Capture from a recording: every frame cleaned, as fast as the capture loop asks (the
/// loop paces it); `looping` starts over at the end with a monotonic clock.
pub struct ReplaySource {
    replay: Replay,
    cleaner: Cleaner,
    pub path: PathBuf,
    pub frames_in: u64,
    deadline: Option<Instant>,
}

impl ReplaySource {
    pub fn open(path: &Path, looping: bool) -> Result<Self> {
        let frames = crate::recording::PoseReader::open(path)?.read_all()?;
        if frames.is_empty() {
            return Err(ProcessError::Setup(format!(
                "{}: no pose frames to replay",
                path.display()
            )));
        }
        // A recording whose every frame the cleaner would drop publishes nothing; say so
        // here rather than let the demo run and draw no frame.
        if frames.iter().all(|f| f.unusable().is_some()) {
            return Err(ProcessError::Setup(format!(
                "{}: none of the {} frames is a usable pose (first frame: {})",
                path.display(),
                frames.len(),
                frames[0].unusable().unwrap_or_default()
            )));
        }
        let replay = Replay::new(frames, Pace::AsFastAsPossible, looping)
            .map_err(|e| ProcessError::Setup(format!("{}: {e}", path.display())))?;
        Ok(Self {
            replay,
            cleaner: Cleaner::new(CleanConfig::default()),
            path: path.to_path_buf(),
            frames_in: 0,
            deadline: None,
        })
    }

    /// The default replay: `recording`, or the synthetic walk in `recordings/`.
    pub fn open_default(recording: Option<&Path>) -> Result<Self> {
        let path = recording
            .map(Path::to_path_buf)
            .unwrap_or_else(crate::recording::default_recording);
        Self::open(&path, false)
    }

    /// Ends the stream after `seconds` of wall time.
    pub fn stop_after(&mut self, seconds: f64) {
        self.deadline = Some(Instant::now() + Duration::from_secs_f64(seconds));
    }

    pub fn clean_stats(&self) -> CleanStats {
        self.cleaner.stats
    }
}

impl PoseSource for ReplaySource {
    fn poll(&mut self) -> std::result::Result<SourcePoll, StageError> {
        if self.deadline.is_some_and(|d| Instant::now() >= d) {
            return Ok(SourcePoll::End);
        }
        for f in self.replay.by_ref() {
            self.frames_in += 1;
            if let Some(c) = self.cleaner.clean(f) {
                return Ok(SourcePoll::Frame(PoseFrameData {
                    time_ns: c.timestamp_ns,
                    bodies: vec![pose_payload(&c)],
                }));
            }
        }
        Ok(SourcePoll::End)
    }
}

/// Live capture: JSON pose datagrams (`recording`'s `/pose` format) from a sensor bridge,
/// cleaned. Bad datagrams are counted by the listener.
pub struct UdpSource {
    pub listener: UdpListener,
    cleaner: Cleaner,
    deadline: Option<Instant>,
}

impl UdpSource {
    pub fn bind(addr: &str) -> Result<Self> {
        let listener = UdpListener::bind(addr).map_err(|source| ProcessError::Io {
            path: PathBuf::from(addr),
            op: "listen for UDP pose datagrams on",
            source,
        })?;
        Ok(Self {
            listener,
            cleaner: Cleaner::new(CleanConfig::default()),
            deadline: None,
        })
    }

    pub fn stop_after(&mut self, seconds: f64) {
        self.deadline = Some(Instant::now() + Duration::from_secs_f64(seconds));
    }

    pub fn clean_stats(&self) -> CleanStats {
        self.cleaner.stats
    }
}

impl PoseSource for UdpSource {
    fn poll(&mut self) -> std::result::Result<SourcePoll, StageError> {
        if self.deadline.is_some_and(|d| Instant::now() >= d) {
            return Ok(SourcePoll::End);
        }
        match self.listener.recv(Duration::from_millis(2))? {
            None => Ok(SourcePoll::Pending),
            Some(f) => Ok(match self.cleaner.clean(f) {
                Some(c) => SourcePoll::Frame(PoseFrameData {
                    time_ns: c.timestamp_ns,
                    bodies: vec![pose_payload(&c)],
                }),
                None => SourcePoll::Pending,
            }),
        }
    }
}
