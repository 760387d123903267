#!/usr/bin/env bash
# Prints the firmware's memory and time budgets against the goals of issue 7:
#   flash (text + rodata, + the .data init image) <= 128 KiB
#   RAM (data + bss + stack high-water, frame buffer included) <= 512 KiB
#   workspace <= 160 KiB, <= 33 ms per frame at 480 MHz
# One command: builds the release firmware, reads its sections with
# `llvm-size -A` (or binutils `size -A`), runs it under QEMU with
# `-icount shift=0` and reads the instruction counts and the stack high-water
# mark it prints.
#
# Usage: firmware-example/budget.sh [--strict] [--stages]
#   --strict: exit non-zero when a goal is missed (default: report only;
#   a failing firmware run always exits non-zero).
#   --stages: also run the `stages` build and print instructions per stage.
#
# Time assumption, written down: 1 instruction = 1 cycle at 480 MHz. The
# Cortex-M7 is dual-issue (best case ~0.5 cycles/instruction on straight
# integer code), but flash wait states, cache misses and load-use stalls push
# the other way; with code and data in TCM/cache ~1 cycle/instruction is the
# usual planning figure. Measure on the board before relying on it.
set -euo pipefail
cd "$(dirname "$0")"

strict=0
stages=0
for arg in "$@"; do
    case "$arg" in
        --strict) strict=1 ;;
        --stages) stages=1 ;;
        *) echo "budget: unknown option $arg" >&2; exit 2 ;;
    esac
done

if command -v llvm-size >/dev/null 2>&1; then
    SIZE=llvm-size
elif command -v size >/dev/null 2>&1; then
    SIZE=size
else
    echo "budget: neither llvm-size nor size (binutils) found" >&2
    exit 1
fi

elf=$(cargo build --release --locked --message-format=json-render-diagnostics \
    | sed -n 's/.*"executable":"\([^"]*\)".*/\1/p' | tail -n 1)
[[ -n "$elf" && -f "$elf" ]] || { echo "budget: no firmware executable built" >&2; exit 1; }

# Section sizes (bytes) from `size -A`.
sec() { "$SIZE" -A "$elf" | awk -v s="$1" '$1 == s { print $2; f = 1 } END { if (!f) print 0 }'; }
vectors=$(sec .vector_table); text=$(sec .text); rodata=$(sec .rodata)
data=$(sec .data); bss=$(sec .bss); uninit=$(sec .uninit); frames=$(sec .goji_frames)

log=$(mktemp)
trap 'rm -f "$log"' EXIT
status=0
timeout 600 cargo run --release --locked -q >"$log" 2>&1 || status=$?

val() { sed -n "s/^$1 *\([0-9][0-9]*\).*/\1/p" "$log" | head -n 1; }
ws=$(val "workspace bytes:")
framebuf=$(val "frame buffer bytes:")
stack=$(val "stack high-water:")
stack_region=$(sed -n 's/^stack high-water: [0-9]* of \([0-9]*\).*/\1/p' "$log" | head -n 1)

kib() { awk -v b="$1" 'BEGIN { printf "%.1f KiB", b / 1024 }'; }
# verdict VALUE GOAL: prints ok/OVER. It runs in $(...), so the strict flag
# is set by `check` in the main shell.
verdict() { if (( $1 <= $2 )); then echo "ok"; else echo "OVER"; fi; }
over=0
check() { if (( $1 > $2 )); then over=1; fi; }

flash=$((vectors + text + rodata + data))
ram_static=$((data + bss + uninit))
ram_all=$((ram_static + ${stack:-0}))
check "$flash" $((128 * 1024))
check "$ram_all" $((512 * 1024))
[[ -n "$ws" ]] && check "$ws" $((160 * 1024))

echo "goji-firmware-example budgets (thumbv7em-none-eabihf, release, QEMU mps2-an500)"
echo "  elf: $elf  (sizes from $SIZE -A)"
printf '  %-44s %8d B  %10s  goal 128 KiB  %s\n' "flash: vectors+text+rodata+.data image" \
    "$flash" "$(kib $flash)" "$(verdict $flash $((128 * 1024)))"
printf '  %-44s %8s\n' "  (.vector_table / .text / .rodata / .data)" "$vectors / $text / $rodata / $data"
printf '  %-44s %8d B  %10s  (test frames only; not on a board)\n' "test frames (.goji_frames)" \
    "$frames" "$(kib $frames)"
printf '  %-44s %8d B  %10s\n' "RAM static: data+bss+uninit" "$ram_static" "$(kib $ram_static)"
printf '  %-44s %8s B\n' "  of which RGB frame buffer" "${framebuf:-?}"
if [[ -n "$ws" ]]; then
    printf '  %-44s %8d B  %10s  goal 160 KiB  %s\n' "  of which Workspace" "$ws" "$(kib $ws)" \
        "$(verdict $ws $((160 * 1024)))"
fi
printf '  %-44s %8s B  (of a %s B stack region)\n' "stack high-water (painted stack)" \
    "${stack:-?}" "${stack_region:-?}"
printf '  %-44s %8d B  %10s  goal 512 KiB  %s\n' "RAM in all: static + stack high-water" \
    "$ram_all" "$(kib $ram_all)" "$(verdict $ram_all $((512 * 1024)))"

echo "  per frame and config (full = DetectorConfig::DEFAULT, half = the same with Subsample::Half,"
echo "  fast = half with the GA's early stop, driving = DetectorConfig::DRIVING;"
echo "  QEMU -icount shift=0: timer ticks x 40 = instructions; 1 insn = 1 cycle @ 480 MHz):"
while read -r idx name insns; do
    check "$insns" $((33 * 480000))
    ms=$(awk -v i="$insns" 'BEGIN { printf "%.2f", i / 480000 }')
    printf '    frame %-3s %-7s %12d insns  %8s ms  goal 33 ms  %s\n' "$idx" "$name" "$insns" "$ms" \
        "$(verdict "$insns" $((33 * 480000)))"
done < <(sed -n 's/^frame \([0-9]*\) \([a-z]*\) insns: \([0-9]*\).*/\1 \2 \3/p' "$log")
# Mean per configuration.
sed -n 's/^frame [0-9]* \([a-z]*\) insns: \([0-9]*\).*/\1 \2/p' "$log" | awk '
    { n[$1]++; s[$1] += $2; if (!($1 in order)) { order[$1] = ++k; names[k] = $1 } }
    END { for (i = 1; i <= k; i++) { c = names[i]; m = s[c] / n[c];
          printf "    mean  %-7s %12.0f insns  %8.2f ms  (%d frames)\n", c, m, m / 480000, n[c] } }'

sed -n 's/^stage /    stage /p; s/^calibration: /  calibration: /p' "$log"
grep -E '^result:' "$log" | sed 's/^/  /' || true

if (( stages )); then
    echo "  per stage (cargo run --release --features stages; stack figures include a baseline):"
    timeout 900 cargo run --release --locked -q --features stages 2>/dev/null \
        | sed -n 's/^stage /    /p' || echo "    (stages run failed)"
fi

if (( status != 0 )); then
    echo "budget: the firmware run failed (exit $status); its output:" >&2
    cat "$log" >&2
    exit "$status"
fi
if (( strict && over )); then
    echo "budget: a goal is missed (--strict)" >&2
    exit 2
fi
