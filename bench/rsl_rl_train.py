#!/usr/bin/env python3
"""rsl_rl's PPO (rsl-rl-lib's OnPolicyRunner) trained on a VMS config through the Python
binding: the same env as `vms train --config CONFIG` (vms.TrackingEnv), the same PPO
hyperparameters, an MLP actor of the VMS MLP's widths and the VMS critic's layers
(`vms.rsl_rl.train_cfg`), the curricula advanced as `vms train` does; writes OUT/metrics.csv in
`vms train`'s columns (plus `samples`, `wall_s`) and rsl_rl's checkpoint OUT/model_N.pt.

    python3 bench/rsl_rl_train.py --config docs/levers-real/mlp.toml --out runs/rsl/mlp \\
        --samples 15000000 --threads 1 --seed 1

Needs PyTorch, tensordict and rsl-rl-lib (pip install "./python[rsl_rl]").
"""

import argparse
import json
import math
import os
import sys
import time

import torch


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", required=True, help="a vms train TOML config")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--samples", type=int, help="stop after this many samples (default: the config's runner.iterations)")
    p.add_argument("--iterations", type=int, help="iterations instead of --samples")
    p.add_argument("--threads", type=int, default=1, help="env threads (and torch threads)")
    p.add_argument("--seed", type=int, help="seed (default: the config's runner.seed)")
    p.add_argument("--resume", help="an OUT/model_N.pt of an earlier run: continue it (weights, Adam, normalizers, iteration, sample count), appending to OUT/metrics.csv")
    a = p.parse_args()

    import vms
    from rsl_rl.runners import OnPolicyRunner
    from vms.rsl_rl import RslRlVecEnv, VmsCallback, train_cfg

    torch.set_num_threads(a.threads)
    os.makedirs(a.out, exist_ok=True)
    env = vms.TrackingEnv(config=a.config, threads=a.threads, seed=a.seed)
    cfg = train_cfg(env, seed=a.seed)
    torch.manual_seed(cfg["seed"])
    venv = RslRlVecEnv(env, seed=a.seed)
    per_it = env.num_envs * cfg["num_steps_per_env"]
    if a.iterations:
        its = a.iterations
    elif a.samples:
        its = math.ceil(a.samples / per_it)
    else:
        import tomllib

        its = int(tomllib.loads(env.config_toml)["runner"]["iterations"])
    with open(os.path.join(a.out, "rsl_rl_cfg.json"), "w") as f:
        json.dump(cfg, f, indent=1, default=str)
    runner = OnPolicyRunner(venv, cfg, log_dir=None, device="cpu")
    done = {"samples": 0, "wall_s": 0.0}
    if a.resume:
        done.update(runner.load(a.resume) or {})
        # The envs' episodes restart from the seed; the learner's state goes on.
        if done["samples"]:
            its = max(its - done["samples"] // per_it, 0) if not a.iterations else its
    cb = VmsCallback(venv, os.path.join(a.out, "metrics.csv"), resume=done if a.resume else None)
    runner.iteration_callbacks.append(cb)
    t0 = time.time()
    try:
        runner.learn(its)
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr)
    finally:
        cb.close()
        it = runner.current_learning_iteration
        runner.save(os.path.join(a.out, f"model_{it}.pt"), infos={"samples": cb.samples, "wall_s": cb.wall()})
    dt = time.time() - t0
    print(f"{cb.samples} samples ({cb.samples - done['samples']} in this run) in {dt:.0f} s ({(cb.samples - done['samples']) / max(dt, 1e-9):.0f} samples/s); {a.out}/metrics.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
