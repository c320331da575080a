//! The live view's own channels, beyond what a `--record-out` file holds: `/body`, the
//! avatar skinned from the step's joint transforms (a glTF in a `foxglove.SceneUpdate`,
//! as the garment is), and `/latency`, the sim's step times over its last
//! [`WINDOW_FRAMES`] steps (a flat JSON message the app plots field by field). Both are
//! encoded only while a client subscribes to them.

use super::foxglove;
use crate::avatar::lbs::JointPose;
use crate::payload::{AvatarDescriptor, BodyPayload};
use crate::process::latency::WINDOW_FRAMES;
use crate::render::sink::AvatarSkinner;
use ringbuf::HeapRb;

/// The skinned body mesh.
pub const BODY_TOPIC: &str = "/body";
/// The sim's step times.
pub const LATENCY_TOPIC: &str = "/latency";

/// Skin tone of the body mesh (the renderer's).
const SKIN: [u8; 4] = [224, 172, 140, 255];

/// `(topic, schema name, JSON schema)` of the two channels, in the order they are served.
pub fn channels() -> [(&'static str, &'static str, String); 2] {
    [
        (
            BODY_TOPIC,
            "foxglove.SceneUpdate",
            foxglove::scene_update_schema(),
        ),
        (
            LATENCY_TOPIC,
            "tryon.SimLatency",
            LATENCY_SCHEMA.to_string(),
        ),
    ]
}

/// Flat numbers only: the app's parser takes them, and its plot panel shows each field.
const LATENCY_SCHEMA: &str = r#"{"type":"object","title":"tryon.SimLatency","properties":{
"seq":{"type":"integer","description":"sim step"},
"step_ms":{"type":"number","description":"this step's compute time"},
"p50_ms":{"type":"number","description":"median step time over the window"},
"p99_ms":{"type":"number"},
"max_ms":{"type":"number"},
"window":{"type":"integer","description":"steps in the window"},
"poses_per_step":{"type":"integer","description":"poses this step moved the body through (more than one: the sim fell behind)"}}}"#;

/// What the two channels need between steps.
pub struct LiveView {
    avatar: AvatarDescriptor,
    skinner: AvatarSkinner,
    colors: Vec<[u8; 4]>,
    /// The last [`WINDOW_FRAMES`] step times, ms (the oldest overwritten).
    steps: HeapRb<f64>,
    sorted: Vec<f64>,
}

impl LiveView {
    pub fn new(avatar: AvatarDescriptor) -> Self {
        Self {
            avatar,
            skinner: AvatarSkinner::default(),
            colors: Vec::new(),
            steps: HeapRb::new(WINDOW_FRAMES),
            sorted: Vec::with_capacity(WINDOW_FRAMES),
        }
    }

    /// Notes one step's compute time (every step, watched or not: a client that connects
    /// sees the window it missed).
    pub fn add_step(&mut self, ms: f64) {
        self.steps.push_overwrite(ms);
    }

    /// The `/body` message of a step: the avatar skinned to `body`, in the Z-up root frame.
    /// `None` where the avatar cannot be built (it was built for the renderer already).
    pub fn body_json(&mut self, body: &BodyPayload, ns: u64) -> Option<Vec<u8>> {
        let skinner = self.skinner.for_avatar(&self.avatar).ok()?;
        skinner.skin_kinect(&JointPose::from_body(body));
        self.colors.resize(skinner.positions.len(), SKIN);
        let glb = foxglove::mesh_glb(&skinner.positions, skinner.triangles(), &self.colors);
        let mut e = foxglove::scene_entity(ns, foxglove::ROOT_FRAME, "body");
        e["models"] = serde_json::json!([foxglove::glb_model(&glb)]);
        serde_json::to_vec(&serde_json::json!({"deletions": [], "entities": [e]})).ok()
    }

    /// The `/latency` message of step `seq` that took `step_ms` over `poses` poses.
    pub fn latency_json(&mut self, seq: u64, step_ms: f64, poses: usize) -> Vec<u8> {
        self.sorted.clear();
        self.sorted.extend(self.steps.iter().copied());
        self.sorted.sort_by(f64::total_cmp);
        let at = |q: f64| {
            let n = self.sorted.len();
            if n == 0 {
                return 0.0;
            }
            self.sorted[((q * (n - 1) as f64).round() as usize).min(n - 1)]
        };
        let v = serde_json::json!({
            "seq": seq, "step_ms": step_ms, "p50_ms": at(0.5), "p99_ms": at(0.99),
            "max_ms": at(1.0), "window": self.sorted.len(), "poses_per_step": poses,
        });
        serde_json::to_vec(&v).expect("plain JSON")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_latency_window_keeps_the_last_hundred_steps_and_reads_their_percentiles() {
        let mut v = LiveView::new(AvatarDescriptor::default());
        for i in 0..250 {
            v.add_step(i as f64);
        }
        let j: serde_json::Value = serde_json::from_slice(&v.latency_json(7, 249.0, 2)).unwrap();
        // Steps 150..=249 remain.
        assert_eq!(j["window"], 100);
        assert_eq!(j["max_ms"], 249.0);
        assert_eq!(j["p50_ms"], 200.0);
        assert_eq!(j["p99_ms"], 248.0);
        assert_eq!(j["poses_per_step"], 2);
    }

    #[test]
    fn the_body_message_is_a_scene_update_carrying_a_gltf_of_the_skinned_avatar() {
        let mut v = LiveView::new(AvatarDescriptor::default());
        let m = v
            .body_json(&BodyPayload::default(), 5)
            .expect("default avatar builds");
        let j: serde_json::Value = serde_json::from_slice(&m).unwrap();
        let url = j["entities"][0]["models"][0]["url"].as_str().unwrap();
        assert!(
            url.starts_with("data:model/gltf-binary;base64,"),
            "{url:.60}"
        );
        assert_eq!(j["entities"][0]["id"], "body");
    }
}
