#!/usr/bin/env bash
# The project's test command (README): installs what it needs, then runs
# every check. CI runs exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."

# Each step prints the time so far: CI must stay under 30 minutes (README).
step() { echo; echo "== [$((SECONDS / 60)) min $((SECONDS % 60)) s] $*"; }

scripts/setup.sh

step "format and lints"
cargo fmt --all --check
# goji-viz (Rerun, ~400 crates) is linted in the viz step below, in its own profile.
cargo clippy --workspace --exclude goji-viz --all-targets --locked -- -D warnings

step "goji-core builds for the Cortex-M7 (no_std, no alloc)"
cargo build -p goji-core --release --locked --target thumbv7em-none-eabihf

step "firmware: lints, build, run under QEMU (exit 0 = every frame bit-exact with the host)"
(cd firmware-example && cargo fmt --check && cargo clippy --release --locked --features stages -- -D warnings)
(cd firmware-example && cargo run --release --locked)
firmware-example/no-panic.sh
firmware-example/budget.sh

step "workspace tests (without Rerun: goji-sim's rerun feature is off)"
cargo test --workspace --exclude goji-viz --locked

step "viz (issue 6): goji-viz and goji-sim --features rerun, once, in the cheap viz profile"
# One profile and one package/feature selection for lints, tests and scripts/viz-check.sh, so
# Rerun is compiled once (another selection unifies other features and recompiles most of it).
viz=(--profile viz --locked -p goji-viz -p goji-sim --features goji-sim/rerun)
# Clippy rides on the test build: clippy-driver as the workspace wrapper lints the workspace
# crates while compiling them for real, so Rerun's ~400 crates are not compiled a second time in
# check mode (what `cargo clippy` would do: about a third of this step). The lint set is the same:
# cargo passes [workspace.lints] either way, and -D warnings comes in through CLIPPY_ARGS.
(
    RUSTC_WORKSPACE_WRAPPER="$(rustup which clippy-driver 2>/dev/null || command -v clippy-driver)"
    export RUSTC_WORKSPACE_WRAPPER
    export CLIPPY_ARGS="-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__"
    # The other test files hold no Rerun code and are linted above without the feature; linking
    # each of them against Rerun would cost more than the check build saved.
    cargo test "${viz[@]}" --lib --bins --test roundtrip --test recording
    scripts/viz-check.sh
)

step "fuzz smoke: every cargo-fuzz target briefly (issue 8; long runs: fuzz/README.md)"
scripts/fuzz-smoke.sh

step "all checks passed"
