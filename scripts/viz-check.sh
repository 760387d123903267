#!/usr/bin/env bash
# Records a short closed-loop run (`goji sim --rrd`) and checks the file with Rerun's own tools:
# `rerun rrd verify` (the viewer can load and interpret every chunk) and `rerun rrd stats`.
# Installs the `rerun` CLI (pip install rerun-sdk==0.36.3, the SDK version goji-viz pins) when it
# is missing or another version, and fails loudly if that install fails.
#
#   scripts/viz-check.sh [--screenshot PNG]
#
# Env: CARGO_TARGET_DIR (as for cargo), VIZ_CHECK_DIR (default target-viz-check/).
# --screenshot also renders the recording headless (needs mesa-vulkan-drivers + libvulkan1).
set -euo pipefail
cd "$(dirname "$0")/.."

want=0.36.3
shot=""
if [[ "${1:-}" == "--screenshot" ]]; then
    shot=${2:?"--screenshot needs a PNG path"}
fi

find_rerun() {
    local scripts
    scripts=$(python3 -c 'import sysconfig; print(sysconfig.get_path("scripts"))' 2>/dev/null || true)
    if [[ -n "$scripts" && -x "$scripts/rerun" ]]; then
        echo "$scripts/rerun"
    elif command -v rerun >/dev/null 2>&1; then
        command -v rerun
    fi
}

rerun_bin=$(find_rerun)
if [[ -z "$rerun_bin" ]] || ! "$rerun_bin" --version 2>/dev/null | grep -q "rerun-cli $want "; then
    echo "viz-check: installing the rerun CLI (pip install rerun-sdk==$want)"
    if ! python3 -m pip install --quiet --disable-pip-version-check "rerun-sdk==$want"; then
        echo "viz-check: FAILED: pip install rerun-sdk==$want did not work" >&2
        exit 1
    fi
    command -v pyenv >/dev/null 2>&1 && pyenv rehash || true
    rerun_bin=$(find_rerun)
    if [[ -z "$rerun_bin" ]]; then
        echo "viz-check: FAILED: rerun-sdk installed but no rerun executable found" >&2
        exit 1
    fi
fi
"$rerun_bin" analytics disable >/dev/null 2>&1 || true
echo "viz-check: $("$rerun_bin" --version 2>/dev/null | head -n 1 | cut -c1-60)"

out=${VIZ_CHECK_DIR:-target-viz-check}
mkdir -p "$out"
rrd="$out/closed-loop.rrd"
rm -f "$rrd"
cargo build --quiet -p goji-sim --bin goji
bin="${CARGO_TARGET_DIR:-target}/debug/goji"
"$bin" sim --scenario straight --seed 1 --length 3 --rrd "$rrd"
test -s "$rrd" || { echo "viz-check: FAILED: no recording written" >&2; exit 1; }
echo "viz-check: $(du -h "$rrd" | cut -f1) $rrd"

"$rerun_bin" rrd verify "$rrd"
stats=$("$rerun_bin" rrd stats "$rrd")
echo "$stats"
# The recording must hold the camera, world and metrics parts.
for e in camera/image camera/soil world/robot metrics; do
    if ! "$rerun_bin" rrd print "$rrd" 2>/dev/null | grep -q "$e"; then
        echo "viz-check: FAILED: no $e in $rrd" >&2
        exit 1
    fi
done

if [[ -n "$shot" ]]; then
    mkdir -p "$(dirname "$shot")"
    "$rerun_bin" --headless --bind 127.0.0.1 --window-size 1600x900 --screenshot-to "$shot" "$rrd"
    test -s "$shot" || { echo "viz-check: FAILED: no screenshot" >&2; exit 1; }
    echo "viz-check: screenshot $shot"
fi
echo "viz-check: ok"
