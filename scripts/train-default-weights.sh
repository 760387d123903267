#!/usr/bin/env bash
# Reproduces core/src/default_weights.bin (goji_core::weights::DEFAULT_BLOB) bit for bit.
#
# 1. Renders the simulator's paper split: 120 labelled frames, 30 per lighting category
#    (1 low sun, 2 bright, 3 dappled shadows, 4 cloudy), growth stage drawn per frame
#    (green, light green, yellow-green, mixed); frames 1-100 train, 101-120 test (split.json).
# 2. Trains the 27-27-1 net on 4000 class-balanced pixels of each training frame, 40 epochs
#    of per-sample SGD (learning rate 0.02, momentum 0.9, seed 1), single-threaded, on
#    affine-normalised frames (goji-core's `exposure`: each frame's dark and bright ends mapped
#    to fixed levels; the blob, version 2, records it), then quantises it and writes the blob
#    (atomically) and the loss curve beside it.
# 3. Prints the blob's SHA-256 and the float vs fixed-point precision on the test frames.
#
# Same commit, same bytes: the frames are a pure function of (seed, frame number), the trainer
# uses only seeded randomness, libm's pure-Rust expf and a fixed operation order. A change to the
# renderer (sim/src/render.rs, garden, lighting, camera) changes the frames and so the weights:
# rerun this script and commit the new blob with it.
#
# Usage: scripts/train-default-weights.sh [DATASET_DIR]   (default: target/default-weights-data)
# Measured: 65 s wall for the whole script (incremental build, render, training ~9 s CPU).
set -euo pipefail
cd "$(dirname "$0")/.."
TARGET="${CARGO_TARGET_DIR:-target}"
DATA="${1:-$TARGET/default-weights-data}"
cargo build --release -p goji-sim --bin goji
GOJI="$TARGET/release/goji"
rm -rf "$DATA"
"$GOJI" dataset "$DATA" --paper-split --seed 1 --threads 2
"$GOJI" train "$DATA" --out core/src/default_weights.bin --plot "$DATA/default_weights.loss.png" \
  --split train --epochs 40 --pixels-per-image 4000 --balanced true \
  --learning-rate 0.02 --momentum 0.9 --input affine --seed 1
sha256sum core/src/default_weights.bin
