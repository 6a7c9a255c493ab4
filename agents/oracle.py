"""The per-case oracle: the open-loop bank profile that minimises an env's J with full knowledge.

For one case the oracle searches an open-loop bank profile and flies it through the env itself
(the same physics, the same cost: its J *is* the env's J). The profile:

* bank magnitude piecewise linear in the air-relative speed, ``n_knots`` knots evenly spaced
  from the gate speed to the case's interface speed (clipped to [0, 180] deg);
* in the range variant, ``n_reversals`` reversal speeds (sign changes of the bank, starting on
  the right); none in the altitude variant, where the crossrange does not count.

The speed used is the running minimum of the observed air-relative speed (the speed rises a
little after the interface, before the drag builds), so the profile is a function of a
monotone variable. The search is CMA-ES (Hansen's ``cma`` package) on [0, 1]^n (bounds handled
by ``cma``): one restart per start kind of ``start`` (random points, the nominal case's
oracle, another oracle folder's profile of the case, or a policy's flight of the case), each
with its own seed, then one run with ``refine_knots`` more knots warm-started from the best
profile (the default, n - 1 more, halves every interval, so the finer family holds the coarse
optimum and starts from it), and with ``refine_levels`` > 1 more such runs, each halving the
intervals of the best so far (6 -> 11 -> 21 knots). A policy start keeps the flight as its
command per guidance cycle (:class:`SequenceProfile`): replayed, it is the flight bit for
bit, so the policy's J is a candidate; its search moves magnitude offsets over time and the
reversal times. (Fitting the
flight to the knots over speed instead, the earlier ``start="pc"``, gave starts 2.8-5 times the
policy's J: ``benchmarks/oracle_policy_fit.py``.)
Convergence evidence kept per case (:func:`evidence`): ``restarts_agree``, how many
*independent* restarts end within 0.5 % of the best restart's J, and ``refine_gain`` (how much
the finest profile lowered J against the level before it, relative; every level's in
``refine_gains``); ``converged`` when at least two independent restarts
agree and the gain is below 0.5 %. Independent: a restart in the knots-over-speed family from a
start that knows nothing of this case's solution: every ``random`` restart (each its own random
point) and at most one restart from each fixed start (``nominal``, ``profile``). A restart from
this case's earlier oracle (``oracle``) or from a policy's flight is a candidate (it can only
lower J) but no evidence: it is a polish of a known point. ``agree_gap``: the second-best
independent restart's J over the best restart's, minus 1 (converged needs it <= 0.5 %);
``restart_spread``: the largest restart J over the smallest, minus 1. Each CMA-ES run stops at
cma's own criteria (``tolfun`` [J]: the best J of the last generations and of the current one
within it) or at its budget, whichever comes first. The case's oracle J is the best profile
found, replayed.

``reach_miss_m``: for cases whose J-optimal profile misses by more than ``reach_threshold_m``,
one more run minimises the miss alone (landing miss in the range variant, gate-altitude miss
otherwise): if even that misses by more than the threshold, the target was out of the case's
reach (for this family of profiles).

On ``EntryGuidanceRange-v1`` (issue 10) the oracle knows the truth: a clairvoyant bound, not an
achievable target. :func:`oracle_gaps` compares evaluated policies with the oracle (``entry-gym
evaluate --oracle DIR``).
"""

from __future__ import annotations

import bisect
import csv
import json
import math
import os
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.episodes import TERM_KEYS, V1_TERM_KEYS
from entry_gym.errors import InputError

CSV_KEYS = (
    "case_index", "J", *TERM_KEYS, "outcome", "abs_altitude_miss_m", "range_miss_m",
    "range_downrange_m", "range_crossrange_m", "peak_heat_flux_indicator", "peak_drag_load_g",
    "n_knots", "knot_speeds_ms", "knot_bank_deg", "reversal_speeds_ms", "J_restarts",
    "J_restarts_coarse", "profile_kind", "start_kinds", "J_starts", "J_policies", "best_start",
    "restart_spread", "restarts_agree", "agree_gap", "J_coarse", "J_refined", "refine_gain",
    "refine_gains", "converged",
    "reach_miss_m", "evaluations", "wall_s",
)  # fmt: skip
#: Extra columns of an ``EntryGuidanceRange-v1`` oracle (its J terms, the deploy point, the
#: navigation floor, the crew load and the limits the profile violates).
V1_CSV_KEYS = (
    *V1_TERM_KEYS, "deploy_miss_m", "deploy_downrange_m", "deploy_crossrange_m",
    "nav_floor_m", "peak_crew_load_g", "bank_travel_deg", "reversals", "violated",
)  # fmt: skip
CONVERGED_GAIN = 0.005  # refine_gain below this: more knots lower J by < 0.5 %
AGREE = 0.005  # restarts whose J is within 0.5 % of the best restart's "agree"
#: Start kinds whose restarts are independent evidence (each random restart, one per fixed
#: start); the others (``oracle``, policy flights) are candidates only.
INDEPENDENT_KINDS = ("random", "nominal", "profile")
#: Start kinds of a restart (``start``, a comma-separated list, one restart each; the other
#: restarts from random points): ``random``; ``nominal``: the oracle of the nominal case
#: (solved once per run, :func:`run_oracle`); ``profile``: ``start_profile``; ``oracle``: this
#: case's profile in the oracle folder ``start_oracle``; any other entry is a policy spec
#: (``pc``, ``pc:informed=true``, ``fixed:45``, ...): that policy's flight of the case,
#: replayed exactly as a :class:`SequenceProfile` and searched in that family.
START_KINDS = ("random", "nominal", "profile", "oracle")
POLICY_KINDS = ("pc", "fixed", "pretrained", "ppo", "sb3")
NOMINAL_INDEX = 1_000_000  # the nominal case's seed stream (no case of a set has this index)
#: The command-line flag of each setting (error messages name it).
FLAGS = {"n_knots": "--knots", "n_reversals": "--reversals", "restarts": "--restarts",
         "max_evals": "--max-evals", "refine_evals": "--refine-evals",
         "refine_levels": "--refine-levels",
         "reversal_evals": "--reversal-evals", "polish_evals": "--polish-evals",
         "start": "--start", "start_sigma": "--start-sigma", "polish_sigma": "--polish-sigma",
         "sigma0": "sigma0", "popsize_growth": "--popsize-growth",
         "sequence_knots": "--sequence-knots", "start_oracle": "--start-oracle",
         "tolfun": "--tolfun", "candidate_evals": "--candidate-evals",
         "refine_sigma": "--refine-sigma", "on_target": "--on-target",
         "refine_restarts": "--refine-restarts"}  # fmt: skip


def start_list(start: str) -> list[str]:
    """The restarts' start kinds of a ``start`` setting (comma-separated). A token with ``=``
    and no ``:`` continues the policy spec before it (``pc:informed=true,sigma1_deg=40`` is
    one start: the predictor-corrector's settings are comma-separated too)."""
    out: list[str] = []
    for t in (t.strip() for t in str(start).split(",")):
        if not t:
            continue
        if out and "=" in t and ":" not in t and ":" in out[-1]:
            out[-1] += "," + t
        else:
            out.append(t)
    return out


@dataclass(frozen=True)
class OracleSettings:
    """Search budget and profile family of the oracle (see the module doc).

    ``max_evals``: [episodes] the budget cap of a CMA-ES run (the i-th random restart gets
    ``max_evals * popsize_growth**i`` and a population ``popsize_growth**i`` times cma's
    default: IPOP-CMA-ES, Auger & Hansen 2005; 1 keeps every restart alike; restarts from a
    given start keep the first's); ``tolfun``: [J] cma's stop on the function value (a run ends
    when its recent best J vary by less; the default, 1e-9, leaves the budget to end it);
    ``candidate_evals``: [episodes] the cap of a restart from a known point (``oracle``, a
    policy's flight: a candidate, no evidence; None: ``max_evals``; 0: the start point alone);
    ``refine_levels``: finer-knot runs in a row, each halving the knot intervals of the best
    so far (the evidence is the last one's gain);
    ``refine_restarts``: every independent restart is carried through the finer-knot
    levels before the restarts are compared (agreement judged in the finest family, where a
    candidate from an earlier oracle already is; ``J_restarts`` then holds the refined J and
    ``J_restarts_coarse`` the J before the levels; the evidence gain is the best restart's
    last level; a candidate that stays best, a knots-over-speed profile at least as fine
    as the refined restarts, is refined by one level only, any other by ``refine_levels``);
    ``refine_sigma``: the initial step of the finer-knot run on [0, 1] (None: ``polish_sigma``
    with polish runs, else half of ``sigma0``); ``on_target``: in the range variants, every
    candidate of a J search over all coordinates (not the reversal-only stage, not the miss
    search) is first put on the target (:func:`on_target_flight`: a Newton
    solve of its downrange and crossrange miss over a uniform offset of its magnitudes and
    its last reversal) and scored by the lowest J flown on the way, so CMA-ES searches the
    smooth on-target surface instead of crawling along the cone of J's landing term (the
    caps then count candidates, each 1 to ``1 + 4 * ON_TARGET_ITERATIONS`` episodes, a
    restart's start J is its start point's after that solve, and ``candidate_evals`` 0 costs up to
    as many episodes);
    ``reversal_evals``: [episodes] of a first stage per
    restart that searches the reversal speeds alone at the start point's magnitudes (0: none);
    ``sigma0``: initial step on [0, 1]; ``reach_threshold_m``: [m] a miss beyond this triggers
    the reachability run; ``start``: the start kinds of the first restarts, comma-separated
    (:data:`START_KINDS` or policy specs; ``max(restarts, len(starts))`` restarts in all);
    ``start_sigma``: the initial step from a given start; ``start_oracle``: the oracle folder
    of the ``oracle`` start; ``sequence_knots``: offset knots of the policy-flight family.
    """

    n_knots: int = 6
    n_reversals: int = 2
    restarts: int = 2
    max_evals: int = 400
    refine_knots: int = 5
    refine_evals: int = 200
    refine_levels: int = 1
    sigma0: float = 0.25
    seed: int = 0
    reach_threshold_m: float = 10e3
    reach_evals: int = 400
    start: str = "random"
    popsize_growth: float = 1.0
    reversal_evals: int = 0
    start_sigma: float = 0.1
    start_profile: dict | None = None
    polish_evals: int = 0
    polish_sigma: float = 0.01
    start_oracle: str | None = None
    sequence_knots: int = 8
    tolfun: float = 1e-9
    candidate_evals: int | None = None
    refine_sigma: float | None = None
    on_target: bool = False
    refine_restarts: bool = False

    def finer_sigma(self) -> float:
        """The initial step of the finer-knot levels on [0, 1]: ``refine_sigma``, else
        ``polish_sigma`` with polish runs, else half of ``sigma0``."""
        if self.refine_sigma is not None:
            return self.refine_sigma
        return self.polish_sigma if self.polish_evals > 0 else 0.5 * self.sigma0

    def __post_init__(self) -> None:
        for key, lo in (("n_knots", 2), ("n_reversals", 0), ("restarts", 1), ("max_evals", 10),
                        ("refine_knots", 0), ("refine_evals", 0), ("reach_evals", 0),
                        ("reversal_evals", 0), ("polish_evals", 0), ("refine_levels", 1),
                        ("sequence_knots", 2)):  # fmt: skip
            v = getattr(self, key)
            if not isinstance(v, int) or isinstance(v, bool) or v < lo:
                raise InputError(f"{FLAGS.get(key, key)} {v!r} must be an integer >= {lo}")
        c = self.candidate_evals
        if c is not None and (not isinstance(c, int) or isinstance(c, bool) or c < 0):
            raise InputError(f"--candidate-evals {c!r} must be an integer >= 0")
        kinds = start_list(self.start)
        if not kinds:
            raise InputError(f"--start {self.start!r}: give at least one start kind")
        for k in kinds:
            if k not in START_KINDS and k.partition(":")[0] not in POLICY_KINDS:
                raise InputError(
                    f"--start {k!r} must be one of {', '.join(START_KINDS)} or a policy spec "
                    f"({', '.join(POLICY_KINDS)}[:...], e.g. pc:informed=true)"
                )
        if "profile" in kinds and self.start_profile is None:
            raise InputError("oracle setting start='profile' needs start_profile")
        if "oracle" in kinds and not self.start_oracle:
            raise InputError(
                "--start-oracle DIR is required with --start oracle (an oracle "
                "folder solved on the same cases)"
            )
        for key in ("start_sigma", "polish_sigma", "sigma0", "refine_sigma"):
            v = getattr(self, key)
            if key == "refine_sigma" and v is None:
                continue
            if not (isinstance(v, int | float) and 0.0 < v <= 1.0):
                raise InputError(f"{FLAGS[key]} {getattr(self, key)!r} must be in (0, 1]")
        if not (isinstance(self.seed, int) and not isinstance(self.seed, bool)
                and self.seed >= 0):  # fmt: skip
            raise InputError(f"--seed {self.seed!r} must be an integer >= 0")
        for key in ("start_sigma", "polish_sigma", "sigma0", "refine_sigma", "tolfun"):
            if isinstance(getattr(self, key), bool):
                raise InputError(f"{FLAGS.get(key, key)} {getattr(self, key)!r} must be a number")
        if not (isinstance(self.tolfun, int | float) and 0.0 < self.tolfun < math.inf):
            raise InputError(f"--tolfun {self.tolfun!r} must be a finite number > 0 [J]")
        for key in ("on_target", "refine_restarts"):
            if not isinstance(getattr(self, key), bool):
                raise InputError(f"{FLAGS[key]} {getattr(self, key)!r} must be true or false")
        if not (1.0 <= self.popsize_growth <= 4.0):
            raise InputError(f"--popsize-growth {self.popsize_growth!r} must be in [1, 4]")


# ----------------------------------------------------------------------------- the env
def make_env(env_spec: str):
    """The unwrapped env of a YAML file or a registered id.

    A YAML file (a path, a ``configs/env/...`` path or a shipped name such as
    ``entry_guidance_range_v1``) goes through the path ``evaluate --env`` uses:
    :func:`entry_gym.resources.resolve_config`, :func:`entry_gym.config.load_config` and
    :func:`entry_gym.envs.make_env` (``EntryGuidanceRange-v1`` for a config with a ``v1:``
    section). A registered id (``EntryGuidance-v0``, ``EntryGuidanceRange-v0``,
    ``EntryGuidanceRange-v1``) goes through ``gymnasium.make``.
    """
    import gymnasium as gym

    env_id = env_spec if ":" in env_spec else f"entry_gym:{env_spec}"
    p = Path(env_spec)
    if p.suffix not in (".yaml", ".yml") and not p.is_file():
        try:
            with warnings.catch_warnings():  # gymnasium flags v0 as "out of date" beside v1
                warnings.filterwarnings("ignore", message=".*is out of date.*")
                return gym.make(env_id).unwrapped
        except gym.error.Error:
            pass  # perhaps a shipped config name
    from entry_gym.config import ConfigError, load_config
    from entry_gym.envs import make_env as env_of_config
    from entry_gym.resources import resolve_config

    try:
        path = resolve_config(env_spec, "env", "--env")
    except InputError:
        path = None
    if path is not None and not path.is_file():
        raise InputError(f"--env {env_spec!r}: no such env YAML file")
    if path is None:
        raise InputError(
            f"--env {env_spec!r}: not an env YAML file nor a registered env id; e.g. "
            "EntryGuidance-v0, EntryGuidanceRange-v0, EntryGuidanceRange-v1 or "
            "configs/env/entry_guidance.yaml"
        )
    cfg = load_config(path, "env")
    try:
        return env_of_config(cfg)
    except ConfigError as err:
        raise ConfigError(f"--env {env_spec}: {err}") from None


def is_v1(env) -> bool:
    """True for ``EntryGuidanceRange-v1`` (truth beside the onboard view; J judged at deploy)."""
    return getattr(env, "v1", None) is not None


def term_keys(env) -> tuple[str, ...]:
    """The named terms of the env's J."""
    return (*TERM_KEYS, *V1_TERM_KEYS) if is_v1(env) else TERM_KEYS


def is_ranged(env) -> bool:
    """True for an env whose J charges the landing-site miss."""
    return getattr(env, "range_target_unit_ecef", None) is not None


# ----------------------------------------------------------------------------- profiles
@dataclass(frozen=True)
class BankProfile:
    """An open-loop bank profile over the (running minimum of the) air-relative speed.

    ``knot_speeds_ms`` increasing [m/s]; ``knot_bank_deg`` [deg] magnitudes at them (linear in
    between, held beyond); ``reversal_speeds_ms`` [m/s]: the sign flips when the speed falls
    below each (the flight starts on the right, positive bank).
    """

    knot_speeds_ms: tuple[float, ...]
    knot_bank_deg: tuple[float, ...]
    reversal_speeds_ms: tuple[float, ...] = ()

    def bank_deg(self, speed_ms: float) -> float:
        """Signed bank [deg] at a (monotone) speed [m/s]."""
        v, b = self.knot_speeds_ms, self.knot_bank_deg
        if speed_ms <= v[0]:
            mag = b[0]
        elif speed_ms >= v[-1]:
            mag = b[-1]
        else:
            i = bisect.bisect_right(v, speed_ms) - 1
            mag = b[i] + (b[i + 1] - b[i]) * (speed_ms - v[i]) / (v[i + 1] - v[i])
        n = 0
        for r in self.reversal_speeds_ms:
            n += speed_ms < r
        return mag if n % 2 == 0 else -mag

    def to_json(self) -> dict:
        return {"knot_speeds_ms": list(self.knot_speeds_ms),
                "knot_bank_deg": list(self.knot_bank_deg),
                "reversal_speeds_ms": list(self.reversal_speeds_ms)}  # fmt: skip


def fly_profile(env, case: dict, profile) -> dict:
    """Fly ``profile`` on ``case`` through ``env``; returns the env's final ``info`` (with J).

    A :class:`SequenceProfile` is flown by :func:`fly_sequence`; for a :class:`BankProfile`:

    A reversal falling inside a guidance cycle (the speed at the cycle's end extrapolated from
    the last cycle) starts there: the cycle's command rolls the bank only the part of the
    cycle's rate-limited travel that follows the reversal point, so J is continuous in the
    reversal speeds instead of a staircase of whole cycles.
    """
    if isinstance(profile, SequenceProfile):
        return fly_sequence(env, case, profile)
    obs, info = env.reset(options={"case": case})
    v_min = v_prev = float(info["speed_ms"])
    rate = env.config.bank_rate_limit_degs
    step_deg = None if rate is None else rate * env.config.guidance_period_s
    action = np.zeros(1, dtype=np.float32)
    while True:
        bank = profile.bank_deg(v_min)
        dv = v_prev - v_min
        if step_deg is not None and dv > 0.0:
            v_next = v_min - dv
            for r in profile.reversal_speeds_ms:
                if v_next < r <= v_min:  # a reversal inside this cycle, at fraction f
                    f = (v_min - r) / dv
                    new = profile.bank_deg(r - 1e-9)
                    now = float(info["bank_deg"])
                    travel = (1.0 - f) * step_deg
                    bank = now + max(-travel, min(travel, new - now))
                    break
        action[0] = bank / 180.0
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            return info
        v_prev = v_min
        v_min = min(v_min, float(info["speed_ms"]))


@dataclass(frozen=True)
class SequenceProfile:
    """A flown policy's bank commands as an open-loop profile over the guidance cycle, with
    a smooth correction the search moves.

    ``base_bank_deg`` [deg]: the signed command of every guidance cycle of the flight (held
    after the last); ``period_s`` [s]: the guidance period; ``offset_knot_s`` [s] and
    ``offset_deg`` [deg]: a magnitude offset piecewise linear over the cycle's start time
    (held beyond the knots); ``reversal_shift_s`` [s]: one shift per sign change of the base
    (later when positive). With no offset and no shift it replays the flight exactly (the env
    is deterministic for a case), so the policy's J is a candidate of the search. A shifted
    reversal that falls inside a cycle blends that cycle's command (the fraction of the cycle
    on each side); the rate- and acceleration-limited actuator of v1 often moves alike for
    such part-cycle commands, so J there steps with whole cycles.
    """

    base_bank_deg: tuple[float, ...]
    period_s: float
    offset_knot_s: tuple[float, ...] = ()
    offset_deg: tuple[float, ...] = ()
    reversal_shift_s: tuple[float, ...] = ()

    def base_reversals(self) -> list[int]:
        """Cycles where the sign of the base command changes (zero commands keep the sign)."""
        out, sign = [], 0.0
        for k, b in enumerate(self.base_bank_deg):
            if b != 0.0:
                s = math.copysign(1.0, b)
                if sign != 0.0 and s != sign:
                    out.append(k)
                sign = s
        return out

    def _initial_sign(self) -> float:
        for b in self.base_bank_deg:
            if b != 0.0:
                return math.copysign(1.0, b)
        return 1.0

    def bank_deg(self, k: int) -> float:
        """Signed bank command [deg] of guidance cycle ``k``."""
        base = self.base_bank_deg
        b = base[min(k, len(base) - 1)]
        off = 0.0
        if self.offset_knot_s:
            off = float(np.interp(k * self.period_s, self.offset_knot_s, self.offset_deg))
        mag = min(180.0, max(0.0, abs(b) + off)) if off != 0.0 else abs(b)
        revs = self._revs
        if not any(self.reversal_shift_s):  # the base's own signs (exact when off == 0)
            return (math.copysign(1.0, b) if b != 0.0 else self._sign_at(k)) * mag
        # the shifted sign, averaged over the cycle [t, t + period)
        t0, p = k * self.period_s, self.period_s
        bounds = sorted((r * p + d) for r, d in zip(revs, self.reversal_shift_s, strict=False))
        s0 = self._initial_sign()
        n_before = sum(t <= t0 for t in bounds)
        inside = [t for t in bounds if t0 < t < t0 + p]
        sign = s0 * (-1.0) ** n_before
        acc, last = 0.0, t0
        for t in inside:
            acc += sign * (t - last)
            sign, last = -sign, t
        acc += sign * (t0 + p - last)
        return mag * acc / p

    def _sign_at(self, k: int) -> float:
        n = sum(r <= k for r in self._revs)
        return self._initial_sign() * (-1.0) ** n

    @property
    def _revs(self) -> list[int]:
        cached = self.__dict__.get("_revs_cache")
        if cached is None:
            cached = self.base_reversals()
            object.__setattr__(self, "_revs_cache", cached)
        return cached

    def to_json(self) -> dict:
        return {"base_bank_deg": list(self.base_bank_deg), "period_s": self.period_s,
                "offset_knot_s": list(self.offset_knot_s), "offset_deg": list(self.offset_deg),
                "reversal_shift_s": list(self.reversal_shift_s)}  # fmt: skip


#: The sequence family's search box: magnitude offsets within +- this [deg] (a uniform 2 deg
#: offset of the v1 informed PC's flight of test case 0 already raises J from 3.39 to 6.3: the
#: limit charges jump), reversal shifts within +- this [s] (under a third of the about 35 s
#: between a v1 PC's reversals).
SEQUENCE_OFFSET_DEG = 10.0
SEQUENCE_SHIFT_S = 10.0


def policy_flight(env, case: dict, spec: str) -> tuple[SequenceProfile, dict]:
    """Fly ``case`` with the policy ``spec`` (``evaluate``'s spec, built for the env's config:
    on v1 ``pc`` is the onboard predictor-corrector, ``pc:informed=true`` the one handed the
    truth); returns its commands as a :class:`SequenceProfile` and the flight's final info."""
    from agents.policies import make_policy

    pol = make_policy(spec, env.config)
    obs, info = env.reset(options={"case": case})
    hook = getattr(pol, "reset_episode", None)
    if hook is not None:
        hook(env)
    cmds = []
    start = np.ones((1,), dtype=bool)
    state = None
    while True:
        action, state = pol.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros((1,), dtype=bool)
        a = np.asarray(action, dtype=np.float32).reshape(-1)
        cmds.append(float(a[0]) * 180.0)
        obs, _, term, trunc, info = env.step(a)
        if term or trunc:
            break
    return SequenceProfile(tuple(cmds), float(env.config.guidance_period_s)), info


def fly_sequence(env, case: dict, profile: SequenceProfile) -> dict:
    """Fly a :class:`SequenceProfile` (one command per guidance cycle); the final info."""
    env.reset(options={"case": case})
    action = np.zeros(1, dtype=np.float32)
    k = 0
    while True:
        action[0] = profile.bank_deg(k) / 180.0
        _, _, term, trunc, info = env.step(action)
        if term or trunc:
            return info
        k += 1


class _SpeedFamily:
    """The knot-over-speed family on [0, 1]^(knots + reversals) (:func:`decode`)."""

    kind = "speed"

    def __init__(self, speeds: np.ndarray, n_rev: int):
        self.speeds, self.n_rev = speeds, n_rev
        self.dim = speeds.shape[0] + n_rev
        self.n_knots = speeds.shape[0]
        self.gate_knot = 0  # the knot at the gate speed: the on-target gate-altitude knob

    def decode(self, x):
        return decode(x, self.speeds, self.n_rev)

    def encode(self, profile):
        return encode(profile, self.speeds, self.n_rev)

    def last_reversal(self, x) -> int | None:
        """Index in ``x`` of the last (lowest-speed) reversal above the bottom 2 % of the span;
        None without one. A reversal at the bottom (a padded or parked one) never fires, the
        guided flight ending at the gate speed, and one within 2 % of it (about 130 m/s above
        the gate) has too little crossrange authority to be the knob: it is left as it is."""
        k = self.n_knots
        v = np.asarray(x, dtype=float)[k : k + self.n_rev]
        live = np.flatnonzero(v > 2.0 * ON_TARGET_STEP[1])
        if live.size == 0:
            return None
        return k + int(live[np.argmin(v[live])])

    def finer(self, extra: int) -> _SpeedFamily:
        k = self.n_knots + extra
        return _SpeedFamily(np.linspace(self.speeds[0], self.speeds[-1], k), self.n_rev)


class _SequenceFamily:
    """A policy flight's commands with magnitude offsets on ``n_knots`` knots over the
    flight's time and a shift per reversal, on [0, 1]^(knots + reversals); 0.5 everywhere is
    the flight itself."""

    kind = "sequence"

    def __init__(self, base: SequenceProfile, n_knots: int):
        self.base = SequenceProfile(base.base_bank_deg, base.period_s)
        t_end = max(base.period_s, (len(base.base_bank_deg) - 1) * base.period_s)
        self.knots = tuple(float(t) for t in np.linspace(0.0, t_end, n_knots))
        self.n_knots = n_knots
        self.n_rev = len(self.base.base_reversals())
        self.dim = n_knots + self.n_rev
        self.gate_knot = n_knots - 1  # the last offset knot in time: the gate-altitude knob

    def decode(self, x):
        x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
        k = self.n_knots
        off = tuple(float(v) for v in (2.0 * x[:k] - 1.0) * SEQUENCE_OFFSET_DEG)
        sh = tuple(float(v) for v in (2.0 * x[k:] - 1.0) * SEQUENCE_SHIFT_S)
        return SequenceProfile(self.base.base_bank_deg, self.base.period_s, self.knots, off, sh)

    def encode(self, profile):
        off = (np.interp(self.knots, profile.offset_knot_s, profile.offset_deg)
               if profile.offset_knot_s else np.zeros(self.n_knots))  # fmt: skip
        sh = np.zeros(self.n_rev)
        sh[: len(profile.reversal_shift_s)] = profile.reversal_shift_s[: self.n_rev]
        x = np.concatenate([0.5 + 0.5 * off / SEQUENCE_OFFSET_DEG,
                            0.5 + 0.5 * sh / SEQUENCE_SHIFT_S])  # fmt: skip
        return np.clip(x, 0.0, 1.0)

    def last_reversal(self, x) -> int | None:
        """Index in ``x`` of the shift of the flight's last reversal; None without one."""
        return None if self.n_rev == 0 else self.n_knots + self.n_rev - 1

    def finer(self, extra: int) -> _SequenceFamily:
        return _SequenceFamily(self.base, self.n_knots + extra)


def family_of(profile, env, case: dict, n_rev: int, n_knots: int | None = None):
    """The search family holding ``profile`` (its own knots unless ``n_knots``)."""
    if isinstance(profile, SequenceProfile):
        return _SequenceFamily(profile, n_knots or max(2, len(profile.offset_knot_s)))
    _, info0 = env.reset(options={"case": case})
    k = n_knots or len(profile.knot_speeds_ms)
    return _SpeedFamily(_knot_speeds(float(env.config.gate_speed_ms), float(info0["speed_ms"]),
                                     k), n_rev)  # fmt: skip


def _knot_speeds(v_gate: float, v_top: float, n: int) -> np.ndarray:
    return np.linspace(v_gate, v_top, n)


def decode(x: np.ndarray, speeds: np.ndarray, n_reversals: int) -> BankProfile:
    """[0, 1]^(knots + reversals) -> profile: magnitudes 180 x [deg]; reversal speeds spread
    over the knot span, sorted from high to low."""
    k = speeds.shape[0]
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    mags = tuple(float(v) for v in 180.0 * x[:k])
    lo, hi = float(speeds[0]), float(speeds[-1])
    rev = tuple(sorted((float(lo + f * (hi - lo)) for f in x[k : k + n_reversals]), reverse=True))
    return BankProfile(tuple(float(v) for v in speeds), mags, rev)


def encode(profile: BankProfile, speeds: np.ndarray, n_reversals: int) -> np.ndarray:
    """The inverse of :func:`decode` on new knot speeds (magnitudes resampled linearly)."""
    mags = np.interp(speeds, profile.knot_speeds_ms, profile.knot_bank_deg) / 180.0
    lo, hi = float(speeds[0]), float(speeds[-1])
    rev = [(r - lo) / (hi - lo) for r in profile.reversal_speeds_ms][:n_reversals]
    rev += [0.0] * (n_reversals - len(rev))
    return np.clip(np.concatenate([mags, rev]), 0.0, 1.0)


def _miss_of(info: dict, ranged: bool) -> float:
    """[m] the miss the reachability run minimises (failed endings: their charged miss): the
    deploy miss where the env judges one (v1), the landing miss in the range variant, else the
    gate-altitude miss."""
    if "deploy_miss_m" in info:
        return float(info["deploy_miss_m"])
    return float(info["range_miss_m"] if ranged else info["abs_altitude_miss_m"])


#: [m] the on-target solve stops when the landing (range variant) or deploy (v1) point is this
#: close to the target: J's landing term then costs < 0.05 % of J.
ON_TARGET_TOL_M = 3.0
#: Newton steps of the on-target solve per candidate (each one episode).
ON_TARGET_ITERATIONS = 4
#: [0, 1] finite-difference steps of the on-target Jacobian, per knob: the uniform magnitude
#: offset (knots over speed: 0.9 deg; a policy flight's offsets: 0.1 deg), the last reversal
#: (1 % of the knot span's speed; a policy flight's: 0.2 s of its +-10 s shift) and, where J
#: charges the gate altitude, the gate knot (as the offset).
ON_TARGET_STEP = (0.005, 0.01, 0.005)
#: [0, 1] the largest on-target Newton step of each knob.
ON_TARGET_MAX_STEP = 0.1
#: [m] a candidate farther off than this is scored as flown (the knobs' linear model does
#: not reach that far; CMA-ES first brings its candidates nearer). Compared with the norm of
#: the whole residual: with the gate altitude (weighted 5 in the range variant) that is 30 km
#: of landing miss, or 6 km of gate-altitude miss.
ON_TARGET_REACH_M = 30e3


def miss_vector(info: dict) -> np.ndarray:
    """[m] (downrange, crossrange) of the point J judges: the deploy point on v1, the landing
    point in the range variant."""
    if "deploy_downrange_m" in info:
        return np.array([float(info["deploy_downrange_m"]), float(info["deploy_crossrange_m"])])
    return np.array([float(info["range_downrange_m"]), float(info["range_crossrange_m"])])


@dataclass(frozen=True)
class GateAltitude:
    """The third on-target condition, where J also charges the gate altitude (the range
    variant; v1 does not): the signed miss ``altitude - target_altitude_m`` [m] at the gate,
    weighted by ``weight`` = (its J per metre) / (the landing term's J per metre), so the
    solve's residual is in landing-equivalent metres and :data:`ON_TARGET_TOL_M` bounds J's
    two cones alike."""

    target_altitude_m: float
    weight: float

    def residual(self, info: dict) -> float:
        h = info["gate"]["altitude_m"] if "gate" in info else info["altitude_m"]
        return self.weight * (float(h) - self.target_altitude_m)


def gate_altitude_of(env) -> GateAltitude | None:
    """The gate-altitude condition of ``env``'s J (None where J does not charge it, or
    without a landing term to weigh it against)."""
    w = getattr(env, "weights", None)
    if w is None or not is_ranged(env) or w.w_miss <= 0.0 or w.w_range <= 0.0:
        return None
    per_m = (w.w_miss / w.ref_miss_m) / (w.w_range / w.ref_range_m)
    return GateAltitude(float(env.config.target_altitude_m), float(per_m))


def _knobs(fam, x: np.ndarray, gate: GateAltitude | None) -> list[int]:
    """The knobs the solve moves, as indices into :data:`ON_TARGET_STEP`: the uniform offset
    (0), the last reversal flown (1; none without one) and, with ``gate``, the gate knot (2)."""
    return [0] + ([1] if fam.last_reversal(x) is not None else []) + ([2] if gate else [])


def _with_knobs(fam, x: np.ndarray, d: np.ndarray, j_rev: int | None) -> np.ndarray:
    y = np.array(x, dtype=float)
    y[: fam.n_knots] += d[0]
    if j_rev is not None:
        y[j_rev] += d[1]
    y[fam.gate_knot] += d[2]
    return np.clip(y, 0.0, 1.0)


def _fd_jacobian(flown, fam, x, d, r, j_rev, knobs):
    """Forward-difference Jacobian of the residual ``r`` over ``knobs`` at offset ``d``
    (:data:`ON_TARGET_STEP`); None when a probe flight has no finite residual."""
    a = np.zeros((r.shape[0], len(knobs)))
    for col, i in enumerate(knobs):
        e = np.zeros(3)
        e[i] = ON_TARGET_STEP[i]
        ri = flown(_with_knobs(fam, x, d + e, j_rev))
        if ri is None:
            return None
        a[:, col] = (ri - r) / ON_TARGET_STEP[i]
    return a


def on_target_flight(
    fly, fam, x: np.ndarray, jac: dict, gate: GateAltitude | None = None
) -> tuple[float, np.ndarray, int]:
    """Put candidate ``x`` on the target: returns (the lowest J flown, its point, episodes).

    The knobs are a uniform offset of every magnitude knot (the downrange), the last reversal
    that is flown (the crossrange; none when the profile has no reversal, and then the
    crossrange is not solved) and, with ``gate`` (:func:`gate_altitude_of`: J charges the
    gate altitude too, a third cone), the knot at the gate (the gate altitude); a Newton
    solve of the residual (:func:`miss_vector`, and ``gate``'s weighted altitude miss) over
    them, its Jacobian by finite differences (:data:`ON_TARGET_STEP`) and Broyden's update
    after each step, kept in ``jac`` from candidate to candidate of a run (refreshed when a
    full step does not halve the residual), steps clipped to :data:`ON_TARGET_MAX_STEP`; it
    stops within :data:`ON_TARGET_TOL_M` or after :data:`ON_TARGET_ITERATIONS` steps, and
    does not start beyond :data:`ON_TARGET_REACH_M`. A flight without a finite residual (a
    failed ending) ends the solve. Every flown point is a candidate (the unprojected ``x``
    too), so the result is never worse than ``x`` and a case whose optimum lies off the
    target keeps it. ``fly(x)`` returns the env's final ``info`` of ``fam.decode(x)``.
    """
    x = np.asarray(x, dtype=float)
    j_rev = fam.last_reversal(x)
    knobs = _knobs(fam, x, gate)
    n_d = len(knobs)
    best = [float("inf"), x]
    n = 0

    def flown(xi):
        nonlocal n
        info = fly(xi)
        n += 1
        if float(info["J"]) < best[0]:
            best[0], best[1] = float(info["J"]), xi
        m = miss_vector(info)
        r = np.array([m[0]] + ([m[1]] if j_rev is not None else [])
                     + ([gate.residual(info)] if gate else []))  # fmt: skip
        return r if bool(np.all(np.isfinite(r))) else None

    r = flown(x)
    d = np.zeros(3)
    a = jac.get("A")
    a = None if a is None or a.shape != (n_d, n_d) else a
    for _ in range(ON_TARGET_ITERATIONS):
        if r is None or not (ON_TARGET_TOL_M < float(np.linalg.norm(r)) <= ON_TARGET_REACH_M):
            break
        if a is None:  # finite differences at the present point
            a = _fd_jacobian(flown, fam, x, d, r, j_rev, knobs)
            if a is None:
                break
        s_ = np.zeros(n_d)
        try:
            s_[:] = np.linalg.lstsq(a, -r, rcond=None)[0]
        except np.linalg.LinAlgError:
            a = None
            break
        clipped = bool(np.any(np.abs(s_) > ON_TARGET_MAX_STEP))
        s_ = np.clip(s_, -ON_TARGET_MAX_STEP, ON_TARGET_MAX_STEP)
        if not np.all(np.isfinite(s_)) or not np.any(s_):
            a = None
            break
        step = np.zeros(3)
        step[knobs] = s_
        r1 = flown(_with_knobs(fam, x, d + step, j_rev))
        if r1 is None:
            a = None  # a failed flight: the Jacobian is not handed on
            break
        a = a + np.outer(r1 - r - a @ s_, s_) / float(s_ @ s_)  # Broyden
        if not clipped and float(np.linalg.norm(r1)) > 0.5 * float(np.linalg.norm(r)):
            a = None  # a poor full step: a fresh Jacobian next
        if float(np.linalg.norm(r1)) < float(np.linalg.norm(r)):
            d, r = d + step, r1
    jac["A"] = a if a is not None and bool(np.all(np.isfinite(a))) else None
    return best[0], best[1], n


def _cma_run(
    objective,
    x0: np.ndarray,
    sigma0: float,
    max_evals: int,
    seed: int,
    popsize: int | None = None,
    mask: np.ndarray | None = None,
    tolfun: float = 1e-9,
):
    """One bounded CMA-ES run; returns (best x, best f, evaluations).

    ``popsize``: cma's population (None: its default, 4 + 3 ln n); ``mask``: search only the
    coordinates where it is True, the others held at ``x0``'s values; ``tolfun``: cma's stop
    on the function value (the run also ends at ``max_evals``). ``objective(x)`` returns J, or
    (J, the point actually flown), which is then the point kept (the on-target search)."""
    import cma

    x0 = np.clip(np.asarray(x0, dtype=float), 0.0, 1.0)
    free = np.ones(x0.shape, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)

    k = int(free.sum())

    def full(z):
        x = x0.copy()
        x[free] = z[:k]  # a 1-D search carries a second, unused coordinate: cma needs n >= 2
        return x

    opts = {"bounds": [0.0, 1.0], "maxfevals": max_evals, "seed": seed + 1, "verbose": -9,
            "tolfun": tolfun, "tolx": 1e-7, "tolflatfitness": 20}  # fmt: skip
    if popsize is not None:
        opts["popsize"] = int(popsize)
    es = cma.CMAEvolutionStrategy(list(x0[free]) + [0.5] * (k < 2), sigma0, opts)

    def score(x):
        v = objective(x)
        return (
            (float(v[0]), np.asarray(v[1], dtype=float))
            if isinstance(v, tuple)
            else (float(v), np.asarray(x, dtype=float))
        )

    best_f, best_x = score(x0)  # the start point counts: a warm start never loses
    n = 1
    while not es.stop():
        zs = es.ask()
        scored = [score(full(np.asarray(z))) for z in zs]
        fs = [v for v, _ in scored]
        n += len(zs)
        es.tell(zs, fs)
        i = int(np.argmin(fs))
        if fs[i] < best_f:
            best_f, best_x = scored[i]
    return best_x, best_f, n


def _row_of(info: dict, env) -> dict:
    """The oracle row's flight columns from the replayed profile's final ``info``."""
    row = {
        "J": float(info["J"]),
        **{k: float(info[k]) for k in term_keys(env)},
        "outcome": info["outcome"],
        "abs_altitude_miss_m": float(info["abs_altitude_miss_m"]),
        "range_miss_m": None if info["range_miss_m"] is None else float(info["range_miss_m"]),
        "range_downrange_m": float(info.get("range_downrange_m", 0.0)),
        "range_crossrange_m": float(info.get("range_crossrange_m", 0.0)),
        "peak_heat_flux_indicator": float(info["peak_heat_flux_indicator"]),
        "peak_drag_load_g": float(info["peak_drag_load_g"]),
    }
    if is_v1(env):
        act = info.get("bank_activity") or {}
        row.update({
            "deploy_miss_m": float(info["deploy_miss_m"]),
            "deploy_downrange_m": float(info["deploy_downrange_m"]),
            "deploy_crossrange_m": float(info["deploy_crossrange_m"]),
            # the navigation floor: the horizontal distance between the navigated and the true
            # deploy point (the miss of a policy that puts its navigated point on the target)
            "nav_floor_m": float(info["nav_deploy_position_error_m"]),
            "peak_crew_load_g": float(info["peak_crew_load_g"]),
            "bank_travel_deg": float(act.get("bank_travel_deg", float("nan"))),
            "reversals": int(act.get("reversals", 0)),
            "violated": sorted(k for k, v in (info.get("violations") or {}).items()
                               if v["violated"]),
        })  # fmt: skip
    return row


def independent(kinds: list[str]) -> list[bool]:
    """Which restarts (by start kind, in order) are independent evidence: every ``random``
    one, the first fixed start (``nominal`` or ``profile``: both start at ``start_profile``,
    so they count once together); never one from this case's earlier oracle or a policy's
    flight (a polish of a known point)."""
    seen: set[str] = set()
    out = []
    for k in kinds:
        # ``nominal`` and ``profile`` both start at ``start_profile``: one fixed start
        key = "fixed" if k in ("nominal", "profile") else k
        out.append(k == "random" or (k in INDEPENDENT_KINDS and key not in seen))
        seen.add(key)
    return out


def evidence(j_restarts: list[float], kinds: list[str], refine_gain: float | None) -> dict:
    """The convergence evidence of a case from its restarts' J and start kinds and the
    finer run's gain: ``restarts_agree`` (independent restarts within 0.5 % of the best
    restart, :data:`AGREE`), ``agree_gap`` (the second-best independent restart's J over the
    best restart's, minus 1; None with fewer than two), ``restart_spread`` and
    ``converged`` (two independent restarts agree and the finer knots gain < 0.5 %)."""
    j_min = min(j_restarts)
    ind = sorted(j for j, i in zip(j_restarts, independent(kinds), strict=True) if i)
    agree = sum(j <= j_min * (1.0 + AGREE) for j in ind)
    return {
        "restart_spread": (max(j_restarts) - j_min) / j_min,
        "restarts_agree": agree,
        "agree_gap": (ind[1] - j_min) / j_min if len(ind) >= 2 else None,
        "converged": bool(refine_gain is not None and refine_gain < CONVERGED_GAIN
                          and agree >= 2),
    }  # fmt: skip


def profile_of(d: dict):
    """The profile of its JSON form (an oracle row or ``start_profile``): a
    :class:`SequenceProfile` for a row whose ``profile_kind`` is ``sequence`` (or the JSON of
    one), else a :class:`BankProfile`."""
    if d.get("profile_kind") == "sequence":
        d = d["sequence"]
    if "base_bank_deg" in d:
        return SequenceProfile(tuple(float(v) for v in d["base_bank_deg"]), float(d["period_s"]),
                               tuple(float(v) for v in d.get("offset_knot_s", ())),
                               tuple(float(v) for v in d.get("offset_deg", ())),
                               tuple(float(v) for v in d.get("reversal_shift_s", ())))  # fmt: skip
    return BankProfile(tuple(float(v) for v in d["knot_speeds_ms"]),
                       tuple(float(v) for v in d["knot_bank_deg"]),
                       tuple(float(v) for v in d.get("reversal_speeds_ms", ())))  # fmt: skip


def nominal_start(env, settings: OracleSettings) -> OracleSettings:
    """``settings`` with ``start_profile`` set to the oracle of the nominal case (no
    dispersion; on v1 perfect navigation and calm air), searched from random starts with the
    same budget: the start point of the ``nominal`` restart of every case."""
    from dataclasses import replace

    from entry_gym.envs.dispersions import nominal_case

    row = solve_case(env, nominal_case(), replace(settings, start="random", reach_evals=0),
                     NOMINAL_INDEX)  # fmt: skip
    prof = {k: row[k] for k in ("knot_speeds_ms", "knot_bank_deg", "reversal_speeds_ms")}
    return replace(settings, start_profile=prof)


_ORACLE_CACHE: dict[str, tuple[list[dict], dict]] = {}


def stored_profile(folder: str, case: dict, case_index: int):
    """The profile of case ``case_index`` in the oracle folder ``folder`` (``--start
    oracle``), after checking that folder solved this very case."""
    if folder not in _ORACLE_CACHE:
        try:
            _ORACLE_CACHE[folder] = read_oracle(folder)
        except InputError as err:
            raise InputError(str(err).replace("--oracle", "--start-oracle", 1)) from None
    rows, meta = _ORACLE_CACHE[folder]
    solved = meta.get("cases_values") or []
    row = next((r for r in rows if int(r["case_index"]) == case_index), None)
    if row is None or case_index >= len(solved) or solved[case_index] != case:
        raise InputError(f"--start-oracle {folder!r}: holds no solution of case {case_index} "
                         "of these cases (run it on the same case file)")  # fmt: skip
    return profile_of(row)


def solve_case(env, case: dict, settings: OracleSettings, case_index: int = 0) -> dict:
    """The oracle of one case: the best profile, its flown J and terms, and the evidence.

    One restart per start kind of ``settings.start`` (then random ones up to
    ``settings.restarts``; IPOP growth by ``popsize_growth``), each in its family (the
    knots-over-speed family, or a policy flight's :class:`SequenceProfile`), each a CMA-ES run
    whose start point counts as a candidate (a warm start never loses), optionally preceded
    by the reversal-only stage (speed family) and followed by the small-step polish run; then
    the finer-knot run (every knot interval halved) warm-started from the best (with
    ``refine_restarts``, from every independent restart before they are compared); the profile
    kept is the best found, replayed.
    """
    t0 = time.perf_counter()
    s = settings
    ranged = is_ranged(env)
    n_rev = s.n_reversals if ranged else 0
    _, info0 = env.reset(options={"case": case})
    v_gate = float(env.config.gate_speed_ms)
    v_top = float(info0["speed_ms"])
    gate = gate_altitude_of(env)  # the range variant's third cone (None on v1)
    evals = 0

    def run(fam, x0, sigma0, budget, seed, objective="J", popsize=None, mask=None):
        nonlocal evals
        first: list[float] = []
        project = s.on_target and ranged and objective == "J" and mask is None
        jac: dict = {}

        def fly(x):
            nonlocal evals
            evals += 1
            return fly_profile(env, case, fam.decode(x))

        def f(x):
            if project:  # the lowest J on the way to the target, and its point
                v, x_flown, _ = on_target_flight(fly, fam, x, jac, gate)
                out = (v, x_flown)
            else:
                info = fly(x)
                v = float(info["J"]) if objective == "J" else _miss_of(info, ranged)
                out = v
            if not first:
                first.append(v)
            return out

        if budget == 0:  # the start point alone
            v = f(x0)
            x, fx = (v[1], v[0]) if isinstance(v, tuple) else (np.asarray(x0, dtype=float), v)
        else:
            x, fx, _ = _cma_run(f, x0, sigma0, budget, seed, popsize, mask, s.tolfun)
        return x, fx, first[0]

    rng = np.random.default_rng([s.seed, case_index])
    speed_fam = _SpeedFamily(_knot_speeds(v_gate, v_top, s.n_knots), n_rev)
    kinds = start_list(s.start)
    kinds += ["random"] * (max(s.restarts, len(kinds)) - len(kinds))
    if "nominal" in kinds and s.start_profile is None:  # solve_case alone: nominal first
        s = nominal_start(env, s)
    results = []
    n_random = 0  # IPOP: the i-th random restart grows
    for r, kind in enumerate(kinds):
        x0 = np.concatenate([rng.uniform(0.2, 0.6, s.n_knots), rng.uniform(0.2, 0.8, n_rev)])
        fam, sigma0, j_policy = speed_fam, s.sigma0, None
        if kind in ("nominal", "profile"):
            x0, sigma0 = fam.encode(profile_of(s.start_profile)), s.start_sigma
        elif kind == "oracle":
            prof = stored_profile(str(s.start_oracle), case, case_index)
            fam = family_of(prof, env, case, n_rev)
            x0, sigma0 = fam.encode(prof), s.start_sigma
        elif kind != "random":  # a policy's flight, replayed exactly, and its neighbourhood
            base, info = policy_flight(env, case, kind)
            j_policy = float(info["J"])
            evals += 1
            fam = _SequenceFamily(base, s.sequence_knots)
            x0, sigma0 = np.full(fam.dim, 0.5), s.start_sigma
        seed = s.seed + 1000 * r + case_index
        if fam is speed_fam and n_rev > 0 and s.reversal_evals > 0:  # the reversals alone
            x0, _, _ = run(fam, x0, sigma0, s.reversal_evals, seed + 500,
                           mask=np.arange(fam.dim) >= s.n_knots)  # fmt: skip
        grow = s.popsize_growth ** (n_random if kind == "random" else 0)
        n_random += kind == "random"
        pop0 = 4 + int(3 * math.log(fam.dim))  # cma's default population
        popsize = None if s.popsize_growth == 1.0 else int(round(pop0 * grow))
        budget = int(round(s.max_evals * grow))
        candidate = kind not in INDEPENDENT_KINDS and s.candidate_evals is not None
        if candidate:
            budget = s.candidate_evals  # a known point: a candidate, no evidence
        x, fx, j_start = run(fam, x0, sigma0, budget, seed, popsize=popsize)
        if s.polish_evals > 0 and not (candidate and budget == 0):  # a small-step local run
            x, fx, _ = run(fam, x, s.polish_sigma, s.polish_evals, seed + 250)
        results.append({"start": kind, "fam": fam, "x": x, "J": fx, "J_start": j_start,
                        "J_policy": j_policy})  # fmt: skip
    refining = s.refine_knots > 0 and s.refine_evals > 0
    sig2 = s.finer_sigma()

    def refine(fam0, x0, j0, seed0, levels):
        """``levels`` finer-knot levels from (fam0, x0) of J j0: every knot interval halved,
        level by level, each warm-started from the best so far; (family, profile, J, the last
        level's J, the gain of each level)."""
        fam_b, prof_b, j_b, j_last, level_gains = fam0, fam0.decode(x0), j0, None, []
        level_fam = fam0  # each level halves the previous level's family, kept or not
        for level in range(levels):
            first = level == 0 and fam0 is speed_fam
            fam2 = level_fam.finer(s.refine_knots if first else level_fam.n_knots - 1)
            x2, j_last, _ = run(fam2, fam2.encode(prof_b), sig2, s.refine_evals,
                                seed0 + 100 * level)  # fmt: skip
            level_gains.append((j_b - j_last) / j_b)
            level_fam = fam2
            if j_last <= j_b:  # a tie keeps the finer family (it holds the same profile)
                fam_b, prof_b, j_b = fam2, fam2.decode(x2), j_last
        return fam_b, prof_b, j_b, j_last, level_gains

    for r, (e, ind) in enumerate(zip(results, independent(kinds), strict=True)):
        e["J_coarse"], e["chain"] = e["J"], None
        if s.refine_restarts and refining and ind:  # compared in the finest family
            e["chain"] = refine(e["fam"], e["x"], e["J"], s.seed + 7 + case_index
                                + 10_000 * (r + 1), s.refine_levels)  # fmt: skip
            e["J"] = e["chain"][2]
    j_restarts = [e["J"] for e in results]
    top = min(results, key=lambda e: e["J"])
    fam, x_best, j_coarse = top["fam"], top["x"], top["J_coarse"]
    best, j_best = fam.decode(x_best), j_coarse
    j_refined = None
    gains: list[float] = []  # per refinement level: how much the finer knots lowered J
    if top["chain"] is not None:  # the best restart was refined with the others
        fam, best, j_best, j_refined, gains = top["chain"]
    elif refining:  # a candidate best: with refine_restarts, one already as fine as the
        # refined restarts has its intervals halved once more for the evidence, not
        # refine_levels times (no knot creep); any other gets the levels the restarts got
        fine = fam.kind == "speed" and fam.n_knots >= refined_knots(
            s.n_knots, s.refine_knots, s.refine_levels
        )
        levels = 1 if s.refine_restarts and fine else s.refine_levels
        fam, best, j_best, j_refined, gains = refine(fam, x_best, j_coarse,
                                                     s.seed + 7 + case_index, levels)  # fmt: skip
    info = fly_profile(env, case, best)  # the oracle's J is the env's J of the replayed profile
    miss = _miss_of(info, ranged)
    reach = None
    if s.reach_evals > 0 and miss > s.reach_threshold_m:
        xr, _, _ = run(fam, fam.encode(best), s.sigma0, s.reach_evals, s.seed + 11 + case_index,
                       objective="miss")  # fmt: skip
        reach = min(miss, _miss_of(fly_profile(env, case, fam.decode(xr)), ranged))
    gain = gains[-1] if gains else None  # the last level's: is the finest family converged?
    ev = evidence(j_restarts, [e["start"] for e in results], gain)
    seq = isinstance(best, SequenceProfile)
    prof_cols = ({"knot_speeds_ms": [], "knot_bank_deg": [], "reversal_speeds_ms": []}
                 if seq else best.to_json())  # fmt: skip
    return {
        "case_index": case_index,
        **_row_of(info, env),
        "n_knots": len(best.offset_knot_s) if seq else len(best.knot_speeds_ms),
        **prof_cols,
        "profile_kind": fam.kind,
        "sequence": best.to_json() if seq else None,
        "start_kinds": [e["start"] for e in results],
        "J_starts": [e["J_start"] for e in results],
        "J_policies": [e["J_policy"] for e in results],
        "best_start": top["start"],
        "J_restarts": j_restarts,
        "J_restarts_coarse": [e["J_coarse"] for e in results],
        "restart_spread": ev["restart_spread"],
        "restarts_agree": ev["restarts_agree"],
        "agree_gap": ev["agree_gap"],
        "J_coarse": j_coarse,
        "J_refined": j_refined,
        "refine_gain": gain,
        "refine_gains": gains,
        # converged: at least two independent restarts found the best J within 0.5 % and the
        # finer knots lower it by less than 0.5 % (evidence)
        "converged": ev["converged"],
        "reach_miss_m": reach,
        "evaluations": evals,
        "wall_s": time.perf_counter() - t0,
    }


# ----------------------------------------------------------------------------- reachability
@dataclass(frozen=True)
class ReachResult:
    """The best profile of a penalised search and what its flight gave.

    ``value``: the searched quantity of the best feasible flight ([g] or [m]; NaN when no
    flight met the constraint); ``feasible``: whether it met the constraint; the flown
    ``deploy_miss_m``, ``deploy_downrange_m``, ``deploy_crossrange_m`` [m] and
    ``peak_crew_load_g`` [g]; ``evaluations`` [episodes].
    """

    value: float
    feasible: bool
    deploy_miss_m: float
    deploy_downrange_m: float
    deploy_crossrange_m: float
    peak_crew_load_g: float
    profile: BankProfile
    evaluations: int


def _penalised_search(env, case, settings: OracleSettings, value, excess, weights) -> ReachResult:
    """Minimise ``value(info)`` subject to ``excess(info) <= 0`` over the oracle's profile family.

    Penalty continuation: ``settings.restarts`` independent chains, each a sequence of CMA-ES
    runs on ``value + w * max(0, excess)`` for the increasing ``weights`` (each run from the
    previous one's best, followed by the polish run), so the search first finds the trade and
    then is pushed onto the constraint; the last weight lies far above the constraint's
    Lagrange multiplier (an exact penalty). The first chain starts from
    ``settings.start_profile`` when given. The answer is the best *feasible* flight of any run,
    replayed."""
    s = settings
    ranged = is_ranged(env)
    n_rev = s.n_reversals if ranged else 0
    _, info0 = env.reset(options={"case": case})
    speeds = _knot_speeds(float(env.config.gate_speed_ms), float(info0["speed_ms"]), s.n_knots)
    best: dict[str, Any] = {"f": math.inf}
    w_now = [weights[0]]

    def f(x):
        prof = decode(x, speeds, n_rev)
        info = fly_profile(env, case, prof)
        if info["outcome"] != "gate":
            return 1e9
        c = max(0.0, float(excess(info)))
        val = float(value(info))
        if c == 0.0 and val < best["f"]:
            best.update(f=val, info=info, profile=prof)
        return val + w_now[0] * c

    rng = np.random.default_rng([s.seed, 99])
    evals = 0
    last = None
    for r in range(s.restarts):
        x = np.concatenate([rng.uniform(0.2, 0.6, s.n_knots), rng.uniform(0.2, 0.8, n_rev)])
        sigma = s.sigma0
        if r == 0 and s.start_profile is not None:
            x, sigma = encode(profile_of(s.start_profile), speeds, n_rev), s.start_sigma
        for k, w in enumerate(weights):
            w_now[0] = w
            x, _, n = _cma_run(f, x, sigma, s.max_evals, s.seed + 31 * r + k)
            evals += n
            if s.polish_evals > 0:
                x, _, n = _cma_run(f, x, s.polish_sigma, s.polish_evals, s.seed + 31 * r + k + 7)
                evals += n
            sigma = s.start_sigma
        last = x
    if "info" not in best:  # nothing feasible: report the last run's best flight
        prof = decode(last, speeds, n_rev)
        info = fly_profile(env, case, prof)
        return ReachResult(float("nan"), False, float(info["deploy_miss_m"]),
                           float(info["deploy_downrange_m"]), float(info["deploy_crossrange_m"]),
                           float(info["peak_crew_load_g"]), prof, evals)  # fmt: skip
    info = fly_profile(env, case, best["profile"])  # replayed: the numbers are the env's
    return ReachResult(float(value(info)), True, float(info["deploy_miss_m"]),
                       float(info["deploy_downrange_m"]), float(info["deploy_crossrange_m"]),
                       float(info["peak_crew_load_g"]), best["profile"], evals)  # fmt: skip


def min_load_on_target(env, case, settings: OracleSettings, miss_m: float = 1000.0):
    """The smallest peak crew load [g] with which the deploy point lands within ``miss_m``
    [m] of the target (``EntryGuidanceRange-v1``; the oracle's profile family, flown through
    the env, so the actuator, the winds and the navigated trigger are all in). Penalty
    weights 0.3, 3 and 30 g per km beyond ``miss_m`` (fixed banks trade about 0.005 g per km
    of range; J's own weights about 0.6 g per km)."""
    return _penalised_search(env, case, settings, lambda i: i["peak_crew_load_g"],
                             lambda i: (i["deploy_miss_m"] - miss_m) / 1000.0,
                             (0.3, 3.0, 30.0))  # fmt: skip


def shortest_reach_at_load(env, case, settings: OracleSettings, load_g: float = 4.0):
    """The shortest deploy downrange [m] (signed from the target along the nominal approach,
    positive beyond it) reachable with a peak crew load of at most ``load_g`` [g]. Lift-up
    lands beyond the target, so this is how close to the target the load limit lets a
    flight come (negative: the target is inside the reachable span). Penalty weights 20,
    200 and 2000 km per g beyond ``load_g`` (fixed banks trade about 190 km per g)."""
    return _penalised_search(env, case, settings, lambda i: i["deploy_downrange_m"],
                             lambda i: i["peak_crew_load_g"] - load_g,
                             (2e4, 2e5, 2e6))  # fmt: skip


def _solve_worker(args) -> dict:
    env_spec, case, settings, i = args
    return solve_case(make_env(env_spec), case, settings, i)


def _terms_of_rows(rows: list[dict]) -> tuple[str, ...]:
    """The J terms the rows carry (v1 rows add the deploy, heat-load, bank and limit terms)."""
    return (*TERM_KEYS, *V1_TERM_KEYS) if rows and "deploy" in rows[0] else TERM_KEYS


def oracle_summary(rows: list[dict]) -> dict[str, Any]:
    """Mean/median/p90/p95/max of J, its terms and the misses (v1: the deploy miss, the
    navigation floor and the crew load too); convergence counts."""

    def st(key):
        v = np.array([r[key] for r in rows if r.get(key) is not None], dtype=float)
        if v.size == 0:  # range_miss_m of an env without a landing site
            return None
        return {"mean": float(v.mean()), "median": float(np.median(v)),
                "p90": float(np.percentile(v, 90)), "p95": float(np.percentile(v, 95)),
                "max": float(v.max())}  # fmt: skip

    gains = [r["refine_gain"] for r in rows if r["refine_gain"] is not None]
    # a row without start kinds (a folder older than them) is no evidence: its restarts
    # count as unknown, i.e. not independent
    ev = [evidence(r["J_restarts"], r.get("start_kinds") or ["unknown"] * len(r["J_restarts"]),
                   r["refine_gain"]) for r in rows]  # fmt: skip
    gaps = np.array([e["agree_gap"] for e in ev if e["agree_gap"] is not None], dtype=float)
    out = {
        "n_cases": len(rows),
        "J": st("J"),
        **{f"term_{k}": st(k) for k in _terms_of_rows(rows)},
        "abs_altitude_miss_m": st("abs_altitude_miss_m"),
        "range_miss_m": st("range_miss_m"),
        "restart_spread": st("restart_spread"),
        "restarts_agree": int(sum(e["restarts_agree"] >= 2 for e in ev)),
        "agree_gap": None
        if gaps.size == 0
        else {"median": float(np.median(gaps)), "max": float(gaps.max())},
        "refine_gain_below": int(sum(g < CONVERGED_GAIN for g in gains)),
        "refine_gain_median": float(np.median(gains)) if gains else None,
        "refine_gain_max": float(max(gains)) if gains else None,
        "converged": int(sum(e["converged"] for e in ev)),
        "outcomes": {
            o: sum(r["outcome"] == o for r in rows) for o in sorted({r["outcome"] for r in rows})
        },
        "evaluations_mean": float(np.mean([r["evaluations"] for r in rows])),
        "wall_s_mean": float(np.mean([r["wall_s"] for r in rows])),
    }
    if rows and "deploy_miss_m" in rows[0]:
        for k in ("deploy_miss_m", "nav_floor_m", "peak_crew_load_g"):
            out[k] = st(k)
        viol: dict[str, int] = {}
        for r in rows:
            for name in r.get("violated") or []:
                viol[name] = viol.get(name, 0) + 1
        out["violated"] = dict(sorted(viol.items()))
    return out


def _csv_value(v):
    return json.dumps(v) if isinstance(v, list | tuple) else ("" if v is None else v)


def write_oracle(out: Path, rows: list[dict], meta: dict) -> dict:
    """Write ``oracle.csv`` (one row per case), ``oracle.json`` (rows + meta, read back by
    :func:`read_oracle`), ``summary.json`` and ``summary.md``."""
    out.mkdir(parents=True, exist_ok=True)
    keys = list(CSV_KEYS)
    if rows and "deploy" in rows[0]:
        keys[keys.index("failure") + 1 : keys.index("failure") + 1] = V1_CSV_KEYS
    with (out / "oracle.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for r in rows:
            w.writerow([_csv_value(r.get(k)) for k in keys])
    summary = oracle_summary(rows)
    for name, text in (("oracle.json", json.dumps({"meta": meta, "rows": rows}, indent=1)),
                       ("summary.json", json.dumps({"meta": meta, "summary": summary}, indent=2)),
                       ("summary.md", oracle_markdown(summary, meta))):  # fmt: skip
        tmp = out / f".{name}.tmp"  # replaced whole: an interrupted write leaves the old file
        tmp.write_text(text)
        os.replace(tmp, out / name)
    return summary


def oracle_markdown(summary: dict, meta: dict) -> str:
    s = summary
    lines = [f"# Oracle on {meta.get('env')} ({s['n_cases']} cases of {meta.get('cases')})", "",
             "| J mean | J median | J p90 | J max | range miss mean [km] | p95 [km] "
             "| abs alt miss mean [m] | restart spread median / max | restarts agree "
             "| agree gap median / max | refine gain median / max | converged |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    gm = s["refine_gain_max"]
    ag = s.get("agree_gap")
    pct = "{:.2f} %".format
    ag_s = "-" if ag is None else f"{pct(100 * ag['median'])} / {pct(100 * ag['max'])}"
    gm_s = "-" if gm is None else f"{pct(100 * s['refine_gain_median'])} / {pct(100 * gm)}"
    rm = s["range_miss_m"]
    rm_mean, rm_p95 = ("-", "-") if rm is None else (f"{rm['mean'] / 1e3:.2f}",
                                                     f"{rm['p95'] / 1e3:.2f}")  # fmt: skip
    lines.append(
        f"| {s['J']['mean']:.4f} | {s['J']['median']:.4f} | {s['J']['p90']:.4f} "
        f"| {s['J']['max']:.4f} | {rm_mean} | {rm_p95} | {s['abs_altitude_miss_m']['mean']:.0f} "
        f"| {pct(100 * s['restart_spread']['median'])} / {pct(100 * s['restart_spread']['max'])} "
        f"| {s['restarts_agree']}/{s['n_cases']} | {ag_s} | {gm_s} "
        f"| {s['converged']}/{s['n_cases']} |"
    )
    if s.get("deploy_miss_m"):
        d, f, g = s["deploy_miss_m"], s["nav_floor_m"], s["peak_crew_load_g"]
        lines += ["", "| deploy miss mean [km] | p95 [km] | max [km] | navigation floor mean "
                  "[km] | p95 [km] | peak crew load mean [g] | max [g] | limits violated |",
                  "|---|---|---|---|---|---|---|---|",
                  f"| {d['mean'] / 1e3:.3f} | {d['p95'] / 1e3:.3f} | {d['max'] / 1e3:.3f} "
                  f"| {f['mean'] / 1e3:.3f} | {f['p95'] / 1e3:.3f} | {g['mean']:.2f} "
                  f"| {g['max']:.2f} | {json.dumps(s['violated'])} |"]  # fmt: skip
    lines += [
        "",
        "Converged: at least two independent restarts (random starts, one per fixed "
        "start; not the earlier oracle's or a policy's flight) end within 0.5 % of the "
        "best restart's J (agree gap: the second-best independent one's excess) and "
        "the finer knots lower J by < 0.5 %.",
        "",
        f"Settings: {json.dumps(meta.get('settings'))}",
        "",
    ]
    for ext in meta.get("extensions") or []:  # entry-gym oracle --extend, after the settings
        lines += [f"Extended (--extend): {json.dumps(ext)}", ""]
    return "\n".join(lines) + "\n"


def check_starts(settings: OracleSettings, env, cases: list[dict]) -> None:
    """Fail before any work on a policy start that does not build for the env (its spec error,
    naming ``--start``) or a ``--start-oracle`` folder that did not solve these cases."""
    from agents.policies import make_policy

    for k in start_list(settings.start):
        if k not in START_KINDS:
            try:
                make_policy(k, env.config)
            except InputError as err:
                raise InputError(f"--start {k!r}: {err}") from None
    if "oracle" in start_list(settings.start):
        for i, c in enumerate(cases):
            stored_profile(str(settings.start_oracle), c, i)


#: Version of the search and of its evidence columns, kept in the folder's meta: 2 counts
#: convergence over independent restarts only and grows IPOP over the random restarts only
#: (a folder without the key is version 1); 3 also solves the gate altitude on target where J
#: charges it (the range variant). ``--resume`` refuses a folder of another version.
ALGORITHM_VERSION = 3


def oracle_sha256(path: str | Path) -> str:
    """sha256 of an oracle folder's ``oracle.json`` (or of the file itself): the manifest's
    hash (:func:`entry_gym.outdir.file_sha256`)."""
    from entry_gym.outdir import file_sha256

    p = Path(path)
    return file_sha256(p / "oracle.json" if p.is_dir() else p)[0]


def _same_run(meta: dict, m: dict) -> bool:
    """Same env, settings (a setting a folder predates counts as its default), algorithm
    version and ``--start-oracle`` content (its ``oracle.json`` hash, not only its path)."""
    d = asdict(OracleSettings())
    return (
        meta.get("env") == m.get("env")
        and {**d, **(meta.get("settings") or {})} == {**d, **(m.get("settings") or {})}
        and meta.get("algorithm_version", 1) == m.get("algorithm_version", 1)
        and meta.get("start_oracle_sha256") == m.get("start_oracle_sha256")
        and meta.get("extensions") == m.get("extensions")  # an --extend folder is another run
    )


def run_oracle(
    env_spec: str,
    cases: list[dict],
    settings: OracleSettings,
    out_dir: str | Path,
    meta: dict | None = None,
    workers: int = 1,
    progress: bool = True,
    resume: bool = False,
    before_write=None,
) -> dict:
    """Solve every case (``workers`` processes) and write the oracle folder after each case.

    ``resume``: keep the rows of ``out_dir``'s ``oracle.json`` (same env and settings, each
    row's case equal to the case of that index) and solve only the others. ``before_write``:
    called once the folder is known to be compatible, before anything is written (the CLI
    invalidates the folder's manifest there, so a refused ``--resume`` leaves it intact)."""
    from tqdm.auto import tqdm

    probe = make_env(env_spec)  # fails early on a bad spec
    if settings.on_target and not is_ranged(probe):
        raise InputError(f"--on-target: {env_spec} judges no landing site (the range variants "
                         "EntryGuidanceRange-v0 and -v1 do)")  # fmt: skip
    old = read_oracle(out_dir) if resume and (Path(out_dir) / "oracle.json").is_file() else None
    if "nominal" in start_list(settings.start) and settings.start_profile is None:
        stored = None if old is None else (old[1].get("settings") or {}).get("start_profile")
        # once for the run, kept in the meta (a resumed run takes the stored one)
        settings = (
            nominal_start(probe, settings) if stored is None else replace_settings(settings, stored)
        )
    m = {"env": env_spec, "settings": asdict(settings), "cases_values": cases,
         "algorithm_version": ALGORITHM_VERSION, **(meta or {})}  # fmt: skip
    if "oracle" in start_list(settings.start):
        m["start_oracle_sha256"] = oracle_sha256(str(settings.start_oracle))
    rows: list[dict] = []
    if old is not None:
        old_rows, old_meta = old
        if not _same_run(old_meta, m):
            raise InputError(f"--resume {str(out_dir)!r}: its env, settings, algorithm version "
                             "or --start-oracle content differ from this command's (see its "
                             "oracle.json meta); choose another --out")  # fmt: skip
        old_cases = old_meta.get("cases_values") or []
        rows = [r for r in old_rows if int(r["case_index"]) < len(cases)
                and int(r["case_index"]) < len(old_cases)
                and old_cases[int(r["case_index"])] == cases[int(r["case_index"])]]  # fmt: skip
    if before_write is not None:
        before_write()
    solved = {int(r["case_index"]) for r in rows}
    jobs = [(env_spec, c, settings, i) for i, c in enumerate(cases) if i not in solved]
    bar = tqdm(total=len(jobs), desc="oracle", unit="case", disable=not progress)
    summary: dict = write_oracle(Path(out_dir), rows, m) if rows else {}

    def done(row):  # the folder holds every finished case (an interrupted run keeps them)
        nonlocal summary
        rows.append(row)
        rows.sort(key=lambda r: int(r["case_index"]))
        bar.update(1)
        summary = write_oracle(Path(out_dir), rows, m)

    if workers <= 1:
        env = make_env(env_spec)
        for _, c, st, i in jobs:
            done(solve_case(env, c, st, i))
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers) as ex:
            for row in ex.map(_solve_worker, jobs):
                done(row)
    bar.close()
    return summary


def refined_knots(n_knots: int, refine_knots: int, levels: int) -> int:
    """Speed knots after ``levels`` finer-knot levels from ``n_knots``: the first adds
    ``refine_knots``, each later one halves every interval (k -> 2k - 1), as in
    :func:`solve_case`."""
    k = n_knots
    for level in range(levels):
        k += refine_knots if level == 0 else k - 1
    return k


def _extend_worker(args) -> dict:
    env_spec, case, settings, restart_settings, i, row = args
    return _extend_case(make_env(env_spec), case, settings, restart_settings, i, row)


def _extend_case(env, case, settings, restart_settings, case_index: int, row: dict) -> dict:
    """One row through ``--extend``: the new levels on its best profile (``settings`` None:
    none), then the new independent restarts (``restart_settings`` None: none)."""
    if settings is not None:
        row = extend_row(env, case, settings, case_index, row)
    if restart_settings is not None:
        row = add_restarts_row(env, case, restart_settings, case_index, row)
    return row


def add_restarts_row(env, case: dict, settings: OracleSettings, case_index: int,
                     row: dict) -> dict:  # fmt: skip
    """One oracle row with more independent restarts (``entry-gym oracle --extend DIR
    --add-restarts N``): ``settings`` hold the folder's search with ``start="random"``, N
    restarts and a seed of their own (with the folder's ``refine_restarts``, each new restart
    carried through as many finer-knot levels as DIR's restarts had plus the extensions'
    levels; without, only the best of them, as DIR's were). The new restarts' J, start
    kinds and start J are appended to the row's, so the evidence (restarts agree) is judged
    over all of them; when a new restart's J is below the row's, the row takes that profile,
    its terms and its level gains (the evidence gain is its last level's); ``converged`` is
    recomputed either way."""
    new = solve_case(env, case, settings, case_index)
    out = dict(row)
    if new["J"] < row["J"]:
        keep = ("case_index", "start_kinds", "J_starts", "J_policies", "J_restarts",
                "J_restarts_coarse", "restart_spread", "restarts_agree", "agree_gap",
                "reach_miss_m", "evaluations", "wall_s")  # fmt: skip
        out.update({k: v for k, v in new.items() if k not in keep})
    n_old = len(row["J_restarts"])
    kinds = list(row.get("start_kinds") or ["unknown"] * n_old)
    out["start_kinds"] = kinds + list(new["start_kinds"])
    for key in ("J_starts", "J_policies", "J_restarts_coarse"):
        out[key] = list(row.get(key) or [None] * n_old) + list(new[key])
    out["J_restarts"] = list(row["J_restarts"]) + list(new["J_restarts"])
    out.update(evidence(out["J_restarts"], out["start_kinds"], out["refine_gain"]))
    out["evaluations"] = int(row["evaluations"]) + int(new["evaluations"])
    out["wall_s"] = float(row["wall_s"]) + float(new["wall_s"])
    return out


def extend_row(env, case: dict, settings: OracleSettings, case_index: int, row: dict) -> dict:
    """One oracle row with ``settings.refine_levels`` more finer-knot levels: the row's
    profile (in its own family) is flown as the start point (``settings`` here hold the
    folder's settings with ``start="oracle"``, one restart, ``candidate_evals=0``), its knot
    intervals are halved level by level as in :func:`solve_case`, and the row takes the
    lower J and its profile and terms. The restarts' evidence is the row's own (its
    ``J_restarts`` and start kinds); ``refine_gains`` gets the new levels' gains appended,
    ``refine_gain`` (the evidence) is the last one, ``converged`` is recomputed."""
    new = solve_case(env, case, settings, case_index)
    out = dict(row)
    # the new row starts from the row's own profile, so it is never worse but for the last
    # bits of the replay (the profile's round trip through its family, another CPU): a tie
    # within 1e-9 takes the finer family, as a tie does inside the levels
    if new["J"] <= row["J"] + 1e-9 * abs(row["J"]):
        keep = ("case_index", "start_kinds", "J_starts", "J_policies", "best_start",
                "J_restarts", "J_restarts_coarse", "restart_spread", "restarts_agree",
                "agree_gap", "J_coarse", "reach_miss_m", "evaluations", "wall_s")  # fmt: skip
        out.update({k: v for k, v in new.items() if k not in keep})
    before = row.get("refine_gains")
    if before is None:  # a row older than the per-level list: its one level's gain
        before = [] if row.get("refine_gain") is None else [row["refine_gain"]]
    out["refine_gains"] = list(before) + list(new["refine_gains"])
    out["refine_gain"] = new["refine_gain"]
    out["J_refined"] = new["J_refined"]
    kinds = row.get("start_kinds") or ["unknown"] * len(row["J_restarts"])
    ev = evidence(row["J_restarts"], kinds, out["refine_gain"])
    out.update(ev)
    out["evaluations"] = int(row["evaluations"]) + int(new["evaluations"])
    out["wall_s"] = float(row["wall_s"]) + float(new["wall_s"])
    return out


def extend_oracle(
    folder: str | Path,
    out_dir: str | Path,
    levels: int,
    refine_evals: int | None,
    refine_sigma: float | None,
    seed: int,
    workers: int = 1,
    progress: bool = True,
    add_restarts: int = 0,
    unconverged_only: bool = False,
) -> dict:
    """Add ``levels`` finer-knot levels and ``add_restarts`` independent restarts to the cases
    of the oracle folder ``folder`` and write the result to ``out_dir`` (``entry-gym oracle
    --extend``).

    Levels: the same evidence definition as a run with that many more ``--refine-levels``
    (restarts agree; the last level gains < 0.5 %), at the cost of the new levels only (on
    the best profile; with ``refine_restarts`` the other restarts keep their levels).
    ``refine_evals`` and ``refine_sigma`` default to the folder's (its finer-knot step:
    ``refine_sigma``, else ``polish_sigma`` with polish runs, else half of ``sigma0``).
    Restarts (:func:`add_restarts_row`): ``add_restarts`` more random restarts with the
    folder's search settings (``refine_restarts`` included) and ``seed``, refined through as
    many finer-knot levels as the folder's levels, its earlier extensions' (those that worked
    on the case) and these ``levels`` make, and compared with the stored restarts.
    ``unconverged_only``: only the cases not yet converged are worked on; the others are
    copied as they are. The meta keeps the folder's and appends
    an ``extensions`` entry (levels, budget, step, seed, restarts added, the cases worked on
    when not all, this algorithm version and the source's ``oracle.json`` sha256), so
    ``--resume`` never mixes such a folder with a fresh run.

    Raises:
        InputError: the folder predates algorithm version 3 (its levels were not warm-started,
            so its profile need not be the last level's), ran no finer-knot level, or lacks
            its cases; nothing to add (or, with ``unconverged_only``, no case to work on);
            ``refine_evals`` / ``refine_sigma`` without new levels; with ``add_restarts``, a
            ``seed`` the folder or an earlier extension already used.
    """
    from dataclasses import replace

    from tqdm.auto import tqdm

    try:
        rows, meta = read_oracle(folder)
    except InputError as err:
        raise InputError(str(err).replace("--oracle", "--extend", 1)) from None
    source_sha = oracle_sha256(folder)
    where = f"--extend {str(folder)!r}"
    if int(meta.get("algorithm_version", 1)) < 3:
        version = meta.get("algorithm_version", 1)
        raise InputError(f"{where}: written by oracle algorithm version {version}, whose "
                         "finer-knot levels were not warm-started (its profile need not be the "
                         "last level's); rerun it")  # fmt: skip
    cases = meta.get("cases_values") or []
    if any(int(r["case_index"]) >= len(cases) for r in rows):
        raise InputError(f"{where}: its meta holds no case values for some of its rows")
    base = OracleSettings(**{k: v for k, v in (meta.get("settings") or {}).items()
                             if k in OracleSettings.__dataclass_fields__})  # fmt: skip
    if base.refine_knots < 1 or base.refine_evals < 1:
        raise InputError(f"{where}: ran no finer-knot level (--refine-evals 0); there is no "
                         "level to continue")  # fmt: skip
    for key, v in (("--refine-levels", levels), ("--add-restarts", add_restarts)):
        if not isinstance(v, int) or isinstance(v, bool) or v < 0:
            raise InputError(f"{key} {v!r} must be an integer >= 0")
    if levels == 0 and add_restarts == 0:
        raise InputError("--extend: nothing to add (give --refine-levels >= 1 or "
                         "--add-restarts >= 1)")  # fmt: skip
    if levels == 0 and (refine_evals is not None or refine_sigma is not None):
        raise InputError("--refine-evals and --refine-sigma set the new levels' budget and "
                         "step; with --refine-levels 0 there is none (the new restarts take "
                         "DIR's)")  # fmt: skip
    if unconverged_only and all(r.get("converged") for r in rows):
        raise InputError(f"{where}: --only-unconverged: every case is converged already; "
                         "nothing to work on")  # fmt: skip
    earlier = meta.get("extensions") or []
    used = [base.seed, *(int(e["seed"]) for e in earlier if "seed" in e)]
    if add_restarts > 0 and seed in used:
        raise InputError(
            f"--seed {seed}: already used by {where} or an earlier extension "
            f"(seeds {sorted(set(used))}); new restarts need a seed of their own"
        )
    sig = base.finer_sigma() if refine_sigma is None else refine_sigma
    evals = base.refine_evals if refine_evals is None else refine_evals
    st = None
    if levels > 0:
        st = replace(base, start="oracle", start_oracle=str(folder), restarts=1,
                     candidate_evals=0, refine_levels=levels, refine_evals=evals,
                     refine_sigma=sig, seed=seed, reach_evals=0, polish_evals=0,
                     refine_restarts=False)  # fmt: skip

    def restart_settings(i: int) -> OracleSettings | None:
        """The new restarts of case ``i``: as many finer-knot levels as DIR's restarts had,
        plus those of the earlier extensions that worked on it and these ``levels``."""
        if add_restarts == 0:
            return None
        chain = (
            base.refine_levels
            + levels
            + sum(int(e.get("levels", 0)) for e in earlier if i in e.get("cases", [i]))
        )
        # refined as DIR's restarts were (with refine_restarts each through the levels, so
        # J_restarts compares like with like; without, only the best is refined)
        return replace(base, start="random", start_oracle=None, restarts=add_restarts,
                       candidate_evals=None, refine_levels=chain, seed=seed,
                       reach_evals=0)  # fmt: skip

    env_spec = meta["env"]
    work = [r for r in rows if not (unconverged_only and r.get("converged"))]
    plans = {int(r["case_index"]): restart_settings(int(r["case_index"])) for r in work}
    jobs = [(env_spec, cases[i], st, plans[i], i, r)
            for r, i in zip(work, plans, strict=True)]  # fmt: skip
    bar = tqdm(total=len(jobs), desc="extend", unit="case", disable=not progress)
    done: dict[int, dict] = {}
    if workers <= 1:
        env = make_env(env_spec)
        for _spec, c, s_, s_r, i, r in jobs:
            done[i] = _extend_case(env, c, s_, s_r, i, r)
            bar.update(1)
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers) as ex:
            for i, row in zip(plans, ex.map(_extend_worker, jobs), strict=True):
                done[i] = row
                bar.update(1)
    bar.close()
    new_rows = [done.get(int(r["case_index"]), r) for r in rows]
    m = dict(meta)
    entry = {"levels": levels, "refine_evals": evals, "refine_sigma": sig, "seed": seed,
             "algorithm_version": ALGORITHM_VERSION, "source_sha256": source_sha}  # fmt: skip
    if add_restarts > 0:
        entry["add_restarts"] = add_restarts
        chains = {str(i): p.refine_levels for i, p in plans.items()}
        # the levels each new restart went through (one number when alike)
        alike = len(set(chains.values())) == 1
        entry["restart_levels"] = next(iter(chains.values())) if alike else chains
    if len(work) < len(rows):
        entry["cases"] = [int(r["case_index"]) for r in work]
    m["extensions"] = [*earlier, entry]
    return write_oracle(Path(out_dir), new_rows, m)


def replace_settings(settings: OracleSettings, start_profile: dict | None) -> OracleSettings:
    """``settings`` with a stored nominal ``start_profile`` (``--resume``)."""
    from dataclasses import replace

    return settings if start_profile is None else replace(settings, start_profile=start_profile)


def read_oracle(path: str | Path) -> tuple[list[dict], dict]:
    """(rows, meta) of an oracle folder (or its ``oracle.json``)."""
    p = Path(path)
    f = p / "oracle.json" if p.is_dir() else p
    if not f.is_file():
        raise InputError(f"--oracle {str(path)!r}: no oracle.json there (run entry-gym oracle)")
    try:
        data = json.loads(f.read_text())
        return data["rows"], data["meta"]
    except (ValueError, KeyError) as err:
        raise InputError(f"--oracle {str(f)!r}: not an oracle file ({err})") from None


# ----------------------------------------------------------------------------- gaps
def _variant(env) -> str:
    """The env family an oracle's J belongs to: ``v1``, ``range`` (v0-range) or ``gate``."""
    return "v1" if is_v1(env) else ("range" if is_ranged(env) else "gate")


def _v1_settings(env) -> dict:
    """The v1 settings that change the flight or J: all but ``predicted_miss`` (observation
    entries predicted from the onboard view; the physics, the cases and J are v1's)."""
    d = env.config.v1.model_dump()
    d.pop("predicted_miss", None)
    return d


def check_oracle_env(path: str | Path, env_config) -> None:
    """InputError unless the oracle of ``path`` was solved on an env of the same family as
    ``env_config`` (the gate-altitude v0, v0-range or v1: their J differ), and for v1 on the
    same v1 settings (a preset changes the navigation, the winds and the terms; the
    predicted-miss observation entries do not count, :func:`_v1_settings`)."""
    from entry_gym.envs import make_env as env_of_config

    _, meta = read_oracle(path)
    spec = meta.get("env")
    if not spec:
        return  # a folder that predates the record: nothing to compare
    theirs, ours = make_env(str(spec)), env_of_config(env_config)
    same = _variant(theirs) == _variant(ours)
    if same and is_v1(ours):  # the predicted-miss entries are observation only (same J)
        same = _v1_settings(theirs) == _v1_settings(ours)
    if not same:
        raise InputError(
            f"--oracle {str(path)!r}: solved on env {spec!r} ({_variant(theirs)}), not on this "
            f"--env ({_variant(ours)}, config {env_config.name!r}); evaluate on the oracle's env"
        )


def oracle_for_cases(path: str | Path, cases: list[dict], env_config=None) -> list[dict]:
    """The oracle rows of ``path`` after checking they were solved on these ``cases`` (the
    oracle's case i must equal case i of the evaluation) and, with ``env_config``, on an env
    of the same family (:func:`check_oracle_env`)."""
    if env_config is not None:
        check_oracle_env(path, env_config)
    rows, meta = read_oracle(path)
    solved = meta.get("cases_values") or []
    for r in rows:
        i = int(r["case_index"])
        if i >= len(cases) or i >= len(solved) or solved[i] != cases[i]:
            raise InputError(
                f"--oracle {str(path)!r}: its case {i} is not case {i} of the evaluated cases; "
                "evaluate on the case file the oracle was run on"
            )
    return rows


def oracle_report(
    path: str | Path,
    rows_by_policy: dict[str, list[dict]],
    cases: list[dict],
    summary: dict,
    out_dir: Path,
) -> dict:
    """``evaluate --oracle``: add the gaps to ``summary.json`` (key ``oracle``, beside the
    policies' entries of ``summary``) and to ``summary.md`` in ``out_dir``; returns them."""
    gaps = oracle_gaps(rows_by_policy, oracle_for_cases(path, cases))
    (out_dir / "summary.json").write_text(json.dumps({**summary, "oracle": gaps}, indent=2))
    with (out_dir / "summary.md").open("a") as fh:
        fh.write(gaps_markdown(gaps))
    return gaps


def oracle_gaps(
    rows_by_policy: dict[str, list[dict]], oracle_rows: list[dict], bad_miss_m: float = 10e3
) -> dict[str, Any]:
    """Each policy against the oracle on the cases both flew.

    ``rows_by_policy``: evaluate's rows per policy, in case order (row i is case i);
    ``oracle_rows``: the oracle's rows (``case_index`` names the case). Per policy: the ratio
    J / J_oracle (mean, median, p90, max over the cases) and the gap term by term (mean of the
    policy's term minus the oracle's). ``unreached``: the cases where every policy misses by
    more than ``bad_miss_m`` (landing miss if the env has one, else the gate-altitude miss),
    each with the oracle's miss and whether the oracle shows the target was reachable.
    """
    orc = {int(r["case_index"]): r for r in oracle_rows}
    out: dict[str, Any] = {"n_oracle_cases": len(orc), "policies": {}}
    terms = _terms_of_rows(oracle_rows)
    ranged = any(r["range_miss_m"] is not None for r in oracle_rows)
    miss_key = "range_miss_m" if ranged else "abs_altitude_miss_m"
    if oracle_rows and "deploy_miss_m" in oracle_rows[0]:
        miss_key = "deploy_miss_m"
    idx = None
    for spec, rows in rows_by_policy.items():
        pairs = [(r, orc[i]) for i, r in enumerate(rows) if i in orc]
        if not pairs:
            raise InputError(f"--oracle: no case of policy {spec!r} is in the oracle's cases")
        idx = [i for i in range(len(rows)) if i in orc]
        ratio = np.array([r["J"] / o["J"] for r, o in pairs])
        entry = {
            "n_cases": len(pairs),
            "J_ratio": {"mean": float(ratio.mean()), "median": float(np.median(ratio)),
                        "p90": float(np.percentile(ratio, 90)), "max": float(ratio.max())},
            "J_gap_mean": float(np.mean([r["J"] - o["J"] for r, o in pairs])),
            "term_gap_mean": {k: float(np.mean([r[k] - o[k] for r, o in pairs]))
                              for k in terms},
        }  # fmt: skip
        out["policies"][spec] = entry
    unreached = []
    for i in idx or []:
        misses = {s: float(rows[i][miss_key]) for s, rows in rows_by_policy.items()}
        if min(misses.values()) > bad_miss_m:
            o = orc[i]
            best = min(float(o[miss_key]), o.get("reach_miss_m") or math.inf)
            reach_known = best <= bad_miss_m or o.get("reach_miss_m") is not None
            unreached.append({
                "case_index": i,
                "policy_miss_m": misses,
                "oracle_miss_m": float(o[miss_key]),
                "oracle_reach_miss_m": o.get("reach_miss_m"),
                "reachable": (best <= bad_miss_m) if reach_known else None,
            })  # fmt: skip
    out["unreached"] = unreached
    out["bad_miss_m"] = bad_miss_m
    out["miss_key"] = miss_key
    return out


def gaps_markdown(gaps: dict) -> str:
    """The oracle comparison as Markdown (evaluate appends it to summary.md)."""
    first = next(iter(gaps["policies"].values()))
    terms = tuple(first["term_gap_mean"])
    lines = ["", "## Against the oracle", "",
             f"J / J_oracle over the {first['n_cases']} cases "
             "the oracle solved; gaps are the mean of the policy's term minus the oracle's.", "",
             "| policy | ratio mean | median | p90 | max | dJ mean | "
             + " | ".join(f"d{k}" for k in terms) + " |",
             "|" + "---|" * (6 + len(terms))]  # fmt: skip
    for spec, e in gaps["policies"].items():
        r = e["J_ratio"]
        lines.append(f"| {spec} | {r['mean']:.3f} | {r['median']:.3f} | {r['p90']:.3f} "
                     f"| {r['max']:.3f} | {e['J_gap_mean']:+.4f} | "
                     + " | ".join(f"{e['term_gap_mean'][k]:+.4f}" for k in terms)
                     + " |")  # fmt: skip
    if gaps["unreached"]:
        lines += ["", f"Cases every policy misses by more than {gaps['bad_miss_m'] / 1e3:g} km:",
                  "", "| case | best policy miss [km] | oracle miss [km] | min-miss run [km] "
                  "| reachable |", "|---|---|---|---|---|"]  # fmt: skip
        for u in gaps["unreached"]:
            rm = u["oracle_reach_miss_m"]
            lines.append(f"| {u['case_index']} | {min(u['policy_miss_m'].values()) / 1e3:.2f} "
                         f"| {u['oracle_miss_m'] / 1e3:.2f} "
                         f"| {'-' if rm is None else f'{rm / 1e3:.2f}'} "
                         f"| {'unknown' if u['reachable'] is None else u['reachable']} "
                         "|")  # fmt: skip
    return "\n".join(lines) + "\n"
