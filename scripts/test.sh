#!/usr/bin/env bash
# The project's test command (README): installs what it needs, then runs
# every check. CI runs exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/setup.sh

echo; echo "== format and lints"
cargo fmt --all --check
# goji-viz (Rerun, ~400 crates) is linted in the viz step below, in its own profile.
cargo clippy --workspace --exclude goji-viz --all-targets --locked -- -D warnings

echo; echo "== goji-core builds for the Cortex-M7 (no_std, no alloc)"
cargo build -p goji-core --release --locked --target thumbv7em-none-eabihf

echo; echo "== firmware: lints, build, run under QEMU (exit 0 = every frame bit-exact with the host)"
(cd firmware-example && cargo fmt --check && cargo clippy --release --locked --features stages -- -D warnings)
(cd firmware-example && cargo run --release --locked)
firmware-example/no-panic.sh
firmware-example/budget.sh

echo; echo "== workspace tests (without Rerun: goji-sim's rerun feature is off)"
cargo test --workspace --exclude goji-viz --locked

echo; echo "== viz (issue 6): goji-viz and goji-sim --features rerun, once, in the cheap viz profile"
# One profile and one package/feature selection for lints, tests and scripts/viz-check.sh, so
# Rerun is compiled once (another selection unifies other features and recompiles most of it).
viz=(--profile viz --locked -p goji-viz -p goji-sim --features goji-sim/rerun)
cargo clippy "${viz[@]}" --lib --bins --tests -- -D warnings
cargo test "${viz[@]}" --lib --test roundtrip --test recording
scripts/viz-check.sh

echo; echo "== fuzz smoke: every cargo-fuzz target briefly (issue 8; long runs: fuzz/README.md)"
FUZZ_SECONDS="${FUZZ_SECONDS:-15}" scripts/fuzz-smoke.sh
