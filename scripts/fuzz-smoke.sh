#!/usr/bin/env bash
# Fuzz smoke run (issue 8): every cargo-fuzz target of fuzz/ for a short while, on stable Rust.
#
#   scripts/fuzz-smoke.sh              # each target a fixed number of executions (CI smoke)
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
# The smoke run is a fixed libFuzzer seed and a fixed number of executions per target: the same
# mutations in the same order on every machine, so CI cannot fail at random, nor find on a faster
# machine what a slower one never reached (a time limit alone did: session 3's CI). About 15 s
# each on this machine. FUZZ_SECONDS switches to a time-limited hunting run (then set FUZZ_SEED=0
# so libFuzzer picks a seed).
seed="${FUZZ_SEED:-1}"
runs_for() {
    case "$1" in
        detect) echo 4000 ;;
        weights) echo 300000 ;;
        *) echo 400000 ;;
    esac
}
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
    if [ -n "${FUZZ_SECONDS:-}" ]; then
        limit="-max_total_time=$FUZZ_SECONDS"
        echo "fuzz-smoke: $t for ${FUZZ_SECONDS}s"
    else
        limit="-runs=$(runs_for "$t")"
        echo "fuzz-smoke: $t, $(runs_for "$t") executions"
    fi
    log="$scratch/$t.log"
    if ! cargo fuzz run -s none -a "$t" "$scratch/$t" "corpus/$t" -- \
        "$limit" -seed="$seed" -max_len=8192 -print_final_stats=1 >"$log" 2>&1; then
        grep -v '^#' "$log" | tail -40
        echo "fuzz-smoke: $t FAILED (input in fuzz/artifacts/$t/)"
        exit 1
    fi
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1)
    echo "fuzz-smoke: $t ok: ${execs:-?} executions, $cov"
done
