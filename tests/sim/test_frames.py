"""Frames (seed 2.6) and the aerodynamic force route (seed 5.2) against the kernel.

Independent references: orthonormality (M M^T = I, det M = +1) of rotation matrices; the local
north/east/up basis built here from cross products; the definition of drag (C_D q S along
-v_rel) and lift (C_L q S perpendicular to v_rel, up at bank 0, to the right for positive bank).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from entry_gym.sim import dynamics, earth, frames
from entry_gym.sim.aero import AeroTable
from entry_gym.sim.mission import EntryState, Vehicle, vehicle_params

RNG_SEED = 20240601


def _angles(rng, n=50):
    return [
        (
            rng.uniform(-math.pi / 2, math.pi / 2),
            rng.uniform(-math.pi, math.pi),
            rng.uniform(-math.pi, math.pi),
        )
        for _ in range(n)
    ]


def _assert_rotation(m):
    assert np.allclose(m @ m.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(m) == pytest.approx(1.0, abs=1e-14)


def test_matrices_are_proper_rotations_and_invert_by_transpose():
    rng = np.random.default_rng(RNG_SEED)
    for a, b, c in _angles(rng):
        beta = rng.uniform(-0.3, 0.3)
        for m in (frames.matrix_ig(a, b), frames.matrix_ga(a, b), frames.matrix_ab(c, beta, a)):
            _assert_rotation(m)
            v = rng.normal(size=3)
            assert np.allclose(m.T @ (m @ v), v, atol=1e-13)


def test_ig_known_case_lat0_lon0():
    """At latitude 0, longitude 0: north = +Z_eci, east = +Y_eci, down = -X_eci."""
    ig = frames.matrix_ig(0.0, 0.0)
    assert np.allclose(ig @ [0, 0, 1], [1, 0, 0], atol=1e-15)  # +Z is north
    assert np.allclose(ig @ [0, 1, 0], [0, 1, 0], atol=1e-15)  # +Y is east
    assert np.allclose(ig @ [-1, 0, 0], [0, 0, 1], atol=1e-15)  # -X is down
    # at the north pole (tau = 90 deg) down is -Z
    assert np.allclose(frames.matrix_ig(math.pi / 2, 0.3) @ [0, 0, -1], [0, 0, 1], atol=1e-15)


def test_ig_matches_seed_product_of_rotations():
    """[IG] equals the seed's product R(90 deg about Y) R_y(-tau) R_z(lambda) of 2.6.1."""
    rng = np.random.default_rng(1)
    for tau, lam, _ in _angles(rng, 10):
        ry90 = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], dtype=float)
        ry = np.array(
            [[math.cos(tau), 0, math.sin(tau)], [0, 1, 0], [-math.sin(tau), 0, math.cos(tau)]]
        )
        rz = np.array(
            [[math.cos(lam), math.sin(lam), 0], [-math.sin(lam), math.cos(lam), 0], [0, 0, 1]]
        )
        assert np.allclose(frames.matrix_ig(tau, lam), ry90 @ ry @ rz, atol=1e-15)


def test_ga_known_case_level_east():
    """gamma = 0, azimuth 90 deg: X_A is east; gamma = 90 deg: X_A is up (-Z_G)."""
    ga = frames.matrix_ga(0.0, math.pi / 2)
    assert np.allclose(ga.T @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    assert np.allclose(ga.T @ [0, 1, 0], [-1, 0, 0], atol=1e-15)  # right of east-bound = south
    assert np.allclose(frames.matrix_ga(math.pi / 2, 0.0).T @ [1, 0, 0], [0, 0, -1], atol=1e-15)


def _local_basis(r):
    up = r / np.linalg.norm(r)
    east = np.cross([0.0, 0.0, 1.0], up)
    east /= np.linalg.norm(east)
    north = np.cross(up, east)
    return north, east, up


def test_fpa_heading_recovered():
    """A velocity built from the cross-product N/E/U basis gives back its FPA and heading."""
    rng = np.random.default_rng(7)
    for _ in range(100):
        r = rng.normal(size=3)
        r *= (6.5e6 + rng.uniform(0, 5e5)) / np.linalg.norm(r)
        n, e, u = _local_basis(r)
        g, psi = rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi)
        v = 7000.0 * (math.cos(g) * (math.cos(psi) * n + math.sin(psi) * e) + math.sin(g) * u)
        g2, psi2 = frames.fpa_heading_rad(r, v)
        assert g2 == pytest.approx(g, abs=1e-12)
        assert abs(math.remainder(psi2 - psi, 2 * math.pi)) < 1e-10
        assert np.allclose(frames.velocity_from_angles_eci(r, 7000.0, g, psi), v, atol=1e-8)


def _random_case(rng):
    lat, lon = rng.uniform(-1.3, 1.3), rng.uniform(-math.pi, math.pi)
    r = np.array(earth.ecef_from_geodetic(lat, lon, rng.uniform(20e3, 120e3)))
    g, psi = math.radians(rng.uniform(-30, 10)), rng.uniform(-math.pi, math.pi)
    v = frames.velocity_from_angles_eci(r, rng.uniform(300, 7800), g, psi)
    return r, v


def _lift_drag(r, v, force):
    """Split a force into drag (along -v) and lift; components of lift on up and right."""
    u = v / np.linalg.norm(v)
    up = r / np.linalg.norm(r)
    n = up - (up @ u) * u
    n /= np.linalg.norm(n)
    right = np.cross(u, n)  # forward x up = right
    drag = -(force @ u)
    lift = force - (force @ u) * u
    return drag, lift, lift @ n, lift @ right


def test_body_route_gives_drag_and_lift_with_bank_convention():
    """C_A/C_N through [AB][GA][IG]: D = C_D q S along -v, |L| = C_L q S, L up at bank 0,
    positive bank rotates L right, for random bank in [-180, 180] and aoa in [-30, 30] deg."""
    rng = np.random.default_rng(RNG_SEED)
    cl, cd, q, s = 0.25, 1.25, 3.0e3, 7.5
    for _ in range(200):
        r, v = _random_case(rng)
        bank = math.radians(rng.uniform(-180, 180))
        aoa = math.radians(rng.uniform(-30, 30))
        f = frames.aero_force_eci_body_route(r, v, cl, cd, aoa, bank, q, s)
        drag, lift, l_up, l_right = _lift_drag(r, v, f)
        assert drag == pytest.approx(cd * q * s, rel=1e-12)
        assert np.linalg.norm(lift) == pytest.approx(cl * q * s, rel=1e-12)
        assert l_up == pytest.approx(cl * q * s * math.cos(bank), abs=1e-10 * cl * q * s)
        assert l_right == pytest.approx(cl * q * s * math.sin(bank), abs=1e-10 * cl * q * s)
    # explicit sign cases: bank 0 -> lift up; bank +90 -> lift right
    r, v = _random_case(rng)
    _, _, up0, right0 = _lift_drag(r, v, frames.aero_force_eci_body_route(r, v, cl, cd, -0.26, 0.0,
                                                                          q, s))  # fmt: skip
    assert up0 > 0.999 * cl * q * s and abs(right0) < 1e-9 * q * s
    _, _, up90, right90 = _lift_drag(
        r, v, frames.aero_force_eci_body_route(r, v, cl, cd, -0.26, math.pi / 2, q, s)
    )
    assert right90 > 0.999 * cl * q * s and abs(up90) < 1e-9 * q * s


def _seed_axial_normal(cl, cd, aoa):
    """Seed 5.2 as printed: C_N = C_L cos a + C_D sin a, C_A = C_D cos a + C_L sin a."""
    return cd * math.cos(aoa) + cl * math.sin(aoa), cl * math.cos(aoa) + cd * math.sin(aoa)


def test_seed_axial_formula_fails_at_trim_aoa():
    """With the seed's C_A at its trim aoa -15 deg the force is not (D, L): drag is off by -10 %
    and |lift| by -13.4 % (both > 1 %), whereas the rotation gives them to 1e-12."""
    rng = np.random.default_rng(5)
    cl, cd, q, s = 0.25, 1.25, 1.0e3, 7.5
    r, v = _random_case(rng)
    aoa = math.radians(-15.0)
    f = frames.aero_force_eci_body_route(
        r, v, cl, cd, aoa, 0.4, q, s, axial_normal=_seed_axial_normal
    )
    drag, lift, _, _ = _lift_drag(r, v, f)
    drag_err = drag / (cd * q * s) - 1.0
    lift_err = np.linalg.norm(lift) / (cl * q * s) - 1.0
    print(
        f"seed C_A formula at aoa=-15 deg: drag error {drag_err:+.4f}, lift error {lift_err:+.4f}"
    )
    assert abs(drag_err) > 0.01 and abs(lift_err) > 0.01
    # the analytic value of the drag error: seed C_A - true C_A = 2 C_L sin(a), projected
    expected = (2 * cl * math.sin(aoa) * math.cos(aoa)) / cd
    assert drag_err == pytest.approx(expected, rel=1e-9)


def test_kernel_aero_acceleration_equals_body_route():
    """dynamics.rhs minus J2 gravity, times mass, = the body-axis route force to 1e-9 rel."""
    rng = np.random.default_rng(99)
    tab = AeroTable().as_array()
    dpert = dynamics.nominal_density_perturbation()
    vehicle = Vehicle()
    for _ in range(50):
        bank = math.radians(rng.uniform(-180, 180))
        state = EntryState.from_interface(
            altitude_m=rng.uniform(20e3, 110e3),
            speed_ms=rng.uniform(500, 7800),
            fpa_deg=rng.uniform(-20, 5),
            heading_deg=rng.uniform(-180, 180),
            latitude_deg=rng.uniform(-80, 80),
            longitude_deg=rng.uniform(-180, 180),
            time_s=rng.uniform(0, 5000),
        )
        y = state.as_array(vehicle.mass_kg)
        p = vehicle_params(vehicle)
        p[dynamics.P_BANK_CMD_RAD] = bank
        p[dynamics.P_BANK_RATE_RADS] = 0.0
        dydt = np.zeros(8)
        dynamics.rhs(state.time_s, y, dydt, p, tab, dpert)
        a_aero = dydt[3:6] - np.array(earth.gravity_j2(*y[:3]))
        _, rho, vr, _, aoa, cl, cd, vrx, vry, vrz = dynamics.air_data(y, p, tab, dpert)
        v_rel = earth.velocity_relative_eci(y[:3], y[3:6])
        assert np.allclose(v_rel, (vrx, vry, vrz), rtol=1e-14, atol=1e-9)
        q = 0.5 * rho * vr * vr
        f = frames.aero_force_eci_body_route(
            y[:3], v_rel, cl, cd, aoa, bank, q, vehicle.reference_area_m2
        )
        assert np.linalg.norm(a_aero * y[6] - f) < 1e-9 * np.linalg.norm(f)


def test_trajectory_columns_angles_match_the_frame_matrices():
    """The compiled output columns (flight-path angle, heading) equal the [IG] route."""
    from entry_gym.sim import simulate_entry
    from entry_gym.sim.earth import velocity_relative_eci

    x0 = EntryState.from_interface(120e3, 7500.0, -3.0, 60.0, latitude_deg=20.0, longitude_deg=5.0)
    tr = simulate_entry(x0, bank_deg=30.0)
    cols = tr.columns()
    for i in range(0, len(tr), 97):
        r, v = tr.states[i, :3], tr.states[i, 3:6]
        fpa, hdg = frames.fpa_heading_rad(r, velocity_relative_eci(r, v))
        assert cols["fpa_relative"][1][i] == pytest.approx(math.degrees(fpa), abs=1e-9)
        assert cols["heading_relative"][1][i] == pytest.approx(math.degrees(hdg), abs=1e-9)
        fpa_i, hdg_i = frames.fpa_heading_rad(r, v)
        assert cols["fpa_inertial"][1][i] == pytest.approx(math.degrees(fpa_i), abs=1e-9)
