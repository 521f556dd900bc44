#!/usr/bin/env bash
# Side-by-side benchmark of query synthesis (thesis section 5.4) in one invocation:
#   1. builds and runs core/benches/synthesis.rs in its quick mode (CONSIM_BENCH_QUERIES,
#      default 20 timed queries per configuration): Rust multi-start L-BFGS with the adjoint
#      gradient, per-query median and minimum (ms) for M = 100 and 1000, one and three starts;
#   2. runs core/benches/scipy_synthesis_baseline.py on the same workload (scipy L-BFGS-B with
#      finite-difference gradients; it makes its own venv under target/scipy-venv with numpy
#      and scipy from PyPI on first use): ONE query of three starts per M, because one query
#      takes tens of seconds to minutes. Each scipy start is bounded by L-BFGS-B's default
#      maxfun = 15000 objective calls, so the scipy part is bounded; measured 4.3 min in all on
#      the shared 2-core machine at load 4 (docs/bench-synthesis.md);
#   3. prints the ratio scipy / Rust (scipy's time over the Rust median) per M and start count.
# Also prints `uptime` before and after (the machine is shared; timings are noisy).
# Usage: scripts/bench-synthesis.sh [rust-queries]   (CONSIM_BENCH_H overrides the horizon)
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-20}
H=${CONSIM_BENCH_H:-148}
OUT=$(mktemp)
trap 'rm -f "$OUT"' EXIT

echo "== $(date -u +%FT%TZ) load: $(uptime)"
cargo bench -q -p consim-core --bench synthesis --no-run >/dev/null 2>&1 ||
    cargo bench -p consim-core --bench synthesis --no-run
echo "== Rust (consim-core, criterion bench binary in quick mode, $N queries per line)"
CONSIM_BENCH_QUERIES=$N CONSIM_BENCH_H=$H cargo bench -q -p consim-core --bench synthesis 2>/dev/null |
    grep '^rust ' | tee -a "$OUT"
echo "== scipy (L-BFGS-B, finite-difference gradients, one query of 3 starts per M)"
python3 core/benches/scipy_synthesis_baseline.py "$H" | tee -a "$OUT"
echo "== ratio scipy / Rust (Rust median)"
awk '
    function val(line, key,   i, n, kv) {
        n = split(line, kv, " ")
        for (i = 1; i <= n; i++) if (index(kv[i], key "=") == 1) return substr(kv[i], length(key) + 2)
        return ""
    }
    /^rust / { rust[val($0, "M") "," val($0, "starts")] = val($0, "median_ms") }
    /^scipy / { one[val($0, "M")] = val($0, "one_start_s"); three[val($0, "M")] = val($0, "three_starts_s") }
    END {
        for (m = 100; m <= 1000; m *= 10) {
            if (one[m] != "" && rust[m ",1"] > 0)
                printf "M=%d one start:    scipy %.2f s, Rust %.3f ms: %.0fx\n", m, one[m], rust[m ",1"], one[m] * 1000 / rust[m ",1"]
            if (three[m] != "" && rust[m ",3"] > 0)
                printf "M=%d three starts: scipy %.2f s, Rust %.3f ms: %.0fx\n", m, three[m], rust[m ",3"], three[m] * 1000 / rust[m ",3"]
        }
    }' "$OUT"
echo "== load after: $(uptime)"
