#!/usr/bin/env bash
# Side-by-side benchmark of one policy gradient (thesis Algorithm 3; issue 16: "at least 2x
# PyTorch"), K = 100, H = 148, dynamics 7-200-200-10, policy 5-200-200-2, f32, one thread:
#   1. builds core/benches/imitation.rs three ways, each in its own target directory (no
#      mutual rebuilds): default (x86-64 baseline, SSE2) in $CARGO_TARGET_DIR (or target),
#      x86-64-v3 (AVX2: the build of scripts/build-x86-64-v3.sh) in .../x86-64-v3 and
#      -C target-cpu=native in .../native;
#   2. runs CONSIM_BENCH_ROUNDS rounds (default 5), each: every build (CONSIM_IMITATION_QUICK=1:
#      the full-tape gradient, its taped forward and its adjoint alone) and then
#      core/benches/pytorch_baseline.py --mode policy_gradient (torch.set_num_threads(1); the
#      interpreter $CONSIM_TORCH_PYTHON if set), CONSIM_BENCH_REPS repetitions each (default 5);
#      CONSIM_BENCH_EXTRA="label=/path/to/imitation-binary ..." adds other builds (e.g. of
#      another revision) to every round;
#   3. prints per build the median over the rounds of the thread-CPU medians, the median of
#      the per-round ratios PyTorch / build (> 1: libconsim faster), every round's figures, GMAC/s and the fraction of the non-fused peak
#      (nominal clock x f32 lanes x 2 vector multiply-adds per cycle, as the bench), the load
#      average before and after, and checks that every build printed the same gradient bits.
# Bounded: the rounds take about 2 minutes on an idle 2-vCPU machine once built.
set -euo pipefail
cd "$(dirname "$0")/.."

OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
TD=${CARGO_TARGET_DIR:-$(pwd)/target}
ROUNDS=${CONSIM_BENCH_ROUNDS:-5}
REPS=${CONSIM_BENCH_REPS:-5}
echo "bench-imitation: $(date -u +%FT%TZ), $(nproc) CPUs, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"
echo "bench-imitation: uptime: $(uptime)"

# label target-dir rustflags
builds=("default|$TD|" "x86-64-v3|$TD/x86-64-v3|-C target-cpu=x86-64-v3" "native|$TD/native|-C target-cpu=native")
bench() { # target-dir rustflags [cargo args]
  CARGO_TARGET_DIR=$1 RUSTFLAGS=$2 cargo bench -q -p consim-core --bench imitation "${@:3}"
}
for b in "${builds[@]}"; do
  IFS='|' read -r label td flags <<<"$b"
  echo "bench-imitation: building $label in $td" >&2
  bench "$td" "$flags" --no-run
done

for r in $(seq "$ROUNDS"); do
  echo "bench-imitation: round $r of $ROUNDS, load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
  for b in "${builds[@]}"; do
    IFS='|' read -r label td flags <<<"$b"
    CONSIM_IMITATION_QUICK=1 CONSIM_IMITATION_REPS=$REPS bench "$td" "$flags" \
      >"$OUT/$label.$r.txt" 2>"$OUT/$label.$r.err"
  done
  for e in ${CONSIM_BENCH_EXTRA:-}; do
    CONSIM_IMITATION_QUICK=1 CONSIM_IMITATION_REPS=$REPS "${e#*=}" \
      >"$OUT/${e%%=*}.$r.txt" 2>"$OUT/${e%%=*}.$r.err"
  done
  python3 core/benches/pytorch_baseline.py --reps "$REPS" --mode policy_gradient >"$OUT/torch.$r.txt"
done
echo "bench-imitation: uptime after: $(uptime)"

labels=(default x86-64-v3 native)
for e in ${CONSIM_BENCH_EXTRA:-}; do labels+=("${e%%=*}"); done
python3 - "$OUT" "$ROUNDS" "${labels[@]}" <<'PY'
import re, statistics, sys
out, rounds, labels = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
def bench(path):  # BENCH name wall_median wall_min cpu_median cpu_min (ms)
    return {f[1]: [float(v) for v in f[2:6]] for f in (l.split() for l in open(path)) if f and f[0] == "BENCH"}
def med(label, name):
    return statistics.median(bench(f"{out}/{label}.{r}.txt")[name][2] for r in range(1, rounds + 1))
torch = med("torch", "torch_policy_gradient")
info = {}
for lab in labels:
    err = "".join(open(f"{out}/{lab}.{r}.err").read() for r in range(1, rounds + 1))
    fnv = set(re.findall(r"gradient bits: FNV-1a ([0-9a-f]+)", err))
    gmac = re.search(r"gradient: ([0-9.]+) GMAC", err)
    peak = re.search(r"non-fused peak ([0-9.]+) GMAC/s", err)
    info[lab] = (fnv, float(gmac.group(1)), float(peak.group(1)))
def per_round(label, name):
    return [bench(f"{out}/{label}.{r}.txt")[name][2] for r in range(1, rounds + 1)]
print(f"one policy gradient, thread-CPU ms: median over {rounds} rounds of the per-round medians;"
      " torch/x = median of the per-round ratios")
print(f"{'build':<14} {'gradient':>9} {'forward':>8} {'adjoint':>8} {'torch/x':>8} {'GMAC/s':>7} {'% peak':>7}  bits")
tr = per_round("torch", "torch_policy_gradient")
print(f"{'pytorch':<14} {torch:9.1f}")
for lab in labels:
    g = med(lab, "policy_gradient_segment_148")
    fnv, gmac, peak = info[lab]
    ratio = statistics.median(t / x for t, x in zip(tr, per_round(lab, "policy_gradient_segment_148")))
    print(f"{lab:<14} {g:9.1f} {med(lab, 'rollout_forward_taped'):8.1f} "
          f"{med(lab, 'policy_gradient_backward_only'):8.1f} {ratio:7.2f}x "
          f"{gmac * 1e3 / g:7.1f} {100 * gmac * 1e3 / g / peak:6.0f}%  {','.join(sorted(fnv))}")
print("per round (gradient, thread-CPU median ms):")
for lab in ["torch"] + labels:
    name = "torch_policy_gradient" if lab == "torch" else "policy_gradient_segment_148"
    print(f"  {lab:<14} " + " ".join(f"{v:7.1f}" for v in per_round(lab, name)))
all_bits = set().union(*(i[0] for i in info.values()))
print("gradient bits equal in every build" if len(all_bits) == 1 else f"GRADIENT BITS DIFFER: {all_bits}")
sys.exit(0 if len(all_bits) == 1 else 1)
PY
