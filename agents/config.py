"""Training configuration (``kind: train``), validated like every other config.

A training config refers to an env config file (never the other way round) and to a frozen case
file for the periodic evaluation; both paths are relative to the training config's file, and
the case file may also be a shipped case set's name (``dispersed_eval_100``), which the shipped
configs use so that they work from the installed package too.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from entry_gym.config import EnvConfig, _Model, _rng, load_config, read_yaml, register_kind


class NormalizeConfig(_Model):
    """VecNormalize settings (running mean/std of observations and of the discounted return)."""

    obs: bool = True
    reward: bool = True
    clip_obs: float = _rng(0, 1e3, lo_open=True, default=10.0)
    clip_reward: float = _rng(0, 1e3, lo_open=True, default=10.0)


class PPOConfig(_Model):
    """On-policy hyperparameters (``algo: ppo``, ``recurrent_ppo``, ``a2c`` or ``trpo``; names as
    in ``PPO(...)``; each algorithm takes those its constructor has: a value set away from its
    default that the algorithm does not take is an error, e.g. ``clip_range`` for A2C; None
    leaves the algorithm's own default, e.g. TRPO's ``target_kl`` 0.01)."""

    learning_rate: float = _rng(0, 1, lo_open=True, default=3e-4)
    n_steps: int = _rng(8, 100000, default=256)
    batch_size: int = _rng(8, 1000000, default=512)
    n_epochs: int = _rng(1, 100, default=10)
    gamma: float = _rng(0, 1, default=0.999)
    gae_lambda: float = _rng(0, 1, default=0.98)
    clip_range: float = _rng(0, 1, lo_open=True, default=0.2)
    ent_coef: float = _rng(0, 1, default=0.0)
    vf_coef: float = _rng(0, 10, default=0.5)
    max_grad_norm: float = _rng(0, 100, lo_open=True, default=0.5)
    target_kl: float | None = _rng(0, 10, lo_open=True, default=None)
    net_arch: list[int] = Field(default_factory=lambda: [64, 64])
    activation: Literal["tanh", "relu"] = "tanh"
    log_std_init: float = _rng(-5, 2, default=-1.0)
    ortho_init: bool = True


class LSTMConfig(_Model):
    """sb3-contrib RecurrentPPO's LSTM (``algo: recurrent_ppo``; the rest from ``ppo:``)."""

    lstm_hidden_size: int = _rng(1, 4096, default=64)
    n_lstm_layers: int = _rng(1, 8, default=1)
    shared_lstm: bool = False
    enable_critic_lstm: bool = True


class OffPolicyConfig(_Model):
    """Off-policy hyperparameters (``algo: sac``, ``td3``, ``ddpg``, ``tqc`` or ``crossq``;
    names as in ``SAC(...)``; each algorithm takes those its constructor has: a value set away
    from its default that the algorithm does not take is an error, e.g. ``tau`` for CrossQ,
    which has no target network; ``action_noise_std`` is TD3's and DDPG's Gaussian action
    noise, in units of the action)."""

    learning_rate: float = _rng(0, 1, lo_open=True, default=3e-4)
    buffer_size: int = _rng(1, 10**8, default=1_000_000)
    learning_starts: int = _rng(0, 10**9, default=10_000)
    batch_size: int = _rng(1, 1000000, default=256)
    tau: float = _rng(0, 1, lo_open=True, default=0.005)
    gamma: float = _rng(0, 1, default=0.999)
    train_freq: int = _rng(1, 10**6, default=1)
    gradient_steps: int = _rng(-1, 10**6, default=1)
    net_arch: list[int] = Field(default_factory=lambda: [256, 256])
    activation: Literal["tanh", "relu"] = "relu"
    action_noise_std: float = _rng(0, 10, default=0.1)


class EvalConfig(_Model):
    """Periodic evaluation on a frozen dispersed case set; keeps the best model."""

    cases: str = "../../agents/cases/dispersed_200.json"
    n_cases: int = _rng(1, 100000, default=50)
    every_timesteps: int = _rng(1, 10**9, default=100000)
    #: what picks ``best/``: the mean J, or the mean or p95 of the judged miss (a run with a
    #: failed ending never wins on a miss)
    select: Literal["J_mean", "miss_mean_m", "miss_p95_m"] = "J_mean"


class ShapingConfig(_Model):
    """Potential-based shaping while training on the predicted deploy miss (v1:
    :class:`entry_gym.envs.predicted_miss.PredictedMissShaping`, needs ``v1.predicted_miss``)
    or on the predicted gate-altitude miss (v0:
    :class:`entry_gym.envs.predicted_gate.PredictedGateShaping`, needs ``predicted_gate``);
    the env's J is unchanged and is what evaluation and model selection use."""

    weight: float = _rng(0, 100, lo_open=True, default=1.0)
    cap_km: float = _rng(0, 1e4, "km", lo_open=True, default=100.0)


class InitFromConfig(_Model):
    """Start a run from a trained policy instead of random weights (fine-tuning).

    ``policy`` is a policy spec as ``--policy`` takes it (``pretrained:ppo_entry``,
    ``sb3:RUN[@best|@final]``; a relative path is taken from the working directory); its
    network weights and its observation and return statistics are loaded into the fresh
    model (the optimizer starts fresh). ``log_std`` resets the Gaussian action log-std (the
    exploration width, in units of the action, [-1, 1] = +-180 deg of bank); ``None`` keeps
    the policy's. A ``--resume`` continues from the run's own checkpoint, not from this."""

    policy: str
    log_std: float | None = _rng(-10, 2, default=None)


#: ``algo:`` values: stable-baselines3 and sb3-contrib algorithms for a continuous action (the
#: bank command); DQN and QR-DQN need a discrete one, ARS trains without a replay or a rollout
#: buffer of this kind and is not offered.
ON_POLICY_ALGOS = ("ppo", "recurrent_ppo", "a2c", "trpo")
OFF_POLICY_ALGOS = ("sac", "td3", "ddpg", "tqc", "crossq")
AlgoName = Literal["ppo", "recurrent_ppo", "a2c", "trpo", "sac", "td3", "ddpg", "tqc", "crossq"]
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")  # what algo_kwargs reads as a number


def changed_fields(block: _Model) -> list[str]:
    """The fields of a settings block set away from the block's defaults, in field order."""
    default = type(block)()
    return [n for n in type(block).model_fields if getattr(block, n) != getattr(default, n)]


class TrainConfig(_Model):
    """A training run: ``algo`` (``ppo`` default; the on-policy ``ppo``, ``recurrent_ppo`` (+
    ``lstm``), ``a2c`` and ``trpo`` take their settings from ``ppo:``, the off-policy ``sac``,
    ``td3``, ``ddpg``, ``tqc`` and ``crossq`` from ``off_policy:``; ``algo_kwargs``: any other
    keyword of the algorithm's constructor, e.g. TQC's ``top_quantiles_to_drop_per_net``, and
    ``policy_kwargs`` entries such as ``n_quantiles``), the env, normalisation, evaluation,
    checkpoints."""

    kind: Literal["train"] = "train"
    name: str = "ppo_entry"
    algo: AlgoName = "ppo"
    algo_kwargs: dict[str, Any] = Field(default_factory=dict)

    @field_validator("algo_kwargs")
    @classmethod
    def _plain_values(cls, v: dict) -> dict:
        """Plain YAML values only (numbers, strings, booleans, None, lists and mappings of
        them); a number YAML left as a string (``1e-5``: YAML 1.1 wants ``1.0e-5``) is read
        as the number."""

        def plain(x, where):
            if isinstance(x, str):  # a decimal number's spelling only (no inf, nan, 1_000)
                return float(x) if _NUMBER.fullmatch(x.strip()) else x
            if x is None or isinstance(x, bool | int | float):
                return x
            if isinstance(x, list):
                return [plain(e, where) for e in x]
            if isinstance(x, dict):
                return {str(k): plain(e, f"{where}.{k}") for k, e in x.items()}
            raise ValueError(f"algo_kwargs.{where}: {type(x).__name__} is not a plain YAML value")

        return {str(k): plain(e, str(k)) for k, e in v.items()}

    env: EnvConfig = EnvConfig()
    env_file: str | None = None
    n_envs: int = _rng(1, 256, default=8)
    n_timesteps: int = _rng(1, 10**10, default=2_000_000)
    seed: int = _rng(0, 2**31 - 1, default=0)
    torch_threads: int = _rng(1, 64, default=1)
    normalize: NormalizeConfig = NormalizeConfig()
    ppo: PPOConfig = PPOConfig()
    lstm: LSTMConfig = LSTMConfig()
    off_policy: OffPolicyConfig = OffPolicyConfig()
    eval: EvalConfig = EvalConfig()
    shaping: ShapingConfig | None = None
    init_from: InitFromConfig | None = None
    eval_cases_path: str | None = None
    checkpoint_every_timesteps: int = _rng(1, 10**9, default=100000)

    @model_validator(mode="after")
    def _no_unused_block(self) -> TrainConfig:
        """A settings block the algorithm never reads (``ppo:`` for an off-policy one,
        ``off_policy:`` for an on-policy one, ``lstm:`` but for recurrent_ppo) must stay at
        its defaults: a value there would be silently ignored."""
        on = self.algo in ON_POLICY_ALGOS
        takes = "ppo:" if on else "off_policy:"
        if self.algo == "recurrent_ppo":
            takes += " and lstm:"
        for block, used in (("ppo", on), ("off_policy", not on),
                            ("lstm", self.algo == "recurrent_ppo")):  # fmt: skip
            if used:
                continue
            changed = changed_fields(getattr(self, block))
            if changed:
                raise ValueError(f"{block}.{changed[0]}: algo {self.algo} does not read "
                                 f"{block}: (it takes {takes}); remove it")  # fmt: skip
        return self

    @classmethod
    def resolve_references(cls, data: dict, path: Path) -> dict:
        """Load ``env:`` given as a file path; make the eval case path absolute."""
        data = dict(data)
        if isinstance(data.get("env"), str):
            env_path = (path.parent / data["env"]).resolve()
            data["env_file"] = str(env_path)
            data["env"] = load_config(env_path, "env").model_dump()
        ev = data.get("eval")
        if isinstance(ev, dict) and isinstance(ev.get("cases"), str):
            rel = (path.parent / ev["cases"]).resolve()
            if not rel.is_file() and Path(ev["cases"]).parent == Path("."):
                from agents.resources import CASES_DIR

                rel = CASES_DIR / f"{Path(ev['cases']).stem}.json"  # a shipped case set's name
            data["eval_cases_path"] = str(rel)
        return data


register_kind("train", TrainConfig)


def load_train_config(path: str | Path) -> TrainConfig:
    """Load a ``kind: train`` YAML file."""
    read_yaml(path)  # clear error for a missing file / bad YAML first
    return load_config(path, "train")


# ------------------------------------------------------------------- command-line flags
# Flags that are not config keys are validated by models too (entry_gym.config.check_flags),
# so that a bad value fails the same way as a bad key in a file, before any work starts.
SEED_MAX = 2**32 - 1  # numpy's SeedSequence takes any non-negative int; SB3 needs 32 bits


class EvaluateFlags(_Model):
    """``entry-gym evaluate`` flags."""

    episodes: int | None = _rng(1, 1_000_000, default=None)
    seed: int = _rng(0, SEED_MAX, default=0)


class MakeCasesFlags(_Model):
    """``entry-gym make-cases`` flags."""

    n: int = _rng(1, 1_000_000, default=200)
    seed: int = _rng(0, SEED_MAX, default=0)


class DemoFlags(_Model):
    """``entry-gym demo`` flags (the shipped case set holds 200 cases)."""

    n_cases: int = _rng(1, 200, default=200)
