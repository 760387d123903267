#!/usr/bin/env bash
# Records a short closed-loop run (`goji sim --rrd`) and checks the file with Rerun's own tools:
# `rerun rrd verify` (the viewer can load and interpret every chunk) and `rerun rrd stats`.
# Installs the `rerun` CLI (pip install rerun-sdk==0.36.3, the SDK version goji-viz pins) when it
# is missing or another version, and fails loudly if that install fails.
#
#   scripts/viz-check.sh [--screenshot PNG]
#
# Env: CARGO_TARGET_DIR (as for cargo), VIZ_CHECK_DIR (default target-viz-check/), VIZ_LENGTH
# (row length in m, default 3).
# --screenshot also renders a mid-run frame of the recording headless (needs mesa-vulkan-drivers
# + libvulkan1; pngquant, if present, shrinks the PNG). VIZ_SHOT_SHARE, VIZ_SHOT_WAIT,
# VIZ_SHOT_PORT: see below.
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
have=""
[[ -n "$rerun_bin" ]] && have=$("$rerun_bin" --version 2>/dev/null || true)
if [[ "$have" != "rerun-cli $want "* ]]; then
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
# Exactly the test build of scripts/test.sh's viz step (profile viz, goji-sim --features rerun),
# which also builds the goji binary, so CI compiles nothing more here. (A plain `cargo build`
# resolves features without goji-sim's dev-dependencies and recompiles ~55 crates.)
cargo test --quiet --no-run --profile viz --locked -p goji-viz -p goji-sim --features goji-sim/rerun \
    --lib --test roundtrip --test recording
bin="${CARGO_TARGET_DIR:-target}/viz/goji"
"$bin" sim --scenario straight --seed 1 --length "${VIZ_LENGTH:-3}" --rrd "$rrd"
test -s "$rrd" || { echo "viz-check: FAILED: no recording written" >&2; exit 1; }
echo "viz-check: $(du -h "$rrd" | cut -f1) $rrd"

"$rerun_bin" rrd verify "$rrd"
stats=$("$rerun_bin" rrd stats "$rrd")
echo "$stats"
# The recording must hold the camera, world and metrics parts.
# (Printed once into a variable: `rrd print | grep -q` would fail under pipefail when grep
# exits early and the printer gets SIGPIPE.)
printed=$("$rerun_bin" rrd print "$rrd" 2>/dev/null)
for e in camera/image camera/soil world/robot metrics; do
    if ! grep -q "$e" <<<"$printed"; then
        echo "viz-check: FAILED: no $e in $rrd" >&2
        exit 1
    fi
done

if [[ -n "$shot" ]]; then
    # Headless viewer on a mid-run frame, screenshot through Rerun's ViewerClient once the file
    # has loaded (`--screenshot-to` fires before an 11 MB file is in and its JPEGs decoded).
    # The blueprint follows the latest data, so a finished file opens on its last frame, past the
    # row end where the camera sees only soil; the first VIZ_SHOT_SHARE percent of the file (a
    # prefix, as a killed run leaves: every flushed frame decodes) opens mid-run instead.
    # The viewer binary itself is started (pip's `rerun` is a Python wrapper: killing the
    # wrapper would leave the viewer running).
    viewer=$(python3 -c 'import os, rerun_cli; print(os.path.join(os.path.dirname(rerun_cli.__file__), "rerun"))')
    cut="$out/closed-loop-prefix.rrd"
    size=$(stat -c %s "$rrd")
    head -c $((size * ${VIZ_SHOT_SHARE:-55} / 100)) "$rrd" >"$cut"
    port=${VIZ_SHOT_PORT:-9877}
    mkdir -p "$(dirname "$shot")"
    rm -f "$shot"
    RUST_LOG=error "$viewer" --headless --bind 127.0.0.1 --port "$port" --window-size 1600x900 \
        --hide-welcome-screen "$cut" >"$out/viewer.log" 2>&1 &
    vpid=$!
    trap 'kill "$vpid" 2>/dev/null || true' EXIT
    sleep "${VIZ_SHOT_WAIT:-15}"
    python3 - "$port" "$(realpath -m "$shot")" <<'PY'
import os, sys, time
from rerun.experimental import ViewerClient
port, path = sys.argv[1], sys.argv[2]
ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy").save_screenshot(path)
for _ in range(60):
    if os.path.exists(path) and os.path.getsize(path) > 0:
        break
    time.sleep(0.5)
PY
    kill "$vpid" 2>/dev/null || true
    wait "$vpid" 2>/dev/null || true
    trap - EXIT
    test -s "$shot" || { echo "viz-check: FAILED: no screenshot (viewer log: $out/viewer.log)" >&2; exit 1; }
    if command -v pngquant >/dev/null 2>&1; then
        pngquant --force --skip-if-larger --quality 60-90 --output "$shot" "$shot" || true
    fi
    echo "viz-check: screenshot $shot ($(du -h "$shot" | cut -f1))"
fi
echo "viz-check: ok"
