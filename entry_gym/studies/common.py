"""Shared pieces of the seed studies: figure size, Markdown tables, the nominal interface state.

Every figure is a PNG of ``FIG_SIZE_IN`` inches at ``FIG_DPI`` dots per inch (``FIG_PIXELS``),
saved without a tight bounding box so the pixel size is fixed. matplotlib is imported lazily,
inside functions, with the Agg backend.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np

#: [in] width, height of every study figure.
FIG_SIZE_IN = (10.0, 7.0)
#: [dpi] resolution of every study figure.
FIG_DPI = 100
#: (width, height) [px] of every study figure.
FIG_PIXELS = (int(FIG_SIZE_IN[0] * FIG_DPI), int(FIG_SIZE_IN[1] * FIG_DPI))

SIZES = ("full", "small")

#: [m] interface and terminal altitudes of every entry study (seed 5.4, 6.1).
INTERFACE_ALTITUDE_M = 120e3
TERMINAL_ALTITUDE_M = 7e3


def check_size(size: str) -> str:
    if size not in SIZES:
        raise ValueError(f"size={size!r} must be one of {SIZES}")
    return size


def plt():
    """matplotlib.pyplot on the Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as pyplot

    return pyplot


def subplots(nrows: int = 1, ncols: int = 1, **kw):
    """A figure of the fixed study size with a grid of axes."""
    return plt().subplots(nrows, ncols, figsize=FIG_SIZE_IN, dpi=FIG_DPI, **kw)


def save(fig, out_dir: Path, name: str) -> str:
    """Save ``fig`` as ``out_dir/name`` at the fixed size; return the file name."""
    fig.tight_layout()
    path = Path(out_dir) / name
    fig.savefig(path, dpi=FIG_DPI)
    plt().close(fig)
    return name


def md_table(header: list[str], rows: list[list]) -> str:
    """A Markdown table; floats are written with 4 significant digits."""

    def cell(v) -> str:
        if isinstance(v, float):
            if not math.isfinite(v):
                return "-"
            return f"{v:.4g}"
        return str(v).replace("|", "/")

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def figure_md(name: str, caption: str) -> str:
    return f"![{caption}]({name})\n\n*{caption}*\n"


@functools.lru_cache(maxsize=1)
def nominal_interface() -> dict[str, float]:
    """The nominal 120 km interface of the seed ch. 6 mission (``MissionSpec()``, 165 m/s).

    Returns the air-relative speed [m/s], flight-path angle and heading [deg], geodetic
    latitude and longitude [deg] and time [s] of the interface reached by
    ``fly_to_interface(MissionSpec())`` (about 7549 m/s and -2.54 deg).
    """
    from entry_gym.sim import MissionSpec, fly_to_interface, simulate_entry

    res = fly_to_interface(MissionSpec())
    if not res.reached_interface:  # pragma: no cover - the nominal mission is validated
        raise RuntimeError("the nominal mission did not reach the interface")
    st = simulate_entry(res.interface).interface_state()
    return {
        "time_s": st["time_s"],
        "speed_relative_ms": st["speed_relative_ms"],
        "fpa_relative_deg": st["fpa_relative_deg"],
        "heading_relative_deg": st["heading_relative_deg"],
        "latitude_deg": st["latitude_deg"],
        "longitude_deg": st["longitude_deg"],
        "speed_inertial_ms": st["speed_inertial_ms"],
        "fpa_inertial_deg": st["fpa_inertial_deg"],
    }


def interface_state(fpa_deg: float | None = None):
    """The nominal interface EntryState, optionally with another relative FPA [deg]."""
    from entry_gym.sim import EntryState

    n = nominal_interface()
    return EntryState.from_interface(
        altitude_m=INTERFACE_ALTITUDE_M,
        speed_ms=n["speed_relative_ms"],
        fpa_deg=n["fpa_relative_deg"] if fpa_deg is None else fpa_deg,
        heading_deg=n["heading_relative_deg"],
        latitude_deg=n["latitude_deg"],
        longitude_deg=n["longitude_deg"],
        relative=True,
        time_s=n["time_s"],
    )


def fpa_from_state(position_m, velocity_ms) -> float:
    """[deg] geocentric flight-path angle of a velocity at a position."""
    r = np.asarray(position_m, dtype=float)
    v = np.asarray(velocity_ms, dtype=float)
    return math.degrees(math.asin(float(r @ v) / (np.linalg.norm(r) * np.linalg.norm(v))))
