#!/usr/bin/env python3
"""How well can the randomized physics be estimated from the encoder's K-step history window,
given as many distinct physics draws as one likes? Fits offline on the pairs that
`vms analyze physics --config FILE --dump DIR` writes, held out by episode (every fifth
episode), and prints per physics field the relative MSE mse(estimate) / mse(constant) — the
figure the learner logs for its online encoder E (`encoder_<field>_relative_mse`; the constant
is the held-out set's own mean) — for ridge regression and for an MLP (2 × 256, ELU, Adam).

Usage: docs/encoder/fit.py DIR [--epochs N] [--threads N]   (needs numpy and torch)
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


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--epochs", type=int, default=60)
    ap.add_argument("--threads", type=int, default=1)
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

    # An MLP, far larger than E, trained to convergence on every draw at once.
    xt, yt = torch.tensor(xtr, dtype=torch.float32), torch.tensor(ytr, dtype=torch.float32)
    xv = torch.tensor(xte, dtype=torch.float32)
    net = torch.nn.Sequential(torch.nn.Linear(x.shape[1], 256), torch.nn.ELU(),
                              torch.nn.Linear(256, 256), torch.nn.ELU(),
                              torch.nn.Linear(256, y.shape[1]))
    opt = torch.optim.Adam(net.parameters(), lr=1e-3, weight_decay=1e-5)
    curve = []
    for epoch in range(a.epochs):
        perm = torch.randperm(len(xt))
        for i in range(0, len(xt), 256):
            idx = perm[i:i + 256]
            loss = ((net(xt[idx]) - yt[idx]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        if (epoch + 1) % 10 == 0 or epoch + 1 == a.epochs:
            with torch.no_grad():
                r = relative(net(xv).numpy(), yte)
            curve.append({"epoch": epoch + 1, **r})
    report["mlp"] = curve[-1]
    report["mlp_curve"] = curve
    if a.json:
        print(json.dumps(report, indent=2))
        return
    print(f"{report['rows']} windows; {report['train_episodes']} train / "
          f"{report['test_episodes']} held-out episodes (physics draws)")
    print(f"{'estimator':<22}" + "".join(f"{n:>20}" for n in COLUMNS))
    rows = [(f"ridge (λ = {report['ridge']['lambda']:g})", report["ridge"])]
    rows += [(f"MLP, epoch {c['epoch']}", c) for c in curve]
    for label, r in rows:
        print(f"{label:<22}" + "".join(f"{r[n]:>20.3f}" for n in COLUMNS))


if __name__ == "__main__":
    main()
