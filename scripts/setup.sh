#!/usr/bin/env bash
# Installs what the tests need on a fresh machine that has only the Rust
# toolchain. Idempotent. Any step that fails stops the run loudly: a missing
# target or emulator must never turn into a silently skipped test.
set -euo pipefail

log() { printf '\n== setup: %s\n' "$*"; }

log "rust components and the Cortex-M7 target"
rustup component add clippy rustfmt llvm-tools >/dev/null
if ! rustup target add thumbv7em-none-eabihf; then
    echo "FATAL: cannot install the thumbv7em-none-eabihf target; the firmware build cannot be checked" >&2
    exit 1
fi

if ! command -v qemu-system-arm >/dev/null 2>&1; then
    log "qemu-system-arm (Cortex-M7 board mps2-an500)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq || { echo "FATAL: apt-get update failed" >&2; exit 1; }
    apt-get install -y -qq qemu-system-arm >/dev/null || {
        echo "FATAL: cannot install qemu-system-arm; the firmware test cannot run" >&2
        exit 1
    }
fi
qemu-system-arm --version | head -n 1
