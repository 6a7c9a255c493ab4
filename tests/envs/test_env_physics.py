"""EntryGuidance-v0 physics and cost: return = -J, J = episode_cost, the env flies exactly
``simulate_entry``, every outcome is reachable and charged as documented, bank-rate limit."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from _envtest_helpers import fly_fixed_bank, random_actions, run_episode

from entry_gym.envs.dispersions import nominal_case
from entry_gym.envs.entry_guidance import EntryGuidanceEnv
from entry_gym.metrics import FAILED_OUTCOMES, CostWeights, cost_of_trajectory, episode_cost
from entry_gym.sim.mission import Dispersion, Integrator, simulate_entry

DEG = math.pi / 180.0


def _policies():
    rng_acts = random_actions(3)
    walk = np.clip(np.cumsum(np.random.default_rng(4).normal(0, 0.15, (2000, 1)), 0), -1, 1)
    return {
        "uniform": lambda k: rng_acts[k],
        "walk": lambda k: walk[k],
        "bang": lambda k: np.array([1.0 if (k // 40) % 2 else -0.2], dtype=np.float32),
        "const": lambda k: np.array([0.25], dtype=np.float32),
    }


POLICIES = _policies()


# ------------------------------------------------------------------------- return and cost
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("policy", sorted(POLICIES))
def test_return_equals_minus_J_and_episode_cost(seed, policy):
    env = EntryGuidanceEnv()
    env.reset(seed=seed)
    _, rews, infos, te, tr = run_episode(env, POLICIES[policy])
    fin = infos[-1]
    J = fin["J"]
    assert fin["cost"] == J
    assert math.fsum(rews) == pytest.approx(-J, rel=1e-12)
    assert sum(rews) == pytest.approx(-J, rel=1e-12)
    # every intermediate info's cost is minus the return so far
    part = np.cumsum(rews)
    costs = np.array([i["cost"] for i in infos])
    np.testing.assert_allclose(part, -costs, rtol=1e-12, atol=1e-14)
    # the cost never decreases (peaks only grow, the miss comes at the end)
    assert np.all(np.diff(costs) >= 0.0)
    assert all(i["outcome"] is None for i in infos[:-1])
    assert (te or tr) and fin["outcome"] is not None
    # J recomputed by the one definition from the final info
    w = CostWeights.from_config(env.config.reward)
    gate_alt = fin["gate"]["altitude_m"] if fin["outcome"] == "gate" else None
    ref = episode_cost(
        fin["peak_heat_flux_indicator"],
        fin["peak_drag_load_g"],
        gate_alt,
        env.config.target_altitude_m,
        fin["outcome"],
        w,
    )
    assert ref["J"] == pytest.approx(J, rel=1e-12)
    for k in ("heat", "load", "miss", "failure"):
        assert fin[k] == pytest.approx(ref[k], rel=1e-12, abs=1e-15), k
    assert fin["heat"] + fin["load"] + fin["miss"] + fin["failure"] == pytest.approx(J, rel=1e-12)
    # and by hand from the documented formula, defaults w = 1, 1, 1, 2e8, 3 g, 1000 m
    if fin["outcome"] == "gate":
        hand = (
            fin["peak_heat_flux_indicator"] / 2e8
            + fin["peak_drag_load_g"] / 3.0
            + abs(fin["gate"]["altitude_m"] - 26000.0) / 1000.0
        )
        assert hand == pytest.approx(J, rel=1e-12)
        assert fin["abs_altitude_miss_m"] == pytest.approx(abs(fin["gate"]["altitude_m"] - 26e3))
        assert fin["gate"]["speed_ms"] == pytest.approx(1000.0, abs=1e-6)


# ------------------------------------------------------------------------- env == simulate_entry
def _simulate_like_env(env: EntryGuidanceEnv, bank_deg: float):
    x0 = env.interface_state
    case = env.case
    vehicle = dataclasses.replace(env._vehicle, mass_kg=x0.mass_kg)
    disp = Dispersion(
        cl_scale=case["cl_scale"],
        cd_scale=case["cd_scale"],
        density_scale=case["density_scale"],
        density_perturbation=tuple(case["density_perturbation"]),
    )
    return simulate_entry(
        x0,
        bank_deg=bank_deg,
        vehicle=vehicle,
        dispersion=disp,
        integrator=Integrator(entry_step_s=1.0),
        gate_speed_ms=1000.0,
        terminal_altitude_m=env.config.floor_altitude_m,
    )


@pytest.mark.parametrize("start", ["deboost", "interface"])
@pytest.mark.parametrize("which", ["nominal", "dispersed"])
@pytest.mark.parametrize("bank_deg", [0.0, 75.0])
def test_fixed_bank_reproduces_simulate_entry(start, which, bank_deg):
    env = EntryGuidanceEnv(start=start, bank_rate_limit_degs=None, initial_bank_deg=0.0)
    if which == "nominal":
        fin = fly_fixed_bank(env, bank_deg, case=nominal_case())
        assert env.case == nominal_case()
    else:
        fin = fly_fixed_bank(env, bank_deg, seed=17)
        assert env.case["density_perturbation"] != nominal_case()["density_perturbation"]
        assert env.case["cl_scale"] != 1.0
    assert fin["outcome"] == "gate"
    traj = _simulate_like_env(env, bank_deg)
    assert traj.outcome == "gate"
    s = traj.summary()
    assert fin["peak_heat_flux_indicator"] == pytest.approx(s["peak_heat_flux_indicator"], rel=1e-9)
    assert fin["peak_drag_load_g"] == pytest.approx(s["peak_drag_load_g"], rel=1e-9)
    assert fin["peak_dynamic_pressure_pa"] == pytest.approx(s["peak_dynamic_pressure_pa"], rel=1e-9)
    assert fin["peak_heat_rate_wm2"] == pytest.approx(s["peak_heat_rate_wm2"], rel=1e-9)
    assert fin["heat_load_jm2"] == pytest.approx(s["heat_load_jm2"], rel=1e-9)
    g = fin["gate"]
    assert g["altitude_m"] == pytest.approx(s["final_altitude_m"], abs=1e-3)
    assert g["time_s"] == pytest.approx(s["duration_s"], abs=1e-6)
    assert g["latitude_deg"] == pytest.approx(s["final_latitude_deg"], abs=1e-8)
    assert g["longitude_deg"] == pytest.approx(s["final_longitude_deg"], abs=1e-8)
    assert g["fpa_deg"] == pytest.approx(s["final_fpa_deg"], abs=1e-5)  # float32 observation
    # the cost of that trajectory by the metrics module agrees too
    w = CostWeights.from_config(env.config.reward)
    ref = cost_of_trajectory(traj, env.config.target_altitude_m, w)
    assert fin["J"] == pytest.approx(ref["J"], rel=1e-9)
    # the per-cycle history follows the trajectory's 1 s samples
    hist = env.history()
    np.testing.assert_allclose(hist["altitude_m"][:-1], traj.derived[:-1, 0], rtol=1e-9)
    assert np.all(hist["bank_deg"][1:] == pytest.approx(bank_deg, abs=1e-9))


def test_documented_fixed_bank_gate_altitudes():
    """Class doc / YAML comment: nominal gate at 28.2 km (bank 0), 27.6 (45), 26.1 (75),
    24.4 (90), 19.3 (180)."""
    env = EntryGuidanceEnv(bank_rate_limit_degs=None)
    doc = {0: 28.2, 45: 27.6, 75: 26.1, 90: 24.4, 180: 19.3}
    got = {b: fly_fixed_bank(env, b, nominal_case())["gate"]["altitude_m"] / 1e3 for b in doc}
    for b, km in doc.items():
        assert got[b] == pytest.approx(km, abs=0.06), (b, got[b])
    alts = [got[b] for b in sorted(doc)]
    assert all(a > b for a, b in zip(alts, alts[1:], strict=False))  # more bank, lower gate


# ------------------------------------------------------------------------- outcomes
SKIP_ITF = {"speed_ms": 8000.0, "fpa_deg": -2.2}  # lift up skips out, bank 90 enters


def _best_fixed_bank_J(env, case, banks=range(0, 181, 15)):
    best = math.inf
    for b in banks:
        fin = fly_fixed_bank(env, float(b), case)
        if fin["outcome"] == "gate":
            best = min(best, fin["J"])
    assert math.isfinite(best), "no fixed bank reaches the gate"
    return best


def _assert_failure_charged(fin, env):
    w = CostWeights.from_config(env.config.reward)
    assert fin["outcome"] in FAILED_OUTCOMES
    assert fin["failure"] == w.failure_charge == 1.0
    assert fin["miss"] == pytest.approx(w.failure_miss_m / w.ref_miss_m) == 100.0
    assert fin["abs_altitude_miss_m"] == w.failure_miss_m
    # the peaks are charged at no less than the caps (1.5e9 kg/s^3, 30 g)
    assert fin["heat"] == pytest.approx(max(fin["peak_heat_flux_indicator"], 1.5e9) / 2e8)
    assert fin["load"] == pytest.approx(max(fin["peak_drag_load_g"], 30.0) / 3.0)
    expect = (
        max(fin["peak_heat_flux_indicator"], 1.5e9) / 2e8
        + max(fin["peak_drag_load_g"], 30.0) / 3.0
        + 101.0
    )
    assert fin["J"] == pytest.approx(expect, rel=1e-12)


def test_outcome_gate():
    env = EntryGuidanceEnv()
    env.reset(options={"case": nominal_case()})
    _, rews, infos, te, tr = run_episode(env, lambda k: np.zeros(1, np.float32))
    fin = infos[-1]
    assert (fin["outcome"], te, tr) == ("gate", True, False)
    assert fin["failure"] == 0.0
    assert fin["miss"] == pytest.approx(abs(fin["gate"]["altitude_m"] - 26e3) / 1e3)
    assert 27.5e3 < fin["gate"]["altitude_m"] < 29e3


def test_outcome_floor_and_not_cheaper_than_flying():
    env = EntryGuidanceEnv(floor_altitude_m=25000.0, bank_rate_limit_degs=None)
    fin = fly_fixed_bank(env, 180.0, nominal_case())
    assert fin["outcome"] == "floor"
    assert fin["gate"]["altitude_m"] == pytest.approx(25000.0, abs=1e-3)  # located exactly
    assert fin["gate"]["speed_ms"] > 1000.0
    _assert_failure_charged(fin, env)
    assert fin["J"] > _best_fixed_bank_J(env, nominal_case())


def test_outcome_skip_out_and_not_cheaper_than_flying():
    env = EntryGuidanceEnv(start="interface", interface=SKIP_ITF, bank_rate_limit_degs=None)
    env.reset(options={"case": nominal_case()})
    _, _, infos, te, tr = run_episode(env, lambda k: np.zeros(1))
    fin = infos[-1]
    assert (fin["outcome"], te, tr) == ("skip_out", True, False)
    assert fin["gate"]["altitude_m"] == pytest.approx(120001.0, abs=1e-3)
    assert fin["time_s"] > 100.0  # it dipped into the atmosphere first
    alts = np.array([i["altitude_m"] for i in infos])
    assert alts.min() < 100e3
    _assert_failure_charged(fin, env)
    assert fin["J"] > _best_fixed_bank_J(env, nominal_case())


@pytest.mark.parametrize("max_t", [10.0, 100.5])
def test_outcome_timeout_and_not_cheaper_than_flying(max_t):
    env = EntryGuidanceEnv(max_flight_time_s=max_t)
    env.reset(options={"case": nominal_case()})
    _, rews, infos, te, tr = run_episode(env, lambda k: np.zeros(1))
    fin = infos[-1]
    assert (fin["outcome"], te, tr) == ("timeout", False, True)
    assert len(infos) == math.ceil(max_t)
    assert fin["time_s"] == pytest.approx(max_t, abs=1e-9)
    _assert_failure_charged(fin, env)
    assert sum(rews) == pytest.approx(-fin["J"], rel=1e-12)
    best = _best_fixed_bank_J(EntryGuidanceEnv(bank_rate_limit_degs=None), nominal_case())
    assert fin["J"] > best


def test_failure_never_cheaper_than_flying_with_allowed_weights():
    kw = {"reward": {"w_heat": 100.0, "w_load": 100.0}, "bank_rate_limit_degs": None}
    fly = EntryGuidanceEnv(**kw)
    best = _best_fixed_bank_J(fly, nominal_case(), banks=(0, 30, 60, 90))
    quit_ = EntryGuidanceEnv(max_flight_time_s=10.0, **kw)
    fin = fly_fixed_bank(quit_, 0.0, nominal_case())
    assert fin["outcome"] == "timeout"
    assert fin["J"] > best


# ------------------------------------------------------------------------- bank-rate limit
def _bank_from_obs(obs) -> float:
    return math.degrees(math.atan2(float(obs[4]), float(obs[3])))


def test_bank_rate_limit_default_20_degs():
    env = EntryGuidanceEnv()
    assert env.config.bank_rate_limit_degs == 20.0 and env.config.guidance_period_s == 1.0
    obs0, info0 = env.reset(options={"case": nominal_case()})
    assert (obs0[3], obs0[4]) == (1.0, 0.0) and info0["bank_deg"] == 0.0
    obs, _, _, _, info = env.step(np.array([1.0], np.float32))
    assert info["bank_deg"] == pytest.approx(20.0, abs=1e-9)
    assert obs[3] == pytest.approx(math.cos(20 * DEG), abs=1e-7)
    assert obs[4] == pytest.approx(math.sin(20 * DEG), abs=1e-7)
    assert _bank_from_obs(obs) == pytest.approx(20.0, abs=1e-5)
    # keeps rolling at 20 deg/s until the command, then holds
    banks = []
    for _ in range(10):
        obs, _, _, _, info = env.step(np.array([1.0], np.float32))
        banks.append(info["bank_deg"])
    np.testing.assert_allclose(banks[:8], 40.0 + 20.0 * np.arange(8), atol=1e-8)
    assert banks[8:] == pytest.approx([180.0, 180.0], abs=1e-8)
    # a reversal from +180 to -90 rolls back through lift up (signed, not wrapped)
    obs, _, _, _, info = env.step(np.array([-0.5], np.float32))
    assert info["bank_deg"] == pytest.approx(160.0, abs=1e-8)


def test_bank_rate_limit_none_is_instantaneous():
    env = EntryGuidanceEnv(bank_rate_limit_degs=None)
    env.reset(options={"case": nominal_case()})
    obs, _, _, _, info = env.step(np.array([1.0], np.float32))
    assert info["bank_deg"] == pytest.approx(180.0, abs=1e-12)
    assert obs[3] == pytest.approx(-1.0, abs=1e-7) and abs(obs[4]) < 1e-7
    obs, _, _, _, info = env.step(np.array([-0.25], np.float32))
    assert info["bank_deg"] == pytest.approx(-45.0, abs=1e-12)


def test_bank_rate_limit_scales_with_period_and_rate():
    env = EntryGuidanceEnv(bank_rate_limit_degs=7.5, guidance_period_s=2.0)
    env.reset(options={"case": nominal_case()})
    _, _, _, _, info = env.step(np.array([-1.0], np.float32))
    assert info["bank_deg"] == pytest.approx(-15.0, abs=1e-9)
    assert info["time_s"] == pytest.approx(2.0, abs=1e-9)


@pytest.mark.parametrize("rate", [20.0, None])
def test_action_clipped_to_unit_box(rate):
    e1 = EntryGuidanceEnv(bank_rate_limit_degs=rate)
    e2 = EntryGuidanceEnv(bank_rate_limit_degs=rate)
    for big, one in ((2.0, 1.0), (-7.0, -1.0)):
        e1.reset(options={"case": nominal_case()})
        e2.reset(options={"case": nominal_case()})
        for _ in range(3):
            s1 = e1.step(np.array([big], np.float32))
            s2 = e2.step(np.array([one], np.float32))
            np.testing.assert_array_equal(s1[0], s2[0])
            assert s1[1] == s2[1]
            assert s1[4]["bank_deg"] == s2[4]["bank_deg"]


def test_initial_bank_is_observed_and_flown():
    env = EntryGuidanceEnv(initial_bank_deg=-60.0)
    obs, info = env.reset(options={"case": nominal_case()})
    assert info["bank_deg"] == pytest.approx(-60.0)
    assert _bank_from_obs(obs) == pytest.approx(-60.0, abs=1e-5)
    _, _, _, _, info = env.step(np.array([0.0]))
    assert info["bank_deg"] == pytest.approx(-40.0, abs=1e-9)
