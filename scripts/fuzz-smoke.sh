#!/usr/bin/env bash
# Fuzz smoke run (issue 8): every cargo-fuzz target of fuzz/ for a short while, on stable Rust.
#
#   scripts/fuzz-smoke.sh              # each target FUZZ_SECONDS (default 25) seconds
#   FUZZ_SECONDS=600 FUZZ_SEED=0 scripts/fuzz-smoke.sh detect   # one target, the 10-minute run
#
# Installs cargo-fuzz if it is missing. Runs from a scratch copy of the committed seeds
# (fuzz/corpus/<target>), so the repository is not changed; a crash fails the script and leaves
# its input in fuzz/artifacts/<target>/ (reproduce: cargo fuzz run -s none -a TARGET FILE).
# Build flags: -s none (no sanitizer, so stable rustc works), -a (debug assertions and overflow
# checks: an overflow in the detector is a finding, not a silent wrap).
set -euo pipefail

root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root/fuzz"
seconds="${FUZZ_SECONDS:-25}"
# A fixed libFuzzer seed makes the smoke run the same mutations every time (CI must not fail at
# random); FUZZ_SEED=0 lets libFuzzer pick one, as a long hunting run should.
seed="${FUZZ_SEED:-1}"
export CARGO_TARGET_DIR="${FUZZ_TARGET_DIR:-$root/target-fuzz}"
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(detect weights loaders)

if ! cargo fuzz --version >/dev/null 2>&1; then
    echo "fuzz-smoke: installing cargo-fuzz"
    cargo install cargo-fuzz --version 0.13.2 --locked
fi

scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
for t in "${targets[@]}"; do
    mkdir -p "$scratch/$t"
    echo "fuzz-smoke: $t for ${seconds}s"
    log="$scratch/$t.log"
    if ! cargo fuzz run -s none -a "$t" "$scratch/$t" "corpus/$t" -- \
        -max_total_time="$seconds" -seed="$seed" -max_len=8192 -print_final_stats=1 >"$log" 2>&1; then
        grep -v '^#' "$log" | tail -40
        echo "fuzz-smoke: $t FAILED (input in fuzz/artifacts/$t/)"
        exit 1
    fi
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1)
    echo "fuzz-smoke: $t ok: ${execs:-?} executions, $cov"
done
