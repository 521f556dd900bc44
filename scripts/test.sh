#!/usr/bin/env bash
# All tests of libconsim, from one command (the README's test command; .ci/run calls it):
#   1. Rust unit, integration, property, header-drift and C-ABI tests (cargo test --workspace);
#   2. the core and the C library build for Cortex-M4F and Cortex-M3 (no_std, no alloc);
#   3. the C programs under examples_c/: C99, C++, ASan+UBSan, shared library, valgrind;
#   4. the firmware under QEMU, bit-identical to the host (examples_c/embedded);
#   5. packaging for C and C++ teams (scripts/check-packaging.sh): install into a temporary
#      prefix, the CMake and pkg-config examples static and shared, SONAME and exports, the
#      README's link line, the header under strict C++ warnings.
#   6. the f32 kernels' ulp bounds over all 2^32 inputs (scripts/kernels-exhaustive.sh);
#   7. consim-ask's page in headless Chromium (ask/tests/browser.rs; required here, so a
#      missing browser fails instead of skipping).
# Installs what is missing first (scripts/setup.sh). Exits non-zero if anything fails.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh

echo "== cargo test --workspace"
# The browser test runs as its own stage below.
cargo test --workspace -- --skip a_person_answers_ten_queries_in_chromium

echo "== MCU builds (thumbv7em-none-eabihf, thumbv7m-none-eabi)"
for t in thumbv7em-none-eabihf thumbv7m-none-eabi; do
  cargo build -q -p consim-core --target "$t"
  cargo build -q --release -p consim-ffi --target "$t"
done

echo "== C programs"
make -s -C examples_c check

if [ -x scripts/firmware.sh ]; then
  echo "== firmware under QEMU"
  CONSIM_REQUIRE_EMBEDDED=${CONSIM_REQUIRE_EMBEDDED:-1} scripts/firmware.sh
fi
echo "== packaging (install, CMake, pkg-config, link lines, C++ header)"
scripts/check-packaging.sh
echo "== f32 kernels over all 2^32 inputs"
scripts/kernels-exhaustive.sh
echo "== consim-ask in headless Chromium"
CONSIM_REQUIRE_BROWSER=1 cargo test -q -p consim-ask --test browser
echo "== all tests passed"
