"""Deboost propulsion (seed ch. 4): thrust, the rocket equation, impulsive vis-viva deboost.

Thrust T = mdot g0 Isp (seed 4.1) acts along the retrograde (minus inertial velocity)
direction; mass falls at mdot; a burn that must give delta-V ends when
m_f = m_0 exp(-dV / (Isp g0)) (seed 4.3).

The impulsive calculator answers the seed's Table 1 question: the tangential retro delta-V that
turns a circular orbit of radius r_c into an ellipse with perigee radius r_p, and the inertial
flight-path angle where that ellipse crosses the entry-interface radius. Radii are measured from
a spherical Earth of radius Re (equatorial), as the seed's "perigee altitude" implies.

Seed Table 1 disagrees with vis-viva: it lists 275 m/s for the 400 x 100 km orbit and 356 m/s
for 400 x 0 km, where vis-viva gives 87 and 117 m/s (a factor of 3.0-3.2 on every row); its
flight-path angles (-0.62 to -3.4 deg) agree with vis-viva within 0.03 deg. Its own chapter 6
mission (165 m/s from 400 km, an interface near -2.5 deg) is consistent with vis-viva, not with
Table 1.
tests/sim/test_propulsion.py tabulates the comparison.
"""

from __future__ import annotations

import math

from entry_gym.sim.constants import EARTH_EQUATORIAL_RADIUS_M, EARTH_MU_M3S2, G0_MS2


def thrust_n(mass_flow_kgs: float, isp_s: float) -> float:
    """Thrust [N] = mdot [kg/s] * g0 * Isp [s] (seed 4.1)."""
    return mass_flow_kgs * G0_MS2 * isp_s


def rocket_delta_v_ms(mass_initial_kg: float, mass_final_kg: float, isp_s: float) -> float:
    """Ideal delta-V [m/s] = Isp g0 ln(m0 / mf) (seed 4.3)."""
    return isp_s * G0_MS2 * math.log(mass_initial_kg / mass_final_kg)


def burn_final_mass_kg(mass_initial_kg: float, delta_v_ms: float, isp_s: float) -> float:
    """Mass [kg] after a burn of ideal delta-V [m/s] (inverse rocket equation)."""
    return mass_initial_kg * math.exp(-delta_v_ms / (isp_s * G0_MS2))


def deboost_impulsive(
    orbit_altitude_m: float,
    perigee_altitude_m: float,
    interface_altitude_m: float = 120e3,
    mu_m3s2: float = EARTH_MU_M3S2,
    reference_radius_m: float = EARTH_EQUATORIAL_RADIUS_M,
) -> tuple[float, float]:
    """Impulsive deboost from a circular orbit (vis-viva), and the interface flight-path angle.

    Args:
        orbit_altitude_m: [m] altitude of the circular orbit.
        perigee_altitude_m: [m] perigee altitude of the deboosted ellipse (may be negative:
            a perigee inside the Earth, as in seed Table 1).
        interface_altitude_m: [m] altitude where the flight-path angle is evaluated.
        mu_m3s2: [m^3/s^2] gravitational parameter.
        reference_radius_m: [m] radius the altitudes are measured from.

    Returns:
        (delta_v_ms, fpa_deg): retro delta-V [m/s] (positive number) and the inertial
        flight-path angle at the interface [deg] (negative, descending).

    Raises:
        ValueError: if the perigee is not below the orbit, not above -reference radius, or the
            ellipse never reaches the interface.
    """
    r_c = reference_radius_m + orbit_altitude_m
    r_p = reference_radius_m + perigee_altitude_m
    r_i = reference_radius_m + interface_altitude_m
    if not (0.0 < r_p <= r_c):
        raise ValueError(
            f"perigee_altitude_m={perigee_altitude_m} must be in "
            f"(-{reference_radius_m}, {orbit_altitude_m}] m"
        )
    if not (r_p <= r_i <= r_c):
        raise ValueError(
            f"interface_altitude_m={interface_altitude_m} must lie between the perigee "
            f"({perigee_altitude_m} m) and the orbit ({orbit_altitude_m} m)"
        )
    a = 0.5 * (r_c + r_p)
    v_c = math.sqrt(mu_m3s2 / r_c)
    v_a = math.sqrt(mu_m3s2 * (2.0 / r_c - 1.0 / a))
    h = r_c * v_a  # angular momentum at apogee (velocity horizontal there)
    v_i = math.sqrt(mu_m3s2 * (2.0 / r_i - 1.0 / a))
    cos_fpa = min(1.0, h / (r_i * v_i))
    return v_c - v_a, -math.degrees(math.acos(cos_fpa))


#: Seed Table 1: deboosted orbit perigee altitude [km] -> (delta-V [m/s], FPA at 120 km [deg]).
SEED_TABLE1 = {
    100.0: (275.0, -0.618),
    0.0: (356.0, -1.591),
    -100.0: (450.0, -2.173),
    -200.0: (547.0, -2.647),
    -300.0: (641.0, -3.052),
    -400.0: (750.0, -3.425),
}
