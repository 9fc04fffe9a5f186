"""`vms.TrackingEnv` as rsl-rl-lib's `VecEnv` (rsl-rl-lib ≥ 5: TensorDict observation groups),
and the `OnPolicyRunner` config that trains rsl_rl's PPO with a VMS config's hyperparameters.

Needs PyTorch, tensordict and rsl-rl-lib (``pip install "./python[rsl_rl]"``); nothing else in
``vms`` imports this module.

Observation groups: ``policy`` = the actor's observation (s_tea, g_tea), ``critic`` = the
privileged one (the actor's, then the randomized physics, root height and foot contacts), the
runner's ``obs_groups`` = ``{"actor": ["policy"], "critic": ["critic"]}``. ``extras`` carries
``time_outs`` (rsl_rl bootstraps them with γ V(s), as ``vms train`` does) and a ``log`` of the
reward terms and tracking errors; `VmsCallback` advances the env's curricula after each update
as ``vms train``'s learner does and writes ``metrics.csv`` with ``vms train``'s columns.
"""

from __future__ import annotations

import csv
import math
import time
import tomllib
from typing import Any

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from .env import G1_DOF, TrackingEnv


class RslRlVecEnv(VecEnv):
    """rsl_rl's view of a `TrackingEnv` (CPU tensors sharing the numpy arrays' memory)."""

    def __init__(self, env: TrackingEnv, device: str = "cpu", seed: int | None = None):
        self.env = env
        self.num_envs = env.num_envs
        self.num_actions = G1_DOF
        # Only `learn(init_at_random_ep_len=True)` reads it; VMS episodes end at their clip's end.
        self.max_episode_length = 10**9
        self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long)
        self.device = device
        self.cfg = {"vms_config": env.config_toml}
        obs, info = env.reset(seed=seed)
        self._obs = self._group(obs, info["critic"])
        # Per finished episode, for metrics.csv (drained by VmsCallback).
        self.finished: list[tuple[float, int, bool]] = []
        self.step_terms: list[np.ndarray] = []
        self.step_rewards: list[float] = []
        self.step_errors: list[np.ndarray] = []

    def _group(self, obs: np.ndarray, critic: np.ndarray) -> TensorDict:
        return TensorDict(
            {"policy": torch.from_numpy(obs), "critic": torch.from_numpy(critic)},
            batch_size=[self.num_envs],
            device=self.device,
        )

    def get_observations(self) -> TensorDict:
        return self._obs

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        a = actions.detach().to("cpu", torch.float32).numpy()
        obs, rew, term, trunc, info = self.env.step(a)
        self._obs = self._group(obs, info["critic"])
        done = term | trunc
        self.episode_length_buf += 1
        if done.any():
            ep = info["episode"]
            for i in np.flatnonzero(done):
                self.finished.append((float(ep["r"][i]), int(ep["l"][i]), bool(trunc[i])))
            self.episode_length_buf[torch.from_numpy(done)] = 0
        terms = np.stack([info["reward_terms"][n] for n in self.env.term_names], axis=1)
        errors = np.stack([info["errors"][n] for n in self.env.error_names], axis=1)
        self.step_terms.append(terms.mean(axis=0))
        self.step_rewards.append(float(rew.mean()))
        self.step_errors.append(errors.mean(axis=0))
        extras = {
            "time_outs": torch.from_numpy(trunc),
            "log": {f"/errors/{n}": float(errors[:, i].mean()) for i, n in enumerate(self.env.error_names)},
        }
        return self._obs, torch.from_numpy(rew), torch.from_numpy(done), extras


def train_cfg(env: TrackingEnv, seed: int | None = None) -> dict[str, Any]:
    """rsl_rl's `OnPolicyRunner` config with the VMS config's PPO hyperparameters, an MLP actor
    of the VMS MLP's widths (`actor_mlp_dims`), the VMS critic's hidden layers, ELU,
    observation normalization on both, a Gaussian with state-independent σ (σ₀ = `actor.init_std`,
    floor `ppo.min_std`)."""
    c = tomllib.loads(env.config_toml)
    ppo, runner, actor = c["ppo"], c["runner"], c["actor"]
    hidden = list(env.actor_mlp_dims[1:-1])
    min_std = float(ppo.get("min_std", 0.0))
    dist = {
        "class_name": "rsl_rl.modules.distribution:GaussianDistribution",
        "init_std": float(actor["init_std"]),
        "std_type": "log",
        "std_range": (max(min_std, 1e-6), 1e6),
    }
    return {
        "seed": int(runner["seed"] if seed is None else seed),
        "num_steps_per_env": int(runner["steps_per_env"]),
        "save_interval": 10**9,
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "check_for_nan": True,
        "multi_gpu": None,
        "algorithm": {
            "class_name": "rsl_rl.algorithms:PPO",
            "num_learning_epochs": int(ppo["epochs"]),
            "num_mini_batches": int(ppo["minibatches"]),
            "clip_param": float(ppo["clip"]),
            "gamma": float(ppo["gamma"]),
            "lam": float(ppo["lambda"]),
            "value_loss_coef": float(ppo["value_coef"]),
            "entropy_coef": float(ppo["entropy_coef"]),
            "learning_rate": float(ppo["learning_rate"]),
            "max_grad_norm": float(ppo["max_grad_norm"]),
            "use_clipped_value_loss": bool(ppo["clip_value_loss"]),
            "schedule": str(ppo["schedule"]),
            "desired_kl": float(ppo["desired_kl"]),
        },
        "actor": {
            "class_name": "rsl_rl.models:MLPModel",
            "hidden_dims": hidden,
            "activation": "elu",
            "obs_normalization": True,
            "distribution_cfg": dist,
        },
        "critic": {
            "class_name": "rsl_rl.models:MLPModel",
            "hidden_dims": list(ppo["critic_hidden"]),
            "activation": "elu",
            "obs_normalization": True,
        },
    }


#: The columns of `vms train`'s metrics.csv that an rsl_rl run fills (the rest are left empty).
COLUMNS = [
    "iteration", "mean_reward", "mean_episode_length", "samples_per_s", "mean_episode_return",
    "surrogate_loss", "value_loss", "entropy", "kl", "learning_rate", "mean_std", "penalty_scale",
    "collect_s", "learn_s", "timeout_fraction", "imitation_coef", "imitation_loss",
    "assist_scale", "termination_slack",
]


class VmsCallback:
    """After each rsl_rl update: the curricula advanced by the iteration's time-out fraction (as
    `vms train`'s learner), one row of `metrics.csv` in `vms train`'s columns (plus `samples`
    and `wall_s`)."""

    def __init__(self, venv: RslRlVecEnv, path: str, resume: dict | None = None):
        """`resume`: the `samples` and `wall_s` of the run being continued (its checkpoint's
        infos); the rows are then appended to `path`."""
        self.venv = venv
        self.env = venv.env
        self.file = open(path, "a" if resume else "w", newline="")
        self.terms = [f"term_{n}" for n in self.env.term_names] + ["term_tracking_reward"]
        self.errors = [f"error_{n}" for n in self.env.error_names]
        self.writer = csv.writer(self.file)
        if not resume:
            self.writer.writerow(COLUMNS + self.terms + self.errors + ["samples", "wall_s"])
        self.t0 = time.time()
        self.last = self.t0
        self.samples = int(resume["samples"]) if resume else 0
        self.wall0 = float(resume["wall_s"]) if resume else 0.0
        self.window: list[tuple[float, int, bool]] = []

    def __call__(self, runner, it: int, loss_dict: dict, stats_dict: dict) -> None:
        v = self.venv
        n = v.num_envs * runner.cfg["num_steps_per_env"]
        self.samples += n
        now = time.time()
        fin, v.finished = v.finished, []
        # vms train reports the episode statistics of the last 100 finished episodes.
        self.window = (self.window + fin)[-100:]
        timeouts = sum(t for _, _, t in fin) / len(fin) if fin else math.nan
        penalty, assist, slack = self.env.curricula
        if fin:
            self.env.advance_curricula(timeouts)
        mean_std = float(stats_dict.get("Model/mean_policy_std", math.nan))
        terms = np.mean(v.step_terms, axis=0) if v.step_terms else np.full(12, math.nan)
        errors = np.mean(v.step_errors, axis=0) if v.step_errors else np.full(4, math.nan)
        mean_reward = float(np.mean(v.step_rewards)) if v.step_rewards else math.nan
        v.step_terms, v.step_errors, v.step_rewards = [], [], []
        w = self.window
        row = {
            "iteration": it + 1,
            "mean_reward": mean_reward,
            "mean_episode_length": np.mean([l for _, l, _ in w]) if w else math.nan,
            "samples_per_s": n / max(now - self.last, 1e-9),
            "mean_episode_return": np.mean([r for r, _, _ in w]) if w else math.nan,
            "surrogate_loss": loss_dict.get("surrogate", math.nan),
            "value_loss": loss_dict.get("value", math.nan),
            "entropy": loss_dict.get("entropy", math.nan),
            "kl": math.nan,
            "learning_rate": runner.alg.learning_rate,
            "mean_std": mean_std,
            "penalty_scale": penalty,
            "collect_s": math.nan,
            "learn_s": math.nan,
            "timeout_fraction": timeouts,
            "imitation_coef": 0.0,
            "imitation_loss": math.nan,
            "assist_scale": assist,
            "termination_slack": slack,
        }
        self.last = now
        vals = [row[c] for c in COLUMNS] + list(terms) + [math.nan] + list(errors)
        self.writer.writerow(vals + [self.samples, self.wall()])
        self.file.flush()

    def wall(self) -> float:
        """Training seconds so far, over every continuation."""
        return self.wall0 + time.time() - self.t0

    def close(self) -> None:
        self.file.close()
