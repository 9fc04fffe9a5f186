"""`vms.TrackingEnv`: the G1 tracking environment of `vms train` as a gymnasium vector env.

The envs are the Rust ones (`vms._native.Env`): observations, rewards, terminations,
randomization, pushes and adaptive start sampling exactly as `vms train` simulates them, N envs
stepped in parallel on the env's own threads with the GIL released. Arrays cross without any
per-env Python loop: each output is one copy from the envs' rows.

Autoreset: ``AutoresetMode.SAME_STEP`` — an env whose episode ended is reset inside the same
``step``; the observation returned for it is its next episode's first, and (with
``keep_final_obs=True``) ``infos["final_obs"]`` holds the actor observation of the state it
ended in (object array, ``infos["_final_obs"]`` the mask), as gymnasium 1.x defines the mode.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from . import _native

G1_DOF = 23


class TrackingEnv(VectorEnv):
    """N G1 whole-body tracking envs of a VMS training config.

    ``TrackingEnv(config=PATH | preset=NAME, num_envs=N, threads=T, seed=S, keep_final_obs=False)``:
    the TOML config of ``vms train --config`` or a built-in preset (``smoke``, ``default``);
    ``num_envs`` defaults to the config's, ``seed`` to its ``runner.seed``, ``threads`` to all
    cores.

    ``step(actions)`` takes the policy's actions a (N × 23, float32; the joint targets are
    ``q* = base + scale · a`` as the config's ``env.action`` says) and returns
    ``(obs, rewards, terminated, truncated, infos)``: ``obs`` the actor's observation
    (N × ``actor_dim``, float32), rewards float32, and ``infos`` with

    - ``critic``: the critic's (privileged) observation, N × ``critic_dim``; its first
      ``actor_dim`` columns are ``obs``;
    - ``time_outs``: the truncations (rsl_rl's name), bool N;
    - ``reward_terms``: each reward term's value per env (dict of float32 N);
    - ``errors``: the tracking errors per env (``mpkpe_mm``, ``mpjpe_rad``, ``pos_mm``,
      ``vel_mps``);
    - ``termination``: which termination test ended each env (dict of bool N; all False for a
      running or timed-out env);
    - ``episode``: for the envs that finished, their return ``r``, length ``l`` (steps) and
      clip-completion flag ``completed`` (a time-out at the clip's end), with the mask
      ``_episode`` (gymnasium's RecordEpisodeStatistics convention);
    - ``final_obs`` / ``_final_obs`` with ``keep_final_obs=True`` (see the module).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        config: str | None = None,
        preset: str | None = None,
        num_envs: int | None = None,
        threads: int | None = None,
        seed: int | None = None,
        keep_final_obs: bool = False,
    ):
        if (config is None) == (preset is None):
            raise ValueError("give exactly one of config=PATH or preset=NAME")
        self._env = _native.Env(
            config=None if config is None else str(config),
            preset=preset,
            num_envs=num_envs,
            threads=threads,
            seed=seed,
        )
        self._env.keep_final_obs = bool(keep_final_obs)
        self._keep_final = bool(keep_final_obs)
        self.num_envs = self._env.num_envs
        self.actor_dim = self._env.actor_dim
        self.critic_dim = self._env.critic_dim
        self.dt = self._env.dt
        inf = np.float32(np.inf)
        self.single_observation_space = gym.spaces.Box(-inf, inf, (self.actor_dim,), np.float32)
        self.single_action_space = gym.spaces.Box(-inf, inf, (G1_DOF,), np.float32)
        self.observation_space = gym.vector.utils.batch_space(
            self.single_observation_space, self.num_envs
        )
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self.single_critic_space = gym.spaces.Box(-inf, inf, (self.critic_dim,), np.float32)
        self.term_names = list(self._env.term_names)
        self.error_names = list(self._env.error_names)
        self.cause_names = list(self._env.cause_names)
        self._return = np.zeros(self.num_envs, np.float64)
        self._length = np.zeros(self.num_envs, np.int64)
        self._critic: np.ndarray | None = None

    # --- what a user reads -------------------------------------------------------------------

    @property
    def layout(self) -> dict[str, slice]:
        """The observation blocks: name → slice of the critic row (the actor's blocks first:
        ``teacher_state/…``, ``teacher_goal/…``; then ``critic_privileged/…``)."""
        return {name: slice(a, b) for name, a, b in self._env.layout}

    @property
    def layout_hash(self) -> str:
        """The hash of the observation layouts, as VMS checkpoints record it."""
        return self._env.layout_hash

    @property
    def motion_names(self) -> list[str]:
        return list(self._env.motion_names)

    @property
    def config_toml(self) -> str:
        """The resolved config (every default filled in) as TOML."""
        return self._env.config_toml

    @property
    def actor_mlp_dims(self) -> list[int]:
        """The layer widths of the config's actor as an MLP (``actor.kind = "mlp"``):
        [actor_dim, w, w/2, w/4, 23], w matching the configured mixture's parameter count."""
        return list(self._env.actor_mlp_dims)

    @property
    def curricula(self) -> tuple[float, float, float]:
        """(penalty factor, assist scale, termination slack) now."""
        return self._env.curricula

    def advance_curricula(self, timeout_fraction: float) -> tuple[float, float, float]:
        """One training iteration of the config's curricula (penalty, assist, termination
        slack), driven by the fraction of finished episodes that timed out, as ``vms train``'s
        learner advances them after each update; applied to every env."""
        return self._env.advance_curricula(float(timeout_fraction))

    def sampling(self) -> dict[str, float]:
        """Per clip, the probability that an episode starts in it."""
        return dict(self._env.sampling())

    def reference_actions(self) -> np.ndarray:
        """Each env's reference action (N × 23): the imitation term's target."""
        return self._env.reference_actions()

    def critic_observations(self) -> np.ndarray:
        """The current critic observations (N × critic_dim)."""
        return self._env.observations()[1]

    # --- the gymnasium API -------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Rebuilds every env from ``seed`` (default: the config's ``runner.seed``): the same
        seed gives the same episodes whatever the thread count."""
        if options:
            raise ValueError(f"reset: options are not supported, got {sorted(options)}")
        obs, critic = self._env.reset(seed=None if seed is None else int(seed))
        self._return[:] = 0.0
        self._length[:] = 0
        self._critic = critic
        return obs, {"critic": critic}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        a = np.ascontiguousarray(actions, dtype=np.float32)
        if a.shape != (self.num_envs, G1_DOF):
            raise ValueError(
                f"actions: expected shape ({self.num_envs}, {G1_DOF}), got {tuple(np.shape(actions))}"
            )
        (obs, critic, rew, term, trunc, terms, errors, causes, fin_idx, fin_critic) = (
            self._env.step(a)
        )
        self._critic = critic
        self._return += rew
        self._length += 1
        done = term | trunc
        infos: dict[str, Any] = {
            "critic": critic,
            "time_outs": trunc,
            "reward_terms": {n: terms[:, i] for i, n in enumerate(self.term_names)},
            "errors": {n: errors[:, i] for i, n in enumerate(self.error_names)},
            "termination": {n: causes[:, i] for i, n in enumerate(self.cause_names)},
        }
        if done.any():
            infos["episode"] = {
                "r": np.where(done, self._return, 0.0),
                "l": np.where(done, self._length, 0),
                "completed": trunc & ~term,
                "_r": done,
                "_l": done,
                "_completed": done,
            }
            infos["_episode"] = done
            self._return[done] = 0.0
            self._length[done] = 0
            if self._keep_final:
                final = np.empty(self.num_envs, dtype=object)
                for i, row in zip(fin_idx, fin_critic[:, : self.actor_dim]):
                    final[i] = row
                infos["final_obs"] = final
                infos["_final_obs"] = done
        return obs, rew, term, trunc, infos

    def close_extras(self, **kwargs: Any) -> None:
        self._env = None  # the Rust envs and their threads go with the last reference

    def __repr__(self) -> str:
        return (
            f"TrackingEnv(num_envs={self.num_envs}, actor_dim={self.actor_dim}, "
            f"critic_dim={self.critic_dim}, motions={len(self.motion_names)})"
        )
