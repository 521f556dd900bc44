#!/usr/bin/env bash
# Side-by-side benchmark of the BNN particle rollout and training step (issue: "at least 2x
# faster than PyTorch"), one invocation, from the workspace root:
#   1. core/benches/bnn.rs in quick mode (CONSIM_BNN_QUICK=1: min/median lines only, anchor
#      size K = 100, H = 148, dynamics 7-200-200-10, policy 5-200-200-2, f32, one thread),
#      built for the default target (x86-64 baseline, SSE2) in target/ and with
#      RUSTFLAGS="-C target-cpu=native" in target/native (separate dirs: no mutual rebuilds);
#      with CONSIM_BENCH_512=1 also native + 512-bit vectors (`-prefer-256-bit`) in
#      target/native512 (no FMA build: not expressible in safe no_std Rust, docs/bench-bnn.md);
#   2. core/benches/pytorch_baseline.py (same modes and sizes, torch.set_num_threads(1)),
#      with the interpreter $CONSIM_TORCH_PYTHON if set (e.g. /work/torch-venv/bin/python),
#      else the script's own venv setup;
#   3. a table of wall median/min and thread-CPU median/min per mode and build, and the
#      ratios torch/rust (> 1 means Rust is faster).
# Bounded: ~1 min of measuring once built (the first native build compiles the dev-deps).
# Env: CONSIM_BENCH_REPS (torch reps of the rollout, default 9).
set -euo pipefail
cd "$(dirname "$0")/.."

OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
echo "bench-bnn: $(date -u +%FT%TZ), $(nproc) CPUs, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"
echo "bench-bnn: uptime: $(uptime)"

run_rust() { # label, target dir, rustflags, extra cargo args...
  local label=$1 td=$2 flags=$3
  shift 3
  echo "bench-bnn: building+running rust ($label) in $td" >&2
  CARGO_TARGET_DIR=$td RUSTFLAGS="$flags" CONSIM_BNN_QUICK=1 \
    cargo bench -q -p consim-core --bench bnn "$@" >"$OUT/$label.txt" 2>"$OUT/$label.err" || {
    cat "$OUT/$label.err" >&2
    exit 1
  }
  grep -v '^BENCH' "$OUT/$label.err" | grep -E 'wall|mean x_H' >&2 || true
}

run_rust default target ""
run_rust native target/native "-C target-cpu=native"
builds=(default native)
if [ "${CONSIM_BENCH_512:-0}" = 1 ]; then
  # LLVM prefers 256-bit vectors on AVX-512 Intel cores; this lifts that preference (zmm).
  run_rust native512 target/native512 "-C target-cpu=native -C target-feature=-prefer-256-bit"
  builds+=(native512)
fi

echo "bench-bnn: running pytorch_baseline.py" >&2
python3 core/benches/pytorch_baseline.py --reps "${CONSIM_BENCH_REPS:-9}" >"$OUT/torch.txt"
echo "bench-bnn: uptime after: $(uptime)"

# BENCH lines: name wall_median wall_min cpu_median cpu_min (ms).
python3 - "$OUT" "${builds[@]}" <<'PY'
import sys
out, builds = sys.argv[1], sys.argv[2:]
def load(path):
    d = {}
    for line in open(path):
        f = line.split()
        if f and f[0] == "BENCH":
            d[f[1]] = [float(v) for v in f[2:6]]
    return d
torch = load(f"{out}/torch.txt")
rust = {b: load(f"{out}/{b}.txt") for b in builds}
modes = [("rollout", "anchor_200x200_rollout_forward_K100_H148", "torch_rollout"),
         ("train_step", "anchor_200x200_train_step_batch100", "torch_train_step"),
         ("mlp_only", "mlp_only_2H_forwards_K100_H148", "torch_mlp_only")]
print(f"{'mode':<11} {'build':<15} {'wall med':>9} {'wall min':>9} {'cpu med':>9} {'cpu min':>9}"
      f"   {'torch/rust med':>14} {'min':>6}")
for m, rk, tk in modes:
    t = torch.get(tk)
    if t:
        print(f"{m:<11} {'torch':<15} {t[0]:9.2f} {t[1]:9.2f} {t[2]:9.2f} {t[3]:9.2f}")
    for b in builds:
        r = rust[b].get(rk)
        if not r:
            continue
        ratio = f"   {t[0] / r[0]:13.2f}x {t[1] / r[1]:5.2f}x" if t else ""
        print(f"{m:<11} {'rust-' + b:<15} {r[0]:9.2f} {r[1]:9.2f} {r[2]:9.2f} {r[3]:9.2f}{ratio}")
print("(ms; wall = elapsed, cpu = thread CPU time; ratios from wall median and wall min;"
      " Rust train_step CPU times are tick-coarse)")
PY
