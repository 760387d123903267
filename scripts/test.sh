#!/usr/bin/env bash
# The project's test command (README): installs what it needs, then runs
# every check. CI runs exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/setup.sh

echo; echo "== format and lints"
cargo fmt --all --check
cargo clippy --workspace --all-targets --locked -- -D warnings

echo; echo "== goji-core builds for the Cortex-M7 (no_std, no alloc)"
cargo build -p goji-core --release --locked --target thumbv7em-none-eabihf

echo; echo "== firmware: lints, build, run under QEMU (exit 0 = every frame bit-exact with the host)"
(cd firmware-example && cargo fmt --check && cargo clippy --release --locked --features stages -- -D warnings)
(cd firmware-example && cargo run --release --locked)
firmware-example/no-panic.sh
firmware-example/budget.sh

echo; echo "== workspace tests"
cargo test --workspace --locked

echo; echo "== fuzz smoke: every cargo-fuzz target briefly (issue 8; long runs: fuzz/README.md)"
FUZZ_SECONDS="${FUZZ_SECONDS:-15}" scripts/fuzz-smoke.sh
