"""The residual study's onboard pieces (agents/pc_residual.py, benchmarks/v1_residual_study.py):
the aim shift of the predictor-corrector and the onboard crosswind estimate."""

from __future__ import annotations

import copy
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from agents.pc_residual import AimShiftedPredictorCorrector, CrosswindEstimator, shifted_target
from agents.policies import make_policy
from entry_gym.envs.dispersions import read_case_file
from entry_gym.envs.entry_guidance_v1 import EntryGuidanceRangeV1Env
from entry_gym.sim.constants import EARTH_ROTATION_RADS
from entry_gym.sim.dynamics import (
    P_AERO_ON,
    P_BANK0_RAD,
    P_BANK_CMD_RAD,
    nominal_density_perturbation,
    set_wind,
    specific_force,
)
from entry_gym.sim.earth import ecef_from_geodetic


@pytest.fixture(scope="module")
def env_and_case():
    cases, _ = read_case_file("agents/cases/v1_test_200.json")
    return EntryGuidanceRangeV1Env(), cases[3]


@pytest.mark.parametrize("down_m, cross_m", [(0.0, 0.0), (2500.0, 0.0), (-800.0, 1700.0),
                                             (0.0, -3000.0)])  # fmt: skip
def test_the_shifted_target_lies_at_the_offsets_split_m_measures(env_and_case, down_m, cross_m):
    """The env's own split of a position into downrange / crossrange (``split_m``: arctangent
    and arcsine of the frame components, independent of the construction) puts the shifted
    target at the asked offsets (at t = 0 ECI and Earth-fixed axes coincide)."""
    env, _ = env_and_case
    u = shifted_target(env._frame, down_m, cross_m)
    dist, down, cross = env.split_m(0.0, 6.4e6 * u)
    assert down == pytest.approx(down_m, abs=1e-6)
    assert cross == pytest.approx(cross_m, abs=1e-6)
    assert dist == pytest.approx(math.hypot(down_m, cross_m), rel=1e-3, abs=1e-6)


def _fly(env, pol, case, shift_at_ms=None, shift=(0.0, 0.0)):
    obs, _ = env.reset(options={"case": copy.deepcopy(case)})
    pol.reset_episode(env)
    cmds = []
    while True:
        if shift_at_ms is not None and env.onboard_view().speed_ms <= shift_at_ms:
            pol.shift_aim(*shift)
            shift_at_ms = None
        a, _ = pol.predict(obs)
        cmds.append(float(a[0]))
        obs, _, term, trunc, info = env.step(a)
        if term or trunc:
            return cmds, info


def test_unshifted_it_is_the_frozen_pc_and_a_shift_moves_the_deploy_point(env_and_case):
    """With no shift the aim-shifted PC flies the frozen ``pc``'s commands bit for bit; a
    2 km downrange shift from 6000 m/s on moves the true deploy point by 1.5-2.5 km along
    track (the PC re-solves for the moved aim; not exactly 2 km: the flight and its winds
    change). The crossrange is not asserted: the moved aim re-times the reversals (on this
    case it moves the deploy crossrange by 3.3 km)."""
    env, case = env_and_case
    ref_cmds, ref = _fly(env, make_policy("pc", env.config), case)
    got_cmds, got = _fly(env, AimShiftedPredictorCorrector(), case)
    assert got_cmds == ref_cmds
    assert got["deploy_downrange_m"] == ref["deploy_downrange_m"]
    _, moved = _fly(env, AimShiftedPredictorCorrector(), case, 6000.0, (2000.0, 0.0))
    dd = moved["deploy_downrange_m"] - ref["deploy_downrange_m"]
    assert 1500.0 < dd < 2500.0


def test_the_shifted_policy_reads_no_truth(env_and_case):
    """A change of the case's truth after reset (density scale and profile, winds, the aero
    table, the true mass, the case record: never in the onboard view at the first call)
    leaves the first guided command, its shift and the residual study's onboard features
    unchanged."""
    from benchmarks.v1_residual_study import _features
    from entry_gym.sim.dynamics import N_WIND_NODES, P_DENSITY_SCALE, P_WIND_EAST0

    env, case = env_and_case
    env.reset(options={"case": copy.deepcopy(case)})
    other = copy.deepcopy(env)
    other._p[P_DENSITY_SCALE] *= 1.3
    other._p[P_WIND_EAST0 : P_WIND_EAST0 + N_WIND_NODES] += 25.0
    other._aero[...] *= 1.2
    other._dpert[...] += 0.05
    other._y[6] *= 1.03
    other.case = {**(other.case or {}), "cl_scale": 1.4, "density_scale": 0.7}
    got = []
    for e in (env, other):
        pol = AimShiftedPredictorCorrector()
        pol.reset_episode(e)
        pol.shift_aim(1200.0, -900.0)
        pol.holding = False
        cmd = pol.guidance()
        feats = _features(e, pol, e.onboard_view(), CrosswindEstimator(), dict(pol.last_call))
        got.append((cmd, tuple(pol.target), tuple(feats)))
    assert got[0] == got[1]


def _view(altitude_m, speed_ms, fpa_deg, heading_deg, bank_deg, east_ms, north_ms):
    """A view-like object whose sensed force is the simulator kernel's true specific force
    (``dynamics.specific_force``, the forward model) at a state with a wind."""
    env = EntryGuidanceRangeV1Env()
    lat, lon = math.radians(30.0), math.radians(-100.0)
    r = np.asarray(ecef_from_geodetic(lat, lon, altitude_m), dtype=float)  # t = 0: ECI = ECEF
    up = r / np.linalg.norm(r)
    east = np.cross([0.0, 0.0, 1.0], up)
    east /= np.linalg.norm(east)
    north = np.cross(up, east)
    g, h = math.radians(fpa_deg), math.radians(heading_deg)
    v_rel = speed_ms * (math.cos(g) * (math.cos(h) * north + math.sin(h) * east)
                        + math.sin(g) * up)  # fmt: skip
    v = v_rel + np.cross([0.0, 0.0, EARTH_ROTATION_RADS], r)
    p = env.onboard_params()
    p[P_AERO_ON] = 1.0
    p[P_BANK0_RAD] = p[P_BANK_CMD_RAD] = math.radians(bank_deg)
    set_wind(p, np.full(51, east_ms), np.full(51, north_ms))
    y = np.zeros(8)
    y[:3], y[3:6], y[6] = r, v, env.onboard_mass_kg
    f = np.array(specific_force(0.0, y, p, env.onboard_aero_table,
                                nominal_density_perturbation(), np.zeros(8)))  # fmt: skip
    return SimpleNamespace(position_m=r, velocity_ms=v, specific_force_ms2=f,
                           bank_measured_rad=math.radians(bank_deg)), (east, north, up)  # fmt: skip


@pytest.mark.parametrize("bank_deg", [-70.0, 45.0, 60.0])
@pytest.mark.parametrize("fpa_deg", [-1.0, -8.0])
def test_crosswind_estimate_inverts_the_kernels_force(bank_deg, fpa_deg):
    """Against the kernel's own force model: a pure crosswind (perpendicular to the
    horizontal track) is recovered to second order (|W|/V)^2 (within 0.05 m/s of 20 m/s at
    3000 m/s), also where the lift plane's tilt (the (L/D) tan(gamma) / cos(sigma) term, 8 %
    at gamma = -8 deg, sigma = -70 deg) matters; an along-track wind W_a enters, as the
    docstring derives, through W.n = -W_a sin(gamma) in the L/D estimate: a bias of
    W_a sin(gamma) tan(sigma)."""
    heading = 20.0
    hr = math.radians(heading)
    for w_cross, w_along in ((20.0, 0.0), (-20.0, 0.0), (0.0, 0.0), (0.0, 15.0)):
        # right of a track at heading h: (east cos h - north sin h)
        east_ms = w_cross * math.cos(hr) + w_along * math.sin(hr)
        north_ms = -w_cross * math.sin(hr) + w_along * math.cos(hr)
        view, _ = _view(40000.0, 3000.0, fpa_deg, heading, bank_deg, east_ms, north_ms)
        est = CrosswindEstimator()
        est.update(view)
        if w_along == 0.0:
            assert est.last_meas_ms == pytest.approx(w_cross, abs=0.05)
        else:  # the first-order bias, to 10 % (the scale correction is not made for it)
            bias = w_along * math.sin(math.radians(fpa_deg)) * math.tan(math.radians(bank_deg))
            assert est.last_meas_ms == pytest.approx(bias, rel=0.1, abs=0.05)


def test_crosswind_estimate_ignores_low_drag():
    """Below 0.3 g of sensed drag nothing is estimated (the force is then mostly IMU error)."""
    view, _ = _view(90000.0, 7500.0, -1.0, 20.0, 60.0, 20.0, 0.0)
    est = CrosswindEstimator()
    est.update(view)
    assert math.isnan(est.last_meas_ms) and est.n == 0


def _study():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "v1_residual_study.py"
    spec = importlib.util.spec_from_file_location("v1_residual_study", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_studys_ridge_is_least_squares_at_zero_penalty_and_shrinks_above():
    """The study's closed-form ridge against numpy's least squares (with an intercept) at a
    vanishing penalty; a large penalty shrinks the prediction to the mean."""
    st = _study()
    rng = np.random.default_rng(5)
    x = rng.normal(size=(200, 4)) * [1.0, 10.0, 0.1, 3.0] + 2.0
    y = x @ rng.normal(size=(4, 2)) + rng.normal(size=(200, 2)) + [1.0, -2.0]
    a = np.column_stack([x, np.ones(len(x))])
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    np.testing.assert_allclose(st.Ridge(1e-12).fit(x, y).predict(x), a @ coef, atol=1e-8)
    big = st.Ridge(1e6).fit(x, y).predict(x)
    np.testing.assert_allclose(big, np.broadcast_to(y.mean(0), big.shape), atol=1e-3)
    # held-out predictions never see their own rows: a pure-noise target is not predicted
    noise = rng.normal(size=(200, 2))
    cv = st.cv_predict(lambda: st.KernelRidge(1e-6, 0.5), x, noise, 5, rng)
    assert st.residual_stats(noise, cv)["r2_down"] < 0.0


def test_the_study_refuses_a_shipped_seed_and_a_missing_cache(tmp_path, capsys):
    st = _study()
    with pytest.raises(SystemExit) as e:
        st.main(["--seed", "1011", "--refit", "--data", str(tmp_path / "x.npz")])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and len(err.splitlines()) == 1 and "--seed 1011" in err
    for argv, flag in ((["--folds", "0"], "--folds 0"), (["--folds", "1"], "--folds 1"),
                       (["--probe", "-1"], "--probe -1"), (["--probe", "900"], "--probe 900"),
                       (["--apply", "term"], "--apply 'term'"),
                       (["--apply", "v3000,v1000"], "--apply 'v1000'")):  # fmt: skip
        with pytest.raises(SystemExit) as e:
            st.main([*argv, "--refit", "--data", str(tmp_path / "x.npz")])
        err = capsys.readouterr().err.strip()
        assert e.value.code == 2 and len(err.splitlines()) == 1 and flag in err, (argv, err)
    # a cache flown with other draws is refused, naming what differs
    np.savez(tmp_path / "other.npz", provenance=np.array(json.dumps(
        {"seed": 7, "n_train": 800, "n_cases": 1000, "env": str(st.ENV)})))  # fmt: skip
    with pytest.raises(SystemExit) as e:
        st.main(["--refit", "--data", str(tmp_path / "other.npz")])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and len(err.splitlines()) == 1 and "'seed': 7" in err
    with pytest.raises(SystemExit) as e:
        st.main(["--refit", "--data", str(tmp_path / "none.npz")])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and len(err.splitlines()) == 1
    assert err.startswith("v1_residual_study: error: --data") and "none.npz" in err
