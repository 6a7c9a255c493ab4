"""Deboost: impulsive vis-viva calculator, seed Table 1, and the finite burn in the kernel.

References: the Hohmann apogee speed sqrt(2 mu r_p / (r_c (r_c + r_p))) and the conic's
flight-path angle tan(gamma) = e sin(nu) / (1 + e cos(nu)) at r = p / (1 + e cos nu) (both
derived here, not by the code under test); the rocket equation dV = Isp g0 ln(m0 / mf) (seed
4.3) and m(t) = m0 - mdot t for constant mass flow.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from entry_gym.sim import dynamics, earth, integrators, propulsion
from entry_gym.sim.aero import AeroTable
from entry_gym.sim.constants import EARTH_EQUATORIAL_RADIUS_M as RE
from entry_gym.sim.constants import EARTH_MU_M3S2 as MU
from entry_gym.sim.constants import G0_MS2
from entry_gym.sim.mission import Vehicle, run_segment, vehicle_params


def _conic_reference(orbit_alt, perigee_alt, interface_alt=120e3):
    r_c, r_p, r_i = RE + orbit_alt, RE + perigee_alt, RE + interface_alt
    v_c = math.sqrt(MU / r_c)
    v_apogee = math.sqrt(2.0 * MU * r_p / (r_c * (r_c + r_p)))
    e = (r_c - r_p) / (r_c + r_p)
    p = 2.0 * r_c * r_p / (r_c + r_p)
    cos_nu = (p / r_i - 1.0) / e
    nu = -math.acos(cos_nu)  # descending branch, before perigee
    gamma = math.atan2(e * math.sin(nu), 1.0 + e * math.cos(nu))
    return v_c - v_apogee, math.degrees(gamma)


@pytest.mark.parametrize("perigee_km", [110.0, 60.0, 0.0, -150.0, -400.0])
def test_deboost_impulsive_matches_conic(perigee_km):
    dv, fpa = propulsion.deboost_impulsive(400e3, perigee_km * 1e3)
    dv_ref, fpa_ref = _conic_reference(400e3, perigee_km * 1e3)
    assert dv == pytest.approx(dv_ref, rel=1e-10)
    assert fpa == pytest.approx(fpa_ref, abs=1e-9)
    assert dv > 0 and fpa < 0


def test_deboost_impulsive_edge_and_errors():
    dv, fpa = propulsion.deboost_impulsive(400e3, 400e3, interface_altitude_m=400e3)
    assert dv == pytest.approx(0.0, abs=1e-9) and fpa == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(ValueError, match="perigee_altitude_m"):
        propulsion.deboost_impulsive(400e3, 500e3)
    with pytest.raises(ValueError, match="interface_altitude_m"):
        propulsion.deboost_impulsive(400e3, 150e3)  # perigee above the interface


def test_seed_table1_fpa_agrees_delta_v_is_three_times_vis_viva():
    """Seed Table 1: FPAs agree with vis-viva within 0.05 deg (worst 0.029 deg, 400 x 100 km),
    but every delta-V is 2.9-3.3 times the vis-viva value (measured 3.03-3.15)."""
    print("\nperigee [km] | seed dV | vis-viva dV | ratio | seed FPA | vis-viva FPA")
    for hp_km, (dv_seed, fpa_seed) in propulsion.SEED_TABLE1.items():
        dv, fpa = propulsion.deboost_impulsive(400e3, hp_km * 1e3)
        dv_ref, fpa_ref = _conic_reference(400e3, hp_km * 1e3)
        assert dv == pytest.approx(dv_ref, rel=1e-10)
        ratio = dv_seed / dv
        print(f"{hp_km:12.0f} | {dv_seed:7.0f} | {dv:11.2f} | {ratio:5.3f} | {fpa_seed:8.3f} | "
              f"{fpa:12.3f}")  # fmt: skip
        assert abs(fpa - fpa_seed) < 0.05
        assert 2.9 < ratio < 3.3


def test_rocket_equation_helpers():
    m0, isp = 5280.0, 300.0
    mf = propulsion.burn_final_mass_kg(m0, 165.0, isp)
    assert mf == pytest.approx(m0 * math.exp(-165.0 / (isp * 9.80665)), rel=1e-14)
    assert propulsion.rocket_delta_v_ms(m0, mf, isp) == pytest.approx(165.0, rel=1e-12)
    assert propulsion.thrust_n(2.0, 300.0) == pytest.approx(2.0 * 9.80665 * 300.0)


def test_finite_burn_in_kernel_gives_rocket_equation_delta_v():
    """Retro burn in the kernel (RK4, 0.25 s): thrust delta-V = Isp g0 ln(m0/mf) within 0.1 %.

    Gravity is separated from the record: a_thrust = dv/dt (central differences of the recorded
    velocity) minus J2 gravity at the recorded position; its magnitude is integrated with the
    trapezoidal rule. The propellant used must equal mdot * burn time (constant flow).
    """
    veh = Vehicle(mass_kg=5280.0)
    mdot = veh.mass_flow_kgs
    m0 = veh.mass_kg
    mf = propulsion.burn_final_mass_kg(m0, 165.0, veh.isp_s)
    burn_s = (m0 - mf) / mdot
    n = 4 * math.ceil(burn_s)
    h = burn_s / n
    r, v = earth.circular_orbit_state(400e3, math.radians(51.6), 0.0, 0.0)
    y0 = np.zeros(8)
    y0[:3], y0[3:6], y0[6] = r, v, m0
    p = vehicle_params(veh)
    p[dynamics.P_AERO_ON] = 0.0
    p[dynamics.P_THRUST_N] = veh.thrust_n
    p[dynamics.P_MDOT_KGS] = mdot
    seg = run_segment(integrators.METHOD_RK4, 0.0, y0, h, burn_s, 1e-9, np.zeros((0, 2)), p,
                      AeroTable().as_array(), dynamics.nominal_density_perturbation(),
                      np.zeros(integrators.N_PEAKS))  # fmt: skip
    t, y = seg.t, seg.y
    assert t[-1] == pytest.approx(burn_s, abs=1e-9)
    # propellant: linear mass flow
    assert m0 - y[-1, 6] == pytest.approx(mdot * burn_s, rel=1e-12)
    assert np.allclose(y[:, 6], m0 - mdot * t, rtol=1e-12)
    # drop a float-accumulation sliver step (see test_integrators.py::test_no_sliver_final_step)
    keep = np.r_[True, np.diff(t) > 0.5 * h]
    t, y = t[keep], y[keep]
    assert np.allclose(np.diff(t), h, rtol=1e-9)
    # thrust acceleration from the record (interior points), gravity removed
    dvdt = (y[2:, 3:6] - y[:-2, 3:6]) / (t[2:] - t[:-2])[:, None]
    g = np.array([earth.gravity_j2(*row[:3]) for row in y[1:-1]])
    a_t = dvdt - g
    # direction: opposite to the inertial velocity
    vhat = y[1:-1, 3:6] / np.linalg.norm(y[1:-1, 3:6], axis=1)[:, None]
    assert np.all(np.einsum("ij,ij->i", a_t, -vhat) > 0.999999 * np.linalg.norm(a_t, axis=1))
    # magnitude T/m at each interior node, and the integrated delta-V
    assert np.allclose(np.linalg.norm(a_t, axis=1), veh.thrust_n / y[1:-1, 6], rtol=1e-6)
    mag = np.linalg.norm(a_t, axis=1)
    # integrate over the interior and add the two end half-steps with T/m (exact end masses)
    dv_num = np.trapezoid(mag, t[1:-1]) + 0.5 * h * (
        veh.thrust_n / y[0, 6] + mag[0] + mag[-1] + veh.thrust_n / y[-1, 6]
    )
    dv_rocket = veh.isp_s * G0_MS2 * math.log(m0 / y[-1, 6])
    print(f"finite burn: {burn_s:.2f} s, propellant {m0 - y[-1, 6]:.3f} kg, "
          f"thrust dV {dv_num:.5f} m/s vs rocket equation {dv_rocket:.5f} m/s "
        f"({dv_num / dv_rocket - 1:+.1e})")  # fmt: skip
    assert dv_rocket == pytest.approx(165.0, rel=1e-12)
    assert dv_num == pytest.approx(dv_rocket, rel=1e-3)
    # the speed drop is less than 165 m/s only by the gravity/turning effects: sanity bound
    dspeed = np.linalg.norm(y[0, 3:6]) - np.linalg.norm(y[-1, 3:6])
    assert 150.0 < dspeed < 170.0
