"""Earth model: J2 gravity (energy, secular rates), geodetic conversions, the seed's formulas.

Independent references: the J2 energy integral v^2/2 - U (a conservation law of the conservative
J2 field, U written in closed form by ``gravity_potential_j2``), Vallado's first-order secular
rates of RAAN and argument of perigee (Vallado, *Fundamentals of Astrodynamics*, eq. 9-41), the
ellipsoid's own forward formula ``ecef_from_geodetic`` for the round trips, and the geometry of
the WGS-84-like ellipsoid (Re, Rp) for the known points.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from entry_gym.sim import dynamics, earth, integrators
from entry_gym.sim.aero import AeroTable
from entry_gym.sim.constants import (
    EARTH_EQUATORIAL_RADIUS_M as RE,
)
from entry_gym.sim.constants import (
    EARTH_MU_M3S2 as MU,
)
from entry_gym.sim.constants import (
    EARTH_POLAR_RADIUS_M as RP,
)
from entry_gym.sim.mission import Vehicle, run_segment, vehicle_params

NO_EVENTS = np.zeros((0, 2))


def _vacuum(method: str, y0: np.ndarray, h: float, t_end: float, rtol: float = 1e-9):
    p = vehicle_params(Vehicle())
    p[dynamics.P_AERO_ON] = 0.0
    return run_segment(
        integrators.METHOD_NAMES[method],
        0.0,
        y0,
        h,
        t_end,
        rtol,
        NO_EVENTS,
        p,
        AeroTable().as_array(),
        dynamics.nominal_density_perturbation(),
        np.zeros(integrators.N_PEAKS),
    )


def _energy(y: np.ndarray) -> float:
    return 0.5 * float(y[3:6] @ y[3:6]) - earth.gravity_potential_j2(y[0], y[1], y[2])


def _max_energy_drift(seg) -> float:
    e0 = _energy(seg.y[0])
    return max(abs(_energy(y) - e0) for y in seg.y) / abs(e0)


@pytest.fixture(scope="module")
def orbit400():
    r, v = earth.circular_orbit_state(400e3, math.radians(51.6), 0.3, 0.2)
    y0 = np.zeros(8)
    y0[:3], y0[3:6], y0[6] = r, v, 5000.0
    period = 2.0 * math.pi * math.sqrt(float(np.linalg.norm(r)) ** 3 / MU)
    return y0, period


def test_gravity_is_gradient_of_potential():
    """gravity_j2 = grad U (central differences, 1 m), so energy conservation is meaningful."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        r = rng.normal(size=3)
        r *= (RE + rng.uniform(100e3, 2000e3)) / np.linalg.norm(r)
        g = np.array(earth.gravity_j2(*r))
        grad = np.empty(3)
        for k in range(3):
            d = np.zeros(3)
            d[k] = 1.0
            grad[k] = (
                earth.gravity_potential_j2(*(r + d)) - earth.gravity_potential_j2(*(r - d))
            ) / 2.0
        assert np.linalg.norm(g - grad) < 1e-7 * np.linalg.norm(g)


def test_energy_conserved_rk4_10_orbits(orbit400):
    """RK4 at 10 s over 10 orbits: relative energy drift < 1e-9 (measured 3.3e-10).

    The bound is justified by the method's order: at 30 s the drift is 7.9e-8, a factor 243 =
    3^5 larger (local error h^5), so the 10 s drift is truncation error, not a modelling leak;
    a wrong J2 term in either gravity or potential would give ~1e-6 at any step.
    """
    y0, period = orbit400
    d10 = _max_energy_drift(_vacuum("rk4", y0, 10.0, 10 * period))
    d30 = _max_energy_drift(_vacuum("rk4", y0, 30.0, 10 * period))
    print(f"RK4 energy drift over 10 orbits: h=10 s {d10:.3e}, h=30 s {d30:.3e}")
    assert d10 < 1e-9
    assert 50.0 < d30 / d10 < 400.0  # between h^4 (81) and h^5 (243) scaling


def test_energy_conserved_dp54_10_orbits(orbit400):
    """DP54 rtol 1e-12 over 10 orbits: relative energy drift < 1e-9 (measured 5.7e-11)."""
    y0, period = orbit400
    d = _max_energy_drift(_vacuum("dp54", y0, 10.0, 10 * period, rtol=1e-12))
    print(f"DP54 rtol=1e-12 energy drift over 10 orbits: {d:.3e}")
    assert d < 1e-9


def _rot3(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot1(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def test_j2_secular_rates_match_vallado():
    """RAAN and argument-of-perigee drift of a 51.6 deg, e = 0.02, 400 km-perigee orbit.

    15 orbits with RK4 at 10 s; osculating elements are averaged over each revolution
    (argument of latitude advancing 2 pi), which removes the short-period J2 terms (amplitude
    ~ J2 (Re/a)^2 / e ~ 0.05 rad in omega, as large as its 15-orbit drift), then a straight
    line is fitted. The Vallado rates are evaluated at the mean a, e, i. Measured agreement:
    0.08 % (RAAN) and 0.11 % (omega); tolerance 1 %.
    """
    e, inc, raan0, w0 = 0.02, math.radians(51.6), 0.4, math.radians(30.0)
    rp = RE + 400e3
    a = rp / (1.0 - e)
    vp = math.sqrt(MU * (1.0 + e) / rp)
    q = _rot3(raan0) @ _rot1(inc) @ _rot3(w0)
    y0 = np.zeros(8)
    y0[:3], y0[3:6], y0[6] = q @ [rp, 0.0, 0.0], q @ [0.0, vp, 0.0], 5000.0
    period = 2.0 * math.pi * math.sqrt(a**3 / MU)
    seg = _vacuum("rk4", y0, 10.0, 15 * period)
    t = seg.t
    els = [earth.orbital_elements(y[:3], y[3:6]) for y in seg.y]

    def col(key):
        return np.array([x[key] for x in els])

    raan = np.unwrap(col("raan_rad"))
    argp = np.unwrap(col("arg_perigee_rad"))
    u = np.unwrap(col("arg_latitude_rad"))
    rev = np.floor((u - u[0]) / (2.0 * math.pi)).astype(int)
    assert rev.max() >= 14

    def rev_means(x):
        tm, xm = [], []
        for j in range(rev.max()):
            m = rev == j
            span = t[m][-1] - t[m][0]
            tm.append(np.trapezoid(t[m], t[m]) / span)
            xm.append(np.trapezoid(x[m], t[m]) / span)
        return np.array(tm), np.array(xm)

    tm, raan_m = rev_means(raan)
    _, argp_m = rev_means(argp)
    a_m = rev_means(col("semi_major_axis_m"))[1].mean()
    e_m = rev_means(col("eccentricity"))[1].mean()
    i_m = rev_means(col("inclination_rad"))[1].mean()
    draan_ref, dargp_ref = earth.j2_secular_rates(a_m, e_m, i_m)
    draan = np.polyfit(tm, raan_m, 1)[0]
    dargp = np.polyfit(tm, argp_m, 1)[0]
    print(
        f"RAAN rate {math.degrees(draan) * 86400:.5f} deg/day vs Vallado "
        f"{math.degrees(draan_ref) * 86400:.5f} ({draan / draan_ref - 1:+.2e}); "
        f"omega rate {math.degrees(dargp) * 86400:.5f} vs {math.degrees(dargp_ref) * 86400:.5f} "
        f"({dargp / dargp_ref - 1:+.2e})"
    )
    # sanity: the textbook ISS-like value is about -5 deg/day
    assert -5.5 < math.degrees(draan_ref) * 86400 < -4.5
    assert draan == pytest.approx(draan_ref, rel=0.01)
    assert dargp == pytest.approx(dargp_ref, rel=0.01)


# ------------------------------------------------------------------------------ geodetic


@pytest.fixture(scope="module")
def random_geodetic():
    rng = np.random.default_rng(11)
    n = 1000
    lat = np.arcsin(rng.uniform(-1.0, 1.0, n))
    lon = rng.uniform(-math.pi, math.pi, n)
    h = rng.uniform(-5e3, 2000e3, n)
    return lat, lon, h


def test_geodetic_round_trip(random_geodetic):
    """geodetic -> ECEF -> geodetic to 1e-12 rad and 1e-6 m, and ECEF -> geodetic -> ECEF."""
    for lat, lon, h in zip(*random_geodetic, strict=True):
        x = earth.ecef_from_geodetic(lat, lon, h)
        lat2, lon2, h2 = earth.geodetic_from_ecef(*x)
        assert abs(lat2 - lat) < 1e-12
        assert abs(math.remainder(lon2 - lon, 2 * math.pi)) * math.cos(lat) < 1e-12
        assert abs(h2 - h) < 1e-6
        x2 = earth.ecef_from_geodetic(lat2, lon2, h2)
        assert np.linalg.norm(np.subtract(x2, x)) < 1e-6


def test_bowring_altitude_matches_closed_form(random_geodetic):
    """altitude_m (Bowring, one iteration) = Heikkinen's height to 1 cm (measured 3e-9 m)."""
    worst = 0.0
    for lat, lon, h in zip(*random_geodetic, strict=True):
        x = earth.ecef_from_geodetic(lat, lon, h)
        worst = max(worst, abs(earth.altitude_m(*x) - earth.geodetic_from_ecef(*x)[2]))
    print(f"max |Bowring - closed form| = {worst:.2e} m")
    assert worst < 0.01


def test_geodetic_known_points():
    """Equator h=0 is at x = Re; the pole is at z = Rp; the heights come back as set."""
    assert np.allclose(earth.ecef_from_geodetic(0.0, 0.0, 0.0), (RE, 0.0, 0.0), atol=1e-6)
    assert np.allclose(earth.ecef_from_geodetic(0.0, math.pi / 2, 1000.0), (0, RE + 1000, 0),
                       atol=1e-6)  # fmt: skip
    assert np.allclose(earth.ecef_from_geodetic(math.pi / 2, 0.0, 0.0), (0.0, 0.0, RP), atol=1e-6)
    lat, _, h = earth.geodetic_from_ecef(0.0, 0.0, -(RP + 400e3))
    assert lat == pytest.approx(-math.pi / 2) and h == pytest.approx(400e3, abs=1e-6)
    lat, lon, h = earth.geodetic_from_ecef(RE + 120e3, 0.0, 0.0)
    assert (lat, lon) == (0.0, 0.0) and h == pytest.approx(120e3, abs=1e-6)
    assert earth.altitude_m(0.0, 0.0, RP + 50.0) == pytest.approx(50.0, abs=1e-6)
    assert earth.altitude_m(0.0, RE - 20.0, 0.0) == pytest.approx(-20.0, abs=1e-6)


def test_seed_geodetic_formula_exact_on_surface_only():
    """Seed 3.2's ``tan(mu) = k tan(tau)`` holds on the ellipsoid, not above it.

    On the surface the geodetic latitude of a point from the exact conversion equals the seed
    formula applied to its geocentric latitude (< 1e-12 rad); at 400 km and 45 deg geodetic the
    seed formula overshoots by 0.0114 deg (> 0.005 deg) -- the 'formula vs physics' note of the
    seed: the relation describes the surface normal, not the normal through an elevated point.
    """
    for lat_deg in (-80.0, -45.0, 10.0, 45.0, 70.0):
        x = np.array(earth.ecef_from_geodetic(math.radians(lat_deg), 0.7, 0.0))
        tau = earth.geocentric_latitude_rad(x)
        assert earth.geodetic_latitude_seed_surface(tau) == pytest.approx(
            math.radians(lat_deg), abs=1e-12
        )
    x = np.array(earth.ecef_from_geodetic(math.radians(45.0), 0.7, 400e3))
    tau = earth.geocentric_latitude_rad(x)
    err_deg = math.degrees(earth.geodetic_latitude_seed_surface(tau)) - 45.0
    print(f"seed geodetic latitude error at 400 km, 45 deg: {err_deg:.4f} deg")
    assert err_deg > 0.005
    assert err_deg < 0.02  # and it lies between geocentric and seed value (< tau-mu ~ 0.19 deg)


def test_seed_radial_height_differs_by_metres():
    """The seed's radial height R - R_tau differs from the ellipsoidal height by 1-10 m.

    Measured worst over 0-1000 km: 4.7 m (near 45 deg latitude); zero on the equator and poles.
    """
    worst = 0.0
    for lat_deg in np.linspace(-89.0, 89.0, 37):
        for h in (0.0, 120e3, 400e3, 1000e3):
            x = np.array(earth.ecef_from_geodetic(math.radians(lat_deg), 0.3, h))
            worst = max(worst, abs(earth.seed_radial_height_m(x) - h))
    x = np.array(earth.ecef_from_geodetic(0.0, 0.3, 400e3))
    assert earth.seed_radial_height_m(x) == pytest.approx(400e3, abs=1e-6)
    print(f"seed radial height error, worst 0-1000 km: {worst:.2f} m")
    assert 1.0 < worst < 10.0


def test_eci_ecef_rotation_round_trip_and_rate():
    """ECI -> Earth-fixed -> ECI is the identity; a point fixed on the Earth moves in ECI at
    omega x r (the seed's constant rotation, 7.2921159e-5 rad/s)."""
    r = np.array([4.0e6, 3.0e6, 2.0e6])
    for t in (0.0, 1234.5, 86164.1):
        back = earth.ecef_to_eci(earth.eci_to_ecef(r, t), t)
        assert np.allclose(back, r, atol=1e-6)
    p_fixed = np.array([6.4e6, 0.0, 1.0e6])
    dt = 1e-3
    v_num = (earth.ecef_to_eci(p_fixed, 100.0 + dt) - earth.ecef_to_eci(p_fixed, 100.0 - dt)) / (
        2 * dt
    )
    r_eci = earth.ecef_to_eci(p_fixed, 100.0)
    omega = np.array([0.0, 0.0, 7.2921159e-5])
    assert np.allclose(v_num, np.cross(omega, r_eci), rtol=1e-7, atol=1e-9)
    # at t = 0 the frames coincide
    assert np.allclose(earth.eci_to_ecef(r, 0.0), r)
