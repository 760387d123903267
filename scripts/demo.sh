#!/usr/bin/env bash
# The main job (README): drive the simulated robot down a row steered only by
# the detector, then render the paper's 120-frame split, evaluate the paper's
# pipeline and ours side by side, and draw overlays for a person to look at.
# Everything is seeded: the same command gives the same numbers.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-out}
mkdir -p "$out"

cargo build --release --locked -p goji-sim --bin goji
goji="${CARGO_TARGET_DIR:-target}/release/goji"

echo "== closed loop: default scenario"
"$goji" sim --scenario straight --seed 1 --length 10

echo; echo "== the paper's split, simulated (1-100 train, 101-120 test)"
"$goji" dataset "$out/paper-split" --paper-split --seed 1

echo; echo "== evaluation on the test frames: paper-faithful vs default pipeline"
"$goji" eval "$out/paper-split" --split test --config both

echo; echo "== overlays of the test frames in $out/overlays"
"$goji" detect "$out"/paper-split/01{0[1-9],1[0-9],20}.png --out "$out/overlays"
