#!/usr/bin/env python3
# The paired summing-vs-grid table of docs/results.md "A misspecified user" from runs of the
# experiment runner (same seeds and settings, --model summing and --model grid|grid-gamma|...).
# Usage: scripts/misspec-table.py SUMMING/curves.csv GRID/curves.csv [GRID2/curves.csv ...]
# (several grid runs, e.g. one per scenario, against one summing run holding all of them; a
# scenario column is printed when the grid runs cover more than one scenario; pairs by seed,
# over the grid runs' seeds).
#        scripts/misspec-table.py --labels A,B FIRST/curves.csv SECOND/curves.csv ...: the same
# table with the two columns named A and B instead of "summing" and "grid" (e.g. two grid
# runs that differ in how they choose their queries, `--model-queries summing|grid`).
#        scripts/misspec-table.py --full ...: also the first column's queries to m≥0.9, the
# paired difference of the queries, and how many seeds of the second column reach m≥0.9
# within the run (the grid-aware synthesis table of results.sh's `misspec` section).
# FIRST may be several runs joined by '+' (e.g. one per seed count).
import csv, sys, math, collections
args = sys.argv[1:]
LA, LB = "summing", "grid"
FULL = False
while args[:1] in (["--labels"], ["--full"]):
    if args[0] == "--full":
        FULL = True
        args = args[1:]
    else:
        LA, LB = args[1].split(",")
        args = args[2:]
def load(p):
    d = collections.defaultdict(dict)
    for r in csv.DictReader(open(p)):
        d[(r['scenario'], r['user_gamma'], r['method'], r['seed'])][int(r['iteration'])] = (float(r['m']), float(r['alignment']))
    return d
def ms(v):
    n=len(v); m=sum(v)/n
    se = math.sqrt(sum((x-m)**2 for x in v)/(n-1)/n) if n>1 else 0
    return m, se
def pm(v):
    m,se=ms(v); return f"{m:.3f} ± {se:.3f}"
def verdict(v, up="rises", down="falls", digits=3):
    m,se=ms(v)
    s=f"{m:+.{digits}f} ± {se:.{digits}f}"
    if abs(m) <= 2*se: return s+" (within noise)"
    return s+(f" ({up})" if m>0 else f" ({down})")
S={}
for p in args[0].split("+"): S.update(load(p))
G={}
for p in args[1:]: G.update(load(p))
scen = sorted({k[0] for k in G}, key=lambda x: x)
# The run's last iteration N (40 in the tables) and N/2.
N = max(i for c in G.values() for i in c); H = N // 2
many = len(scen) > 1
head = (f"| user γ | method | {LA} m@{H} | {LA} m@{N} | {LA} m@{N} − m@{H} | {LB} m@{H} | {LB} m@{N} "
        f"| {LB} m@{N} − m@{H} | {LB} − {LA} m@{N} (paired) | {LB} alignment@{N} | {LB} queries to m≥0.9 |")
if FULL:
    head += f" {LA} queries to m≥0.9 | {LB} − {LA} queries (paired) | {LB} seeds reaching m≥0.9 |"
print(("| scenario " if many else "") + head)
print("|---" * (11 + many + 3 * FULL) + "|")
def queries(c):
    it=[i for i in sorted(c) if c[i][0]>=0.9]
    return it[0] if it else max(c) + 1
for sc in scen:
  gammas = sorted({k[1] for k in G if k[0]==sc}, key=float)
  for g in gammas:
    for meth in ["whole","every","selective"]:
        seeds = sorted({k[3] for k in G if k[0]==sc and k[1]==g and k[2]==meth}, key=int)
        key = lambda s: (sc,g,meth,s)
        s20=[S[key(s)][H][0] for s in seeds]; s40=[S[key(s)][N][0] for s in seeds]
        g20=[G[key(s)][H][0] for s in seeds]; g40=[G[key(s)][N][0] for s in seeds]
        ga=[G[key(s)][N][1] for s in seeds]
        q=[queries(G[key(s)]) for s in seeds]
        row = (f"| {sc} " if many else "") + f"| {g} | {meth} | {pm(s20)} | {pm(s40)} | {verdict([b-a for a,b in zip(s20,s40)])} | {pm(g20)} | {pm(g40)} | {verdict([b-a for a,b in zip(g20,g40)])} | {verdict([b-a for a,b in zip(s40,g40)],'higher','lower')} | {pm(ga)} | {ms(q)[0]:.1f} ± {ms(q)[1]:.1f} |"
        if FULL:
            qa=[queries(S[key(s)]) for s in seeds]
            reach=sum(1 for s in seeds if any(v[0]>=0.9 for v in G[key(s)].values()))
            row += f" {ms(qa)[0]:.1f} ± {ms(qa)[1]:.1f} | {verdict([b-a for a,b in zip(qa,q)],'more','fewer',1)} | {reach} of {len(seeds)} |"
        print(row)
