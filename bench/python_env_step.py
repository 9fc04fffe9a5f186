#!/usr/bin/env python3
"""The Python boundary's cost: the same N envs (default 128; `EnvConfig::default()` over every
built-in motion, uniform random actions in [-0.1, 0.1], T threads, default 1) stepped in
alternating blocks of B steps from Rust (`Env.step_in_rust`: actions made in Rust, the actor and
critic batches built after each step as `vms bench sim` does, no Python in between), through
the raw binding (`vms._native.Env.step`: a numpy action array in, the numpy outputs out) and
through the gymnasium wrapper (`vms.TrackingEnv.step`: plus the infos dict and the episode
statistics). Alternating blocks of ~0.1 s cancel the machine's drift, which moves a 5-second
`vms bench sim` by ±20 % on a shared 2-vCPU machine. Prints env steps per second of each and
the boundary's share of the env step.

    python3 bench/python_env_step.py [--envs 128] [--threads 1] [--blocks 40] [--steps 10]
"""

import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np

BUILTINS = [
    "stand", "squat", "arm_wave", "arm_swing", "torso_twist", "weight_shift",
    "march_in_place", "walk_forward", "turn_in_place", "kick",
]


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--envs", type=int, default=128)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--blocks", type=int, default=40, help="blocks of each kind")
    p.add_argument("--steps", type=int, default=10, help="steps per block")
    a = p.parse_args()

    import vms

    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
        f.write(f"num_envs = {a.envs}\nmotions = {json.dumps(['builtin:' + b for b in BUILTINS])}\n")
        cfg = f.name
    env = vms.TrackingEnv(config=cfg, num_envs=a.envs, threads=a.threads, seed=1)
    os.unlink(cfg)
    raw = env._env
    env.reset(seed=1)
    rng = np.random.default_rng(0)

    def actions():
        return (rng.random((a.envs, 23), dtype=np.float32) - 0.5) * 0.2

    def block(step):
        t0 = time.perf_counter()
        for _ in range(a.steps):
            step(actions())
        return time.perf_counter() - t0

    for _ in range(3):  # warm-up
        raw.step_in_rust(a.steps, 7), block(raw.step), block(env.step)
    t = {"rust": 0.0, "raw": 0.0, "gym": 0.0}
    for k in range(a.blocks):
        t["rust"] += raw.step_in_rust(a.steps, 7 + k)
        t["raw"] += block(raw.step)
        t["gym"] += block(env.step)
    n = a.blocks * a.steps * a.envs
    r = {k: n / v for k, v in t.items()}
    print(
        f"{a.envs} envs, {a.threads} thread(s), {a.blocks} alternating blocks of {a.steps} steps each:\n"
        f"  from Rust (Env.step_in_rust)        {r['rust']:9,.0f} env steps/s\n"
        f"  raw binding (vms._native.Env.step)  {r['raw']:9,.0f} env steps/s  boundary {100 * (t['raw'] / t['rust'] - 1):+.1f} %\n"
        f"  gymnasium (vms.TrackingEnv.step)    {r['gym']:9,.0f} env steps/s  boundary {100 * (t['gym'] / t['rust'] - 1):+.1f} %"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
