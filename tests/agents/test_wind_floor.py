"""The post-guidance wind floor (agents/wind_floor.py, benchmarks/v1_wind_floor.py)."""

import json
from pathlib import Path

import numpy as np
import pytest

from agents.oracle import make_env
from agents.wind_floor import conditional_mean_case, floor_of_case, node_at_or_below
from entry_gym.errors import InputError
from entry_gym.sim.atmosphere_winds import WIND_ALTITUDES_M, wind_conditional_mean

ROOT = Path(__file__).resolve().parents[2]


def _case(i=0):
    path = ROOT / "agents" / "cases" / "v1_test_200.json"
    return json.loads(path.read_text())["cases"][i]


def test_conditional_mean_replaces_only_the_nodes_below_the_split():
    case = _case()
    before = json.dumps(case, sort_keys=True)
    cm = conditional_mean_case(case, 26000.0)
    mi = conditional_mean_case(case, 26000.0, mirror=True)
    assert json.dumps(case, sort_keys=True) == before  # the input is not changed
    k = int(np.flatnonzero(WIND_ALTITUDES_M == 26000.0)[0])
    low = WIND_ALTITUDES_M < 26000.0
    for comp in ("east_ms", "north_ms"):
        w = np.asarray(case["winds"][comp])
        got, mirrored = np.asarray(cm["winds"][comp]), np.asarray(mi["winds"][comp])
        assert np.array_equal(got[k:], w[k:]) and np.array_equal(mirrored[k:], w[k:])
        # the model's conditional mean (tested against a Monte Carlo in tests/sim/test_winds.py)
        mean = wind_conditional_mean(w[k], low, case["winds"]["correlation_m"])
        np.testing.assert_array_equal(got[:k], mean)
        np.testing.assert_allclose(mirrored[:k] - mean, -(w[:k] - mean), rtol=1e-12)
        assert not np.allclose(got[:k], w[:k])


@pytest.mark.parametrize("split_m", [0.0, -5.0, 1e6])
def test_a_split_without_nodes_on_both_sides_is_refused(split_m):
    with pytest.raises(InputError, match="split_m"):
        conditional_mean_case(_case(), split_m)


def test_a_case_without_winds_is_refused():
    case = _case()
    del case["winds"]
    with pytest.raises(InputError, match="winds"):
        conditional_mean_case(case, 24000.0)


def test_the_automatic_split_is_the_node_at_or_below_termination():
    assert node_at_or_below(26712.2) == 26000.0
    assert node_at_or_below(24000.0) == 24000.0
    assert node_at_or_below(23999.9) == 22000.0
    assert node_at_or_below(100.0) == 2000.0


def test_calm_low_winds_give_no_floor_and_the_replay_is_exact():
    """With the wind below the split already equal to its conditional mean, the replayed
    flights are the policy's own: delta is exactly 0."""
    env = make_env("configs/env/entry_guidance_range_v1.yaml")
    case = conditional_mean_case(_case(1), 22000.0)
    row = floor_of_case(env, case, "fixed:45", split_m=22000.0)
    assert row["delta_m"] == 0.0 and row["asymmetry_m"] == 0.0 and row["same_termination"]


def test_the_floor_is_the_low_wind_effect_and_nearly_linear():
    """A real low-wind innovation moves the deploy point (by hundreds of metres: the wind
    sigma is 10-25 m/s over 60-120 s of flight) and the reversed innovation moves it back by
    about as much (first order); with the automatic split guidance ends identically."""
    env = make_env("configs/env/entry_guidance_range_v1.yaml")
    row = floor_of_case(env, _case(1), "fixed:45")
    assert row["same_termination"]
    assert row["split_m"] <= row["termination_altitude_m"] - 500.0 < row["split_m"] + 2000.0
    assert 50.0 < row["delta_m"] < 10000.0
    assert row["asymmetry_m"] < 0.25 * row["delta_m"]


def test_the_benchmark_splits_the_floor_by_termination_altitude(capsys):
    """``benchmarks/v1_wind_floor.py`` prints Spearman's rho of |delta| against the
    guidance-termination altitude and |delta| by quartile of it: on rows where |delta| grows
    with that altitude, rho is +1 and the quartile means rise."""
    from benchmarks.v1_wind_floor import print_by_termination_altitude

    rows = [{"delta_m": 500.0 + 10.0 * i, "termination_altitude_m": 24e3 + 50.0 * i}
            for i in range(40)]  # fmt: skip
    print_by_termination_altitude(rows)
    out = capsys.readouterr().out
    assert "Spearman rho +1.000" in out
    means = [float(line.split("|")[3]) for line in out.splitlines()
             if line.startswith("| 2")]  # fmt: skip
    assert len(means) == 4 and means == sorted(means) and means[0] < means[-1]


def test_the_termination_split_survives_fewer_cases_than_quarters(capsys):
    """Two or three cases (``--n-cases`` allows 2) leave a quarter empty: it is skipped,
    not an IndexError after the run."""
    from benchmarks.v1_wind_floor import print_by_termination_altitude

    rows = [{"delta_m": 500.0 + 10.0 * i, "termination_altitude_m": 24e3 + 50.0 * i}
            for i in range(3)]  # fmt: skip
    print_by_termination_altitude(rows)
    body = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| 2")]
    assert 1 <= len(body) < 4
