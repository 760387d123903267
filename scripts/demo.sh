#!/usr/bin/env bash
# The main job (README): drive the simulated robot down a row steered only by
# the detector, then render the paper's 120-frame split, evaluate the paper's
# pipeline and ours side by side, and draw overlays for a person to look at.
# Everything is seeded: the same command gives the same numbers.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-out}
mkdir -p "$out"

# With Rerun (goji-viz): the closed-loop run writes a recording. A first build compiles
# ~400 more crates for it (README, "Visual debugging").
cargo build --release --locked -p goji-sim --features rerun --bin goji
goji="${CARGO_TARGET_DIR:-target}/release/goji"

echo "== closed loop: default scenario (recording: $out/closed-loop.rrd; look at it with: rerun $out/closed-loop.rrd)"
"$goji" sim --scenario straight --seed 1 --length 10 --rrd "$out/closed-loop.rrd"

echo; echo "== the paper's split, simulated (1-100 train, 101-120 test)"
"$goji" dataset "$out/paper-split" --paper-split --seed 1

echo; echo "== evaluation on the test frames: paper-faithful vs default pipeline"
"$goji" eval "$out/paper-split" --split test --config both

echo; echo "== overlays of the test frames in $out/overlays"
"$goji" detect "$out"/paper-split/01{0[1-9],1[0-9],20}.png --out "$out/overlays"
