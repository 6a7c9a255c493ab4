"""Physical constants, SI units.

Earth shape, gravity and rotation are the seed report's values (section 3.2-3.3); the standard
gravity and gas constants are those of the US Standard Atmosphere 1976.
"""

from __future__ import annotations

import math

#: [m] equatorial radius of the reference ellipsoid (seed 3.2; WGS-84 value).
EARTH_EQUATORIAL_RADIUS_M = 6378137.0
#: [m] polar radius (seed 3.2).
EARTH_POLAR_RADIUS_M = 6356752.0
#: [-] flattening f = (Re - Rp) / Re.
EARTH_FLATTENING = (EARTH_EQUATORIAL_RADIUS_M - EARTH_POLAR_RADIUS_M) / EARTH_EQUATORIAL_RADIUS_M
#: [-] first eccentricity squared e^2 = 1 - (Rp/Re)^2.
EARTH_ECCENTRICITY_SQ = 1.0 - (EARTH_POLAR_RADIUS_M / EARTH_EQUATORIAL_RADIUS_M) ** 2
#: [-] the seed's flatness measure k = (Re/Rp)^2 (seed 3.2).
EARTH_K_FLATNESS = (EARTH_EQUATORIAL_RADIUS_M / EARTH_POLAR_RADIUS_M) ** 2
#: [m^3/s^2] gravitational parameter (seed 3.3: 398600 km^3/s^2).
EARTH_MU_M3S2 = 3.986e14
#: [-] second zonal harmonic (seed 3.3).
EARTH_J2 = 1.0826368e-3
#: [rad/s] Earth rotation rate (seed 1.2 assumption of constant rotation).
EARTH_ROTATION_RADS = 7.2921159e-5

#: [m/s^2] standard gravity, used in T = mdot g0 Isp (seed 4.1) and for loads in g.
G0_MS2 = 9.80665

#: [-] ratio of specific heats of air (seed 5.2).
AIR_GAMMA = 1.4

#: [W/m^2 * (m^0.5) / ((kg/m^3)^0.5 (m/s)^3)] Sutton-Graves constant for Earth air,
#: q = k sqrt(rho / r_n) V^3 (Sutton & Graves 1971, NASA TR R-376; k = 1.7415e-4 in SI).
SUTTON_GRAVES_K_EARTH = 1.7415e-4

DEG = math.pi / 180.0
