"""U.S. Standard Atmosphere 1976, 0-1000 km geometric altitude.

Reference: *U.S. Standard Atmosphere, 1976*, NOAA/NASA/USAF, NOAA-S/T 76-1562 (also
NASA-TM-X-74335), U.S. Government Printing Office, Washington D.C., October 1976. Section and
equation numbers below refer to its Part 1 ("Defining constants, equations and tables").

Two regions are modelled, as in the standard:

* **Below 86 km** (section 1.2): seven layers that are linear in the molecular-scale
  temperature ``T_M`` versus geopotential altitude ``H = r0 Z / (r0 + Z)`` (eq. 18), with the
  lapse rates and base values of Table 4; hydrostatic pressure from eqs. 33a/33b; density
  ``rho = P M0 / (R* T_M)`` (eq. 42). The kinetic temperature is ``T = T_M (M / M0)`` (eq. 22)
  with the M/M0 ratio of Table 8 (80-86 km, interpolated linearly in geometric altitude;
  ``M/M0 = 1`` below 80 km). The ratio changes ``T`` only (by at most 0.042 % at 86 km);
  pressure and density do not depend on it. Altitudes from -5 km to 0 km use the first layer's
  formula (the standard's tables start at -5 km too).
* **86 to 1000 km** (section 1.3): the kinetic temperature is defined piecewise in geometric
  altitude ``Z`` (eqs. 25-32: isothermal 86-91 km, elliptical 91-110 km, linear 110-120 km,
  exponential 120-1000 km with ``T_inf = 1000 K`` and ``lambda = 0.01875 /km``). The number
  densities of N2, O, O2, Ar, He (from 86 km) and H (from 150 km) are the solutions of the
  standard's diffusion equations (section 1.3: integrand ``f_i`` of eq. 36, vertical-flow term
  of eq. 37, hydrogen flux solution with ``tau`` of eq. 40), with the eddy diffusion
  coefficient ``K`` (120 m^2/s up to 95 km, decaying to 0 at 115 km), the molecular diffusion
  coefficients ``D_i = a_i / n (T / 273.15)^b_i``, thermal diffusion for He and H
  (``alpha_i``), the fitted flow terms (Q, q, U, u, W, w for O, O2, Ar, He; neglected above
  150 km, as the standard states) and, for H, the escape flux ``phi = 7.2e11 m^-2 s^-1`` (up to
  500 km; diffusive equilibrium above). Total density is ``sum(n_i M_i) / N_A`` and pressure
  ``P = n k T``. These reproduce the standard's Table VIII species densities within 0.04 % at
  86-1000 km (checked while writing this module).

The upper-atmosphere integrals are evaluated ONCE, at import, with the trapezoidal rule on a
10 m (86-150 km) / 50 m (150-1000 km) grid whose segments break at every altitude where the
integrands change formula (86, 91, 95, 97, 100, 110, 115, 120, 150, 500, 1000 km), and are
stored as piecewise-cubic Hermite tables (values and one-sided analytic derivatives at 0.25 km
nodes) of ``ln rho``, ``ln P`` and the speed of sound; the Hermite interpolation error is
below 7e-7 relative in density (largest near 110 km). :func:`us76` and the compiled kernel
:func:`density_and_sound_speed` both evaluate the same tables above 86 km and the same closed
form below 86 km, so they agree to round-off.

Choices the standard leaves to the implementer, as made here (they follow the standard's text
as implemented by the open-source codes ``ussa1976`` and ``cl-ussa1976``):

* In ``D_i`` the background density ``n`` is ``n(N2)`` for O and O2, ``n(N2)+n(O)+n(O2)`` for
  Ar and He, and the sum of all five for H.
* The mean molecular weight ``M`` in the eddy term (and in the N2 equation) is ``M0`` up to
  100 km; above 100 km it is ``M(N2)`` for N2, O and O2 and the mean weight of the N2-O-O2
  mixture for Ar and He.

Speed of sound: ``a = sqrt(gamma R T_M)`` with ``gamma = 1.4``, ``R = 287.053 J/(kg K)`` (eq. 50
with ``R = R*/M0``). The standard does not define the speed of sound above 86 km (the
continuum assumption fails there); this module uses the same formula with the kinetic
temperature above 86 km, so ``a`` steps by -0.02 % at 86 km (``T_M`` = 186.946 K below,
``T`` = 186.867 K above).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from entry_gym.sim._jit import njit
from entry_gym.sim.constants import AIR_GAMMA, G0_MS2

# --------------------------------------------------------------------------------------------
# Defining constants (standard sections 1.2 and 1.3)
# --------------------------------------------------------------------------------------------

#: [m] effective Earth radius r0 used for geopotential altitude and gravity (adopted constant).
R0_M = 6356766.0
#: [J/(kmol K)] universal gas constant R* (the standard's adopted value, not CODATA).
RSTAR = 8314.32
#: [kg/kmol] sea-level mean molecular weight M0 (section 1.2.4).
M0 = 28.9644
#: [J/K] Boltzmann constant k (standard's adopted value).
K_BOLTZMANN = 1.380622e-23
#: [1/kmol] Avogadro constant N_A (standard's adopted value).
N_AVOGADRO = 6.022169e26
#: [J/(kg K)] specific gas constant of air for the speed of sound, R*/M0 rounded.
R_AIR = 287.053
#: [m] lowest accepted altitude (the standard's tables start at -5 km).
ALT_MIN_M = -5000.0
#: [m] highest accepted altitude of :func:`us76` (top of the standard).
ALT_MAX_M = 1000000.0
#: [m] geometric altitude separating the two regions of the standard.
Z_86_M = 86000.0

#: [m'] geopotential base altitudes H_b of the seven layers (Table 4); the top of the last layer
#: is H(86 km) = 84852.05 m'.
_HB = np.array([0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0])
#: [K/m'] molecular-scale temperature gradients L_M,b (Table 4).
_LB = np.array([-6.5e-3, 0.0, 1.0e-3, 2.8e-3, 0.0, -2.8e-3, -2.0e-3])
#: [K] sea-level temperature T0 and [Pa] pressure P0 (adopted constants).
_T0 = 288.15
_P0 = 101325.0


def _layer_bases() -> tuple[np.ndarray, np.ndarray]:
    """Molecular-scale temperature and pressure at the layer bases (eqs. 23, 33a, 33b).

    Returns:
        ``(TM_b, P_b)``: [K] base molecular-scale temperatures and [Pa] base pressures; these
        reproduce Table 4 (e.g. 22632.06, 5474.889, ..., 3.956420 Pa).
    """
    tb = [_T0]
    pb = [_P0]
    for i in range(1, len(_HB)):
        dh = _HB[i] - _HB[i - 1]
        lb, t0, p0 = _LB[i - 1], tb[-1], pb[-1]
        t1 = t0 + lb * dh
        if lb == 0.0:
            p1 = p0 * math.exp(-G0_MS2 * M0 * dh / (RSTAR * t0))
        else:
            p1 = p0 * (t0 / t1) ** (G0_MS2 * M0 / (RSTAR * lb))
        tb.append(t1)
        pb.append(p1)
    return np.array(tb), np.array(pb)


_TB, _PB = _layer_bases()
#: [-] exponent g0 M0 / (R* L_b) of eq. 33a per layer (0 where L_b = 0, unused there).
_EXPB = np.array([G0_MS2 * M0 / (RSTAR * lb) if lb != 0.0 else 0.0 for lb in _LB])
#: [1/m'] g0 M0 / (R* T_b) of eq. 33b per layer.
_ISOB = G0_MS2 * M0 / (RSTAR * _TB)

#: [m], [-] Table 8: M/M0 versus geometric altitude, 80-86 km in 0.5 km steps.
_MRATIO_Z = np.arange(80000.0, 86000.1, 500.0)
_MRATIO = np.array(
    [
        1.000000,
        0.999996,
        0.999989,
        0.999971,
        0.999941,
        0.999909,
        0.999870,
        0.999829,
        0.999786,
        0.999741,
        0.999694,
        0.999641,
        0.999579,
    ]
)


def _lower_tm_p(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Molecular-scale temperature and pressure below 86 km (eqs. 18, 23, 33a, 33b).

    Args:
        z: [m] geometric altitude, -5000 <= z <= 86000.

    Returns:
        ``(T_M, P)``: [K] molecular-scale temperature and [Pa] pressure.
    """
    h = R0_M * z / (R0_M + z)
    b = np.clip(np.searchsorted(_HB, h, side="right") - 1, 0, len(_HB) - 1)
    dh = h - _HB[b]
    lb = _LB[b]
    tm = _TB[b] + lb * dh
    iso = lb == 0.0
    ratio = np.where(iso, 1.0, _TB[b] / np.where(iso, 1.0, tm))
    p = np.where(iso, _PB[b] * np.exp(-_ISOB[b] * dh), _PB[b] * ratio ** _EXPB[b])
    return tm, p


# --------------------------------------------------------------------------------------------
# Upper atmosphere, 86-1000 km (section 1.3)
# --------------------------------------------------------------------------------------------

_Z7, _Z8, _Z9, _Z10, _Z11, _Z12 = 86.0, 91.0, 110.0, 120.0, 500.0, 1000.0  # [km]
_T7 = 186.8673  # [K] T at 86 km (Table 8 ratio applied to T_M,7 = 186.946 K)
_TC, _A8, _SA8 = 263.1905, -76.3232, -19.9429  # [K], [K], [km] eq. 27 (elliptical segment)
_T9, _LK9 = 240.0, 12.0  # [K], [K/km] eq. 29
_T10, _TINF, _LAMBDA = 360.0, 1000.0, 0.01875  # [K], [K], [1/km] eq. 31
_R0_KM = R0_M / 1000.0
_K7 = 1.2e2  # [m^2/s] eddy diffusion coefficient 86-95 km (eq. 7a)

# Molecular weights [kg/kmol] (standard's adopted values) and species order N2, O, O2, Ar, He, H.
_SPECIES = ("N2", "O", "O2", "Ar", "He", "H")
_M_SPECIES = np.array([28.0134, 15.9994, 31.9988, 39.948, 4.0026, 1.00797])
#: [m^-3] number densities at Z7 = 86 km (section 1.3); n(H) is given at Z11 = 500 km.
_N7 = {"N2": 1.129794e20, "O": 8.6e16, "O2": 3.030898e19, "Ar": 1.351400e18, "He": 7.5817e14}
_NH11 = 8.0e10  # [m^-3] n(H) at Z11 = 500 km
_PHI_H = 7.2e11  # [m^-2 s^-1] hydrogen escape flux phi (eq. 39)
# Molecular diffusion coefficients D_i = a_i / n (T/273.15)^b_i [m^-1 s^-1], [-].
_A_DIFF = {"O": 6.986e20, "O2": 4.863e20, "Ar": 4.487e20, "He": 1.700e21, "H": 3.305e21}
_B_DIFF = {"O": 0.750, "O2": 0.750, "Ar": 0.870, "He": 0.691, "H": 0.500}
# Thermal diffusion factors alpha_i [-].
_ALPHA = {"O": 0.0, "O2": 0.0, "Ar": 0.0, "He": -0.40, "H": -0.25}
# Vertical-flow fit of eq. 37: Q [km^-3], U [km], W [km^-3], q [km^-3], u [km], w [km^-3].
_FLOW = {
    "O": (-5.809644e-4, 56.90311, 2.706240e-5, -3.416248e-3, 97.0, 5.008765e-4),
    "O2": (1.366212e-4, 86.0, 8.333333e-5, 0.0, 97.0, 0.0),
    "Ar": (9.434079e-5, 86.0, 8.333333e-5, 0.0, 97.0, 0.0),
    "He": (-2.457369e-4, 86.0, 6.666667e-4, 0.0, 97.0, 0.0),
}

#: [km] segment limits of the integration grid: every altitude where an integrand changes
#: formula (T: 91, 110, 120; K: 95, 115; flow term: 97, 150; M: 100; H flux: 150, 500).
_BREAKS_KM = (86.0, 91.0, 95.0, 97.0, 100.0, 110.0, 115.0, 120.0, 150.0, 500.0, 1000.0)
_TABLE_STEP_KM = 0.25  # [km] node spacing of the Hermite tables (divides every segment)
_TABLE_STEP_M = _TABLE_STEP_KM * 1000.0


def _upper_temperature(z: np.ndarray, zs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic temperature and its gradient, 86-1000 km (eqs. 25-31).

    Args:
        z: [km] geometric altitude where the formulas are evaluated.
        zs: [km] altitude used only to pick the formula (lets a segment end use its own
            branch at a break point).

    Returns:
        ``(T, dT/dZ)``: [K] kinetic temperature and [K/km] its altitude gradient.
    """
    t = np.empty_like(z)
    dt = np.empty_like(z)
    s1 = zs < _Z8
    s2 = (zs >= _Z8) & (zs < _Z9)
    s3 = (zs >= _Z9) & (zs < _Z10)
    s4 = zs >= _Z10
    t[s1] = _T7
    dt[s1] = 0.0
    x = (z[s2] - _Z8) / _SA8
    root = np.sqrt(1.0 - x * x)
    t[s2] = _TC + _A8 * root
    dt[s2] = -_A8 / _SA8 * x / root
    t[s3] = _T9 + _LK9 * (z[s3] - _Z9)
    dt[s3] = _LK9
    rr = (_R0_KM + _Z10) / (_R0_KM + z[s4])
    ex = np.exp(-_LAMBDA * (z[s4] - _Z10) * rr)
    t[s4] = _TINF - (_TINF - _T10) * ex
    dt[s4] = _LAMBDA * (_TINF - _T10) * rr * rr * ex
    return t, dt


def _upper_kinetic_temperature(z_km: np.ndarray) -> np.ndarray:
    """[K] kinetic temperature 86-1000 km at [km] altitudes ``z_km`` (eqs. 25-31)."""
    return _upper_temperature(z_km, z_km)[0]


def _cumtrapz(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Cumulative trapezoidal integral of ``y`` over ``x``, starting at 0."""
    out = np.empty_like(y)
    out[0] = 0.0
    np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x), out=out[1:])
    return out


def _upper_profile() -> dict[str, np.ndarray]:
    """Integrate the standard's diffusion equations from 86 to 1000 km (eqs. 33-40).

    Returns:
        Arrays on the segmented grid (segment ends duplicated, each evaluated with its own
        segment's formulas): ``z`` [km], ``seg`` (segment index), ``T`` [K], ``dT`` [K/km],
        ``n`` (6 x N) [m^-3] species densities, ``dn`` (6 x N) [m^-3/km] their gradients.
    """
    zs_list, sel_list, seg_list = [], [], []
    for k in range(len(_BREAKS_KM) - 1):
        a, b = _BREAKS_KM[k], _BREAKS_KM[k + 1]
        step = 0.01 if b <= 150.0 else 0.05
        npt = int(round((b - a) / step))
        zz = np.linspace(a, b, npt + 1)
        zs_list.append(zz)
        # formula selector: strictly inside the segment
        sel_list.append(np.clip(zz, a + 1e-7, b - 1e-7))
        seg_list.append(np.full(zz.size, k))
    z = np.concatenate(zs_list)
    zsel = np.concatenate(sel_list)
    seg = np.concatenate(seg_list)
    zm = z * 1000.0  # [m]

    t, dt_km = _upper_temperature(z, zsel)
    dt = dt_km / 1000.0  # [K/m]
    g = G0_MS2 * (_R0_KM / (_R0_KM + z)) ** 2  # [m/s^2] (eq. 17)
    gr = g / (RSTAR * t)  # [kmol/(kg m)]
    dlnt = dt / t  # [1/m]

    # Eddy diffusion coefficient K (eqs. 7a-7c) [m^2/s]
    arg = 400.0 - (z - 95.0) ** 2
    kk = np.where(
        zsel < 95.0,
        _K7,
        np.where(zsel < 115.0, _K7 * np.exp(1.0 - 400.0 / np.where(arg > 0, arg, 1.0)), 0.0),
    )
    kk = np.where((zsel >= 95.0) & (arg <= 0.0), 0.0, kk)
    below_100 = zsel < 100.0

    mi = dict(zip(_SPECIES, _M_SPECIES, strict=True))
    n: dict[str, np.ndarray] = {}
    y: dict[str, np.ndarray] = {}

    # N2 (eq. 33 with M = M0 up to 100 km, M(N2) above: fully mixed below 100 km)
    y["N2"] = np.where(below_100, M0, mi["N2"]) * gr
    n["N2"] = _N7["N2"] * (_T7 / t) * np.exp(-_cumtrapz(y["N2"], zm))

    def flow(sp: str) -> np.ndarray:
        """[1/m] fitted vertical-flow term v_i/(D_i + K) of eq. 37 (zero above 150 km)."""
        q1, u1, w1, q2, u2, w2 = _FLOW[sp]
        v = q1 * (z - u1) ** 2 * np.exp(-w1 * (z - u1) ** 3)
        if q2 != 0.0:  # second term only below u (97 km for O; q = 0 for the others)
            dz = np.where(zsel < u2, u2 - z, 0.0)
            v = v + q2 * dz**2 * np.exp(-w2 * dz**3)
        return np.where(zsel < 150.0, v, 0.0) / 1000.0

    def diffusive(sp: str, n_bg: np.ndarray, m_mix: np.ndarray) -> np.ndarray:
        """[1/m] integrand f_i + v_i/(D_i+K) of eqs. 36-37 for species ``sp``."""
        d = _A_DIFF[sp] / n_bg * (t / 273.15) ** _B_DIFF[sp]
        term = (d * (mi[sp] + _ALPHA[sp] * RSTAR * dt / g) + kk * m_mix) / (d + kk)
        return gr * term + flow(sp)

    m_n2 = np.where(below_100, M0, mi["N2"])
    for sp in ("O", "O2"):
        y[sp] = diffusive(sp, n["N2"], m_n2)
        n[sp] = _N7[sp] * (_T7 / t) * np.exp(-_cumtrapz(y[sp], zm))
    n_bg = n["N2"] + n["O"] + n["O2"]
    m_bg = np.where(
        below_100, M0, (n["N2"] * mi["N2"] + n["O"] * mi["O"] + n["O2"] * mi["O2"]) / n_bg
    )
    for sp in ("Ar", "He"):
        y[sp] = diffusive(sp, n_bg, m_bg)
        n[sp] = _N7[sp] * (_T7 / t) * np.exp(-_cumtrapz(y[sp], zm))

    # H (eqs. 38-40), 150-1000 km; flux term phi up to 500 km, diffusive equilibrium above.
    alpha1 = 1.0 + _ALPHA["H"]
    nh = np.zeros_like(z)
    dnh = np.zeros_like(z)
    top = seg >= _BREAKS_KM.index(150.0)
    zt, tt, gt = zm[top], t[top], g[top]
    t11 = _upper_kinetic_temperature(np.array([_Z11]))[0]
    # first index of the 500-1000 km segment (Z11)
    i11 = np.flatnonzero(seg[top] == _BREAKS_KM.index(500.0))[0]
    tau_int = _M_SPECIES[5] * gt / (RSTAR * tt)
    tau = _cumtrapz(tau_int, zt)
    tau = tau - tau[i11]  # tau(Z) = integral from Z11 to Z
    n_bg_h = (n_bg + n["Ar"] + n["He"])[top]
    d_h = _A_DIFF["H"] / n_bg_h * (tt / 273.15) ** _B_DIFF["H"]
    flux_on = seg[top] < _BREAKS_KM.index(500.0)
    yh = np.where(flux_on, _PHI_H / d_h * (tt / t11) ** alpha1 * np.exp(tau), 0.0)
    ih = _cumtrapz(yh, zt)
    ih = ih - ih[i11]  # integral from Z11 to Z
    nh_top = (_NH11 - ih) * (t11 / tt) ** alpha1 * np.exp(-tau)
    nh[top] = nh_top
    dnh[top] = -np.where(flux_on, _PHI_H / d_h, 0.0) - nh_top * (alpha1 * dt[top] / tt + tau_int)
    n["H"] = nh

    ns = np.array([n[sp] for sp in _SPECIES])
    dns = np.empty_like(ns)
    for i, sp in enumerate(_SPECIES[:5]):
        dns[i] = -n[sp] * (dlnt + y[sp])
    dns[5] = dnh
    return {
        "z": z,
        "seg": seg,
        "T": t,
        "dT": dt_km,
        "n": ns,
        "dn": dns * 1000.0,
    }


def _hermite_coefficients(
    f0: np.ndarray, f1: np.ndarray, d0: np.ndarray, d1: np.ndarray, h: float
) -> np.ndarray:
    """Cubic Hermite coefficients per interval, for Horner evaluation in ``s`` in [0, 1].

    Args:
        f0, f1: values at the interval's left and right nodes.
        d0, d1: derivatives (per unit of the abscissa) at those nodes, one-sided from inside.
        h: interval width, same unit as the abscissa of ``d0``, ``d1``.

    Returns:
        ``(n_intervals, 4)`` array ``c`` with ``f(s) = c0 + s (c1 + s (c2 + s c3))``.
    """
    c1 = h * d0
    c2 = 3.0 * (f1 - f0) - h * (2.0 * d0 + d1)
    c3 = 2.0 * (f0 - f1) + h * (d0 + d1)
    return np.ascontiguousarray(np.stack([f0, c1, c2, c3], axis=1))


def _build_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Hermite tables above 86 km on 0.25 km nodes.

    Returns:
        ``(ln_rho, ln_p, sound, top)``: coefficient arrays ``(n_intervals, 4)`` for
        ln(rho [kg/m^3]), ln(P [Pa]) and the speed of sound [m/s] per interval starting at
        86 km, and ``top = (ln_rho, d ln_rho / dz [1/m], sound)`` at 1000 km for extrapolation.
    """
    prof = _upper_profile()
    z, seg = prof["z"], prof["seg"]
    ns, dns = prof["n"], prof["dn"]
    t, dt = prof["T"], prof["dT"]  # [K], [K/km]
    mass = _M_SPECIES[:, None] / N_AVOGADRO  # [kg]
    rho = (ns * mass).sum(axis=0)
    drho = (dns * mass).sum(axis=0)
    ntot = ns.sum(axis=0)
    dntot = dns.sum(axis=0)
    lnrho, dlnrho = np.log(rho), drho / rho  # [-], [1/km]
    lnp, dlnp = np.log(K_BOLTZMANN * ntot * t), dntot / ntot + dt / t
    snd = np.sqrt(AIR_GAMMA * R_AIR * t)
    dsnd = AIR_GAMMA * R_AIR * dt / (2.0 * snd)

    coefs: dict[str, list[np.ndarray]] = {"rho": [], "p": [], "a": []}
    for k in range(len(_BREAKS_KM) - 1):
        idx = np.flatnonzero(seg == k)
        zk = z[idx]
        stride = int(round(_TABLE_STEP_KM / (zk[1] - zk[0])))
        nodes = idx[::stride]
        assert abs(z[nodes[-1]] - _BREAKS_KM[k + 1]) < 1e-9
        lo, hi = nodes[:-1], nodes[1:]
        for key, f, d in (("rho", lnrho, dlnrho), ("p", lnp, dlnp), ("a", snd, dsnd)):
            coefs[key].append(_hermite_coefficients(f[lo], f[hi], d[lo], d[hi], _TABLE_STEP_KM))
    top = np.array([lnrho[-1], dlnrho[-1] / 1000.0, snd[-1]])
    return (
        np.concatenate(coefs["rho"]),
        np.concatenate(coefs["p"]),
        np.concatenate(coefs["a"]),
        top,
    )


#: Module-level tables (computed once at import; frozen into the compiled kernel as constants).
_LNRHO_TAB, _LNP_TAB, _SOUND_TAB, _TOP = _build_tables()
_N_INT = _LNRHO_TAB.shape[0]
_LNRHO_TOP, _DLNRHO_TOP, _SOUND_TOP = float(_TOP[0]), float(_TOP[1]), float(_TOP[2])
_INV_STEP_M = 1.0 / _TABLE_STEP_M
#: Lower-layer constants for the kernel, one row per layer: H_b [m'], L_b [K/m'], T_M,b [K],
#: P_b [Pa], g0 M0 / (R* L_b) [-], g0 M0 / (R* T_M,b) [1/m'].
_LOWER_CONST = np.ascontiguousarray(np.stack([_HB, _LB, _TB, _PB, _EXPB, _ISOB], axis=1))
#: [kg K/J] M0 / R*, turns P / T_M into density (eq. 42).
_M0_OVER_RSTAR = M0 / RSTAR


class Atmosphere(NamedTuple):
    """Atmospheric state at one altitude or an array of altitudes.

    Attributes:
        temperature_k: [K] kinetic temperature (equal to the molecular-scale temperature below
            80 km).
        pressure_pa: [Pa] pressure.
        density_kgm3: [kg/m^3] mass density.
        speed_of_sound_ms: [m/s] speed of sound ``sqrt(1.4 * 287.053 * T)``, with the
            molecular-scale temperature below 86 km and the kinetic temperature above (the
            standard defines it only below 86 km).
    """

    temperature_k: float | np.ndarray
    pressure_pa: float | np.ndarray
    density_kgm3: float | np.ndarray
    speed_of_sound_ms: float | np.ndarray


def _check_altitude(z: np.ndarray) -> None:
    """Raise ValueError unless every altitude is finite and in [-5000, 1000000] m."""
    bad = ~np.isfinite(z) | (z < ALT_MIN_M) | (z > ALT_MAX_M)
    if np.any(bad):
        value = np.atleast_1d(z)[np.atleast_1d(bad)][0]
        raise ValueError(
            f"altitude_m must be finite and within [{ALT_MIN_M:.0f}, {ALT_MAX_M:.0f}] m; "
            f"got {float(value)!r} m"
        )


def _table_eval(tab: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Evaluate a Hermite table (intervals from 86 km, 0.25 km wide) at [m] altitudes ``z``."""
    s = (z - Z_86_M) * _INV_STEP_M
    i = np.clip(np.floor(s).astype(np.int64), 0, _N_INT - 1)
    u = s - i
    c = tab[i]
    return c[..., 0] + u * (c[..., 1] + u * (c[..., 2] + u * c[..., 3]))


def us76(altitude_m: float | np.ndarray) -> Atmosphere:
    """U.S. Standard Atmosphere 1976 at geometric altitude(s), -5 to 1000 km.

    Below 86 km: closed-form layer equations (standard section 1.2, eqs. 18, 23, 33a, 33b, 42)
    with the kinetic temperature from Table 8's M/M0 ratio above 80 km. 86-1000 km: kinetic
    temperature from eqs. 25-31 (analytic); density and pressure from the number densities of
    N2, O, O2, Ar, He, H integrated once at import (eqs. 33-40), interpolated by cubic Hermite
    in ln(rho) and ln(P) on 0.25 km nodes (interpolation error < 1e-6 relative).

    Args:
        altitude_m: [m] geometric altitude, float or array, in [-5000, 1000000].

    Returns:
        :class:`Atmosphere` of floats for a scalar input, of arrays shaped like the input for
        an array input. The speed of sound above 86 km uses the kinetic temperature (the
        standard does not define it there).

    Raises:
        ValueError: if any altitude is NaN, infinite or outside [-5000, 1000000] m.
    """
    z = np.asarray(altitude_m, dtype=float)
    _check_altitude(z)
    scalar = z.ndim == 0
    z1 = np.atleast_1d(z)
    lower = z1 <= Z_86_M
    t = np.empty_like(z1)
    p = np.empty_like(z1)
    rho = np.empty_like(z1)
    a = np.empty_like(z1)
    if np.any(lower):
        zl = z1[lower]
        tm, pl = _lower_tm_p(zl)
        p[lower] = pl
        rho[lower] = pl * M0 / (RSTAR * tm)
        t[lower] = tm * np.interp(zl, _MRATIO_Z, _MRATIO, left=1.0, right=_MRATIO[-1])
        a[lower] = np.sqrt(AIR_GAMMA * R_AIR * tm)
    upper = ~lower
    if np.any(upper):
        zu = z1[upper]
        tu = _upper_kinetic_temperature(zu / 1000.0)
        t[upper] = tu
        p[upper] = np.exp(_table_eval(_LNP_TAB, zu))
        rho[upper] = np.exp(_table_eval(_LNRHO_TAB, zu))
        a[upper] = np.sqrt(AIR_GAMMA * R_AIR * tu)
    if scalar:
        return Atmosphere(float(t[0]), float(p[0]), float(rho[0]), float(a[0]))
    shape = z.shape
    return Atmosphere(t.reshape(shape), p.reshape(shape), rho.reshape(shape), a.reshape(shape))


@njit
def density_and_sound_speed(altitude_m: float) -> tuple[float, float]:
    """Density and speed of sound of the U.S. Standard Atmosphere 1976 (compiled kernel).

    Same model as :func:`us76` (agrees within round-off, < 1e-12 relative): closed-form layers
    below 86 km (eqs. 18, 23, 33a, 33b, 42), cubic Hermite tables of ln(rho) and of the speed
    of sound on 0.25 km nodes above 86 km. Beyond the standard's range it never raises and never
    returns NaN for a finite input:

    * below -5 km the -5 km values are returned (clamp);
    * above 1000 km the density continues exponentially with the local scale height at
      1000 km (``rho = rho_1000 exp(dlnrho/dz|_1000 (z - 1000 km))``, about 1/(268 km)), and
      the speed of sound stays at its 1000 km value.

    Args:
        altitude_m: [m] geometric altitude.

    Returns:
        ``(density_kgm3, speed_of_sound_ms)``: [kg/m^3] density, [m/s] speed of sound
        ``sqrt(1.4 * 287.053 * T)`` (molecular-scale T below 86 km, kinetic T above).
    """
    z = altitude_m
    if z <= Z_86_M:
        if z < ALT_MIN_M:
            z = ALT_MIN_M
        h = R0_M * z / (R0_M + z)
        b = 0
        while b < 6 and h >= _LOWER_CONST[b + 1, 0]:
            b += 1
        dh = h - _LOWER_CONST[b, 0]
        lb = _LOWER_CONST[b, 1]
        tb = _LOWER_CONST[b, 2]
        pb = _LOWER_CONST[b, 3]
        if lb == 0.0:
            tm = tb
            p = pb * math.exp(-_LOWER_CONST[b, 5] * dh)
        else:
            tm = tb + lb * dh
            p = pb * (tb / tm) ** _LOWER_CONST[b, 4]
        return p * _M0_OVER_RSTAR / tm, math.sqrt(AIR_GAMMA * R_AIR * tm)
    if z > ALT_MAX_M:
        return math.exp(_LNRHO_TOP + _DLNRHO_TOP * (z - ALT_MAX_M)), _SOUND_TOP
    s = (z - Z_86_M) * _INV_STEP_M
    i = int(s)
    if i > _N_INT - 1:
        i = _N_INT - 1
    u = s - i
    c0 = _LNRHO_TAB[i, 0]
    c1 = _LNRHO_TAB[i, 1]
    c2 = _LNRHO_TAB[i, 2]
    c3 = _LNRHO_TAB[i, 3]
    lnrho = c0 + u * (c1 + u * (c2 + u * c3))
    d0 = _SOUND_TAB[i, 0]
    d1 = _SOUND_TAB[i, 1]
    d2 = _SOUND_TAB[i, 2]
    d3 = _SOUND_TAB[i, 3]
    return math.exp(lnrho), d0 + u * (d1 + u * (d2 + u * d3))


__all__ = ["Atmosphere", "density_and_sound_speed", "us76"]
