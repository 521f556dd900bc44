#!/usr/bin/env bash
# The README's main command: builds libconsim (cargo build --release -p consim-ffi) and the
# main C program examples_c/consim_demo.c (through examples_c/Makefile), then runs the thesis'
# experiment (chapter 6) on the overtaking scenario: a hidden reward learned from a simulated
# noisy-rational user's answers by three methods side by side — whole trajectories, every
# segment, the most informative segment — with m and cos(E[w], w_true) per query and the
# queries/answers each method needs to reach m >= 0.9. Queries are synthesised by L-BFGS
# (thesis section 5.4, as the thesis does); `--queries candidates` uses the candidate set.
# The simulated user is myopic (γ = 0.99 per step, B-Pref): whole-trajectory answers suffer
# from temporal credit assignment (thesis section 5.5); `--user-gamma 1` gives the user who
# sums features exactly as the learner models (docs/results.md has both). Finishes in seconds.
# Extra arguments are passed to consim_demo (e.g. --scenario roundabout --seed 3 --csv m.csv).
# The figures and the table of docs/results.md come from the Rust runner:
#   cargo run --release -p consim-core --example experiment -- --quick --out results
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo build --release -q -p consim-ffi
make -s -C examples_c build/consim_demo
exec examples_c/build/consim_demo --queries synth --iterations 40 --samples 256 --candidates 16 \
    --user-gamma 0.99 "$@"
