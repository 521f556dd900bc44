#!/usr/bin/env bash
# Packaging checks of libconsim for C and C++ teams (issue 18), run by scripts/test.sh:
#   1. scripts/install.sh into a fresh temporary prefix (and once more with DESTDIR): header,
#      static and shared library with their symlinks, consim.pc, the CMake package;
#   2. the static library: no Rust standard library and no rust_eh_personality inside, and a
#      C program linked with it beside a second, independent Rust static library (built here
#      with std, by another toolchain when one is installed) runs;
#   3. the shared library: SONAME libconsim.so.<ABI>, only consim_* symbols exported;
#   4. the README's link line: its native libraries equal what the toolchain prints
#      (--print native-static-libs), and a C program built with exactly that line runs,
#      dynamically linked and fully static (-static);
#   5. the header: C++11 and C++17 with -Wall -Wextra -Werror -pedantic -Wold-style-cast
#      -Wuseless-cast -Wconversion and C99 with -Wconversion, using every public
#      function-like macro in a constant and a run-time expression; ignoring a status fails
#      under -Werror (CONSIM_MUST_USE) in C and C++;
#   6. examples_c/pkgconfig (Makefile with pkg-config) and examples_c/cmake
#      (find_package(consim CONFIG)), static and shared, built and run against the install;
#      the README's C++ example is examples_c/cmake/main.cpp.
# Prints `packaging: N passed, M failed`; exits non-zero on any failure. Reuses the release
# build. Needs cmake and pkg-config (scripts/setup.sh installs them).
set -uo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

pass=0
fail=0
ok() { pass=$((pass + 1)); echo "PASS: $*"; }
bad() { fail=$((fail + 1)); echo "FAIL: $*"; }
finish() {
  echo "packaging: $pass passed, $fail failed"
  [ "$fail" -eq 0 ]
  exit
}
# step <description> <command...>: runs the command quietly; PASS or FAIL with its output.
step() {
  local what=$1 out
  shift
  if out=$("$@" 2>&1); then ok "$what"; else bad "$what"; sed 's/^/    /' <<<"$out" | tail -25; return 1; fi
}

for t in cc c++ cmake pkg-config nm readelf; do
  command -v "$t" >/dev/null || { bad "missing tool $t (run scripts/setup.sh)"; finish; }
done

echo "== a debug build of the whole workspace links (plain \`cargo build\`)"
step "cargo build --workspace (dev profile: the C libraries link unoptimised too)" \
  cargo build -q --workspace

TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
PREFIX=$TMP/prefix
LIB=$PREFIX/lib
ABI=$(sed -n 's/^#define CONSIM_ABI_VERSION \([0-9][0-9]*\)$/\1/p' include/consim.h)

echo "== install into a fresh prefix"
if ! scripts/install.sh "$PREFIX" >"$TMP/install.log" 2>&1; then
  bad "scripts/install.sh $PREFIX"
  tail -25 "$TMP/install.log" | sed 's/^/    /'
  finish
fi
ok "scripts/install.sh $PREFIX"
real=$(cd "$LIB" && ls libconsim.so.$ABI.* 2>/dev/null | head -1)
missing=""
for f in include/consim.h lib/libconsim.a "lib/$real" lib/pkgconfig/consim.pc \
  lib/cmake/consim/consimConfig.cmake lib/cmake/consim/consimConfigVersion.cmake; do
  [ -f "$PREFIX/$f" ] || missing="$missing $f"
done
if [ -z "$missing" ] && [ -n "$real" ] && cmp -s include/consim.h "$PREFIX/include/consim.h"; then
  ok "installed files: header, libconsim.a, $real, consim.pc, CMake package"
else
  bad "installed files missing:${missing:- (shared library or header differs)}"
fi
if [ "$(readlink "$LIB/libconsim.so.$ABI")" = "$real" ] && [ "$(readlink "$LIB/libconsim.so")" = "libconsim.so.$ABI" ]; then
  ok "symlinks libconsim.so -> libconsim.so.$ABI -> $real"
else
  bad "symlinks: libconsim.so -> $(readlink "$LIB/libconsim.so"), libconsim.so.$ABI -> $(readlink "$LIB/libconsim.so.$ABI")"
fi
if DESTDIR=$TMP/stage scripts/install.sh /opt/consim >"$TMP/destdir.log" 2>&1 &&
  [ -f "$TMP/stage/opt/consim/lib/libconsim.a" ] && [ ! -e /opt/consim/lib/libconsim.a ] &&
  grep -qx 'prefix=/opt/consim' "$TMP/stage/opt/consim/lib/pkgconfig/consim.pc"; then
  ok "DESTDIR: files staged under DESTDIR, consim.pc names the final prefix"
else
  bad "DESTDIR install (log: $(tail -3 "$TMP/destdir.log" | tr '\n' ' '))"
fi

echo "== static library"
A=$LIB/libconsim.a
# readelf, not nm: members of Rust archives may carry LLVM bitcode that nm cannot read (it then
# lists nothing for them). "<bind> <ndx> <name>" of every symbol of every member.
symtab() { readelf -sW "$1" 2>/dev/null | awk 'NF >= 8 && $1 ~ /:$/ { print $5, $7, $8 }'; }
# Symbols defined (not UND) by an archive, of the Rust standard library or its unwinder.
rust_runtime() {
  symtab "$1" | awk '$2 != "UND" { print $3 }' |
    grep -E '^rust_eh_personality$|_ZN3std|_ZN5alloc|Cs[0-9A-Za-z]+_3std|Cs[0-9A-Za-z]+_5alloc|^__rust_(alloc|dealloc|realloc)' | sort -u
}
a_syms=$(symtab "$A")
if ! grep -q '^GLOBAL [0-9]* consim_rng_init$' <<<"$a_syms"; then
  bad "cannot read the symbols of $A (consim_rng_init not found)"
else
  std=$(rust_runtime "$A" | head -5)
  if [ -z "$std" ]; then
    ok "libconsim.a defines no rust_eh_personality, no std/alloc symbol, no Rust allocator ($(stat -c %s "$A") bytes)"
  else
    bad "libconsim.a carries Rust runtime symbols: $(tr '\n' ' ' <<<"$std")"
  fi
fi
# A second Rust static library with std, from another toolchain when one is installed (its
# std then differs from any the first library could carry, as for rustls-ffi or zenoh-c).
other=$TMP/other
mkdir -p "$other/src"
cat >"$other/Cargo.toml" <<'EOF'
[package]
name = "other_rust"
version = "0.1.0"
edition = "2021"
[lib]
crate-type = ["staticlib"]
[workspace]
EOF
cat >"$other/src/lib.rs" <<'EOF'
//! An unrelated Rust static library that uses std (formatting, printing, a Vec, unwinding):
//! beside it, a libconsim.a that carried its own std failed to link ("multiple definition of
//! rust_eh_personality", checked with the 26 MB library of before).
#[no_mangle]
pub extern "C" fn other_rust_sum(bytes: *const u8, len: usize) -> u64 {
    let data = if bytes.is_null() { &[][..] } else { unsafe { std::slice::from_raw_parts(bytes, len) } };
    let words: Vec<String> = data.iter().map(|b| format!("{b}")).collect();
    println!("other_rust: {} bytes", words.len());
    std::panic::catch_unwind(|| words.iter().map(|w| w.parse::<u64>().unwrap_or(0)).sum())
        .unwrap_or(u64::MAX)
}
EOF
toolchain=()
rustup toolchain list 2>/dev/null | grep -q '^nightly' && toolchain=(+nightly)
if (cd "$other" && CARGO_TARGET_DIR=$other/target cargo "${toolchain[@]}" rustc --release -q --offline \
  -- --print native-static-libs) >"$TMP/other.log" 2>&1; then
  other_native=$(sed -n 's/^note: native-static-libs: *//p' "$TMP/other.log" | head -1)
  other_defs=$(rust_runtime "$other/target/release/libother_rust.a")
  if grep -qx rust_eh_personality <<<"$other_defs"; then
    ok "second Rust static library built (cargo ${toolchain[*]:-}; defines rust_eh_personality)"
  else
    bad "second Rust static library does not define rust_eh_personality (the check would be vacuous)"
  fi
  cat >"$TMP/two.c" <<'EOF'
#include <consim.h>
#include <stdint.h>
#include <stdio.h>
uint64_t other_rust_sum(const unsigned char *bytes, size_t len);
int main(void) {
    static union { uint64_t align; unsigned char bytes[CONSIM_RNG_FOOTPRINT]; } mem;
    consim_rng_t *rng = NULL;
    float w[CONSIM_FEATURES];
    double n2 = 0.0;
    uint64_t want = 0;
    size_t i;
    if (consim_rng_init(mem.bytes, sizeof mem.bytes, 42, 32, &rng) != CONSIM_STATUS_OK) return 1;
    if (consim_rng_unit_ball(rng, w, CONSIM_FEATURES) != CONSIM_STATUS_OK) return 1;
    for (i = 0; i < CONSIM_FEATURES; i++) n2 += (double)w[i] * (double)w[i];
    for (i = 0; i < sizeof w; i++) want += ((const unsigned char *)w)[i];
    printf("|w|^2 = %.4f, byte sum %llu\n", n2, (unsigned long long)want);
    return (n2 > 0.0 && n2 <= 1.0 && other_rust_sum((const unsigned char *)w, sizeof w) == want &&
            consim_rng_deinit(rng) == CONSIM_STATUS_OK) ? 0 : 1;
}
EOF
  # shellcheck disable=SC2086 # the native libraries are separate words
  step "C program + libconsim.a + a second Rust static library: link" \
    cc -std=c99 -Wall -Wextra -Werror -pedantic -I"$PREFIX/include" "$TMP/two.c" "$A" \
    "$other/target/release/libother_rust.a" $other_native -o "$TMP/two" &&
    step "C program + libconsim.a + a second Rust static library: runs and checks" "$TMP/two"
else
  bad "second Rust static library: cargo build failed"
  tail -10 "$TMP/other.log" | sed 's/^/    /'
fi

echo "== shared library"
SO=$LIB/$real
soname=$(readelf -d "$SO" | sed -n 's/.*(SONAME).*\[\(.*\)\]/\1/p')
[ "$soname" = "libconsim.so.$ABI" ] && ok "SONAME $soname" || bad "SONAME '$soname', want libconsim.so.$ABI"
exported=$(nm -D --defined-only "$SO" | awk '{ print $NF }')
n_exp=$(grep -c . <<<"$exported")
foreign=$(grep -v '^consim_' <<<"$exported" | head -5)
undeclared=$(for s in $exported; do grep -q "^\(CONSIM_MUST_USE \)\?[a-z].* \**$s(" include/consim.h || echo "$s"; done | head -5)
if [ "$n_exp" -ge 10 ] && [ -z "$foreign" ] && [ -z "$undeclared" ]; then
  ok "nm -D --defined-only: $n_exp symbols, all consim_* and declared in consim.h"
else
  bad "exported symbols: $n_exp; not consim_*: ${foreign:-none}; not in the header: ${undeclared:-none}"
fi

echo "== the README's link line"
printed=$(sed -n 's/^install: native libraries of libconsim.a (--print native-static-libs): //p' "$TMP/install.log")
[ "$printed" = none ] && printed=""
# The README's static link line: `cc ... app.c target/release/libconsim.a <native libraries>`.
readme_line=$(grep -m1 -E '^cc .*target/release/libconsim\.a' README.md)
readme_native=$(sed 's/.*libconsim\.a//' <<<"$readme_line" | xargs)
if [ -n "$readme_line" ] && [ "$readme_native" = "$(xargs <<<"$printed")" ]; then
  ok "README's native libraries '${readme_native:-none}' = --print native-static-libs '${printed:-none}'"
else
  bad "README's link line '${readme_line:-not found}' has native libraries '$readme_native'; the toolchain prints '$printed'"
fi
if [ -n "$readme_line" ]; then
  # The README's line as written, run from a directory laid out like the repository.
  mkdir -p "$TMP/readme/include" "$TMP/readme/target/release"
  cp include/consim.h "$TMP/readme/include/" && cp "$A" "$TMP/readme/target/release/"
  cp examples_c/pkgconfig/app.c "$TMP/readme/app.c"
  for mode in dynamic static; do
    flag=""
    [ "$mode" = static ] && flag="-static "
    line="${readme_line/#cc /cc $flag}"
    step "README's link line, $mode: $line" bash -c "cd '$TMP/readme' && $line -o app-$mode" &&
      step "README's link line, $mode: the program runs" "$TMP/readme/app-$mode"
  done
fi

echo "== header: C++ and C strictness, CONSIM_MUST_USE"
gen=$TMP/macros.c
{
  echo '#include "consim.h"'
  i=0
  grep -E '^# *define CONSIM_[A-Z0-9_]*[A-Z0-9]\(' include/consim.h | sort -u -t'(' -k1,1 |
    while IFS= read -r def; do
      name=$(sed -E 's/^# *define (CONSIM_[A-Z0-9_]*)\(.*/\1/' <<<"$def")
      params=$(sed -E 's/^[^(]*\(([^)]*)\).*/\1/' <<<"$def")
      n=$(awk -F, '{ print NF }' <<<"$params")
      consts=$(seq 2 $((n + 1)) | paste -sd, -)
      runtime=$(for k in $(seq 1 "$n"); do [ $((k % 2)) -eq 1 ] && printf 'a,' || printf 'b,'; done | sed 's/,$//')
      echo "/* $name */"
      echo "static unsigned char buf_$i[$name($consts)];"
      echo "size_t eval_$i(uint32_t a, size_t b);"
      echo "size_t eval_$i(uint32_t a, size_t b) { return $name($runtime) + sizeof buf_$i + 0u * a + 0u * b; }"
      i=$((i + 1))
    done
  echo 'int main(void) { return 0; }'
} >"$gen"
n_macros=$(grep -c '^/\* CONSIM_' "$gen")
[ "$n_macros" -ge 4 ] && ok "found $n_macros public function-like macros in consim.h" || bad "found only $n_macros macros"
CXXWARN=(-Wall -Wextra -Werror -pedantic -Wold-style-cast -Wuseless-cast -Wconversion)
for std in c++11 c++17; do
  step "consim.h and every macro as $std: ${CXXWARN[*]}" \
    c++ -x c++ -std=$std "${CXXWARN[@]}" -I include -c "$gen" -o "$TMP/macros-$std.o"
done
step "consim.h and every macro as C99: -Wall -Wextra -Werror -pedantic -Wconversion" \
  cc -std=c99 -Wall -Wextra -Werror -pedantic -Wconversion -I include -c "$gen" -o "$TMP/macros-c.o"
printf '#include "consim.h"\nint main(void) { consim_rng_deinit(NULL); return 0; }\n' >"$TMP/ignored.c"
for lang in "cc -x c -std=c99" "c++ -x c++ -std=c++17" "c++ -x c++ -std=c++11"; do
  # shellcheck disable=SC2086 # compiler, language and standard are separate words
  if $lang -Werror -I include -c "$TMP/ignored.c" -o "$TMP/ignored.o" >"$TMP/ignored.log" 2>&1; then
    bad "an ignored status compiles without a warning ($lang): CONSIM_MUST_USE inactive"
  elif grep -qE 'unused-result|nodiscard' "$TMP/ignored.log"; then
    ok "an ignored status is an error under -Werror ($lang: $(grep -oE 'Werror=[a-z-]+' "$TMP/ignored.log" | head -1))"
  else
    bad "ignored status: unexpected compiler error ($lang)"
    head -5 "$TMP/ignored.log" | sed 's/^/    /'
  fi
done

echo "== pkg-config and CMake examples against the install"
export PKG_CONFIG_PATH=$LIB/pkgconfig
[ "$(pkg-config --modversion consim)" = "$(sed -n 's/^Version: //p' "$LIB/pkgconfig/consim.pc")" ] &&
  ok "pkg-config finds consim $(pkg-config --modversion consim)" || bad "pkg-config does not find consim"
if step "examples_c/pkgconfig: build and run, static and shared (LD_LIBRARY_PATH=prefix/lib)" \
  make -s -C examples_c/pkgconfig check BUILD="$TMP/pc"; then
  needed_static=$(readelf -d "$TMP/pc/app-static" | grep -c 'NEEDED.*libconsim')
  needed_shared=$(readelf -d "$TMP/pc/app-shared" | grep -c "NEEDED.*\[libconsim.so.$ABI\]")
  [ "$needed_static" = 0 ] && [ "$needed_shared" = 1 ] &&
    ok "app-static needs no libconsim.so; app-shared needs libconsim.so.$ABI" ||
    bad "NEEDED entries: static $needed_static, shared $needed_shared"
fi
if step "examples_c/cmake: configure (find_package(consim CONFIG), CMAKE_PREFIX_PATH=prefix)" \
  cmake -S examples_c/cmake -B "$TMP/cmake" -DCMAKE_PREFIX_PATH="$PREFIX" -DCMAKE_BUILD_TYPE=Release &&
  step "examples_c/cmake: build main_static (consim::static) and main_shared (consim::shared)" \
    cmake --build "$TMP/cmake" -j 2; then
  step "examples_c/cmake: main_static runs" "$TMP/cmake/main_static"
  step "examples_c/cmake: main_shared runs (rpath to prefix/lib only, no LD_LIBRARY_PATH)" \
    env -u LD_LIBRARY_PATH "$TMP/cmake/main_shared"
  rpath=$(readelf -d "$TMP/cmake/main_shared" | sed -n 's/.*(R\(UN\)\{0,1\}PATH).*\[\(.*\)\]/\2/p')
  [ "$rpath" = "$LIB" ] && ok "main_shared's run path is the prefix's lib directory" ||
    bad "main_shared's run path '$rpath', want $LIB"
fi
readme_cpp=$(awk '/^```cpp/ { on = 1; next } on && /^```/ { exit } on' README.md)
if [ -n "$readme_cpp" ] && diff <(echo "$readme_cpp") examples_c/cmake/main.cpp >"$TMP/readme-cpp.diff"; then
  ok "the README's C++ example is examples_c/cmake/main.cpp (built and run above)"
else
  bad "the README's C++ example differs from examples_c/cmake/main.cpp"
  head -10 "$TMP/readme-cpp.diff" | sed 's/^/    /'
fi
finish
