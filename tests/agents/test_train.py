"""``entry-gym train``: run folder, resume, clean Ctrl-C, config errors (tiny budgets)."""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.evaluate import run_episode
from agents.policies import PolicySpecError, make_policy
from agents.train import checkpoints, latest_checkpoint
from entry_gym.cli import main
from entry_gym.envs.dispersions import read_case_file
from entry_gym.envs.entry_guidance import EntryGuidanceEnv
from entry_gym.outdir import lock_path, verify_manifest

REPO = Path(__file__).resolve().parents[2]
ENV_YAML = REPO / "configs" / "env" / "entry_guidance.yaml"
EVAL_CASES = REPO / "agents" / "cases" / "dispersed_eval_100.json"


def tiny_config(**extra) -> dict:
    cfg = {
        "kind": "train",
        "name": "tiny",
        "env": str(ENV_YAML),
        "n_envs": 2,
        "n_timesteps": 512,
        "seed": 0,
        "ppo": {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "net_arch": [16, 16]},
        "eval": {"cases": str(EVAL_CASES), "n_cases": 2, "every_timesteps": 256},
        "checkpoint_every_timesteps": 256,
    }
    cfg.update(extra)
    return cfg


def write_config(path: Path, **extra) -> Path:
    path.write_text(yaml.safe_dump(tiny_config(**extra), sort_keys=False))
    return path


def _stats(run: Path) -> dict:
    return json.loads((run / "train_stats.json").read_text())


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A 512-step run, then resumed to 1024 steps; yields the run folder and the snapshots."""
    base = tmp_path_factory.mktemp("train")
    cfg = write_config(base / "tiny.yaml")
    run = base / "run"
    rc = main(
        ["train", "--config", str(cfg), "--timesteps", "512", "--out", str(run), "--no-progress"]
    )
    assert rc == 0
    first = {
        "stats": _stats(run),
        "files": sorted(p.relative_to(run).as_posix() for p in run.rglob("*")),
        "curve": (run / "eval_curve.csv").read_text(),
    }
    return run, first


@pytest.fixture(scope="module")
def resumed(trained):
    run, first = trained
    rc = main(["train", "--resume", str(run), "--timesteps", "1024", "--no-progress"])
    assert rc == 0
    return run, first


# ------------------------------------------------------------------------- first session
def _ck(steps: int) -> str:
    return f"checkpoints/step_{steps:012d}"


def test_run_folder_layout(trained):
    run, first = trained
    files = first["files"]
    for name in (
        "resolved_config.yaml",
        "commands.txt",
        "version.txt",
        "manifest.json",
        "final/policy.json",
        "final/weights.safetensors",
        "final/normalization.json",
        "final/config.yaml",
        "final/manifest.json",
        "best/policy.json",
        "best/weights.safetensors",
        "eval_curve.csv",
        "eval_curve.png",
        "train_stats.json",
        f"{_ck(256)}/training_state.pt",
        f"{_ck(512)}/weights.safetensors",
    ):
        assert name in files, name
    assert not [f for f in files if f.endswith((".zip", ".pkl"))], "no pickles in a run folder"
    assert any(f.startswith("tb/") and "tfevents" in f for f in files)
    assert (run / "version.txt").read_text().startswith("entry-gym ")
    assert (run / "commands.txt").read_text().startswith("entry-gym ")
    assert not lock_path(run).exists()  # released at the end


def test_resolved_config_is_the_run(trained):
    run, _ = trained
    res = yaml.safe_load((run / "resolved_config.yaml").read_text())
    assert res["kind"] == "train" and res["algo"] == "ppo"
    assert res["n_envs"] == 2 and res["ppo"]["n_steps"] == 64
    assert isinstance(res["env"], dict) and res["env"]["kind"] == "env"
    assert Path(res["eval_cases_path"]) == EVAL_CASES
    assert Path(res["env_file"]) == ENV_YAML


def test_eval_curve_and_stats(trained):
    _, first = trained
    lines = first["curve"].strip().splitlines()
    header = lines[0].split(",")
    for col in ("timesteps", "J_mean", "J_median", "J_p95", "miss_p95_m", "failed"):
        assert col in header
    rows = [dict(zip(header, ln.split(","), strict=True)) for ln in lines[1:]]
    assert [int(r["timesteps"]) for r in rows] == [256, 512]
    assert all(np.isfinite(float(r["J_mean"])) and float(r["J_mean"]) > 0 for r in rows)
    s = first["stats"]
    assert s["timesteps"] == 512 and s["resumed_from"] == 0 and s["interrupted"] is False
    assert s["timesteps_this_session"] == 512
    assert s["wall_s"] > 0 and s["frames_per_s"] > 0 and 0 < s["env_fraction"] < 1
    assert len(s["sessions"]) == 1
    # wall_s: elapsed training seconds (not a Unix time), increasing, within the session's time
    walls = [float(r["wall_s"]) for r in rows]
    assert 0 < walls[0] < walls[1] <= s["wall_s"]


def test_best_records_its_evaluation(trained):
    run, first = trained
    best = json.loads((run / "best" / "policy.json").read_text())
    rows = list(csv.DictReader(io.StringIO(first["curve"])))
    j = [float(r["J_mean"]) for r in rows]
    assert best["eval"]["J_mean"] == pytest.approx(min(j), rel=1e-12)
    assert best["eval"]["timesteps"] == int(rows[int(np.argmin(j))]["timesteps"])


def test_trained_model_loads_and_flies(trained):
    run, _ = trained
    case = read_case_file(EVAL_CASES)[0][0]
    for which in ("best", "final"):
        pol = make_policy(f"sb3:{run}@{which}")
        assert pol.folder == run / which and pol.algorithm == "PPO"
        env = EntryGuidanceEnv(ENV_YAML)
        row, hist = run_episode(env, pol, case)
        assert row["n_steps"] > 50
        assert np.isfinite(row["J"]) and row["return"] == pytest.approx(-row["J"], rel=1e-9)
        assert len(hist["time_s"]) == row["n_steps"] + 1
    assert make_policy(f"ppo:{run}").name == f"ppo:{run}"
    assert make_policy(f"sb3:{run}").folder == run / "best"


def test_policy_normalises_like_vecnormalize(trained):
    """The JSON statistics, put into stable-baselines3's own VecNormalize, give the same
    normalised observations and actions as the loaded policy."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    run, _ = trained
    pol = make_policy(f"sb3:{run}@final")
    doc = json.loads((run / "final" / "normalization.json").read_text())
    vn = VecNormalize(
        DummyVecEnv([lambda: EntryGuidanceEnv(ENV_YAML)]), clip_obs=doc["obs"]["clip"]
    )
    vn.obs_rms.mean = np.array(doc["obs"]["mean"])
    vn.obs_rms.var = np.array(doc["obs"]["var"])
    assert doc["obs"]["count"] > 512  # statistics of the 512 training steps (2 envs), not fresh
    env = EntryGuidanceEnv(ENV_YAML)
    obs = np.stack([env.observation_space.sample() for _ in range(5)])
    np.testing.assert_allclose(pol.normalize(obs), vn.normalize_obs(obs), rtol=1e-6, atol=1e-6)
    a, _ = pol.predict(obs)
    b, _ = pol.policy.predict(vn.normalize_obs(obs), deterministic=True)
    np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-6)
    assert a.shape == (5, 1)


def test_manifest_verifies_the_finished_run(trained):
    run, _ = trained
    doc = verify_manifest(run, kind="train_run")
    assert doc["schema_version"] == 1 and doc["timesteps"] in (512, 1024)


# ------------------------------------------------------------------------- resume
def test_resume_continues(resumed):
    run, first = resumed
    s = _stats(run)
    assert s["timesteps"] == 1024
    assert s["resumed_from"] == 512
    assert s["timesteps_this_session"] == 512
    assert [x["timesteps"] for x in s["sessions"]] == [512, 1024]
    assert (run / _ck(1024) / "training_state.pt").is_file()
    assert latest_checkpoint(run)[1] == 1024
    curve = (run / "eval_curve.csv").read_text()
    assert curve.startswith(first["curve"])  # the first session's rows kept as they were
    ts = [int(ln.split(",")[0]) for ln in curve.strip().splitlines()[1:]]
    assert ts == [256, 512, 768, 1024]
    walls = [float(ln.split(",")[-1]) for ln in curve.strip().splitlines()[1:]]
    # wall_s is elapsed training time: the resumed session's rows count on from the first's
    assert walls == sorted(walls) and walls[2] > s["sessions"][0]["wall_s"]
    assert walls[-1] <= s["sessions"][0]["wall_s"] + s["sessions"][1]["wall_s"]
    assert json.loads((run / "final" / "policy.json").read_text())["num_timesteps"] == 1024
    cmds = (run / "commands.txt").read_text().splitlines()
    assert len(cmds) == 2 and "--resume" in cmds[1] and "--config" in cmds[0]  # appended
    verify_manifest(run, kind="train_run")


def test_resume_restores_weights_and_optimizer(tmp_path):
    """A checkpoint loaded into a freshly built model gives back the weights, the Adam moments
    and the step count (resume continues the optimisation, not a new one)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    from agents.policy_folder import load_training_state, save_policy_folder

    venv = make_vec_env("Pendulum-v1", n_envs=1, seed=0)
    a = PPO("MlpPolicy", venv, n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu",
            policy_kwargs={"net_arch": [8]})  # fmt: skip
    a.learn(128)
    save_policy_folder(tmp_path / "ck", a, training_state=True)
    b = PPO("MlpPolicy", venv, n_steps=64, batch_size=32, n_epochs=1, seed=1, device="cpu",
            policy_kwargs={"net_arch": [8]})  # fmt: skip
    load_training_state(tmp_path / "ck", b)
    assert b.num_timesteps == a.num_timesteps == 128 and b._n_updates == a._n_updates > 0
    for k, v in a.policy.state_dict().items():
        assert torch.equal(v, b.policy.state_dict()[k]), k
    sa, sb = a.policy.optimizer.state_dict(), b.policy.optimizer.state_dict()
    assert sa["state"].keys() == sb["state"].keys() and len(sa["state"]) > 0
    for i, st in sa["state"].items():
        assert torch.equal(st["exp_avg"], sb["state"][i]["exp_avg"])
        assert torch.equal(st["exp_avg_sq"], sb["state"][i]["exp_avg_sq"])


# ------------------------------------------------------------------------- faults
def _spawn_train(cfg: Path, run: Path, cwd: Path, extra=()):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    fo = (cwd / "stdout.txt").open("w")
    fe = (cwd / "stderr.txt").open("w")
    argv = [sys.executable, "-m", "entry_gym.cli", "train", *extra, "--no-progress"]
    proc = subprocess.Popen(argv, stdout=fo, stderr=fe, text=True, cwd=cwd, env=env)
    return proc, fo, fe


def _wait_for(proc, path: Path, timeout_s: float = 90) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not path.exists() and proc.poll() is None:
        time.sleep(0.2)


def _curve_steps(run: Path) -> list[int]:
    lines = (run / "eval_curve.csv").read_text().strip().splitlines()[1:]
    return [int(ln.split(",")[0]) for ln in lines]


def test_sigint_saves_and_resumes(tmp_path):
    cfg = write_config(tmp_path / "tiny.yaml")
    run = tmp_path / "run"
    argv = ["--config", str(cfg), "--timesteps", "200000", "--out", str(run)]
    proc, fo, fe = _spawn_train(cfg, run, tmp_path, argv)
    try:
        _wait_for(proc, run / _ck(256) / "manifest.json")
        assert proc.poll() is None, (tmp_path / "stderr.txt").read_text()
        assert (run / _ck(256)).is_dir(), "no first checkpoint within 90 s"
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=90)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        fo.close()
        fe.close()
    out, err = (tmp_path / "stdout.txt").read_text(), (tmp_path / "stderr.txt").read_text()
    assert proc.returncode == 0, (out, err)
    assert "--resume" in out and str(run) in out, out
    s = _stats(run)
    assert s["interrupted"] is True
    n = s["timesteps"]
    assert 256 <= n < 200000
    assert (run / "final" / "policy.json").is_file()
    assert latest_checkpoint(run)[1] == n
    assert not lock_path(run).exists()
    verify_manifest(run, kind="train_run")
    rc = main(["train", "--resume", str(run), "--timesteps", str(n + 300), "--no-progress"])
    assert rc == 0
    s2 = _stats(run)
    assert s2["resumed_from"] == n and s2["timesteps"] >= n + 300 and s2["interrupted"] is False
    ts = _curve_steps(run)
    assert ts == sorted(set(ts))


def test_sigkill_then_resume_breaks_the_stale_lock(tmp_path, capsys):
    """SIGKILL mid-training leaves a lock whose process is gone and no manifest; a new run
    into the folder is refused, --resume breaks the lock, continues from the newest intact
    checkpoint and the eval curve never repeats a step."""
    cfg = write_config(tmp_path / "tiny.yaml")
    run = tmp_path / "run"
    argv = ["--config", str(cfg), "--timesteps", "200000", "--out", str(run)]
    proc, fo, fe = _spawn_train(cfg, run, tmp_path, argv)
    try:
        _wait_for(proc, run / _ck(512) / "manifest.json")
        assert proc.poll() is None, (tmp_path / "stderr.txt").read_text()
        time.sleep(0.5)
        proc.kill()  # SIGKILL: no handler, no cleanup
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        fo.close()
        fe.close()
    assert proc.returncode == -signal.SIGKILL
    lock = json.loads(lock_path(run).read_text())
    assert lock["pid"] == proc.pid and lock["host"] and lock["started_utc"]
    assert not (run / "manifest.json").exists()  # the folder says it is incomplete
    before = _curve_steps(run)
    # a fresh run into the folder is refused; so is a --force-less one while locked
    assert main(["train", "--config", str(cfg), "--out", str(run), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "not empty" in err and len(err.strip().splitlines()) == 1
    ck = latest_checkpoint(run)
    assert ck is not None and ck[1] >= 512
    rc = main(["train", "--resume", str(run), "--timesteps", str(ck[1] + 512), "--no-progress"])
    assert rc == 0
    ts = _curve_steps(run)
    assert ts == sorted(set(ts)), ts  # no step twice
    assert ts[: len([t for t in before if t <= ck[1]])] == [t for t in before if t <= ck[1]]
    s = _stats(run)
    assert s["resumed_from"] == ck[1] and s["timesteps"] == ck[1] + 512
    assert [x["resumed_from"] for x in s["sessions"]] == [ck[1]]  # the killed one never wrote
    assert not lock_path(run).exists()
    verify_manifest(run, kind="train_run")


def test_live_lock_keeps_a_second_run_out(trained, capsys):
    run, _ = trained
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        lock_path(run).write_text(json.dumps({"pid": sleeper.pid, "host": socket.gethostname(),
                                              "started_utc": "now", "token": "x"}))  # fmt: skip
        rc = main(["train", "--resume", str(run), "--timesteps", "2048", "--no-progress"])
        err = capsys.readouterr().err
        assert rc == 2 and "in use by another run" in err and str(sleeper.pid) in err
        assert len(err.strip().splitlines()) == 1
        assert _stats(run)["timesteps"] in (512, 1024)  # untouched
    finally:
        sleeper.kill()
        sleeper.wait()
        lock_path(run).unlink()


def test_corrupt_newest_checkpoint_falls_back(trained, tmp_path, capsys):
    run0, _ = trained
    run = tmp_path / "copy"
    shutil.copytree(run0, run)
    newest = checkpoints(run)[0]
    w = newest[1] / "weights.safetensors"
    w.write_bytes(w.read_bytes()[:100])  # torn write
    older = checkpoints(run)[1][0]
    rc = main(["train", "--resume", str(run), "--timesteps", str(newest[0] + 256), "--no-progress"])
    assert rc == 0
    captured = capsys.readouterr()
    assert f"skipping checkpoint {newest[1].name}" in captured.err
    assert "weights.safetensors" in captured.err
    assert f"resuming from checkpoints/step_{older:012d}" in captured.out
    assert _stats(run)["resumed_from"] == older
    ts = _curve_steps(run)
    assert ts == sorted(set(ts))


def test_disk_full_during_training_is_one_line(trained, tmp_path, capsys, monkeypatch):
    """An injected ENOSPC when a file is replaced: exit 1, one line naming the file."""
    import errno

    import entry_gym.outdir as od

    run0, _ = trained
    run = tmp_path / "copy"
    shutil.copytree(run0, run)
    real = od.os.replace

    def full(src, dst):
        if str(dst).endswith("eval_curve.csv"):
            raise OSError(errno.ENOSPC, "No space left on device", str(dst))
        return real(src, dst)

    monkeypatch.setattr(od.os, "replace", full)
    rc = main(["train", "--resume", str(run), "--timesteps", "4096", "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(err) == 1, err
    assert err[0].startswith("entry-gym train: error:") and "No space left" in err[0]
    assert "eval_curve.csv" in err[0]
    assert not lock_path(run).exists()
    assert not list(run.glob(".eval_curve.csv.*.tmp"))  # no temporary left behind
    assert latest_checkpoint(run) is not None  # the checkpoints survive


# ------------------------------------------------------------------------- errors
def test_unknown_key_fails_with_config_error(tmp_path, capsys):
    from agents.config import load_train_config
    from entry_gym.config import ConfigError

    cfg = write_config(tmp_path / "bad.yaml", bogus_key=3)
    with pytest.raises(ConfigError, match="bogus_key"):
        load_train_config(cfg)
    rc = main(["train", "--config", str(cfg), "--out", str(tmp_path / "run"), "--no-progress"])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith("entry-gym train: error:") and "bogus_key" in err
    assert not (tmp_path / "run").exists()


def test_unknown_nested_key_fails(tmp_path, capsys):
    cfg = tiny_config()
    cfg["ppo"]["learning_rat"] = 1e-3
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(cfg))
    assert main(["train", "--config", str(p), "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    assert "learning_rat" in capsys.readouterr().err


def test_resume_missing_folder(tmp_path, capsys):
    rc = main(["train", "--resume", str(tmp_path / "nope"), "--no-progress"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "does not exist" in err and str(tmp_path / "nope") in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "nope").exists()


def test_resume_folder_that_is_not_a_run(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["train", "--resume", str(tmp_path / "empty"), "--no-progress"]) == 2
    assert "not a run folder" in capsys.readouterr().err


def test_train_without_config(capsys):
    assert main(["train", "--no-progress"]) == 2
    assert "--config is required" in capsys.readouterr().err


def test_missing_config_file(tmp_path, capsys):
    rc = main(["train", "--config", str(tmp_path / "nope.yaml"), "--no-progress"])
    assert rc == 2
    assert "nope.yaml" in capsys.readouterr().err


def test_command_txt_records_the_command_given_to_main(trained):
    run, _ = trained
    cmd = (run / "commands.txt").read_text().splitlines()[0]
    assert "train" in cmd and str(run) in cmd and "--no-progress" in cmd


OTHER_ALGOS = {"recurrent_ppo": "RecurrentPPO", "a2c": "A2C", "trpo": "TRPO", "sac": "SAC",
               "td3": "TD3", "ddpg": "DDPG", "tqc": "TQC", "crossq": "CrossQ"}  # fmt: skip


@pytest.mark.parametrize("algo", sorted(OTHER_ALGOS))
def test_other_algorithms_train_resume_and_load(algo, tmp_path):
    """algo: in the train config builds every stable-baselines3 / sb3-contrib algorithm for
    a continuous action (RecurrentPPO, A2C, TRPO, SAC, TD3, DDPG, TQC, CrossQ); their run
    folders hold the same policy folders, sb3: reads the algorithm from them, and --resume
    continues."""
    extra = {
        "algo": algo,
        "n_envs": 1,
        "lstm": {"lstm_hidden_size": 8},
        "off_policy": {
            "learning_starts": 32,
            "batch_size": 32,
            "buffer_size": 1000,
            "net_arch": [8, 8],
        },  # fmt: skip
        "eval": {"cases": str(EVAL_CASES), "n_cases": 1, "every_timesteps": 64},
        "checkpoint_every_timesteps": 64,
    }
    cfg = tiny_config(**extra)
    cfg["ppo"] = {"n_steps": 32, "net_arch": [8]}
    if algo in ("recurrent_ppo", "trpo"):  # A2C has neither a batch size nor epochs
        cfg["ppo"].update({"batch_size": 32, **({} if algo == "trpo" else {"n_epochs": 1})})
    on_policy = algo in ("recurrent_ppo", "a2c", "trpo")
    cfg.pop("off_policy" if on_policy else "ppo")  # a block the algorithm never reads is refused
    if algo != "recurrent_ppo":
        cfg.pop("lstm")
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    run = tmp_path / "run"
    argv = ["train", "--config", str(tmp_path / "c.yaml"), "--timesteps", "128"]
    assert main([*argv, "--out", str(run), "--no-progress"]) == 0
    assert main(["train", "--resume", str(run), "--timesteps", "192", "--no-progress"]) == 0
    want = OTHER_ALGOS[algo]
    pol = make_policy(f"sb3:{run}@final")
    assert pol.algorithm == want
    assert json.loads((run / "final" / "policy.json").read_text())["num_timesteps"] == 192
    assert _curve_steps(run) == [64, 128, 192]
    with pytest.raises(PolicySpecError, match=f"holds a {want} policy, not PPO"):
        make_policy(f"ppo:{run}")
    row, _ = run_episode(EntryGuidanceEnv(ENV_YAML), pol, read_case_file(EVAL_CASES)[0][0])
    assert np.isfinite(row["J"])


# ------------------------------------------------------------------ init_from (fine-tuning)
def _init_model(tmp_path, init_from, vecnorm=None, **extra):
    """A fresh model and VecNormalize built as train builds them, then init_from applied."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.config import load_train_config
    from agents.train import build_model, init_from_policy
    from entry_gym.envs import make_env

    cfg = load_train_config(write_config(tmp_path / "ft.yaml", init_from=init_from, **extra))
    venv = VecNormalize(make_vec_env(make_env, n_envs=2, seed=0, env_kwargs={"config": cfg.env},
                                     vec_env_cls=DummyVecEnv), **(vecnorm or {}))  # fmt: skip
    model = build_model(cfg, venv, tmp_path)
    return cfg, model, venv, init_from_policy(cfg.init_from, model, venv, "PPO")


def test_init_from_loads_weights_statistics_and_log_std(tmp_path):
    """init_from: the fresh model acts as the shipped policy (same deterministic actions on
    the same raw observations), carries its observation / return statistics, and log_std
    replaces only the exploration width."""
    init = {"policy": "pretrained:ppo_entry", "log_std": -2.8}
    ppo = {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "net_arch": [64, 64]}
    _, model, venv, folder = _init_model(tmp_path, init, ppo=ppo)
    src = make_policy("pretrained:ppo_entry")
    assert folder == src.folder
    norm = json.loads((src.folder / "normalization.json").read_text())
    np.testing.assert_array_equal(venv.obs_rms.mean, norm["obs"]["mean"])
    np.testing.assert_array_equal(venv.obs_rms.var, norm["obs"]["var"])
    assert venv.ret_rms.var == norm["reward"]["var"]
    assert float(model.policy.log_std.detach()[0]) == pytest.approx(-2.8)
    assert float(src.policy.log_std.detach()[0]) != pytest.approx(-2.8)
    env = EntryGuidanceEnv(ENV_YAML)
    obs, _ = env.reset(options={"case": read_case_file(EVAL_CASES)[0][0]})
    for _ in range(40):
        a_src, _ = src.predict(obs, deterministic=True)
        a_new, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
        np.testing.assert_allclose(a_new, a_src, rtol=0, atol=1e-6)
        obs, *_ = env.step(a_src)


def test_init_from_mismatch_is_one_line(tmp_path, capsys):
    """A network that does not fit, or a spec that names no trained policy: ConfigError (exit
    2) naming the key and the spec."""
    from entry_gym.config import ConfigError

    with pytest.raises(ConfigError, match=r"init_from.policy 'pretrained:ppo_entry'.*does not fit"):
        _init_model(tmp_path, {"policy": "pretrained:ppo_entry"})  # net_arch [16, 16]
    with pytest.raises(ConfigError, match=r"init_from.policy 'fixed:30'.*no trained policy"):
        _init_model(tmp_path, {"policy": "fixed:30"})
    cfg = write_config(tmp_path / "bad.yaml", init_from={"policy": "pretrained:nope"})
    rc = main(["train", "--config", str(cfg), "--out", str(tmp_path / "r"), "--no-progress"])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith("entry-gym train: error:") and "init_from.policy" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()  # refused before any write
    argv = ["train", "--config", str(tmp_path / "ft.yaml"), "--out", str(tmp_path / "r2"),
            "--init-from", "sb3:/nonexistent/run", "--no-progress"]  # fmt: skip
    assert main(argv) == 2
    assert "init_from.policy 'sb3:/nonexistent/run'" in capsys.readouterr().err
    assert not (tmp_path / "r2").exists()


def test_init_from_refuses_another_observation_normalisation(tmp_path):
    """The loaded network must see its inputs scaled as in training: a run without
    observation normalisation, or with another clip, is refused naming the key."""
    from entry_gym.config import ConfigError

    init = {"policy": "pretrained:ppo_entry"}
    ppo = {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "net_arch": [64, 64]}
    with pytest.raises(ConfigError, match=r"init_from.policy.*normalize.obs is false"):
        _init_model(tmp_path, init, vecnorm={"norm_obs": False}, ppo=ppo)
    with pytest.raises(ConfigError, match=r"init_from.policy.*normalize.clip_obs is 5"):
        _init_model(tmp_path, init, vecnorm={"clip_obs": 5.0}, ppo=ppo)


def test_init_from_flag_trains_from_the_shipped_policy(tmp_path):
    """--init-from sets init_from.policy; the run records it in resolved_config.yaml."""
    ppo = {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "net_arch": [64, 64]}
    cfg = write_config(tmp_path / "c.yaml", ppo=ppo, n_timesteps=128)
    run = tmp_path / "run"
    argv = ["train", "--config", str(cfg), "--out", str(run), "--init-from",
            "pretrained:ppo_entry", "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    resolved = yaml.safe_load((run / "resolved_config.yaml").read_text())
    assert resolved["init_from"] == {"policy": "pretrained:ppo_entry", "log_std": None}
    assert make_policy(f"sb3:{run}@final").observation_space.shape == (14,)


def test_v0_predicted_gate_env_with_shaping_trains_and_evaluates_unshaped(tmp_path):
    """A v0 config with ``predicted_gate`` and ``shaping:``: train wraps its envs in the
    predicted-gate shaping, while the eval curve's J is the env's own J (``best/``, saved at
    that evaluation and flown again on the same cases, gives the same number)."""
    from agents.episodes import fly_cases

    pg_env = REPO / "configs" / "env" / "entry_guidance_predicted_gate.yaml"
    cfg = write_config(tmp_path / "pg.yaml", env=str(pg_env), n_timesteps=256,
                       shaping={"weight": 1.0, "cap_km": 10.0})  # fmt: skip
    run = tmp_path / "run"
    assert main(["train", "--config", str(cfg), "--out", str(run), "--no-progress"]) == 0
    pol = make_policy(f"sb3:{run}@best")
    assert pol.observation_space.shape == (16,)
    with open(run / "eval_curve.csv") as f:
        last = list(csv.DictReader(f))[-1]
    assert int(last["timesteps"]) == 256
    from agents.config import load_train_config

    env_cfg = load_train_config(cfg).env
    rows, _ = fly_cases(pol, env_cfg, read_case_file(EVAL_CASES)[0][:2])
    assert float(last["J_mean"]) == pytest.approx(np.mean([r["J"] for r in rows]), rel=1e-12)


def test_shaping_on_a_plain_v0_env_is_a_config_error(tmp_path, capsys):
    cfg = write_config(tmp_path / "bad.yaml", shaping={"weight": 1.0})
    rc = main(["train", "--config", str(cfg), "--out", str(tmp_path / "r"), "--no-progress"])
    assert rc == 2
    assert "needs the env option predicted_gate" in capsys.readouterr().err


def test_settings_an_algorithm_does_not_take_are_refused_and_algo_kwargs_pass_through(tmp_path):
    """A block setting set away from its default that the algorithm does not take fails
    naming it (never silently ignored); ``algo_kwargs`` reaches the constructor (TQC's
    quantiles, into the model and its resolved config) and refuses unknown or doubled keys."""
    from agents.config import load_train_config
    from agents.train import build_model
    from entry_gym.config import ConfigError
    from entry_gym.envs import make_env

    def build(**extra):
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import DummyVecEnv

        raw = tiny_config(**extra)
        if raw.get("algo") in ("sac", "td3", "ddpg", "tqc", "crossq"):
            raw.pop("ppo")  # the off-policy algorithms read off_policy: only
        (tmp_path / "a.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
        cfg = load_train_config(tmp_path / "a.yaml")
        venv = make_vec_env(make_env, n_envs=1, seed=0, env_kwargs={"config": cfg.env},
                            vec_env_cls=DummyVecEnv)  # fmt: skip
        return build_model(cfg, venv, tmp_path)

    with pytest.raises(ConfigError, match=r"ppo\.clip_range: A2C has no clip_range"):
        build(algo="a2c", ppo={"clip_range": 0.1})
    with pytest.raises(ConfigError, match=r"off_policy\.tau: CrossQ has no tau"):
        build(algo="crossq", off_policy={"tau": 0.01})
    with pytest.raises(ConfigError, match=r"off_policy\.action_noise_std: not applied for SAC"):
        build(algo="sac", off_policy={"action_noise_std": 0.3})
    with pytest.raises(ConfigError, match=r"algo_kwargs\.n_quantile: not a setting of TQC"):
        build(algo="tqc", algo_kwargs={"n_quantile": 5})
    with pytest.raises(ConfigError, match=r"algo_kwargs\.gamma: already set by off_policy"):
        build(algo="tqc", algo_kwargs={"gamma": 0.9})
    with pytest.raises(ConfigError, match=r"policy_kwargs\.net_arch: set it in off_policy"):
        build(algo="tqc", algo_kwargs={"policy_kwargs": {"net_arch": [4]}})
    with pytest.raises(ConfigError, match=r"policy_kwargs\.lstm_hidden_size: set it in lstm"):
        build(algo="recurrent_ppo", ppo={"n_steps": 64},
              algo_kwargs={"policy_kwargs": {"lstm_hidden_size": 4}})  # fmt: skip
    with pytest.raises(ConfigError, match=r"algo_kwargs\.seed: set by train itself"):
        build(algo="sac", algo_kwargs={"seed": 3})
    sac = build(algo="sac", off_policy={"net_arch": [8]},  # SAC's own log-std (gSDE) passes
                algo_kwargs={"use_sde": True, "policy_kwargs": {"log_std_init": -2.0}})  # fmt: skip
    assert sac.use_sde and float(sac.policy.actor.log_std.detach().mean()) == -2.0
    model = build(algo="tqc", off_policy={"net_arch": [8]},
                  algo_kwargs={"top_quantiles_to_drop_per_net": 3,
                               "policy_kwargs": {"n_quantiles": 7}})  # fmt: skip
    assert model.top_quantiles_to_drop_per_net == 3
    assert model.policy.critic.quantiles_total == 7 * model.policy.critic.n_critics
    trpo = build(algo="trpo", ppo={"n_steps": 64})  # None leaves TRPO's own target_kl
    assert trpo.target_kl == 0.01 and trpo.gamma == 0.999
    with pytest.raises(ConfigError, match=r"algo_kwargs\.self: not a setting of SAC"):
        build(algo="sac", algo_kwargs={"self": 1})
    with pytest.raises(
        ConfigError,
        match=r"SAC refused its settings with the off_policy: block, algo_kwargs\.ent_coef",
    ):
        build(algo="sac", algo_kwargs={"ent_coef": "lots"})


def test_a_block_the_algorithm_never_reads_is_refused(tmp_path, capsys):
    """ppo: settings with an off-policy algorithm (or off_policy: with an on-policy one, lstm:
    with anything but recurrent_ppo) would be ignored: the config is refused, naming the
    field; algo_kwargs reads a number's spelling as a number and leaves other strings."""
    from agents.config import TrainConfig

    for algo, extra, field in (("sac", {"ppo": {"learning_rate": 1e-4}}, "ppo.learning_rate"),
                               ("ppo", {"off_policy": {"tau": 0.01}}, "off_policy.tau"),
                               ("a2c", {"lstm": {"lstm_hidden_size": 8}},
                                "lstm.lstm_hidden_size")):  # fmt: skip
        cfg = tiny_config(algo=algo, **extra)
        if algo == "sac":
            cfg["ppo"] = {"learning_rate": 1e-4}
        (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
        rc = main(["train", "--config", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "r"),
                   "--no-progress"])  # fmt: skip
        err = capsys.readouterr().err
        assert rc == 2 and f"{field}: algo {algo} does not read" in err
        assert not (tmp_path / "r").exists()
    kw = TrainConfig(algo="sac", algo_kwargs={"a": "1e-5", "b": "inf", "c": "1_000",
                                              "d": "+inf", "e": "-.5"}).algo_kwargs  # fmt: skip
    assert kw == {"a": 1e-5, "b": "inf", "c": "1_000", "d": "+inf", "e": -0.5}
