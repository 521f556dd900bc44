#!/usr/bin/env python3
"""PyTorch baseline of the libconsim particle rollout (thesis Algorithm 2), same semantics and
sizes as `core/benches/bnn.rs`: K = 100 particles, H = 148 steps, D = 5, U = 2, dynamics
7-200-200-10 (mean + bounded log-std), policy 5-200-200-2 with tanh squashing, ReLU, fixed
per-particle dropout masks (p = 0.1), fixed output noise, whitened resampling normals,
centred covariance, Cholesky, x = mu + L z. float32, one thread, no autograd.

Usage: python3 core/benches/pytorch_baseline.py [RUST_MS]
Sets up core/benches/.venv with torch from the Python package index on first use, then re-runs
itself inside it. Prints median and minimum over 9 repetitions (after 2 warm-ups) and, if the
Rust time in ms is given, the ratio torch / rust.
"""
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(HERE, ".venv")


def ensure_torch():
    try:
        import torch  # noqa: F401
        return
    except ImportError:
        pass
    py = os.path.join(VENV, "bin", "python")
    if os.environ.get("CONSIM_IN_VENV"):
        sys.exit("torch missing inside the venv")
    if not os.path.exists(py):
        subprocess.check_call([sys.executable, "-m", "venv", VENV])
        subprocess.check_call([py, "-m", "pip", "install", "-q", "torch"])
    env = dict(os.environ, CONSIM_IN_VENV="1")
    os.execve(py, [py] + sys.argv, env)


def main():
    ensure_torch()
    import torch

    torch.set_num_threads(1)
    torch.set_grad_enabled(False)
    g = torch.Generator().manual_seed(0)
    K, H, D, U, W, P = 100, 148, 5, 2, 200, 0.1

    def layer(n_in, n_out):
        w = torch.randn(n_in, n_out, generator=g) * (2.0 / (n_in + n_out)) ** 0.5 * 2 ** 0.5
        b = torch.empty(n_out).uniform_(-0.1, 0.1, generator=g)
        return w, b

    dyn = [layer(D + U, W), layer(W, W), layer(W, 2 * D)]
    pol = [layer(D, W), layer(W, W), layer(W, U)]
    for i, (w, b) in enumerate(pol):
        pol[i] = (w * 0.1, b * 0.1)

    def masks():
        return [(torch.rand(K, W, generator=g) >= P).float() / (1 - P) for _ in range(2)]

    dyn_m, pol_m = masks(), masks()
    z_out = torch.randn(H, K, D, generator=g)
    z_x = torch.randn(H + 1, K, D, generator=g)
    for t in range(H + 1):  # whiten each block: sample mean 0, sample covariance I
        zc = z_x[t] - z_x[t].mean(0)
        c = zc.T @ zc / (K - 1)
        lz = torch.linalg.cholesky(c)
        z_x[t] = torch.linalg.solve_triangular(lz, zc.T, upper=False).T
    lo, hi = torch.tensor([-5.0, -0.8]), torch.tensor([5.0, 0.8])
    mid, half = (hi + lo) / 2, (hi - lo) / 2
    ls_lo, ls_hi = -10.0, 1.609438
    m0 = torch.tensor([0.0, 0.0, 1.0, 0.0, 0.5])
    s0 = torch.eye(D) * 0.01
    sp = torch.nn.functional.softplus

    def mlp(layers, ms, x):
        h = x
        for i, (w, b) in enumerate(layers):
            h = torch.addmm(b, h, w)
            if i < len(layers) - 1:
                h = torch.relu(h) * ms[i]
        return h

    def rollout():
        x = m0 + z_x[0] @ torch.linalg.cholesky(s0).T
        means = [m0]
        for t in range(H):
            u = mid + half * torch.tanh(mlp(pol, pol_m, x))
            raw = mlp(dyn, dyn_m, torch.cat([x, u], 1))
            s1 = ls_hi - sp(ls_hi - raw[:, D:])
            ls = ls_lo + sp(s1 - ls_lo)
            y = x + raw[:, :D] + torch.exp(ls) * z_out[t]
            mu = y.mean(0)
            yc = y - mu
            cov = yc.T @ yc / (K - 1)
            L = torch.linalg.cholesky(cov + 1e-6 * torch.eye(D))
            x = mu + z_x[t + 1] @ L.T
            means.append(mu)
        return torch.stack(means)

    for _ in range(2):
        rollout()
    times = []
    for _ in range(9):
        t0 = time.perf_counter()
        rollout()
        times.append((time.perf_counter() - t0) * 1e3)
    med, mn = statistics.median(times), min(times)
    print(f"torch {torch.__version__} fwd_nograd K={K} H={H}: median {med:.1f} ms, min {mn:.1f} ms")
    if len(sys.argv) > 1:
        rust = float(sys.argv[1])
        print(f"ratio torch/rust: median {med / rust:.2f}x, min {mn / rust:.2f}x")


if __name__ == "__main__":
    main()
