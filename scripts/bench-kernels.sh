#!/usr/bin/env bash
# Side-by-side benchmark of the core's f32 kernels against libm (issue 15, items 2 and 4), in
# one invocation on the same inputs:
#   1. core/benches/kernels.rs: exp / log1p / log / sincos over 1000 values and 1000 normals,
#      libm and the core's kernels in the same binary;
#   2. the libm build: the source tree of commit $CONSIM_BENCH_BASE (default 0df2706, the
#      last commit before the kernels) unpacked under the target directory with `git archive`
#      and built there, against the kernel build (this checkout); both run alternately, twice:
#      - core/benches/synthesis.rs in quick mode (CONSIM_BENCH_QUERIES, default 10 queries):
#        a synthesised query, M = 1000, one and three starts;
#      - core/benches/reward.rs, "best pair of N=40 (780 pairs), information gain" at M = 100
#        and 1000 (criterion, 3 s per measurement).
# Prints `uptime` before and after (the machine is shared; timings are noisy).
# Usage: scripts/bench-kernels.sh [queries]
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-10}
BASE=${CONSIM_BENCH_BASE:-0df2706}
TD=$(realpath -m "${CARGO_TARGET_DIR:-target}")
SRC=$TD/bench-kernels-base
rm -rf "$SRC"
mkdir -p "$SRC"
git archive "$BASE" | tar -x -C "$SRC"

# bench_bins <source dir> <target dir>: paths of its synthesis and reward bench executables.
# The base tree needs its own target directory: cargo hashes workspace members by their path
# relative to the workspace root, so both trees would share (and overwrite) artifacts.
bench_bins() {
  (cd "$1" && CARGO_TARGET_DIR="$2" cargo bench -q -p consim-core --bench synthesis --bench reward \
    --no-run --message-format=json 2>/dev/null) |
    sed -n 's/.*"executable":"\([^"]*\)".*/\1/p'
}
echo "== building the libm build ($BASE) and the kernel build ($(git rev-parse --short HEAD))"
mapfile -t OLD < <(bench_bins "$SRC" "$TD/bench-kernels-base-target" | sort)
mapfile -t NEW < <(bench_bins . "$TD" | sort)
[ "${#OLD[@]}" -eq 2 ] && [ "${#NEW[@]}" -eq 2 ] || { echo "FAIL: bench binaries not found"; exit 1; }
# sorted: reward-*, synthesis-*
echo "== $(date -u +%FT%TZ) load: $(uptime)"
echo "== kernels against libm, same binary, same inputs (core/benches/kernels.rs)"
cargo bench -q -p consim-core --bench kernels -- --warm-up-time 1 --measurement-time 3 2>&1 |
  grep -E '^kernels/|time:' || true
for round in 1 2; do
  for build in libm kernels; do
    if [ "$build" = libm ]; then bins=("${OLD[@]}"); else bins=("${NEW[@]}"); fi
    echo "== round $round, $build build"
    CONSIM_BENCH_QUERIES=$N "${bins[1]}" 2>/dev/null | grep '^rust M=1000' | sed "s/^/$build /"
    "${bins[0]}" --bench --warm-up-time 1 --measurement-time 3 '780 pairs\), information gain' 2>/dev/null |
      grep -E '^reward|time:' | sed "s/^/$build /" || true
  done
done
echo "== load after: $(uptime)"
