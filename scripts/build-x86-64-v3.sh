#!/usr/bin/env bash
# The fast x86-64 build of libconsim for workstations (README "Speed on x86-64"):
#   scripts/build-x86-64-v3.sh            builds libconsim.a / libconsim.so, prints their paths
#   scripts/build-x86-64-v3.sh PREFIX     builds and installs them like scripts/install.sh PREFIX
# The libraries are compiled for x86-64-v3 (AVX2, FMA, BMI2: Intel Haswell 2013 and later,
# AMD Zen and later) with RUSTFLAGS="-C target-cpu=x86-64-v3", in their own target directory
# ($CARGO_TARGET_DIR or target, then /x86-64-v3) so that they never mix with the default
# build. The dense layers' matrix products then take their 256-bit form (consim-core
# bnn::mlp, docs/bench-imitation.md): one policy gradient is about twice as fast as the
# default (SSE2) build. The results are bit for bit those of the default build and of the
# Cortex-M firmware (no sum is re-associated and Rust never fuses a multiply and an add, FMA
# or not; scripts/firmware.sh runs examples_c/bits.c against this build and the golden file).
# The libraries stop with an illegal instruction on a CPU without AVX2: check before
# shipping them (grep -w avx2 /proc/cpuinfo).
set -euo pipefail
cd "$(dirname "$0")/.."

if [ -r /proc/cpuinfo ] && ! grep -qw avx2 /proc/cpuinfo; then
  echo "build-x86-64-v3: warning: this CPU has no AVX2; the libraries will not run here" >&2
fi
export RUSTFLAGS="-C target-cpu=x86-64-v3"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$(pwd)/target}/x86-64-v3"
if [ $# -gt 0 ]; then
  exec scripts/install.sh "$@"
fi
cargo build --release -q -p consim-ffi
echo "build-x86-64-v3: $CARGO_TARGET_DIR/release/libconsim.a"
echo "build-x86-64-v3: $CARGO_TARGET_DIR/release/libconsim.so"
