"""The predictor-corrector policy (agents/predictor_corrector.py) on EntryGuidance-v0."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from agents.policies import PolicySpecError, make_policy
from agents.predictor_corrector import PCSettings, PredictorCorrectorPolicy
from entry_gym.envs import EntryGuidanceEnv
from entry_gym.envs._kernels import S_DRAG_G
from entry_gym.envs.dispersions import nominal_case, read_case_file

CASES = Path(__file__).resolve().parents[2] / "agents" / "cases" / "dispersed_200.json"


def fly(env, policy, case):
    """Fly one case; returns (final info, per-cycle records, return)."""
    obs, info = env.reset(options={"case": case})
    policy.reset_episode(env)
    speed = info["speed_ms"]
    recs = []
    ret = 0.0
    while True:
        rec = {
            "xr": policy.lateral_error_m(),
            "db": policy.deadband_m(speed),
            "speed": speed,
            "drag_g": float(env._st[S_DRAG_G]),
        }
        action, _ = policy.predict(obs)
        assert np.all(np.isfinite(action))
        obs, r, term, trunc, info = env.step(action)
        assert np.all(np.isfinite(obs)) and math.isfinite(r)
        ret += r
        rec.update(policy.last_call, a=float(action[0]), n_rev=policy.n_reversals,
                   t=info["time_s"])  # fmt: skip
        recs.append(rec)
        speed = info["speed_ms"]
        if term or trunc:
            return info, recs, ret


def _solving(recs):
    return [r for r in recs if not r["holding"] and not r["frozen"]]


@pytest.fixture(scope="module")
def nominal_flight():
    env = EntryGuidanceEnv()
    pol = PredictorCorrectorPolicy()
    info, recs, ret = fly(env, pol, nominal_case())
    return pol, info, recs, ret


@pytest.fixture(scope="module")
def cases():
    return read_case_file(CASES)[0]


# ------------------------------------------------------------------------ accuracy
def test_nominal_altitude_miss(nominal_flight):
    _, info, _, ret = nominal_flight
    assert info["outcome"] == "gate"
    assert info["abs_altitude_miss_m"] <= 100.0  # measured 63 m
    assert ret == pytest.approx(-info["J"], abs=1e-9)


def test_dispersed_first_20_p95_miss(cases):
    env = EntryGuidanceEnv()
    pol = PredictorCorrectorPolicy()
    misses = []
    for c in cases[:20]:
        info, _, _ = fly(env, pol, c)
        assert info["outcome"] == "gate"
        misses.append(info["abs_altitude_miss_m"])
    assert np.percentile(misses, 95) <= 500.0  # measured 154 m (max 234 m)


# ------------------------------------------------------------------------ corrector
def test_corrector_converges_quickly_while_feasible(nominal_flight):
    _, _, recs, _ = nominal_flight
    solving = _solving(recs)
    assert len(solving) > 100
    iters = [r["iterations"] for r in solving]
    assert np.median(iters) == 1  # warm start: one prediction confirms the last solution
    assert solving[-1]["n_rev"] >= 1
    last_rev = next(i for i, r in enumerate(solving) if r["n_rev"] == solving[-1]["n_rev"])
    # before the final (late, 1.2 km/s) reversal every cycle after the first converges in <= 6
    for r in solving[1:last_rev]:
        assert r["iterations"] <= 6, r
        assert abs(r["predicted_error_m"]) <= 20.0
    # the cycles above 6 are the ones after the last reversal (the target then out of reach)
    assert sum(r["iterations"] > 6 for r in solving[1:]) <= 3


# BUG (entry_gym/sim/predictor.py, solve_bank_magnitude, lines 183-203, see
# tests/sim/test_predictor.py): after the late reversal at t = 300 s (1208 m/s) the roll through
# lift-up leaves +63 m at every bank >= 30 deg; the solver bisects towards sigma_max without ever
# evaluating it, spends all 12 iterations and reports saturated = 0 instead of +1.
def test_corrector_iterations_at_most_6_after_first(nominal_flight):
    _, _, recs, _ = nominal_flight
    assert all(r["iterations"] <= 6 for r in _solving(recs)[1:])


# ------------------------------------------------------------------------ lateral logic
def test_reversals_keep_lateral_error_near_deadband(nominal_flight):
    pol, _, recs, _ = nominal_flight
    assert pol.n_reversals >= 1
    active = [r for r in recs if not r["frozen"]]
    rev_idx = [i for i in range(1, len(active)) if active[i]["n_rev"] != active[i - 1]["n_rev"]]
    assert len(rev_idx) == pol.n_reversals
    settled_any = False
    for k, i in enumerate(rev_idx):
        r = active[i]
        # the reversal fires outside the deadband and turns towards the reference
        assert abs(r["xr"]) > r["db"] and r["a"] * r["xr"] < 0.0
        end = rev_idx[k + 1] if k + 1 < len(rev_idx) else len(active) - 1
        window = active[i : end + 1]
        # overshoot while the heading turns: measured 8.6 km beyond the deadband
        assert max(abs(w["xr"]) - w["db"] for w in window) < 10e3
        inside = [j for j, w in enumerate(window) if abs(w["xr"]) <= w["db"]]
        if inside:
            settled_any = True
            # once back inside, it stays within the deadband plus one cycle's drift
            for w in window[inside[0] :]:
                assert abs(w["xr"]) <= w["db"] + 1e3, w
    assert settled_any
    assert abs(recs[-1]["xr"]) < 5e3  # at the gate: measured 3.8 km


def test_deadband_narrows_with_speed(nominal_flight):
    pol, _, _, _ = nominal_flight
    vg = pol.env.config.gate_speed_ms
    assert pol.deadband_m(pol.v_interface + 100.0) == pytest.approx(15e3)
    assert pol.deadband_m(vg) == pytest.approx(1e3)
    assert pol.deadband_m(0.5 * (vg + pol.v_interface)) == pytest.approx(8e3)


# ------------------------------------------------------------------------ hold and freeze
def test_hold_until_drag_threshold(nominal_flight):
    _, _, recs, _ = nominal_flight
    hold = [r["holding"] for r in recs]
    n = hold.index(False)
    assert n > 10 and not any(hold[n:])  # one contiguous hold at the start
    assert all(r["drag_g"] < 0.1 and r["a"] == 0.0 for r in recs[:n])
    assert recs[n]["drag_g"] >= 0.1


def test_hold_flies_the_entry_bank():
    env = EntryGuidanceEnv()
    pol = PredictorCorrectorPolicy(PCSettings(entry_bank_deg=-30.0))
    obs, _ = env.reset(options={"case": nominal_case()})
    pol.reset_episode(env)
    a, _ = pol.predict(obs)
    assert pol.last_call["holding"]
    assert float(a[0]) == pytest.approx(-30.0 / 180.0, abs=1e-7)


def test_freeze_holds_a_constant_command(nominal_flight):
    pol, _, recs, _ = nominal_flight
    vg = pol.env.config.gate_speed_ms
    frozen = [r["frozen"] for r in recs]
    n = frozen.index(True)
    assert all(frozen[n:]) and len(frozen) - n >= 2
    assert all(r["speed"] < vg + 150.0 for r in recs[n:])
    assert recs[n - 1]["speed"] >= vg + 150.0
    assert {r["a"] for r in recs[n:]} == {recs[n - 1]["a"]}  # the last solved command
    assert all(r["iterations"] == 0 for r in recs[n:])


# ------------------------------------------------------------------------ load relief
def test_load_relief_limits_peak_drag_load(nominal_flight):
    _, info_free, _, _ = nominal_flight
    env = EntryGuidanceEnv()
    pol = PredictorCorrectorPolicy(PCSettings(load_limit_g=4.0))
    info, _, _ = fly(env, pol, nominal_case())
    assert info["outcome"] == "gate"
    assert info_free["peak_drag_load_g"] > 6.0  # measured 6.97 g without the limit
    assert info["peak_drag_load_g"] <= 4.3  # measured 4.00 g
    assert info["abs_altitude_miss_m"] <= 500.0  # measured 82 m


# ------------------------------------------------------------------------ infeasible target
def test_infeasible_target_saturates_at_lift_up():
    env = EntryGuidanceEnv(target_altitude_m=40000.0)
    pol = PredictorCorrectorPolicy()
    info, recs, ret = fly(env, pol, nominal_case())
    assert info["outcome"] == "gate"
    assert pol.saturated_cycles > 0
    solving = _solving(recs)
    assert all(r["a"] == 0.0 and r["saturated"] == -1 for r in solving)
    assert math.isfinite(info["J"]) and ret == pytest.approx(-info["J"], abs=1e-9)
    assert info["gate"]["altitude_m"] == pytest.approx(28187.2, abs=5.0)  # lift-up's gate


# ------------------------------------------------------------------------ specs
def test_make_policy_specs():
    p = make_policy("pc")
    assert isinstance(p, PredictorCorrectorPolicy) and p.s == PCSettings()
    q = make_policy("pc:load_limit_g=4.0")
    assert q.s.load_limit_g == 4.0 and q.s.tolerance_m == PCSettings().tolerance_m
    r = make_policy("pc:tolerance_m=5,max_iterations=8,load_limit_g=none")
    assert r.s.tolerance_m == 5.0 and r.s.max_iterations == 8 and r.s.load_limit_g is None
    with pytest.raises(PolicySpecError, match="bogus"):
        make_policy("pc:bogus=1")


# BUG (agents/predictor_corrector.py, from_spec, lines 101-102): a bool setting is parsed with
# bool(v), and bool("False") is True, so ``pc:lateral=False`` (or =0) keeps the lateral logic
# on. Fix: for typ is bool, map v.lower() in {"1", "true", "yes", "on"} / {"0", "false", "no",
# "off"} and raise PolicySpecError otherwise.
def test_make_policy_bool_setting_false():
    assert make_policy("pc:lateral=False").s.lateral is False


def test_predict_before_reset_episode_raises():
    with pytest.raises(RuntimeError, match="reset_episode"):
        PredictorCorrectorPolicy().predict(np.zeros(14, dtype=np.float32))
