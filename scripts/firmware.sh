#!/usr/bin/env bash
# Embedded checks of libconsim (issue 2, item 6). From the workspace root:
#   1. builds libconsim.a for Cortex-M4F (thumbv7em-none-eabihf) with feature `panic-never`;
#   2. checks the archive's symbol table: no Rust allocator (__rust_alloc, __rg_alloc, ...) and
#      no malloc/free referenced by Rust code; no panic symbol (the link-time-optimised
#      library keeps its panic handler, which references the undefined
#      error_panic_path_reachable_in_libconsim, only if some panic path survived);
#   3. links examples_c/bits.c + examples_c/embedded/startup.c into firmware with every
#      exported consim_* function kept as a GC root: the link succeeds only if no panic path
#      is reachable from any export (the link-time no-panic proof);
#   4. checks the ELF has no panic symbol, runs it under QEMU mps2-an386 with semihosting,
#      and diffs its bit patterns with examples_c/bits.expected;
#   5. builds and runs the same bits.c on the host (target/release/libconsim.a, and a second
#      library built with -C target-cpu=native) and diffs it
#      with the golden file and with the firmware output;
#   6. the same for Cortex-M3 without FPU (thumbv7m-none-eabi, soft float, lm3s6965evb);
#   7. cargo build of consim-core and consim-ffi for thumbv7m-none-eabi;
#   8. on both boards, runs examples_c/embedded/stack.c (one call of every group of entry
#      points) and examples_c/embedded/datasheet.c (the learner's real-time calls at M = 128
#      and 512, counted under QEMU -icount; on the M3 both on mps2-an385, for its flash and RAM) and checks
#      each call's painted-stack high-water, instruction count, the learner's RAM and the
#      data-sheet firmware's flash against the committed budget table
#      examples_c/embedded/budget.txt (scripts/data-sheet.sh makes the README's data sheet
#      from it; its drift check runs here too);
#   and reports the stack high-water mark (stack painting) and the .text size.
# Prints `firmware: N passed, M failed` last; exits non-zero on any failure. Installs nothing:
# if qemu-system-arm or the arm-none-eabi toolchain is missing it prints SKIP and exits 0,
# unless CONSIM_REQUIRE_EMBEDDED=1 (then missing tools are a failure). scripts/setup.sh
# installs them.
set -uo pipefail
cd "$(dirname "$0")/.."

EMB=examples_c/embedded
TD=$(realpath -m "${CARGO_TARGET_DIR:-target}") # cargo's target directory
MAKE_EMB=(make -s -C "$EMB" TARGET_DIR="$TD")
OUT=$EMB/build
GOLDEN=examples_c/bits.expected
BUDGET=$EMB/budget.txt
STACK_BUDGET=${CONSIM_STACK_BUDGET:-4096} # bytes, per bits.c case (library calls only)
# One value line of bits.c: <group>.<name>[<index>] 0x<8 hex digits>
VALUE_RE='^[A-Za-z0-9_]+\.[A-Za-z0-9_]+(\[[0-9]+\])? 0x[0-9a-f]{8}$'

pass=0
fail=0
ok() { pass=$((pass + 1)); echo "PASS: $*"; }
bad() { fail=$((fail + 1)); echo "FAIL: $*"; }
finish() {
  echo "firmware: $pass passed, $fail failed"
  [ "$fail" -eq 0 ] && exit 0
  exit 1
}

# The README's data sheet is generated from the budget table: no tools needed to check it.
dslog=$(mktemp)
if scripts/data-sheet.sh --check >"$dslog" 2>&1; then
  ok "README.md's data sheet matches $BUDGET (scripts/data-sheet.sh --check)"
else
  bad "README.md's data sheet drifted from $BUDGET (run scripts/data-sheet.sh --write)"
  tail -20 "$dslog" | sed 's/^/    /'
fi
rm -f "$dslog"

missing=""
for t in qemu-system-arm arm-none-eabi-gcc arm-none-eabi-readelf arm-none-eabi-nm arm-none-eabi-size; do
  command -v "$t" >/dev/null 2>&1 || missing="$missing $t"
done
if [ -n "$missing" ]; then
  if [ "${CONSIM_REQUIRE_EMBEDDED:-0}" = 1 ]; then
    bad "missing tools:$missing (run scripts/setup.sh)"
    finish
  fi
  echo "SKIP: firmware checks: missing$missing (scripts/setup.sh installs them;" \
    "CONSIM_REQUIRE_EMBEDDED=1 makes this a failure)"
  echo "firmware: 0 passed, 0 failed (skipped)"
  exit 0
fi
if [ ! -s "$GOLDEN" ]; then
  bad "golden file $GOLDEN missing or empty"
  finish
fi
mkdir -p "$OUT"

# step <description> <command...>: run quietly, PASS/FAIL, show the log tail on failure.
step() {
  local what=$1 log
  shift
  log=$OUT/step.log
  if "$@" >"$log" 2>&1; then
    ok "$what"
    return 0
  fi
  bad "$what"
  tail -25 "$log" | sed 's/^/    /'
  return 1
}

# Value lines of a bits run.
values() { grep -E "$VALUE_RE" "$1"; }

# same <description> <file a> <file b>: value lines identical (and non-empty).
same() {
  local what=$1 a=$2 b=$3 n
  n=$(values "$a" | wc -l)
  if [ "$n" -gt 0 ] && diff <(values "$a") <(values "$b") >"$OUT/diff.log"; then
    ok "$what ($n values bit-identical)"
  else
    bad "$what ($n value lines)"
    head -20 "$OUT/diff.log" | sed 's/^/    /'
  fi
}

# archive_checks <label> <libconsim.a>
archive_checks() {
  local label=$1 lib=$2 syms names
  # readelf, not only nm: the members carry LLVM bitcode (.llvmbc) that binutils' nm LTO
  # plugin cannot read; nm then lists nothing for them and a grep would pass vacuously.
  syms=$(arm-none-eabi-readelf -sW "$lib" 2>/dev/null)
  names=$( (awk 'NF >= 8 { print $8 }' <<<"$syms"; arm-none-eabi-nm "$lib" 2>/dev/null |
    awk 'NF >= 2 { print $NF }') | sort -u)
  if ! grep -qx consim_rng_init <<<"$names"; then
    bad "$label: symbol table unreadable (consim_rng_init not found in $lib)"
    return
  fi
  local alloc
  alloc=$(grep -E '^(__rust_(alloc|dealloc|realloc|alloc_zeroed|alloc_error_handler|no_alloc_shim_is_unstable.*)|__rg_(alloc|dealloc|realloc|alloc_zeroed|oom)|__rdl_(alloc|dealloc|realloc|alloc_zeroed|oom)|malloc|calloc|realloc|free|_malloc_r|_free_r|_calloc_r|_realloc_r)$' <<<"$names")
  if [ -z "$alloc" ]; then
    ok "$label: no allocator symbol in the archive (readelf + nm; $(wc -l <<<"$names") names)"
  else
    bad "$label: allocator symbols in the archive: $(tr '\n' ' ' <<<"$alloc")"
  fi
  # The library is link-time optimised into one object (crate consim-ffi): a panic path that
  # survived in any export would keep the panic handler (rust_begin_unwind) and, with
  # panic-never, its reference to the undefined proof symbol.
  local panics
  panics=$(grep -iE 'panic|begin_unwind' <<<"$names")
  if [ -z "$panics" ]; then
    ok "$label: no panic path survived link-time optimisation (no panic symbol in the archive)"
  else
    bad "$label: panic symbols in the archive: $(tr '\n' ' ' <<<"$panics")"
  fi
}

# elf_checks <label> <elf>
elf_checks() {
  local label=$1 elf=$2 p
  p=$(arm-none-eabi-nm -C "$elf" | grep -iE 'panic|rust_begin_unwind|error_panic_path')
  if [ -z "$p" ]; then
    ok "$label: no panic symbol in the ELF"
  else
    bad "$label: panic symbols in the ELF: $(tr '\n' ' ' <<<"$p")"
  fi
}

# Bytes of .text+.rodata that libconsim.a contributes to a linked ELF (from the link map).
lib_bytes() {
  awk '
    function hex(s, i, v) {
      v = 0; s = tolower(s); sub(/^0x/, "", s)
      for (i = 1; i <= length(s); i++) v = v * 16 + index("0123456789abcdef", substr(s, i, 1)) - 1
      return v
    }
    /^Linker script and memory map/ { on = 1; next }
    !on { next }
    /^\./ { sec = 0 }
    /^ \.(text|rodata)/ { sec = 1 }
    /^ \.[a-zA-Z]/ && !/^ \.(text|rodata)/ { sec = 0 }
    sec && /libconsim\.a\(/ && $(NF - 1) ~ /^0x/ { total += hex($(NF - 1)) }
    END { print total + 0 }' "$1"
}

# report <label> <elf> <map> <run output>
report() {
  local label=$1 elf=$2 map=$3 run=$4 text data bss maxst
  read -r text data bss _ < <(arm-none-eabi-size "$elf" | awk 'NR == 2')
  echo "INFO: $label size: .text ${text} B (of which libconsim $(lib_bytes "$map") B), .data ${data} B, .bss ${bss} B"
  maxst=$(awk '/^# stack / { if ($4 > m) { m = $4; c = $3 } } END { print m + 0, c }' "$run")
  echo "INFO: $label stack high-water per case (bytes): $(awk '/^# stack / { printf "%s=%s ", $3, $4 }' "$run")"
  if [ "${maxst% *}" -gt 0 ] && [ "${maxst% *}" -le "$STACK_BUDGET" ]; then
    ok "$label: stack high-water ${maxst% *} B (case ${maxst#* }) within budget $STACK_BUDGET B"
  else
    bad "$label: stack high-water '${maxst}' missing or above budget $STACK_BUDGET B"
  fi
}

# firmware <label> <rust target> <make target> <qemu machine> <qemu cpu>
firmware() {
  local label=$1 target=$2 mk=$3 machine=$4 cpu=$5
  local lib=$TD/$target/release/libconsim.a elf=$OUT/bits-$mk.elf run=$OUT/bits-$mk.out rc
  step "$label: cargo build --release -p consim-ffi --target $target --features panic-never" \
    cargo build --release -p consim-ffi --target "$target" --features panic-never || return
  archive_checks "$label" "$lib"
  rm -f "$elf" "$run" "$run.err"
  step "$label: firmware link with all consim_* exports as GC roots (link-time no-panic proof)" \
    "${MAKE_EMB[@]}" "$mk" || return
  elf_checks "$label" "$elf"
  timeout 30 qemu-system-arm -machine "$machine" -cpu "$cpu" -nographic -monitor none \
    -semihosting-config enable=on,target=native -kernel "$elf" >"$run" 2>"$run.err"
  rc=$?
  if [ "$rc" -eq 0 ]; then
    ok "$label: runs under qemu-system-arm -machine $machine (exit 0; $(sed -n 's/^# bits: //p' "$run"))"
  else
    bad "$label: qemu -machine $machine exit status $rc (124 = timeout)"
    tail -5 "$run" "$run.err" | sed 's/^/    /'
  fi
  same "$label: firmware == $GOLDEN" "$run" "$GOLDEN"
  report "$label" "$elf" "$OUT/bits-$mk.map" "$run"
}

# run_board <label> <elf> <qemu machine> <qemu cpu> <output> [qemu args...]: runs a firmware
# image, PASS/FAIL on its exit status.
run_board() {
  local label=$1 elf=$2 machine=$3 cpu=$4 run=$5 rc
  shift 5
  # 600 s: the M3's data sheet at M = 512 needs about 32 s of CPU, and a shared machine
  # stretches that several times (timeouts are failures).
  timeout 600 qemu-system-arm -machine "$machine" -cpu "$cpu" -nographic -monitor none \
    -semihosting-config enable=on,target=native "$@" -kernel "$elf" >"$run" 2>"$run.err"
  rc=$?
  if [ "$rc" -ne 0 ]; then
    bad "$label: $(basename "$elf") exit status $rc (124 = timeout)"
    tail -5 "$run" "$run.err" | sed 's/^/    /'
    return 1
  fi
  ok "$label: $(basename "$elf") runs under qemu -machine $machine (exit 0)"
}

# budget_awk <budget table> <label> <target> <measured lines file>: compares every
# "# <measure> <group> <value>" line (stack, instr, ram, flash) with column <measure>_<target>
# of the table; prints PASS/FAIL lines and "BUDGETTABLE <passed> <failed>". Fails a value
# above its budget, a measured value without a budget, and a budgeted group not measured.
budget_awk() {
  awk -v target="$3" -v label="$2" '
    FNR == NR {
      if ($0 ~ /^#/ || NF == 0) next
      if (!hdr) { for (i = 2; i <= NF; i++) col[i] = $i; ncol = NF; hdr = 1; next }
      for (i = 2; i <= ncol; i++) {
        split(col[i], m, "_")
        if (m[2] == target && $i != "-") budget[m[1] SUBSEP $1] = $i
      }
      next
    }
    /^# (stack|instr|ram|flash) / {
      k = $2 SUBSEP $3; v = $4 + 0; seen[k] = 1
      if (!(k in budget)) { printf "FAIL: %s: %s %s = %d has no budget\n", label, $3, $2, v; bad++; next }
      if (v > budget[k] + 0) { printf "FAIL: %s: %s %s %d above its budget %d\n", label, $3, $2, v, budget[k]; bad++ }
      else { printf "PASS: %s: %s %s %d within budget %d%s\n", label, $3, $2, v, budget[k], ($2 == "stack" && v > 4096 ? " (above the 4096 B target)" : ""); good++ }
    }
    END {
      for (k in budget) if (!(k in seen)) { split(k, p, SUBSEP); printf "FAIL: %s: %s %s not measured\n", label, p[2], p[1]; bad++ }
      printf "BUDGETTABLE %d %d\n", good, bad
    }' "$1" "$4"
}

# check_budgets <label> <target> <measured lines file>: budget_awk against the committed
# table, counted; then the checker's own test: the same figures against a copy of the table
# with the first instruction budget lowered to one below its measured value must fail on
# exactly that entry.
check_budgets() {
  local label=$1 target=$2 measured=$3 counts g v low=$OUT/budget-lowered-$2.txt
  budget_awk "$BUDGET" "$label" "$target" "$measured" >"$measured.check"
  grep -v '^BUDGETTABLE' "$measured.check"
  counts=$(sed -n 's/^BUDGETTABLE //p' "$measured.check")
  pass=$((pass + ${counts% *}))
  fail=$((fail + ${counts#* }))
  read -r g v < <(awk '/^# instr / { print $3, $4; exit }' "$measured") || return 0
  awk -v g="$g" -v v="$v" -v col="instr_$target" '
    /^#/ || NF == 0 { print; next }
    !hdr { for (i = 1; i <= NF; i++) if ($i == col) c = i; hdr = 1; print; next }
    $1 == g && c { $c = v - 1 }
    { print }' "$BUDGET" >"$low"
  # grep without -q reads all of budget_awk's output: with -q it can exit first, and under
  # pipefail the writer's SIGPIPE then fails this test on a loaded machine.
  if budget_awk "$low" "$label" "$target" "$measured" |
    grep -x "FAIL: $label: $g instr $v above its budget $((v - 1))" >/dev/null &&
    [ "$(budget_awk "$low" "$label" "$target" "$measured" | sed -n 's/^BUDGETTABLE [0-9]* //p')" = 1 ]; then
    ok "$label: the checker fails when $g's instruction budget is lowered to $((v - 1)) (measured $v)"
  else
    bad "$label: the checker did not catch $g's instruction budget lowered below its measured $v"
  fi
}

# board_table <label> <target> <stack machine> <stack cpu> <datasheet machine> <datasheet cpu>:
# runs stack.c (one call of every group, small sizes; stack and instructions) and datasheet.c (the learner's real-time calls at
# M = 128 and 512, instruction counts under -icount) on the board, adds the data-sheet
# firmware's flash (.text + .data), and checks every figure against the budget table.
board_table() {
  local label=$1 t=$2 m1=$3 c1=$4 m2=$5 c2=$6 all=$OUT/measured-$2.txt elf
  : >"$all"
  rm -f "$OUT/stack-$t.elf" "$OUT"/datasheet-"$t"-m*.elf
  if step "$label: build stack.c (every group of entry points)" "${MAKE_EMB[@]}" "stack-$t" &&
    run_board "$label" "$OUT/stack-$t.elf" "$m1" "$c1" "$OUT/stack-$t.out" -icount shift=0; then
    grep -E '^# (stack|instr) ' "$OUT/stack-$t.out" >>"$all"
  fi
  step "$label: build datasheet.c at M = 128 and 512" "${MAKE_EMB[@]}" "datasheet-$t" || return
  for elf in "$OUT"/datasheet-"$t"-m128.elf "$OUT"/datasheet-"$t"-m512.elf; do
    local run=${elf%.elf}.out m
    m=${elf##*-m}
    m=${m%.elf}
    run_board "$label" "$elf" "$m2" "$c2" "$run" -icount shift=0 || continue
    grep -E '^# (stack|instr|ram) ' "$run" >>"$all"
    echo "# flash datasheet_m$m $(arm-none-eabi-size "$elf" | awk 'NR == 2 { print $1 + $2 }')" >>"$all"
    sed -n 's/^# datasheet: M/INFO: '"$label"' data sheet: M/p' "$run"
  done
  check_budgets "$label" "$t" "$all"
}

t0=$(date +%s)
echo "== Cortex-M4F (thumbv7em-none-eabihf, hard float) on QEMU mps2-an386"
firmware "M4F" thumbv7em-none-eabihf m4f mps2-an386 cortex-m4

# bits.c on the host against the library in target dir $2 (built with RUSTFLAGS $3), into
# $OUT/$4/bits-host; compared with the golden file (and the M4F firmware output, if any).
host_bits() { # label, target dir, rustflags, output subdir
  local label=$1 td=$2 flags=$3 sub=$4 out="$OUT/bits-$1.out"
  rm -f "$out"
  step "$label: cargo build --release -p consim-ffi${flags:+ (RUSTFLAGS=$flags)}" \
    env CARGO_TARGET_DIR="$td" RUSTFLAGS="$flags" cargo build --release -p consim-ffi &&
    step "$label: build bits.c (C99, -Wall -Wextra -Werror -pedantic)" \
      make -s -C "$EMB" TARGET_DIR="$td" OUT="$sub" -B host || return 0
  if "$EMB/$sub/bits-host" >"$out" 2>"$out.err"; then
    ok "$label: bits runs (exit 0; $(sed -n 's/^# bits: //p' "$out"))"
  else
    bad "$label: bits exit status $?"
    tail -5 "$out.err" | sed 's/^/    /'
  fi
  same "$label: C == $GOLDEN" "$out" "$GOLDEN"
  [ -s "$OUT/bits-m4f.out" ] && same "$label C == M4F firmware" "$out" "$OUT/bits-m4f.out"
  return 0
}

echo "== host (target/release/libconsim.a)"
host_bits host "$TD" "" build
# The bits must not depend on the vector width either: the same program against a library
# built for this CPU's own features (AVX2/AVX-512 on x86-64; separate target dir).
echo "== host, -C target-cpu=native ($TD/native/release/libconsim.a)"
host_bits host-native "$TD/native" "-C target-cpu=native" build/native

echo "== Cortex-M3 (thumbv7m-none-eabi, soft float) on QEMU lm3s6965evb"
firmware "M3" thumbv7m-none-eabi m3 lm3s6965evb cortex-m3
[ -s "$OUT/bits-m3.out" ] && [ -s "$OUT/bits-host.out" ] &&
  same "host C == M3 firmware" "$OUT/bits-host.out" "$OUT/bits-m3.out"

echo "== budget table ($BUDGET): painted stack, instructions, RAM, flash"
board_table "M4F" m4f mps2-an386 cortex-m4 mps2-an386 cortex-m4
board_table "M3" m3 mps2-an385 cortex-m3 mps2-an385 cortex-m3
for m in 128 512; do
  a=$OUT/datasheet-m4f-m$m.out b=$OUT/datasheet-m3-m$m.out
  if [ -s "$a" ] && [ -s "$b" ] && [ "$(grep '^# bits ' "$a")" = "$(grep '^# bits ' "$b")" ] &&
    grep -q '^# bits ' "$a"; then
    ok "data sheet M = $m: M4F and M3 end with the same learner bits ($(sed -n 's/^# bits [^ ]* //p' "$a"))"
  else
    bad "data sheet M = $m: the M4F and M3 learners differ (or did not run)"
  fi
done

echo "== no_std builds for thumbv7m-none-eabi"
step "cargo build -p consim-core --target thumbv7m-none-eabi" \
  cargo build -p consim-core --target thumbv7m-none-eabi
step "cargo build -p consim-ffi --target thumbv7m-none-eabi" \
  cargo build -p consim-ffi --target thumbv7m-none-eabi

echo "INFO: firmware checks took $(($(date +%s) - t0)) s"
finish
