"""``pretrained:ppo_entry_pg``: the shipped v0 policy with the predicted gate-altitude miss."""

from __future__ import annotations

from pathlib import Path

import pytest

from agents.episodes import fly_cases
from agents.policies import make_policy
from agents.resources import pretrained_dir, pretrained_names
from entry_gym.config import load_config
from entry_gym.envs import make_env
from entry_gym.envs.dispersions import read_case_file
from entry_gym.errors import InputError
from entry_gym.outdir import verify_manifest

REPO = Path(__file__).resolve().parents[2]
PG_ENV = REPO / "configs" / "env" / "entry_guidance_predicted_gate.yaml"
TEST_CASES = REPO / "agents" / "cases" / "dispersed_200.json"


def test_shipped_pg_policy_flies_as_evaluated():
    """Intact, found by name, refused on the plain v0 env with the env to use, and the first
    test cases flown in one batch give the README evaluation's J and miss (case 0: J 2.1837,
    12.6 m; a batch of 1 gives 2.1823: torch's one-row product rounds differently; another
    CPU's kernels round differently too, and the closed loop carries it on: on an AMD EPYC
    case 0 misses by 9.95 m and case 1 gives J 2.2857, so J is held to 0.01 and the miss to
    5 m)."""
    assert "ppo_entry_pg" in pretrained_names()
    verify_manifest(pretrained_dir("ppo_entry_pg"), kind="train_run")
    pol = make_policy("pretrained:ppo_entry_pg")
    plain = load_config(REPO / "configs" / "env" / "entry_guidance.yaml", "env")
    with pytest.raises(InputError, match=r"\(16,\).*\(14,\).*entry_guidance_predicted_gate"):
        pol.check_env(make_env(plain).observation_space)
    env_cfg = load_config(PG_ENV, "env")
    pol.check_env(make_env(env_cfg).observation_space)
    rows, _ = fly_cases(pol, env_cfg, read_case_file(TEST_CASES)[0][:4])
    assert [r["outcome"] for r in rows] == ["gate"] * 4
    want = [(2.1837, 12.6), (2.2805, 3.7), (2.1917, 16.9), (2.1990, 17.6)]
    for r, (j, miss) in zip(rows, want, strict=True):
        assert r["J"] == pytest.approx(j, abs=0.01)
        assert r["miss_m"] == pytest.approx(miss, abs=5.0)
