"""Is the frozen predictor-corrector's deploy miss on EntryGuidanceRange-v1 predictable from
onboard information? (issue 12, "predictor-corrector plus learned residual", phase 1.)

    python benchmarks/v1_residual_study.py [--n-train 800] [--n-cases 1000] [--seed 2024]
        [--workers 2] [--data runs/resid/study.npz] [--refit]

The frozen ``pc`` (:class:`agents.pc_onboard.DeployPredictorCorrectorPolicy`, the settings of
``configs/pc/v1.yaml``) flies

* ``--n-train`` FRESH cases, ``env.sample_case(np.random.default_rng([SEED, i]))`` with a
  seed that the shipped sets do not use (1010 test, 1011 selection, 1012 requirement);
* ``agents/cases/v1_selection_100.json`` (model selection: the ridge penalty, the kernel
  width);
* ``agents/cases/v1_test_200.json`` and the first ``--n-cases`` of
  ``agents/cases/v1_requirement_4000.json`` (reported only, never fitted on).

At checkpoints (the first guidance call at or below a navigated speed of 3000, 2000 and
1500 m/s, and the first frozen call, at ``gate + freeze_margin``, i.e. guidance
termination) it records ONBOARD features only: the onboard view's fields, the navigated
position in the target frame, the PC's filter states (density factor K, L/D scale), its
profile (sigma1, sigma2, delta, yield, sign, reversals) and its last predicted along-track
error and crossranges (``policy.last_call`` of the last re-plan), and the crosswind estimate
below. At the end it records the TRUE deploy miss vector (``info["deploy_downrange_m"]``,
``info["deploy_crossrange_m"]``).

**Onboard crosswind estimate** (:class:`agents.pc_residual.CrosswindEstimator`, its
docstring has the derivation): the view's sensed specific force split along / across the
navigated air-relative velocity; with the measured bank sigma the vertical cross component
gives L/D via cos(sigma), the horizontal one minus (L/D) sin(sigma) times the drag gives the
drag's lateral tilt = crosswind / airspeed (fading-memory average). It is compared with the
case's TRUE wind at the vehicle's TRUE altitude projected on the right-of-track axis
(:func:`true_crosswind_ms`, truth read for that check only, never a feature): RMS error of
the single-call and of the averaged estimate per speed band.

Models of the miss vector (downrange, crossrange) [m] from the features at each checkpoint:
ridge regression (standardised features, closed form, numpy) and an RBF kernel ridge
regression (numpy; the "small nonlinear model"), penalty and width picked on the selection
set; k-fold cross-validation on the training cases (``--folds``). Printed per checkpoint
and model: R^2 per component (held-out folds), and the number that matters, the p95 and mean
of |miss - predicted| against the p95 and mean of |miss| (held-out folds, the selection set,
the test set, the requirement cases; the last three from the model fitted on all training
cases). Decision rule of the study: a residual that shifts the aim by minus the predicted
miss can reach the 0.8 target only if the best checkpoint's held-out p95 |miss - predicted|
is below about 0.85 x p95 |miss|.

Two further measurements, both flown with :class:`agents.pc_residual.
AimShiftedPredictorCorrector` (the frozen ``pc`` with a movable aim):

* ``--probe N`` (TRUTH, a bound on the control authority, never flight software): the first
  N training cases flown again with the aim moved by minus the unshifted flight's TRUE miss
  from each checkpoint on (and from the first guided call). Where even this does not shrink
  the miss, no residual acting from there can.
* ``--apply CP[,CP...]`` (onboard only): the residual itself, flown on the test set and the
  requirement cases: at the checkpoint the aim moves by minus the ridge model's predicted
  miss (the model picked on the selection set, fitted on every training case); p95 and mean
  miss ratios against the unshifted ``pc`` with 90 % paired bootstrap intervals
  (:func:`agents.statistics.paired_quantile_ratio`). The flight up to the checkpoint is the
  unshifted one, so the features the model sees are those it was fitted on.

Flights are cached in ``--data`` (npz); ``--refit`` re-fits from it without flying.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from agents.pc_residual import CrosswindEstimator

ENV = "configs/env/entry_guidance_range_v1.yaml"
SETS = {
    "selection": "agents/cases/v1_selection_100.json",
    "test": "agents/cases/v1_test_200.json",
    "requirement": "agents/cases/v1_requirement_4000.json",
}
CHECKPOINTS = ("v3000", "v2000", "v1500", "term")
CHECK_SPEEDS_MS = {"v3000": 3000.0, "v2000": 2000.0, "v1500": 1500.0}

FEATURES = (
    "time_since_interface_s", "altitude_m", "speed_ms", "altitude_rate_ms", "sensed_drag_g",
    "sensed_lod", "density_estimate_kgm3", "bank_measured_rad", "bank_command_rad",
    "peak_sensed_drag_g", "peak_heat_indicator", "nav_downrange_m", "nav_crossrange_m",
    "heading_cross", "pc_k", "pc_lod", "pc_sigma1_rad", "pc_sigma2_rad", "pc_delta_rad",
    "pc_yield_rad", "pc_sign", "pc_reversals", "pc_pred_error_m", "pc_pred_xr_m",
    "pc_pred_xr_rev_m", "pc_pred_xr_signed_m", "pc_pred_cost", "pc_saturated",
    "xw_est_ms", "xw_mean_ms", "lod_vert",
)  # fmt: skip


def true_crosswind_ms(env, view) -> float:
    """TRUTH (the estimator's check only): the case's wind at the vehicle's true altitude,
    projected on the right-of-track axis e of the navigated air-relative velocity [m/s]."""
    from entry_gym.sim.dynamics import wind_east_north, wind_eci
    from entry_gym.sim.earth import altitude_m

    y = env._y
    h = altitude_m(y[0], y[1], y[2])
    we, wn = wind_east_north(h, env._p)
    w = np.array(wind_eci(y[0], y[1], y[2], we, wn))
    _, _, e, _ = CrosswindEstimator.frame(view.position_m, view.velocity_ms)
    return float(w @ e)


def _features(env, pol, view, xw, last_plan) -> list[float]:
    """One checkpoint's ONBOARD features (order :data:`FEATURES`)."""
    _, down, cross = env.split_m(view.time_s, view.position_m)  # onboard frame (nominal)
    ut, et, nn = env._frame  # onboard constant: the target frame
    from entry_gym.sim.earth import eci_to_ecef_matrix

    vel_ecef = eci_to_ecef_matrix(view.time_s) @ np.asarray(view.velocity_ms)
    heading_cross = float(-(vel_ecef @ nn) / max(np.linalg.norm(vel_ecef), 1.0))
    lp = last_plan
    xr = lp.get("predicted_crossrange_m", 0.0)
    return [
        view.time_since_interface_s, view.altitude_m, view.speed_ms, view.altitude_rate_ms,
        view.sensed_drag_g, view.sensed_lift_over_drag, view.density_estimate_kgm3,
        view.bank_measured_rad, view.bank_command_rad, view.peak_sensed_drag_g,
        view.peak_heat_flux_indicator_estimate, down, cross, heading_cross, pol.k, pol.lod,
        pol.sigma1, pol.sigma2, pol.delta, pol.yield_rad, pol.sign, pol.n_reversals,
        lp.get("predicted_error_m", 0.0), xr, lp.get("predicted_crossrange_reversed_m", 0.0),
        pol.sign * xr, lp.get("predicted_cost", 0.0), lp.get("saturated", 0),
        xw.xw_ms, xw.sum_ms / max(xw.n, 1), xw.lod if xw.lod is not None else 0.0,
    ]  # fmt: skip


def fly_record(env, pol, case: dict, apply=None) -> dict:
    """Fly ``case`` with ``pol``; the checkpoint features, the true miss, the crosswind check.

    ``apply = (checkpoint, model)``: at that checkpoint ``pol`` (an
    :class:`agents.pc_residual.AimShiftedPredictorCorrector`) moves its aim by minus the
    model's predicted miss from the checkpoint's onboard features (the residual flown); the
    features are those after the checkpoint's guidance call, so the shift acts from the next
    call on (one call later than :func:`fly_shifted`)."""
    obs, _ = env.reset(options={"case": case})
    pol.reset_episode(env)
    xw = CrosswindEstimator()
    feats: dict[str, list[float]] = {}
    last_plan: dict = {}
    xw_rows = []
    t_prev = None
    while True:
        view = env.onboard_view()
        if t_prev is None or view.time_s > t_prev:
            xw.update(view)
            if math.isfinite(xw.last_meas_ms) and xw.n > 0:
                xw_rows.append((view.speed_ms, view.altitude_m, xw.last_meas_ms, xw.xw_ms,
                                true_crosswind_ms(env, view)))  # fmt: skip
        t_prev = view.time_s
        action, _ = pol.predict(obs)
        if "predicted_error_m" in pol.last_call:
            last_plan = dict(pol.last_call)
        for name, v in CHECK_SPEEDS_MS.items():
            if name not in feats and view.speed_ms <= v and not pol.holding:
                feats[name] = _features(env, pol, view, xw, last_plan)
                if apply is not None and apply[0] == name:
                    pred = apply[1].predict(np.array([feats[name]]))[0]
                    pol.shift_aim(-pred[0], -pred[1])
        if "term" not in feats and pol.last_call.get("frozen"):
            feats["term"] = _features(env, pol, view, xw, last_plan)
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            break
    nan = [math.nan] * len(FEATURES)
    return {
        "features": np.array([feats.get(c, nan) for c in CHECKPOINTS]),
        "miss": np.array(
            [info.get("deploy_downrange_m", math.nan), info.get("deploy_crossrange_m", math.nan)]
        ),  # fmt: skip
        "miss_m": float(info.get("deploy_miss_m", math.nan)),
        "outcome": info["outcome"],
        "xw": np.array(xw_rows).reshape(-1, 5),
    }


def fly_shifted(env, pol, case: dict, speed_ms: float, shift_m) -> float:
    """Fly ``case`` with the aim moved by ``shift_m`` (down, cross) [m] from the first guided
    call at or below ``speed_ms`` on (that call included); the true deploy miss [m]."""
    obs, _ = env.reset(options={"case": case})
    pol.reset_episode(env)
    done = False
    while True:
        if not done and env.onboard_view().speed_ms <= speed_ms and not pol.holding:
            pol.shift_aim(*shift_m)
            done = True
        action, _ = pol.predict(obs)
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            return float(info.get("deploy_miss_m", math.nan))


#: the probe's checkpoints [m/s]: from the first guided call on, then the study's
PROBE_SPEEDS_MS = {"entry": 1e9, **CHECK_SPEEDS_MS}


def _probe_one(args) -> list[float]:
    """TRUTH probe (control authority, never flight software): the miss with the aim moved by
    minus the unshifted flight's true miss, from each checkpoint of :data:`PROBE_SPEEDS_MS`."""
    case, miss = args
    from agents.pc_residual import AimShiftedPredictorCorrector

    pol = _WORK.setdefault("shifted", AimShiftedPredictorCorrector())
    return [fly_shifted(_WORK["env"], pol, case, v, (-miss[0], -miss[1]))
            for v in PROBE_SPEEDS_MS.values()]  # fmt: skip


def _apply_one(args) -> float:
    """The deploy miss [m] of one case flown with the residual shift (``--apply``)."""
    case, checkpoint, model = args
    from agents.pc_residual import AimShiftedPredictorCorrector

    pol = _WORK.setdefault("shifted", AimShiftedPredictorCorrector())
    return fly_record(_WORK["env"], pol, case, (checkpoint, model))["miss_m"]


_WORK: dict = {}


def _init_worker(env_spec: str) -> None:
    from agents.oracle import make_env
    from agents.policies import make_policy

    env = make_env(env_spec)
    _WORK["env"], _WORK["pol"] = env, make_policy("pc", env.config)


def _fly_one(case: dict) -> dict:
    return fly_record(_WORK["env"], _WORK["pol"], case)


def fly_all(cases: list, workers: int, env_spec: str, label: str, fn=_fly_one) -> list:
    """``fn`` over the cases (process pool of ``workers``; order kept)."""
    from tqdm.auto import tqdm

    if workers <= 1:
        _init_worker(env_spec)
        return [fn(c) for c in tqdm(cases, desc=label, unit="case")]
    import multiprocessing as mp

    with mp.get_context("fork").Pool(workers, _init_worker, (env_spec,)) as pool:
        return list(tqdm(pool.imap(fn, cases, chunksize=4), total=len(cases),
                         desc=label, unit="case"))  # fmt: skip


def training_cases(env_spec: str, n: int, seed: int) -> list[dict]:
    """FRESH cases ``sample_case(default_rng([seed, i]))``, i < n."""
    from agents.oracle import make_env

    env = make_env(env_spec)
    return [env.sample_case(np.random.default_rng([seed, i])) for i in range(n)]


# ------------------------------------------------------------------------------ models
class Ridge:
    """Ridge regression on standardised features (closed form), multi-output."""

    def __init__(self, lam: float) -> None:
        self.lam = lam

    def fit(self, x: np.ndarray, y: np.ndarray) -> Ridge:
        self.mu, self.sd = x.mean(0), x.std(0) + 1e-12
        self.ym = y.mean(0)
        z = (x - self.mu) / self.sd
        a = z.T @ z + self.lam * len(z) * np.eye(z.shape[1])
        self.w = np.linalg.solve(a, z.T @ (y - self.ym))
        return self

    def predict(self, x: np.ndarray) -> np.ndarray:
        return ((x - self.mu) / self.sd) @ self.w + self.ym


class KernelRidge:
    """RBF kernel ridge regression on standardised features (numpy), multi-output."""

    def __init__(self, lam: float, width: float) -> None:
        self.lam, self.width = lam, width

    def _k(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d2 = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
        return np.exp(-np.maximum(d2, 0.0) / (2.0 * self.width**2 * a.shape[1]))

    def fit(self, x: np.ndarray, y: np.ndarray) -> KernelRidge:
        self.mu, self.sd = x.mean(0), x.std(0) + 1e-12
        self.ym = y.mean(0)
        self.z = (x - self.mu) / self.sd
        k = self._k(self.z, self.z)
        self.alpha = np.linalg.solve(k + self.lam * len(k) * np.eye(len(k)), y - self.ym)
        return self

    def predict(self, x: np.ndarray) -> np.ndarray:
        return self._k((x - self.mu) / self.sd, self.z) @ self.alpha + self.ym


def model_grid():
    """The candidate models (name, factory)."""
    for lam in (1e-4, 1e-3, 1e-2, 1e-1, 1.0):
        yield f"ridge lam={lam:g}", "ridge", (lambda lam=lam: Ridge(lam))
    for lam in (1e-4, 1e-3, 1e-2):
        for width in (0.5, 1.0, 2.0):
            yield (f"kernel lam={lam:g} w={width:g}", "kernel",
                   (lambda lam=lam, width=width: KernelRidge(lam, width)))  # fmt: skip


def residual_stats(miss: np.ndarray, pred: np.ndarray) -> dict:
    """p95 / mean of |miss| and of |miss - pred| [m] (2-D vectors), R^2 per component."""
    r = np.linalg.norm(miss - pred, axis=1)
    m = np.linalg.norm(miss, axis=1)
    ss = ((miss - miss.mean(0)) ** 2).sum(0)
    r2 = 1.0 - ((miss - pred) ** 2).sum(0) / ss
    return {"p95_miss": float(np.quantile(m, 0.95)), "p95_res": float(np.quantile(r, 0.95)),
            "mean_miss": float(m.mean()), "mean_res": float(r.mean()),
            "r2_down": float(r2[0]), "r2_cross": float(r2[1])}  # fmt: skip


def cv_predict(factory, x: np.ndarray, y: np.ndarray, folds: int, rng) -> np.ndarray:
    """Held-out predictions of a k-fold split drawn from ``rng``."""
    idx = rng.permutation(len(x))
    out = np.empty_like(y)
    for k in range(folds):
        te = idx[k::folds]
        tr = np.setdiff1d(idx, te)
        out[te] = factory().fit(x[tr], y[tr]).predict(x[te])
    return out


def _usable(data: dict, cp: int) -> np.ndarray:
    f = data["features"][:, cp, :]
    return np.isfinite(f).all(1) & np.isfinite(data["miss"]).all(1)


def study(sets: dict[str, dict], folds: int, seed: int) -> list[dict]:
    """Fit and score every model at every checkpoint (see module doc)."""
    rows = []
    tr = sets["train"]
    for cp, name in enumerate(CHECKPOINTS):
        ok = _usable(tr, cp)
        x, y = tr["features"][ok, cp, :], tr["miss"][ok]
        for label, kind, factory in model_grid():
            row = {"checkpoint": name, "model": label, "kind": kind, "n_train": int(ok.sum())}
            cv = cv_predict(factory, x, y, folds, np.random.default_rng(seed))
            row["cv"] = residual_stats(y, cv)
            full = factory().fit(x, y)
            for s in ("selection", "test", "requirement"):
                d = sets.get(s)
                if d is None:
                    continue
                m = _usable(d, cp)
                row[s] = residual_stats(d["miss"][m], full.predict(d["features"][m, cp, :]))
                row[s]["n"] = int(m.sum())
            rows.append(row)
    return rows


def _print_rows(rows: list[dict], folds: int) -> dict:
    """The table; returns the best (by selection p95 ratio) row per checkpoint and kind."""
    print("\n| checkpoint | model | set | n | R^2 down | R^2 cross | p95 |miss| | p95 |res| "
          "| ratio | mean |miss| | mean |res| | ratio |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    best: dict = {}
    for r in rows:
        key = (r["checkpoint"], r["kind"])
        sel = r["selection"]["p95_res"] / r["selection"]["p95_miss"]
        if key not in best or sel < best[key][0]:
            best[key] = (sel, r)
    for (_, _), (_, r) in sorted(best.items(), key=lambda kv: CHECKPOINTS.index(kv[0][0])):
        for s in ("cv", "selection", "test", "requirement"):
            st = r.get(s)
            if st is None:
                continue
            n = st.get("n", r["n_train"])
            lab = f"{folds}-fold held-out" if s == "cv" else s
            print(f"| {r['checkpoint']} | {r['model']} | {lab} | {n} | {st['r2_down']:.3f} | "
                  f"{st['r2_cross']:.3f} | {st['p95_miss'] / 1e3:.3f} | "
                  f"{st['p95_res'] / 1e3:.3f} | {st['p95_res'] / st['p95_miss']:.3f} | "
                  f"{st['mean_miss'] / 1e3:.3f} | {st['mean_res'] / 1e3:.3f} | "
                  f"{st['mean_res'] / st['mean_miss']:.3f} |")  # fmt: skip
    return best


def crosswind_report(xw: np.ndarray) -> None:
    """RMS error of the crosswind estimate against the true wind (speed bands)."""
    print("\nOnboard crosswind estimate against the true crosswind at the true altitude "
          "(every guidance call with sensed drag > 0.3 g, all flights):")  # fmt: skip
    print("| navigated speed [m/s] | calls | true crosswind RMS [m/s] | instantaneous error RMS "
          "| fading-memory error RMS | fading-memory error mean | corr(est, true) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for lo, hi in ((5000, 8000), (3000, 5000), (2000, 3000), (1000, 2000), (0, 1000)):
        m = (xw[:, 0] >= lo) & (xw[:, 0] < hi)
        if m.sum() < 10:
            continue
        t, inst, filt = xw[m, 4], xw[m, 2], xw[m, 3]
        print(f"| {lo}-{hi} | {int(m.sum())} | {np.sqrt(np.mean(t**2)):.2f} | "
              f"{np.sqrt(np.mean((inst - t) ** 2)):.2f} | {np.sqrt(np.mean((filt - t) ** 2)):.2f}"
              f" | {np.mean(filt - t):+.2f} | {np.corrcoef(filt, t)[0, 1]:.3f} |")  # fmt: skip


def _pack(results: list[dict]) -> dict:
    from agents.episodes import SUCCESS_OUTCOMES

    return {
        "features": np.stack([r["features"] for r in results]),
        "miss": np.stack([r["miss"] for r in results]),
        "miss_m": np.array([r["miss_m"] for r in results]),
        "failed": np.array([r["outcome"] not in SUCCESS_OUTCOMES for r in results]),
        "xw": np.concatenate([r["xw"] for r in results]),
    }


def decide(best: dict, probed: dict, folds: int) -> None:
    """Print the decision: a residual acting at a checkpoint can reach the 0.8 target only if
    the miss is predictable there (held-out p95 |miss - predicted| below about 0.85 x p95
    |miss|) AND the guidance can still move the deploy point there (the truth probe's p95
    ratio below 0.85 too, when it was run). Guidance termination is reported, never chosen:
    the command is frozen from there on."""
    print(f"\nDecision (held-out: {folds}-fold; truth probe: --probe):")
    ok = []
    for name in CHECKPOINTS[:-1]:
        r = min((b[1] for k, b in best.items() if k[0] == name),
                key=lambda r: r["cv"]["p95_res"] / r["cv"]["p95_miss"])  # fmt: skip
        pred = r["cv"]["p95_res"] / r["cv"]["p95_miss"]
        auth = probed.get(name)
        good = pred < 0.85 and (auth is None or auth < 0.85)
        ok += [name] if good else []
        a = "not probed" if auth is None else f"{auth:.3f}"
        print(f"  {name}: held-out p95 ratio {pred:.3f} ({r['model']}), truth-shift p95 ratio "
              f"{a}: {'PASS' if good else 'FAIL'}")  # fmt: skip
    print(f"  -> {'build it, acting at ' + ok[0] if ok else 'stop: no checkpoint passes both'}")


def probe(args, train: dict) -> dict[str, float]:
    """Print the truth probe (``--probe``); returns its p95 ratio per checkpoint."""
    cases = training_cases(args.env, args.probe, args.seed)
    miss = train["miss"][: args.probe]
    t1 = time.perf_counter()
    got = np.array(fly_all(list(zip(cases, miss, strict=True)), args.workers, args.env,
                           "probe", _probe_one)) / 1e3  # fmt: skip
    base = train["miss_m"][: args.probe] / 1e3
    print(f"\nControl authority (TRUTH probe, first {args.probe} training cases, "
          f"{time.perf_counter() - t1:.0f} s): the aim moved by minus the unshifted flight's "
          "true deploy miss from the checkpoint on")  # fmt: skip
    print("| shift from | miss mean [km] | p50 | p95 | p95 ratio vs pc | mean ratio |")
    print("|---|---|---|---|---|---|")
    print(f"| (pc, no shift) | {base.mean():.3f} | {np.median(base):.3f} | "
          f"{np.quantile(base, 0.95):.3f} | 1 | 1 |")  # fmt: skip
    for j, name in enumerate(PROBE_SPEEDS_MS):
        m = got[:, j]
        print(f"| {name} | {m.mean():.3f} | {np.median(m):.3f} | {np.quantile(m, 0.95):.3f} | "
              f"{np.quantile(m, 0.95) / np.quantile(base, 0.95):.3f} | "
              f"{m.mean() / base.mean():.3f} |")  # fmt: skip
    return {
        name: float(np.quantile(got[:, j], 0.95) / np.quantile(base, 0.95))
        for j, name in enumerate(PROBE_SPEEDS_MS)
    }


def apply(args, sets: dict, rows: list[dict]) -> None:
    """Fly the residual (``--apply``): the ridge model picked on the selection set, fitted on
    every training case, at each named checkpoint; paired against the unshifted flights."""
    from agents.statistics import paired_quantile_ratio

    print(
        "\nThe residual flown (aim moved by minus the ridge prediction at the checkpoint; "
        "model fitted on the training cases, penalty picked on the selection set):"
    )
    print("| checkpoint | model | set | n | miss mean [km] | p95 [km] | pc mean | pc p95 | "
          "p95 ratio (90 % paired bootstrap) | mean ratio |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    tr = sets["train"]
    for name in args.apply.split(","):
        cp = CHECKPOINTS.index(name)
        cand = [r for r in rows if r["checkpoint"] == name and r["kind"] == "ridge"]
        best = min(cand, key=lambda r: r["selection"]["p95_res"] / r["selection"]["p95_miss"])
        lam = float(best["model"].split("=")[1])
        ok = _usable(tr, cp)
        model = Ridge(lam).fit(tr["features"][ok, cp, :], tr["miss"][ok])
        for s in ("test", "requirement"):
            if s not in sets:
                continue
            f = SETS[s]
            cases = json.loads(Path(f).read_text())["cases"][: len(sets[s]["miss_m"])]
            t1 = time.perf_counter()
            got = np.array(fly_all([(c, name, model) for c in cases], args.workers, args.env,
                                   f"apply {name} {s}", _apply_one))  # fmt: skip
            base = sets[s]["miss_m"]
            p95 = paired_quantile_ratio(got, base, 0.95)
            mean = paired_quantile_ratio(got, base, None)
            print(f"| {name} | {best['model']} | {s} ({time.perf_counter() - t1:.0f} s) | "
                  f"{len(got)} | {got.mean() / 1e3:.3f} | {np.quantile(got, 0.95) / 1e3:.3f} | "
                  f"{base.mean() / 1e3:.3f} | {np.quantile(base, 0.95) / 1e3:.3f} | "
                  f"{p95['ratio']:.3f} [{p95['interval'][0]:.3f}, {p95['interval'][1]:.3f}] | "
                  f"{mean['ratio']:.3f} [{mean['interval'][0]:.3f}, {mean['interval'][1]:.3f}] |",
                  flush=True)  # fmt: skip


def main(argv=None) -> None:
    """:func:`_main` with the package's one error path (:func:`entry_gym.errors.run_script`)."""
    from entry_gym.errors import run_script

    run_script("v1_residual_study", _main, argv)


def _main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-train", type=int, default=800, help="fresh training cases")
    ap.add_argument("--n-cases", type=int, default=1000, help="first N requirement cases")
    ap.add_argument("--seed", type=int, default=2024, help="case-draw seed (not 1010-1012)")
    ap.add_argument("--folds", type=int, default=5)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--env", default=ENV)
    ap.add_argument("--data", default="runs/resid/study.npz", help="flight cache (npz)")
    ap.add_argument("--refit", action="store_true", help="fit from --data; fly nothing")
    ap.add_argument(
        "--apply",
        default="",
        help="comma-separated checkpoints: fly the test set (and the requirement "
        "cases) with the aim moved by minus the selected ridge model's "
        "prediction there (onboard features only)",
    )
    ap.add_argument("--probe", type=int, default=0,
                    help="TRUTH probe of the control authority on the first N training cases: "
                         "the aim moved by minus the true miss from each checkpoint")  # fmt: skip
    args = ap.parse_args(argv)
    from entry_gym.errors import InputError

    if args.seed in (1010, 1011, 1012):
        raise InputError(f"--seed {args.seed}: used by a shipped case set (1010-1012)")
    if args.folds < 2:
        raise InputError(f"--folds {args.folds}: must be an integer >= 2")
    if args.n_train < 2 * args.folds:
        raise InputError(f"--n-train {args.n_train}: need at least 2 x --folds ({args.folds})")
    if not 0 <= args.probe <= args.n_train:
        raise InputError(f"--probe {args.probe}: must be in [0, --n-train] ([0, {args.n_train}])")
    names = [n for n in args.apply.split(",") if n] if args.apply else []
    for n in names:
        if n not in CHECK_SPEEDS_MS:
            raise InputError(f"--apply {n!r}: not one of {','.join(CHECK_SPEEDS_MS)} (the "
                             "checkpoints where the guidance can still act)")  # fmt: skip
    args.apply = ",".join(names)
    path = Path(args.data)
    t0 = time.perf_counter()
    provenance = {"seed": args.seed, "n_train": args.n_train, "n_cases": args.n_cases,
                  "env": str(args.env)}  # fmt: skip
    if args.refit:
        if not path.is_file():
            raise InputError(f"--data {args.data}: no such file (run without --refit first)")
        raw = np.load(path)
        stored = json.loads(str(raw["provenance"])) if "provenance" in raw.files else None
        if stored != provenance:
            raise InputError(f"--data {args.data}: flown with {stored}, not this command's "
                             f"{provenance} (--seed, --n-train, --n-cases, --env)")  # fmt: skip
        sets = {s: {k.split("/", 1)[1]: raw[k] for k in raw.files if k.startswith(s + "/")}
                for s in ("train", "selection", "test", "requirement")}  # fmt: skip
        sets = {s: d for s, d in sets.items() if d}
    else:
        todo = {"train": training_cases(args.env, args.n_train, args.seed)}
        for s, f in SETS.items():
            cases = json.loads(Path(f).read_text())["cases"]
            todo[s] = cases[: args.n_cases] if s == "requirement" else cases
        sets = {}
        for s, cases in todo.items():
            t1 = time.perf_counter()
            sets[s] = _pack(fly_all(cases, args.workers, args.env, s))
            print(f"# flew {len(cases)} {s} cases in {time.perf_counter() - t1:.0f} s",
                  flush=True)  # fmt: skip
            path.parent.mkdir(parents=True, exist_ok=True)
            np.savez(path, provenance=np.array(json.dumps(provenance)),
                     **{f"{k}/{n}": v for k, d in sets.items() for n, v in d.items()})  # fmt: skip
    for s, d in sets.items():
        m = d["miss_m"] / 1e3
        print(f"# {s}: {len(m)} flights, {int(d['failed'].sum())} failed, pc deploy miss mean "
              f"{np.nanmean(m):.3f} km, p95 {np.nanquantile(m, 0.95):.3f} km")  # fmt: skip
    probed = probe(args, sets["train"]) if args.probe else {}
    crosswind_report(np.concatenate([d["xw"] for d in sets.values()]))
    rows = study(sets, args.folds, args.seed)
    best = _print_rows(rows, args.folds)
    if args.apply:
        apply(args, sets, rows)
    out = path.with_suffix(".json")
    out.write_text(json.dumps({"args": vars(args), "rows": rows}, indent=1))
    decide(best, probed, args.folds)
    print(f"# {time.perf_counter() - t0:.0f} s; rows in {out}")


if __name__ == "__main__":
    main()
