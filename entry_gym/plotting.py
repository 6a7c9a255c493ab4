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


def _save(fig, path: Path, dpi: int = 110) -> Path:
    """Lay out, write and close a figure; returns its path."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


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
    paths.append(_save(fig, out / "mission_profile.png"))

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
    paths.append(_save(fig, out / "entry.png"))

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
    paths.append(_save(fig, out / "ground_track.png"))
    return paths


def plot_evaluation(out: Path, histories: dict, rows: dict, gate_speed_ms: float,
                    target_altitude_m: float) -> list[Path]:  # fmt: skip
    """Evaluation figures: ``corridors.png`` (altitude against speed), ``bank_histories.png``
    and ``distributions.png`` (J and each term per policy), from per-policy episode histories
    and rows (see ``agents.evaluate``)."""
    plt = _plt()

    specs = list(histories)
    colours = plt.cm.tab10(np.linspace(0, 1, 10))
    paths = []
    fig, ax = plt.subplots(figsize=(9, 6))
    for k, s in enumerate(specs):
        for j, h in enumerate(histories[s][:60]):
            ax.plot(h["speed_ms"] / 1e3, h["altitude_m"] / 1e3, color=colours[k % 10], lw=0.6,
                    alpha=0.5, label=s if j == 0 else None)  # fmt: skip
    ax.axvline(gate_speed_ms / 1e3, color="k", ls="--", lw=0.8)
    ax.plot([gate_speed_ms / 1e3], [target_altitude_m / 1e3], "r*", ms=14,
            label="target at gate")  # fmt: skip
    ax.set_xlabel("air-relative speed [km/s]")
    ax.set_ylabel("altitude [km]")
    ax.invert_xaxis()
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("altitude-speed corridors (first 60 cases per policy)")
    paths.append(_save(fig, out / "corridors.png"))

    fig, ax = plt.subplots(figsize=(9, 5))
    for k, s in enumerate(specs):
        for j, h in enumerate(histories[s][:30]):
            ax.plot(h["time_s"], h["bank_deg"], color=colours[k % 10], lw=0.6, alpha=0.6,
                    label=s if j == 0 else None)  # fmt: skip
    ax.set_xlabel("time since entry interface [s]")
    ax.set_ylabel("bank angle [deg]")
    ax.set_ylim(-185, 185)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("bank histories (first 30 cases per policy)")
    paths.append(_save(fig, out / "bank_histories.png"))

    panels = [("J", 1.0, "J [-]"), ("peak_heat_flux_indicator", 1e-8, "peak rho V^3 [1e8 kg/s^3]"),
              ("peak_drag_load_g", 1.0, "peak drag load [g]"),
              ("abs_altitude_miss_m", 1e-3, "|altitude miss| [km]")]  # fmt: skip
    if any(r["range_miss_m"] > 0 for s in specs for r in rows[s]):
        panels += [("range_miss_m", 1e-3, "landing-site miss [km]"),
                   ("peak_heat_rate_wm2", 1e-4, "peak Sutton-Graves [W/cm^2]")]  # fmt: skip
    ncol = len(panels) // 2
    fig, axes = plt.subplots(2, ncol, figsize=(5.5 * ncol, 8))
    for ax, (key, sc, lab) in zip(axes.flat, panels, strict=True):
        data = [np.array([r[key] for r in rows[s]]) * sc for s in specs]
        ax.boxplot(data, showfliers=True)
        ax.set_xticks(range(1, len(specs) + 1), [s.split("/")[-1] for s in specs], rotation=20,
                      fontsize=8)  # fmt: skip
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle("distributions over the cases")
    paths.append(_save(fig, out / "distributions.png"))
    return paths
