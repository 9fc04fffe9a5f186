"""PyTorch side of `vms bench learner`: the same networks and the same PPO update.

Mirrors vms-policy / vms-learner exactly: OMoE actor (M = 4 experts 800→512→256 with ELU after
every layer, router 800→128→4 with softmax, Gram–Schmidt with normalization after projection
(ε = 1e-8), head 256→128→23), soft MoE (no Gram–Schmidt), the MLP ablation sized to the same
parameter count (hidden [w, w/2, w/4]), critic 851→512→256→128→1, state-independent log σ;
clipped surrogate, clipped value loss, entropy bonus, two Adam optimizers (actor / critic) with
separate global-norm clipping. Data are random, as in the Rust benchmark.

    pip install torch numpy
    python bench/ppo_update_torch.py --arch omoe [--threads 2] [--envs 4096 --steps 24 ...] [--bf16] [--json]

--bf16 runs the actor's and the critic's forward passes under CPU bf16 autocast (the backward
follows them), PyTorch's mixed-precision mode; fp32 otherwise.
"""
import argparse
import json
import math
import time

import torch
from torch import nn


def mlp(dims, activate_last):
    layers = []
    for i in range(len(dims) - 1):
        layers.append(nn.Linear(dims[i], dims[i + 1]))
        if i + 2 < len(dims) or activate_last:
            layers.append(nn.ELU())
    return nn.Sequential(*layers)


def param_count(dims):
    return sum(dims[i] * dims[i + 1] + dims[i + 1] for i in range(len(dims) - 1))


def gram_schmidt(u, eps=1e-8):
    basis = []
    for i in range(u.shape[1]):
        ui = u[:, i : i + 1]
        vi = ui
        for vj in basis:
            vi = vi - vj * (vj * ui).sum(-1, keepdim=True)
        basis.append(vi / torch.sqrt((vi * vi).sum(-1, keepdim=True) + eps))
    return torch.cat(basis, 1)


class Mixture(nn.Module):
    def __init__(self, inp, out, orthogonal, m=4, hidden=512, d=256, router=128, head=128):
        super().__init__()
        self.experts = nn.ModuleList([mlp([inp, hidden, d], True) for _ in range(m)])
        self.router = mlp([inp, router, m], False)
        self.head = mlp([d, head, out], False)
        self.orthogonal = orthogonal

    def forward(self, x):
        u = torch.stack([e(x) for e in self.experts], 1)
        v = gram_schmidt(u) if self.orthogonal else u
        alpha = torch.softmax(self.router(x), -1).unsqueeze(2)
        return self.head((v * alpha).sum(1))


def mlp_dims(inp, out, target):
    best = None
    for w in range(4, 8192, 4):
        dims = [inp, w, max(w // 2, 1), max(w // 4, 1), out]
        diff = abs(param_count(dims) - target)
        if best is None or diff < best[0]:
            best = (diff, dims)
    return best[1]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--arch", default="omoe", choices=["omoe", "moe", "mlp"])
    p.add_argument("--envs", type=int, default=4096)
    p.add_argument("--steps", type=int, default=24)
    p.add_argument("--epochs", type=int, default=5)
    p.add_argument("--minibatch", type=int, default=4096)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--json", action="store_true")
    p.add_argument("--bf16", action="store_true", help="bf16 autocast of the forward passes (CPU)")
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(1)
    A, C, ACT = 800, 851, 23
    if a.arch == "mlp":
        target = 4 * param_count([A, 512, 256]) + param_count([A, 128, 4]) + param_count([256, 128, ACT])
        actor = mlp(mlp_dims(A, ACT, target), False)
    else:
        actor = Mixture(A, ACT, a.arch == "omoe")
    critic = mlp([C, 512, 256, 128, 1], False)
    log_std = nn.Parameter(torch.zeros(ACT))
    actor_params = list(actor.parameters()) + [log_std]
    opt_a = torch.optim.Adam(actor_params, lr=1e-3)
    opt_c = torch.optim.Adam(critic.parameters(), lr=1e-3)
    n = a.envs * a.steps
    obs, cobs = torch.randn(n, A), torch.randn(n, C)
    actions, mu_old = torch.randn(n, ACT), torch.randn(n, ACT)
    sigma_old = torch.ones(n, ACT)
    old_lp, adv, ret, old_v = torch.randn(n), torch.randn(n), torch.randn(n), torch.randn(n)
    clip, steps = 0.2, 0
    t0 = time.perf_counter()
    for _ in range(a.epochs):
        perm = torch.randperm(n)
        for k in range(n // a.minibatch):
            idx = perm[k * a.minibatch : (k + 1) * a.minibatch]
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=a.bf16):
                mean = actor(obs[idx]).float()
                v = critic(cobs[idx]).squeeze(1).float()
            ls = log_std.clamp(-5.0, 2.0)
            sigma = ls.exp()
            with torch.no_grad():  # KL of the behaviour policy (the adaptive schedule's input)
                kl = (torch.log(sigma / sigma_old[idx]) + (sigma_old[idx] ** 2 + (mu_old[idx] - mean) ** 2) / (2 * sigma**2) - 0.5).sum(1).mean()
            z = (actions[idx] - mean) / sigma
            lp = -0.5 * (z * z).sum(1) - ls.sum() - 0.5 * ACT * math.log(2 * math.pi)
            ratio = torch.exp(lp - old_lp[idx])
            surr = -torch.min(ratio * adv[idx], ratio.clamp(1 - clip, 1 + clip) * adv[idx]).mean()
            vc = old_v[idx] + (v - old_v[idx]).clamp(-clip, clip)
            vloss = torch.max((v - ret[idx]) ** 2, (vc - ret[idx]) ** 2).mean()
            ent = ls.sum() + 0.5 * ACT * math.log(2 * math.pi * math.e)
            loss = surr + vloss - 0.005 * ent
            opt_a.zero_grad()
            opt_c.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(actor_params, 1.0)
            nn.utils.clip_grad_norm_(critic.parameters(), 1.0)
            opt_a.step()
            opt_c.step()
            steps += 1
            _ = kl.item()
    secs = time.perf_counter() - t0
    params = sum(x.numel() for x in actor_params) + sum(x.numel() for x in critic.parameters())
    out = {
        "framework": f"torch {torch.__version__}" + (" bf16 autocast" if a.bf16 else " fp32"),
        "arch": a.arch,
        "parameters": params,
        "batch_transitions": n,
        "epochs": a.epochs,
        "minibatch": a.minibatch,
        "gradient_steps": steps,
        "threads": torch.get_num_threads(),
        "update_s": secs,
        "transitions_per_s": n / secs,
        "minibatch_steps_per_s": steps / secs,
    }
    if a.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{a.arch:>5} (torch): {params} parameters, {n} transitions in {secs:.2f} s: {n / secs:.0f} transitions/s")


if __name__ == "__main__":
    main()
