#!/usr/bin/env bash
# Cortex-M4F instruction counts of posterior updates (issue 15, item 4): links
# examples_c/embedded/cost_posterior.c (d = 5, M = 512, 256 stored answers, 12 answers through
# one call site) against libconsim for thumbv7em-none-eabihf, runs it under qemu-system-arm
# (mps2-an386) with one instruction per translation block and the exec trace streamed
# through a FIFO, and counts the instructions of each consim_posterior_add_answer call
# (entry to return), next to the effective sample size the firmware prints after it (a
# resampling update is one where it jumps back up). With a commit argument (e.g. 0df2706, the
# libm build before the core's f32 kernels) the same firmware is also linked against that
# commit's library (source unpacked with `git archive` under the target directory) and both
# are counted, side by side. Counts under QEMU are exact and repeatable.
# Usage: scripts/mcu-cost-posterior.sh [base-commit]
set -euo pipefail
cd "$(dirname "$0")/.."
for t in qemu-system-arm arm-none-eabi-gcc arm-none-eabi-nm arm-none-eabi-objdump; do
  command -v "$t" >/dev/null 2>&1 || { echo "SKIP: $t missing (run scripts/setup.sh)"; exit 0; }
done
TD=$(realpath -m "${CARGO_TARGET_DIR:-target}")
EMB=examples_c/embedded
TARGET=thumbv7em-none-eabihf
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

# count <label> <libconsim.a>: per-call instruction counts of consim_posterior_add_answer.
count() {
  local label=$1 lib=$2 elf=$EMB/build/$1/cost-posterior-m4f.elf entry call ret
  make -s -C "$EMB" -B cost-posterior M4F_LIB="$lib" OUT="build/$label"
  entry=$(arm-none-eabi-nm "$elf" | awk '$3 == "consim_posterior_add_answer" { print $1 }')
  call=$(arm-none-eabi-objdump -d "$elf" |
    awk '!found && /\tbl\t.*<consim_posterior_add_answer>/ { sub(":", "", $1); print $1; found = 1 }')
  [ -n "$entry" ] && [ -n "$call" ] || { echo "FAIL: consim_posterior_add_answer or its call not found"; exit 1; }
  ret=$(printf '%08x' $((0x$call + 4)))
  rm -f "$WORK/trace"
  mkfifo "$WORK/trace"
  awk -v entry="$entry" -v ret="$ret" '
    { split($4, f, "/"); pc = f[2] "" }
    !on && pc == entry "" { on = 1; n = 0 }
    on { if (pc == ret "") { print n; on = 0 } else n++ }' <"$WORK/trace" >"$WORK/counts.$label" &
  timeout 1800 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none \
    -semihosting-config enable=on,target=native -kernel "$elf" -singlestep -d exec,nochain \
    -D "$WORK/trace" >"$WORK/out.$label"
  wait
  echo "== $label ($lib)"
  grep '^# cost_posterior: answer' "$WORK/out.$label" | paste - "$WORK/counts.$label" |
    awk '{ printf "answer %2d  ess %4d  instructions %10d\n", $4, $6, $9 }'
}

cargo build -q --release -p consim-ffi --target "$TARGET" --features panic-never
cp "$TD/$TARGET/release/libconsim.a" "$WORK/libconsim-head.a"
if [ $# -ge 1 ]; then
  SRC=$TD/mcu-cost-base
  rm -rf "$SRC"
  mkdir -p "$SRC"
  git archive "$1" | tar -x -C "$SRC"
  # Its own target directory: cargo hashes workspace members by their path relative to the
  # workspace root, so both trees would share (and overwrite) artifacts.
  (cd "$SRC" && CARGO_TARGET_DIR="$TD/mcu-cost-base-target" cargo build -q --release -p consim-ffi \
    --target "$TARGET" --features panic-never)
  cp "$TD/mcu-cost-base-target/$TARGET/release/libconsim.a" "$WORK/libconsim-base.a"
  count "base-$1" "$WORK/libconsim-base.a"
fi
count "head-$(git rev-parse --short HEAD)" "$WORK/libconsim-head.a"
