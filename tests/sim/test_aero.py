"""Aero table interpolation, Sutton-Graves heating and AeroTable validation.

References: linear interpolation written out by hand in each test; the Sutton-Graves formula
q = k sqrt(rho / r_n) V^3 with k = 1.7415e-4 (Sutton & Graves 1971, NASA TR R-376), evaluated
by hand below.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from entry_gym.sim.aero import DEFAULT_REFERENCE_AREA_M2, AeroTable, aero_coefficients
from entry_gym.sim.aero import sutton_graves_heat_rate as sg

MULTI = AeroTable(
    mach=(0.5, 2.0, 5.0, 25.0),
    aoa_deg=(-10.0, -20.0, -16.0, -14.0),
    cl=(0.10, 0.30, 0.26, 0.24),
    cd=(0.90, 1.40, 1.30, 1.20),
)


def test_seed_table2_is_constant():
    tab = AeroTable().as_array()
    for mach in (0.0, 0.3, 1.0, 15.0, 30.0, 45.0):
        aoa, cl, cd = aero_coefficients(mach, tab)
        assert (math.degrees(aoa), cl, cd) == pytest.approx((-15.0, 0.25, 1.25), abs=1e-12)
    assert DEFAULT_REFERENCE_AREA_M2 == pytest.approx(7.548, abs=5e-4)  # pi * 1.55^2


def test_multi_node_linear_interpolation():
    tab = MULTI.as_array()
    # Mach 3.5: halfway between nodes 2 and 5
    aoa, cl, cd = aero_coefficients(3.5, tab)
    assert math.degrees(aoa) == pytest.approx(-18.0, abs=1e-12)
    assert cl == pytest.approx(0.28, abs=1e-12)
    assert cd == pytest.approx(1.35, abs=1e-12)
    # Mach 10: a quarter of the way from 5 to 25
    aoa, cl, cd = aero_coefficients(10.0, tab)
    assert (math.degrees(aoa), cl, cd) == pytest.approx((-15.5, 0.255, 1.275), abs=1e-12)
    # first interval, Mach 1.0 = 1/3 of the way from 0.5 to 2
    aoa, cl, cd = aero_coefficients(1.0, tab)
    assert (math.degrees(aoa), cl, cd) == pytest.approx((-10 - 10 / 3, 0.1 + 0.2 / 3, 1.4 - 1 / 3),
                                                        abs=1e-12)  # fmt: skip
    # exactly on a node
    aoa, cl, cd = aero_coefficients(5.0, tab)
    assert (math.degrees(aoa), cl, cd) == pytest.approx((-16.0, 0.26, 1.30), abs=1e-12)


def test_interpolation_is_clamped_outside_the_table():
    tab = MULTI.as_array()
    below = aero_coefficients(0.1, tab)
    above = aero_coefficients(40.0, tab)
    assert (math.degrees(below[0]), below[1], below[2]) == pytest.approx((-10.0, 0.10, 0.90))
    assert (math.degrees(above[0]), above[1], above[2]) == pytest.approx((-14.0, 0.24, 1.20))


def test_interpolation_matches_numpy_interp():
    tab = MULTI.as_array()
    for mach in np.linspace(0.0, 30.0, 121):
        aoa, cl, cd = aero_coefficients(float(mach), tab)
        assert aoa == pytest.approx(np.interp(mach, tab[0], tab[1]), abs=1e-14)
        assert cl == pytest.approx(np.interp(mach, tab[0], tab[2]), abs=1e-14)
        assert cd == pytest.approx(np.interp(mach, tab[0], tab[3]), abs=1e-14)


def test_single_node_table():
    tab = AeroTable(mach=(5.0,), aoa_deg=(-12.0,), cl=(0.3,), cd=(1.1,)).as_array()
    for mach in (0.0, 5.0, 25.0):
        aoa, cl, cd = aero_coefficients(mach, tab)
        assert (math.degrees(aoa), cl, cd) == pytest.approx((-12.0, 0.3, 1.1))


def test_sutton_graves_hand_value():
    """rho = 1e-4 kg/m^3, V = 7000 m/s, r_n = 3.7 m:
    sqrt(1e-4 / 3.7) = 5.19875e-3; V^3 = 3.43e11; times 1.7415e-4 -> 3.10539e5 W/m^2."""
    assert sg(1e-4, 7000.0, 3.7) == pytest.approx(3.10539e5, rel=1e-5)
    # scaling laws: V^3 and sqrt(rho / r_n)
    assert sg(1e-4, 14000.0, 3.7) / sg(1e-4, 7000.0, 3.7) == pytest.approx(8.0, rel=1e-12)
    assert sg(4e-4, 7000.0, 3.7) / sg(1e-4, 7000.0, 3.7) == pytest.approx(2.0, rel=1e-12)
    assert sg(1e-4, 7000.0, 0.925) / sg(1e-4, 7000.0, 3.7) == pytest.approx(2.0, rel=1e-12)


def test_as_array_converts_degrees():
    arr = MULTI.as_array()
    assert arr.shape == (4, 4)
    assert arr[1, 1] == pytest.approx(math.radians(-20.0))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"mach": (0.0, 30.0), "aoa_deg": (-15.0,), "cl": (0.25, 0.25), "cd": (1.25, 1.25)},
         "same length"),
        ({"mach": (), "aoa_deg": (), "cl": (), "cd": ()}, "same length"),
        ({"mach": (5.0, 5.0), "aoa_deg": (0, 0), "cl": (0, 0), "cd": (1, 1)}, "increase"),
        ({"mach": (9.0, 5.0), "aoa_deg": (0, 0), "cl": (0, 0), "cd": (1, 1)}, "increase"),
        ({"mach": (0.0, 30.0), "aoa_deg": (0, 0), "cl": (float("nan"), 0), "cd": (1, 1)},
         "finite"),
        ({"mach": (0.0, 30.0), "aoa_deg": (0, 0), "cl": (0, 0), "cd": (1.0, 0.0)}, "cd"),
        ({"mach": (0.0, 30.0), "aoa_deg": (0, 0), "cl": (0, 0), "cd": (-1.0, 1.0)}, "cd"),
    ],
)  # fmt: skip
def test_aero_table_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        AeroTable(**kwargs)
