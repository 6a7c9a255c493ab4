"""agents.campaign: backends give bit-identical per-case rows; resume; batching; train seeds; tune.

Ray tests share one local 2-CPU Ray (``ray_local`` in conftest.py). The process and Ray
backends pay a few seconds of worker start (imports, numba cache load) per pool.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents import campaign
from agents.campaign import run_evaluation
from agents.cli import _env_config
from entry_gym.cli import main
from entry_gym.envs import campaign_cases
from entry_gym.errors import InputError

REPO = Path(__file__).resolve().parents[2]
PPO = f"ppo:{REPO / 'agents' / 'pretrained' / 'ppo_entry'}"
SPECS = ["fixed:15", PPO, "pc"]
ENV_CFG = _env_config(None)
N, K = 5, 2  # 5 cases in chunks of 2: 3 chunks per policy, the last one short


def _run(out, **kw):
    kw.setdefault("seed", 3)
    kw.setdefault("n_cases", N)
    kw.setdefault("chunk_size", K)
    return run_evaluation(kw.pop("specs", SPECS), ENV_CFG, out, progress=False, **kw)


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("serial"))


def test_serial_rows_are_the_cases_of_seed_index(serial):
    rows, hist, cases = serial
    assert cases == campaign_cases(ENV_CFG, 3, 0, N)
    assert list(rows) == SPECS
    for spec in SPECS:
        assert len(rows[spec]) == N and len(hist[spec]) == N
        assert all(np.isfinite(r["J"]) for r in rows[spec])
    # a chunk's rows are those of flying its cases directly
    from agents.evaluate import fly_cases
    from agents.policies import make_policy

    direct, _ = fly_cases(make_policy("fixed:15"), ENV_CFG, cases[2:4])
    assert json.loads(json.dumps(direct)) == rows["fixed:15"][2:4]


def test_process_backend_is_bit_identical_to_serial(serial, tmp_path):
    rows, _, cases = _run(tmp_path, backend="process", workers=2)
    assert cases == serial[2]
    assert rows == serial[0]  # every float of every row, every policy (PPO and PC included)


def test_ray_backend_is_bit_identical_to_serial(serial, tmp_path, ray_local):
    rows, _, cases = _run(tmp_path, backend="ray")
    assert cases == serial[2]
    assert rows == serial[0]
    try:
        from ray._common.usage import usage_lib
    except ImportError:  # Ray < 2.50
        from ray._private.usage import usage_lib
    assert not usage_lib.usage_stats_enabled()  # nothing reported over the network


def test_chunk_files_and_plan(serial, tmp_path):
    _run(tmp_path, specs=["fixed:15"])
    names = sorted(p.name for p in (tmp_path / "chunks").iterdir())
    assert names == ["p000_c0000000.json", "p000_c0000001.json", "p000_c0000002.json"]
    plan = json.loads((tmp_path / "campaign.json").read_text())
    assert plan["cases"] == {"seed": 3, "n": N} and plan["chunk_size"] == K
    assert plan["batch_size"] == K
    doc = json.loads((tmp_path / "chunks" / "p000_c0000002.json").read_text())
    assert (doc["start"], doc["stop"]) == (4, 5) and len(doc["rows"]) == 1
    assert doc["rows"] == serial[0]["fixed:15"][4:]


def test_interrupted_campaign_resumes_where_it_stopped(serial, tmp_path, monkeypatch):
    flown = []
    real = campaign.run_chunk

    def failing(task):
        if len(flown) == 2:
            raise KeyboardInterrupt
        flown.append(task["key"])
        return real(task)

    monkeypatch.setattr(campaign, "run_chunk", failing)
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path, specs=["fixed:15"])
    assert len(list((tmp_path / "chunks").glob("*.json"))) == 2
    assert not list((tmp_path / "chunks").glob(".*tmp*"))  # no torn temporary left
    flown.clear()
    monkeypatch.setattr(campaign, "run_chunk", lambda t: flown.append(t["key"]) or real(t))
    rows, _, _ = _run(tmp_path, specs=["fixed:15"], resume=True)
    assert flown == ["p000_c0000002"]  # only the missing chunk
    assert rows["fixed:15"] == serial[0]["fixed:15"]
    flown.clear()
    _run(tmp_path, specs=["fixed:15"])  # no --resume: the folder's campaign starts over
    assert len(flown) == 3


def test_resume_refuses_another_campaign(tmp_path):
    _run(tmp_path, specs=["fixed:15"])
    with pytest.raises(InputError, match="'chunk_size' differs.*drop --resume"):
        _run(tmp_path, specs=["fixed:15"], chunk_size=3, resume=True)
    with pytest.raises(InputError, match="'cases' differs"):
        _run(tmp_path, specs=["fixed:15"], seed=4, resume=True)


def test_batched_and_unbatched_inference(tmp_path):
    """Fixed banks: identical bits. The network: one forward pass over the batch rounds
    differently from one per case (float32 BLAS), and the closed loop carries that rounding
    to the end: per case |dJ| <= 0.02 and |d miss| <= 20 m (measured on 200 cases: 0.0066
    and 8.3 m; an action perturbed by 1e-7 relative moves J as much)."""
    specs = ["fixed:15", PPO]
    kw = {"specs": specs, "seed": 5, "n_cases": 6, "chunk_size": 6}
    batched, _, _ = _run(tmp_path / "b", **kw)
    single, _, _ = _run(tmp_path / "s", batch_size=1, **kw)
    assert batched["fixed:15"] == single["fixed:15"]
    b, s = batched[PPO], single[PPO]
    assert [r["outcome"] for r in b] == [r["outcome"] for r in s]
    dj = np.abs([x["J"] - y["J"] for x, y in zip(b, s, strict=True)])
    dm = np.abs(
        [x["abs_altitude_miss_m"] - y["abs_altitude_miss_m"] for x, y in zip(b, s, strict=True)]
    )
    assert dj.max() <= 0.02 and dm.max() <= 20.0


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"chunk_size": 0}, "--chunk-size 0 must be >= 1"),
        ({"batch_size": 3}, r"--batch-size 3 must lie in \[1, --chunk-size 2\]"),
        ({"backend": "mpi"}, "--backend 'mpi' is not one of serial, process, ray"),
        ({"backend": "process", "address": "auto"}, "--address 'auto' needs --backend ray"),
        ({"backend": "process", "workers": 0}, "--workers 0 must be >= 1"),
    ],
)
def test_bad_campaign_options(tmp_path, kw, match):
    with pytest.raises(InputError, match=match):
        _run(tmp_path, specs=["fixed:15"], **kw)


def test_cli_evaluate_resume_after_ctrl_c(tmp_path, monkeypatch, capsys):
    """evaluate --resume writes OUT in place: Ctrl-C leaves the stored chunks (no manifest);
    the same command again flies only the rest and writes the manifest last."""
    from entry_gym.outdir import verify_manifest

    out = tmp_path / "mc"
    argv = ["evaluate", "--policy", "fixed:15", "--episodes", "5", "--seed", "3",
            "--chunk-size", "2", "--out", str(out), "--no-plots", "--no-progress",
            "--resume"]  # fmt: skip
    real = campaign.run_chunk
    flown = []

    def interrupted(task):
        if flown:
            raise KeyboardInterrupt
        flown.append(task["key"])
        return real(task)

    monkeypatch.setattr(campaign, "run_chunk", interrupted)
    assert main(argv) == 130
    assert [p.name for p in (out / "chunks").iterdir()] == ["p000_c0000000.json"]
    assert not (out / "manifest.json").exists()
    monkeypatch.setattr(campaign, "run_chunk", lambda t: flown.append(t["key"]) or real(t))
    assert main(argv) == 0
    assert flown == ["p000_c0000000", "p000_c0000001", "p000_c0000002"]
    verify_manifest(out, kind="evaluation")
    with (out / "episodes.csv").open() as fh:
        assert len(list(csv.reader(fh))) == 1 + 5
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "x.txt").write_text("x")
    capsys.readouterr()
    assert main([*argv[:-4], str(tmp_path / "other"), *argv[-3:]]) == 2
    assert "holds no campaign.json" in capsys.readouterr().err


def test_cli_evaluate_ray_backend_matches_serial(tmp_path, capsys, ray_local):
    def run(name, *extra):
        argv = ["evaluate", "--policy", "fixed:0", "--policy", "fixed:45", "--episodes", "4",
                "--seed", "2", "--chunk-size", "3", "--out", str(tmp_path / name),
                "--no-plots", "--no-progress", *extra]  # fmt: skip
        assert main(argv) == 0
        with (tmp_path / name / "episodes.csv").open() as fh:
            return list(csv.reader(fh))

    serial_rows = run("serial")
    assert run("ray", "--backend", "ray") == serial_rows  # joins the session's local Ray
    assert "backend ray" in capsys.readouterr().out
    rc = main(["evaluate", "--episodes", "4", "--batch-size", "0", "--out", str(tmp_path / "x"),
               "--no-plots", "--no-progress"])  # fmt: skip
    assert rc == 2
    assert "--batch-size 0 must lie in [1, --chunk-size 100]" in capsys.readouterr().err


# ------------------------------------------------------------------------- training at scale
def _tiny_train_config(path: Path) -> Path:
    cfg = {
        "kind": "train",
        "name": "tiny",
        "env": str(REPO / "configs" / "env" / "entry_guidance.yaml"),
        "n_envs": 2,
        "n_timesteps": 256,
        "seed": 0,
        "ppo": {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "net_arch": [16, 16]},
        "eval": {
            "cases": str(REPO / "agents" / "cases" / "dispersed_eval_100.json"),
            "n_cases": 2,
            "every_timesteps": 128,
        },  # fmt: skip
        "checkpoint_every_timesteps": 256,
    }
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


def test_train_seeds_process_backend(tmp_path):
    cfg = _tiny_train_config(tmp_path / "tiny.yaml")
    out = tmp_path / "sweep"
    argv = ["train", "--config", str(cfg), "--seeds", "0", "1", "--backend", "process",
            "--workers", "2", "--out", str(out), "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    curves = []
    for s in (0, 1):
        run = out / f"seed_{s}"
        names = ("final/policy.json", "best/policy.json", "resolved_config.yaml", "commands.txt",
                 "eval_curve.csv", "train_stats.json", "manifest.json")  # fmt: skip
        for name in names:
            assert (run / name).is_file(), (s, name)
        assert yaml.safe_load((run / "resolved_config.yaml").read_text())["seed"] == s
        with (run / "eval_curve.csv").open() as fh:
            curves.append([float(r["J_mean"]) for r in csv.DictReader(fh)])
    with (out / "learning_curve.csv").open() as fh:
        agg = list(csv.DictReader(fh))
    assert [int(r["timesteps"]) for r in agg] == [128, 256]
    c = np.array(curves)
    np.testing.assert_allclose([float(r["J_mean_mean"]) for r in agg], c.mean(0), rtol=1e-12)
    np.testing.assert_allclose([float(r["J_mean_std"]) for r in agg], c.std(0, ddof=1),
                               rtol=1e-9, atol=1e-15)  # fmt: skip
    assert (out / "learning_curve.png").read_bytes()[:4] == b"\x89PNG"
    assert c[0].tolist() != c[1].tolist()  # two seeds, two different runs
    stamp = (out / "seed_0" / "train_stats.json").read_text()
    assert main(argv) == 0  # finished seeds are kept, not retrained
    assert (out / "seed_0" / "train_stats.json").read_text() == stamp


def test_tune_on_ray(tmp_path, ray_local):
    cfg = _tiny_train_config(tmp_path / "tiny.yaml")
    out = tmp_path / "tune"
    argv = ["tune", "--config", str(cfg), "--trials", "2", "--backend", "ray", "--out",
            str(out), "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    best = json.loads((out / "best_trial.json").read_text())
    with (out / "trials.csv").open() as fh:
        trials = list(csv.DictReader(fh))
    assert [t["state"] for t in trials] == ["COMPLETE", "COMPLETE"]
    values = [float(t["value"]) for t in trials]
    assert best["value"] == min(values)
    for t in trials:
        assert float(t["value"]) == campaign.best_eval_J(Path(t["run"]))
        assert (Path(t["run"]) / "final" / "policy.json").is_file()
    doc = yaml.safe_load((out / "best_config.yaml").read_text())
    assert doc["ppo"]["learning_rate"] == pytest.approx(best["params"]["learning_rate"])
    from agents.train import load_train_config

    assert load_train_config(out / "best_config.yaml").ppo.learning_rate == pytest.approx(
        best["params"]["learning_rate"]
    )
    assert (out / "optuna_journal.log").is_file()
    assert main([*argv[:4], "3", *argv[5:]]) == 0  # the journal continues: one more trial
    with (out / "trials.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) == 3


def test_tune_refuses_an_algorithm_whose_settings_it_does_not_search(tmp_path):
    """tune samples PPO's settings into ppo:; for another algorithm every trial would fail
    (A2C has no clip_range) or train one and the same settings: refused before any trial."""
    from agents.campaign import tune
    from agents.config import TrainConfig
    from entry_gym.errors import InputError

    with pytest.raises(InputError, match="the config's algo is 'a2c'"):
        tune(TrainConfig(algo="a2c"), 1, tmp_path / "t", progress=False)
    assert not (tmp_path / "t").exists()
