"""The oracle (agents/oracle.py): profiles, the search on tiny budgets, the gaps, the commands."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from agents.oracle import (
    BankProfile,
    OracleSettings,
    SequenceProfile,
    _SequenceFamily,
    decode,
    encode,
    evidence,
    fly_profile,
    independent,
    make_env,
    min_load_on_target,
    nominal_start,
    oracle_for_cases,
    oracle_gaps,
    oracle_sha256,
    policy_flight,
    profile_of,
    read_oracle,
    shortest_reach_at_load,
    solve_case,
    start_list,
)
from entry_gym.cli import main
from entry_gym.envs import EntryGuidanceEnv
from entry_gym.envs.dispersions import nominal_case, read_case_file
from entry_gym.errors import InputError

ROOT = Path(__file__).resolve().parents[2]
NOMINAL = ROOT / "agents" / "cases" / "nominal.json"
V1_YAML = ROOT / "configs" / "env" / "entry_guidance_range_v1.yaml"
V1_CASES = ROOT / "agents" / "cases" / "v1_test_200.json"
TINY = OracleSettings(n_knots=4, restarts=1, max_evals=40, refine_knots=0, refine_evals=0,
                      start="random", reach_evals=0)  # fmt: skip


def _profile_of(row: dict) -> BankProfile:
    return BankProfile(tuple(row["knot_speeds_ms"]), tuple(row["knot_bank_deg"]),
                       tuple(row["reversal_speeds_ms"]))  # fmt: skip


def test_profile_bank_and_reversals():
    p = BankProfile((1000.0, 3000.0, 7000.0), (10.0, 50.0, 90.0), (5000.0, 2000.0))
    assert p.bank_deg(7500.0) == 90.0  # held beyond the last knot
    assert p.bank_deg(6000.0) == pytest.approx(80.0)  # before the first reversal: right
    assert p.bank_deg(4000.0) == pytest.approx(-(50.0 + 40.0 * 1000.0 / 4000.0))
    assert p.bank_deg(1500.0) == pytest.approx(20.0)  # after the second: right again
    assert p.bank_deg(500.0) == 10.0


def test_nested_knots_hold_the_coarse_profile():
    """decode -> encode on 2n - 1 knots (every interval halved) keeps the profile exactly."""
    rng = np.random.default_rng(1)
    x = rng.uniform(0.0, 1.0, 6 + 2)
    coarse = np.linspace(1000.0, 7600.0, 6)
    fine = np.linspace(1000.0, 7600.0, 11)
    p1 = decode(x, coarse, 2)
    p2 = decode(encode(p1, fine, 2), fine, 2)
    for v in np.linspace(900.0, 7700.0, 97):
        assert p2.bank_deg(v) == pytest.approx(p1.bank_deg(v), abs=1e-9)


def test_make_env_specs():
    assert make_env("EntryGuidance-v0").range_target_unit_ecef is None
    assert make_env("EntryGuidanceRange-v0").range_target_unit_ecef is not None
    env = make_env(str(ROOT / "configs" / "env" / "entry_guidance_range.yaml"))
    assert env.range_target_unit_ecef is not None
    from entry_gym.envs.entry_guidance_v1 import EntryGuidanceRangeV1Env

    # v1 by YAML, by repository path, by shipped name and by id: the v1 class every time
    for spec in (str(V1_YAML), "configs/env/entry_guidance_range_v1.yaml",
                 "entry_guidance_range_v1", "EntryGuidanceRange-v1"):  # fmt: skip
        env = make_env(spec)
        assert isinstance(env, EntryGuidanceRangeV1Env), spec
        assert env.v1.terminal == "deploy" and env.config.reward.w_deploy > 0
    assert type(make_env("entry_guidance_range")).__name__ == "EntryGuidanceEnv"
    with pytest.raises(InputError, match="--env 'NoSuchEnv-v9'"):
        make_env("NoSuchEnv-v9")
    with pytest.raises(InputError, match="no such env YAML"):
        make_env("missing.yaml")


def test_flown_j_is_the_env_j_exactly():
    """The stored J of the oracle's profile is what the env gives when the profile is replayed
    in a fresh env, bit for bit, and the return of that flight is -J."""
    env = make_env("EntryGuidanceRange-v0")
    row = solve_case(env, nominal_case(), TINY)
    fresh = make_env("EntryGuidanceRange-v0")
    info = fly_profile(fresh, nominal_case(), _profile_of(row))
    assert info["J"] == row["J"]
    for k in ("heat", "load", "miss", "range", "failure", "range_miss_m"):
        assert info[k] == row[k]
    assert row["evaluations"] >= 40


def test_reversal_inside_a_cycle_is_continuous():
    """Moving a reversal by 2 m/s moves the landing point by far less than one cycle's worth
    (a whole-cycle staircase jumps by hundreds of metres at 6 km/s)."""
    env = make_env("EntryGuidanceRange-v0")
    xr = []
    for r in np.arange(6000.0, 6040.0, 2.0):
        p = BankProfile((1000.0, 7600.0), (60.0, 60.0), (float(r),))
        xr.append(fly_profile(env, nominal_case(), p)["range_crossrange_m"])
    steps = np.abs(np.diff(xr))
    assert np.max(steps) < 60.0  # about one cycle (~30 m/s of speed) moves it ~700 m
    assert abs(xr[-1] - xr[0]) > 200.0  # and the reversal speed does move it


def test_finds_the_known_optimum_of_a_miss_only_cost():
    """With the heat and load weights at zero, J is the gate-altitude miss / 1 km, and a zero
    miss is reachable (fixed banks span 28.2 km at 0 deg to 24.4 km at 90 deg): the optimum
    is J = 0, and a small search gets within 20 m of it."""
    env = EntryGuidanceEnv(reward={"w_heat": 0.0, "w_load": 0.0})
    row = solve_case(env, nominal_case(), OracleSettings(n_knots=3, restarts=1, max_evals=150,
                                                         refine_knots=0, refine_evals=0,
                                                         start="random"))  # fmt: skip
    assert row["outcome"] == "gate"
    assert row["J"] < 0.02 and row["abs_altitude_miss_m"] < 20.0


def test_beats_the_best_fixed_bank_and_reports_convergence():
    env = make_env("EntryGuidance-v0")
    fixed = []
    for b in range(0, 181, 15):
        fixed.append(fly_profile(env, nominal_case(), BankProfile((1000.0, 8000.0), (b, b)))["J"])
    st = OracleSettings(n_knots=4, restarts=2, max_evals=60, refine_knots=3, refine_evals=30)
    row = solve_case(env, nominal_case(), st)
    assert row["J"] <= min(fixed)
    assert len(row["J_restarts"]) == 2 and row["J_coarse"] == min(row["J_restarts"])
    assert row["restart_spread"] == pytest.approx(
        (max(row["J_restarts"]) - min(row["J_restarts"])) / min(row["J_restarts"])
    )
    # the finer family holds the coarse optimum and its search starts there: never worse
    assert row["J_refined"] <= row["J_coarse"] and row["refine_gain"] >= 0.0
    assert row["n_knots"] in (4, 7) and row["J"] == min(row["J_coarse"], row["J_refined"])
    assert row["restarts_agree"] == 1 + (row["restart_spread"] <= 0.005)
    assert row["converged"] == (row["refine_gain"] < 0.005 and row["restart_spread"] <= 0.005)


def test_ipop_two_stage_and_nominal_start_budgets():
    """IPOP: restart r runs max_evals * growth**r episodes (its population grown alike); the
    two-stage search adds its reversal-only runs; start="nominal" solves the nominal case
    first and starts the first restart there, so that restart is never worse than the
    nominal optimum's profile flown on this case."""
    env = make_env("EntryGuidanceRange-v0")
    st = OracleSettings(n_knots=3, n_reversals=1, restarts=2, max_evals=20, refine_knots=0,
                        refine_evals=0, reach_evals=0, popsize_growth=2.0,
                        reversal_evals=12)  # fmt: skip
    row = solve_case(env, nominal_case(), st)
    # each CMA-ES run stops after the generation that reaches its budget (+ its start point)
    assert 20 + 40 + 2 * 12 <= row["evaluations"] <= 20 + 40 + 2 * 12 + 2 * 10 + 2 * 12 + 4
    nom = nominal_start(env, OracleSettings(**{**st.__dict__, "start": "nominal"}))
    j_nom = fly_profile(env, nominal_case(), profile_of(nom.start_profile))["J"]
    row2 = solve_case(env, nominal_case(), nom)
    assert row2["J_restarts"][0] <= j_nom  # the first restart started from it
    with pytest.raises(InputError, match="start_profile"):
        OracleSettings(start="profile")


def test_settings_are_validated():
    with pytest.raises(InputError, match="--knots 1"):
        OracleSettings(n_knots=1)
    with pytest.raises(InputError, match="--start 'best'"):
        OracleSettings(start="best")
    with pytest.raises(InputError, match="--start 'best'"):
        OracleSettings(start="pc,best")
    with pytest.raises(InputError, match="--reversals -1"):
        OracleSettings(n_reversals=-1)
    with pytest.raises(InputError, match="--sequence-knots 1"):
        OracleSettings(sequence_knots=1)
    with pytest.raises(InputError, match="--start-oracle"):
        OracleSettings(start="oracle")
    with pytest.raises(InputError, match="--start-sigma 0.0"):
        OracleSettings(start_sigma=0.0)
    for bad in (0.0, -1e-3, math.nan, math.inf, "1e-3"):
        with pytest.raises(InputError, match="--tolfun"):
            OracleSettings(tolfun=bad)
    for bad in (0.0, 1.5, math.nan):
        with pytest.raises(InputError, match="--refine-sigma"):
            OracleSettings(refine_sigma=bad)
    for bad in (-1, 2.5, True):
        with pytest.raises(InputError, match="--candidate-evals"):
            OracleSettings(candidate_evals=bad)
    assert start_list(" pc:informed=true, pc ,oracle,") == ["pc:informed=true", "pc", "oracle"]


# ------------------------------------------------------------------------ policy-flight starts
def test_sequence_profile_replays_and_shifts():
    """A SequenceProfile with no offset and no shift gives back every base command exactly; a
    shift moves one reversal by whole cycles (and blends a part cycle); an offset changes
    magnitudes only; the finer offset family (intervals halved) holds the coarse profile."""
    base = (0.0, 0.0, -20.0, -30.0, -30.0, 40.0, 50.0, 50.0, -60.0, -60.0)
    p = SequenceProfile(base, 1.0)
    assert p.base_reversals() == [5, 8]
    assert [p.bank_deg(k) for k in range(len(base))] == list(base)
    assert p.bank_deg(25) == -60.0  # held after the last cycle
    later = SequenceProfile(base, 1.0, (), (), (2.0, 0.0))
    assert [later.bank_deg(k) for k in (4, 5, 6, 7)] == [-30.0, -40.0, -50.0, 50.0]
    half = SequenceProfile(base, 1.0, (), (), (-0.5, 0.0))  # half of cycle 4 on the new side
    assert half.bank_deg(4) == pytest.approx(0.0) and half.bank_deg(5) == 40.0
    off = SequenceProfile(base, 1.0, (0.0, 9.0), (5.0, 5.0), (0.0, 0.0))
    assert [off.bank_deg(k) for k in (1, 3, 5, 9)] == [-5.0, -35.0, 45.0, -65.0]
    fam = _SequenceFamily(p, 4)
    assert fam.dim == 4 + 2
    assert fam.decode(np.full(fam.dim, 0.5)).bank_deg(3) == -30.0
    x = np.random.default_rng(0).uniform(0.2, 0.8, fam.dim)
    coarse = fam.decode(x)
    fine = fam.finer(3)
    p2 = fine.decode(fine.encode(coarse))
    for k in range(12):
        assert p2.bank_deg(k) == pytest.approx(coarse.bank_deg(k), abs=1e-9)


@pytest.mark.parametrize(
    "env_id, spec", [("EntryGuidanceRange-v0", "pc"), ("EntryGuidanceRange-v1", "pc:informed=true")]
)
def test_policy_flight_replays_to_the_policy_j(env_id, spec):
    """A policy's flight stored as a SequenceProfile, replayed open loop, gives the J that
    ``evaluate``'s episode loop gives for the policy, bit for bit."""
    from agents.episodes import run_episode
    from agents.policies import make_policy

    env = make_env(env_id)
    case = nominal_case() if env_id.endswith("v0") else read_case_file(V1_CASES)[0][0]
    seq, info = policy_flight(env, case, spec)
    row, _ = run_episode(env, make_policy(spec, env.config), case)
    assert info["J"] == row["J"]
    assert fly_profile(make_env(env_id), case, seq)["J"] == row["J"]


def test_start_from_a_policy_flight_never_worsens_j():
    """Restarts from the PC's flight and from a fixed bank (v0-range nominal case, a tiny
    budget): each restart's start J is that policy's own J, no restart ends above its start,
    the oracle's J is at most the best policy's, and the stored profile replays to it."""
    env = make_env("EntryGuidanceRange-v0")
    st = OracleSettings(n_knots=3, restarts=3, max_evals=12, refine_knots=2, refine_evals=10,
                        reach_evals=0, start="pc,fixed:45", sequence_knots=3)  # fmt: skip
    row = solve_case(env, nominal_case(), st)
    assert row["start_kinds"] == ["pc", "fixed:45", "random"]
    j_pc = run_policy_j(env, "pc")
    assert row["J_policies"][:2] == row["J_starts"][:2] == [j_pc, run_policy_j(env, "fixed:45")]
    assert row["J_policies"][2] is None
    for j, j0 in zip(row["J_restarts"], row["J_starts"], strict=True):
        assert j <= j0
    assert row["J"] <= min(row["J_policies"][:2]) and row["J"] <= j_pc
    assert row["J"] == min(row["J_coarse"], row["J_refined"])
    info = fly_profile(make_env("EntryGuidanceRange-v0"), nominal_case(), profile_of(row))
    assert info["J"] == row["J"]
    if row["profile_kind"] == "sequence":
        assert row["best_start"] in ("pc", "fixed:45") and row["knot_speeds_ms"] == []


def run_policy_j(env, spec: str) -> float:
    from agents.episodes import run_episode
    from agents.policies import make_policy

    return run_episode(env, make_policy(spec, env.config), nominal_case())[0]["J"]


def test_oracle_start_resume_and_flag_errors(tmp_path, capsys):
    """--start oracle takes the stored profile of the same case (its J is the start's J);
    --resume keeps the solved cases and solves the rest; bad --start values, a --start-oracle
    of other cases and --resume with other settings fail with exit 2 naming the flag."""
    from entry_gym.envs.dispersions import write_case_file

    two = write_case_file(tmp_path / "two.json", read_case_file(NOMINAL)[0] * 2, {})
    base = ["oracle", "--env", "EntryGuidanceRange-v0", "--knots", "3", "--restarts", "1",
            "--max-evals", "10", "--refine-evals", "0", "--no-progress"]  # fmt: skip
    first = tmp_path / "first"
    assert main([*base, "--cases", str(NOMINAL), "--out", str(first)]) == 0
    j_first = read_oracle(first)[0][0]["J"]
    res = tmp_path / "res"
    cmd = [*base, "--cases", str(two), "--out", str(res), "--resume", "--start",
           "oracle,random", "--start-oracle", str(first)]  # fmt: skip
    assert main([*cmd, "--n-cases", "1"]) == 0  # case 1 of two.json: not in --start-oracle
    row0 = read_oracle(res)[0][0]
    assert row0["start_kinds"] == ["oracle", "random"] and row0["J_starts"][0] == j_first
    assert row0["J"] <= j_first
    capsys.readouterr()
    assert main(cmd) == 2  # case 1 is not solved in --start-oracle: refused before any work
    assert "--start-oracle" in capsys.readouterr().err
    cmd2 = [*base, "--cases", str(two), "--out", str(res), "--resume"]
    before = {f.name: f.read_bytes() for f in res.iterdir() if f.is_file()}
    assert "manifest.json" in before
    assert main(cmd2) == 2  # other settings than the stored run
    assert "--resume" in capsys.readouterr().err
    # refused: the finished folder is left exactly as it was (manifest, command, version)
    assert {f.name: f.read_bytes() for f in res.iterdir() if f.is_file()} == before
    two_first = tmp_path / "two_first"
    assert main([*base, "--cases", str(two), "--out", str(two_first)]) == 0
    cmd3 = [*base, "--cases", str(two), "--out", str(res), "--resume", "--start",
            "oracle,random", "--start-oracle", str(two_first)]  # fmt: skip
    assert main(cmd3) == 2  # its settings (another --start-oracle) differ from res's
    capsys.readouterr()
    res2 = tmp_path / "res2"
    cmd4 = [*base, "--cases", str(two), "--out", str(res2), "--resume"]
    assert main([*cmd4, "--n-cases", "1"]) == 0
    kept = read_oracle(res2)[0][0]
    assert main(cmd4) == 0  # resumed: case 0 kept as stored, case 1 solved
    rows = read_oracle(res2)[0]
    assert [r["case_index"] for r in rows] == [0, 1] and rows[0] == kept
    assert (res2 / "manifest.json").is_file()
    for bad, flag in ((["--start", "nosuch"], "--start"),
                      (["--start", "pc:nosuch=1"], "--start"),
                      (["--start", "oracle"], "--start-oracle"),
                      (["--sequence-knots", "1"], "--sequence-knots"),
                      (["--tolfun", "0"], "--tolfun"),
                      (["--tolfun", "nan"], "--tolfun"),
                      (["--candidate-evals", "-1"], "--candidate-evals"),
                      (["--refine-sigma", "0"], "--refine-sigma"),
                      (["--reversals", "-1"], "--reversals")):  # fmt: skip
        assert main([*base, "--cases", str(NOMINAL), "--out", str(tmp_path / "bad"),
                     *bad]) == 2, bad  # fmt: skip
        assert f"error: {flag}" in capsys.readouterr().err, bad
        assert not (tmp_path / "bad").exists()


# ------------------------------------------------------------------------ v1
def test_v1_oracle_runs_and_its_j_is_the_env_j(tmp_path):
    """On EntryGuidanceRange-v1 (navigation error, winds, actuator, navigated deploy trigger)
    the command runs on a case of the v1 test set (first restart from the onboard
    predictor-corrector's flight); the stored J and terms are those of the
    returned profile replayed in a fresh env, and the navigation floor is that flight's."""
    from entry_gym.envs.dispersions import read_case_file, write_case_file

    one = write_case_file(tmp_path / "v1_one.json", read_case_file(V1_CASES)[0][:1], {})
    out = tmp_path / "orc1"
    rc = main(["oracle", "--env", str(V1_YAML), "--cases", str(one),
               "--out", str(out), "--knots", "3", "--reversals", "1", "--restarts", "1",
               "--max-evals", "12", "--refine-evals", "0", "--start", "pc",
               "--no-progress"])  # fmt: skip
    assert rc == 0
    data = json.loads((out / "oracle.json").read_text())
    row = data["rows"][0]
    fresh = make_env("EntryGuidanceRange-v1")
    info = fly_profile(fresh, data["meta"]["cases_values"][0], profile_of(row))
    assert info["J"] == row["J"]
    for k in ("heat", "load", "deploy", "heat_load", "bank", "violation", "deploy_miss_m",
              "peak_crew_load_g"):  # fmt: skip
        assert info[k] == row[k], k
    assert row["nav_floor_m"] == info["nav_deploy_position_error_m"] > 0.0
    header = (out / "oracle.csv").read_text().splitlines()[0].split(",")
    assert {"deploy", "deploy_miss_m", "nav_floor_m", "violated"} <= set(header)
    summary = json.loads((out / "summary.json").read_text())["summary"]
    assert summary["nav_floor_m"]["mean"] == row["nav_floor_m"]
    ev = tmp_path / "ev1"
    rc = main(["evaluate", "--env", str(V1_YAML), "--policy", "fixed:45", "--cases",
               str(one), "--out", str(ev), "--oracle", str(out),
               "--no-plots", "--no-progress"])  # fmt: skip
    assert rc == 0
    gaps = json.loads((ev / "summary.json").read_text())["oracle"]
    assert gaps["miss_key"] == "deploy_miss_m"
    assert set(gaps["policies"]["fixed:45"]["term_gap_mean"]) >= {"deploy", "violation"}


def test_reachability_searches_meet_their_constraints():
    """The feasibility study's searches (benchmarks/v1_reachability.py) on a tiny budget: a
    feasible answer meets its constraint when replayed, and the replayed flight is what is
    reported; the answer is never worse than lift-up where lift-up is feasible."""
    env = make_env("EntryGuidanceRange-v1")
    lift = BankProfile((1000.0, 8000.0), (0.0, 0.0))
    # the first chain starts at lift-up (feasible below its own load + 1 g): a tiny budget
    # still has a feasible flight to report
    st = OracleSettings(n_knots=3, n_reversals=1, restarts=1, max_evals=12,
                        start_profile=lift.to_json())  # fmt: skip
    lift_up = fly_profile(env, nominal_case(), lift)
    res = shortest_reach_at_load(env, nominal_case(), st, load_g=lift_up["peak_crew_load_g"] + 1)
    assert res.feasible and res.evaluations >= 3 * 12
    info = fly_profile(env, nominal_case(), res.profile)
    assert res.value == info["deploy_downrange_m"] == res.deploy_downrange_m
    assert res.peak_crew_load_g == info["peak_crew_load_g"] <= lift_up["peak_crew_load_g"] + 1
    assert res.value <= lift_up["deploy_downrange_m"]
    res2 = min_load_on_target(env, nominal_case(), st, miss_m=1e7)  # any flight is feasible
    assert res2.feasible and res2.value == res2.peak_crew_load_g
    res3 = min_load_on_target(env, nominal_case(), st, miss_m=0.0)  # nothing lands exactly
    assert not res3.feasible and math.isnan(res3.value)


# ------------------------------------------------------------------------ shipped oracles
SHIPPED = {  # folder: (case file, number of solved cases, the first ones of the file)
    "EntryGuidance-v0_dispersed_200_200": ("dispersed_200.json", 200),
    "EntryGuidanceRange-v0_dispersed_200_50": ("dispersed_200.json", 50),
    "EntryGuidanceRange-v1_v1_test_200_50": ("v1_test_200.json", 50),
}


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_oracles_match_their_cases_and_replay(name):
    """Each shipped oracle folder: its solved cases, the first ones of its shipped case file
    (so ``evaluate --oracle`` on that file pairs them), an intact manifest, a protected
    folder, and its first case's profile replayed in the named env gives the stored J."""
    import agents.cli  # noqa: F401  (registers the shipped folders as protected)
    from entry_gym.envs.dispersions import read_case_file
    from entry_gym.outdir import protected_root, verify_manifest

    folder = ROOT / "agents" / "oracles" / name
    verify_manifest(folder, "oracle")
    assert protected_root(folder) is not None
    rows, meta = read_oracle(folder)
    case_file, n_cases = SHIPPED[name]
    assert Path(meta["cases"]).name == case_file
    cases = read_case_file(ROOT / "agents" / "cases" / case_file)[0]
    assert [int(r["case_index"]) for r in rows] == list(range(n_cases))
    assert oracle_for_cases(folder, cases) == rows
    info = fly_profile(make_env(meta["env"]), cases[0], profile_of(rows[0]))
    assert info["J"] == pytest.approx(rows[0]["J"], rel=1e-9)
    for r in rows:  # a start is a candidate: no case above its best start or restart (but
        if "J_starts" in r:  # for the replay's last bits, which --extend ties within 1e-9)
            bound = min(*r["J_starts"], *r["J_restarts"]) * (1 + 1e-9)
            assert r["J"] <= bound


def test_shipped_v1_oracle_is_below_the_informed_pc():
    """The shipped v1 oracle lies below the informed predictor-corrector flown now (the
    clairvoyant oracle bounds the information bound) on its first cases, and its stored
    profile replays to its stored J (the env is deterministic for a case; to 1e-12 across
    machines: another CPU's libm rounds a few last bits differently)."""
    from agents.episodes import run_episode
    from agents.policies import make_policy

    rows, meta = read_oracle(ROOT / "agents" / "oracles" / "EntryGuidanceRange-v1_v1_test_200_50")
    env = make_env(meta["env"])
    cases = read_case_file(V1_CASES)[0]
    for i in range(3):
        row, _ = run_episode(env, make_policy("pc:informed=true", env.config), cases[i])
        assert rows[i]["J"] < row["J"]
        replay = fly_profile(env, cases[i], profile_of(rows[i]))["J"]
        assert replay == pytest.approx(rows[i]["J"], rel=1e-12)


# ------------------------------------------------------------------------ gaps by hand
def _r(j, heat, load, miss, rng, range_miss, alt_miss=0.0):
    return {"J": j, "heat": heat, "load": load, "miss": miss, "range": rng, "failure": 0.0,
            "range_miss_m": range_miss, "abs_altitude_miss_m": alt_miss}  # fmt: skip


def test_gaps_by_hand():
    oracle = [
        {**_r(2.0, 1.0, 0.5, 0.1, 0.4, 2000.0), "case_index": 0, "reach_miss_m": None},
        {**_r(4.0, 1.0, 1.0, 1.0, 1.0, 5000.0), "case_index": 1, "reach_miss_m": None},
        {**_r(5.0, 1.0, 1.0, 0.0, 3.0, 15000.0), "case_index": 2, "reach_miss_m": 12000.0},
    ]
    rows = {
        "a": [_r(3.0, 1.5, 0.5, 0.2, 0.8, 4000.0), _r(4.0, 1.0, 1.0, 1.0, 1.0, 5000.0),
              _r(10.0, 1.0, 1.0, 0.0, 8.0, 40000.0)],
        "b": [_r(2.2, 1.0, 0.6, 0.2, 0.4, 2000.0), _r(6.0, 2.0, 1.0, 1.0, 2.0, 11000.0),
              _r(7.5, 1.0, 1.5, 0.0, 5.0, 25000.0)],
    }  # fmt: skip
    g = oracle_gaps(rows, oracle)
    a = g["policies"]["a"]
    # ratios 1.5, 1.0, 2.0
    assert a["J_ratio"]["mean"] == pytest.approx(1.5)
    assert a["J_ratio"]["median"] == pytest.approx(1.5)
    assert a["J_ratio"]["max"] == pytest.approx(2.0)
    assert a["J_ratio"]["p90"] == pytest.approx(1.5 + 0.8 * 0.5)  # linear percentile
    assert a["J_gap_mean"] == pytest.approx((1.0 + 0.0 + 5.0) / 3)
    assert a["term_gap_mean"]["heat"] == pytest.approx(0.5 / 3)
    assert a["term_gap_mean"]["range"] == pytest.approx((0.4 + 0.0 + 5.0) / 3)
    b = g["policies"]["b"]  # ratios 1.1, 1.5, 1.5
    assert b["J_ratio"]["mean"] == pytest.approx(4.1 / 3)
    assert b["term_gap_mean"]["load"] == pytest.approx((0.1 + 0.0 + 0.5) / 3)
    # only case 2 is missed by more than 10 km by every policy; the oracle's own best miss
    # there (its min-miss run) is 12 km: out of reach
    assert [u["case_index"] for u in g["unreached"]] == [2]
    u = g["unreached"][0]
    assert u["oracle_miss_m"] == 15000.0 and u["reachable"] is False
    oracle[2]["reach_miss_m"] = 8000.0
    assert oracle_gaps(rows, oracle)["unreached"][0]["reachable"] is True


def test_gaps_use_only_the_cases_the_oracle_solved():
    oracle = [{**_r(2.0, 1.0, 0.5, 0.1, 0.4, 2000.0), "case_index": 1, "reach_miss_m": None}]
    rows = {"a": [_r(9.0, 1, 1, 1, 1, 1.0), _r(3.0, 1.5, 0.5, 0.2, 0.8, 4000.0)]}
    g = oracle_gaps(rows, oracle)
    assert g["policies"]["a"]["n_cases"] == 1
    assert g["policies"]["a"]["J_ratio"]["mean"] == pytest.approx(1.5)


# ------------------------------------------------------------------------ commands
def test_oracle_and_evaluate_oracle_commands(tmp_path, capsys):
    out = tmp_path / "orc"
    rc = main(["oracle", "--env", "EntryGuidance-v0", "--cases", str(NOMINAL), "--out", str(out),
               "--knots", "3", "--restarts", "1", "--max-evals", "20", "--refine-evals", "0",
               "--no-progress"])  # fmt: skip
    assert rc == 0
    for f in ("oracle.csv", "oracle.json", "summary.json", "summary.md", "command.txt",
              "version.txt"):  # fmt: skip
        assert (out / f).is_file(), f
    data = json.loads((out / "oracle.json").read_text())
    row = data["rows"][0]
    assert data["meta"]["env"] == "EntryGuidance-v0" and data["meta"]["settings"]["n_knots"] == 3
    assert "oracle" in (out / "command.txt").read_text()
    header = (out / "oracle.csv").read_text().splitlines()[0].split(",")
    assert {"J", "heat", "load", "miss", "knot_bank_deg", "J_restarts", "refine_gain"} <= set(
        header
    )
    ev = tmp_path / "ev"
    rc = main(["evaluate", "--policy", "fixed:45", "--cases", str(NOMINAL), "--out", str(ev),
               "--oracle", str(out), "--no-plots", "--no-progress"])  # fmt: skip
    assert rc == 0
    summary = json.loads((ev / "summary.json").read_text())
    gap = summary["oracle"]["policies"]["fixed:45"]
    j45 = summary["fixed:45"]["J"]["mean"]
    assert gap["J_ratio"]["mean"] == pytest.approx(j45 / row["J"], rel=1e-12)
    assert "Against the oracle" in (ev / "summary.md").read_text()
    assert math.isfinite(gap["term_gap_mean"]["load"])


def test_evaluate_oracle_on_other_cases_is_refused(tmp_path, capsys):
    out = tmp_path / "orc"
    main(["oracle", "--env", "EntryGuidance-v0", "--cases", str(NOMINAL), "--out", str(out),
          "--knots", "2", "--restarts", "1", "--max-evals", "10", "--refine-evals", "0",
          "--no-progress"])  # fmt: skip
    rc = main(["evaluate", "--policy", "fixed:45", "--episodes", "1", "--seed", "3", "--out",
               str(tmp_path / "ev"), "--oracle", str(out), "--no-plots",
               "--no-progress"])  # fmt: skip
    assert rc == 2
    assert "--oracle" in capsys.readouterr().err
    rc = main(["evaluate", "--policy", "fixed:45", "--cases", str(NOMINAL), "--out",
               str(tmp_path / "ev2"), "--oracle", str(tmp_path / "none"), "--no-plots",
               "--no-progress"])  # fmt: skip
    assert rc == 2


def test_start_list_keeps_a_policy_spec_with_several_settings_whole():
    from agents.oracle import start_list

    assert start_list("pc:informed=true,sigma1_deg=40,random") == [
        "pc:informed=true,sigma1_deg=40", "random"]  # fmt: skip
    assert start_list("random, nominal,,oracle") == ["random", "nominal", "oracle"]
    assert start_list("pc,pc:load_limit_g=3.5,k_filter_gain=0.5") == [
        "pc", "pc:load_limit_g=3.5,k_filter_gain=0.5"]  # fmt: skip
    assert start_list("sigma1_deg=40") == ["sigma1_deg=40"]  # no spec before it: refused later


# ------------------------------------------------------------------------ convergence evidence
def test_convergence_counts_independent_restarts_only():
    """Agreement counts only independent restarts: each random one and the first fixed start
    (nominal or profile: both start at start_profile, so they count once together); a
    restart from the case's earlier oracle or from a policy's flight, or a second one from
    the fixed start, is a candidate only."""
    assert independent(["oracle", "nominal", "random", "nominal", "pc", "random", "profile"]) == [
        False, True, True, False, False, True, False]  # fmt: skip
    assert independent(["profile", "nominal"]) == [True, False]
    # the best from the earlier oracle, one random restart beside it: one independent agrees
    e = evidence([2.0, 2.009, 3.0], ["oracle", "random", "nominal"], 0.0)
    assert e["restarts_agree"] == 1 and not e["converged"]
    assert e["agree_gap"] == pytest.approx(0.5) and e["restart_spread"] == pytest.approx(0.5)
    # the same J from the earlier oracle, a policy flight and a repeated nominal start: no
    # evidence beyond the first nominal one
    e = evidence([2.0, 2.0, 2.0, 2.0], ["oracle", "pc", "nominal", "nominal"], 0.0)
    assert e["restarts_agree"] == 1 and e["agree_gap"] is None and not e["converged"]
    # two independent restarts within 0.5 % of the best (which is neither of them)
    e = evidence([2.0, 2.0099, 2.0, 5.0], ["random", "random", "pc", "nominal"], 0.001)
    assert e["restarts_agree"] == 2 and e["converged"]
    assert e["agree_gap"] == pytest.approx(0.00495)
    # 0.5 % is the bound: just beyond it they do not agree; the finer knots must gain < 0.5 %
    assert not evidence([2.0, 2.0101], ["random", "random"], 0.0)["converged"]
    assert not evidence([2.0, 2.0], ["random", "nominal"], 0.005)["converged"]
    assert not evidence([2.0, 2.0], ["random", "nominal"], None)["converged"]


def test_solve_case_evidence_and_ipop_by_random_restart():
    """solve_case's row carries the evidence of its restarts (two restarts from the same
    given profile count once); IPOP grows the random restarts only (the first random one
    keeps max_evals); --tolfun ends a run before its cap once J stops moving."""
    env = make_env("EntryGuidanceRange-v0")
    prof = {"knot_speeds_ms": [1000.0, 7500.0], "knot_bank_deg": [60.0, 60.0],
            "reversal_speeds_ms": [5000.0]}  # fmt: skip
    st = OracleSettings(n_knots=3, n_reversals=1, restarts=3, max_evals=20, refine_knots=2,
                        refine_evals=10, reach_evals=0, start="profile,profile",
                        start_profile=prof, popsize_growth=2.0)  # fmt: skip
    row = solve_case(env, nominal_case(), st)
    assert row["start_kinds"] == ["profile", "profile", "random"]
    e = evidence(row["J_restarts"], row["start_kinds"], row["refine_gain"])
    assert {k: row[k] for k in e} == e
    assert row["restarts_agree"] <= 2 and row["agree_gap"] is not None
    # 3 runs capped at 20 (population 8: 24 each, + the start point) and the finer run (10)
    assert row["evaluations"] <= 3 * 25 + 10 + 1 + 16
    loose = OracleSettings(
        n_knots=3,
        n_reversals=1,
        restarts=1,
        max_evals=2000,
        refine_knots=0,
        refine_evals=0,
        reach_evals=0,
        tolfun=10.0,
    )
    assert solve_case(env, nominal_case(), loose)["evaluations"] < 500  # cap 2000
    # a restart from a known point (a policy's flight) with --candidate-evals 0: the flight
    # alone is a candidate; it is no evidence, so one random restart cannot converge
    cand = OracleSettings(n_knots=3, n_reversals=1, restarts=2, max_evals=12, refine_knots=2,
                          refine_evals=6, reach_evals=0, start="fixed:45", candidate_evals=0,
                          sequence_knots=3)  # fmt: skip
    row = solve_case(env, nominal_case(), cand)
    assert row["J_restarts"][0] == row["J_starts"][0] == row["J_policies"][0]
    assert row["restarts_agree"] <= 1 and row["agree_gap"] is None and not row["converged"]


def test_resume_of_a_folder_older_than_a_setting(tmp_path):
    """A folder written before a setting existed resumes under that setting's default (its
    finished case kept), and is refused under another value."""
    from entry_gym.envs.dispersions import write_case_file

    two = write_case_file(tmp_path / "two.json", read_case_file(NOMINAL)[0] * 2, {})
    out = tmp_path / "o"
    cmd = ["oracle", "--env", "EntryGuidance-v0", "--cases", str(two), "--knots", "2",
           "--restarts", "1", "--max-evals", "10", "--refine-evals", "0", "--no-progress",
           "--out", str(out), "--resume"]  # fmt: skip
    assert main([*cmd, "--n-cases", "1"]) == 0
    data = json.loads((out / "oracle.json").read_text())
    del data["meta"]["settings"]["tolfun"]  # as written before --tolfun existed
    (out / "oracle.json").write_text(json.dumps(data))
    kept = data["rows"][0]
    assert main([*cmd, "--tolfun", "0.5"]) == 2
    assert main(cmd) == 0
    rows = read_oracle(out)[0]
    assert [r["case_index"] for r in rows] == [0, 1] and rows[0] == kept


def test_resume_refuses_another_algorithm_version_or_start_oracle_content(tmp_path, capsys):
    """A folder of the earlier search (no algorithm_version: version 1, whose evidence
    columns counted every restart) is not resumed into; nor is a run whose --start-oracle
    folder changed content under the same path."""
    from entry_gym.envs.dispersions import write_case_file

    two = write_case_file(tmp_path / "two.json", read_case_file(NOMINAL)[0] * 2, {})
    base = ["oracle", "--env", "EntryGuidance-v0", "--cases", str(two), "--knots", "2",
            "--restarts", "1", "--max-evals", "10", "--refine-evals", "0",
            "--no-progress"]  # fmt: skip
    old = tmp_path / "old"
    assert main([*base, "--out", str(old), "--resume", "--n-cases", "1"]) == 0
    data = json.loads((old / "oracle.json").read_text())
    assert data["meta"]["algorithm_version"] == 3
    del data["meta"]["algorithm_version"]
    (old / "oracle.json").write_text(json.dumps(data))
    capsys.readouterr()
    assert main([*base, "--out", str(old), "--resume"]) == 2
    assert "algorithm version" in capsys.readouterr().err
    # a start oracle: the first run's folder (solved both cases)
    start = tmp_path / "start"
    assert main([*base, "--out", str(start)]) == 0
    cmd = [*base, "--start", "oracle", "--start-oracle", str(start), "--candidate-evals", "0",
           "--out", str(tmp_path / "o"), "--resume"]  # fmt: skip
    assert main([*cmd, "--n-cases", "1"]) == 0
    meta = read_oracle(tmp_path / "o")[1]
    assert meta["start_oracle_sha256"] == oracle_sha256(start)
    d = json.loads((start / "oracle.json").read_text())
    d["rows"][1]["J"] += 1.0  # the same path, another content
    (start / "oracle.json").write_text(json.dumps(d, indent=1))
    capsys.readouterr()
    assert main(cmd) == 2
    assert "--start-oracle content" in capsys.readouterr().err


def test_evaluate_refuses_an_oracle_of_another_env(tmp_path, capsys):
    """J / J_oracle only means something against the oracle of the same env family."""
    rc = main(["evaluate", "--env", "entry_guidance_range", "--cases", "dispersed_200",
               "--policy", "fixed:30", "--oracle",
               str(ROOT / "agents" / "oracles" / "EntryGuidance-v0_dispersed_200_200"),
               "--out", str(tmp_path / "e"), "--no-plots", "--no-progress"])  # fmt: skip
    assert rc == 2
    err = capsys.readouterr().err
    assert "solved on env 'EntryGuidance-v0' (gate), not on this --env (range" in err


def test_v1_oracle_accepts_the_predicted_miss_env_and_refuses_another_preset():
    """The predicted-miss entries are observation only (same physics, cases and J), so the
    v1 oracle serves ``entry_guidance_range_v1_predicted``; a v1 preset that changes the
    flight (the MSIS atmosphere) is still refused."""
    from agents.oracle import check_oracle_env
    from entry_gym.config import load_config

    folder = ROOT / "agents" / "oracles" / "EntryGuidanceRange-v1_v1_test_200_50"
    env_dir = ROOT / "configs" / "env"
    check_oracle_env(folder, load_config(env_dir / "entry_guidance_range_v1_predicted.yaml", "env"))
    with pytest.raises(InputError, match="not on this --env"):
        check_oracle_env(folder, load_config(env_dir / "entry_guidance_range_v1_msis.yaml", "env"))


@pytest.mark.parametrize("seed", ["-1"])
def test_oracle_refuses_a_negative_seed(tmp_path, capsys, seed):
    rc = main(["oracle", "--env", "EntryGuidance-v0", "--cases", str(NOMINAL), "--seed", seed,
               "--out", str(tmp_path / "o"), "--no-progress"])  # fmt: skip
    assert rc == 2
    assert "--seed -1 must be an integer >= 0" in capsys.readouterr().err


def test_ipop_grows_each_random_restart_and_no_other(monkeypatch):
    """With --popsize-growth 2 the i-th random restart gets 2**i times the population and
    the budget of the first; a fixed start keeps cma's default population and max_evals; a
    zero candidate budget flies the known point alone (no polish either)."""
    import agents.oracle as orc

    calls = []
    real = orc._cma_run

    def spy(objective, x0, sigma0, max_evals, seed, popsize=None, *rest):
        calls.append((max_evals, popsize))
        return real(objective, x0, sigma0, max_evals, seed, popsize, *rest)

    monkeypatch.setattr(orc, "_cma_run", spy)
    env = make_env("EntryGuidanceRange-v0")
    prof = {"knot_speeds_ms": [1000.0, 7500.0], "knot_bank_deg": [60.0, 60.0],
            "reversal_speeds_ms": [5000.0]}  # fmt: skip
    st = OracleSettings(n_knots=3, n_reversals=1, restarts=3, max_evals=10, refine_knots=0,
                        refine_evals=0, reach_evals=0, polish_evals=0, start="profile",
                        start_profile=prof, popsize_growth=2.0)  # fmt: skip
    solve_case(env, nominal_case(), st)
    pop0 = 4 + int(3 * math.log(4))  # cma's default for 3 knots + 1 reversal: 8
    assert calls == [(10, pop0), (10, pop0), (20, 2 * pop0)]
    calls.clear()
    cand = OracleSettings(n_knots=3, n_reversals=1, restarts=1, max_evals=10, refine_knots=0,
                          refine_evals=0, reach_evals=0, polish_evals=5, start="fixed:45",
                          candidate_evals=0, sequence_knots=3)  # fmt: skip
    solve_case(env, nominal_case(), cand)
    assert calls == []  # the flight alone: no CMA-ES run, no polish run


def test_resume_into_a_new_folder_breaks_a_stale_lock(tmp_path):
    """--resume into a folder that does not exist yet (a first run started that way, killed
    before writing) breaks the stale lock it left: the flag asks for that already."""
    import socket
    import subprocess
    import sys

    from entry_gym.outdir import lock_path

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "o"
    lock_path(out).write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname(),
                                          "started_utc": "x"}))  # fmt: skip
    rc = main(["oracle", "--env", "EntryGuidance-v0", "--cases", str(NOMINAL), "--knots", "2",
               "--restarts", "1", "--max-evals", "10", "--refine-evals", "0", "--no-progress",
               "--out", str(out), "--resume"])  # fmt: skip
    assert rc == 0 and (out / "oracle.json").is_file() and not lock_path(out).exists()


# ------------------------------------------------------------------------ the on-target search
def _linear_miss_fly(calls):
    """A stand-in flight on the 4-knot, 2-reversal family: the landing point moves with the
    mean magnitude and the last (lowest) reversal as a smooth, slightly nonlinear map, and J
    is a smooth shape term plus the cone of the landing term."""

    def fly(x):
        x = np.asarray(x, dtype=float)
        calls.append(x.copy())
        level, last = float(x[:4].mean()), float(x[4:].min())
        dr = 40e3 * (level - 0.4) + 3e3 * (last - 0.3) + 2e4 * (level - 0.4) ** 2
        xr = -15e3 * (last - 0.3) + 1e3 * (level - 0.4)
        j = 1.0 + float(np.std(x[:4])) + 2e-4 * math.hypot(dr, xr)
        return {"J": j, "range_downrange_m": dr, "range_crossrange_m": xr}

    return fly


def test_on_target_flight_nulls_the_miss_and_keeps_the_lowest_j():
    """From a start 3.4 km / 1.4 km off, the Newton solve over the uniform magnitude offset and
    the last reversal lands within ON_TARGET_TOL_M; the J it returns is the lowest of every
    point it flew and belongs to the point it returns; a second candidate reuses the
    run's Jacobian (no finite differences) and needs fewer episodes."""
    from agents.oracle import (
        ON_TARGET_ITERATIONS,
        ON_TARGET_TOL_M,
        _SpeedFamily,
        miss_vector,
        on_target_flight,
    )

    fam = _SpeedFamily(np.linspace(1000.0, 7000.0, 4), 2)
    calls: list[np.ndarray] = []
    fly = _linear_miss_fly(calls)
    x0 = np.array([0.4, 0.45, 0.5, 0.55, 0.9, 0.4])  # mean 0.475, last reversal 0.4
    start = fly(x0)
    calls.clear()
    assert np.hypot(*miss_vector(start)) > 3e3
    jac: dict = {}
    j, x, n = on_target_flight(fly, fam, x0, jac)
    assert n == len(calls) and n <= 1 + 3 * ON_TARGET_ITERATIONS
    landed = fly(x)
    assert np.hypot(*miss_vector(landed)) <= ON_TARGET_TOL_M
    assert landed["J"] == j == min(_linear_miss_fly([])(c)["J"] for c in calls)
    assert j < start["J"]
    # only the knobs moved: the magnitudes' shape and the first reversal are the candidate's
    assert np.allclose(np.diff(x[:4]), np.diff(x0[:4])) and x[4] == x0[4]
    calls.clear()
    j2, x2, n2 = on_target_flight(fly, fam, x0 + np.array([0.02, 0, 0, 0, 0, 0.01]), jac)
    assert n2 < n and np.hypot(*miss_vector(fly(x2))) <= ON_TARGET_TOL_M


def test_on_target_flight_never_loses_an_off_target_optimum():
    """Where J is lowest off the target (here at 8 km downrange, where the candidate lands),
    every probe goes uphill and the candidate itself is returned; where J falls on the way
    (J falling with the downrange), the lowest J flown is returned, not the on-target point."""
    from agents.oracle import _SpeedFamily, on_target_flight

    fam = _SpeedFamily(np.linspace(1000.0, 7000.0, 4), 2)
    x0 = np.array([0.6, 0.6, 0.6, 0.6, 0.9, 0.5])

    def dr_of(x):
        return 40e3 * (float(np.mean(x[:4])) - 0.4)

    def valley(x):
        return {"J": 5.0 + 1e-4 * abs(dr_of(x) - 8e3), "range_downrange_m": dr_of(x),
                "range_crossrange_m": 0.0}  # fmt: skip

    j, x, n = on_target_flight(valley, fam, x0, {})
    assert n > 1 and j == valley(x0)["J"] and np.array_equal(x, x0)

    def slope(x):
        return {"J": 5.0 - 1e-4 * dr_of(x), "range_downrange_m": dr_of(x),
                "range_crossrange_m": 0.0}  # fmt: skip

    j, x, n = on_target_flight(slope, fam, x0, {})
    assert n > 1 and j == slope(x)["J"] < slope(x0)["J"]
    assert j < slope(np.array([0.4, 0.4, 0.4, 0.4, 0.9, 0.5]))["J"]  # the on-target point's J


def test_on_target_flight_survives_failed_flights_and_parked_reversals():
    """A flight without a finite miss (a failed ending) in the middle of the solve ends it
    with the best J so far, stores no broken Jacobian, and the next candidate solves; the
    crossrange knob is the last reversal that is flown, not one parked at the span's bottom;
    without a live reversal only the downrange is solved."""
    from agents.oracle import ON_TARGET_TOL_M, _SpeedFamily, on_target_flight

    fam = _SpeedFamily(np.linspace(1000.0, 7000.0, 4), 2)
    calls: list[np.ndarray] = []
    good = _linear_miss_fly(calls)
    x0 = np.array([0.4, 0.45, 0.5, 0.55, 0.9, 0.4])
    for bad_call in (2, 4):  # a finite-difference probe, a Newton step
        count = [0]

        def fly(x, bad_call=bad_call, count=count):
            count[0] += 1
            info = good(x)
            if count[0] == bad_call:
                info = {"J": 1e3, "range_downrange_m": math.nan, "range_crossrange_m": math.nan}
            return info

        jac: dict = {}
        j, x, n = on_target_flight(fly, fam, x0, jac)
        assert n == bad_call and math.isfinite(j) and j < 1e3
        assert jac["A"] is None  # a failed flight hands no Jacobian on
        j2, x2, _ = on_target_flight(good, fam, x0, jac)
        assert (
            np.hypot(*[good(x2)[k] for k in ("range_downrange_m", "range_crossrange_m")])
            <= ON_TARGET_TOL_M
        )
    parked = np.array([0.4, 0.45, 0.5, 0.55, 0.4, 0.0])  # the second reversal never fires
    assert fam.last_reversal(parked) == 4
    assert fam.last_reversal(np.array([0.4, 0.45, 0.5, 0.55, 0.0, 0.0])) is None
    one = _SpeedFamily(np.linspace(1000.0, 7000.0, 4), 0)

    def no_rev(x):
        dr = 40e3 * (float(np.mean(x[:4])) - 0.4)
        return {"J": 1.0 + 2e-4 * abs(dr), "range_downrange_m": dr, "range_crossrange_m": 5e3}

    j, x, n = on_target_flight(no_rev, one, np.array([0.45, 0.5, 0.5, 0.55]), {})
    assert abs(no_rev(x)["range_downrange_m"]) <= ON_TARGET_TOL_M and n <= 4


def test_refine_levels_halve_the_knots_again_and_the_evidence_is_the_last_level():
    """``refine_levels=2``: the finer-knot run is followed by one more, halving every interval
    of the best so far (4 -> 7 -> 13 knots); each level's gain is kept, ``refine_gain`` is
    the last one (the evidence: does the finest family still lower J?), J never rises
    from level to level, and the stored profile replays to the stored J."""
    env = make_env("EntryGuidance-v0")
    st = replace(TINY, max_evals=30, refine_knots=3, refine_evals=30, refine_levels=2)
    row = solve_case(env, nominal_case(), st)
    assert row["n_knots"] == 13 and len(row["refine_gains"]) == 2
    assert row["refine_gain"] == row["refine_gains"][-1]
    assert all(g >= 0.0 for g in row["refine_gains"])  # each level starts at the best so far
    assert row["J"] <= row["J_coarse"] * (1.0 - row["refine_gains"][0]) + 1e-12
    assert fly_profile(env, nominal_case(), _profile_of(row))["J"] == row["J"]
    one = solve_case(env, nominal_case(), replace(st, refine_levels=1))
    assert one["n_knots"] == 7 and one["refine_gains"] == [one["refine_gain"]]
    with pytest.raises(InputError, match="--refine-levels 0 must be an integer >= 1"):
        replace(st, refine_levels=0)


def test_on_target_flight_solves_the_gate_altitude_where_j_charges_it():
    """Where J charges the gate altitude too (the range variant), the solve moves a third
    knob, the gate knot (the lowest-speed knot of the speed family, the last offset knot in
    time of a policy flight's), and nulls the weighted residual (landing, and the altitude
    miss x its J weight per metre against the landing term's) within ON_TARGET_TOL_M;
    ``gate_altitude_of`` gives that weight from the env's J (5 in the range variant: 1 per km
    against 1 per 5 km) and None on v1 and the gate env, whose J has no such pair of cones."""
    from agents.oracle import (
        ON_TARGET_TOL_M,
        GateAltitude,
        _SequenceFamily,
        _SpeedFamily,
        gate_altitude_of,
        on_target_flight,
    )

    fam = _SpeedFamily(np.linspace(1000.0, 7000.0, 4), 2)
    assert fam.gate_knot == 0
    assert _SequenceFamily(SequenceProfile((10.0, -10.0, 10.0), 1.0), 5).gate_knot == 4
    lin = _linear_miss_fly([])
    gate = GateAltitude(26e3, 5.0)

    def fly(x):
        info = lin(x)
        x = np.asarray(x, dtype=float)
        h = 26e3 + 8e3 * (x[0] - 0.35) + 2e3 * (float(x[:4].mean()) - 0.4)
        info["gate"] = {"altitude_m": h}
        info["J"] += abs(h - 26e3) / 1e3
        return info

    x0 = np.array([0.45, 0.45, 0.5, 0.55, 0.9, 0.4])
    j, x, n = on_target_flight(fly, fam, x0, {}, gate)
    landed = fly(x)
    r = [landed["range_downrange_m"], landed["range_crossrange_m"], gate.residual(landed)]
    assert np.linalg.norm(r) <= ON_TARGET_TOL_M and j == landed["J"] < fly(x0)["J"]
    assert abs(landed["gate"]["altitude_m"] - 26e3) < ON_TARGET_TOL_M / 5.0
    # the two-knob solve leaves the gate altitude where the candidate's shape puts it
    j2, x2, _ = on_target_flight(fly, fam, x0, {})
    assert abs(fly(x2)["gate"]["altitude_m"] - 26e3) > 100.0 and j < j2
    assert gate_altitude_of(make_env("EntryGuidanceRange-v0")) == GateAltitude(26e3, 5.0)
    assert gate_altitude_of(make_env("EntryGuidance-v0")) is None
    assert gate_altitude_of(make_env("EntryGuidanceRange-v1")) is None


def test_on_target_search_lands_on_the_target_in_the_env():
    """On the range variant's nominal case a 60-candidate on-target search lands within 2 km,
    nearer the gate altitude and below the J of the plain search of the same budget (whose
    best lands kilometres off, on J's cones); its J is the env's J of the stored profile,
    replayed; ``evaluations`` counts every episode the search flew (all but the final
    replay)."""
    import agents.oracle as oracle_module

    env = make_env("EntryGuidanceRange-v0")
    rows, flights = {}, {}
    real = oracle_module.fly_profile
    for on in (False, True):
        count = [0]

        def spy(*a, count=count):
            count[0] += 1
            return real(*a)

        oracle_module.fly_profile = spy
        try:
            rows[on] = solve_case(env, nominal_case(), replace(TINY, max_evals=60, on_target=on))
        finally:
            oracle_module.fly_profile = real
        flights[on] = count[0]
    for on in (False, True):
        assert rows[on]["evaluations"] == flights[on] - 1
    assert rows[True]["evaluations"] > rows[False]["evaluations"]
    row = rows[True]
    assert row["range_miss_m"] < 2e3 < 5e3 < rows[False]["range_miss_m"]
    assert row["abs_altitude_miss_m"] < 0.5 * rows[False]["abs_altitude_miss_m"]  # the gate too
    assert row["J"] < rows[False]["J"]
    assert row["J_coarse"] == row["J"]  # the search's J is its returned point's, replayed
    info = fly_profile(make_env("EntryGuidanceRange-v0"), nominal_case(), _profile_of(row))
    assert info["J"] == row["J"]
    with pytest.raises(InputError, match="--on-target"):
        OracleSettings(on_target="yes")


def test_on_target_is_refused_where_no_landing_site_is_judged(tmp_path, capsys):
    rc = main(["oracle", "--env", "EntryGuidance-v0", "--cases", str(NOMINAL), "--out",
               str(tmp_path / "o"), "--on-target", "--no-progress"])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2 and "--on-target" in err and "no landing site" in err
    assert not (tmp_path / "o").exists()


def test_refine_restarts_compares_every_restart_in_the_finest_family():
    """``refine_restarts``: each independent restart goes through the finer-knot levels before
    the restarts are compared: ``J_restarts`` are the refined J (never above the coarse ones,
    ``J_restarts_coarse``), the evidence is computed from them, the kept profile is the best
    refined restart's (its chain's gains are the row's) and replays to its J; without the
    setting the row is the one the search always gave (the same seeds, bit for bit)."""
    env = make_env("EntryGuidance-v0")
    st = replace(TINY, restarts=2, max_evals=20, refine_knots=3, refine_evals=20,
                 refine_levels=2)  # fmt: skip
    plain = solve_case(env, nominal_case(), st)
    # the default path is the search before refine_restarts existed (commit 51717a6 gave
    # J 2.2805428954423212 from restarts 2.28575 and 3.20396, gains 0.1975 % and 0.0302 %)
    assert plain["J"] == pytest.approx(2.2805428954423212, rel=1e-12)
    assert plain["J_restarts"] == pytest.approx([2.2857458571273153, 3.2039596022765116],
                                                rel=1e-12)  # fmt: skip
    row = solve_case(env, nominal_case(), replace(st, refine_restarts=True))
    assert row["J_restarts_coarse"] == plain["J_restarts"] == plain["J_restarts_coarse"]
    assert all(r <= c for r, c in zip(row["J_restarts"], row["J_restarts_coarse"], strict=True))
    assert row["J"] == min(row["J_restarts"]) <= min(row["J_restarts_coarse"])
    e = evidence(row["J_restarts"], row["start_kinds"], row["refine_gain"])
    assert {k: row[k] for k in e} == e
    assert row["n_knots"] == 13 and len(row["refine_gains"]) == 2
    assert fly_profile(env, nominal_case(), _profile_of(row))["J"] == row["J"]
    # the extra cost: two levels of at most 20 candidates (+ a population) per restart
    assert plain["evaluations"] < row["evaluations"] <= plain["evaluations"] + 2 * 2 * 40
    with pytest.raises(InputError, match="--refine-restarts 1 must be true or false"):
        replace(st, refine_restarts=1)


def test_extend_adds_finer_levels_and_keeps_the_restarts_evidence(tmp_path, capsys):
    """``oracle --extend DIR --out OUT``: every case gets the new levels from its stored
    profile (in its family): J never rises, the gains are appended and the last is the
    evidence, the restarts' evidence is DIR's, the profile replays to its J, DIR is left as
    it was, the meta records the extension, and ``--resume`` of a fresh run into the
    extended folder is refused; flags that do not apply are refused by name."""
    src = tmp_path / "orc"
    assert main(["oracle", "--env", "EntryGuidance-v0", "--cases", str(NOMINAL), "--out", str(src),
                 "--knots", "3", "--restarts", "2", "--max-evals", "20", "--refine-evals", "20",
                 "--no-progress"]) == 0  # fmt: skip
    before = (src / "oracle.json").read_bytes()
    old, old_meta = (lambda rm: (rm[0][0], rm[1]))(read_oracle(src))
    out = tmp_path / "ext"
    assert main(["oracle", "--extend", str(src), "--out", str(out), "--refine-levels", "2",
                 "--refine-evals", "20", "--no-progress"]) == 0  # fmt: skip
    assert "extended by 2 level(s)" in capsys.readouterr().out
    assert (src / "oracle.json").read_bytes() == before
    rows, meta = read_oracle(out)
    row = rows[0]
    assert len(row["refine_gains"]) == 3 and row["refine_gains"][0] == old["refine_gains"][0]
    # warm-started levels never lose, so each is kept: 3 -> 5 knots before, then 9 and 17
    assert old["n_knots"] == 5 and row["n_knots"] == 17
    assert all(g >= 0.0 for g in row["refine_gains"])
    assert row["J"] == pytest.approx(old["J"] * (1 - row["refine_gains"][1])
                                     * (1 - row["refine_gains"][2]), rel=1e-12)  # fmt: skip
    assert row["refine_gain"] == row["refine_gains"][-1]
    assert row["J_restarts"] == old["J_restarts"] and row["start_kinds"] == old["start_kinds"]
    assert row["converged"] == evidence(row["J_restarts"], row["start_kinds"],
                                        row["refine_gain"])["converged"]  # fmt: skip
    assert row["evaluations"] > old["evaluations"]
    env = make_env(meta["env"])
    assert fly_profile(env, nominal_case(), profile_of(row))["J"] == row["J"]
    assert meta["settings"] == old_meta["settings"]
    ext = meta["extensions"][0]
    assert ext["levels"] == 2 and ext["refine_evals"] == 20 and ext["algorithm_version"] == 3
    assert ext["refine_sigma"] == 0.125  # the source's step: half of sigma0 without polish
    assert ext["source_sha256"] == oracle_sha256(src)
    assert f'"source_sha256": "{ext["source_sha256"]}"' in (out / "summary.md").read_text()
    # a fresh run with the same settings is another run: --resume into it is refused
    rc = main(["oracle", "--env", "EntryGuidance-v0", "--cases", str(NOMINAL), "--out", str(out),
               "--knots", "3", "--restarts", "2", "--max-evals", "20", "--refine-evals", "20",
               "--refine-levels", "3", "--resume", "--no-progress"])  # fmt: skip
    assert rc == 2 and "differ from this command's" in capsys.readouterr().err
    for flags, msg in ((["--env", "EntryGuidance-v0"], "leave out --env"),
                       (["--n-cases", "1"], "leave out --n-cases"),
                       (["--knots", "4"], "--knots does not apply with --extend"),
                       (["--on-target"], "--on-target does not apply with --extend"),
                       (["--refine-levels", "0"], "--refine-levels 0 must be"),
                       (["--refine-evals", "0"], "--refine-evals 0 must be")):  # fmt: skip
        rc = main(["oracle", "--extend", str(src), "--out", str(tmp_path / "x"), *flags,
                   "--no-progress"])  # fmt: skip
        assert rc == 2 and msg in capsys.readouterr().err
    rc = main(["oracle", "--extend", str(src), "--out", str(src), "--force", "--no-progress"])
    assert rc == 2 and "--out must differ" in capsys.readouterr().err
    for target in (src, tmp_path):  # DIR given as its file; a folder holding DIR
        rc = main(["oracle", "--extend", str(src / "oracle.json"), "--out", str(target),
                   "--force", "--no-progress"])  # fmt: skip
        assert rc == 2 and "--out must differ" in capsys.readouterr().err
    assert (src / "oracle.json").read_bytes() == before


def test_extend_takes_the_source_step_and_refuses_folders_it_cannot_continue(tmp_path):
    """The extension's step defaults to the source's finer-knot step (with polish runs the
    polish step), a row older than the per-level gains keeps its one gain first, and a folder
    of an algorithm version before warm-started levels, or one that ran no level, is refused."""
    from agents.oracle import extend_oracle, extend_row, run_oracle

    st = replace(TINY, restarts=1, max_evals=12, refine_knots=3, refine_evals=8,
                 polish_evals=8, polish_sigma=0.03)  # fmt: skip
    src = tmp_path / "src"
    run_oracle("EntryGuidance-v0", [nominal_case()], st, src, progress=False)
    out = tmp_path / "out"
    extend_oracle(src, out, 1, None, None, seed=5, progress=False)
    ext = read_oracle(out)[1]["extensions"][0]
    assert ext["refine_sigma"] == 0.03 and ext["refine_evals"] == 8
    rows, meta = read_oracle(src)
    old = dict(rows[0])
    old.pop("refine_gains")  # as a folder older than the list stores it
    env = make_env("EntryGuidance-v0")
    ext_st = replace(st, start="oracle", start_oracle=str(src), restarts=1, candidate_evals=0,
                     polish_evals=0, refine_sigma=0.03)  # fmt: skip
    row = extend_row(env, nominal_case(), ext_st, 0, old)
    assert row["refine_gains"][0] == rows[0]["refine_gain"] and len(row["refine_gains"]) == 2
    data = json.loads((src / "oracle.json").read_text())
    data["meta"]["algorithm_version"] = 2
    (src / "oracle.json").write_text(json.dumps(data))
    with pytest.raises(InputError, match="algorithm version 2, whose finer-knot levels"):
        extend_oracle(src, tmp_path / "o2", 1, None, None, seed=0, progress=False)
    data["meta"]["algorithm_version"] = 3
    data["meta"]["settings"]["refine_evals"] = 0
    (src / "oracle.json").write_text(json.dumps(data))
    with pytest.raises(InputError, match="ran no finer-knot level"):
        extend_oracle(src, tmp_path / "o3", 1, None, None, seed=0, progress=False)


def test_refined_knot_count_follows_the_levels():
    """The first level adds ``refine_knots``, each later one halves every interval."""
    from agents.oracle import refined_knots

    assert refined_knots(6, 5, 0) == 6
    assert [refined_knots(6, 5, n) for n in (1, 2, 3)] == [11, 21, 41]
    assert [refined_knots(6, 3, n) for n in (1, 2)] == [9, 17]  # not (6 - 1) * 4 + 1


def test_refine_restarts_refines_a_candidate_best_once(tmp_path):
    """With ``refine_restarts`` a candidate start (an earlier oracle's profile) that stays best
    and is already as fine as the refined restarts gets one finer level, not
    ``refine_levels``; without the setting it gets them all."""
    from agents.oracle import run_oracle

    src_st = replace(TINY, n_knots=4, max_evals=40, refine_knots=2, refine_evals=20,
                     refine_levels=2)  # fmt: skip
    src = tmp_path / "src"
    run_oracle("EntryGuidance-v0", [nominal_case()], src_st, src, progress=False)
    assert read_oracle(src)[0][0]["n_knots"] == 11  # 4 -> 6 -> 11
    env = make_env("EntryGuidance-v0")
    st = replace(src_st, start="oracle,random", start_oracle=str(src), restarts=2, max_evals=10,
                 candidate_evals=0, refine_evals=4)  # fmt: skip
    rows = {on: solve_case(env, nominal_case(), replace(st, refine_restarts=on))
            for on in (True, False)}  # fmt: skip
    for row in rows.values():
        assert row["best_start"] == "oracle"
    assert rows[True]["n_knots"] == 21 and len(rows[True]["refine_gains"]) == 1
    assert rows[False]["n_knots"] == 41 and len(rows[False]["refine_gains"]) == 2


def test_extend_takes_the_finer_family_on_a_replay_tie(monkeypatch):
    """A level that finds nothing better returns the row's own profile, re-flown: its J may
    differ from the stored one in the last bits. The extension then takes the finer family
    (as a tie inside the levels does), so a later extension continues from it; a new J
    clearly above the stored one keeps the row."""
    import agents.oracle as oracle_module

    row = {"case_index": 0, "J": 2.5, "n_knots": 21, "refine_gains": [0.01, 0.004],
           "refine_gain": 0.004, "J_restarts": [2.5, 2.51], "start_kinds": ["random", "random"],
           "evaluations": 100, "wall_s": 1.0, "J_refined": 2.5}  # fmt: skip
    for j_new, knots in ((2.5 * (1 + 1e-13), 41), (2.5 * (1 + 1e-6), 21)):
        fake = {
            "case_index": 0,
            "J": j_new,
            "n_knots": 41,
            "refine_gains": [0.0],
            "refine_gain": 0.0,
            "J_refined": j_new,
            "evaluations": 10,
            "wall_s": 0.5,
        }
        monkeypatch.setattr(oracle_module, "solve_case", lambda *a, f=fake: dict(f))
        out = oracle_module.extend_row(None, {}, TINY, 0, row)
        assert out["n_knots"] == knots
        assert out["refine_gains"] == [0.01, 0.004, 0.0] and out["evaluations"] == 110


def test_extend_adds_independent_restarts_judged_with_the_stored_ones(tmp_path, capsys):
    """``oracle --extend DIR --add-restarts N``: N new random restarts (a seed of their own,
    each carried through as many finer-knot levels as the best profile has had) are appended
    to the stored restarts and the evidence is recomputed over all of them; J never rises and
    the profile replays to it; ``--only-unconverged`` leaves converged cases as they were and
    the meta names the cases worked on; a reused seed, nothing to add and the flags without
    ``--extend`` are refused by name."""
    from agents.oracle import extend_oracle, run_oracle

    st = replace(TINY, n_knots=3, restarts=2, max_evals=20, refine_knots=2, refine_evals=20,
                 refine_restarts=True)  # fmt: skip
    src = tmp_path / "src"
    run_oracle("EntryGuidance-v0", [nominal_case(), nominal_case()], st, src, progress=False)
    data = json.loads((src / "oracle.json").read_text())
    assert not any(r["converged"] for r in data["rows"])  # tiny budgets: no evidence yet
    data["rows"][1]["converged"] = True  # as a converged case would be stored
    (src / "oracle.json").write_text(json.dumps(data))
    old = data["rows"]
    out = tmp_path / "out"
    extend_oracle(src, out, 1, None, None, seed=7, progress=False, add_restarts=2,
                  unconverged_only=True)  # fmt: skip
    rows, meta = read_oracle(out)
    assert rows[1] == old[1]  # converged: copied as it was
    row = rows[0]
    assert row["J"] <= old[0]["J"]
    assert row["J_restarts"][:2] == old[0]["J_restarts"] and len(row["J_restarts"]) == 4
    assert row["start_kinds"] == ["random"] * 4 and len(row["J_starts"]) == 4
    # the new restarts were refined as the folder's were (its level and this one's): below
    # their coarse J
    new_pairs = list(zip(row["J_restarts"][2:], row["J_restarts_coarse"][2:], strict=True))
    assert all(r <= c for r, c in new_pairs) and any(r < c for r, c in new_pairs)
    assert {k: row[k] for k in ("restarts_agree", "agree_gap", "converged")} == {
        k: v for k, v in evidence(row["J_restarts"], row["start_kinds"],
                                  row["refine_gain"]).items() if k != "restart_spread"
    }  # fmt: skip
    assert row["evaluations"] > old[0]["evaluations"]
    info = fly_profile(make_env("EntryGuidance-v0"), nominal_case(), profile_of(row))
    for key in ("J", "heat", "load", "miss", "peak_drag_load_g"):  # the profile and its terms
        assert info[key] == pytest.approx(row[key], rel=1e-12)
    assert row["refine_gain"] == row["refine_gains"][-1]
    ext = meta["extensions"][0]
    assert ext["add_restarts"] == 2 and ext["restart_levels"] == 2 and ext["cases"] == [0]
    assert ext["levels"] == 1 and ext["seed"] == 7
    # a second extension: each case's restarts as fine as the levels it has had (case 1 was
    # not worked on by the first)
    out2 = tmp_path / "out2"
    extend_oracle(out, out2, 0, None, None, seed=8, progress=False, add_restarts=1)
    rows2, meta2 = read_oracle(out2)
    assert meta2["extensions"][1]["restart_levels"] == {"0": 2, "1": 1}
    assert len(rows2[0]["J_restarts"]) == 5 and len(rows2[1]["J_restarts"]) == 3
    assert rows2[0]["J"] <= row["J"]
    for seed in (0, 7):  # the folder's seed, an earlier extension's
        with pytest.raises(InputError, match=f"--seed {seed}: already used"):
            extend_oracle(out, tmp_path / "x", 0, None, None, seed=seed, progress=False,
                          add_restarts=1)  # fmt: skip
    with pytest.raises(InputError, match="nothing to add"):
        extend_oracle(out, tmp_path / "x", 0, None, None, seed=9, progress=False)
    with pytest.raises(InputError, match="with --refine-levels 0 there is none"):
        extend_oracle(out, tmp_path / "x", 0, 10, None, seed=9, progress=False, add_restarts=1)
    done = json.loads((out / "oracle.json").read_text())
    for r in done["rows"]:
        r["converged"] = True
    (tmp_path / "all").mkdir()
    (tmp_path / "all" / "oracle.json").write_text(json.dumps(done))
    with pytest.raises(InputError, match="every case is converged already"):
        extend_oracle(tmp_path / "all", tmp_path / "x", 1, None, None, seed=9, progress=False,
                      unconverged_only=True)  # fmt: skip
    for flags, msg in ((["--add-restarts", "1"], "--add-restarts applies with --extend"),
                       (["--only-unconverged"], "--only-unconverged applies with")):  # fmt: skip
        rc = main(["oracle", "--env", "EntryGuidance-v0", "--cases", str(NOMINAL), "--out",
                   str(tmp_path / "y"), *flags, "--no-progress"])  # fmt: skip
        assert rc == 2 and msg in capsys.readouterr().err
    rc = main(["oracle", "--extend", str(src), "--out", str(tmp_path / "z"), "--refine-levels",
               "0", "--no-progress"])  # fmt: skip
    assert rc == 2 and "(>= 0 with --add-restarts)" in capsys.readouterr().err
    rc = main(["oracle", "--extend", str(src), "--out", str(tmp_path / "z"), "--add-restarts",
               "1", "--refine-levels", "0", "--seed", "3", "--only-unconverged",
               "--no-progress"])  # fmt: skip
    assert rc == 0 and "1 restart(s) (the unconverged cases)" in capsys.readouterr().out


def test_add_restarts_row_takes_a_lower_new_restart_whole_and_keeps_the_row_otherwise(monkeypatch):
    """Both branches of the merge, with ``solve_case`` replaced: a new restart below the row's
    J brings its profile, terms and level gains; one above leaves them; either way the
    restart lists are the row's followed by the new ones and the evidence is recomputed."""
    import agents.oracle as oracle_module

    row = {"case_index": 0, "J": 2.5, "heat": 1.0, "n_knots": 21, "knot_bank_deg": [10.0],
           "refine_gains": [0.01, 0.004], "refine_gain": 0.004, "J_refined": 2.5,
           "J_coarse": 2.6, "best_start": "nominal", "J_restarts": [2.5, 2.7],
           "J_restarts_coarse": [2.6, 2.8], "J_starts": [9.0, 9.5], "J_policies": [None, None],
           "start_kinds": ["nominal", "random"], "reach_miss_m": None, "evaluations": 100,
           "wall_s": 1.0}  # fmt: skip
    for j_new, taken in ((2.49, True), (2.52, False)):
        new = {"case_index": 0, "J": j_new, "heat": 0.9, "n_knots": 41, "knot_bank_deg": [11.0],
               "refine_gains": [0.02, 0.003, 0.001], "refine_gain": 0.001, "J_refined": j_new,
               "J_coarse": 2.7, "best_start": "random", "J_restarts": [j_new, 2.9],
               "J_restarts_coarse": [2.7, 3.0], "J_starts": [8.0, 8.5],
               "J_policies": [None, None], "start_kinds": ["random", "random"],
               "reach_miss_m": 5.0, "evaluations": 40, "wall_s": 0.5}  # fmt: skip
        monkeypatch.setattr(oracle_module, "solve_case", lambda *a, n=new: dict(n))
        out = oracle_module.add_restarts_row(None, {}, TINY, 0, row)
        src = new if taken else row
        for key in ("J", "heat", "n_knots", "knot_bank_deg", "refine_gains", "refine_gain",
                    "J_coarse", "best_start"):  # fmt: skip
            assert out[key] == src[key], key
        assert out["reach_miss_m"] is None  # the stored reachability is kept
        assert out["J_restarts"] == [2.5, 2.7, j_new, 2.9]
        assert out["J_restarts_coarse"] == [2.6, 2.8, 2.7, 3.0]
        assert out["start_kinds"] == ["nominal", "random", "random", "random"]
        assert out["J_starts"] == [9.0, 9.5, 8.0, 8.5]
        ev = evidence(out["J_restarts"], out["start_kinds"], out["refine_gain"])
        assert {k: out[k] for k in ev} == ev
        # 2.49 agrees with 2.5 (0.4 %); 2.52 is 0.8 % above 2.5: one restart alone
        assert out["restarts_agree"] == (2 if taken else 1)
        assert out["evaluations"] == 140 and out["wall_s"] == 1.5
