#!/usr/bin/env bash
# The project's test command (README): installs what it needs, then runs
# every check. CI runs exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."

# Each step prints the time so far: CI must stay under 30 minutes (README).
step() { echo; echo "== [$((SECONDS / 60)) min $((SECONDS % 60)) s] $*"; }

scripts/setup.sh

# Clippy rides on the real builds: clippy-driver as the workspace wrapper lints every workspace
# crate while compiling it, so no dependency is compiled a second time in check mode (what
# `cargo clippy` does). The lint set is the same: cargo
# passes [workspace.lints] either way, and -D warnings comes in through CLIPPY_ARGS. Exported for
# every cargo below, so the builds agree and none rebuilds another's output (the firmware test
# runs cargo in firmware-example/ too).
RUSTC_WORKSPACE_WRAPPER="$(rustup which clippy-driver 2>/dev/null || command -v clippy-driver)"
export RUSTC_WORKSPACE_WRAPPER
export CLIPPY_ARGS="-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__"

step "format"
cargo fmt --all --check

step "goji-core builds for the Cortex-M7 (no_std, no alloc)"
cargo build -p goji-core --release --locked --target thumbv7em-none-eabihf

step "firmware: build and lints, run under QEMU (exit 0 = every frame bit-exact with the host)"
# The stages build is linted (and built) here; budget.sh's runs use the plain one.
(cd firmware-example && cargo fmt --check && cargo build --release --locked --features stages)
(cd firmware-example && cargo run --release --locked)
firmware-example/no-panic.sh
firmware-example/budget.sh

step "workspace build, lints and tests (without Rerun: goji-sim's rerun feature is off)"
# Every target is built (and so linted), the benches and examples too; then the tests run.
cargo test --workspace --exclude goji-viz --all-targets --no-run --locked
cargo test --workspace --exclude goji-viz --locked

step "viz (issue 6): goji-viz and goji-sim --features rerun, once, in the cheap viz profile"
# One profile and one package/feature selection for lints, tests and scripts/viz-check.sh, so
# Rerun is compiled once (another selection unifies other features and recompiles most of it).
viz=(--profile viz --locked -p goji-viz -p goji-sim --features goji-sim/rerun)
# The other test files hold no Rerun code and are linted above without the feature; linking
# each of them against Rerun would cost more than the check build saved.
cargo test "${viz[@]}" --lib --bins --test roundtrip --test recording
scripts/viz-check.sh

step "fuzz smoke: every cargo-fuzz target briefly (issue 8; long runs: fuzz/README.md)"
# Without the lint wrapper: cargo-fuzz's instrumented build of the fuzz crate is not linted.
env -u RUSTC_WORKSPACE_WRAPPER -u CLIPPY_ARGS scripts/fuzz-smoke.sh

step "all checks passed"
