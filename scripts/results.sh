#!/usr/bin/env bash
# Regenerates every table and figure of the chapter-6 sections of docs/results.md from the runs
# they report (issue 17), so no figure can drift from its table:
#   1. synthesised queries (thesis section 5.4), information gain, joint segmentation, 40
#      queries, the user's discount γ in {0.9, 0.95, 0.98, 0.99, 1} (γ = 1: the summing user of
#      thesis chapter 6, the headline), 5 scenarios, segment-aware selective pair;
#   2. the same with the thesis' own selective method (`--selective-pair whole`), γ in {0.99, 1};
#   3. candidate-set queries, 80 queries, summing user, {ig, vr} x {joint, thesis};
#   4. candidate-set queries, ig, joint, 40 queries, the same γ sweep;
#   5. the scenario pictures (figures 3.3-3.6) with the scripted expert's trajectories;
#   6. greedy vs two-step look-ahead query choice on APReL's synthetic tasks (40 tasks);
#   7. driving from a learned reward (thesis section 6.2.3, figures 6.3/6.4): per scenario
#      (overtaking, merge, roundabout) the policy from the learned ŵ, the policy from w_true and
#      the scripted expert on the true return, 5 seeds (the imitation example, --reward both);
#   8. imitation by trajectory matching (thesis chapter 4, Algorithm 3): per scenario 5 seeds
#      of the imitation loop (overtaking 10 iterations, merge and roundabout 6; 150 policy
#      steps, K = 20), its table and figures 4.3-4.14 of overtaking seed 3, merge seed 4 and
#      roundabout seed 4 (the seeds the page has always shown).
#   9. a misspecified user (issue 17 item 6, docs/results.md "A misspecified user"):
#      overtaking, synthesised queries, ig, joint, 40 queries, the learner's grid model
#      `--model grid-gamma`, its queries chosen by the summing posterior
#      (`--model-queries summing`) and under the grid model (`grid`: grid-aware synthesis),
#      paired by seed; user γ = 0.99 with --misspec-seeds N seeds (default 20), the other four
#      γ of the sweep with N/2; the summing model's columns are run 1's curves. Then the other
#      four scenarios (four lanes, merge, intersection, roundabout): `--model grid-gamma`,
#      grid-aware queries, the γ sweep, --misspec-scenario-seeds N seeds (default 5), paired
#      by seed with run 1's summing curves (same seeds, users, worlds and priors). Then β
#      alone (`--model grid-beta`, grid-aware queries) on overtaking, γ in {0.9, 0.99, 1},
#      --misspec-beta-seeds N seeds (default 6), paired with run 1 and with the γ model's
#      grid-aware runs above.
#  9b. what limits whole trajectories at γ = 0.99 (docs/results.md "What limits whole
#      trajectories at γ = 0.99"): the same setting, user γ = 0.99, grid-aware queries, three
#      learners on the same seeds — the oracle that knows γ = 0.99 (`--model known-gamma=0.99`)
#      with --misspec-limit-seeds N seeds (default 20), the γ model with 2048 particles and
#      the γ model itself (`--model grid-gamma`, 512 grid particles: run 9's bits) on N/2;
#      every run checks its particles' m every 10 queries against the exact posterior's by
#      importance sampling (`--exact-m 50000`). The tables take the γ model's particle curves
#      from run 9's `misspec-grid-g0.99` (its seeds, checked bit-identical on the shared ones)
#      when it exists, so the oracle's difference is paired over all N seeds.
#  10. the query-type and batch measurements on APReL's synthetic tasks and the checks whose
#      tables docs/results.md shows (issue 20; the "Query types", "The learner's K-way
#      queries" and "Batch queries" sections, and the imitation section's "The same loop from
#      C"): the query_types example (100 seeds, 30 queries), the fold calibration test
#      tests/tests/learner_fold_choice.rs (12 seeds; its assertions hold before it writes its
#      table), the batch_types example (24 seeds, 6 stops of 5) and examples_c/imitation.c
#      (built by make -C examples_c; its report lines made a table here).
# Tables (means ± standard errors over seeds, paired differences to whole trajectories with a
# within-noise verdict) are spliced into docs/results.md between the markers
# `<!-- results:NAME -->` and `<!-- /results:NAME -->`; the figures replace docs/img's
# goodness_*, pair_*, scatter_*, sweep_* and scenario_* files (stale ones are deleted).
#
# Usage: scripts/results.sh [--quick] [--seeds N] [--synth-seeds N] [--jobs N] [--splice-only]
#                           [--reward-only | --imitation-only | --misspec-only |
#                            --query-types-only]
#                           [--misspec-seeds N] [--misspec-scenario-seeds N]
#                           [--misspec-beta-seeds N] [--misspec-part overtaking|scenarios|beta]
#                           [--misspec-limit-only] [--misspec-limit-seeds N]
#   default: 20 seeds for every run (the issue's ask; about 40 CPU-minutes, run under nice);
#   --synth-seeds N: seeds of runs 1-2 only (synthesis is ~4x the cost of the candidate set);
#   --splice-only: no runs, only the figures and tables from the runs in target/results-runs;
#   --quick: 3 seeds (2 synthesised), 10/20 queries, writes target/results-quick/ (results.md
#   img/ and runs/) and leaves docs/ alone — a check of the pipeline (runs 1-9: 3 min 32 s
#   of wall time on the shared 2-core machine at load 3-5, 8 min 43 s beside a 2-job run 9;
#   2026-12-18);
#   --reward-only: only run 7 (about 35 minutes per scenario on a loaded 2-core machine, the
#   three scenarios in parallel; with --quick 2 seeds × 2 iterations × 20 policy steps);
#   --imitation-only: only run 8 (the three scenarios in parallel, about 30-60 minutes each on
#   a loaded 2-core machine; with --quick 2 seeds × 2 iterations × 20 policy steps).
#   --misspec-only: only run 9 (about 95 minutes of wall time on a loaded 2-core machine; with
#   --quick 2 seeds × 10 queries, 2 min 20 s at load 3-5, 6 min 16 s beside a 2-job run 9;
#   run 1's curves must exist: run --quick whole first);
#   --misspec-part P: only that part of run 9, the other parts' runs are kept, then all of
#   run 9's tables (overtaking: the γ model's two query choices, about 45 minutes; scenarios:
#   the other four scenarios, 5 seeds 40.5 minutes beside other runs, 453-726 s per
#   scenario, 210 s per seed with 2 jobs on a lightly loaded machine; beta: β alone, 6 seeds
#   9.5 minutes).
#   --misspec-limit-only: only run 9b (about 50 minutes of wall time on a loaded 2-core
#   machine; with --quick 2 seeds × 10 queries).
#   --query-types-only: only run 10 (1 min 56 s of wall time at load 1-3, 2026-12-18; with
#   --quick 10 query-type seeds, 2 fold seeds and 4 batch seeds, 16 s).
#   With --splice-only, --reward-only / --imitation-only / --misspec-only /
#   --misspec-limit-only / --query-types-only splice only that run's tables.
set -euo pipefail
cd "$(dirname "$0")/.."
QUICK=0
SEEDS=20
SYNTH_SEEDS=
JOBS=2
RUN=1
CHAPTER6=1
REWARD=1
IMITATION=1
MISSPEC=1
QTYPES=1
MISSPEC_SEEDS=20
MISSPEC_SCENARIO_SEEDS=5
MISSPEC_BETA_SEEDS=6
MISSPEC_PARTS="overtaking scenarios beta"
LIMIT=1
LIMIT_SEEDS=20
while [ $# -gt 0 ]; do
    case "$1" in
    --quick) QUICK=1 ;;
    --seeds) SEEDS="$2"; shift ;;
    --synth-seeds) SYNTH_SEEDS="$2"; shift ;;
    --jobs) JOBS="$2"; shift ;;
    --splice-only) RUN=0 ;;
    --misspec-seeds) MISSPEC_SEEDS="$2"; shift ;;
    --misspec-scenario-seeds) MISSPEC_SCENARIO_SEEDS="$2"; shift ;;
    --misspec-beta-seeds) MISSPEC_BETA_SEEDS="$2"; shift ;;
    --misspec-part)
        case "$2" in overtaking | scenarios | beta) ;;
        *) echo "results.sh: unknown run 9 part '$2'" >&2; exit 2 ;; esac
        CHAPTER6=0; REWARD=0; IMITATION=0; LIMIT=0; QTYPES=0; MISSPEC_PARTS="$2"; shift ;;
    --misspec-limit-seeds) LIMIT_SEEDS="$2"; shift ;;
    --reward-only) CHAPTER6=0; IMITATION=0; MISSPEC=0; LIMIT=0; QTYPES=0 ;;
    --imitation-only) CHAPTER6=0; REWARD=0; MISSPEC=0; LIMIT=0; QTYPES=0 ;;
    --misspec-only) CHAPTER6=0; REWARD=0; IMITATION=0; LIMIT=0; QTYPES=0 ;;
    --misspec-limit-only) CHAPTER6=0; REWARD=0; IMITATION=0; MISSPEC=0; QTYPES=0 ;;
    --query-types-only) CHAPTER6=0; REWARD=0; IMITATION=0; MISSPEC=0; LIMIT=0 ;;
    -h | --help) awk 'NR > 1 && !/^#/ { exit } NR > 1 { print }' "$0"; exit 0 ;;
    *) echo "results.sh: unknown argument '$1'" >&2; exit 2 ;;
    esac
    shift
done
SYNTH_ITERS=40
CAND_ITERS=80
DOC=docs/results.md
IMG=docs/img
DATA=docs/data
if [ "$QUICK" = 1 ]; then
    SEEDS=3
    SYNTH_SEEDS=${SYNTH_SEEDS:-2}
    SYNTH_ITERS=10
    CAND_ITERS=20
    MISSPEC_SEEDS=2
    MISSPEC_SCENARIO_SEEDS=2
    MISSPEC_BETA_SEEDS=2
    LIMIT_SEEDS=2
    mkdir -p target/results-quick
    cp docs/results.md target/results-quick/results.md
    DOC=target/results-quick/results.md
    IMG=target/results-quick/img
    DATA=target/results-quick/data
    RUNS=target/results-quick/runs
fi
SYNTH_SEEDS=${SYNTH_SEEDS:-$SEEDS}
GAMMAS=0.9,0.95,0.98,0.99,1
RUNS=${RUNS:-target/results-runs}
mkdir -p "$RUNS" "$IMG"

REWARD_SCENARIOS="overtaking merge roundabout"
IM=${CARGO_TARGET_DIR:-target}/release/examples/imitation
if [ "$RUN" = 1 ] && [ "$IMITATION" = 1 ]; then
    cargo build -q --release -p consim-core --example imitation
    for sc in $REWARD_SCENARIOS; do
        if [ "$QUICK" = 1 ]; then IT="--seeds 2 --iterations 2 --policy-iterations 20"
        elif [ "$sc" = overtaking ]; then IT="--seeds 5 --iterations 10 --policy-iterations 150"
        else IT="--seeds 5 --iterations 6 --policy-iterations 150"; fi
        rm -rf "$RUNS/imitation-$sc" && mkdir -p "$RUNS/imitation-$sc"
        nice -n 10 "$IM" --scenario "$sc" $IT --particles 20 --figures "$RUNS/imitation-$sc/img" \
            --csv "$RUNS/imitation-$sc/iterations.csv" --table "$RUNS/imitation-$sc/table.md" \
            >"$RUNS/imitation-$sc/log.txt" 2>&1 &
    done
    wait
fi
if [ "$RUN" = 1 ] && [ "$REWARD" = 1 ]; then
    cargo build -q --release -p consim-core --example imitation
    if [ "$QUICK" = 1 ]; then RW="--seeds 2 --iterations 2 --policy-iterations 20"
    else RW="--seeds 5 --iterations 6 --policy-iterations 150"; fi
    for sc in $REWARD_SCENARIOS; do
        rm -rf "$RUNS/reward-$sc" && mkdir -p "$RUNS/reward-$sc"
        nice -n 10 "$IM" --scenario "$sc" $RW --particles 20 --reward both \
            --termination collision --figures "$RUNS/reward-$sc/img" \
            --csv "$RUNS/reward-$sc/iterations.csv" --table "$RUNS/reward-$sc/table.md" \
            >"$RUNS/reward-$sc/log.txt" 2>&1 &
    done
    wait
fi
if [ "$RUN" = 1 ] && [ "$CHAPTER6" = 1 ]; then
    cargo build --release -q -p consim-core --example experiment --example draw_scenarios \
        --example lookahead
    BIN=${CARGO_TARGET_DIR:-target}/release/examples
    X="nice -n 10 $BIN/experiment --jobs $JOBS"
    SYNTH="--queries synth --iterations $SYNTH_ITERS --seeds $SYNTH_SEEDS --acquisition ig --segmentation joint"
    $X $SYNTH --user-gamma $GAMMAS --out "$RUNS/synth"
    $X $SYNTH --user-gamma 0.99,1 --selective-pair whole --out "$RUNS/synth-whole"
    $X --iterations "$CAND_ITERS" --seeds "$SEEDS" --out "$RUNS/cand"
    $X --iterations $((CAND_ITERS / 2)) --seeds "$SEEDS" --acquisition ig --segmentation joint \
        --user-gamma $GAMMAS --out "$RUNS/cand-sweep"
    rm -rf "$RUNS/scenarios"
    nice -n 10 "$BIN/draw_scenarios" "$RUNS/scenarios" >/dev/null
    nice -n 10 "$BIN/lookahead" --seeds $((QUICK == 1 ? 4 : 40)) --answers 20 \
        --out "$RUNS/lookahead.md" >/dev/null
fi

# Run 9: the misspecified user, summing-chosen against grid-aware synthesis, one run per
# (query choice, γ) so that the γ = 0.99 group can have more seeds; then the other four
# scenarios with grid-aware queries, one run per scenario; the builds are recorded.
MISSPEC_GAMMAS="0.9 0.95 0.98 0.99 1"
MISSPEC_SCENARIOS="four_lanes merge intersection roundabout"
build_record() {
    printf '%s (committed %s), run %s\n' "$(git describe --always --dirty)" \
        "$(git log -1 --format=%cs)" "$(date -u +%Y-%m-%d)" >"$1"
}
if [ "$RUN" = 1 ] && [ "$MISSPEC" = 1 ]; then
    cargo build --release -q -p consim-core --example experiment
    X="nice -n 10 ${CARGO_TARGET_DIR:-target}/release/examples/experiment --jobs $JOBS"
    MS="--queries synth --iterations $SYNTH_ITERS --acquisition ig --segmentation joint"
    if [[ " $MISSPEC_PARTS " == *" overtaking "* ]]; then
        for g in $MISSPEC_GAMMAS; do
            n=$MISSPEC_SEEDS
            [ "$g" = 0.99 ] || [ "$QUICK" = 1 ] || n=$(((MISSPEC_SEEDS + 1) / 2))
            for q in summing grid; do
                $X $MS --model grid-gamma --scenario overtaking --seeds "$n" --user-gamma "$g" \
                    --model-queries "$q" --out "$RUNS/misspec-$q-g$g"
            done
        done
        build_record "$RUNS/misspec-build.txt"
    fi
    if [[ " $MISSPEC_PARTS " == *" scenarios "* ]]; then
        for sc in $MISSPEC_SCENARIOS; do
            $X $MS --model grid-gamma --scenario "$sc" --seeds "$MISSPEC_SCENARIO_SEEDS" \
                --user-gamma $GAMMAS --model-queries grid --out "$RUNS/misspec-scenario-$sc"
        done
        build_record "$RUNS/misspec-scenarios-build.txt"
    fi
    if [[ " $MISSPEC_PARTS " == *" beta "* ]]; then
        $X $MS --model grid-beta --scenario overtaking --seeds "$MISSPEC_BETA_SEEDS" \
            --user-gamma 0.9,0.99,1 --model-queries grid --out "$RUNS/misspec-beta"
        build_record "$RUNS/misspec-beta-build.txt"
    fi
fi
# The misspecified-user tables: NAME is summing-model (the summing model of run 1 against the
# grid model with summing-chosen queries), grid-synthesis (summing-chosen against grid-aware),
# scenarios (run 1 against the γ model on the other four scenarios), beta-summing (run 1
# against β alone) or beta-gamma (γ alone against β alone, both grid-aware).
misspec_table() {
    local a b labels
    case "$1" in
    summing-model) a="$RUNS/synth/curves.csv"; b=summing ;;
    grid-synthesis) a=$(for g in $MISSPEC_GAMMAS; do printf '%s+' "$RUNS/misspec-summing-g$g/curves.csv"; done)
        a=${a%+}; b=grid ;;
    scenarios)
        python3 scripts/misspec-table.py --full --labels summing,grid-aware "$RUNS/synth/curves.csv" \
            $(for sc in $MISSPEC_SCENARIOS; do printf '%s ' "$RUNS/misspec-scenario-$sc/curves.csv"; done)
        return ;;
    beta-summing | beta-gamma)
        a="$RUNS/synth/curves.csv" labels=summing,β-alone
        if [ "$1" = beta-gamma ]; then
            a=$(for g in 0.9 0.99 1; do printf '%s+' "$RUNS/misspec-grid-g$g/curves.csv"; done)
            a=${a%+} labels=γ-alone,β-alone
        fi
        python3 scripts/misspec-table.py --full --labels "$labels" "$a" "$RUNS/misspec-beta/curves.csv"
        return ;;
    esac
    labels=summing,grid
    [ "$1" = grid-synthesis ] && labels=summing-chosen,grid-aware
    python3 scripts/misspec-table.py --full --labels "$labels" "$a" \
        $(for g in $MISSPEC_GAMMAS; do printf '%s ' "$RUNS/misspec-$b-g$g/curves.csv"; done)
}
misspec_runs() {
    printf -- '- build: %s\n' "$(cat "$RUNS/misspec-build.txt")"
    for g in $MISSPEC_GAMMAS; do
        for q in summing grid; do
            printf -- '- `misspec-%s-g%s`: %s\n' "$q" "$g" "$(head -n 1 "$RUNS/misspec-$q-g$g/summary.md")"
        done
    done
}
misspec_scenario_runs() {
    printf -- '- build: %s\n' "$(cat "$RUNS/misspec-scenarios-build.txt")"
    for sc in $MISSPEC_SCENARIOS; do
        printf -- '- `misspec-scenario-%s`: %s\n' "$sc" "$(head -n 1 "$RUNS/misspec-scenario-$sc/summary.md")"
    done
}

# Run 9b: what limits whole trajectories at γ = 0.99 — the γ model (run 9's bits), the
# known-γ oracle and the γ model with 2048 particles, each with its exact-m check; the build
# is recorded.
LIMIT_RUNS="oracle gamma gamma2048"
if [ "$RUN" = 1 ] && [ "$LIMIT" = 1 ]; then
    cargo build --release -q -p consim-core --example experiment
    X="nice -n 10 ${CARGO_TARGET_DIR:-target}/release/examples/experiment --jobs $JOBS"
    MS="--queries synth --scenario overtaking --iterations $SYNTH_ITERS --acquisition ig"
    MS="$MS --segmentation joint --user-gamma 0.99 --exact-m 50000"
    for r in $LIMIT_RUNS; do
        case "$r" in
        oracle) o="--model known-gamma=0.99 --seeds $LIMIT_SEEDS" ;;
        gamma2048) o="--model grid-gamma --model-samples 2048" ;;
        gamma) o="--model grid-gamma" ;;
        esac
        n=$(((LIMIT_SEEDS + 1) / 2))
        [ "$r" = oracle ] || [ "$QUICK" = 1 ] || o="$o --seeds $n"
        [ "$r" = oracle ] || [ "$QUICK" = 0 ] || o="$o --seeds $LIMIT_SEEDS"
        $X $MS $o --out "$RUNS/misspec9b-$r"
    done
    printf '%s (committed %s), run %s\n' "$(git describe --always --dirty)" \
        "$(git log -1 --format=%cs)" "$(date -u +%Y-%m-%d)" >"$RUNS/misspec9b-build.txt"
fi
misspec9b_runs() {
    printf -- '- build: %s\n' "$(cat "$RUNS/misspec9b-build.txt")"
    for r in $LIMIT_RUNS; do
        printf -- '- `misspec9b-%s`: %s\n' "$r" "$(head -n 1 "$RUNS/misspec9b-$r/summary.md")"
    done
}
misspec9b_table() {
    local run9="$RUNS/misspec-grid-g0.99/curves.csv"
    [ -f "$run9" ] || run9=
    python3 scripts/misspec-limit-table.py "$1" "$RUNS/misspec9b-gamma" "$RUNS/misspec9b-oracle" \
        "$RUNS/misspec9b-gamma2048" $run9
}
# Run 10: the query types, the fold calibration, the batch rules and the C imitation loop;
# each program writes its table (the C program's report lines are made a table below).
QT="$RUNS/query-types"
RUN10_FRAGMENTS=" query-types-per-query query-types-per-option query-types-to-alignment fold-choice batch-types c-imitation-loop "
if [ "$RUN" = 1 ] && [ "$QTYPES" = 1 ]; then
    cargo build --release -q -p consim-core --example query_types --example batch_types
    make -s -C examples_c lib build/imitation
    rm -rf "$QT" && mkdir -p "$QT"
    BIN=${CARGO_TARGET_DIR:-target}/release/examples
    QSEEDS=100 FSEEDS=12 BSEEDS=24
    [ "$QUICK" = 1 ] && QSEEDS=10 FSEEDS=2 BSEEDS=4
    nice -n 10 "$BIN/query_types" "$QSEEDS" 30 --tables "$QT" >"$QT/query_types.log"
    CONSIM_FOLD_SEEDS=$FSEEDS CONSIM_TABLE_OUT="$(cd "$QT" && pwd)/fold.md" nice -n 10 \
        cargo test -q -p consim-tests --test learner_fold_choice -- --nocapture >"$QT/fold.log" 2>&1
    nice -n 10 "$BIN/batch_types" "$BSEEDS" 6 5 --tables "$QT" >"$QT/batch_types.log"
    (cd examples_c && nice -n 10 ./build/imitation) >"$QT/imitation_c.log"
    build_record "$QT/build.txt"
fi
# The C imitation loop's report lines (`imitation loop, iteration I: KL(env) X  KL(model) Y
# position error Z m ... transitions N`) as the table; the last report's KL(model) is 0 by
# definition (no optimisation after it), shown as —; thousands grouped by a space.
c_imitation_rows() {
    echo "| iteration | KL(env) | KL(model) | position error | transitions |"
    echo "|---|---|---|---|---|"
    awk 'function after(label,   i) {
            for (i = 1; i < NF; i++) if ($i == label) return $(i + 1)
            print "results.sh: no " label " in: " $0 >"/dev/stderr"; bad = 1; exit 1
         }
         function group(x,   whole, frac, out) {
            whole = x; frac = ""
            if (index(x, ".")) { whole = substr(x, 1, index(x, ".") - 1); frac = substr(x, index(x, ".")) }
            out = ""
            while (length(whole) > 3) {
                out = " " substr(whole, length(whole) - 2) out
                whole = substr(whole, 1, length(whole) - 3)
            }
            return whole out frac
         }
         /^imitation loop, iteration [0-9]+:/ {
            it = $4; sub(/:$/, "", it)
            n++; row[n, 1] = (it == 0 ? "0 (initial policy)" : it)
            row[n, 2] = group(after("KL(env)")); row[n, 3] = group(after("KL(model)"))
            row[n, 4] = after("error") " m"; row[n, 5] = after("transitions")
         }
         END {
            if (bad || n == 0) { print "results.sh: no C imitation report lines" >"/dev/stderr"; exit 1 }
            for (i = 1; i <= n; i++)
                printf "| %s | %s | %s | %s | %s |\n", row[i, 1], row[i, 2], (i == n ? "—" : row[i, 3]),
                    row[i, 4], row[i, 5]
         }' "$QT/imitation_c.log"
}

# Figures of run 8: the figure seed's first, middle and last measurement per scenario.
FIGURE_SEEDS="overtaking:3 merge:4 roundabout:4"
[ "$QUICK" = 1 ] && FIGURE_SEEDS="overtaking:1 merge:1 roundabout:1"
if [ "$IMITATION" = 1 ]; then
    rm -f "$IMG"/imitation_{overtaking,merge,roundabout}_seed*_it*.svg
    mkdir -p "$DATA"
    for sc in $REWARD_SCENARIOS; do
        cp "$RUNS/imitation-$sc/log.txt" "$DATA/imitation-$sc.log"
        cp "$RUNS/imitation-$sc/iterations.csv" "$DATA/imitation-$sc.csv"
    done
    for f in $FIGURE_SEEDS; do
        cp "$RUNS/imitation-${f%:*}/img/imitation_${f%:*}_seed${f#*:}_it"*.svg "$IMG/"
    done
fi
# The figures' table: one row per drawn measurement (iterations 0, n/2, n of the figure seed).
figure_rows() {
    echo "| scenario, seed | iteration | figure | KL(env) | position error | completed / collided (of 10) |"
    echo "|---|---|---|---|---|---|"
    for f in $FIGURE_SEEDS; do
        sc=${f%:*} seed=${f#*:}
        for svg in $(ls "$IMG"/imitation_${sc}_seed${seed}_it*.svg | sort -V); do
            it=${svg##*_it}; it=${it%.svg}
            awk -F, -v sc="$sc" -v s="$seed" -v it="$it" -v f="$(basename "$svg")" \
                '$1 == sc && $2 == s && $3 == it {
                    kl = sprintf("%.2e", $4); sub(/e\+0*/, "e", kl)
                    printf "| %s, %s | %s | [it%s](img/%s) | %s | %.1f m | %s / %s |\n",
                        sc, s, it, it, f, kl, $6, $7, $8 }' "$DATA/imitation-$sc.csv"
        done
    done
}

# Figures of run 7: figure 6.4's comparison and the first seed's last measurement per reward.
if [ "$REWARD" = 1 ]; then
    rm -f "$IMG"/imitation_*_reward*.svg
    for sc in $REWARD_SCENARIOS; do
        d="$RUNS/reward-$sc/img"
        mkdir -p "$DATA"
        cp "$RUNS/reward-$sc/log.txt" "$DATA/reward-policy-$sc.log"
        cp "$RUNS/reward-$sc/iterations.csv" "$DATA/reward-policy-$sc.csv"
        cp "$d/imitation_${sc}_reward_returns.svg" "$IMG/"
        for r in learned true; do
            last=$(ls "$d"/imitation_${sc}_reward-${r}_seed1_it*.svg | sort -V | tail -n 1)
            cp "$last" "$IMG/imitation_${sc}_reward-${r}_seed1.svg"
        done
    done
fi
[ "$CHAPTER6" = 1 ] || SKIP6=1

# Figures: replace this script's files in $IMG.
[ "${SKIP6:-0}" = 1 ] || rm -f "$IMG"/goodness_*.svg "$IMG"/pair_*.svg "$IMG"/scatter_*.svg "$IMG"/sweep_*.svg \
    "$IMG"/scenario_*.svg
[ "${SKIP6:-0}" = 1 ] || {
cp "$RUNS"/synth/img/goodness_*_{sum,g0.99}_*.svg "$RUNS"/synth/img/sweep_synth.svg \
    "$RUNS"/synth/img/{pair,scatter}_*_sum_*.svg "$IMG"/
cp "$RUNS"/synth-whole/img/goodness_*.svg "$RUNS"/synth-whole/img/pair_*_sum_*.svg "$IMG"/
cp "$RUNS"/cand/img/{goodness,pair}_*.svg "$RUNS"/cand/img/scatter_overtaking_*.svg \
    "$RUNS"/cand-sweep/img/sweep_cand.svg "$IMG"/
for f in "$RUNS"/scenarios/*.svg; do cp "$f" "$IMG/scenario_$(basename "$f")"; done
}

# Tables: fragment NAME -> file.
frag() {
    case "$1" in
    runs)
        for r in synth synth-whole cand cand-sweep; do
            printf -- '- `%s`: %s\n' "$r" "$(head -n 1 "$RUNS/$r/summary.md")"
        done
        printf -- '- `lookahead`: %s\n' "$(head -n 1 "$RUNS/lookahead.md")"
        ;;
    headline) cat "$RUNS/synth/table_sum.md" ;;
    headline-compare) cat "$RUNS/synth/compare_sum.md" ;;
    myopic) cat "$RUNS/synth/table_g0.99.md" ;;
    myopic-compare) cat "$RUNS/synth/compare_g0.99.md" ;;
    whole-pair) cat "$RUNS/synth-whole/table_sum.md" ;;
    whole-pair-compare) cat "$RUNS/synth-whole/compare_sum.md" ;;
    whole-pair-myopic-compare) cat "$RUNS/synth-whole/compare_g0.99.md" ;;
    sweep-synth) cat "$RUNS/synth/sweep.md" ;;
    sweep-cand) cat "$RUNS/cand-sweep/sweep.md" ;;
    cand) tail -n +3 "$RUNS/cand/summary.md" ;;
    cand-compare) cat "$RUNS/cand/compare_sum.md" ;;
    lookahead) cat "$RUNS/lookahead.md" ;;
    reward-overtaking | reward-merge | reward-roundabout) cat "$RUNS/${1}/table.md" ;;
    imitation)
        cat "$RUNS/imitation-overtaking/table.md"
        for sc in merge roundabout; do tail -n +3 "$RUNS/imitation-$sc/table.md"; done
        ;;
    imitation-figures) figure_rows ;;
    misspec-runs) misspec_runs ;;
    misspec-summing-model) misspec_table summing-model ;;
    misspec-grid-synthesis) misspec_table grid-synthesis ;;
    misspec-scenarios-runs) misspec_scenario_runs ;;
    misspec-scenarios) misspec_table scenarios ;;
    misspec-beta-runs)
        printf -- '- build: %s\n- `misspec-beta`: %s\n' "$(cat "$RUNS/misspec-beta-build.txt")" \
            "$(head -n 1 "$RUNS/misspec-beta/summary.md")" ;;
    misspec-beta-summing | misspec-beta-gamma) misspec_table "${1#misspec-}" ;;
    misspec9b-runs) misspec9b_runs ;;
    misspec9b-paired) misspec9b_table paired ;;
    misspec9b-exact) misspec9b_table exact ;;
    query-types-per-query | query-types-per-option | query-types-to-alignment)
        cat "$QT/${1#query-types-}.md" ;;
    fold-choice) cat "$QT/fold.md" ;;
    batch-types) cat "$QT/batch.md" ;;
    c-imitation-loop) c_imitation_rows ;;
    *) echo "results.sh: unknown fragment '$1' in $DOC" >&2; return 1 ;;
    esac
}
TMP="$DOC.tmp.$$"
trap 'rm -f "$TMP"' EXIT
: >"$TMP"
skip=0
while IFS= read -r line || [ -n "$line" ]; do
    if [[ $line =~ ^\<\!--\ results:([a-z0-9-]+)\ --\>$ ]]; then
        printf '%s\n' "$line" >>"$TMP"
        # --reward-only / --imitation-only keep the other fragments' committed text.
        name=${BASH_REMATCH[1]}
        # The misspecified-user fragments only with run 9 / 9b, run 10's only with run 10.
        run10=0
        [[ $RUN10_FRAGMENTS == *" $name "* ]] && run10=1
        if { [ "$CHAPTER6" = 1 ] && [[ $name != misspec* ]] && [ "$run10" = 0 ]; } ||
            { [ "$REWARD" = 1 ] && [[ $name == reward-* ]]; } ||
            { [ "$IMITATION" = 1 ] && [[ $name == imitation* ]]; } ||
            { [ "$MISSPEC" = 1 ] && [[ $name == misspec-* ]]; } ||
            { [ "$LIMIT" = 1 ] && [[ $name == misspec9b-* ]]; } ||
            { [ "$QTYPES" = 1 ] && [ "$run10" = 1 ]; }; then
            frag "$name" >>"$TMP"
            skip=1
        fi
    elif [[ $line =~ ^\<\!--\ /results:[a-z0-9-]+\ --\>$ ]]; then
        printf '%s\n' "$line" >>"$TMP"
        skip=0
    elif [ "$skip" = 0 ]; then
        printf '%s\n' "$line" >>"$TMP"
    fi
done <"$DOC"
mv "$TMP" "$DOC"
echo "results.sh: tables in $DOC, figures in $IMG (runs in $RUNS)"
