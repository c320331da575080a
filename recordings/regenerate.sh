#!/usr/bin/env bash
# Regenerates the synthetic pose recordings in this folder (deterministic: same bytes for
# the same tryon version). Run from the project root: bash recordings/regenerate.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
B=target/release/tryon
for m in walk arm-swing turn cross-arms squat; do
  $B record synth --motion $m --seconds 4 --out recordings/$m.mcap
done
$B record synth --motion t-pose --seconds 2 --out recordings/t-pose.mcap
# The walk `tryon bench latency` loops: 10 s = nine whole strides (0.9 strides/s), no seam.
$B record synth --motion walk --seconds 10 --out recordings/walk-10s.mcap
# A walk as a real sensor would deliver it: 1 cm jitter, 2 % dropouts and inferred joints.
$B record synth --motion walk --seconds 4 --noise 0.01 --dropouts 0.02 --seed 1 --out recordings/walk-noisy.mcap
