#!/usr/bin/env python3
"""scipy L-BFGS-B baseline for query synthesis (consim_core::query::synthesis), the way the
thesis' anchors (Sadigh et al., Biyik et al.) do it: numpy objective, scipy's L-BFGS-B with
finite-difference gradients (jac=None: n + 1 = 21 calls per gradient for 20 controls),
scipy's defaults otherwise, three random starts.

Same workload as core/benches/synthesis.rs, kept small and faithful:
  * overtaking scenario: ego starts at (0, 0), heading 0, 12.4 m/s; the NPC drives its lane
    (y = 0) at a constant 8 m/s from x = 30 m (its free-road IDM with desired speed = speed;
    the ego never leads it in this straight two-lane road approximation, which is infinite
    in x: borders y = -2 and y = 6, lane centres y = 0 and 4);
  * kinematic bicycle of consim_core::sim::vehicle (L = 5 m, dt = 0.1 s, |delta| <= pi/4,
    |a| <= 5 m/s^2, 0 <= v <= 40 m/s), explicit Euler in the same update order;
  * features of section 6.2 with the library's defaults: border sum_b exp(-d_b^2) (off the
    road the nearest border counts 1), lane exp(-d^2/2), speed ((v - 15)/15)^2, heading
    cos(theta), collision exp(-(dl^2/9 + dw^2/1.44)/2) in the ego frame; features of the
    states after each step;
  * K = 5 piecewise-constant (delta, a) intervals per trajectory over H = 148 steps, start
    fixed: 20 variables; objective = information gain of psi = Phi_A - Phi_B over M prior
    samples (uniform in the unit ball), beta = 1, maximised (minimise the negative).

Prints the time per query for M = 100 and 1000, one start and three starts: one query of
three starts per M (the one-start time is the mean of its three runs); each start is bounded
by L-BFGS-B's default maxfun = 15000 calls, so a run takes one to a few minutes (measured
4.3 min at load 4 on the shared 2-core machine; scripts/bench-synthesis.sh relies on this
bound), and one
machine-readable line per M, `scipy M=<m> one_start_s=<..> three_starts_s=<..> objective=<..>
evaluations=<..>`. The script makes its own virtual environment under
<repo>/target/scipy-venv (pip install numpy scipy) and re-runs itself there.
Usage: python3 core/benches/scipy_synthesis_baseline.py [H]
"""

import os
import pathlib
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
    import numpy as np
    from scipy.optimize import minimize

    H = int(sys.argv[1]) if len(sys.argv) > 1 else 148
    K, DT, L = 5, 0.1, 5.0
    MAX_STEER, MAX_ACC, V_MAX = np.pi / 4, 5.0, 40.0
    BORDERS, LANES, V_LIM = np.array([-2.0, 6.0]), np.array([0.0, 4.0]), 15.0
    start = np.array([0.0, 0.0, 0.0, 12.4])
    t = np.arange(1, H + 1)
    npc = np.stack([30.0 + 8.0 * DT * t, np.zeros(H)], axis=1)
    interval = (np.arange(H) * K) // H

    def rollout(u):
        u = u.reshape(K, 2)[interval]
        x, y, th, v = start
        out = np.empty((H, 4))
        for i in range(H):
            d = np.clip(u[i, 0], -MAX_STEER, MAX_STEER)
            a = np.clip(u[i, 1], -MAX_ACC, MAX_ACC)
            beta = np.arctan(0.5 * np.tan(d))
            x, y, th, v = (x + v * np.cos(th + beta) * DT, y + v * np.sin(th + beta) * DT,
                           th + v * np.sin(beta) / (L / 2) * DT,
                           min(max(v + a * DT, 0.0), V_MAX))
            out[i] = (x, y, th, v)
        return out

    def features(s):
        y = s[:, 1]
        db = y[:, None] - BORDERS[None, :]
        border = np.exp(-db ** 2).sum(axis=1)
        off = (y < BORDERS[0]) | (y > BORDERS[1])
        # Off the road the nearest border counts 1, the other its Gaussian.
        far = np.where(np.abs(db[:, 0]) > np.abs(db[:, 1]), db[:, 0], db[:, 1])
        border = np.where(off, 1.0 + np.exp(-far ** 2), border)
        lane = np.exp(-0.5 * np.min(np.abs(y[:, None] - LANES[None, :]), axis=1) ** 2)
        speed = ((s[:, 3] - V_LIM) / V_LIM) ** 2
        heading = np.cos(s[:, 2])
        dx, dy = npc[:, 0] - s[:, 0], npc[:, 1] - s[:, 1]
        c, sn = np.cos(s[:, 2]), np.sin(s[:, 2])
        dl, dw = dx * c + dy * sn, -dx * sn + dy * c
        coll = np.exp(-0.5 * (dl ** 2 / 9.0 + dw ** 2 / 1.44))
        return np.stack([border, lane, speed, heading, coll], axis=1).sum(axis=0)

    def h2(p):
        p = np.clip(p, 1e-12, 1 - 1e-12)
        return -(p * np.log(p) + (1 - p) * np.log(1 - p))

    def make_objective(w):
        def neg_ig(x):
            psi = features(rollout(x[:2 * K])) - features(rollout(x[2 * K:]))
            p = 1.0 / (1.0 + np.exp(-(w @ psi)))
            return -(h2(p.mean()) - h2(p).mean())
        return neg_ig

    rng = np.random.default_rng(0)
    lo = np.tile([-MAX_STEER, -MAX_ACC], 2 * K)
    hi = -lo
    bounds = list(zip(lo, hi))
    print(f"scipy L-BFGS-B, finite-difference gradients, K={K}, H={H}, 20 variables")
    for m in (100, 1000):
        w = rng.normal(size=(m, 5))
        w *= (rng.uniform(size=(m, 1)) ** (1 / 5)) / np.linalg.norm(w, axis=1, keepdims=True)
        f = make_objective(w)
        times, values, nfev = [], [], []
        for _ in range(3):
            x0 = rng.uniform(lo, hi)
            t0 = time.perf_counter()
            r = minimize(f, x0, method="L-BFGS-B", bounds=bounds)
            times.append(time.perf_counter() - t0)
            values.append(-r.fun)
            nfev.append(r.nfev)
        print(f"M={m}: one start {np.mean(times):.2f} s (mean of 3), three starts "
              f"{sum(times):.2f} s; best IG {max(values):.4f} nats; evaluations {nfev}")
        print(f"scipy M={m} one_start_s={np.mean(times):.4f} three_starts_s={sum(times):.4f} "
              f"objective={max(values):.5f} evaluations={sum(nfev)}", flush=True)


if __name__ == "__main__":
    ensure_venv()
    main()
