"""``entry-gym train`` on ``EntryGuidanceRange-v1`` (a few hundred frames): the run builds
the v1 env (with the predicted-miss entries), selects on the v1 selection cases by the
configured score, is deterministic from its seed, and its policy flies the v1 test cases
through ``evaluate`` beside the predictor-corrector (the paired miss ratio)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.episodes import fly_cases
from agents.evaluate import summarize
from agents.policies import make_policy
from entry_gym.cli import main
from entry_gym.config import load_config
from entry_gym.envs import make_env
from entry_gym.envs.dispersions import read_case_file

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "configs" / "train" / "ppo_range_v1.yaml"
TEST_CASES = REPO / "agents" / "cases" / "v1_test_200.json"


def tiny_v1(tmp_path: Path, **extra) -> Path:
    cfg = yaml.safe_load(SHIPPED.read_text())
    cfg["env"] = str(REPO / "configs" / "env" / "entry_guidance_range_v1_predicted.yaml")
    cfg["eval"]["cases"] = "v1_selection_100"
    cfg.update({"n_envs": 2, "n_timesteps": 256, "checkpoint_every_timesteps": 256})
    cfg["ppo"].update({"n_steps": 64, "batch_size": 64, "n_epochs": 1, "net_arch": [8, 8]})
    cfg["eval"].update({"n_cases": 2, "every_timesteps": 128, "select": "miss_p95_m"})
    cfg.update(extra)
    path = tmp_path / "v1.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("train_v1")
    cfg = tiny_v1(base)
    out = []
    for name in ("a", "b"):
        run = base / name
        argv = ["train", "--config", str(cfg), "--out", str(run), "--no-progress"]
        assert main(argv) == 0
        out.append(run)
    return out


def test_the_shipped_config_trains_on_v1_with_the_predicted_miss():
    from agents.config import load_train_config

    cfg = load_train_config(SHIPPED)
    assert cfg.env.v1 is not None and cfg.env.v1.predicted_miss is not None
    assert Path(cfg.eval_cases_path).name == "v1_selection_100.json"  # never the test set
    assert cfg.ppo.gamma >= 0.999


def test_v1_run_selects_by_the_judged_miss_and_is_deterministic(runs):
    a, b = runs
    rows = list(csv.DictReader((a / "eval_curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows] == [128, 256]
    p95 = [float(r["miss_p95_m"]) for r in rows]
    # the judged miss of v1 is the deploy miss: tens to hundreds of km for an untrained net
    assert all(1e3 < m < 3e6 for m in p95)
    stats = json.loads((a / "train_stats.json").read_text())
    assert stats["timesteps"] == 256 and 0 < stats["cpu_s"] and stats["frames_per_cpu_s"] > 0
    best = json.loads((a / "best" / "policy.json").read_text())["eval"]
    assert best["miss_p95_m"] == pytest.approx(min(p95), rel=1e-12)
    # same config and seed: the same weights, bit for bit
    for which in ("best", "final"):
        wa = (a / which / "weights.safetensors").read_bytes()
        wb = (b / which / "weights.safetensors").read_bytes()
        assert wa == wb, which


def test_v1_policy_flies_beside_the_pc_with_the_paired_ratio(runs):
    env_cfg = load_config(REPO / "configs/env/entry_guidance_range_v1_predicted.yaml", "env")
    cases = read_case_file(TEST_CASES)[0][:3]
    pol = make_policy(f"sb3:{runs[0]}")
    pol.check_env(make_env(env_cfg).observation_space)  # 26 entries: no error
    rows = {"pc": fly_cases(make_policy("pc", env_cfg), env_cfg, cases)[0],
            "sb3": fly_cases(pol, env_cfg, cases)[0]}  # fmt: skip
    s = summarize(rows)
    d = s["sb3"]["paired_miss_vs_reference"]
    assert d["reference"] == "pc" and d["p95_ratio"]["n"] == 3
    m = np.array([r["miss_m"] for r in rows["sb3"]])
    base = np.array([r["miss_m"] for r in rows["pc"]])
    assert d["mean_ratio"]["ratio"] == pytest.approx(m.mean() / base.mean(), rel=1e-12)
    lo, hi = d["p95_ratio"]["interval"]
    assert lo <= d["p95_ratio"]["ratio"] <= hi
    assert "paired_miss_vs_reference" not in s["pc"]


def test_wrong_env_names_the_env_the_policy_was_trained_on(runs):
    from entry_gym.errors import InputError

    pol = make_policy(f"sb3:{runs[0]}")
    plain = load_config(REPO / "configs/env/entry_guidance_range_v1.yaml", "env")
    with pytest.raises(InputError, match=r"shape \(26,\), the env gives \(20,\).*"
                       r"configs/env/entry_guidance_range_v1_predicted\.yaml"):  # fmt: skip
        pol.check_env(make_env(plain).observation_space)


def test_shipped_v1_policy_flies_as_evaluated():
    """``pretrained:ppo_range_v1``: intact, on the predicted-miss env, and the first test cases
    flown in one batch as in the README's evaluation (case 0: J 3.9515, deploy miss 2.238 km).
    Flown alone (a batch of 1) case 0 gives J 4.507 and 5.2 km: torch's one-row product
    rounds differently and this policy's closed loop amplifies it (README). Another CPU's
    kernels round differently as well: on an AMD EPYC case 0 gives J 3.921 and 1.65 km, so
    J is held to 0.1 and the miss to 1 km (a broken observation or normalisation path misses
    by tens of km)."""
    from agents.resources import pretrained_dir
    from entry_gym.outdir import verify_manifest

    verify_manifest(pretrained_dir("ppo_range_v1"), kind="train_run")
    env_cfg = load_config(REPO / "configs/env/entry_guidance_range_v1_predicted.yaml", "env")
    pol = make_policy("pretrained:ppo_range_v1")
    pol.check_env(make_env(env_cfg).observation_space)
    rows, _ = fly_cases(pol, env_cfg, read_case_file(TEST_CASES)[0][:4])
    assert [r["outcome"] for r in rows] == ["gate"] * 4
    assert rows[0]["J"] == pytest.approx(3.9515, abs=0.1)
    assert rows[0]["miss_m"] == pytest.approx(2237.8, abs=1000.0)
    assert all(r["miss_m"] < 10e3 for r in rows)
