#!/usr/bin/env python3
"""How well can the randomized physics be estimated from the encoder's K-step history window,
given as many distinct physics draws as one likes? Fits offline on the pairs that
`vms analyze physics --config FILE --dump DIR` writes, held out by episode (every fifth
episode), and prints per physics field the relative MSE mse(estimate) / mse(constant) — the
figure the learner logs for its online encoder E (`encoder_<field>_relative_mse`; the constant
is the held-out set's own mean) — for ridge regression, for an MLP (2 × 256, ELU, Adam) and for a net of E's own shape.

Usage: docs/encoder/fit.py DIR [--epochs N] [--history K] [--threads N] [--json]   (numpy, torch)
"""
import argparse
import json

import numpy as np
import torch

FIELDS = [("friction", 0, 1), ("base_mass_offset", 1, 1), ("motor_strength", 2, 23),
          ("default_pos_offset", 25, 23)]
COLUMNS = [n for n, _, _ in FIELDS] + ["motor_strength_mean"]


def relative(pred, y):
    """Per field: mean (pred − y)² / mean (ȳ − y)² over the field's values (ȳ: y's own mean)."""
    const = y.mean(axis=0, keepdims=True)
    out = {}
    for name, at, dim in FIELDS:
        s = slice(at, at + dim)
        c = ((const[:, s] - y[:, s]) ** 2).mean()
        out[name] = float(((pred[:, s] - y[:, s]) ** 2).mean() / c) if c > 0 else float("nan")
    # The mean strength over the 23 joints: one number the whole body's response carries.
    pm, ym = pred[:, 2:25].mean(1), y[:, 2:25].mean(1)
    c = ((ym.mean() - ym) ** 2).mean()
    out["motor_strength_mean"] = float(((pm - ym) ** 2).mean() / c) if c > 0 else float("nan")
    return out


class EShaped(torch.nn.Module):
    """The project's history encoder E (policy/src/encoder.rs) in PyTorch."""

    def __init__(self, k, f, out, c=32, kernel=4, stride=2):
        super().__init__()
        self.k, self.f = k, f
        self.embed = torch.nn.Linear(f, c)
        self.conv = torch.nn.Conv1d(c, c, kernel, stride)
        length = (k - kernel) // stride + 1
        self.out = torch.nn.Linear(c * length, out)

    def forward(self, x):
        e = torch.nn.functional.elu(self.embed(x.view(-1, self.k, self.f)))  # B × K × C
        h = torch.nn.functional.elu(self.conv(e.transpose(1, 2)))  # B × C × L
        return self.out(h.flatten(1))


def train(net, xt, yt, xv, yte, epochs):
    """Adam (1e-3) in minibatches of 256; the held-out figures every 10 epochs."""
    opt = torch.optim.Adam(net.parameters(), lr=1e-3, weight_decay=1e-5)
    curve = []
    for epoch in range(epochs):
        perm = torch.randperm(len(xt))
        for i in range(0, len(xt), 256):
            idx = perm[i:i + 256]
            loss = ((net(xt[idx]) - yt[idx]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        if (epoch + 1) % 10 == 0 or epoch + 1 == epochs:
            with torch.no_grad():
                curve.append({"epoch": epoch + 1, **relative(net(xv).numpy(), yte)})
    return curve


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--epochs", type=int, default=60)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--history", type=int, default=10, help="K, the window's steps (env.history)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    h = np.load(f"{a.dir}/histories.npy").astype(np.float64)
    z = np.load(f"{a.dir}/physics.npy").astype(np.float64)
    ep = np.load(f"{a.dir}/episode.npy")
    test = ep % 5 == 0
    hm, hs = h[~test].mean(0), h[~test].std(0) + 1e-6
    zm, zs = z[~test].mean(0), z[~test].std(0) + 1e-6
    x, y = (h - hm) / hs, (z - zm) / zs
    xtr, ytr, xte, yte = x[~test], y[~test], x[test], y[test]
    report = {"rows": int(len(x)), "train_episodes": int(len(np.unique(ep[~test]))),
              "test_episodes": int(len(np.unique(ep[test])))}

    # Ridge regression in closed form (λ by the held-out figure over a small grid).
    best = None
    for lam in [1e-2, 1e-1, 1.0, 10.0, 100.0]:
        xa = np.hstack([xtr, np.ones((len(xtr), 1))])
        w = np.linalg.solve(xa.T @ xa + lam * np.eye(xa.shape[1]), xa.T @ ytr)
        pred = np.hstack([xte, np.ones((len(xte), 1))]) @ w
        r = relative(pred, yte)
        score = r["friction"] + r["motor_strength"]
        if best is None or score < best[0]:
            best = (score, lam, r)
    report["ridge"] = {"lambda": best[1], **best[2]}

    # An MLP far larger than E, and a net of E's own shape (per-step linear 78 → 32, ELU,
    # Conv1d 32 → 32 of kernel 4 and stride 2 over the K steps, ELU, linear → 48), each
    # trained on every draw at once.
    xt, yt = torch.tensor(xtr, dtype=torch.float32), torch.tensor(ytr, dtype=torch.float32)
    xv = torch.tensor(xte, dtype=torch.float32)
    k = a.history
    f = x.shape[1] // k
    mlp = torch.nn.Sequential(torch.nn.Linear(x.shape[1], 256), torch.nn.ELU(),
                              torch.nn.Linear(256, 256), torch.nn.ELU(),
                              torch.nn.Linear(256, y.shape[1]))
    report["mlp_curve"] = train(mlp, xt, yt, xv, yte, a.epochs)
    report["mlp"] = report["mlp_curve"][-1]
    report["e_shaped_curve"] = train(EShaped(k, f, y.shape[1]), xt, yt, xv, yte, a.epochs)
    report["e_shaped"] = report["e_shaped_curve"][-1]
    if a.json:
        print(json.dumps(report, indent=2))
        return
    print(f"{report['rows']} windows; {report['train_episodes']} train / "
          f"{report['test_episodes']} held-out episodes (physics draws)")
    print(f"{'estimator':<22}" + "".join(f"{n:>20}" for n in COLUMNS))
    rows = [(f"ridge (λ = {report['ridge']['lambda']:g})", report["ridge"])]
    rows += [(f"MLP, epoch {c['epoch']}", c) for c in report["mlp_curve"]]
    rows += [(f"E-shaped, epoch {c['epoch']}", c) for c in report["e_shaped_curve"]]
    for label, r in rows:
        print(f"{label:<22}" + "".join(f"{r[n]:>20.3f}" for n in COLUMNS))


if __name__ == "__main__":
    main()
