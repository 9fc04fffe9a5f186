"""The Python binding's contract: gymnasium's vector-env API, determinism, the Rust env's rows,
errors that name what is wrong, the motion readers and the kinematics.

Run by `cargo test --workspace` (python/tests/main.rs, which also hands over the Rust env's
rows in VMS_RUST_ROWS) or directly: `python3 -m pytest python/tests`."""

import os
import pathlib

import gymnasium as gym
import numpy as np
import pytest

import vms

N = 4


@pytest.fixture(scope="module")
def env():
    e = vms.TrackingEnv(preset="smoke", num_envs=N, threads=2)
    yield e
    e.close()


def test_spaces_shapes_and_dtypes(env):
    assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP
    assert env.single_action_space.shape == (23,)
    assert env.action_space.shape == (N, 23)
    assert env.single_observation_space.shape == (env.actor_dim,)
    assert env.observation_space.shape == (N, env.actor_dim)
    obs, info = env.reset(seed=0)
    assert obs.shape == (N, env.actor_dim) and obs.dtype == np.float32
    assert info["critic"].shape == (N, env.critic_dim) and info["critic"].dtype == np.float32
    assert env.critic_dim > env.actor_dim
    obs, rew, term, trunc, info = env.step(np.zeros((N, 23), np.float32))
    assert obs.shape == (N, env.actor_dim) and obs.dtype == np.float32
    assert rew.shape == (N,) and rew.dtype == np.float32
    assert term.dtype == np.bool_ and trunc.dtype == np.bool_ and term.shape == (N,)
    # The actor's observation is the critic row's prefix.
    np.testing.assert_array_equal(info["critic"][:, : env.actor_dim], obs)
    assert set(info["reward_terms"]) == set(env.term_names) and len(env.term_names) == 12
    assert set(info["errors"]) == {"mpkpe_mm", "mpjpe_rad", "pos_mm", "vel_mps"}
    assert set(info["termination"]) == set(env.cause_names)
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rew))


def test_layout_covers_the_critic_row(env):
    layout = env.layout
    ends = sorted((s.start, s.stop) for s in layout.values())
    assert ends[0][0] == 0 and ends[-1][1] == env.critic_dim
    for (a0, b0), (a1, _) in zip(ends, ends[1:]):
        assert b0 == a1, "blocks must tile the row"
    assert layout["teacher_state/q"] == slice(0, 23)
    actor_blocks = [s for n, s in layout.items() if not n.startswith("critic_privileged/")]
    assert max(s.stop for s in actor_blocks) == env.actor_dim
    assert len(env.layout_hash) == 16 and int(env.layout_hash, 16) >= 0


def rollout(e, seed, steps, scale=0.3):
    rng = np.random.default_rng(7)
    obs, _ = e.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        obs, rew, term, trunc, _ = e.step(rng.normal(0, scale, (e.num_envs, 23)).astype(np.float32))
        out += [obs, rew, term, trunc]
    return out


def test_seeded_reset_is_reproducible_whatever_the_threads():
    a = vms.TrackingEnv(preset="smoke", num_envs=N, threads=1)
    b = vms.TrackingEnv(preset="smoke", num_envs=N, threads=2)
    ra, rb, ra2 = rollout(a, 5, 60), rollout(b, 5, 60), rollout(a, 5, 60)
    for x, y, z in zip(ra, rb, ra2):
        np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(x, z)
    other = rollout(a, 6, 1)[0]
    assert not np.array_equal(other, ra[0]), "another seed draws other episodes"


def test_autoreset_same_step_and_episode_statistics():
    e = vms.TrackingEnv(preset="smoke", num_envs=N, keep_final_obs=True)
    e.reset(seed=1)
    rng = np.random.default_rng(0)
    lengths = np.zeros(N, int)
    finished = 0
    for _ in range(400):
        obs, rew, term, trunc, info = e.step(rng.normal(0, 1.0, (N, 23)).astype(np.float32))
        lengths += 1
        done = term | trunc
        if done.any():
            ep = info["episode"]
            np.testing.assert_array_equal(info["_episode"], done)
            np.testing.assert_array_equal(ep["l"][done], lengths[done])
            assert np.all(ep["l"][~done] == 0)
            # A terminated env names the test that ended it; a timed-out one none.
            causes = np.stack([info["termination"][c] for c in e.cause_names], axis=1)
            assert np.all(causes[term].any(axis=1))
            assert not causes[~done].any()
            # The final observation is the state it ended in, not its next episode's first.
            for i in np.flatnonzero(done):
                assert info["final_obs"][i].shape == (e.actor_dim,)
                assert not np.array_equal(info["final_obs"][i], obs[i])
            assert info["time_outs"] is trunc
            lengths[done] = 0
            finished += int(done.sum())
        if finished >= 3:
            break
    assert finished >= 3, "random actions must end some episodes within 400 steps"


def test_errors_name_what_is_wrong(env, tmp_path):
    with pytest.raises(ValueError, match=r"actions: expected shape \(4, 23\), got \(3, 23\)"):
        env.step(np.zeros((3, 23), np.float32))
    with pytest.raises(ValueError, match="non-finite"):
        env.step(np.full((N, 23), np.nan, np.float32))
    with pytest.raises(ValueError, match="unknown preset `huge`"):
        vms.TrackingEnv(preset="huge")
    bad = tmp_path / "bad.toml"
    bad.write_text('num_envs = 4\nmotions = ["builtin:stand"]\n[runner]\niterations = "x"\n')
    with pytest.raises(ValueError, match=r"bad\.toml: runner\.iterations"):
        vms.TrackingEnv(config=str(bad))
    with pytest.raises(OSError, match="missing.toml"):
        vms.TrackingEnv(config=str(tmp_path / "missing.toml"))
    with pytest.raises(ValueError, match="exactly one"):
        vms.TrackingEnv()
    with pytest.raises(ValueError, match="num_envs"):
        vms.TrackingEnv(preset="smoke", num_envs=0)


def test_curricula_advance_as_the_learner_does(env):
    p0, a0, s0 = env.curricula
    # The smoke preset's penalty curriculum: time-outs above its upper band raise the factor.
    p1, _, _ = env.advance_curricula(1.0)
    p2, _, _ = env.advance_curricula(0.0)
    assert p1 >= p0 and p2 <= p1
    with pytest.raises(ValueError, match="timeout_fraction"):
        env.advance_curricula(float("nan"))


class OneEnv(gym.Env):
    """One env of the batch as a gymnasium.Env, for gymnasium's checker."""

    def __init__(self):
        self.v = vms.TrackingEnv(preset="smoke", num_envs=1)
        self.observation_space = self.v.single_observation_space
        self.action_space = gym.spaces.Box(-1.0, 1.0, (23,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        obs, info = self.v.reset(seed=seed)
        return obs[0], {}

    def step(self, action):
        obs, rew, term, trunc, _ = self.v.step(np.asarray(action, np.float32)[None])
        return obs[0], float(rew[0]), bool(term[0]), bool(trunc[0]), {}


def test_gymnasium_checker_on_one_env():
    from gymnasium.utils.env_checker import check_env

    check_env(OneEnv(), skip_render_check=True)


def test_rows_equal_the_rust_envs():
    """The rows that python/tests/main.rs computed with `vms_sim::VecEnv` in Rust for the same
    config, seed and actions (skipped when run outside it)."""
    path = os.environ.get("VMS_RUST_ROWS")
    if not path:
        pytest.skip("VMS_RUST_ROWS not set: run through `cargo test -p vms-python`")
    spec = dict(kv.split("=") for kv in os.environ["VMS_RUST_ROWS_SPEC"].split(","))
    n, steps, seed = int(spec["num_envs"]), int(spec["steps"]), int(spec["seed"])
    rows = np.fromfile(path, dtype="<f4")
    e = vms.TrackingEnv(preset=spec["preset"], num_envs=n, seed=seed)
    rows = rows.reshape(steps + 1, n, e.critic_dim)
    _, info = e.reset(seed=seed)
    np.testing.assert_array_equal(info["critic"], rows[0])
    for t in range(steps):
        # The actions the Rust side used: a_ij = 0.1 · sin(t + i + j).
        i, j = np.meshgrid(np.arange(n), np.arange(23), indexing="ij")
        a = (0.1 * np.sin(t + i + j)).astype(np.float32)
        _, _, _, _, info = e.step(a)
        np.testing.assert_array_equal(info["critic"], rows[t + 1], err_msg=f"step {t}")


def test_motion_load_and_fk_agree():
    m = vms.motion.load("builtin:walk_forward")
    t = len(m["dof_pos"])
    assert m["fps"] == 50.0 and m["format"] == "builtin"
    assert m["root_pos"].shape == (t, 3) and m["root_quat_xyzw"].shape == (t, 4)
    info = vms.robot.info()
    assert len(info["joint_names"]) == 23 and m["dof_pos"].shape == (t, 23)
    k = len(info["keybody_names"])
    assert m["keybody_pos"].shape == (t, k, 3)
    pos, rot = vms.robot.fk(m["root_pos"][10], m["root_quat_xyzw"][10], m["dof_pos"][10])
    assert pos.shape == (len(info["link_names"]), 3) and rot.shape == (len(info["link_names"]), 4)
    np.testing.assert_allclose(pos[0], m["root_pos"][10], atol=1e-12)
    np.testing.assert_allclose(pos[info["keybody_links"]], m["keybody_pos"][10], atol=1e-9)
    many, _ = vms.robot.fk(m["root_pos"][:5], m["root_quat_xyzw"][:5], m["dof_pos"][:5])
    assert many.shape == (5, len(info["link_names"]), 3)
    with pytest.raises(ValueError, match="dof_pos: expected 23 values, got 22"):
        vms.robot.fk(m["root_pos"][0], m["root_quat_xyzw"][0], m["dof_pos"][0][:22])
    with pytest.raises(ValueError, match="unknown built-in motion `nope`"):
        vms.motion.load("builtin:nope")


def shared_dir():
    return pathlib.Path(os.environ.get("VMS_SHARED", pathlib.Path(__file__).parents[2] / "../shared"))


def test_motion_load_of_a_real_clip_and_a_malformed_file(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2,3\n")
    with pytest.raises(ValueError, match="bad.csv"):
        vms.motion.load(bad)
    clips = sorted((shared_dir() / "reference" / "motions").rglob("*.csv"))
    if not clips:
        pytest.skip(f"no reference clips under {shared_dir()} (set VMS_SHARED)")
    m = vms.motion.load(clips[0])
    assert m["dof_pos"].shape[1] == 23 and m["fps"] == 50.0
    assert np.all(np.isfinite(m["root_pos"]))
