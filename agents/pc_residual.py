"""Onboard pieces of the issue-12 residual study on EntryGuidanceRange-v1: an aim-shifted
predictor-corrector and an onboard crosswind estimate (``benchmarks/v1_residual_study.py``).

:class:`AimShiftedPredictorCorrector` is the frozen ``pc``
(:class:`agents.pc_onboard.DeployPredictorCorrectorPolicy`, the settings of
``configs/pc/v1.yaml``) whose target can be moved, from some guidance call on, by a
downrange / crossrange offset in the env's onboard target frame (the nominal approach
direction at the target and its normal: onboard constants). With no shift it is the frozen
``pc`` bit for bit (a test). ``benchmarks/v1_residual_study.py`` uses it to measure the
control authority left at a checkpoint (``--probe``: the shift is minus the TRUE miss of the
unshifted flight, a bound, never flight software) and to fly the residual it studies (the
aim moved by minus a model's predicted miss).

:class:`CrosswindEstimator` estimates the crosswind from the lateral tilt of the sensed drag
(the onboard view only), the physically motivated wind feature of the study.
"""

from __future__ import annotations

import math

import numpy as np

from agents.pc_onboard import DeployPredictorCorrectorPolicy, parse_v1_settings
from entry_gym.sim.constants import EARTH_EQUATORIAL_RADIUS_M, G0_MS2


def shifted_target(frame: np.ndarray, down_m: float, cross_m: float) -> np.ndarray:
    """Earth-fixed unit vector of the target moved ``down_m`` [m] along the nominal approach
    (beyond the target) and ``cross_m`` [m] to its right, in the target frame ``frame`` (rows
    u_t, e_t, n: :meth:`~entry_gym.envs.entry_guidance_v1.EntryGuidanceRangeV1Env.
    _target_frame`; crossrange positive to the right is along -n, as in ``split_m``).

    Exact for the spherical great-circle offsets ``split_m`` measures: the result's
    ``split_m`` downrange and crossrange are ``atan`` / ``asin`` of the offsets over the radius
    (a test checks them to 1e-6 m at kilometre offsets)."""
    ut, et, n = (np.asarray(r, dtype=float) for r in frame)
    re = EARTH_EQUATORIAL_RADIUS_M
    a, b = down_m / re, cross_m / re
    # cross = asin(-u.n) = b, down = atan2(u.e, u.ut) = a
    u = np.cos(b) * (np.cos(a) * ut + np.sin(a) * et) - np.sin(b) * n
    return u / np.linalg.norm(u)


#: fading-memory gain of the crosswind estimate per 1 s guidance call [-]
XW_GAIN = 0.5
#: fading-memory gain of the vertical-plane L/D estimate [-]
LOD_GAIN = 0.3
#: the estimate is updated only while the sensed drag exceeds this [g]
XW_MIN_DRAG_G = 0.3


class CrosswindEstimator:
    """Onboard crosswind from the lateral tilt of the sensed drag.

    The kernel's aerodynamic model (:mod:`entry_gym.sim.dynamics`: drag along -v_air, lift
    perpendicular to it, banked right by sigma from the vertical plane; v_air = v - omega x r -
    W) seen in the navigated frame that knows no wind: u along v_rel = v - omega x r, n
    perpendicular to u in the vertical plane (up), e = u x n (right). To first order in
    |W| / V, u_air = u - W_perp / V, so the sensed specific force f has

    * f.u = -D,
    * f.n = L cos(sigma) + D (W.n) / V, with W.n = W_h sin(gamma), small,
    * f.e = L sin(sigma) + D (W.e) / V + L cos(sigma) tan(gamma) (W.e) / V (the lift plane,
      built on v_air, is turned about u by tan(gamma) (W.e) / V; gamma the navigated flight
      path angle).

    Hence L/D = f.n / (D cos sigma) (taken while |cos sigma| > 0.3; fading-memory gain
    :data:`LOD_GAIN` per call) and the crosswind W.e = V (f.e / D - (L/D) sin sigma) / (1 +
    (L/D) tan(gamma) / cos(sigma)) [m/s] (the correction only while |cos sigma| > 0.3),
    positive to the right of the air-relative track (fading-memory gain :data:`XW_GAIN` per
    1 s call, updated while the sensed drag exceeds :data:`XW_MIN_DRAG_G`). The along-track
    wind W_a is not observable this way (it scales the drag, as the density does); through
    W.n = -W_a sin(gamma) it biases the estimate by W_a sin(gamma) tan(sigma) (first order).
    Derived here from the kernel's force model; ``tests/agents/test_pc_residual.py`` checks
    both first-order terms against the kernel's own specific force.

    Reads the onboard view only: the sensed specific force [m/s^2] (ECI), the navigated
    position [m] and velocity [m/s] (ECI), the measured bank [rad].

    Attributes:
        xw_ms: [m/s] fading-memory crosswind estimate.
        last_meas_ms: [m/s] the last single-call estimate (NaN before the first).
        lod: [-] vertical-plane L/D estimate (None before the first).
    """

    def __init__(self) -> None:
        self.lod = None  # [-] vertical-plane L/D, fading memory
        self.xw_ms = 0.0  # [m/s] crosswind (to the right of the air-relative track), fading
        self.sum_ms = 0.0
        self.n = 0
        self.last_meas_ms = math.nan

    @staticmethod
    def frame(position_m, velocity_ms):
        """(u, n, e, V) of the navigated air-relative velocity: along, up, right; V [m/s]."""
        from entry_gym.sim.earth import velocity_relative_eci

        r = np.asarray(position_m, float)
        vr = velocity_relative_eci(r, velocity_ms)
        speed = float(np.linalg.norm(vr))
        u = vr / speed
        rh = r / np.linalg.norm(r)
        n = rh - (rh @ u) * u
        n /= np.linalg.norm(n)
        return u, n, np.cross(u, n), speed

    def update(self, view) -> None:
        u, n, e, speed = self.frame(view.position_m, view.velocity_ms)
        f = np.asarray(view.specific_force_ms2, float)
        drag = -float(f @ u)
        if drag < XW_MIN_DRAG_G * G0_MS2:
            return
        sigma = view.bank_measured_rad
        cs = math.cos(sigma)
        if abs(cs) > 0.3:
            meas = float(f @ n) / (drag * cs)
            if 0.0 < meas < 1.0:
                self.lod = meas if self.lod is None else self.lod + LOD_GAIN * (meas - self.lod)
        if self.lod is None:
            return
        # the lift plane is the air-relative one: a crosswind w tilts it by tan(gamma) w / V
        # about u, which scales the raw estimate by 1 + (L/D) tan(gamma) / cos(sigma)
        sg = float(np.asarray(view.position_m, float) @ u) / float(np.linalg.norm(view.position_m))
        tan_g = sg / math.sqrt(max(1.0 - sg * sg, 1e-12))
        scale = 1.0 + self.lod * tan_g / cs if abs(cs) > 0.3 else 1.0
        w = speed * (float(f @ e) / drag - self.lod * math.sin(sigma)) / scale
        self.last_meas_ms = w
        self.xw_ms = w if self.n == 0 else self.xw_ms + XW_GAIN * (w - self.xw_ms)
        self.sum_ms += w
        self.n += 1


class AimShiftedPredictorCorrector(DeployPredictorCorrectorPolicy):
    """The frozen ``pc`` with a movable aim point (module doc)."""

    def __init__(self, settings=None, name: str = "pc") -> None:
        super().__init__(settings or parse_v1_settings("pc"), name)
        self.aim_shift_m = (0.0, 0.0)

    def reset_episode(self, env) -> None:
        super().reset_episode(env)
        self.frame = np.asarray(env._frame, dtype=float).copy()  # onboard constant
        self.aim_shift_m = (0.0, 0.0)

    def shift_aim(self, down_m: float, cross_m: float) -> None:
        """Aim ``down_m`` / ``cross_m`` [m] from the true target (target frame)."""
        self.aim_shift_m = (float(down_m), float(cross_m))
        self.target = shifted_target(self.frame, down_m, cross_m)
