"""Simulator timings and accuracy (a script, not a test): ``python benchmarks/bench_sim.py``.

Prints one table:

* warm wall time (median of N runs) of ``simulate_entry`` (120 km, 7600 m/s, -2 deg -> 7 km,
  bank 15 deg) with RK4 at 1 s and DP54 at rtol 1e-8, each including ``.summary()`` and
  ``.columns()`` (the output record), and of ``simulate_mission(MissionSpec())``;
* the terminal-position error of each against a DP54 rtol 1e-11 run of the same case;
* the same entry integrated by ``scipy.integrate.solve_ivp(method='DOP853', rtol=1e-10,
  atol=1e-6)`` with a plain-Python right-hand side (``entry_gym.sim.dynamics.rhs`` run in a
  subprocess with ``NUMBA_DISABLE_JIT=1``, terminal altitude event), and the speed ratio;
* the cold-process time of ``import entry_gym.sim`` + the first ``simulate_entry`` with numba's
  on-disk cache warm (run twice, the second reported).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

CASE = {"altitude_m": 120e3, "speed_ms": 7600.0, "fpa_deg": -2.0, "heading_deg": 90.0}
BANK_DEG = 15.0
TERMINAL_M = 7000.0

_SCIPY_CHILD = r"""
import json, math, os, sys, time
import numpy as np
from scipy.integrate import solve_ivp
from entry_gym.sim import EntryState, Vehicle
from entry_gym.sim import dynamics, earth
from entry_gym.sim.mission import vehicle_params
case, bank_deg, terminal, repeats = json.loads(sys.argv[1])
assert os.environ.get("NUMBA_DISABLE_JIT") == "1"
assert not hasattr(dynamics.rhs, "py_func"), "numba is not disabled"
veh = Vehicle()
x0 = EntryState.from_interface(**case)
y0 = x0.as_array(veh.mass_kg)
p = vehicle_params(veh)
p[dynamics.P_BANK_CMD_RAD] = math.radians(bank_deg)
p[dynamics.P_BANK_RATE_RADS] = 0.0
tab = veh.aero.as_array()
dpert = dynamics.nominal_density_perturbation()
ncalls = [0]

def f(t, y):
    ncalls[0] += 1
    out = np.empty(8)
    dynamics.rhs(t, y, out, p, tab, dpert)
    return out

def ev(t, y):
    return earth.altitude_m(y[0], y[1], y[2]) - terminal
ev.terminal = True
ev.direction = -1
times = []
for _ in range(repeats):
    ncalls[0] = 0
    t0 = time.perf_counter()
    sol = solve_ivp(f, (x0.time_s, x0.time_s + 3600.0), y0, method="DOP853", rtol=1e-10,
                    atol=1e-6, events=ev)
    times.append(time.perf_counter() - t0)
yf = sol.y_events[0][0]
print(json.dumps({"times": times, "nfev": int(sol.nfev), "position": yf[:3].tolist(),
                  "t_end": float(sol.t_events[0][0]), "status": int(sol.status)}))
"""

_COLD_CHILD = r"""
import time
t0 = time.perf_counter()
import entry_gym.sim as s
t1 = time.perf_counter()
x0 = s.EntryState.from_interface(altitude_m=120e3, speed_ms=7600.0, fpa_deg=-2.0,
                                 heading_deg=90.0)
tr = s.simulate_entry(x0, bank_deg=15.0, integrator=s.Integrator(method="rk4", entry_step_s=1.0))
tr.summary()
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def _median_time(fn, n):
    fn()  # warm (JIT, caches)
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=25, help="timed runs per case (median, >= 20)")
    args = ap.parse_args(argv)

    from entry_gym.sim import EntryState, Integrator, MissionSpec, simulate_entry, simulate_mission

    x0 = EntryState.from_interface(**CASE)

    def entry(method, **kw):
        def run():
            tr = simulate_entry(x0, bank_deg=BANK_DEG, integrator=Integrator(method=method, **kw),
                                terminal_altitude_m=TERMINAL_M)  # fmt: skip
            tr.summary()
            tr.columns()
            return tr

        return run

    def mission(**kw):
        def run():
            tr = simulate_mission(MissionSpec(**kw))
            tr.summary()
            tr.columns()
            return tr

        return run

    ref_entry = entry("dp54", rtol=1e-11)()
    ref_mission = mission(integrator=Integrator(method="dp54", rtol=1e-11))()

    def err(tr, ref):
        return float(np.linalg.norm(tr.states[-1, :3] - ref.states[-1, :3]))

    rows = []
    cases = [
        ("simulate_entry RK4 h=1 s", entry("rk4", entry_step_s=1.0), ref_entry),
        ("simulate_entry DP54 rtol=1e-8", entry("dp54", rtol=1e-8), ref_entry),
        ("simulate_mission(MissionSpec()) RK4", mission(), ref_mission),
    ]
    for name, fn, ref in cases:
        t = _median_time(fn, args.runs)
        tr = fn()
        rows.append((name, t, len(tr), err(tr, ref)))

    # scipy DOP853 with the plain-Python kernel in a fresh process
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    payload = json.dumps([CASE, BANK_DEG, TERMINAL_M, 3])
    out = subprocess.run([sys.executable, "-c", _SCIPY_CHILD, payload], env=env, cwd=ROOT,
                         capture_output=True, text=True, check=True)  # fmt: skip
    sp = json.loads(out.stdout.strip().splitlines()[-1])
    sp_t = statistics.median(sp["times"])
    sp_err = float(np.linalg.norm(np.array(sp["position"]) - ref_entry.states[-1, :3]))

    # cold process: import + first simulate_entry, numba cache warm (second of two runs)
    cold = []
    for _ in range(2):
        t0 = time.perf_counter()
        o = subprocess.run([sys.executable, "-c", _COLD_CHILD], cwd=ROOT, capture_output=True,
                           text=True, check=True)  # fmt: skip
        wall = time.perf_counter() - t0
        t_imp, t_first = map(float, o.stdout.split())
        cold.append((t_imp, t_first, wall))

    print(f"entry case: {CASE}, bank {BANK_DEG} deg, to {TERMINAL_M / 1e3:.0f} km; "
          f"median of {args.runs} warm runs; errors vs DP54 rtol=1e-11")  # fmt: skip
    print(f"{'case':<44s} {'time [ms]':>10s} {'samples':>8s} {'terminal err [m]':>17s}")
    for name, t, n, e in rows:
        print(f"{name:<44s} {t * 1e3:10.3f} {n:8d} {e:17.3e}")
    print(f"{'scipy DOP853 rtol=1e-10, plain-Python rhs':<44s} {sp_t * 1e3:10.1f} "
          f"{'nfev=' + str(sp['nfev']):>8s} {sp_err:17.3e}")  # fmt: skip
    print(f"speed ratio scipy/plain-Python vs entry_gym: {sp_t / rows[0][1]:.0f}x (RK4 1 s), "
          f"{sp_t / rows[1][1]:.0f}x (DP54 1e-8)")  # fmt: skip
    t_imp, t_first, wall = cold[1]
    print(f"fresh process, numba cache warm (2nd of 2): import entry_gym.sim {t_imp:.3f} s, "
          f"first simulate_entry+summary {t_first:.3f} s, process wall {wall:.3f} s "
          f"(1st run: {cold[0][0]:.3f} + {cold[0][1]:.3f} s)")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
