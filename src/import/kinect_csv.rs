//! Kinect v2 CSV (LabanotationSuite's KinectReader): per line `ticks, 25 × (x, y, z, state),`
//! (ticks of 100 ns; camera space, metres; state 0 not tracked, 1 inferred, 2 tracked).
//! Timestamps are made relative to the first line; no orientations. A joint with a
//! non-finite coordinate is imported as not tracked (counted in a warning); a tick count
//! whose nanoseconds overflow u64, or a file whose every line has one timestamp, is refused.

use super::{parse_f32, read_text, ImportError, Imported, Result};
use crate::pose::{PoseFrame, TrackingState};
use crate::skeleton::{JOINT_COUNT, JOINT_NAMES};
use glam::Vec3;
use std::path::Path;

pub fn import(path: &Path) -> Result<Imported> {
    let text = read_text(path)?;
    let mut frames = Vec::new();
    let mut t0: Option<u64> = None;
    let (mut bad_positions, mut repeated) = (0usize, 0usize);
    for (ln, line) in text.lines().enumerate() {
        let line_no = ln + 1;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let toks: Vec<&str> = line.trim_end_matches(',').split(',').collect();
        if toks.len() != 1 + 4 * JOINT_COUNT {
            return Err(ImportError::Parse {
                path: path.to_owned(),
                line: line_no,
                what: format!(
                    "{} fields, expected 1 + 25 × 4 = 101 (timestamp, x, y, z, state per joint)",
                    toks.len()
                ),
            });
        }
        let ticks: u64 = toks[0].trim().parse().map_err(|_| ImportError::Parse {
            path: path.to_owned(),
            line: line_no,
            what: format!("timestamp `{}` is not a tick count", toks[0]),
        })?;
        let base = *t0.get_or_insert(ticks);
        let Some(rel) = ticks.checked_sub(base) else {
            return Err(ImportError::Parse {
                path: path.to_owned(),
                line: line_no,
                what: format!("timestamp {ticks} is before the first line's {base}"),
            });
        };
        let Some(timestamp_ns) = rel.checked_mul(100) else {
            return Err(ImportError::Parse {
                path: path.to_owned(),
                line: line_no,
                what: format!(
                    "timestamp {ticks} is {rel} ticks after the first line's, past what u64 nanoseconds hold ({} ticks)",
                    u64::MAX / 100
                ),
            });
        };
        if frames
            .last()
            .is_some_and(|p: &PoseFrame| p.timestamp_ns == timestamp_ns)
        {
            repeated += 1;
        }
        let mut f = PoseFrame {
            seq: frames.len() as u64,
            timestamp_ns,
            body_id: 0,
            ..PoseFrame::default()
        };
        for (j, s) in f.joints.iter_mut().enumerate() {
            let k = 1 + 4 * j;
            let name = JOINT_NAMES[j];
            let c = |i: usize, axis: &str| {
                parse_f32(path, line_no, &format!("{name}.{axis}"), toks[k + i])
            };
            s.position = Vec3::new(c(0, "x")?, c(1, "y")?, c(2, "z")?);
            let st: i64 = toks[k + 3].trim().parse().unwrap_or(-1);
            s.state = TrackingState::from_kinect(st).ok_or_else(|| ImportError::Parse {
                path: path.to_owned(),
                line: line_no,
                what: format!("{name}.state `{}` is not 0, 1 or 2", toks[k + 3]),
            })?;
            if !s.position.is_finite() {
                bad_positions += 1;
                s.state = TrackingState::NotTracked;
            }
        }
        frames.push(f);
    }
    let mut warnings = Vec::new();
    if frames.len() > 1 && repeated == frames.len() - 1 {
        return Err(ImportError::Invalid {
            path: path.to_owned(),
            what: format!(
                "all {} lines have the same timestamp: no frame rate",
                frames.len()
            ),
        });
    }
    if repeated > 0 {
        warnings.push(format!(
            "{}: {repeated} lines repeat the previous line's timestamp (the cleaner drops them)",
            path.display()
        ));
    }
    if bad_positions > 0 {
        warnings.push(format!(
            "{}: {bad_positions} joints with a non-finite coordinate, imported as not tracked",
            path.display()
        ));
    }
    let rate_hz = super::estimate_rate(&frames);
    Imported::checked(path, frames, rate_hz, warnings)
}
