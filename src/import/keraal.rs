//! KERAAL Kinect text: one line per frame, 25 × `x y z qx qy qz qw` (camera space metres,
//! absolute joint orientation, quaternion **x y z w**), no timestamps: frame i is at
//! i / rate (30 Hz). No tracking states (all joints tracked); an all-zero quaternion
//! (leaf joints) is "no orientation". A joint with a non-finite coordinate is imported as
//! not tracked, a non-finite quaternion as no orientation; both are counted in a warning.

use super::{parse_f32, read_text, ImportError, Imported, Result};
use crate::pose::{PoseFrame, TrackingState};
use crate::skeleton::{JOINT_COUNT, JOINT_NAMES};
use glam::{Quat, Vec3};
use std::path::Path;

pub fn import(path: &Path, rate_hz: f32) -> Result<Imported> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(ImportError::Invalid {
            path: path.to_owned(),
            what: format!("rate {rate_hz} Hz is not a positive number"),
        });
    }
    let text = read_text(path)?;
    let mut frames = Vec::new();
    let (mut bad_positions, mut bad_quats) = (0usize, 0usize);
    for (ln, line) in text.lines().enumerate() {
        let line_no = ln + 1;
        let toks: Vec<&str> = line.split_whitespace().collect();
        if toks.is_empty() {
            continue;
        }
        if toks.len() != 7 * JOINT_COUNT {
            return Err(ImportError::Parse {
                path: path.to_owned(),
                line: line_no,
                what: format!(
                    "{} values, expected 25 × 7 = 175 (x y z qx qy qz qw)",
                    toks.len()
                ),
            });
        }
        let i = frames.len() as u64;
        let mut f = PoseFrame {
            seq: i,
            timestamp_ns: (i as f64 * 1e9 / rate_hz as f64).round() as u64,
            body_id: 0,
            ..PoseFrame::default()
        };
        for (j, s) in f.joints.iter_mut().enumerate() {
            let name = JOINT_NAMES[j];
            let mut v = [0f32; 7];
            for (k, (slot, field)) in v
                .iter_mut()
                .zip(["x", "y", "z", "qx", "qy", "qz", "qw"])
                .enumerate()
            {
                *slot = parse_f32(path, line_no, &format!("{name}.{field}"), toks[7 * j + k])?;
            }
            s.position = Vec3::new(v[0], v[1], v[2]);
            s.state = if s.position.is_finite() {
                TrackingState::Tracked
            } else {
                bad_positions += 1;
                TrackingState::NotTracked
            };
            let q = Quat::from_xyzw(v[3], v[4], v[5], v[6]);
            if !q.is_finite() {
                bad_quats += 1;
            }
            s.orientation = (q.is_finite() && q.length_squared() > 1e-8).then_some(q);
        }
        frames.push(f);
    }
    let mut warnings = Vec::new();
    if bad_positions > 0 {
        warnings.push(format!(
            "{}: {bad_positions} joints with a non-finite coordinate, imported as not tracked",
            path.display()
        ));
    }
    if bad_quats > 0 {
        warnings.push(format!(
            "{}: {bad_quats} non-finite quaternions, imported as no orientation",
            path.display()
        ));
    }
    Imported::checked(path, frames, rate_hz, warnings)
}
