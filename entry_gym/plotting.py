"""Figures (matplotlib, Agg backend, imported lazily): trajectories, corridors, distributions."""

from __future__ import annotations

from pathlib import Path

import numpy as np

PHASE_COLOURS = {0: "tab:blue", 1: "tab:orange", 2: "tab:red", 3: "tab:green"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_trajectory(traj, out_dir: str | Path, title: str = "") -> list[Path]:
    """Write the standard figures of one trajectory; returns their paths.

    ``mission_profile.png``: altitude and inertial speed against time, phases coloured (seed
    Figs 63-64). ``entry.png``: altitude, relative speed, flight-path angle, dynamic pressure,
    drag load and heat-flux indicator against entry time (seed Figs 34-62). ``ground_track.png``.
    """
    from entry_gym.sim.trajectory import PHASE_NAMES

    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cols = traj.columns()
    t = cols["time"][1]
    ph = traj.phase
    paths = []

    fig, axes = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for code, name in enumerate(PHASE_NAMES):
        m = ph == code
        if not np.any(m):
            continue
        for ax, key, scale in ((axes[0], "altitude", 1e-3), (axes[1], "speed_inertial", 1.0)):
            ax.plot(t[m], cols[key][1][m] * scale, ".", ms=2, color=PHASE_COLOURS[code],
                    label=name)  # fmt: skip
    axes[0].set_ylabel("altitude [km]")
    axes[1].set_ylabel("inertial speed [m/s]")
    axes[1].set_xlabel("time [s]")
    axes[0].legend(markerscale=5)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(title or "mission profile")
    fig.tight_layout()
    p = out / "mission_profile.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)

    i0 = traj.entry_index or 0
    te = t[i0:] - t[i0]
    panels = [
        ("altitude", 1e-3, "altitude [km]"),
        ("speed_relative", 1.0, "air-relative speed [m/s]"),
        ("fpa_relative", 1.0, "flight-path angle [deg]"),
        ("dynamic_pressure", 1e-3, "dynamic pressure [kPa]"),
        ("drag_load", 1.0, "drag load [g]"),
        ("heat_flux_indicator", 1e-6, "rho V^3 [10^6 kg/s^3]"),
    ]
    fig, axes = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
    for ax, (key, sc, lab) in zip(axes.flat, panels, strict=True):
        ax.plot(te, cols[key][1][i0:] * sc, color="tab:green")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time since entry interface [s]")
    fig.suptitle((title + ": " if title else "") + "atmospheric entry")
    fig.tight_layout()
    p = out / "entry.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)

    fig, ax = plt.subplots(figsize=(9, 4.5))
    lon = cols["longitude"][1]
    lat = cols["latitude"][1]
    for code, name in enumerate(PHASE_NAMES):
        m = ph == code
        if np.any(m):
            ax.plot(lon[m], lat[m], ".", ms=1.5, color=PHASE_COLOURS[code], label=name)
    ax.set_xlim(-180, 180)
    ax.set_ylim(-90, 90)
    ax.set_xlabel("longitude [deg]")
    ax.set_ylabel("geodetic latitude [deg]")
    ax.grid(alpha=0.3)
    ax.legend(markerscale=6, loc="lower left")
    ax.set_title("ground track")
    fig.tight_layout()
    p = out / "ground_track.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths
