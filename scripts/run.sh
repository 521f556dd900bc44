#!/usr/bin/env bash
# The README's main command: builds libconsim (cargo build --release -p consim-ffi) and the
# main C program examples_c/consim_demo.c (through examples_c/Makefile), then runs the thesis'
# experiment (chapter 6) on the overtaking scenario: a hidden reward learned from a simulated
# noisy-rational user's answers by three methods side by side — whole trajectories, every
# segment, the most informative segment — with m and cos(E[w], w_true) per query and the
# queries/answers each method needs to reach m >= 0.9. The thesis' own setting (chapter 6):
# queries synthesised by L-BFGS (section 5.4) and a noisy-rational user who judges the summed
# features (`--user-gamma 1`); `--queries candidates` uses the candidate set, `--user-gamma
# 0.99` a myopic user (B-Pref; the sensitivity study of docs/results.md). One seed, in seconds.
# Extra arguments are passed to consim_demo (e.g. --scenario roundabout --seed 3 --csv m.csv).
# Every table and figure of docs/results.md (several seeds, means ± standard errors) comes
# from `scripts/results.sh` (`--quick` for a pipeline check).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo build --release -q -p consim-ffi
make -s -C examples_c build/consim_demo
exec examples_c/build/consim_demo --queries synth --iterations 40 --samples 256 --candidates 16 \
    --user-gamma 1 "$@"
