"""Tests of :mod:`entry_gym.sim.atmosphere` against the U.S. Standard Atmosphere 1976 tables.

Reference values are the standard's own printed numbers: *U.S. Standard Atmosphere, 1976*,
NOAA/NASA/USAF, NOAA-S/T 76-1562, Part 4, Table I (geometric-altitude pages 50-73: temperature
T [K], pressure P [mb, converted here to Pa], density rho [kg/m^3]). Each row gives the
printed page. Every value was cross-checked against at least one independent public
transcription of the tables (poliastro's COESA76 test data; a transcribed Table I row set with
page numbers; an 80-101 km Table I excerpt at 0.5 km; published USSA76 density / pressure node
lists for 86-1000 km; the USSA76 density list in Curtis, *Orbital Mechanics for Engineering
Students*, reproduced in several public repositories). Known disagreements between sources,
resolved as follows:

* 100 km density: Curtis' list has 5.606e-7; the standard (and four other transcriptions) print
  5.604E-07, used here (the two differ by 0.04 %, inside the 0.1 % tolerance anyway).
* 15 km pressure: the standard prints 1.2111E+04 Pa; recomputations print 1.2112E+04 (exact
  value 12111.8 Pa). The printed table often sits one unit low in the 5th figure (e.g. 11 km
  2.2699E+04 vs 22700.0 computed), immaterial at 0.1 %.
* 80-86 km temperatures: transcriptions of Table I print the molecular-scale temperature there
  (e.g. 188.893 K at 85 km) although the standard defines T = T_M M/M0; :func:`us76` returns
  T_M M/M0 (Table 8), at most 0.042 % lower. The test rows avoid 80.5-85.5 km.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from entry_gym.sim.atmosphere import Atmosphere, density_and_sound_speed, us76

MB = 100.0  # [Pa/mb]

#: (geometric altitude [m], T [K], P [Pa], rho [kg/m^3], Table I page) as printed.
TABLE_I = [
    (0.0, 288.150, 1.01325e3 * MB, 1.2250e0, 53),  # layer 0 (H 0-11 km')
    (5000.0, 255.676, 5.4048e2 * MB, 7.3643e-1, 55),
    (10000.0, 223.252, 2.6499e2 * MB, 4.1351e-1, 57),
    (11000.0, 216.774, 2.2699e2 * MB, 3.6480e-1, 59),  # H = 10.98 km', still layer 0
    (15000.0, 216.650, 1.2111e2 * MB, 1.9476e-1, 59),  # layer 1 (11-20 km')
    (20000.0, 216.650, 5.5293e1 * MB, 8.8910e-2, 61),
    (25000.0, 221.552, 2.5492e1 * MB, 4.0084e-2, 61),  # layer 2 (20-32 km')
    (32000.0, 228.490, 8.8906e0 * MB, 1.3555e-2, 63),
    (40000.0, 250.350, 2.8714e0 * MB, 3.9957e-3, 65),  # layer 3 (32-47 km')
    (50000.0, 270.650, 7.9779e-1 * MB, 1.0269e-3, 65),  # layer 4 (47-51 km')
    (60000.0, 247.021, 2.1958e-1 * MB, 3.0968e-4, 67),  # layer 5 (51-71 km')
    (70000.0, 219.585, 5.2209e-2 * MB, 8.2829e-5, 67),
    (77000.0, 204.493, 1.7286e-2 * MB, 2.9448e-5, 67),  # layer 6 (71-84.852 km')
    (80000.0, 198.639, 1.0524e-2 * MB, 1.8458e-5, 67),
    (86000.0, 186.87, 3.7338e-3 * MB, 6.958e-6, 68),  # 86-91 km isothermal
    (90000.0, 186.87, 1.8359e-3 * MB, 3.416e-6, 68),
    (92000.0, 186.96, 1.2887e-3 * MB, 2.393e-6, 68),  # 91-110 km elliptical
    (100000.0, 195.08, 3.2011e-4 * MB, 5.604e-7, 68),
    (110000.0, 240.00, 7.1042e-5 * MB, 9.708e-8, 68),  # 110-120 km linear
    (120000.0, 360.00, 2.5382e-5 * MB, 2.222e-8, 68),  # 120-1000 km exponential
    (150000.0, 634.39, 4.5422e-6 * MB, 2.076e-9, 69),
    (200000.0, 854.56, 8.4736e-7 * MB, 2.541e-10, 69),
    (230000.0, 915.78, 3.9276e-7 * MB, 1.029e-10, 70),
    (300000.0, 976.01, 8.7704e-8 * MB, 1.916e-11, 70),
    (400000.0, 995.83, 1.4518e-8 * MB, 2.803e-12, 71),
    (500000.0, 999.24, 3.0236e-9 * MB, 5.215e-13, 72),
    (600000.0, 999.85, 8.2130e-10 * MB, 1.137e-13, 72),
    (700000.0, 999.97, 3.1908e-10 * MB, 3.070e-14, 72),
    (800000.0, 999.99, 1.7036e-10 * MB, 1.136e-14, 72),
    (900000.0, 1000.00, 1.0873e-10 * MB, 5.759e-15, 73),
    (1000000.0, 1000.00, 7.5138e-11 * MB, 3.561e-15, 73),
]

REL_TOL = 1.0e-3  # 0.1 %


@pytest.mark.parametrize(("z", "t_ref", "p_ref", "rho_ref", "page"), TABLE_I)
def test_us76_matches_table_i(z, t_ref, p_ref, rho_ref, page):
    atm = us76(z)
    assert isinstance(atm, Atmosphere)
    assert atm.temperature_k == pytest.approx(t_ref, rel=REL_TOL), f"T, page {page}"
    assert atm.pressure_pa == pytest.approx(p_ref, rel=REL_TOL), f"P, page {page}"
    assert atm.density_kgm3 == pytest.approx(rho_ref, rel=REL_TOL), f"rho, page {page}"


def test_table_rows_cover_every_region():
    """At least one row per lower layer (by geopotential altitude) and per upper segment."""
    r0 = 6356766.0
    h = [r0 * z / (r0 + z) for z, *_ in TABLE_I if z < 86000.0]
    bases = [0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0, 84852.05]
    for lo, hi in zip(bases[:-1], bases[1:], strict=True):
        assert any(lo <= x < hi for x in h), (lo, hi)
    zu = [z for z, *_ in TABLE_I if z >= 86000.0]
    for lo, hi in ((86e3, 91e3), (91e3, 110e3), (110e3, 120e3), (120e3, 1000e3)):
        assert any(lo <= z <= hi for z in zu), (lo, hi)
    assert len(TABLE_I) >= 14


def test_speed_of_sound_table_iii():
    """Speed of sound below 86 km (Table III, printed 5 figures) and the documented choice above."""
    for z, cs in ((500.0, 338.37), (10000.0, 299.53), (50000.0, 329.80), (85000.0, 275.52)):
        assert us76(z).speed_of_sound_ms == pytest.approx(cs, rel=2e-5)
    atm = us76(300000.0)
    assert atm.speed_of_sound_ms == pytest.approx(math.sqrt(1.4 * 287.053 * atm.temperature_k))


def test_scalar_in_scalar_out_and_vectorised_equals_scalar():
    z = np.concatenate([np.linspace(-5000.0, 1.0e6, 701), [86000.0, 150000.0, 500000.0]])
    vec = us76(z)
    assert all(isinstance(v, np.ndarray) and v.shape == z.shape for v in vec)
    one = us76(12345.0)
    assert all(isinstance(v, float) for v in one)
    for i in range(0, z.size, 37):
        s = us76(float(z[i]))
        for a, b in zip(s, vec, strict=True):
            assert a == pytest.approx(b[i], rel=1e-14)
    grid = us76(z.reshape(8, -1)[:, :3])
    assert grid.density_kgm3.shape == (8, 3)


def test_density_and_pressure_decrease_monotonically():
    z = np.linspace(-5000.0, 1.0e6, 40001)
    atm = us76(z)
    assert np.all(np.diff(atm.density_kgm3) < 0.0)
    assert np.all(np.diff(atm.pressure_pa) < 0.0)
    assert np.all(np.isfinite(atm.temperature_k)) and np.all(atm.speed_of_sound_ms > 0.0)


def test_continuity_at_86_km():
    below, above = us76(86000.0), us76(86000.0 + 1e-3)
    assert above.density_kgm3 == pytest.approx(below.density_kgm3, rel=2e-4)
    assert above.pressure_pa == pytest.approx(below.pressure_pa, rel=2e-4)
    assert above.temperature_k == pytest.approx(below.temperature_k, rel=1e-6)


def test_kernel_agrees_with_us76():
    boundaries_km = [-5, 0, 11.019, 20.063, 32.162, 47.350, 51.413, 71.802, 80, 86]
    boundaries_km += [91, 95, 97, 100, 110, 115, 120, 150, 500, 1000]
    b = np.array(boundaries_km) * 1000.0
    z = np.concatenate(
        [
            np.linspace(-5000.0, 1.0e6, 2401),
            np.random.default_rng(1).uniform(-5000.0, 1.0e6, 400),
            b,
            np.clip(b - 0.5, -5000.0, None),
            np.clip(b + 0.5, None, 1.0e6),
        ]
    )
    ref = us76(z)
    got = np.array([density_and_sound_speed(float(x)) for x in z])
    assert got.shape == (z.size, 2)
    np.testing.assert_allclose(got[:, 0], ref.density_kgm3, rtol=1e-5, atol=0.0)
    np.testing.assert_allclose(got[:, 1], ref.speed_of_sound_ms, rtol=1e-5, atol=0.0)
    out = density_and_sound_speed(42000.0)
    assert isinstance(out, tuple) and len(out) == 2 and all(isinstance(v, float) for v in out)


def test_kernel_outside_standard_range():
    rho_lo, a_lo = density_and_sound_speed(-5000.0)
    assert density_and_sound_speed(-20000.0) == (rho_lo, a_lo)
    assert density_and_sound_speed(-1.0e300) == (rho_lo, a_lo)
    rho_top, a_top = density_and_sound_speed(1.0e6)
    z = np.array([1.0e6 + 1.0, 1.2e6, 2.0e6, 1.0e8, 1.0e300])
    vals = [density_and_sound_speed(float(x)) for x in z]
    rhos = np.array([v[0] for v in vals])
    assert rhos[0] == pytest.approx(rho_top, rel=1e-6)
    assert np.all(np.diff(rhos[:3]) < 0.0) and np.all(rhos >= 0.0)
    assert all(v[1] == a_top for v in vals)
    for x in (-1e300, -6000.0, 0.0, 86000.0, 1e6, 3e6, 1e300):
        assert not any(math.isnan(v) for v in density_and_sound_speed(x))


@pytest.mark.parametrize(
    "bad", [float("nan"), float("inf"), -float("inf"), -5000.1, 1.0e6 + 0.1, 2.0e6]
)
def test_us76_rejects_bad_altitude(bad):
    with pytest.raises(ValueError, match="altitude_m") as err:
        us76(bad)
    msg = str(err.value)
    assert "-5000" in msg and "1000000" in msg and repr(float(bad)) in msg


def test_us76_rejects_bad_altitude_in_array():
    with pytest.raises(ValueError, match=r"altitude_m.*\[-5000, 1000000\] m.*nan"):
        us76(np.array([0.0, 1000.0, np.nan]))
    us76(np.array([-5000.0, 1.0e6]))  # the limits themselves are accepted
