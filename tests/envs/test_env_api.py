"""Gymnasium / SB3 API conformance of EntryGuidance-v0: checkers, seeding, pickling, vectors."""

from __future__ import annotations

import pickle
import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest
from _envtest_helpers import random_actions, run_episode
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.env_util import make_vec_env

import entry_gym  # noqa: F401  (registers EntryGuidance-v0)
from entry_gym.envs.entry_guidance import EntryGuidanceEnv

ENV_ID = "entry_gym:EntryGuidance-v0"


def assert_same(a, b, path="x"):
    """Exact, recursive equality of observations / infos (dicts, lists, arrays, numbers)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), path
        for k in a:
            assert_same(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, list | tuple):
        assert type(a) is type(b) and len(a) == len(b), path
        for i, (u, v) in enumerate(zip(a, b, strict=True)):
            assert_same(u, v, f"{path}[{i}]")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype, path
        np.testing.assert_array_equal(a, b, err_msg=path)
    else:
        assert type(a) is type(b), f"{path}: {type(a)} vs {type(b)}"
        assert a == b, f"{path}: {a!r} != {b!r}"


def _record_episode(env, seed: int, actions: np.ndarray):
    obs0, info0 = env.reset(seed=seed)
    obs, rews, infos, te, tr = run_episode(env, lambda k: actions[k % len(actions)])
    return [obs0, *obs], rews, [info0, *infos], te, tr


# ------------------------------------------------------------------------- checkers
def test_gymnasium_check_env_no_warnings():
    env = gymnasium.make(ENV_ID).unwrapped  # unwrapped, but with its spec (render-mode check)
    assert env.spec is not None
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        gym_check_env(env)
    msgs = [str(w.message) for w in rec]
    assert msgs == [], msgs


def test_gymnasium_check_env_rgb_array_no_warnings():
    env = gymnasium.make(ENV_ID, render_mode="rgb_array").unwrapped
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        gym_check_env(env)
    msgs = [str(w.message) for w in rec]
    assert msgs == [], msgs


def test_sb3_check_env_no_warnings():
    env = EntryGuidanceEnv()
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        sb3_check_env(env, warn=True)
    msgs = [str(w.message) for w in rec]
    assert msgs == [], msgs


# ------------------------------------------------------------------------- seeding
def test_same_seed_identical_episodes():
    actions = random_actions(7)
    e1 = gymnasium.make(ENV_ID)
    e2 = gymnasium.make(ENV_ID)
    o1, r1, i1, te1, tr1 = _record_episode(e1, 1234, actions)
    o2, r2, i2, te2, tr2 = _record_episode(e2, 1234, actions)
    assert (te1, tr1) == (te2, tr2)
    assert len(o1) == len(o2) > 100
    assert_same(o1, o2, "obs")
    assert r1 == r2
    assert_same(i1, i2, "info")
    # and a second episode without a new seed continues the same generator on both
    o1b, i1b = e1.reset()
    o2b, i2b = e2.reset()
    assert_same(o1b, o2b, "obs")
    assert_same(i1b, i2b, "info")
    assert i1b["case"] != i1[0]["case"]


def test_different_seeds_give_different_cases():
    env = EntryGuidanceEnv()
    cases = [env.reset(seed=s)[1]["case"] for s in range(6)]
    for i in range(len(cases)):
        for j in range(i + 1, len(cases)):
            assert cases[i] != cases[j], (i, j)
            # every dispersed scalar differs, not only one
            for k in ("mass_scale", "cl_scale", "cd_scale", "density_scale"):
                assert cases[i][k] != cases[j][k], (i, j, k)
    # the initial observation depends on the case (deboost dispersions move the interface)
    o0 = env.reset(seed=0)[0]
    o1 = env.reset(seed=1)[0]
    assert not np.array_equal(o0, o1)


def test_seeded_reset_is_reproducible_after_other_episodes():
    env = EntryGuidanceEnv()
    o_a, i_a = env.reset(seed=99)
    env.step(np.array([0.5], dtype=np.float32))
    env.reset(seed=3)
    o_b, i_b = env.reset(seed=99)
    assert_same(o_a, o_b, "obs")
    assert_same(i_a, i_b, "info")


# ------------------------------------------------------------------------- pickling
def test_pickle_roundtrip_continues_identically():
    env = gymnasium.make(ENV_ID).unwrapped
    env.reset(seed=5)
    acts = random_actions(11)
    for k in range(25):
        env.step(acts[k])
    blob = pickle.dumps(env)
    copy = pickle.loads(blob)
    assert copy is not env
    o1, r1, i1, *_ = run_episode(env, lambda k: acts[25 + k])
    o2, r2, i2, *_ = run_episode(copy, lambda k: acts[25 + k])
    assert_same(o1, o2, "obs")
    assert r1 == r2
    assert_same(i1, i2, "info")
    # the generator travelled too: next random reset draws the same case
    assert env.reset()[1]["case"] == copy.reset()[1]["case"]


def test_pickle_right_after_reset():
    env = EntryGuidanceEnv(start="interface")
    obs, _ = env.reset(seed=8)
    copy = pickle.loads(pickle.dumps(env))
    a = np.array([-0.3], dtype=np.float32)
    for _ in range(30):
        s1 = env.step(a)
        s2 = copy.step(a)
        assert_same(list(s1), list(s2), "step")


# ------------------------------------------------------------------------- vectors
def test_gymnasium_make_vec_sync_runs():
    venv = gymnasium.make_vec(ENV_ID, num_envs=8, vectorization_mode="sync")
    try:
        obs, info = venv.reset(seed=0)
        assert obs.shape == (8, 14) and obs.dtype == np.float32
        # sub-envs seeded 0..7 draw different cases
        masses = np.asarray(info["case"]["mass_scale"])  # vector infos: dict of arrays
        assert masses.shape == (8,) and len(set(masses.tolist())) == 8
        rng = np.random.default_rng(0)
        for _ in range(50):
            obs, rew, term, trunc, info = venv.step(rng.uniform(-1, 1, (8, 1)).astype(np.float32))
            assert obs.shape == (8, 14)
            assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rew))
            assert np.all(venv.single_observation_space.low <= obs)
            assert np.all(obs <= venv.single_observation_space.high)
            assert not term.any() and not trunc.any()  # an episode lasts ~400 s
            assert np.all(rew <= 0.0)  # peaks only grow: cost increases
    finally:
        venv.close()


def test_sb3_make_vec_env_runs_through_autoreset():
    venv = make_vec_env(ENV_ID, n_envs=8, seed=0)
    try:
        obs = venv.reset()
        assert obs.shape == (8, 14)
        n_done = 0
        ep_returns = []
        act = np.zeros((8, 1), dtype=np.float32)
        for _ in range(500):  # longer than an episode: exercises the auto-reset
            obs, rew, dones, infos = venv.step(act)
            assert np.all(np.isfinite(obs))
            for d, info in zip(dones, infos, strict=True):
                if d:
                    n_done += 1
                    assert "terminal_observation" in info
                    assert info["outcome"] == "gate"
                    ep_returns.append((info["episode"]["r"], info["J"]))
        assert n_done == 8
        for r, J in ep_returns:  # Monitor rounds the return to 6 digits
            assert r == pytest.approx(-J, abs=2e-6)
    finally:
        venv.close()


def test_registration_in_fresh_subprocess():
    code = (
        "import sys, gymnasium\n"
        "assert 'entry_gym' not in sys.modules\n"
        "env = gymnasium.make('entry_gym:EntryGuidance-v0')\n"
        "assert 'entry_gym' in sys.modules\n"
        "obs, info = env.reset(seed=0)\n"
        "assert obs.shape == (14,)\n"
        "obs, r, te, tr, info = env.step(env.action_space.sample())\n"
        "assert gymnasium.spec('EntryGuidance-v0').entry_point == "
        "'entry_gym.envs.entry_guidance:EntryGuidanceEnv'\n"
        "print('OK', type(env.unwrapped).__name__)\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert res.returncode == 0, res.stderr
    assert "OK EntryGuidanceEnv" in res.stdout
