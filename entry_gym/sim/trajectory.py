"""Trajectory record: the integrated states, every output quantity, CSV and summary.

Output quantities per sample (seed ch. 5-6, plus Sutton-Graves heating for comparison with the
literature): time, phase, ECI position and velocity, altitude, geodetic latitude, longitude
(Earth-fixed), inertial and air-relative speed, flight-path angle and heading (air-relative and
inertial, geocentric local horizontal), Mach, density, dynamic pressure, drag load D/(m g0),
heat-flux indicator rho V^3 (seed 2.3), Sutton-Graves stagnation heat rate, integrated heat load,
bank angle, mass, downrange and crossrange from the entry-interface point (great circle on a
sphere of radius Re, crossrange positive to the right of the interface heading).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from entry_gym.sim._jit import njit
from entry_gym.sim.constants import (
    EARTH_EQUATORIAL_RADIUS_M,
    EARTH_ROTATION_RADS,
    G0_MS2,
    SUTTON_GRAVES_K_EARTH,
)
from entry_gym.sim.dynamics import P_AREA_M2, P_NOSE_RADIUS_M, air_data
from entry_gym.sim.earth import geodetic_from_ecef

PHASE_NAMES = ("orbit", "deboost_burn", "coast", "entry")
PHASE_ORBIT, PHASE_BURN, PHASE_COAST, PHASE_ENTRY = 0, 1, 2, 3

# (column name, unit) of the derived block, in order.
_DERIVED = (
    ("altitude", "m"),
    ("latitude", "deg"),
    ("longitude", "deg"),
    ("speed_inertial", "m/s"),
    ("speed_relative", "m/s"),
    ("fpa_relative", "deg"),
    ("heading_relative", "deg"),
    ("fpa_inertial", "deg"),
    ("heading_inertial", "deg"),
    ("mach", "-"),
    ("density", "kg/m^3"),
    ("dynamic_pressure", "Pa"),
    ("drag_load", "g"),
    ("heat_flux_indicator", "kg/s^3"),
    ("heat_rate_sutton_graves", "W/m^2"),
)


@njit
def _angles(x, y, z, vx, vy, vz):
    r = math.sqrt(x * x + y * y + z * z)
    st = z / r
    ct = math.sqrt(max(0.0, 1.0 - st * st))
    lam = math.atan2(y, x)
    sl, cl = math.sin(lam), math.cos(lam)
    vn = -st * cl * vx - st * sl * vy + ct * vz
    ve = -sl * vx + cl * vy
    vd = -ct * cl * vx - ct * sl * vy - st * vz
    return math.atan2(-vd, math.sqrt(vn * vn + ve * ve)), math.atan2(ve, vn)


@njit
def derived_columns(time_s, states, params, param_index, aero_table, dpert):
    """All derived output columns (see ``_DERIVED``) for every sample, SI except angles [deg].

    ``params`` is (k, N_PARAMS), one row per phase; ``param_index[i]`` picks sample i's row.
    """
    n = time_s.shape[0]
    out = np.empty((n, 15))
    d = 180.0 / math.pi
    for i in range(n):
        y = states[i]
        p = params[param_index[i]]
        lat, lon_i, h = geodetic_from_ecef(y[0], y[1], y[2])
        lon = lon_i - EARTH_ROTATION_RADS * time_s[i]
        lon = math.atan2(math.sin(lon), math.cos(lon))
        h_, rho, vr, mach, aoa, cl, cd, vrx, vry, vrz = air_data(y, p, aero_table, dpert)
        vi = math.sqrt(y[3] * y[3] + y[4] * y[4] + y[5] * y[5])
        fr, hr = _angles(y[0], y[1], y[2], vrx, vry, vrz)
        fi, hi = _angles(y[0], y[1], y[2], y[3], y[4], y[5])
        q = 0.5 * rho * vr * vr
        out[i, 0] = h
        out[i, 1] = lat * d
        out[i, 2] = lon * d
        out[i, 3] = vi
        out[i, 4] = vr
        out[i, 5] = fr * d
        out[i, 6] = hr * d
        out[i, 7] = fi * d
        out[i, 8] = hi * d
        out[i, 9] = mach
        out[i, 10] = rho
        out[i, 11] = q
        out[i, 12] = cd * q * p[P_AREA_M2] / (y[6] * G0_MS2)
        out[i, 13] = rho * vr * vr * vr
        out[i, 14] = SUTTON_GRAVES_K_EARTH * math.sqrt(rho / p[P_NOSE_RADIUS_M]) * vr**3
    return out


def _ecef(time_s: np.ndarray, pos: np.ndarray) -> np.ndarray:
    th = EARTH_ROTATION_RADS * time_s
    c, s = np.cos(th), np.sin(th)
    return np.stack([c * pos[:, 0] + s * pos[:, 1], -s * pos[:, 0] + c * pos[:, 1], pos[:, 2]], 1)


@dataclass
class Trajectory:
    """A simulated trajectory: states at every integration step and their derived outputs.

    Attributes:
        time_s: [s] sample times.
        states: (n, 8) ECI states [x, y, z, vx, vy, vz, m, Q].
        bank_rad: [rad] bank angle at each sample.
        phase: phase code of each sample (``PHASE_NAMES``).
        outcome: why the integration stopped (``terminal_altitude``, ``gate``, ``skip_out``,
            ``floor``, ``max_time``).
        entry_index: index of the first entry-phase sample (the interface), or None.
    """

    time_s: np.ndarray
    states: np.ndarray
    bank_rad: np.ndarray
    phase: np.ndarray
    params: np.ndarray
    param_index: np.ndarray
    aero_table: np.ndarray
    density_perturbation: np.ndarray
    outcome: str = "terminal_altitude"
    entry_index: int | None = 0
    _derived: np.ndarray | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return int(self.time_s.shape[0])

    @property
    def derived(self) -> np.ndarray:
        """(n, 15) derived columns, computed once on first use."""
        if self._derived is None:
            self._derived = derived_columns(
                self.time_s,
                self.states,
                self.params,
                self.param_index,
                self.aero_table,
                self.density_perturbation,
            )
        return self._derived

    def column(self, name: str) -> np.ndarray:
        """One output column by name (see :meth:`columns`)."""
        return self.columns()[name][1]

    def _range(self) -> tuple[np.ndarray, np.ndarray]:
        n = len(self)
        i0 = self.entry_index
        if i0 is None:
            return np.zeros(n), np.zeros(n)
        ecef = _ecef(self.time_s, self.states[:, :3])
        u = ecef / np.linalg.norm(ecef, axis=1)[:, None]
        u0 = u[i0]
        y0 = self.states[i0]
        th = EARTH_ROTATION_RADS * self.time_s[i0]
        c, s = math.cos(th), math.sin(th)
        vr = y0[3:6] - np.array([-EARTH_ROTATION_RADS * y0[1], EARTH_ROTATION_RADS * y0[0], 0.0])
        vr_f = np.array([c * vr[0] + s * vr[1], -s * vr[0] + c * vr[1], vr[2]])
        e_h = vr_f - (vr_f @ u0) * u0
        e_h /= np.linalg.norm(e_h)
        right = np.cross(e_h, u0)
        down = np.arctan2(u @ e_h, u @ u0) * EARTH_EQUATORIAL_RADIUS_M
        cross = np.arcsin(np.clip(u @ right, -1.0, 1.0)) * EARTH_EQUATORIAL_RADIUS_M
        down[:i0] = np.nan
        cross[:i0] = np.nan
        return down, cross

    def columns(self) -> dict[str, tuple[str, np.ndarray]]:
        """Every output quantity: name -> (unit, array), in CSV column order."""
        d = self.derived
        down, cross = self._range()
        cols: dict[str, tuple[str, np.ndarray]] = {
            "time": ("s", self.time_s),
            "phase": ("-", self.phase.astype(float)),
            "x_eci": ("m", self.states[:, 0]),
            "y_eci": ("m", self.states[:, 1]),
            "z_eci": ("m", self.states[:, 2]),
            "vx_eci": ("m/s", self.states[:, 3]),
            "vy_eci": ("m/s", self.states[:, 4]),
            "vz_eci": ("m/s", self.states[:, 5]),
        }
        for j, (name, unit) in enumerate(_DERIVED):
            cols[name] = (unit, d[:, j])
        cols["heat_load"] = ("J/m^2", self.states[:, 7])
        cols["bank"] = ("deg", np.degrees(self.bank_rad))
        cols["mass"] = ("kg", self.states[:, 6])
        cols["downrange"] = ("km", down / 1e3)
        cols["crossrange"] = ("km", cross / 1e3)
        return cols

    def to_csv(self, path: str | Path) -> Path:
        """Write one row per sample, headers ``name [unit]``; the phase column holds names."""
        path = Path(path)
        cols = self.columns()
        names = list(cols)
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow([f"{k} [{cols[k][0]}]" for k in names])
            data = np.column_stack([cols[k][1] for k in names])
            pidx = names.index("phase")
            for row in data:
                out = [f"{v:.10g}" for v in row]
                out[pidx] = PHASE_NAMES[int(row[pidx])]
                w.writerow(out)
        return path

    def interface_state(self) -> dict[str, float] | None:
        """The entry-interface sample: time, inertial/relative speed and FPA, lat, lon."""
        i = self.entry_index
        if i is None:
            return None
        d = self.derived[i]
        return {
            "time_s": float(self.time_s[i]),
            "speed_inertial_ms": float(d[3]),
            "fpa_inertial_deg": float(d[7]),
            "speed_relative_ms": float(d[4]),
            "fpa_relative_deg": float(d[5]),
            "heading_relative_deg": float(d[6]),
            "latitude_deg": float(d[1]),
            "longitude_deg": float(d[2]),
            "altitude_m": float(d[0]),
            "mass_kg": float(self.states[i, 6]),
        }

    def summary(self) -> dict:
        """Key figures (SI unless the key says otherwise); peaks are over the entry phase."""
        d = self.derived
        i0 = self.entry_index if self.entry_index is not None else 0
        e = slice(i0, None)
        down, cross = self._range()
        out = {
            "outcome": self.outcome,
            "duration_s": float(self.time_s[-1] - self.time_s[0]),
            "entry_duration_s": float(self.time_s[-1] - self.time_s[i0]),
            "peak_drag_load_g": float(np.max(d[e, 12])),
            "peak_dynamic_pressure_pa": float(np.max(d[e, 11])),
            "peak_heat_flux_indicator": float(np.max(d[e, 13])),
            "peak_heat_rate_wm2": float(np.max(d[e, 14])),
            "heat_load_jm2": float(self.states[-1, 7] - self.states[i0, 7]),
            "downrange_km": float(down[-1] / 1e3) if self.entry_index is not None else 0.0,
            "crossrange_km": float(cross[-1] / 1e3) if self.entry_index is not None else 0.0,
            "final_altitude_m": float(d[-1, 0]),
            "final_speed_ms": float(d[-1, 4]),
            "final_speed_inertial_ms": float(d[-1, 3]),
            "final_fpa_deg": float(d[-1, 5]),
            "final_latitude_deg": float(d[-1, 1]),
            "final_longitude_deg": float(d[-1, 2]),
            "final_mass_kg": float(self.states[-1, 6]),
            "n_samples": len(self),
        }
        if np.any(self.phase != PHASE_ENTRY):
            out["entry_interface"] = self.interface_state()
            burn = self.phase == PHASE_BURN
            if np.any(burn):
                tb = self.time_s[burn]
                ib = np.flatnonzero(burn)
                out["deboost"] = {
                    "start_s": float(self.time_s[ib[0] - 1] if ib[0] > 0 else tb[0]),
                    "end_s": float(tb[-1]),
                    "propellant_kg": float(self.states[0, 6] - self.states[ib[-1], 6]),
                }
        return out
