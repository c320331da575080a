//! tryon: real-time, motion-driven virtual try-on.
//!
//! Pipeline (one module per stage):
//! pose stream (`pose`, `recording`, `import`, `synth`) → `clean` → `skeleton` (swing/twist
//! retargeting) → `avatar` (scaled LBS, collision body) → `cloth` (garment dynamics,
//! collisions, strain) → `render`. `transport`/`process` connect capture, sim and render
//! over iceoryx2 shared memory; `fit` is the paper's garment transfer; `bench` measures.
//!
//! Units: metres, seconds, kilograms; right-handed, Y up.

pub mod cli;
pub mod cloth;
pub mod garment;
pub mod geometry;
pub mod measurements;
pub mod scene;
pub mod skeleton;
pub mod stress_map;
