#!/usr/bin/env python3
# The tables of docs/results.md "What limits whole trajectories at γ = 0.99" (scripts/results.sh
# run 9b) from three runs of the experiment runner with --exact-m: the γ model (the reference
# of the paired differences), the known-γ oracle and the γ model with more particles.
# Usage: scripts/misspec-limit-table.py paired|exact GAMMA_DIR ORACLE_DIR MORE_DIR [RUN9_CURVES]
#   RUN9_CURVES: run 9's curves.csv of the same γ model (more seeds, no exact m): the γ model's
#           particle curves are then taken from it, after checking that they equal GAMMA_DIR's
#           bit for bit on the seeds both have (the exact m stays GAMMA_DIR's).
#   paired: per method and learner, m (the particles', what the learner reports) and the
#           exact posterior's m (importance sampling, exact.csv) at N/2 and N queries, the
#           paired differences to the γ model at N (over the seeds both runs have), queries
#           to m ≥ 0.9 and the seeds reaching it, by the particles and by the exact m at N; for
#           a model with several cells the exact m at N of the posterior that knows γ on the
#           same answers (exact.csv's m_known) and its paired difference to the model's.
#   exact:  per method, learner and checked iteration: the particles' m, the exact m, their
#           paired difference (the particles' bias) and the smallest effective sample size.
import csv, sys, math, collections, os

mode, dirs = sys.argv[1], sys.argv[2:5]
more_curves = sys.argv[5] if len(sys.argv) > 5 else None
LABELS = ["γ model", "oracle (γ = 0.99 known)", "γ model, {M} particles"]


def load_curves(path):
    curves = collections.defaultdict(dict)
    for r in csv.DictReader(open(path)):
        curves[(r["method"], int(r["seed"]))][int(r["iteration"])] = float(r["m"])
    return curves


def load(d):
    curves = load_curves(os.path.join(d, "curves.csv"))
    exact = collections.defaultdict(dict)
    for r in csv.DictReader(open(os.path.join(d, "exact.csv"))):
        known = float(r["m_known"]) if r.get("m_known") else None
        exact[(r["method"], int(r["seed"]))][int(r["iteration"])] = (float(r["m_exact"]), float(r["ess"]), known)
    head = open(os.path.join(d, "summary.md")).readline()
    return curves, exact, head


def ms(v):
    n = len(v)
    m = sum(v) / n
    se = math.sqrt(sum((x - m) ** 2 for x in v) / (n - 1) / n) if n > 1 else 0.0
    return m, se


def pm(v, digits=3):
    m, se = ms(v)
    return f"{m:.{digits}f} ± {se:.{digits}f}"


def verdict(v, up="higher", down="lower", digits=3):
    m, se = ms(v)
    s = f"{m:+.{digits}f} ± {se:.{digits}f}"
    if abs(m) <= 2 * se:
        return s + " (within noise)"
    return s + (f" ({up})" if m > 0 else f" ({down})")


runs = [load(d) for d in dirs]
if more_curves:
    c9 = load_curves(more_curves)
    for key, c in runs[0][0].items():
        if c9.get(key) != c:
            sys.exit(f"misspec-limit-table.py: {more_curves} differs from {dirs[0]} at {key}")
    runs[0] = (c9, runs[0][1], runs[0][2])


def has_exact(run, meth, s):
    return (meth, s) in run[1]
particles = runs[2][2].split("(")[1].split(" grid particles")[0] if "grid particles" in runs[2][2] else "more"
labels = [LABELS[0], LABELS[1], LABELS[2].format(M=particles)]
N = max(i for c in runs[0][0].values() for i in c)
H = N // 2
METHODS = ["whole", "every", "selective"]


def seeds(run, meth):
    return sorted(s for (m, s) in run[0] if m == meth)


def queries(c):
    it = [i for i in sorted(c) if c[i] >= 0.9]
    return it[0] if it else max(c) + 1


if mode == "paired":
    print(f"| method | learner | seeds | m@{H} | m@{N} | m@{N} − γ model (paired) | exact m@{H} | exact m@{N} "
          f"| exact m@{N} − γ model (paired) | γ known, same answers: exact m@{N} (− exact m@{N}, paired) "
          f"| queries to m≥0.9 | seeds reaching m≥0.9 (particles) | seeds with exact m@{N} ≥ 0.9 |")
    print("|---" * 13 + "|")
    for meth in METHODS:
        for k, run in enumerate(runs):
            ss = seeds(run, meth)
            c, e = run[0], run[1]
            m_h = [c[(meth, s)][H] for s in ss]
            m_n = [c[(meth, s)][N] for s in ss]
            es = [s for s in ss if has_exact(run, meth, s)]
            has_h = all(H in e[(meth, s)] for s in es)
            e_h = [e[(meth, s)][H][0] for s in es] if has_h else None
            e_n = [e[(meth, s)][N][0] for s in es]
            q = [queries(c[(meth, s)]) for s in ss]
            kn = [e[(meth, s)][N][2] for s in es]
            if kn and all(x is not None for x in kn):
                kc = f"{pm(kn)} ({verdict([a - b for a, b in zip(kn, e_n)], digits=4)})"
            else:
                kc = "—"
            reach = sum(1 for s in ss if any(v >= 0.9 for v in c[(meth, s)].values()))
            reach_e = sum(1 for x in e_n if x >= 0.9)
            if k == 0:
                d, de = "—", "—"
            else:
                ref = runs[0]
                d = verdict([c[(meth, s)][N] - ref[0][(meth, s)][N] for s in ss])
                both = [s for s in es if has_exact(ref, meth, s)]
                de = verdict([e[(meth, s)][N][0] - ref[1][(meth, s)][N][0] for s in both])
                de += f" ({len(both)} seeds)" 
            print(f"| {meth} | {labels[k]} | {ss[0]}–{ss[-1]} (exact: {es[0]}–{es[-1]}) | {pm(m_h)} | {pm(m_n)} | {d} | "
                  f"{pm(e_h) if e_h else '—'} | {pm(e_n)} | {de} | {kc} | {pm(q, 1)} | {reach} of {len(ss)} | "
                  f"{reach_e} of {len(es)} |")
elif mode == "exact":
    print("| method | learner | queries | particles' m | exact m (importance sampling) "
          "| particles − exact (paired) | smallest ESS |")
    print("|---" * 7 + "|")
    for meth in METHODS:
        for k, run in enumerate(runs):
            ss = [s for s in seeds(run, meth) if has_exact(run, meth, s)]
            c, e = run[0], run[1]
            its = sorted({i for s in ss for i in e[(meth, s)]} & {H, N})
            for i in its:
                p = [c[(meth, s)][i] for s in ss]
                x = [e[(meth, s)][i][0] for s in ss]
                ess = min(e[(meth, s)][i][1] for s in ss)
                print(f"| {meth} | {labels[k]} | {i} | {pm(p)} | {pm(x)} | "
                      f"{verdict([a - b for a, b in zip(p, x)], 'high', 'low')} | {ess:.0f} |")
else:
    sys.exit(f"misspec-limit-table.py: unknown mode '{mode}' (paired, exact)")
