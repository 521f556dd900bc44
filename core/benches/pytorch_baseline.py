#!/usr/bin/env python3
"""PyTorch baseline of the libconsim BNN benchmarks (`core/benches/bnn.rs`), same semantics and
sizes, float32, one thread (`torch.set_num_threads(1)`):

- `mlp_only`: the GEMM part alone, 2H forwards of K = 100 rows through the policy 5-200-200-2
  and the dynamics 7-200-200-10 nets (ReLU, fixed dropout masks), H = 148, no autograd.
- `rollout`: the particle rollout (thesis Algorithm 2), K = 100, H = 148, D = 5, U = 2: policy
  with tanh squashing to the action box, input normalisation, dynamics 7-200-200-10 (mean +
  bounded log-std head), fixed per-particle dropout masks (p = 0.1), fixed output noise,
  whitened resampling normals, centred covariance, Cholesky, x = mu + L z. No autograd.
- `train_step`: one `Bnn::train(&ds, 1)` call: refit the input/target normalisation to the
  1000-row data set, draw a batch of 100 rows (with replacement) and per-row dropout masks,
  forward, Gaussian NLL with bounded log-std + dropout weight penalty (lambda/N), backward
  (autograd), one Adam step (lr 1e-3).
- `policy_gradient`: one policy gradient of thesis Algorithm 3 (`core/benches/imitation.rs`):
  the rollout above recorded by autograd, the cost sum_t KL(N(mu_e, S_e) || N(mu_t, S_t)) over
  t = 0..H (the correct Gaussian KL, expert = the no-grad rollout's means + 0.1 and covariances
  x 2), backward into the policy weights, `clip_grad_norm_(1.0)`. No optimiser step.

Usage: python3 core/benches/pytorch_baseline.py [--reps N] [--mode M ...]
Uses `$CONSIM_TORCH_PYTHON` if set (an interpreter with torch), else the current interpreter if it
has torch, else sets up core/benches/.venv with torch from the Python package index on first
use; then re-runs itself there. Prints one line per mode, human-readable, and a line
`BENCH torch_<mode> <wall median> <wall min> <cpu median> <cpu min>` (ms; thread CPU time).
"""
import argparse
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(HERE, ".venv")


def ensure_torch():
    if os.environ.get("CONSIM_IN_VENV"):
        return
    env = dict(os.environ, CONSIM_IN_VENV="1")
    py = os.environ.get("CONSIM_TORCH_PYTHON")
    if py:
        os.execve(py, [py] + sys.argv, env)
    try:
        import torch  # noqa: F401
        return
    except ImportError:
        pass
    py = os.path.join(VENV, "bin", "python")
    if not os.path.exists(py):
        subprocess.check_call([sys.executable, "-m", "venv", VENV])
        subprocess.check_call([py, "-m", "pip", "install", "-q", "torch"])
    os.execve(py, [py] + sys.argv, env)


def timeit(name, f, reps, warm=2):
    for _ in range(warm):
        f()
    wall, cpu = [], []
    for _ in range(reps):
        t0, c0 = time.perf_counter(), time.thread_time()
        f()
        wall.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.thread_time() - c0) * 1e3)
    load = open("/proc/loadavg").read().strip() if os.path.exists("/proc/loadavg") else "?"
    wm, wn, cm, cn = statistics.median(wall), min(wall), statistics.median(cpu), min(cpu)
    print(
        f"torch {name}: wall median {wm:.3f} ms, min {wn:.3f} ms; thread CPU median {cm:.3f} ms, "
        f"min {cn:.3f} ms ({reps} reps; loadavg {load})",
        file=sys.stderr,
    )
    print(f"BENCH torch_{name} {wm:.3f} {wn:.3f} {cm:.3f} {cn:.3f}", flush=True)


def main():
    ensure_torch()
    import torch

    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=9)
    ap.add_argument("--mode", action="append", choices=["mlp_only", "rollout", "train_step", "policy_gradient"])
    args = ap.parse_args()
    modes = args.mode or ["mlp_only", "rollout", "train_step"]

    torch.set_num_threads(1)
    g = torch.Generator().manual_seed(0)
    K, H, D, U, W, P = 100, 148, 5, 2, 200, 0.1
    LS_LO, LS_HI = -10.0, 1.609438
    sp = torch.nn.functional.softplus
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}", file=sys.stderr)

    def layer(n_in, n_out):
        # Input-major weights (n_in x n_out), as in the Rust parameter layout.
        w = torch.randn(n_in, n_out, generator=g) * (2.0 / (n_in + n_out)) ** 0.5 * 2 ** 0.5
        b = torch.empty(n_out).uniform_(-0.1, 0.1, generator=g)
        return [w, b]

    dyn = [layer(D + U, W), layer(W, W), layer(W, 2 * D)]
    pol = [layer(D, W), layer(W, W), layer(W, U)]
    pol = [[w * 0.1, b * 0.1] for w, b in pol]

    def masks(rows):
        return [(torch.rand(rows, W, generator=g) >= P).float() / (1 - P) for _ in range(2)]

    def mlp(layers, ms, x):
        h = x
        for i, (w, b) in enumerate(layers):
            h = torch.addmm(b, h, w)
            if i < len(layers) - 1:
                h = torch.relu(h) * ms[i]
        return h

    def bounded_log_std(s):
        s1 = LS_HI - sp(LS_HI - s)
        return LS_LO + sp(s1 - LS_LO)

    # ---- rollout / mlp_only (no autograd) ----
    dyn_m, pol_m = masks(K), masks(K)
    z_out = torch.randn(H, K, D, generator=g)
    z_x = torch.randn(H + 1, K, D, generator=g)
    for t in range(H + 1):  # whiten each block: sample mean 0, sample covariance I
        zc = z_x[t] - z_x[t].mean(0)
        c = zc.T @ zc / (K - 1)
        lz = torch.linalg.cholesky(c)
        z_x[t] = torch.linalg.solve_triangular(lz, zc.T, upper=False).T
    lo, hi = torch.tensor([-5.0, -0.8]), torch.tensor([5.0, 0.8])
    mid, half = (hi + lo) / 2, (hi - lo) / 2
    in_mean, in_std = torch.zeros(D + U), torch.ones(D + U)
    out_mean, out_std = torch.zeros(D), torch.full((D,), 0.05)  # as bnn.rs
    m0 = torch.tensor([0.0, 0.0, 1.0, 0.0, 0.5])
    s0 = torch.eye(D) * 0.01
    eye = torch.eye(D)

    def cholesky_jittered(c):
        # As linalg::cholesky_jittered: try c, then c + j I for j = 1e-6, 1e-5, ... (6 tries).
        L, info = torch.linalg.cholesky_ex(c)
        j = 1e-6
        for _ in range(6):
            if info.item() == 0:
                return L
            L, info = torch.linalg.cholesky_ex(c + j * eye)
            j *= 10.0
        if info.item() != 0:
            raise RuntimeError(f"covariance not positive definite: {c}")
        return L

    def rollout():
        with torch.no_grad():
            x = m0 + z_x[0] @ cholesky_jittered(s0).T
            means = [m0]
            for t in range(H):
                u = mid + half * torch.tanh(mlp(pol, pol_m, x))
                inp = (torch.cat([x, u], 1) - in_mean) / in_std
                raw = mlp(dyn, dyn_m, inp)
                ls = bounded_log_std(raw[:, D:])
                y = x + out_mean + out_std * (raw[:, :D] + torch.exp(ls) * z_out[t])
                mu = y.mean(0)
                yc = y - mu
                cov = yc.T @ yc / (K - 1)
                L = cholesky_jittered(cov)
                x = mu + z_x[t + 1] @ L.T
                means.append(mu)
            return torch.stack(means)

    xd = torch.randn(K, D + U, generator=g)
    xp = torch.randn(K, D, generator=g)

    def mlp_only():
        with torch.no_grad():
            for _ in range(H):
                mlp(pol, pol_m, xp)
                mlp(dyn, dyn_m, xd)

    # ---- train_step (autograd + Adam), the data set of bnn.rs::filled_dataset ----
    N, B, LAMBDA, LR = 1000, 100, 1.0, 1e-3
    xs = torch.randn(N, D, generator=g)
    us = torch.randn(N, U, generator=g)
    dx = torch.stack(
        [0.1 * xs[:, 4], 0.1 * xs[:, 2], torch.zeros(N), torch.zeros(N), 0.1 * us[:, 0]], 1
    )
    data = torch.cat([xs, us, dx], 1)  # rows [x, u, delta x]
    params = [t.clone().requires_grad_(True) for wb in dyn for t in wb]
    opt = torch.optim.Adam(params, lr=LR, betas=(0.9, 0.999), eps=1e-8)
    keep = [1.0, 1.0 - P, 1.0 - P]

    def train_step():
        with torch.no_grad():
            m = data.mean(0)
            s = ((data - m) ** 2).mean(0).sqrt().clamp_min(1e-6)
            idx = torch.randint(0, N, (B,), generator=g)
            rows = (data[idx] - m) / s
            xb, yb = rows[:, : D + U], rows[:, D + U :]
            mb = masks(B)
        layers = [params[0:2], params[2:4], params[4:6]]
        out = mlp(layers, mb, xb)
        ls = bounded_log_std(out[:, D:])
        z = (yb - out[:, :D]) * torch.exp(-ls)
        nll = (0.5 * z * z + ls + 0.9189385).sum() / B
        pen = sum(0.5 * k * (w * w).sum() + 0.5 * (b * b).sum() for k, (w, b) in zip(keep, layers))
        loss = nll + LAMBDA / N * pen
        opt.zero_grad(set_to_none=False)
        loss.backward()
        opt.step()
        return loss.item()

    # ---- policy_gradient (autograd through the rollout) ----
    pol_params = [t.clone().requires_grad_(True) for wb in pol for t in wb]
    pol_layers = [pol_params[0:2], pol_params[2:4], pol_params[4:6]]

    def taped_rollout():
        x = m0 + z_x[0] @ cholesky_jittered(s0).T
        means, covs = [m0], [s0]
        for t in range(H):
            u = mid + half * torch.tanh(mlp(pol_layers, pol_m, x))
            inp = (torch.cat([x, u], 1) - in_mean) / in_std
            raw = mlp(dyn, dyn_m, inp)
            ls = bounded_log_std(raw[:, D:])
            y = x + out_mean + out_std * (raw[:, :D] + torch.exp(ls) * z_out[t])
            mu = y.mean(0)
            yc = y - mu
            cov = yc.T @ yc / (K - 1)
            L = torch.linalg.cholesky(cov)
            x = mu + z_x[t + 1] @ L.T
            means.append(mu)
            covs.append(cov)
        return torch.stack(means), torch.stack(covs)

    with torch.no_grad():
        em, ec = taped_rollout()
        em, ec = em + 0.1, ec * 2.0
        ld_e = torch.logdet(ec)

    def policy_gradient():
        for p_ in pol_params:
            p_.grad = None
        mu, cov = taped_rollout()
        L = torch.linalg.cholesky(cov)
        dl = (mu - em).unsqueeze(-1)
        tr = torch.cholesky_solve(ec, L).diagonal(dim1=-2, dim2=-1).sum(-1)
        maha = (dl * torch.cholesky_solve(dl, L)).sum((-2, -1))
        ld = 2.0 * torch.log(L.diagonal(dim1=-2, dim2=-1)).sum(-1)
        j = (0.5 * (tr + maha - D + ld - ld_e)).sum()
        j.backward()
        torch.nn.utils.clip_grad_norm_(pol_params, 1.0)
        return j.item()

    fns = {
        "mlp_only": (mlp_only, 10),
        "rollout": (rollout, args.reps),
        "train_step": (train_step, 30),
        "policy_gradient": (policy_gradient, args.reps),
    }
    for mode in modes:
        f, reps = fns[mode]
        timeit(mode, f, max(reps, args.reps))


if __name__ == "__main__":
    main()
