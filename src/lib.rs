//! tryon: real-time, motion-driven virtual try-on.
//!
//! Pipeline (one module per stage):
//! pose stream (`pose`, `recording`, `import`, `synth`) → `clean` → `skeleton` (swing/twist
//! retargeting) → `avatar` (scaled LBS, collision body) → `cloth` (garment dynamics,
//! collisions, strain) → `render`. `transport`/`process` connect capture, sim and render
//! over iceoryx2 shared memory; `fit` is the paper's garment transfer; `bench` measures
//! (`stats`: medians and quantiles; `progress`: progress bars on long loops).
//!
//! Units: metres, seconds, kilograms; right-handed, Y up.

pub mod assets;
pub mod avatar;
pub mod bench;
pub mod capture;
pub mod clean;
pub mod cli;
pub mod cloth;
pub mod drive;
pub mod fit;
pub mod garment;
pub mod geometry;
pub mod import;
pub mod measurements;
pub mod motion;
pub mod payload;
pub mod pipeline;
pub mod pose;
pub mod process;
pub mod progress;
pub mod recording;
pub mod render;
pub mod scene;
pub mod simulate;
pub mod skeleton;
pub mod stats;
pub mod stress_map;
pub mod synth;
pub mod transport;
