"""The one policy-folder format: a trained policy as plain data, loaded without unpickling.

A policy folder (``train`` writes ``RUN/best/``, ``RUN/final/`` and every checkpoint in it)::

    policy.json            schema_version, algorithm (e.g. "PPO", "SAC", "RecurrentPPO"), its
                           package, policy class alias ("MlpPolicy", "MlpLstmPolicy") and
                           keyword arguments, observation and action spaces, num_timesteps
    weights.safetensors    the policy network's state dict (safetensors: tensors only)
    normalization.json     observation (and return) normalisation: mean, var, count, clip,
                           epsilon (VecNormalize's statistics as numbers); null when none
    config.yaml            the resolved training config (when known)
    training_state.pt      checkpoints only: optimizer state dicts, read with
                           ``torch.load(weights_only=True)`` (tensors and numbers only)
    manifest.json          sha256 and size of every file, written last (entry_gym.outdir)

Loading (:func:`read_policy_folder`) verifies the manifest (a torn or mixed folder is a one-line
RunError naming the file), rebuilds the policy class from the allow-listed algorithm registry
with the JSON keyword arguments (classes such as ``torch.nn.Tanh`` are names resolved against an
allow-list, never imported from the file), loads the weights strictly (a missing or extra
tensor, or another shape, is an error naming ``weights.safetensors``) and never unpickles.

Foreign stable-baselines3 / RL Zoo zips (and ``vecnormalize.pkl``) are pickles: loading one
runs code from the file. :func:`import_sb3` converts them only with ``trust_pickle=True`` (the
CLI's ``--trust-pickle``).

Hand-written: the JSON form of gymnasium spaces (gymnasium has none) and of the policy keyword
arguments (stable-baselines3 keeps them as cloudpickle).
"""

from __future__ import annotations

import importlib
import json
import math
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from entry_gym.errors import InputError, RunError, excerpt
from entry_gym.outdir import atomic_write_json, replace_dir, verify_manifest, write_manifest

POLICY_SCHEMA_VERSION = 1
POLICY_FORMAT = "entry-gym/policy"
POLICY_FILE = "policy.json"
WEIGHTS_FILE = "weights.safetensors"
NORM_FILE = "normalization.json"
CONFIG_FILE = "config.yaml"
TRAIN_STATE_FILE = "training_state.pt"

#: algorithm name -> (package, class name); the only classes a policy folder can name.
ALGORITHMS: dict[str, tuple[str, str]] = {
    "PPO": ("stable_baselines3", "PPO"),
    "A2C": ("stable_baselines3", "A2C"),
    "SAC": ("stable_baselines3", "SAC"),
    "TD3": ("stable_baselines3", "TD3"),
    "DDPG": ("stable_baselines3", "DDPG"),
    "DQN": ("stable_baselines3", "DQN"),
    "RecurrentPPO": ("sb3_contrib", "RecurrentPPO"),
    "TQC": ("sb3_contrib", "TQC"),
    "TRPO": ("sb3_contrib", "TRPO"),
    "CrossQ": ("sb3_contrib", "CrossQ"),
    "QRDQN": ("sb3_contrib", "QRDQN"),
}
#: lower-case spellings (RL Zoo folder names, the train config's ``algo:``)
ALGO_ALIASES = {k.lower(): k for k in ALGORITHMS} | {"recurrent_ppo": "RecurrentPPO",
                                                     "ppo_lstm": "RecurrentPPO"}  # fmt: skip


def algorithm_class(name: str, source: str = "algorithm"):
    """The SB3 / sb3-contrib class for an algorithm name (registry only)."""
    key = ALGO_ALIASES.get(str(name).lower(), name)
    if key not in ALGORITHMS:
        raise InputError(
            f"{source}: algorithm {excerpt(name)} is not supported; allowed: {sorted(ALGORITHMS)}"
        )
    pkg, attr = ALGORITHMS[key]
    try:
        return getattr(importlib.import_module(pkg), attr)
    except ImportError:
        raise InputError(
            f"{source}: algorithm {key} needs the package {pkg!r} (pip install {pkg})"
        ) from None
    except AttributeError:  # an older release without it (CrossQ: sb3-contrib >= 2.4)
        raise InputError(
            f"{source}: algorithm {key} is not in the installed {pkg!r}; upgrade it "
            f"(pip install -U {pkg})"
        ) from None


ALLOWED = (
    "torch.nn activations (Tanh, ReLU, ELU, GELU, ...), torch.optim Adam/AdamW/SGD/RMSprop and "
    "stable-baselines3's feature extractors"
)


def _allowed_classes() -> dict[str, type]:
    import torch
    from stable_baselines3.common import torch_layers

    out: dict[str, type] = {}
    for name in ("Tanh", "ReLU", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus",
                 "Mish", "SELU", "Identity", "LSTM"):  # fmt: skip
        out[f"torch.nn.{name}"] = getattr(torch.nn, name)
    for name in ("Adam", "AdamW", "SGD", "RMSprop"):
        out[f"torch.optim.{name}"] = getattr(torch.optim, name)
    for name in ("FlattenExtractor", "NatureCNN", "CombinedExtractor", "MlpExtractor"):
        out[f"stable_baselines3.common.torch_layers.{name}"] = getattr(torch_layers, name)
    try:
        from sb3_contrib.common.utils import RMSpropTFLike  # type: ignore[attr-defined]

        out["sb3_contrib.RMSpropTFLike"] = RMSpropTFLike
    except ImportError:
        pass
    try:
        from stable_baselines3.common.sb2_compat.rmsprop_tf_like import RMSpropTFLike as R

        out["stable_baselines3.RMSpropTFLike"] = R
    except ImportError:
        pass
    return out


def _encode(value: Any, where: str) -> Any:
    """JSON form of a policy keyword argument (classes by allow-listed name)."""
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        if not math.isfinite(v):
            return {"float": repr(v)}
        return v
    if isinstance(value, list | tuple):
        return [_encode(v, where) for v in value]
    if isinstance(value, dict):
        return {str(k): _encode(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, type):
        for name, cls in _allowed_classes().items():
            if cls is value:
                return {"class": name}
    raise InputError(
        f"{where} = {excerpt(value)} cannot be stored in a policy folder (allowed: numbers, "
        f"strings, lists, dicts and {ALLOWED})"
    )


def _decode(value: Any, where: str) -> Any:
    if isinstance(value, list):
        return [_decode(v, where) for v in value]
    if isinstance(value, dict):
        if set(value) == {"class"}:
            allowed = _allowed_classes()
            if value["class"] not in allowed:
                raise RunError(
                    f"{where}: class {excerpt(value['class'])} is not allowed; allowed: {ALLOWED}"
                )
            return allowed[value["class"]]
        if set(value) == {"float"}:
            return float(value["float"])
        return {k: _decode(v, f"{where}.{k}") for k, v in value.items()}
    return value


# ----------------------------------------------------------------------------- spaces
def _num_list(a: np.ndarray) -> list:
    return [
        v if math.isfinite(v) else ("inf" if v > 0 else "-inf") for v in a.astype(float).ravel()
    ]


def space_to_json(space) -> dict:
    """A gymnasium space as plain JSON (Box, Discrete, MultiDiscrete, MultiBinary, Dict)."""
    from gymnasium import spaces

    if isinstance(space, spaces.Box):
        return {"type": "Box", "shape": list(space.shape), "dtype": str(space.dtype),
                "low": _num_list(space.low), "high": _num_list(space.high)}  # fmt: skip
    if isinstance(space, spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    if isinstance(space, spaces.MultiDiscrete):
        return {"type": "MultiDiscrete", "nvec": space.nvec.astype(int).tolist()}
    if isinstance(space, spaces.MultiBinary):
        return {"type": "MultiBinary", "n": np.asarray(space.n).astype(int).tolist()}
    if isinstance(space, spaces.Dict):
        return {"type": "Dict", "spaces": {k: space_to_json(s) for k, s in space.spaces.items()}}
    raise InputError(f"space {excerpt(space)} cannot be stored in a policy folder")


def space_from_json(doc: Any, where: str):
    """Inverse of :func:`space_to_json`; RunError naming ``where`` on a malformed entry."""
    from gymnasium import spaces

    try:
        t = doc["type"]
        if t == "Box":
            shape = tuple(int(n) for n in doc["shape"])
            dtype = np.dtype(doc["dtype"])  # values were written from this dtype: exact
            low = np.array([float(v) for v in doc["low"]], dtype=dtype).reshape(shape)
            high = np.array([float(v) for v in doc["high"]], dtype=dtype).reshape(shape)
            return spaces.Box(low=low, high=high, shape=shape, dtype=dtype)
        if t == "Discrete":
            return spaces.Discrete(int(doc["n"]), start=int(doc.get("start", 0)))
        if t == "MultiDiscrete":
            return spaces.MultiDiscrete([int(n) for n in doc["nvec"]])
        if t == "MultiBinary":
            return spaces.MultiBinary(doc["n"])
        if t == "Dict":
            return spaces.Dict(
                {k: space_from_json(s, f"{where}.{k}") for k, s in doc["spaces"].items()}
            )
    except (KeyError, TypeError, ValueError) as err:
        raise RunError(f"{where}: malformed space ({excerpt(str(err), 60)})") from None
    raise RunError(f"{where}: unknown space type {excerpt(t)}")


# ----------------------------------------------------------------------------- normalisation
def normalization_to_json(vecnorm) -> dict:
    """VecNormalize's statistics as plain numbers (floats round-trip exactly through JSON)."""
    if vecnorm is None:
        return {"schema_version": POLICY_SCHEMA_VERSION, "obs": None, "reward": None}
    obs = None
    if getattr(vecnorm, "norm_obs", False):
        rms = vecnorm.obs_rms
        if isinstance(rms, dict):
            raise InputError("dict observation normalisation is not supported in policy folders")
        obs = {"mean": np.asarray(rms.mean, float).tolist(),
               "var": np.asarray(rms.var, float).tolist(), "count": float(rms.count),
               "clip": float(vecnorm.clip_obs), "epsilon": float(vecnorm.epsilon)}  # fmt: skip
    rew = None
    if getattr(vecnorm, "norm_reward", False):
        r = vecnorm.ret_rms
        rew = {"mean": float(np.asarray(r.mean)), "var": float(np.asarray(r.var)),
               "count": float(r.count), "clip": float(vecnorm.clip_reward),
               "gamma": float(vecnorm.gamma), "epsilon": float(vecnorm.epsilon),
               "returns": None}  # fmt: skip
        ret = vecnorm.__dict__.get("returns")  # per-env running return (absent once pickled)
        if ret is not None:
            rew["returns"] = np.asarray(ret, float).tolist()
    return {"schema_version": POLICY_SCHEMA_VERSION, "obs": obs, "reward": rew}


@dataclass(frozen=True)
class ObsNormalization:
    """Observation normalisation as VecNormalize applies it: clip((o - mean)/sqrt(var + eps))."""

    mean: np.ndarray
    var: np.ndarray
    count: float
    clip: float
    epsilon: float

    def __call__(self, observation) -> np.ndarray:
        o = (np.asarray(observation, dtype=np.float64) - self.mean) / np.sqrt(
            self.var + self.epsilon
        )
        return np.clip(o, -self.clip, self.clip).astype(np.float32)


def _parse_norm(doc: Any, path: Path, n_obs: int | None) -> ObsNormalization | None:
    if not isinstance(doc, dict) or "obs" not in doc:
        raise RunError(f"{str(path)!r}: not a normalization file (needs an 'obs' entry)")
    o = doc["obs"]
    if o is None:
        return None
    try:
        mean = np.array([float(v) for v in o["mean"]])
        var = np.array([float(v) for v in o["var"]])
        norm = ObsNormalization(mean, var, float(o["count"]), float(o["clip"]),
                                float(o["epsilon"]))  # fmt: skip
    except (KeyError, TypeError, ValueError) as err:
        raise RunError(
            f"{str(path)!r}: obs needs mean, var, count, clip, epsilon ({excerpt(str(err), 60)})"
        ) from None
    ok = np.all(np.isfinite(mean)) and np.all(np.isfinite(var)) and np.all(var >= 0)
    if mean.shape != var.shape or (n_obs is not None and mean.shape != (n_obs,)) or not ok:
        raise RunError(
            f"{str(path)!r}: obs mean/var must be {n_obs} finite numbers (var >= 0), got "
            f"{mean.size} and {var.size}"
        )
    if not (norm.clip > 0 and norm.epsilon > 0):
        raise RunError(f"{str(path)!r}: obs clip and epsilon must be > 0")
    return norm


def apply_normalization(doc: dict, vecnorm) -> None:
    """Load statistics written by :func:`normalization_to_json` into a VecNormalize (resume)."""
    o, r = doc.get("obs"), doc.get("reward")
    if o is not None and vecnorm.norm_obs:
        vecnorm.obs_rms.mean = np.array(o["mean"], dtype=np.float64)
        vecnorm.obs_rms.var = np.array(o["var"], dtype=np.float64)
        vecnorm.obs_rms.count = float(o["count"])
    if r is not None and vecnorm.norm_reward:
        vecnorm.ret_rms.mean = np.float64(r["mean"])
        vecnorm.ret_rms.var = np.float64(r["var"])
        vecnorm.ret_rms.count = float(r["count"])
        ret = np.array(r.get("returns") or [], dtype=np.float64)
        if ret.shape == vecnorm.returns.shape:
            vecnorm.returns = ret


# ----------------------------------------------------------------------------- writing
def _algo_name(model) -> str:
    for name, (pkg, attr) in ALGORITHMS.items():
        cls = type(model)
        if cls.__name__ == attr and cls.__module__.split(".")[0] == pkg:
            return name
    raise InputError(f"algorithm {type(model).__name__} is not in the policy-folder registry")


def _policy_alias(model) -> str:
    for alias, cls in type(model).policy_aliases.items():
        if type(model.policy) is cls:
            return alias
    raise InputError(
        f"policy class {type(model.policy).__name__} is not one of "
        f"{sorted(type(model).policy_aliases)}; policy folders hold registered classes only"
    )


def policy_kwargs_of(policy) -> dict:
    """The constructor keyword arguments that rebuild ``policy`` (spaces and schedule aside)."""
    kw = dict(policy._get_constructor_parameters())
    for k in ("observation_space", "action_space", "lr_schedule"):
        kw.pop(k, None)
    if hasattr(policy, "lstm_actor"):  # sb3-contrib's recurrent policies do not report these
        kw.update(
            lstm_hidden_size=int(policy.lstm_actor.hidden_size),
            n_lstm_layers=int(policy.lstm_actor.num_layers),
            shared_lstm=bool(policy.shared_lstm),
            enable_critic_lstm=bool(policy.enable_critic_lstm),
            lstm_kwargs=dict(policy.lstm_kwargs),
        )
    return kw


def save_policy_folder(
    dst: str | Path,
    model,
    vecnorm=None,
    config: dict | None = None,
    training_state: bool = False,
    extra: dict | None = None,
) -> Path:
    """Write ``model`` (any registered SB3 / sb3-contrib algorithm) as a policy folder.

    The folder is built in a temporary sibling and renamed into place (replacing an old one),
    so a reader sees the old folder or the complete new one.

    Args:
        dst: the policy folder.
        model: a stable-baselines3 / sb3-contrib model.
        vecnorm: its VecNormalize (or None).
        config: the resolved training config (plain data), written as ``config.yaml``.
        training_state: also write the optimizer state (checkpoints, for ``--resume``).
        extra: more plain data for ``policy.json`` (e.g. the evaluation J of a best model).
    """
    import torch
    import yaml
    from safetensors.torch import save_file

    dst = Path(dst)
    algo = _algo_name(model)
    meta = {
        "schema_version": POLICY_SCHEMA_VERSION,
        "format": POLICY_FORMAT,
        "algorithm": algo,
        "package": ALGORITHMS[algo][0],
        "policy_class": _policy_alias(model),
        "policy_kwargs": _encode(policy_kwargs_of(model.policy), "policy_kwargs"),
        "observation_space": space_to_json(model.observation_space),
        "action_space": space_to_json(model.action_space),
        "num_timesteps": int(model.num_timesteps),
        "files": {
            "weights": WEIGHTS_FILE,
            "normalization": NORM_FILE,
            "config": CONFIG_FILE if config is not None else None,
        },  # fmt: skip
        **(extra or {}),
    }
    if training_state:
        meta["training"] = {
            "num_timesteps": int(model.num_timesteps),
            "n_updates": int(getattr(model, "_n_updates", 0)),
            "episode_num": int(getattr(model, "_episode_num", 0)),
        }
    try:
        dst.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{dst.name}.tmp-", dir=dst.parent))
    except OSError as err:
        raise RunError(f"cannot write the policy folder {str(dst)!r}: {err.strerror}") from None
    try:
        sd = {
            k: v.detach().cpu().contiguous().clone() for k, v in model.policy.state_dict().items()
        }
        save_file(sd, str(tmp / WEIGHTS_FILE))
        atomic_write_json(tmp / NORM_FILE, normalization_to_json(vecnorm))
        if config is not None:
            (tmp / CONFIG_FILE).write_text(yaml.safe_dump(config, sort_keys=False))
        if training_state:
            names, var_names = model._get_torch_save_params()
            state = {
                "optimizers": {n: _get_attr(model, n).state_dict() for n in names if n != "policy"},
                "variables": {n: _get_attr(model, n).detach().cpu() for n in var_names},
            }
            torch.save(state, tmp / TRAIN_STATE_FILE)
        atomic_write_json(tmp / POLICY_FILE, meta)
        write_manifest(tmp, "policy", {"algorithm": algo})
        replace_dir(tmp, dst)
    except OSError as err:
        raise RunError(f"cannot write the policy folder {str(dst)!r}: {err.strerror}") from None
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return dst


def _get_attr(obj, dotted: str):
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


# ----------------------------------------------------------------------------- reading
@dataclass
class PolicyFolder:
    """A loaded policy folder: the rebuilt torch policy, its normalisation and metadata."""

    path: Path
    meta: dict
    policy: Any
    obs_norm: ObsNormalization | None
    normalization: dict
    algorithm_class: Any


def _read_json(path: Path) -> Any:
    if not path.is_file():
        raise RunError(f"{str(path)!r} is missing: incomplete policy folder")
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise RunError(f"{str(path)!r} is unreadable ({excerpt(str(err), 60)})") from None


def is_policy_folder(path: str | Path) -> bool:
    return (Path(path) / POLICY_FILE).is_file()


def read_policy_folder(folder: str | Path) -> PolicyFolder:
    """Verify and load a policy folder (see module doc); never unpickles."""
    import torch
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    folder = Path(folder)
    verify_manifest(folder, kind="policy")
    pf = folder / POLICY_FILE
    meta = _read_json(pf)
    if not isinstance(meta, dict) or meta.get("format") != POLICY_FORMAT:
        raise RunError(f"{str(pf)!r}: format is not {POLICY_FORMAT!r}")
    ver = meta.get("schema_version")
    if not isinstance(ver, int) or ver > POLICY_SCHEMA_VERSION:
        raise RunError(
            f"{str(pf)!r}: schema_version {ver!r}; this entry-gym reads up to "
            f"{POLICY_SCHEMA_VERSION}"
        )
    try:
        algo_cls = algorithm_class(meta["algorithm"], str(pf))
        alias = meta["policy_class"]
        policy_cls = algo_cls.policy_aliases[alias]
    except KeyError as err:
        raise RunError(f"{str(pf)!r}: unknown or missing {excerpt(str(err), 40)}") from None
    except InputError as err:
        raise RunError(str(err)) from None
    obs_space = space_from_json(meta.get("observation_space"), f"{pf}: observation_space")
    act_space = space_from_json(meta.get("action_space"), f"{pf}: action_space")
    kwargs = _decode(meta.get("policy_kwargs") or {}, f"{pf}: policy_kwargs")
    try:
        policy = policy_cls(obs_space, act_space, lambda _: 0.0, **kwargs)
    except (TypeError, ValueError, AssertionError) as err:
        raise RunError(
            f"{str(pf)!r}: policy_kwargs do not build {alias} ({excerpt(str(err), 80)})"
        ) from None
    wf = folder / WEIGHTS_FILE
    try:
        sd = load_file(str(wf))
    except (SafetensorError, OSError, ValueError) as err:
        raise RunError(f"{str(wf)!r} is unreadable ({excerpt(str(err), 60)})") from None
    try:
        policy.load_state_dict(sd, strict=True)
    except RuntimeError as err:
        first = str(err).strip().splitlines()
        raise RunError(
            f"{str(wf)!r} does not match {alias} of {str(pf)!r}: "
            f"{excerpt(' '.join(first[:3]), 120)}"
        ) from None
    policy.set_training_mode(False)
    policy.to(torch.device("cpu"))
    nf = folder / NORM_FILE
    norm_doc = _read_json(nf)
    n_obs = int(np.prod(obs_space.shape)) if obs_space.shape else None
    obs_norm = _parse_norm(norm_doc, nf, n_obs)
    return PolicyFolder(folder, meta, policy, obs_norm, norm_doc, algo_cls)


def load_training_state(folder: str | Path, model) -> None:
    """Load a checkpoint's weights and optimizer state into a freshly built ``model``."""
    import torch
    from safetensors.torch import load_file

    folder = Path(folder)
    tf = folder / TRAIN_STATE_FILE
    if not tf.is_file():
        raise RunError(f"{str(tf)!r} is missing: not a checkpoint (no optimizer state)")
    try:
        state = torch.load(tf, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises UnpicklingError, RuntimeError, EOFError, ...
        raise RunError(
            f"{str(tf)!r} is not a plain tensor file ({type(err).__name__}: "
            f"{excerpt(str(err).splitlines()[0] if str(err) else '', 80)})"
        ) from None
    params = {"policy": load_file(str(folder / WEIGHTS_FILE)), **state.get("optimizers", {})}
    try:
        model.set_parameters(params, exact_match=True, device="cpu")
    except (ValueError, RuntimeError, KeyError) as err:
        raise RunError(
            f"{str(folder)!r}: checkpoint does not fit the configured model "
            f"({excerpt(str(err).splitlines()[0], 100)})"
        ) from None
    for name, tensor in state.get("variables", {}).items():
        _get_attr(model, name).data.copy_(tensor)
    tr = _read_json(folder / POLICY_FILE).get("training", {})
    model.num_timesteps = int(tr.get("num_timesteps", 0))
    model._n_updates = int(tr.get("n_updates", 0))
    model._episode_num = int(tr.get("episode_num", 0))


class SB3Policy:
    """A policy folder as a ``predict()`` policy (any registered algorithm, recurrent too).

    Args:
        folder: the policy folder.
        spec: the name shown in tables (default ``sb3:<folder>``).
    """

    needs_env = False

    def __init__(self, folder: str | Path, spec: str | None = None) -> None:
        self.loaded = read_policy_folder(folder)
        self.folder = Path(folder)
        self.policy = self.loaded.policy
        self.algorithm = self.loaded.meta["algorithm"]
        # a recurrent policy carries its LSTM state case by case (evaluate flies it serially)
        self.recurrent = hasattr(self.policy, "lstm_actor")
        self.spec = spec or f"sb3:{self.folder}"

    @property
    def name(self) -> str:
        return self.spec

    @property
    def observation_space(self):
        return self.policy.observation_space

    def check_env(self, observation_space) -> None:
        """InputError if the env's observations do not fit the network."""
        want = tuple(self.policy.observation_space.shape)
        got = tuple(observation_space.shape)
        if want != got:
            name = self.trained_env_name()
            hint = (
                f"configs/env/{name}.yaml"
                if name
                else "configs/env/entry_guidance_range.yaml for a range-variant policy"
            )
            raise InputError(
                f"{self.spec}: the network was trained on observations of shape {want}, the "
                f"env gives {got}; evaluate it on the env it was trained on (--env, e.g. "
                f"{hint})"
            )  # fmt: skip

    def trained_env_name(self) -> str | None:
        """The ``name`` of the env config in the folder's ``config.yaml`` (None if absent)."""
        try:
            cfg = yaml.safe_load((self.folder / "config.yaml").read_text())
            name = cfg["env"]["name"]
        except (OSError, yaml.YAMLError, KeyError, TypeError):
            return None
        return name if isinstance(name, str) and name.isidentifier() else None

    def normalize(self, observation) -> np.ndarray:
        if self.loaded.obs_norm is None:
            return np.asarray(observation, dtype=np.float32)
        return self.loaded.obs_norm(observation)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.policy.predict(
            self.normalize(observation), state=state, episode_start=episode_start,
            deterministic=deterministic,
        )  # fmt: skip


# ----------------------------------------------------------------------------- foreign zips
def import_sb3(
    zip_path: str | Path,
    dst: str | Path,
    algorithm: str,
    vecnormalize_path: str | Path | None = None,
    trust_pickle: bool = False,
    config: dict | None = None,
    extra: dict | None = None,
) -> Path:
    """Convert a stable-baselines3 zip (+ its ``vecnormalize.pkl``) into a policy folder.

    This UNPICKLES the zip's objects and the statistics file, which runs any code they hold:
    only with ``trust_pickle=True``, for files from a source you trust.
    """
    if not trust_pickle:
        raise InputError(
            f"{str(zip_path)!r} is a pickle-based stable-baselines3 file; loading it runs code "
            "from the file. Pass --trust-pickle only if you trust its source"
        )
    import pickle
    import zipfile

    zip_path = Path(zip_path)
    cls = algorithm_class(algorithm, f"--algo {algorithm}")
    if not zip_path.is_file():
        raise InputError(f"{str(zip_path)!r}: model zip not found")
    try:
        model = cls.load(zip_path, device="cpu")
    except (zipfile.BadZipFile, EOFError, pickle.UnpicklingError, KeyError, ValueError) as err:
        raise RunError(f"{str(zip_path)!r} is not a readable {cls.__name__} zip "
                       f"({excerpt(str(err), 60)})") from None  # fmt: skip
    vn = None
    if vecnormalize_path is not None:
        vp = Path(vecnormalize_path)
        try:
            with vp.open("rb") as fh:
                vn = pickle.load(fh)
        except (OSError, EOFError, pickle.UnpicklingError, AttributeError) as err:
            raise RunError(f"{str(vp)!r} is not a readable VecNormalize pickle "
                           f"({excerpt(str(err), 60)})") from None  # fmt: skip
    return save_policy_folder(dst, model, vn, config=config, extra=extra)


__all__ = [
    "ALGORITHMS",
    "ObsNormalization",
    "PolicyFolder",
    "SB3Policy",
    "algorithm_class",
    "apply_normalization",
    "import_sb3",
    "is_policy_folder",
    "load_training_state",
    "normalization_to_json",
    "read_policy_folder",
    "save_policy_folder",
    "space_from_json",
    "space_to_json",
]
