#!/usr/bin/env bash
# Runs every cargo-fuzz target for a short fixed time (default 10 s each; CONSIM_FUZZ_SECONDS
# overrides). Needs nightly and cargo-fuzz (scripts/setup.sh installs both).
set -euo pipefail
cd "$(dirname "$0")/../core/fuzz"
secs=${CONSIM_FUZZ_SECONDS:-10}
pass=0; fail=0
for t in $(cargo +nightly fuzz list); do
  mkdir -p "corpus/$t"
  # Work on a copy of the committed seeds so a run never modifies the repository.
  work=$(mktemp -d); cp -r "corpus/$t/." "$work/" 2>/dev/null || true
  echo "fuzz: $t for ${secs}s"
  if cargo +nightly fuzz run "$t" "$work" -- -max_total_time="$secs" -rss_limit_mb=2048 >"/tmp/fuzz-$t.log" 2>&1; then
    pass=$((pass+1)); grep -E '^Done|stat::number_of_executed_units' "/tmp/fuzz-$t.log" | tail -1 || true
  else
    fail=$((fail+1)); echo "FAIL: fuzz target $t"; tail -40 "/tmp/fuzz-$t.log"
  fi
  rm -rf "$work"
done
echo "fuzz: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
