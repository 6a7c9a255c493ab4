"""Earth model: J2 gravity, the oblate ellipsoid, geodetic coordinates, ECI <-> Earth-fixed.

Sources: seed report sections 3.2 (planet model) and 3.3 (J2 gravity); the exact Cartesian to
geodetic conversion is Heikkinen's closed form (Heikkinen 1982, as given by Zhu 1994,
"Conversion of Earth-centered Earth-fixed coordinates to geodetic coordinates", IEEE TAES 30(3)).

Frames: ECI has Z through the North pole and X through the Greenwich meridian at t = 0; the
Earth-fixed frame (ECR) rotates about Z at ``EARTH_ROTATION_RADS`` and coincides with ECI at
t = 0 (seed 2.5).

Note on the seed's geodetic latitude. Seed 3.2 gives ``tan(mu) = k tan(tau)`` with
``k = (Re/Rp)^2``. That relation is exact only for a point *on* the ellipsoid surface; above it
the geodetic latitude (the angle of the ellipsoid normal through the point) lies between the
geocentric latitude and that value (at 400 km and 45 deg the seed formula is off by about
0.012 deg). We implement the exact conversion and keep the seed's formula as
:func:`geodetic_latitude_seed_surface` so a test can show the difference. The seed's height
``h = R - R_tau`` is measured along the radius, not along the normal; it differs from the
ellipsoidal height by at most a few metres below 1000 km (tested) and is not used.
"""

from __future__ import annotations

import math

import numpy as np

from entry_gym.sim._jit import njit
from entry_gym.sim.constants import (
    EARTH_ECCENTRICITY_SQ,
    EARTH_EQUATORIAL_RADIUS_M,
    EARTH_J2,
    EARTH_K_FLATNESS,
    EARTH_MU_M3S2,
    EARTH_POLAR_RADIUS_M,
    EARTH_ROTATION_RADS,
)

_RE = EARTH_EQUATORIAL_RADIUS_M
_RP = EARTH_POLAR_RADIUS_M
_E2 = EARTH_ECCENTRICITY_SQ
_EP2 = (_RE * _RE - _RP * _RP) / (_RP * _RP)  # second eccentricity squared
_MU = EARTH_MU_M3S2
_J2 = EARTH_J2
_OMEGA = EARTH_ROTATION_RADS


@njit
def gravity_j2(x_m, y_m, z_m):
    """J2 gravitational acceleration in ECI (seed 3.3).

    Args:
        x_m, y_m, z_m: [m] ECI position.

    Returns:
        (gx, gy, gz): [m/s^2] acceleration.
    """
    r2 = x_m * x_m + y_m * y_m + z_m * z_m
    r = math.sqrt(r2)
    r3 = r2 * r
    zr2 = z_m * z_m / r2
    c = 1.5 * _J2 * _RE * _RE / r2
    f_xy = -_MU / r3 * (1.0 + c * (1.0 - 5.0 * zr2))
    f_z = -_MU / r3 * (1.0 + c * (3.0 - 5.0 * zr2))
    return f_xy * x_m, f_xy * y_m, f_z * z_m


@njit
def gravity_potential_j2(x_m, y_m, z_m):
    """J2 gravitational potential U [m^2/s^2] (gravity = grad U), for energy checks.

    U = mu/r * (1 - J2 (Re/r)^2 (3 sin^2(phi) - 1) / 2), phi geocentric latitude.
    """
    r2 = x_m * x_m + y_m * y_m + z_m * z_m
    r = math.sqrt(r2)
    s2 = z_m * z_m / r2
    return _MU / r * (1.0 - 0.5 * _J2 * _RE * _RE / r2 * (3.0 * s2 - 1.0))


@njit
def geodetic_from_ecef(x_m, y_m, z_m):
    """Exact geodetic latitude, longitude and ellipsoidal height (Heikkinen closed form).

    Args:
        x_m, y_m, z_m: [m] Earth-fixed position (or ECI position for the inertial longitude).

    Returns:
        (latitude_rad, longitude_rad, height_m): geodetic latitude [rad], longitude [rad] in
        (-pi, pi], height above the ellipsoid along its normal [m].
    """
    a = _RE
    b = _RP
    e2 = _E2
    p2 = x_m * x_m + y_m * y_m
    p = math.sqrt(p2)
    lon = math.atan2(y_m, x_m)
    if p < 1e-6:  # on the polar axis
        lat = math.pi / 2.0 if z_m >= 0.0 else -math.pi / 2.0
        return lat, lon, abs(z_m) - b
    z2 = z_m * z_m
    f_ = 54.0 * b * b * z2
    g_ = p2 + (1.0 - e2) * z2 - e2 * (a * a - b * b)
    c_ = e2 * e2 * f_ * p2 / (g_ * g_ * g_)
    s_ = (1.0 + c_ + math.sqrt(c_ * c_ + 2.0 * c_)) ** (1.0 / 3.0)
    k_ = s_ + 1.0 + 1.0 / s_
    p_ = f_ / (3.0 * k_ * k_ * g_ * g_)
    q_ = math.sqrt(1.0 + 2.0 * e2 * e2 * p_)
    r0 = -(p_ * e2 * p) / (1.0 + q_) + math.sqrt(
        0.5 * a * a * (1.0 + 1.0 / q_) - p_ * (1.0 - e2) * z2 / (q_ * (1.0 + q_)) - 0.5 * p_ * p2
    )
    t_ = p - e2 * r0
    u_ = math.sqrt(t_ * t_ + z2)
    v_ = math.sqrt(t_ * t_ + (1.0 - e2) * z2)
    z0 = b * b * z_m / (a * v_)
    h = u_ * (1.0 - b * b / (a * v_))
    lat = math.atan2(z_m + _EP2 * z0, p)
    return lat, lon, h


@njit
def altitude_m(x_m, y_m, z_m):
    """[m] Height above the ellipsoid along its normal (Bowring 1976, one iteration).

    The hot-loop version of the height in :func:`geodetic_from_ecef`: no trigonometric calls,
    agrees with the closed form to better than 1 cm from -5 to 2000 km (tested). The position may
    be ECI or Earth-fixed (the height does not depend on the rotation angle).
    """
    a = _RE
    b = _RP
    p = math.sqrt(x_m * x_m + y_m * y_m)
    za = z_m * a
    pb = p * b
    d = math.sqrt(za * za + pb * pb)
    if d == 0.0:
        return -b
    st = za / d  # parametric latitude theta from tan(theta) = z a / (p b)
    ct = pb / d
    num = z_m + _EP2 * b * st * st * st
    den = p - _E2 * a * ct * ct * ct
    nd = math.sqrt(num * num + den * den)
    sphi = num / nd
    cphi = den / nd
    return p * cphi + z_m * sphi - a * math.sqrt(1.0 - _E2 * sphi * sphi)


@njit
def ecef_from_geodetic(latitude_rad, longitude_rad, height_m):
    """Earth-fixed position [m] of a geodetic latitude [rad], longitude [rad] and height [m]."""
    sl = math.sin(latitude_rad)
    cl = math.cos(latitude_rad)
    n = _RE / math.sqrt(1.0 - _E2 * sl * sl)
    x = (n + height_m) * cl * math.cos(longitude_rad)
    y = (n + height_m) * cl * math.sin(longitude_rad)
    z = (n * (1.0 - _E2) + height_m) * sl
    return x, y, z


@njit
def unit_ecef(time_s, y):
    """Earth-fixed unit position vector of an ECI state ``y`` (x, y, z first) at ``time_s``."""
    th = _OMEGA * time_s
    c, s = math.cos(th), math.sin(th)
    x = c * y[0] + s * y[1]
    yy = -s * y[0] + c * y[1]
    z = y[2]
    r = math.sqrt(x * x + yy * yy + z * z)
    return x / r, yy / r, z / r


def geocentric_latitude_rad(position_m: np.ndarray) -> float:
    """Geocentric latitude tau = asin(z / R) [rad] (seed 3.2)."""
    x, y, z = (float(c) for c in position_m)
    return math.asin(z / math.sqrt(x * x + y * y + z * z))


def geodetic_latitude_seed_surface(geocentric_latitude: float) -> float:
    """The seed's geodetic latitude, ``atan(k tan tau)`` [rad]; exact only on the surface."""
    return math.atan(EARTH_K_FLATNESS * math.tan(geocentric_latitude))


def seed_radial_height_m(position_m: np.ndarray) -> float:
    """The seed's height ``R - R_tau`` [m], measured along the radius (seed 3.2)."""
    x, y, z = (float(c) for c in position_m)
    r = math.sqrt(x * x + y * y + z * z)
    tau = math.asin(z / r)
    r_tau = _RE / math.sqrt(1.0 + (EARTH_K_FLATNESS - 1.0) * math.sin(tau) ** 2)
    return r - r_tau


def eci_to_ecef_matrix(time_s: float) -> np.ndarray:
    """Rotation matrix taking ECI components to Earth-fixed components at ``time_s`` [s]."""
    th = _OMEGA * time_s
    c, s = math.cos(th), math.sin(th)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def eci_to_ecef(position_m: np.ndarray, time_s: float) -> np.ndarray:
    """Earth-fixed position [m] of an ECI position at time ``time_s`` [s]."""
    return eci_to_ecef_matrix(time_s) @ np.asarray(position_m, dtype=float)


def ecef_to_eci(position_m: np.ndarray, time_s: float) -> np.ndarray:
    """ECI position [m] of an Earth-fixed position at ``time_s`` [s]."""
    return eci_to_ecef_matrix(time_s).T @ np.asarray(position_m, dtype=float)


def velocity_relative_eci(position_m: np.ndarray, velocity_ms: np.ndarray) -> np.ndarray:
    """Air-relative velocity in ECI components, v - omega x r [m/s] (atmosphere co-rotates)."""
    r = np.asarray(position_m, dtype=float)
    v = np.asarray(velocity_ms, dtype=float)
    return v - np.array([-_OMEGA * r[1], _OMEGA * r[0], 0.0])


def j2_secular_rates(semi_major_axis_m: float, eccentricity: float, inclination_rad: float):
    """Analytic J2 secular rates of RAAN and argument of perigee [rad/s] (Vallado eq. 9-41).

    dOmega/dt = -1.5 n J2 (Re/p)^2 cos i;  domega/dt = 0.75 n J2 (Re/p)^2 (5 cos^2 i - 1).
    """
    a = semi_major_axis_m
    n = math.sqrt(_MU / a**3)
    p = a * (1.0 - eccentricity**2)
    f = n * _J2 * (_RE / p) ** 2
    ci = math.cos(inclination_rad)
    return -1.5 * f * ci, 0.75 * f * (5.0 * ci * ci - 1.0)


def orbital_elements(position_m: np.ndarray, velocity_ms: np.ndarray) -> dict[str, float]:
    """Classical osculating elements from an ECI state (two-body), for diagnostics and tests.

    Returns a dict: semi_major_axis_m, eccentricity, inclination_rad, raan_rad,
    arg_perigee_rad, true_anomaly_rad, arg_latitude_rad.
    """
    r = np.asarray(position_m, dtype=float)
    v = np.asarray(velocity_ms, dtype=float)
    rn = float(np.linalg.norm(r))
    h = np.cross(r, v)
    hn = float(np.linalg.norm(h))
    node = np.cross([0.0, 0.0, 1.0], h)
    nn = float(np.linalg.norm(node))
    e_vec = np.cross(v, h) / _MU - r / rn
    e = float(np.linalg.norm(e_vec))
    energy = 0.5 * float(v @ v) - _MU / rn
    a = -_MU / (2.0 * energy)
    inc = math.acos(h[2] / hn)
    raan = math.atan2(node[1], node[0])
    argp = math.atan2(float(np.cross(node, e_vec) @ h) / hn, float(node @ e_vec))
    nu = math.atan2(float(np.cross(e_vec, r) @ h) / hn, float(e_vec @ r))
    u = math.atan2(float(np.cross(node, r) @ h) / hn, float(node @ r)) if nn > 0 else 0.0
    return {
        "semi_major_axis_m": a,
        "eccentricity": e,
        "inclination_rad": inc,
        "raan_rad": raan,
        "arg_perigee_rad": argp,
        "true_anomaly_rad": nu,
        "arg_latitude_rad": u,
    }


def circular_orbit_state(
    altitude_m_: float, inclination_rad: float, raan_rad: float, arg_latitude_rad: float
) -> tuple[np.ndarray, np.ndarray]:
    """ECI position [m] and velocity [m/s] of a circular orbit of radius Re + altitude.

    The speed is the two-body circular speed sqrt(mu/r); under J2 the orbit is then slightly
    elliptic (altitude varies by a few km, seed Fig. 20).
    """
    r = _RE + altitude_m_
    v = math.sqrt(_MU / r)
    cu, su = math.cos(arg_latitude_rad), math.sin(arg_latitude_rad)
    co, so = math.cos(raan_rad), math.sin(raan_rad)
    ci, si = math.cos(inclination_rad), math.sin(inclination_rad)
    pos = r * np.array([co * cu - so * su * ci, so * cu + co * su * ci, su * si])
    vel = v * np.array([-co * su - so * cu * ci, -so * su + co * cu * ci, cu * si])
    return pos, vel
