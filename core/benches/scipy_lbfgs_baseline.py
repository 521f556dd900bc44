#!/usr/bin/env python3
"""scipy L-BFGS-B baseline for the Rust projected L-BFGS (consim_core::optim::Lbfgs).

Runs scipy.optimize's L-BFGS-B on the chained Rosenbrock-20
    f(x) = sum_{i<19} 100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2
from the standard start (-1.2, 1, -1.2, 1, ...), with scipy's defaults (m = 10,
pgtol = 1e-5, factr = 1e7, maxfun = 15000):
  * with finite-difference gradients (jac=None: 2-point differences, n + 1 = 21 calls per
    gradient) -- what the thesis' anchors (Sadigh, Biyik) do;
  * with the analytic gradient (jac=True), for reference.
Then it runs the Rust example `lbfgs_timing` (same problem, same start, pgtol 1e-5, m = 10)
in the same session and prints the time ratio.

The script makes its own virtual environment under <repo>/target/scipy-venv (pip install
numpy scipy) and re-runs itself there. Usage, from anywhere in the repository:
    python3 core/benches/scipy_lbfgs_baseline.py
"""

import os
import pathlib
import re
import subprocess
import sys
import time

REPO = pathlib.Path(__file__).resolve().parents[2]
VENV = REPO / "target" / "scipy-venv"
VPY = VENV / "bin" / "python"


def ensure_venv():
    if pathlib.Path(sys.prefix).resolve() == VENV.resolve():
        return
    if not VPY.exists():
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
        subprocess.run([str(VPY), "-m", "pip", "install", "-q", "numpy", "scipy"], check=True)
    os.execv(str(VPY), [str(VPY), __file__] + sys.argv[1:])


def main():
    ensure_venv()
    import numpy as np
    import scipy
    from scipy.optimize import minimize

    n = 20
    x0 = np.array([-1.2 if i % 2 == 0 else 1.0 for i in range(n)])

    def rosen(x):
        t = x[1:] - x[:-1] ** 2
        return float(np.sum(100.0 * t * t + (1.0 - x[:-1]) ** 2))

    def rosen_grad(x):
        t = x[1:] - x[:-1] ** 2
        g = np.zeros_like(x)
        g[:-1] = -400.0 * x[:-1] * t - 2.0 * (1.0 - x[:-1])
        g[1:] += 200.0 * t
        return rosen(x), g

    def run(jac, reps):
        times = []
        for _ in range(reps):
            calls = [0]
            if jac:
                def fun(x):
                    calls[0] += 1
                    return rosen_grad(x)
            else:
                def fun(x):
                    calls[0] += 1
                    return rosen(x)
            t = time.perf_counter()
            res = minimize(fun, x0, jac=jac or None, method="L-BFGS-B")
            times.append(time.perf_counter() - t)
        times.sort()
        return res, calls[0], times[len(times) // 2]

    print(f"numpy {np.__version__}, scipy {scipy.__version__}; chained Rosenbrock-{n}, "
          "start (-1.2, 1, ...), L-BFGS-B defaults (m=10, pgtol=1e-5, factr=1e7)")
    rows = {}
    for label, jac, reps in [("scipy fd-gradient", False, 7), ("scipy analytic", True, 21)]:
        res, calls, t = run(jac, reps)
        dev = float(np.max(np.abs(res.x - 1.0)))
        rows[label] = t
        print(f"{label:18s} evaluations={calls:5d} iterations={res.nit:4d} value={res.fun:.3e} "
              f"max_dev={dev:.1e} status={res.status} seconds_per_solve={t:.3e}")

    out = subprocess.run(
        ["cargo", "run", "--release", "-q", "-p", "consim-core", "--example", "lbfgs_timing"],
        cwd=REPO, check=True, capture_output=True, text=True).stdout
    line = [l for l in out.splitlines() if l.startswith("rust ")][-1]
    print(f"{'rust (f32, adjoint)':18s} " + line[len("rust "):])
    t_rust = float(re.search(r"seconds_per_solve=(\S+)", line).group(1))
    for label, t in rows.items():
        print(f"ratio {label} / rust = {t / t_rust:.0f}x")


if __name__ == "__main__":
    main()
