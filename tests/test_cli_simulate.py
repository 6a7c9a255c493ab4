"""``entry-gym simulate``: output files, CSV header units, summary, plots, --help."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest

from entry_gym.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "mission" / "leo400_deboost165.yaml"
REQUIRED_COLUMNS = [
    "altitude", "latitude", "longitude", "speed_inertial", "speed_relative", "fpa_relative",
    "heading_relative", "mach", "density", "dynamic_pressure", "drag_load",
    "heat_flux_indicator", "heat_rate_sutton_graves", "heat_load", "bank", "mass", "downrange",
    "crossrange",
]  # fmt: skip
HEADER = re.compile(r"^([a-z_]+) \[([^\]]+)\]$")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    rc = main(["simulate", "--config", str(CONFIG), "--out", str(out)])
    assert rc == 0
    return out


def test_trajectory_csv_header_has_units_and_required_columns(run_dir):
    with (run_dir / "trajectory.csv").open() as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = list(reader)
    names = []
    for col in header:
        m = HEADER.match(col)
        assert m, f"column {col!r} lacks a [unit]"
        names.append(m.group(1))
    for name in REQUIRED_COLUMNS:
        assert name in names, name
    units = dict(HEADER.match(c).groups() for c in header)
    assert units["altitude"] == "m" and units["speed_relative"] == "m/s"
    assert units["dynamic_pressure"] == "Pa" and units["drag_load"] == "g"
    assert units["latitude"] == "deg" and units["heat_load"] == "J/m^2"
    assert len(rows) > 100
    assert all(len(r) == len(header) for r in rows)
    # last row: the 7 km terminal altitude of the config, entry phase
    last = dict(zip(names, rows[-1], strict=True))
    assert float(last["altitude"]) == pytest.approx(7000.0, abs=1e-3)
    assert last["phase"] == "entry"
    assert float(rows[0][names.index("altitude")]) == pytest.approx(400e3, abs=5e3)


def test_summary_json(run_dir):
    s = json.loads((run_dir / "summary.json").read_text())
    assert s["outcome"] == "terminal_altitude"
    assert s["final_altitude_m"] == pytest.approx(7000.0, abs=1e-6)
    assert s["entry_interface"]["altitude_m"] == pytest.approx(120e3, abs=1e-6)
    assert s["deboost"]["propellant_kg"] == pytest.approx(287.975, abs=1e-3)
    assert s["config"].endswith("leo400_deboost165.yaml")
    assert 0.5 < s["peak_drag_load_g"] < 20.0


def test_three_pngs_non_empty(run_dir):
    pngs = sorted(run_dir.glob("*.png"))
    assert len(pngs) == 3, pngs
    for p in pngs:
        data = p.read_bytes()
        assert len(data) > 5000 and data[:8] == b"\x89PNG\r\n\x1a\n", p


def test_run_metadata_written(run_dir):
    assert (run_dir / "version.txt").read_text().startswith("entry-gym ")
    assert "altitude_km" in (run_dir / "resolved_config.yaml").read_text()


def test_help_mentions_every_option(capsys):
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    sub = next(a for a in build_parser()._subparsers._group_actions[0].choices.items()
               if a[0] == "simulate")[1]  # fmt: skip
    options = [s for a in sub._actions for s in a.option_strings]
    assert {"--config", "--out", "--bank-deg", "--no-plots"} <= set(options)
    for opt in options:
        assert opt in text, opt


def test_bad_config_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("kind: mission\norbit: {altitude_km: 100}\n")
    rc = main(["simulate", "--config", str(bad), "--out", str(tmp_path / "o")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "orbit.altitude_km" in err and str(bad) in err
