"""The post-guidance wind floor of EntryGuidanceRange-v1: the part of the deploy miss that no
guidance terminating at the guidance-termination speed can remove without knowing the wind
below it, to first order (issue 12's feasibility question).

    python benchmarks/v1_wind_floor.py [--cases agents/cases/v1_requirement_4000.json]
        [--n-cases 1000] [--policy pc] [--split-m auto] [--env ENV_YAML] [--csv FILE]

For every case the policy (default: the frozen ``pc``) flies the case; its commands are then
replayed exactly (:class:`agents.oracle.SequenceProfile`) on the same case with the wind
nodes below a split replaced by their Gauss-Markov conditional mean given the node at the
split (:func:`entry_gym.sim.atmosphere_winds.wind_conditional_mean`). The default split
(``auto``, :func:`agents.wind_floor.floor_of_case`) is per case the highest node at or below
500 m under the altitude where guidance terminated (23.5-28.4 km under ``pc``): the flight
to termination is the same to the bit, and the node at the split, not yet flown through,
counts as known, which makes the floor lower than an onboard estimator could reach
(conservative). A fixed ``--split-m`` (e.g. 26000) also changes the wind of the last guided
seconds wherever guidance ends below it (counted as "same flight to termination").
Everything else of the case is the same (navigation, IMU noise, aero, mass, density). The
deploy points of the two flights differ by

    delta = deploy(true wind) - deploy(conditional-mean wind below the split)  [m]

**Why |delta| is (approximately) a floor.** To first order the deploy point is linear in the
wind innovation below the split, which is Gaussian with zero mean given everything known at
termination (the model is Markov); then delta is centred Gaussian given the case and
independent of what any onboard guidance can know, and any guidance ends with the miss
``a + delta`` with its aim error ``a`` independent of ``delta``. Anderson's inequality (a
centred symmetric unimodal density gives a centred disc no less probability than any shifted
copy) gives P(|a + delta| <= r) <= P(|delta| <= r) for every radius r: every quantile of such
a guidance's miss is at least the same quantile of |delta|. What is first order here and is
checked, not proven: the linearity (a replay with the innovation reversed should move the
deploy point by -delta; printed), and that another guidance's delta is the same (delta is
taken along this policy's flights: run ``--policy fixed:45`` to compare). The floor leaves
out the navigation error and every other error source (they would only add), and guidance
ends where the env ends it (the post-guidance bank is the env's; whether a guidance that
ended lower would see a smaller floor: the last table, |delta| by quartile of the
guidance-termination altitude).

Printed: |delta| mean / p50 / p95, the policy's deploy miss mean / p95, and the ratio
p95(|delta|) / p95(policy miss) with a paired-bootstrap interval
(:func:`agents.statistics.paired_quantile_ratio`). A ratio above the issue's 0.8 would put
its accuracy target (p95 at most 0.8 x the predictor-corrector's) below this floor.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import numpy as np

from agents.oracle import make_env
from agents.policies import make_policy
from agents.statistics import paired_quantile_ratio
from agents.wind_floor import AUTO, floor_of_case
from entry_gym.errors import InputError

ENV = "configs/env/entry_guidance_range_v1.yaml"


def split_value(text: str) -> float | str:
    """``--split-m``: ``auto`` or a number of metres."""
    if text == AUTO:
        return AUTO
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: 'auto' or a height [m]") from None


def main(argv=None) -> None:
    """:func:`_main` with the package's one error path (:func:`entry_gym.errors.run_script`):
    a bad input or a failed run is one line on stderr, exit 2 input / 1 run."""
    from entry_gym.errors import run_script

    run_script("v1_wind_floor", _main, argv)


def _main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="agents/cases/v1_requirement_4000.json")
    ap.add_argument("--n-cases", type=int, default=1000, help="the first N cases (>= 2)")
    ap.add_argument("--policy", default="pc", help="evaluate's policy spec (default: pc)")
    ap.add_argument("--split-m", type=split_value, default=AUTO,
                    help="[m] the wind nodes below this are unknown; 'auto' (default): per "
                         "case the highest node at or below the guidance-termination "
                         "altitude less 500 m")  # fmt: skip
    ap.add_argument("--env", default=ENV, help=f"v1 env YAML the policy flies (default {ENV})")
    ap.add_argument("--confidence", type=float, default=0.90)
    ap.add_argument("--csv", default=None, help="write the per-case rows here")
    args = ap.parse_args(argv)
    if args.n_cases < 2:
        ap.error(f"--n-cases {args.n_cases}: need at least 2")
    from tqdm.auto import tqdm

    cases = json.loads(Path(args.cases).read_text())["cases"][: args.n_cases]
    env = make_env(args.env)
    if getattr(env.config, "v1", None) is None:
        raise InputError(f"--env {args.env}: not an EntryGuidanceRange-v1 config")
    pol = make_policy(args.policy, env.config)
    if hasattr(pol, "check_env"):  # a network: its observations must be the env's
        pol.check_env(env.observation_space)
    t0 = time.perf_counter()
    rows = [
        {"case_index": i, **floor_of_case(env, c, args.policy, args.split_m)}
        for i, c in enumerate(tqdm(cases, desc="wind floor", unit="case"))
    ]
    wall = time.perf_counter() - t0
    if args.csv:
        Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
        with open(args.csv, "w", newline="") as fh:
            wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
            wr.writeheader()
            wr.writerows(rows)
    delta = np.array([r["delta_m"] for r in rows]) / 1e3
    miss = np.array([r["miss_m"] for r in rows]) / 1e3
    same = sum(r["same_termination"] for r in rows)
    asym = np.array([r["asymmetry_m"] for r in rows]) / 1e3
    big = delta > 0.1
    p95 = paired_quantile_ratio(delta, miss, 0.95, args.confidence)
    mean = paired_quantile_ratio(delta, miss, None, args.confidence)
    print(
        f"# {args.cases}, first {len(rows)} cases, policy {args.policy!r}, env {ENV} ({wall:.0f} s)"
    )
    print(f"# flight to guidance termination identical in both runs: {same}/{len(rows)}")
    print(f"# linearity: |delta + delta(reversed innovation)| / |delta| median "
          f"{np.median(asym[big] / delta[big]):.3f}, "
          f"p95 {np.quantile(asym[big] / delta[big], 0.95):.3f}"
          f" (cases with |delta| > 100 m: {int(big.sum())})")  # fmt: skip
    print("| what | mean [km] | p50 [km] | p95 [km] |")
    print("|---|---|---|---|")
    for name, x in (("wind floor |delta|", delta), (f"{args.policy} deploy miss", miss)):
        print(f"| {name} | {x.mean():.3f} | {np.median(x):.3f} | {np.quantile(x, 0.95):.3f} |")
    c = int(round(100 * args.confidence))
    print(f"p95(|delta|) / p95(miss) = {p95['ratio']:.3f} [{p95['interval'][0]:.3f}, "
          f"{p95['interval'][1]:.3f}] ({c} % paired bootstrap)")  # fmt: skip
    print(f"mean(|delta|) / mean(miss) = {mean['ratio']:.3f} [{mean['interval'][0]:.3f}, "
          f"{mean['interval'][1]:.3f}]")  # fmt: skip
    print_by_termination_altitude(rows)


def print_by_termination_altitude(rows: list[dict]) -> None:
    """Does the floor fall where guidance ends lower (a steeper end, less time in the low
    winds)? Spearman's rho of |delta| against the guidance-termination altitude, and |delta|
    by quartile of that altitude."""
    from scipy.stats import spearmanr

    delta = np.array([r["delta_m"] for r in rows]) / 1e3
    h = np.array([r["termination_altitude_m"] for r in rows]) / 1e3
    rho = spearmanr(delta, h)
    print(f"|delta| against the guidance-termination altitude: Spearman rho "
          f"{rho.statistic:+.3f} (p {rho.pvalue:.2f})")  # fmt: skip
    print("| termination altitude [km] | cases | \\|delta\\| mean [km] | p95 [km] |")
    print("|---|---|---|---|")
    edges = np.quantile(h, [0.0, 0.25, 0.5, 0.75, 1.0])
    for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        sel = (h >= lo) & ((h < hi) if i < 3 else (h <= hi))
        if not sel.any():  # few cases or tied altitudes: an empty quarter
            continue
        print(f"| {lo:.1f}-{hi:.1f} | {int(sel.sum())} | {delta[sel].mean():.3f} | "
              f"{np.quantile(delta[sel], 0.95):.3f} |")  # fmt: skip


if __name__ == "__main__":
    main()
