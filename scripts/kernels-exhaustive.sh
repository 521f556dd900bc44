#!/usr/bin/env bash
# Exhaustive accuracy check of the core's f32 transcendental kernels (core/src/math/exp.rs,
# log.rs, trig.rs): every one of the 2^32 f32 bit patterns through exp, log, log1p and sincos,
# each result's error measured in ulps of the exact value against std's f64 functions, and
# the documented bound asserted (the #[ignore]d tests `exhaustive_*`). Uses every core (std
# threads inside each test, so the tests run one at a time). Prints each kernel's maximum
# error, where it occurs, and how many results are not correctly rounded.
# Built with the test profile (consim-core at opt-level 3). Called by scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$(date +%s)
cargo test -q -p consim-core --lib math:: -- --ignored --nocapture --test-threads=1 exhaustive_ |
  grep -E 'all 2\^32|moderate reduction|test result|FAILED|panicked'
echo "kernels-exhaustive: passed in $(($(date +%s) - t0)) s"
