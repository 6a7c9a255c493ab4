"""Fixed-bank sweep of EntryGuidance-v0: nominal case, then the standard dispersions.

    python benchmarks/fixed_bank_sweep.py [--n-cases 200]

Part 1 flies the nominal case (``reset(options={"case": nominal_case()})``, bank-rate limit
off) at fixed banks and prints the gate altitude, peak rho V^3, peak drag load, |miss| and J.
Part 2 flies the first ``--n-cases`` seeds of the standard dispersions (``reset(seed=i)``) at
banks 0, 15, 45 and at the bank of 0..90 (step 5) with the lowest mean J, and prints mean /
median / p95 of J and |miss| and the outcome counts.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from entry_gym.envs.dispersions import nominal_case
from entry_gym.envs.entry_guidance import EntryGuidanceEnv
from entry_gym.metrics import OUTCOMES

NOMINAL_BANKS = (0, 15, 30, 45, 60, 75, 90, 120, 180)


def fly(env: EntryGuidanceEnv, bank_deg: float, *, seed=None, case=None) -> dict:
    env.reset(seed=seed, options={"case": case} if case is not None else None)
    a = np.array([bank_deg / 180.0])
    while True:
        _, _, te, tr, info = env.step(a)
        if te or tr:
            return info


def sweep_cases(env, bank_deg: float, seeds) -> list[dict]:
    return [fly(env, bank_deg, seed=int(s)) for s in seeds]


def stats(infos: list[dict]) -> dict:
    J = np.array([i["J"] for i in infos])
    gate = [i for i in infos if i["outcome"] == "gate"]
    miss = np.array([i["abs_altitude_miss_m"] for i in gate]) if gate else np.array([np.nan])
    counts = {o: sum(i["outcome"] == o for i in infos) for o in OUTCOMES}
    return {
        "J_mean": J.mean(),
        "J_median": float(np.median(J)),
        "J_p95": float(np.percentile(J, 95)),
        "miss_mean": float(np.mean(miss)),
        "miss_median": float(np.median(miss)),
        "miss_p95": float(np.percentile(miss, 95)),
        "counts": counts,
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-cases", type=int, default=200)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    env = EntryGuidanceEnv(bank_rate_limit_degs=None)  # standard dispersions, deboost start
    c = env.config
    print(
        f"# EntryGuidance-v0, start={c.start!r}, gate {c.gate_speed_ms:g} m/s, target "
        f"{c.target_altitude_m:g} m, floor {c.floor_altitude_m:g} m, bank-rate limit off"
    )
    print("\n## Nominal case\n")
    print(
        f"| {'bank deg':>8} | {'outcome':>8} | {'gate alt m':>10} | {'peak rhoV^3':>11} | "
        f"{'peak load g':>11} | {'|miss| m':>8} | {'J':>7} |"
    )
    print("|" + "|".join("-" * (w + 2) for w in (8, 8, 10, 11, 11, 8, 7)) + "|")
    for b in NOMINAL_BANKS:
        i = fly(env, float(b), case=nominal_case())
        print(
            f"| {b:>8} | {i['outcome']:>8} | {i['gate']['altitude_m']:>10.1f} | "
            f"{i['peak_heat_flux_indicator']:>11.4e} | {i['peak_drag_load_g']:>11.3f} | "
            f"{i['abs_altitude_miss_m']:>8.1f} | {i['J']:>7.4f} |"
        )

    seeds = range(args.n_cases)
    print(f"\n## Standard dispersions, seeds 0..{args.n_cases - 1}\n")
    # the best constant bank by mean J over 0..90 step 5
    means = {}
    cache = {}
    for b in range(0, 91, 5):
        cache[b] = sweep_cases(env, float(b), seeds)
        means[b] = float(np.mean([i["J"] for i in cache[b]]))
    best = min(means, key=means.get)
    print("mean J by bank (0..90 step 5): " + ", ".join(f"{b}: {m:.3f}" for b, m in means.items()))
    print(f"best fixed bank by mean J: {best} deg\n")
    hdr = (
        f"| {'bank deg':>8} | {'J mean':>7} | {'J median':>8} | {'J p95':>7} | "
        f"{'|miss| mean':>11} | {'|miss| med':>10} | {'|miss| p95':>10} | outcomes |"
    )
    print(hdr)
    print("|" + "|".join("-" * (w + 2) for w in (8, 7, 8, 7, 11, 10, 10, 8)) + "|")
    for b in (0, 15, 45, best):
        s = stats(cache[b])
        cnt = ", ".join(f"{k} {v}" for k, v in s["counts"].items() if v)
        tag = f"{b}*" if b == best else f"{b}"
        print(
            f"| {tag:>8} | {s['J_mean']:>7.3f} | {s['J_median']:>8.3f} | {s['J_p95']:>7.3f} | "
            f"{s['miss_mean']:>11.1f} | {s['miss_median']:>10.1f} | {s['miss_p95']:>10.1f} | "
            f"{cnt} |"
        )
    print("\n(|miss| over gate endings; * = best fixed bank by mean J)")
    print(f"# {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
