"""Training (stable-baselines3 / sb3-contrib) with safe checkpoints, evaluation on frozen cases,
clean Ctrl-C and resume.

Run folder layout (every policy folder in the format of :mod:`agents.policy_folder`)::

    RUN/
      resolved_config.yaml  commands.txt  version.txt     how to repeat the run (commands.txt:
                                                          one line per session, appended)
      final/                                              the policy at the end of the last session
      best/                                               best mean J on the evaluation cases
      checkpoints/step_<steps>/                           policy + optimizer state, for --resume
      eval_curve.csv  eval_curve.png                      evaluation after every eval interval
                                                          (wall_s: elapsed training seconds)
      train_stats.json                                    wall and CPU time, frames/s, env share
      tb/                                                 TensorBoard logs
      manifest.json                                       written last: the run is complete

The folder is locked while training (:class:`entry_gym.outdir.RunFolder`); every file is
replaced atomically, so a SIGKILL leaves the previous version of each; the manifest is removed
when a session starts and written when it ends. SIGINT (Ctrl-C) stops at the next environment
step and saves a checkpoint, the final policy and the statistics. ``--resume RUN`` continues
from the newest intact checkpoint (a corrupt newer one is reported and skipped), drops eval-curve
rows past that checkpoint (they are flown again), so the curve never repeats a step.
"""

from __future__ import annotations

import csv
import inspect
import io
import json
import re
import signal
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import yaml

from agents.config import TrainConfig, load_train_config
from agents.policy_folder import (
    POLICY_FILE,
    TRAIN_STATE_FILE,
    apply_normalization,
    load_training_state,
    save_policy_folder,
)
from entry_gym.config import ConfigError, validate
from entry_gym.errors import RunError
from entry_gym.outdir import (
    MANIFEST,
    RunFolder,
    append_line,
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    recover_dir,
    verify_manifest,
)

CKPT_RE = re.compile(r"^step_(\d+)$")
#: miss_*: the judged miss (``agents.episodes.requirement_columns``: the deploy miss on v1, the
#: landing miss on the range variant, the gate altitude miss on v0) over the successful runs
CURVE_FIELDS = ("timesteps", "J_mean", "J_median", "J_p95", "miss_mean_m", "miss_p95_m",
                "failed", "wall_s")  # fmt: skip
#: the train config's ``algo:`` -> the algorithm's name (:data:`agents.policy_folder.ALGORITHMS`)
SB3_NAMES = {"ppo": "PPO", "recurrent_ppo": "RecurrentPPO", "a2c": "A2C", "trpo": "TRPO",
             "sac": "SAC", "td3": "TD3", "ddpg": "DDPG", "tqc": "TQC",
             "crossq": "CrossQ"}  # fmt: skip
#: block settings that go into ``policy_kwargs`` or the action noise, not the constructor
_POLICY_SETTINGS = ("net_arch", "activation", "log_std_init", "ortho_init", "action_noise_std")
#: constructor keywords train sets itself (not through a block or ``algo_kwargs``)
_RESERVED = ("policy", "env", "seed", "device", "tensorboard_log", "verbose", "action_noise",
             "_init_setup_model")  # fmt: skip


class TimedEnv(gym.Wrapper):
    """Accumulates the wall time spent inside ``step`` and ``reset`` (class-level counter)."""

    seconds = 0.0

    def step(self, action):
        t = time.perf_counter()
        out = self.env.step(action)
        TimedEnv.seconds += time.perf_counter() - t
        return out

    def reset(self, **kw):
        t = time.perf_counter()
        out = self.env.reset(**kw)
        TimedEnv.seconds += time.perf_counter() - t
        return out


class LivePolicy:
    """The policy being trained, with the current observation normalisation, as predict()."""

    def __init__(self, model, vecnorm) -> None:
        self.model = model
        self.vecnorm = vecnorm
        # a recurrent policy needs its state carried case by case (evaluate flies it serially)
        self.recurrent = hasattr(model.policy, "lstm_actor")

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float32)
        if self.vecnorm is not None and self.vecnorm.norm_obs:
            obs = self.vecnorm.normalize_obs(obs)
        return self.model.predict(
            obs, state=state, episode_start=episode_start, deterministic=deterministic
        )


# ----------------------------------------------------------------------------- eval curve
def read_curve(run: Path) -> list[dict]:
    curve = run / "eval_curve.csv"
    if not curve.is_file():
        return []
    try:
        with curve.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise RunError(f"{str(curve)!r} is unreadable ({err})") from None
    good = []
    for r in rows:  # a torn last row (from a pre-atomic version) is dropped
        try:
            float(r["J_mean"])
            int(r["timesteps"])
            good.append(r)
        except (KeyError, TypeError, ValueError):
            continue
    return good


def write_curve(run: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(CURVE_FIELDS), extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow(r)
    atomic_write_text(run / "eval_curve.csv", buf.getvalue())


def _policy_json(folder: Path) -> dict:
    try:
        return json.loads((folder / POLICY_FILE).read_text())
    except (OSError, ValueError):
        return {}


def _make_callbacks(cfg: TrainConfig, run: Path, eval_cases: list[dict], stop_flag: dict):
    from stable_baselines3.common.callbacks import BaseCallback

    from agents.episodes import fly_cases

    resolved = cfg.model_dump()

    class EvalOnCases(BaseCallback):
        """Evaluate on the frozen cases every ``every_timesteps``; keep the best model."""

        def __init__(self) -> None:
            super().__init__()
            self.next_eval = 0
            self.best = np.inf
            self.t0 = time.perf_counter()
            self.wall_before = 0.0

        def _init_callback(self) -> None:
            # elapsed training seconds: this session's plus the earlier sessions' (a resume)
            self.t0 = time.perf_counter()
            stats = run / "train_stats.json"
            if stats.is_file():
                sessions = json.loads(stats.read_text()).get("sessions", [])
                self.wall_before = float(sum(x.get("wall_s", 0.0) for x in sessions))
            every = cfg.eval.every_timesteps
            # the callback's own num_timesteps is only set on the first step: use the model's
            self.next_eval = (self.model.num_timesteps // every + 1) * every
            self.rows = read_curve(run)
            best = _policy_json(run / "best").get("eval", {}).get(cfg.eval.select)
            self.best = float(best) if isinstance(best, int | float) else np.inf

        def evaluate(self) -> None:
            pol = LivePolicy(self.model, self.model.get_vec_normalize_env())
            rows, _ = fly_cases(pol, cfg.env, eval_cases)
            j = np.array([r["J"] for r in rows])
            miss = np.array([r["miss_m"] for r in rows], dtype=float)
            miss = miss[np.isfinite(miss)]
            failed = sum(r["outcome"] != "gate" for r in rows)
            rec = {
                "timesteps": int(self.num_timesteps),
                "J_mean": float(j.mean()),
                "J_median": float(np.median(j)),
                "J_p95": float(np.percentile(j, 95)),
                "miss_mean_m": float(miss.mean()) if miss.size else float("nan"),
                "miss_p95_m": float(np.percentile(miss, 95)) if miss.size else float("nan"),
                "failed": int(failed),
                "wall_s": self.wall_before + time.perf_counter() - self.t0,
            }
            self.rows = [r for r in self.rows if int(r["timesteps"]) < rec["timesteps"]]
            self.rows.append(rec)
            write_curve(run, self.rows)
            for k in ("J_mean", "J_p95", "miss_p95_m", "failed"):
                self.logger.record(f"eval/{k}", rec[k])
            # the selection score; a failed ending disqualifies a miss-based one
            score = rec[cfg.eval.select]
            if cfg.eval.select != "J_mean" and rec["failed"]:
                score = np.inf
            if score < self.best:
                self.best = score
                save_policy_folder(run / "best", self.model, self.model.get_vec_normalize_env(),
                                   config=resolved, extra={"eval": rec})  # fmt: skip

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_eval:
                self.evaluate()
                self.next_eval += cfg.eval.every_timesteps
            return True

    class Checkpoint(BaseCallback):
        """A resumable policy folder every ``checkpoint_every_timesteps``."""

        def _init_callback(self) -> None:
            every = cfg.checkpoint_every_timesteps
            self.next_ckpt = (self.model.num_timesteps // every + 1) * every

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_ckpt:
                save_checkpoint(run, self.model, resolved)
                self.next_ckpt += cfg.checkpoint_every_timesteps
            return True

    class StopOnSignal(BaseCallback):
        def _on_step(self) -> bool:
            return not stop_flag["stop"]

    return [StopOnSignal(), Checkpoint(), EvalOnCases()]


def save_checkpoint(run: Path, model, resolved: dict) -> Path:
    return save_policy_folder(
        run / "checkpoints" / f"step_{model.num_timesteps:012d}", model,
        model.get_vec_normalize_env(), config=resolved, training_state=True,
    )  # fmt: skip


def checkpoints(run: Path) -> list[tuple[int, Path]]:
    """Every checkpoint folder of ``run`` as (steps, path), newest first."""
    ck = run / "checkpoints"
    out = []
    for p in ck.iterdir() if ck.is_dir() else []:
        m = CKPT_RE.match(p.name)
        if m and p.is_dir():
            out.append((int(m.group(1)), p))
    return sorted(out, reverse=True)


def latest_checkpoint(run: Path, report=None) -> tuple[Path, int] | None:
    """The newest intact checkpoint (folder, steps); corrupt newer ones are reported and skipped.

    ``report``: called with one line per skipped checkpoint (default: print to stderr).
    """
    say = report or (lambda msg: print(msg, file=sys.stderr))
    for steps, path in checkpoints(run):
        try:
            verify_manifest(path, kind="policy")
            if not (path / TRAIN_STATE_FILE).is_file():
                raise RunError(f"{str(path / TRAIN_STATE_FILE)!r} is missing")
        except RunError as err:
            say(f"warning: skipping checkpoint {path.name}: {err}")
            continue
        return path, steps
    return None


def plot_eval_curve(run: Path) -> Path | None:
    rows = read_curve(run)
    if not rows:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ts = np.array([float(r["timesteps"]) for r in rows])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    axes[0].plot(ts, [float(r["J_mean"]) for r in rows], "o-", label="mean J")
    axes[0].plot(ts, [float(r["J_p95"]) for r in rows], "s--", label="p95 J")
    axes[0].set_ylabel("J on the evaluation cases")
    axes[1].plot(ts, [float(r["miss_p95_m"]) for r in rows], "o-", color="tab:red")
    axes[1].set_ylabel("p95 judged miss [m]")
    axes[1].set_yscale("log")
    for ax in axes:
        ax.set_xlabel("timesteps")
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, dpi=110, format="png")
    plt.close(fig)
    return atomic_write_bytes(run / "eval_curve.png", buf.getvalue())


def _block_kwargs(block, cls, where: str) -> dict:
    """The constructor keywords of ``cls`` that the settings block ``block`` gives (its
    values, None meaning the algorithm's own default); a setting away from its default that
    ``cls`` does not take is a ConfigError (it would be silently ignored)."""
    from agents.config import changed_fields

    params = _constructor_params(cls)
    changed = set(changed_fields(block))
    kw = {}
    for name, value in block.model_dump().items():
        if name in _POLICY_SETTINGS:
            continue
        if name in params:
            if value is not None:
                kw[name] = value
        elif name in changed:
            raise ConfigError(f"train config: {where}.{name}: {cls.__name__} has no {name} "
                              f"(remove it, or pick an algorithm that takes it)")  # fmt: skip
    return kw


def _constructor_params(cls) -> set[str]:
    """The keyword names of ``cls``'s constructor (without ``self``)."""
    return set(inspect.signature(cls.__init__).parameters) - {"self"}


def _check_policy_setting(block, key: str, applies: bool, algo: str, where: str,
                          why: str) -> None:  # fmt: skip
    from agents.config import changed_fields

    if not applies and key in changed_fields(block):
        raise ConfigError(f"train config: {where}.{key}: not applied for {algo} ({why})")


def build_model(cfg: TrainConfig, venv, run: Path):
    """A fresh SB3 / sb3-contrib model for ``cfg.algo`` on ``venv``: the block's settings the
    algorithm takes (``ppo:`` for the on-policy algorithms, ``off_policy:`` for the others),
    then ``algo_kwargs``.

    Raises:
        ConfigError: a setting the algorithm does not take, or an ``algo_kwargs`` key that is
            not its constructor's, or given twice.
    """
    import torch

    from agents.config import ON_POLICY_ALGOS
    from agents.policy_folder import algorithm_class

    name = SB3_NAMES[cfg.algo]
    cls = algorithm_class(name, "train config: algo")
    common = {"seed": cfg.seed, "device": "cpu", "tensorboard_log": str(run / "tb"), "verbose": 0}
    on_policy = cfg.algo in ON_POLICY_ALGOS
    where = "ppo" if on_policy else "off_policy"
    block = cfg.ppo if on_policy else cfg.off_policy
    kw = _block_kwargs(block, cls, where)
    act = torch.nn.Tanh if block.activation == "tanh" else torch.nn.ReLU
    pk: dict = {"net_arch": list(block.net_arch), "activation_fn": act}
    if on_policy:
        pk.update({"log_std_init": block.log_std_init, "ortho_init": block.ortho_init})
        if cfg.algo == "recurrent_ppo":
            pk.update(cfg.lstm.model_dump())
    else:
        noisy = cfg.algo in ("td3", "ddpg")  # deterministic actors explore by action noise
        why = "only td3 and ddpg, deterministic actors, get action noise; the others explore"
        _check_policy_setting(block, "action_noise_std", noisy, name, where, why + " by sampling")
        if noisy and block.action_noise_std > 0:
            from stable_baselines3.common.noise import NormalActionNoise

            n = venv.action_space.shape[0]
            kw["action_noise"] = NormalActionNoise(np.zeros(n),
                                                   block.action_noise_std * np.ones(n))  # fmt: skip
    params = _constructor_params(cls)
    for key, value in cfg.algo_kwargs.items():
        if key == "policy_kwargs":
            if not isinstance(value, dict):
                raise ConfigError("train config: algo_kwargs.policy_kwargs must be a mapping")
            clash = sorted(set(value) & set(pk))  # what the blocks set (lstm: for RecurrentPPO)
            if clash:
                block_of = "lstm" if clash[0] in type(cfg.lstm).model_fields else where
                raise ConfigError(f"train config: algo_kwargs.policy_kwargs.{clash[0]}: set it "
                                  f"in {block_of}: (net_arch, activation, ...)")  # fmt: skip
            pk.update(value)
            continue
        if key in _RESERVED:
            raise ConfigError(f"train config: algo_kwargs.{key}: set by train itself (seed: "
                              "the config's seed)")  # fmt: skip
        if key not in params:
            takes = sorted(params - set(_RESERVED) - {"policy_kwargs"})
            raise ConfigError(f"train config: algo_kwargs.{key}: not a setting of {name} "
                              f"(it takes {', '.join(takes)})")  # fmt: skip
        if key in kw:
            raise ConfigError(f"train config: algo_kwargs.{key}: already set by {where}.{key} "
                              f"(set it there)")  # fmt: skip
        kw[key] = value
    policy = "MlpLstmPolicy" if cfg.algo == "recurrent_ppo" else "MlpPolicy"
    try:  # cross-setting checks of the algorithm (PPO: n_steps * n_envs > 1, ...)
        return cls(policy, venv, policy_kwargs=pk, **kw, **common)
    except (TypeError, ValueError, AssertionError) as err:
        given = ", ".join([f"the {where}: block", *(f"algo_kwargs.{k}" for k in cfg.algo_kwargs)])
        raise ConfigError(
            f"train config: {name} refused its settings with {given} ({err})"
        ) from None


def read_init_policy(init):
    """The trained policy ``init.policy`` names (an :class:`agents.policy_folder.SB3Policy`).

    Raises:
        ConfigError: the spec is bad or names no trained policy folder.
    """
    from agents.errors import PolicySpecError
    from agents.policies import make_policy
    from agents.policy_folder import SB3Policy

    where = f"train config: init_from.policy {init.policy!r}"
    try:
        pol = make_policy(init.policy)
    except (PolicySpecError, RunError) as err:
        raise ConfigError(f"{where}: {err}") from None
    if not isinstance(pol, SB3Policy):
        raise ConfigError(f"{where}: names no trained policy folder (use pretrained:<name> "
                          "or sb3:<run>)")  # fmt: skip
    return pol


def init_from_policy(init, model, venv, algo: str) -> Path:
    """Load the policy ``init.policy`` names (:class:`agents.config.InitFromConfig`) into a
    freshly built ``model``: network weights (strictly: the same algorithm, spaces and
    architecture), the observation and return statistics into ``venv``, and optionally a new
    action log-std. Returns the policy folder read.

    Raises:
        ConfigError: the spec names no SB3 policy, or one that does not fit the model.
    """
    import torch

    where = f"train config: init_from.policy {init.policy!r}"
    pol = read_init_policy(init)
    if pol.algorithm != algo:
        raise ConfigError(f"{where}: holds a {pol.algorithm} policy; this config trains {algo}")
    for what in ("observation_space", "action_space"):
        have, want = getattr(pol.policy, what), getattr(model.policy, what)
        if have.shape != want.shape:
            raise ConfigError(f"{where}: its {what} has shape {have.shape}, the env's "
                              f"{want.shape}")  # fmt: skip
    try:
        model.policy.load_state_dict(pol.policy.state_dict(), strict=True)
    except RuntimeError as err:
        first = " ".join(str(err).strip().splitlines()[:2])
        raise ConfigError(f"{where}: does not fit the configured network ({first[:120]})") from None
    obs_doc = (pol.loaded.normalization or {}).get("obs")
    norm_obs = bool(getattr(venv, "norm_obs", False))
    if norm_obs != (obs_doc is not None):  # the network would see inputs scaled unlike training
        raise ConfigError(f"{where}: it was trained {'with' if obs_doc else 'without'} observation "
                          f"normalisation; this config's normalize.obs is "
                          f"{str(norm_obs).lower()}")  # fmt: skip
    if obs_doc is not None and float(obs_doc.get("clip", venv.clip_obs)) != float(venv.clip_obs):
        raise ConfigError(f"{where}: its observation clip is {obs_doc['clip']:g}; this config's "
                          f"normalize.clip_obs is {venv.clip_obs:g}")  # fmt: skip
    apply_normalization(pol.loaded.normalization, venv)
    if init.log_std is not None:
        if not hasattr(model.policy, "log_std"):
            raise ConfigError(f"train config: init_from.log_std: {algo} has no log_std")
        with torch.no_grad():
            model.policy.log_std.fill_(init.log_std)
    return pol.folder


def _gamma(cfg: TrainConfig) -> float:
    from agents.config import OFF_POLICY_ALGOS

    return cfg.off_policy.gamma if cfg.algo in OFF_POLICY_ALGOS else cfg.ppo.gamma


def train(
    cfg: TrainConfig,
    out_dir: str | Path,
    resume: bool = False,
    progress: bool = True,
    force: bool = False,
    command: str = "",
) -> dict:
    """Train (or resume) per ``cfg`` into ``out_dir``; returns the training statistics.

    ``force`` replaces a non-empty ``out_dir``; ``resume`` continues it (see module doc);
    ``command`` is appended to ``commands.txt``.
    """
    from entry_gym import __version__
    from entry_gym.envs.dispersions import read_case_file

    if cfg.eval_cases_path is None:
        raise ConfigError("train config: eval.cases must name a case file (relative to it)")
    eval_cases, _ = read_case_file(cfg.eval_cases_path)
    eval_cases = eval_cases[: cfg.eval.n_cases]
    with RunFolder(out_dir, force=force, resume=resume, command=command) as rf:
        run = rf.path
        ck = None
        if resume:
            for name in ("best", "final"):
                recover_dir(run / name)
            ck = latest_checkpoint(run)
            if ck is None:
                raise ConfigError(f"{run}: no intact checkpoint to resume from (checkpoints/)")
        rf.invalidate()
        atomic_write_text(run / "version.txt", f"entry-gym {__version__}\n")
        write_resolved(cfg, run)
        if command:
            append_line(run / "commands.txt", command)
        return _train_session(cfg, run, ck, eval_cases, progress, rf)


def _train_session(cfg, run: Path, ck, eval_cases, progress: bool, rf: RunFolder) -> dict:
    import torch
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from entry_gym.envs import make_env

    torch.set_num_threads(cfg.torch_threads)
    start_steps = ck[1] if ck else 0
    if ck:
        rows = read_curve(run)
        kept = [r for r in rows if int(r["timesteps"]) <= start_steps]
        if len(kept) < len(rows):
            print(f"resuming at {start_steps} steps: dropping {len(rows) - len(kept)} "
                  "eval-curve row(s) past the checkpoint (they are flown again)",
                  file=sys.stderr)  # fmt: skip
            write_curve(run, kept)
    TimedEnv.seconds = 0.0
    wrapper = TimedEnv
    if cfg.shaping is not None:  # shaping inside the timer: its cost is the env's
        from entry_gym.envs.predicted_gate import PredictedGateShaping
        from entry_gym.envs.predicted_miss import PredictedMissShaping

        sh = cfg.shaping
        # v1: the predicted deploy miss; v0 with predicted_gate: the predicted gate altitude
        shaper = PredictedMissShaping if cfg.env.v1 is not None else PredictedGateShaping

        def wrapper(env):
            return TimedEnv(shaper(env, _gamma(cfg), sh.weight, 1e3 * sh.cap_km))

    venv = make_vec_env(
        make_env,  # EntryGuidanceRange-v1 for a config with a v1: section
        n_envs=cfg.n_envs,
        seed=cfg.seed + start_steps,
        env_kwargs={"config": cfg.env},
        vec_env_cls=DummyVecEnv,
        wrapper_class=wrapper,
    )
    n = cfg.normalize
    venv = VecNormalize(venv, norm_obs=n.obs, norm_reward=n.reward, clip_obs=n.clip_obs,
                        clip_reward=n.clip_reward, gamma=_gamma(cfg))  # fmt: skip
    model = build_model(cfg, venv, run)
    if cfg.init_from is not None and not ck:
        init_from_policy(cfg.init_from, model, venv, SB3_NAMES[cfg.algo])
    if ck:
        from agents.policy_folder import NORM_FILE

        load_training_state(ck[0], model)
        apply_normalization(json.loads((ck[0] / NORM_FILE).read_text()), venv)
        print(f"resuming from {ck[0].relative_to(run)} ({start_steps} steps)")
    stop = {"stop": False}

    def _on_sigint(signum, frame):
        stop["stop"] = True

    old = signal.signal(signal.SIGINT, _on_sigint)
    remaining = max(cfg.n_timesteps - model.num_timesteps, 0)
    t0 = time.perf_counter()
    c0 = time.process_time()
    try:
        if remaining > 0:
            model.learn(
                total_timesteps=remaining,
                callback=_make_callbacks(cfg, run, eval_cases, stop),
                reset_num_timesteps=not bool(ck),
                progress_bar=progress,
                tb_log_name=SB3_NAMES[cfg.algo],
            )
    finally:
        signal.signal(signal.SIGINT, old)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0  # on a shared machine, the time an idle core would take
    steps_done = model.num_timesteps - start_steps
    interrupted = stop["stop"]
    resolved = cfg.model_dump()
    # always leave a resumable checkpoint and the final policy
    if not any(s == model.num_timesteps for s, _ in checkpoints(run)):
        save_checkpoint(run, model, resolved)
    save_policy_folder(run / "final", model, venv, config=resolved)
    if not (run / "best" / POLICY_FILE).is_file():
        note = {"eval": None, "note": "no evaluation yet: the final policy"}
        save_policy_folder(run / "best", model, venv, config=resolved, extra=note)
    plot_eval_curve(run)
    stats = {
        "algo": cfg.algo,
        "timesteps": int(model.num_timesteps),
        "timesteps_this_session": int(steps_done),
        "wall_s": wall,
        "frames_per_s": steps_done / wall if wall > 0 else 0.0,
        "cpu_s": cpu,
        "frames_per_cpu_s": steps_done / cpu if cpu > 0 else 0.0,
        "env_s": TimedEnv.seconds,
        "env_fraction": TimedEnv.seconds / wall if wall > 0 else 0.0,
        "interrupted": interrupted,
        "resumed_from": int(start_steps),
    }
    prev = run / "train_stats.json"
    try:
        hist = json.loads(prev.read_text()).get("sessions", []) if prev.is_file() else []
    except (OSError, ValueError):
        hist = []
    hist = [h for h in hist if int(h.get("timesteps", 0)) <= start_steps]
    hist.append(stats)
    atomic_write_json(prev, {**stats, "sessions": hist})
    venv.close()
    rf.finish("train_run", {"algorithm": SB3_NAMES[cfg.algo], "timesteps": stats["timesteps"]})
    return stats


def write_resolved(cfg: TrainConfig, run: Path) -> None:
    text = yaml.safe_dump(cfg.model_dump(), sort_keys=False)
    atomic_write_text(run / "resolved_config.yaml", text)


def load_resolved(run: Path) -> TrainConfig:
    f = run / "resolved_config.yaml"
    if not f.is_file():
        raise ConfigError(f"{run}: not a run folder (no resolved_config.yaml)")
    from entry_gym.config import read_yaml

    return validate(TrainConfig, read_yaml(f), str(f))


__all__ = [
    "MANIFEST",
    "checkpoints",
    "init_from_policy",
    "latest_checkpoint",
    "load_resolved",
    "load_train_config",
    "train",
    "write_resolved",
]
