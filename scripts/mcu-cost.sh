#!/usr/bin/env bash
# Cortex-M4F cost of the embedded BNN (issue "BNN", thesis section 4.2): builds libconsim for
# thumbv7em-none-eabihf and the firmware examples_c/embedded/cost.c (dynamics model 7-32-32-10,
# capacity 64; rollout K = 32, H = 25, policy 5-32-32-2), runs it under qemu-system-arm
# (mps2-an386, cortex-m4) with one instruction per translation block and the exec trace on,
# and counts the instructions executed from the entry of consim_bnn_predict to its return
# (one one-step prediction, one dropout sample). CONSIM_COST_FN=consim_policy_act counts one
# action of the embedded policy 5-32-32-2 instead. Prints the footprints the firmware reports.
# Instruction counts under QEMU are exact and repeatable (no timing involved); cycles on a real
# M4F differ (wait states, FPU latencies). Needs qemu-system-arm and arm-none-eabi-gcc
# (scripts/setup.sh installs them); prints SKIP and exits 0 if they are missing.
set -euo pipefail
cd "$(dirname "$0")/.."
for t in qemu-system-arm arm-none-eabi-gcc arm-none-eabi-nm arm-none-eabi-objdump; do
  command -v "$t" >/dev/null 2>&1 || { echo "SKIP: $t missing (run scripts/setup.sh)"; exit 0; }
done
TD=$(cargo metadata --format-version 1 --no-deps | sed -n 's/.*"target_directory":"\([^"]*\)".*/\1/p')
TD=${CARGO_TARGET_DIR:-$TD}
cargo build -q --release -p consim-ffi --target thumbv7em-none-eabihf --features panic-never
make -s -C examples_c/embedded cost TARGET_DIR="$TD"
ELF=examples_c/embedded/build/cost-m4f.elf
LOG=$(mktemp)
trap 'rm -f "$LOG"' EXIT
FN=${CONSIM_COST_FN:-consim_bnn_predict}
entry=$(arm-none-eabi-nm "$ELF" | awk -v fn="$FN" '$3 == fn { print $1 }')
# (no early `exit` in awk: objdump would get SIGPIPE and pipefail would stop the script)
call=$(arm-none-eabi-objdump -d "$ELF" | awk -v fn="<$FN>" '!found && /\tbl\t/ && index($0, fn) { sub(":", "", $1); print $1; found = 1 }')
[ -n "$entry" ] && [ -n "$call" ] || { echo "FAIL: $FN or its call not found"; exit 1; }
ret=$(printf '%08x' $((0x$call + 4)))   # Thumb-2 BL is 4 bytes
run_qemu() {
  timeout 300 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none \
    -semihosting-config enable=on,target=native -kernel "$ELF" "$@" -d exec,nochain -D "$LOG"
}
# QEMU >= 8.1 spells one instruction per block as an accelerator property, older as -singlestep.
out=$(run_qemu -accel tcg,one-insn-per-tb=on 2>/dev/null) || out=$(run_qemu -singlestep)
echo "$out"
n=$(awk -v entry="$entry" -v ret="$ret" '
  { split($4, f, "/"); pc = f[2] "" }   # "Trace 0: <host> [flags/PC/...] symbol"
  !on && pc == entry "" { on = 1; n = 0 }
  on { if (pc == ret "") { print n; exit } n++ }' "$LOG")
[ -n "$n" ] || { echo "FAIL: the return from $FN was not traced"; exit 1; }
case $FN in
  consim_bnn_predict) what="one-step predict (7-32-32-10, 1 dropout sample)" ;;
  *) what="$FN (policy 5-32-32-2, one action)" ;;
esac
echo "mcu-cost: Cortex-M4F $what: $n instructions (QEMU $(qemu-system-arm --version | sed -n '1s/.*version \([^ ]*\).*/\1/p'))"
