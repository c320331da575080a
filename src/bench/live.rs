//! `tryon bench live`: what serving the live Foxglove view (`--foxglove-ws`) costs the sim
//! per step with no client connected. The sim stages are a stand-in that returns a fixed
//! 2,000-vertex garment at once, so what is timed is the live wrapper alone (the step's
//! clock, the window of step times, the subscription test), against the same stages
//! unwrapped.

use super::Result;
use crate::payload::{AvatarDescriptor, BodyPayload, PosePayload};
use crate::pipeline::LiveStages;
use crate::process::{GarmentLayout, SimStages, StepOutput};
use glam::{Vec2, Vec3};
use serde_json::{json, Value};
use std::time::Instant;

/// Stages that cost nothing: the same garment every step.
struct Fixed {
    positions: Vec<Vec3>,
    strain: Vec<Vec2>,
    triangles: Vec<[u32; 3]>,
}

impl Fixed {
    /// A grid garment of about `vertices` vertices.
    fn new(vertices: usize) -> Fixed {
        let side = (vertices as f32).sqrt().ceil() as u32;
        let positions = (0..side * side)
            .map(|k| {
                Vec3::new(
                    (k % side) as f32 * 0.01,
                    1.0 + (k / side) as f32 * 0.01,
                    0.1,
                )
            })
            .collect();
        let mut triangles = Vec::new();
        for r in 0..side - 1 {
            for c in 0..side - 1 {
                let a = r * side + c;
                triangles.push([a, a + 1, a + side]);
                triangles.push([a + 1, a + side + 1, a + side]);
            }
        }
        Fixed {
            positions,
            strain: vec![Vec2::new(1.02, 0.98); triangles.len()],
            triangles,
        }
    }
}

impl SimStages for Fixed {
    fn layout(&self) -> GarmentLayout {
        GarmentLayout {
            vertex_count: self.positions.len(),
            triangles: self.triangles.clone(),
            avatar: AvatarDescriptor::default(),
        }
    }

    fn step(&mut self, _pose: &PosePayload, _dt: f32) -> StepOutput<'_> {
        StepOutput {
            body: BodyPayload::default(),
            positions: &self.positions,
            strain: &self.strain,
        }
    }
}

/// Median over `rounds` of the mean µs per step of `steps` steps of `s`.
fn per_step_us(s: &mut dyn SimStages, steps: usize, rounds: usize) -> f64 {
    let pose = [PosePayload::default()];
    let mut means: Vec<f64> = (0..rounds)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..steps {
                std::hint::black_box(s.step_poses(&pose, 1.0 / 30.0).positions.len());
            }
            t.elapsed().as_secs_f64() * 1e6 / steps as f64
        })
        .collect();
    means.sort_by(f64::total_cmp);
    means[means.len() / 2]
}

/// Runs the measurement: `steps` steps per round, seven rounds, bare and served.
pub fn run(vertices: usize, steps: usize) -> Result<Value> {
    let mut bare = Fixed::new(vertices);
    let bare_us = per_step_us(&mut bare, steps, 7);
    let mut live = LiveStages::create(Fixed::new(vertices), "127.0.0.1:0")?;
    let live_us = per_step_us(&mut live, steps, 7);
    let overhead_ms = (live_us - bare_us).max(0.0) / 1e3;
    Ok(json!({
        "bench": "live",
        "garment_vertices": bare.positions.len(),
        "steps_per_round": steps,
        "rounds": 7,
        "bare_us_per_step": bare_us,
        "live_no_client_us_per_step": live_us,
        "no_client_overhead_ms_per_step": overhead_ms,
        "target_ms": 0.2,
        "passed": overhead_ms <= 0.2,
    }))
}
