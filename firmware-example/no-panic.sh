#!/usr/bin/env bash
# No-panic proof for the release firmware (issue 7, item 4).
#
# `--features panic-never` swaps the panic handler for a call to a symbol
# that exists nowhere. The release build links with --gc-sections, so the
# handler survives only if some reachable code can still panic: a successful
# link proves no panic path is left (in everything linked: the detector, the
# board code, core::fmt and the semihosting crate).
#
# If the link fails, this script lists the surviving panic paths from the
# normal build's disassembly: every function from which a direct call chain
# reaches the panic handler (calls through function pointers, e.g. fmt's
# `dyn Write`, are not followed, so the list can be incomplete; the link is
# the proof, the list is the explanation).
#
# Usage: firmware-example/no-panic.sh       exit 0 = proven panic-free
set -euo pipefail
cd "$(dirname "$0")"

if cargo build --release --locked --features panic-never 2>/tmp/goji-no-panic.$$.log; then
    rm -f /tmp/goji-no-panic.$$.log
    echo "no-panic: OK: the panic-never release build links; no panic path is reachable"
    exit 0
fi
grep -E '>>> referenced by' /tmp/goji-no-panic.$$.log | head -n 5 || true
rm -f /tmp/goji-no-panic.$$.log

objdump_bin=""
for c in llvm-objdump $(ls "$(rustc --print sysroot)"/lib/rustlib/*/bin/llvm-objdump 2>/dev/null); do
    if command -v "$c" >/dev/null 2>&1; then objdump_bin=$c; break; fi
done
elf=$(cargo build --release --locked --message-format=json-render-diagnostics \
    | sed -n 's/.*"executable":"\([^"]*\)".*/\1/p' | tail -n 1)
echo "no-panic: FAILED: the panic-never build does not link; panic paths remain."
if [[ -z "$objdump_bin" ]]; then
    echo "no-panic: (install llvm-objdump, e.g. rustup component add llvm-tools, for the list)"
    exit 1
fi
echo "Functions that reach the panic handler by direct calls (depth: callee chain length):"
dis=$("$objdump_bin" -d --no-show-raw-insn -C "$elf")
report=$(awk '
    /^[0-9a-f]+ <.*>:$/ {
        n = $0; sub(/^[0-9a-f]+ </, "", n); sub(/>:$/, "", n)
        if (n !~ /^\$/) fn = n          # skip $t/$d mapping symbols
        next
    }
    /\t(bl|b|b\.w|blx|beq\.w|bne\.w)\t0x[0-9a-f]+ </ {
        c = $0; sub(/^[^<]*</, "", c); sub(/>.*/, "", c); sub(/\+0x.*/, "", c)
        a = $1; sub(/:$/, "", a)
        if (c != fn) {
            key = fn SUBSEP c
            if (!(key in seen)) { seen[key] = 1; callers[c] = callers[c] "\x1f" fn; callees[fn] = callees[fn] "\x1f" c }
            sites[key] = sites[key] " " a
        }
    }
    END {
        root = "__rustc::rust_begin_unwind"
        depth[root] = 0; queue[0] = root; head = 0; tail = 1
        while (head < tail) {
            f = queue[head++]
            m = split(callers[f], cs, "\x1f")
            for (i = 2; i <= m; i++) if (!(cs[i] in depth)) {
                depth[cs[i]] = depth[f] + 1; via[cs[i]] = f; queue[tail++] = cs[i]
            }
        }
        for (k = 1; k < tail; k++) {
            f = queue[k]
            printf "  %2d  %s\n        -> %s\n", depth[f], f, via[f]
            # Call sites in project code (not in core or the runtime): their
            # inlined source locations follow.
            if (f !~ /^(<?core::|<?compiler_builtins|__rustc|_\$LT\$core|main$|__stext$)/) {
                m = split(callees[f], ce, "\x1f")
                for (i = 2; i <= m; i++) if (ce[i] in depth) print "SITES" sites[f SUBSEP ce[i]]
            }
        }
    }' <<<"$dis")
while IFS= read -r line; do
    if [[ "$line" == SITES* ]]; then
        for a in ${line#SITES}; do
            echo "        call site 0x$a, inlined from:"
            if command -v llvm-symbolizer >/dev/null 2>&1; then
                llvm-symbolizer --obj="$elf" -i -C "0x$a" | sed -n 'n;p' | sed 's/^/          /'
            fi
        done
    else
        echo "$line"
    fi
done <<<"$report"
exit 1
