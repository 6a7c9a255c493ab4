"""The compiled predictor and corrector (entry_gym.sim.predictor) against the simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from entry_gym.envs import EntryGuidanceEnv
from entry_gym.envs.dispersions import nominal_case
from entry_gym.sim.constants import EARTH_EQUATORIAL_RADIUS_M
from entry_gym.sim.dynamics import P_BANK_RATE_RADS, nominal_density_perturbation
from entry_gym.sim.earth import unit_ecef
from entry_gym.sim.mission import Integrator, simulate_entry
from entry_gym.sim.predictor import (
    MODE_ALTITUDE,
    MODE_RANGE,
    PR_ALTITUDE,
    PR_ERROR,
    PR_STATUS,
    PR_TIME,
    predict,
    predictor_buffers,
    solve_bank_magnitude,
)

FLOOR_M = 15000.0
GATE_MS = 1000.0
SIGMA_MAX = math.radians(175.0)
TOL_M = 20.0


@pytest.fixture(scope="module")
def nominal():
    """The nominal interface state and the kernel inputs of the default env."""
    env = EntryGuidanceEnv()
    env.reset(options={"case": nominal_case()})
    assert env.config.gate_speed_ms == GATE_MS and env.config.floor_altitude_m == FLOOR_M
    return {
        "x0": env.interface_state,
        "t0": float(env.interface_state.time_s),
        "y0": env._y.copy(),
        "p": env._p.copy(),
        "tab": env._aero,
        "events": env._events.copy(),
        "vehicle": env._vehicle,
        "dpert": nominal_density_perturbation(),
    }


def _predict(nom, bank_deg, step_s, mode=MODE_ALTITUDE, target=None, rate_zero=True):
    p = nom["p"].copy()
    if rate_zero:
        p[P_BANK_RATE_RADS] = 0.0
    if target is None:
        target = np.array([26000.0, 0.0, 0.0, 0.0])
    rec_t, rec_y, rec_b, out, _ = predictor_buffers(1600.0, step_s)
    b = math.radians(bank_deg)
    st = predict(nom["t0"], nom["y0"], b, b, nom["t0"] + 1500.0, step_s, mode, target,
                 nom["events"], p, nom["tab"], nom["dpert"], rec_t, rec_y, rec_b, out)  # fmt: skip
    return st, out.copy()


def _simulate(nom, bank_deg, step_s):
    return simulate_entry(nom["x0"], bank_deg=bank_deg, vehicle=nom["vehicle"],
                          gate_speed_ms=GATE_MS, terminal_altitude_m=FLOOR_M,
                          integrator=Integrator(entry_step_s=step_s))  # fmt: skip


def _solve(nom, target_alt_m, guess_rad, max_iter=12):
    rec_t, rec_y, rec_b, out, res = predictor_buffers(1600.0, 2.0)
    solve_bank_magnitude(nom["t0"], nom["y0"], 0.0, 1.0, guess_rad, 0.0, SIGMA_MAX, TOL_M,
                         max_iter, nom["t0"] + 1500.0, 2.0, MODE_ALTITUDE,
                         np.array([target_alt_m, 0.0, 0.0, 0.0]), nom["events"], nom["p"].copy(),
                         nom["tab"], nom["dpert"], rec_t, rec_y, rec_b, out, res)  # fmt: skip
    return res.copy()


# ------------------------------------------------------------------------ predictor vs simulator
@pytest.mark.parametrize("bank_deg,step_s", [(0.0, 1.0), (60.0, 1.0), (60.0, 0.5), (120.0, 2.0)])
@pytest.mark.parametrize("rate_zero", [True, False])
def test_predict_matches_simulate_entry_same_step(nominal, bank_deg, step_s, rate_zero):
    # rate_zero False: the env's 20 deg/s limit, but bank_now == bank_cmd (nothing to roll)
    st, out = _predict(nominal, bank_deg, step_s, rate_zero=rate_zero)
    tr = _simulate(nominal, bank_deg, step_s)
    assert st == 0 and tr.outcome == "gate"
    assert out[PR_ALTITUDE] == pytest.approx(tr.summary()["final_altitude_m"], abs=1e-6)
    assert out[PR_TIME] == pytest.approx(tr.time_s[-1], abs=1e-9)


def test_predict_coarse_step_close_to_fine_simulation(nominal):
    # measured: at most 0.23 m (lift down) over 0..180 deg between a 2 s and a 1 s RK4 step
    diffs = []
    for b in (0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0):
        st, out = _predict(nominal, b, 2.0)
        tr = _simulate(nominal, b, 1.0)
        assert st == 0 and tr.outcome == "gate"
        diffs.append(out[PR_ALTITUDE] - tr.summary()["final_altitude_m"])
        assert out[PR_TIME] == pytest.approx(tr.time_s[-1], abs=1e-3)
    assert max(abs(d) for d in diffs) < 1.0, diffs


# ------------------------------------------------------------------------ range mode
def _gate_geometry(nominal, bank_deg):
    tr = _simulate(nominal, bank_deg, 1.0)
    f = np.array(unit_ecef(tr.time_s[-1], tr.states[-1]))
    u = np.array(unit_ecef(nominal["t0"], nominal["y0"]))
    n = np.cross(u, f)
    n /= np.linalg.norm(n)
    return f, np.cross(n, f), n  # gate point, along-track direction there, plane normal


def test_range_error_zero_on_the_predicted_gate_point(nominal):
    f, _, _ = _gate_geometry(nominal, 60.0)
    st, out = _predict(nominal, 60.0, 1.0, MODE_RANGE, np.array([*f, 0.0]))
    assert st == 0
    assert abs(out[PR_ERROR]) < 1e-3


@pytest.mark.parametrize("offset_m", [10e3, -10e3])
def test_range_error_along_track_offset(nominal, offset_m):
    f, e, _ = _gate_geometry(nominal, 60.0)
    a = offset_m / EARTH_EQUATORIAL_RADIUS_M
    tgt = math.cos(a) * f + math.sin(a) * e
    _, out = _predict(nominal, 60.0, 1.0, MODE_RANGE, np.array([*tgt, 0.0]))
    # a target further along track: the prediction falls short (negative error)
    assert out[PR_ERROR] == pytest.approx(-offset_m, abs=1.0)


def test_range_error_ignores_crossrange_to_first_order(nominal):
    f, _, n = _gate_geometry(nominal, 60.0)
    b = 5e3 / EARTH_EQUATORIAL_RADIUS_M
    tgt = math.cos(b) * f + math.sin(b) * n
    _, out = _predict(nominal, 60.0, 1.0, MODE_RANGE, np.array([*tgt, 0.0]))
    assert abs(out[PR_ERROR]) < 50.0  # measured -12 m for 5 km crossrange


# ------------------------------------------------------------------------ corrector
@pytest.mark.parametrize("guess_deg", [60.0, 75.0, 90.0, 120.0, 150.0])
def test_solver_converges_on_nominal(nominal, guess_deg):
    res = _solve(nominal, 26000.0, math.radians(guess_deg))
    assert res[2] <= 6
    assert abs(res[1]) <= TOL_M and res[3] == 0
    assert 70.0 < math.degrees(res[0]) < 80.0  # the 26 km solution lies near 75 deg
    # the reported error is the prediction at the reported bank
    p = nominal["p"].copy()
    rec_t, rec_y, rec_b, out, _ = predictor_buffers(1600.0, 2.0)
    predict(nominal["t0"], nominal["y0"], 0.0, res[0], nominal["t0"] + 1500.0, 2.0, MODE_ALTITUDE,
            np.array([26000.0, 0, 0, 0]), nominal["events"], p, nominal["tab"], nominal["dpert"],
            rec_t, rec_y, rec_b, out)  # fmt: skip
    assert out[PR_STATUS] == 0
    assert out[PR_ERROR] == pytest.approx(res[1], abs=1e-6)


@pytest.mark.parametrize("guess_deg", [0.0, 20.0, 45.0])
def test_solver_converges_from_a_cold_guess(nominal, guess_deg):
    # from lift up (flat part of the curve) it takes 7 evaluations (measured), not <= 6
    res = _solve(nominal, 26000.0, math.radians(guess_deg))
    assert abs(res[1]) <= TOL_M and res[3] == 0
    assert res[2] <= 8


def test_unreachable_high_target_saturates_at_sigma_min(nominal):
    res = _solve(nominal, 40000.0, 0.0)  # above lift-up's 28.2 km
    assert np.all(np.isfinite(res))
    assert res[0] == 0.0 and res[3] == -1
    assert res[1] == pytest.approx(28187.2 - 40000.0, abs=5.0)


def test_unreachable_low_target_saturates_at_sigma_max(nominal):
    res = _solve(nominal, 15000.0, SIGMA_MAX)  # below lift-down's 19.3 km
    assert np.all(np.isfinite(res))
    assert res[0] == pytest.approx(SIGMA_MAX) and res[3] == 1
    assert res[1] > 4000.0


@pytest.mark.parametrize("guess_deg", [20.0, 60.0, 90.0, 150.0])
def test_unreachable_targets_never_give_nan(nominal, guess_deg):
    for tgt in (40000.0, 15000.0):
        res = _solve(nominal, tgt, math.radians(guess_deg))
        assert np.all(np.isfinite(res))
        assert 0.0 <= res[0] <= SIGMA_MAX
        assert (res[1] < 0.0) if tgt > 30000.0 else (res[1] > 0.0)


# BUG (entry_gym/sim/predictor.py, solve_bank_magnitude, lines 183-203): when the guess is
# interior and the target is unreachable, the bisection (line 187) walks towards the bound but
# never evaluates it (the comment on line 186 promises a probe that is not there); after
# max_iter halvings best_x is still farther than the 1e-3 rad of lines 200/202 from the bound, so
# it returns saturated = 0 after using every iteration. Fix: in the bisection branch, if lo is
# still sigma_min (resp. hi still sigma_max) and that bound was never evaluated, evaluate the
# bound itself (x2 = sigma_min / sigma_max) and return saturated -1 / +1 when its error keeps the
# sign; or flag saturation at the end from the bracket (hi == sigma_max untouched and best_f > 0).
@pytest.mark.parametrize(
    "target_m,guess_deg,expect", [(40000.0, 90.0, -1), (15000.0, 0.0, 1), (15000.0, 60.0, 1)]
)
def test_unreachable_target_saturates_from_interior_guess(nominal, target_m, guess_deg, expect):
    res = _solve(nominal, target_m, math.radians(guess_deg))
    assert res[3] == expect
    assert res[2] <= 6
