"""Campaigns: Monte Carlo evaluation, training seeds and tuning trials as tasks on a backend.

One module runs every fan-out of the package (DESIGN.md, "Campaigns"). Work is cut into tasks of
plain data (configs as dicts, cases or their ``(seed, index)`` keys, policy specs), never env or
policy objects; a worker builds its env and policies once per process and keeps them. Backends:

* ``serial``: in this process (the reference);
* ``process``: a :class:`concurrent.futures.ProcessPoolExecutor` on this machine (``spawn``);
* ``ray``: tasks on a Ray cluster (``--address``) or a local Ray started with ``--workers`` CPUs.

Ray and Optuna are imported here only, lazily (the ``ray`` extra).

Before fanning out, numba's on-disk cache is warmed once per node by a single task, and every
worker takes a file lock in the node-local cache folder (``NUMBA_CACHE_DIR``, default
``<tmp>/entry-gym-numba-<user>``) around its first kernel calls, so no two processes compile the
same kernel at once. Workers run one torch thread.

Evaluation campaigns (:func:`run_evaluation`) cut each policy's cases into chunks of
``chunk_size`` cases (a function of the case count and ``chunk_size`` only, never of the worker
count), fly each chunk in lockstep batches of ``batch_size`` cases (one ``predict`` per guidance
cycle serves the batch), and return rows. Only the driver writes: one JSON file per chunk under
``OUT/chunks/``, written to a temporary name and renamed, beside ``OUT/campaign.json`` (the
plan). ``resume=True`` keeps the stored chunks of the same plan and flies the rest; the tables
are computed from the stored rows. Per-case results do not depend on the backend or the worker
count at the same chunk and batch size (tested).
"""

from __future__ import annotations

import contextlib
import getpass
import hashlib
import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from entry_gym.errors import InputError, RunError

BACKENDS = ("serial", "process", "ray")
PLAN_SCHEMA = "entry-gym/campaign/v1"
CHUNK_SCHEMA = "entry-gym/campaign-chunk/v1"
#: Histories kept per policy for the figures (they draw the first 60 cases).
N_HISTORIES = 60
DEFAULT_CHUNK_SIZE = 100


# ------------------------------------------------------------------------- worker side
def numba_cache_dir() -> str:
    """The node-local numba cache folder the workers use (``NUMBA_CACHE_DIR`` if set)."""
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return env
    try:
        user = getpass.getuser()
    except Exception:  # no user name (containers): the uid
        user = str(os.getuid()) if hasattr(os, "getuid") else "user"
    return str(Path(tempfile.gettempdir()) / f"entry-gym-numba-{user}")


@contextlib.contextmanager
def file_lock(path: Path) -> Iterator[None]:
    """An exclusive ``flock`` on ``path`` (created), held for the ``with`` block (POSIX)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as fh:
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock
            yield
            return
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


_SETUP: dict[str, Any] = {}


def worker_setup(cache_dir: str | None) -> None:
    """Once per worker process: numba's cache folder (before numba loads), one torch thread."""
    if _SETUP.get("done"):
        return
    if cache_dir and "numba" not in sys.modules:
        os.environ["NUMBA_CACHE_DIR"] = cache_dir
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    _SETUP["done"] = True
    _SETUP["cache_dir"] = cache_dir


def warm_kernels(task: dict) -> dict:
    """Call every compiled kernel a campaign uses once, under the node's cache lock.

    ``task``: ``{"env": EnvConfig dump, "pc": bool}``. The first process on a node compiles
    (and writes numba's cache); the others wait for the lock and then load the cache.
    """
    key = json.dumps(task, sort_keys=True, default=str)
    warmed = _SETUP.setdefault("warmed", set())
    t0 = time.perf_counter()
    if key not in warmed:
        cache = os.environ.get("NUMBA_CACHE_DIR") or _SETUP.get("cache_dir")
        lock = Path(cache or tempfile.gettempdir()) / ".entry-gym-warm.lock"
        with file_lock(lock):
            from agents.episodes import fly_cases
            from agents.policies import make_policy
            from entry_gym.envs import campaign_case

            cfg = _env_from_dump(task["env"])
            case = campaign_case(cfg, 0, 0)  # a case of this env (v1 cases carry more keys)
            fly_cases(make_policy("fixed:0", cfg), cfg, [case])
            if task.get("pc"):
                fly_cases(make_policy("pc", cfg), cfg, [case])
        warmed.add(key)
    import socket

    return {"node": socket.gethostname(), "pid": os.getpid(), "s": time.perf_counter() - t0}


def _env_from_dump(dump: dict):
    from entry_gym.config import EnvConfig, validate

    return validate(EnvConfig, dump, "campaign env config")


_CONTEXTS: dict[str, tuple[Any, Any]] = {}


def _context(env_dump: dict, spec: str, trust_pickle: bool = False):
    """(env config, policy) for this process, built on first use and kept."""
    key = json.dumps([env_dump, spec, trust_pickle], sort_keys=True, default=str)
    if key not in _CONTEXTS:
        from agents.policies import make_policy

        cfg = _env_from_dump(env_dump)
        _CONTEXTS[key] = (cfg, make_policy(spec, cfg, trust_pickle))
    return _CONTEXTS[key]


def _plain(v):
    """numpy scalars and arrays as JSON-ready Python values (floats round-trip exactly)."""
    if hasattr(v, "tolist"):
        return v.tolist()
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


def run_chunk(task: dict) -> dict:
    """Fly one chunk: ``task`` holds the env dump, the policy spec, the case indices and either
    the cases (frozen set) or the campaign seed; returns the rows, the cases and the histories
    of the cases with index < ``N_HISTORIES``, and the chunk's CPU and wall time [s]."""
    from agents.episodes import fly_cases
    from entry_gym.envs import campaign_cases

    warm_kernels({"env": task["env"], "pc": task["spec"].startswith("pc")})
    cfg, policy = _context(task["env"], task["spec"], task.get("trust_pickle", False))
    cpu0, wall0 = time.process_time(), time.perf_counter()
    start, stop = task["start"], task["stop"]
    cases = task.get("cases")
    if cases is None:
        cases = campaign_cases(cfg, task["seed"], start, stop)
    b = task["batch_size"]
    rows: list[dict] = []
    hist: dict[str, dict] = {}
    for a in range(0, len(cases), b):
        r, h = fly_cases(policy, cfg, cases[a : a + b])
        rows += [_plain(x) for x in r]
        for k, hh in enumerate(h):
            i = start + a + k
            if i < N_HISTORIES:
                hist[str(i)] = _plain(hh)
    return {
        "schema": CHUNK_SCHEMA,
        "key": task["key"],
        "spec": task["spec"],
        "start": start,
        "stop": stop,
        "rows": rows,
        "cases": cases,
        "histories": hist,
        "cpu_s": time.process_time() - cpu0,  # this process's CPU time for the chunk
        "wall_s": time.perf_counter() - wall0,
    }


def _invoke(fn: Callable[[Any], Any], arg: Any, cache_dir: str | None) -> Any:
    worker_setup(cache_dir)
    return fn(arg)


# ------------------------------------------------------------------------- backends
class Pool:
    """Run ``fn(arg)`` tasks on a backend; results come back as they finish."""

    def __init__(self, backend: str = "serial", workers: int | None = None,
                 address: str | None = None) -> None:  # fmt: skip
        if backend not in BACKENDS:
            raise InputError(f"--backend {backend!r} is not one of {', '.join(BACKENDS)}")
        if workers is not None and workers < 1:
            raise InputError(f"--workers {workers} must be >= 1")
        if address is not None and backend != "ray":
            raise InputError(f"--address {address!r} needs --backend ray")
        self.backend = backend
        self.cache_dir = numba_cache_dir()
        self._pending: dict[int, Any] = {}
        self._next = 0
        self._own_ray = False
        if backend == "process":
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            self.workers = workers or max(os.cpu_count() or 1, 1)
            self._ex = ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn"),
                                           initializer=_process_init,
                                           initargs=(self.cache_dir, list(sys.path)))  # fmt: skip
        elif backend == "ray":
            ray = _ray()
            if not ray.is_initialized():
                try:
                    if address is not None:
                        ray.init(address=address, include_dashboard=False,
                                 log_to_driver=False)  # fmt: skip
                    else:
                        ray.init(num_cpus=workers or os.cpu_count(), include_dashboard=False,
                                 log_to_driver=False)  # fmt: skip
                except (ConnectionError, RuntimeError, ValueError) as err:
                    msg = str(err).splitlines()[0] if str(err) else type(err).__name__
                    raise RunError(f"--address {address!r}: cannot join Ray ({msg})") from None
                self._own_ray = True
            self.workers = int(ray.cluster_resources().get("CPU", 1))
            self._remote = ray.remote(num_cpus=1)(_invoke)
        else:
            self.workers = 1

    def submit(self, fn: Callable[[Any], Any], arg: Any) -> int:
        h = self._next
        self._next += 1
        if self.backend == "process":
            self._pending[h] = self._ex.submit(fn, arg)
        elif self.backend == "ray":
            self._pending[h] = self._remote.remote(fn, arg, self.cache_dir)
        else:
            self._pending[h] = (fn, arg)
        return h

    def wait_one(self) -> tuple[int, Any]:
        """The handle and result of a finished task (the task's exception is raised)."""
        if not self._pending:
            raise RuntimeError("no task pending")
        if self.backend == "process":
            from concurrent.futures import FIRST_COMPLETED, wait

            done, _ = wait(list(self._pending.values()), return_when=FIRST_COMPLETED)
            fut = next(iter(done))
            h = next(k for k, f in self._pending.items() if f is fut)
            del self._pending[h]
            return h, fut.result()
        if self.backend == "ray":
            ray = _ray()
            refs = list(self._pending.values())
            ready, _ = ray.wait(refs, num_returns=1)
            h = next(k for k, r in self._pending.items() if r == ready[0])
            del self._pending[h]
            return h, ray.get(ready[0])
        h = min(self._pending)
        fn, arg = self._pending.pop(h)
        worker_setup_serial()
        return h, fn(arg)

    def warm(self, fn: Callable[[Any], Any], arg: Any) -> list[Any]:
        """Run ``fn(arg)`` once per node (one task each) and wait: numba's cache warm-up."""
        if self.backend == "ray":
            ray = _ray()
            from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

            refs = [
                self._remote.options(scheduling_strategy=NodeAffinitySchedulingStrategy(
                    n["NodeID"], soft=False)).remote(fn, arg, self.cache_dir)
                for n in ray.nodes() if n.get("Alive") and n.get("Resources", {}).get("CPU")
            ]  # fmt: skip
            return ray.get(refs)
        h = self.submit(fn, arg)
        while True:
            k, res = self.wait_one()
            if k == h:
                return [res]

    def imap_unordered(self, fn: Callable[[Any], Any], args: Iterable[Any],
                       window: int | None = None) -> Iterator[tuple[int, Any]]:  # fmt: skip
        """``(position, fn(arg))`` as they finish, at most ``window`` tasks in flight."""
        window = window or 2 * self.workers
        it = iter(enumerate(args))
        pos: dict[int, int] = {}
        for i, a in it:
            pos[self.submit(fn, a)] = i
            if len(pos) >= window:
                break
        while pos:
            h, res = self.wait_one()
            i = pos.pop(h)
            nxt = next(it, None)
            if nxt is not None:
                pos[self.submit(fn, nxt[1])] = nxt[0]
            yield i, res

    def close(self) -> None:
        if self.backend == "process":
            self._ex.shutdown(wait=True, cancel_futures=True)
        elif self.backend == "ray":
            for ref in self._pending.values():
                with contextlib.suppress(Exception):
                    _ray().cancel(ref, force=True)
            if self._own_ray:
                _ray().shutdown()
        self._pending.clear()

    def __enter__(self) -> Pool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _process_init(cache_dir: str, path: list[str]) -> None:
    for p in reversed(path):
        if p not in sys.path:
            sys.path.insert(0, p)
    worker_setup(cache_dir)


def worker_setup_serial() -> None:
    """Serial tasks run in the driver: one torch thread, as in the workers (same rounding).

    torch is set only when a network policy has already imported it (policies are built
    before the run starts): importing torch here for fixed banks or the predictor-corrector
    costs seconds, and a Ctrl-C landing inside torch's extension import aborts the process
    (a pybind11 terminate) instead of giving exit 130."""
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)


def _ray():
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    try:
        import ray
    except ImportError:
        raise InputError(
            "--backend ray needs Ray: pip install -e '.[ray]' (the 'ray' extra)"
        ) from None
    return ray


# ------------------------------------------------------------------------- evaluation campaign
def _write_json_atomic(path: Path, doc: Any) -> None:
    """Temporary file, fsync, rename (:func:`entry_gym.outdir.atomic_write_text`); NaN kept
    (a row may hold one, e.g. the gate time of an episode that never reached the gate)."""
    from entry_gym.outdir import atomic_write_text

    atomic_write_text(path, json.dumps(doc))


@contextlib.contextmanager
def campaign_folder(out: Path, force: bool = False, command: str = "") -> Iterator[Any]:
    """The folder of a resumable campaign (``evaluate --resume``), written in place.

    An :class:`entry_gym.outdir.RunFolder`: locked (a stale lock of a killed run is broken),
    its manifest removed while it is being written and written last by the caller
    (``folder.finish``). It is created when missing or empty, continued when it holds a
    campaign (``campaign.json``), and refused when it holds anything else (unless ``force``,
    which starts it over).
    """
    from entry_gym.outdir import RunFolder

    out = Path(out)
    exists = out.is_dir() and any(out.iterdir())
    if exists and not (out / "campaign.json").is_file() and not force:
        raise InputError(
            f"--resume {str(out)!r} exists and holds no campaign.json (not a campaign folder); "
            "choose another --out, or --force to replace it"
        )
    folder = RunFolder(out, force=force and not (out / "campaign.json").is_file(),
                       resume=exists, command=command)  # fmt: skip
    try:
        folder.invalidate()
        yield folder
    finally:
        folder.close()


def _cases_key(cases: list[dict] | None, seed: int | None, n: int) -> dict:
    if cases is None:
        return {"seed": seed, "n": n}
    digest = hashlib.sha256(json.dumps(cases, sort_keys=True).encode()).hexdigest()
    return {"sha256": digest, "n": n}


def run_evaluation(
    specs: list[str],
    env_config,
    out_dir: str | Path,
    cases: list[dict] | None = None,
    seed: int | None = None,
    n_cases: int | None = None,
    backend: str = "serial",
    workers: int | None = None,
    address: str | None = None,
    chunk_size: int | None = None,
    batch_size: int | None = None,
    resume: bool = False,
    progress: bool = True,
    trust_pickle: bool = False,
) -> tuple[dict[str, list[dict]], dict[str, list[dict]], list[dict]]:
    """Fly every policy on the same cases; returns (rows, histories, cases) from stored rows.

    Cases are either ``cases`` (a frozen set) or cases ``0 .. n_cases - 1`` of campaign ``seed``
    (:func:`entry_gym.envs.campaign_case`). Histories: the first ``N_HISTORIES``.
    """
    from tqdm.auto import tqdm

    if (cases is None) == (seed is None):
        raise InputError("give either cases (a frozen set) or seed and n_cases")
    n = len(cases) if cases is not None else int(n_cases or 0)
    if n < 1:
        raise InputError(f"--episodes {n} must be >= 1")
    k = DEFAULT_CHUNK_SIZE if chunk_size is None else int(chunk_size)
    if k < 1:
        raise InputError(f"--chunk-size {k} must be >= 1")
    b = k if batch_size is None else int(batch_size)
    if not 1 <= b <= k:
        raise InputError(f"--batch-size {b} must lie in [1, --chunk-size {k}]")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    chunks_dir = out / "chunks"
    env_dump = json.loads(json.dumps(env_config.model_dump(mode="json")))
    from entry_gym import __version__

    plan = {
        "schema": PLAN_SCHEMA,
        "entry_gym_version": __version__,
        "policies": list(specs),
        "cases": _cases_key(cases, seed, n),
        "chunk_size": k,
        "batch_size": b,
        "env": env_dump,
    }
    plan_file = out / "campaign.json"
    # the caller holds the folder (campaign_folder, or a staged temporary)
    if resume and plan_file.is_file():
        old = json.loads(plan_file.read_text())
        for key in plan:
            if key != "entry_gym_version" and old.get(key) != plan[key]:
                raise InputError(
                    f"--resume: {plan_file} was written for another campaign ({key!r} "
                    f"differs: {json.dumps(old.get(key))[:60]} there, "
                    f"{json.dumps(plan[key])[:60]} now); use a new --out or drop --resume"
                )
    elif chunks_dir.is_dir():
        for p in chunks_dir.glob("*.json"):
            p.unlink()
    chunks_dir.mkdir(exist_ok=True)
    _write_json_atomic(plan_file, plan)
    tasks, stored = [], 0
    for pi, spec in enumerate(specs):
        for start in range(0, n, k):
            stop = min(start + k, n)
            key = f"p{pi:03d}_c{start // k:07d}"
            if resume and _read_chunk(chunks_dir / f"{key}.json") is not None:
                stored += stop - start
                continue
            t = {"key": key, "spec": spec, "env": env_dump, "start": start, "stop": stop,
                 "batch_size": b, "trust_pickle": trust_pickle}  # fmt: skip
            if cases is None:
                t["seed"] = int(seed)
            else:
                t["cases"] = cases[start:stop]
            tasks.append(t)
    bar = tqdm(total=n * len(specs), initial=stored, desc="campaign", unit="episode",
               disable=not progress, smoothing=0.05)  # fmt: skip
    try:
        if tasks:
            with Pool(backend, workers, address) as pool:
                if backend != "serial":
                    pool.warm(
                        warm_kernels,
                        {"env": env_dump, "pc": any(s.startswith("pc") for s in specs)},
                    )
                for _, res in pool.imap_unordered(run_chunk, tasks):
                    _write_json_atomic(chunks_dir / f"{res['key']}.json", res)
                    bar.update(res["stop"] - res["start"])
    finally:
        bar.close()
    return _collect(chunks_dir, specs, n, k)


@contextlib.contextmanager
def _sweep_lock(out: Path, command: str) -> Iterator[None]:
    """The lock of a sweep folder (train --seeds, tune); a killed run's stale lock is broken."""
    from entry_gym.outdir import acquire_lock

    lock = acquire_lock(out, break_stale=True, command=command)
    try:
        yield
    finally:
        lock.release()


def _read_chunk(path: Path) -> dict | None:
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    return doc if isinstance(doc, dict) and doc.get("schema") == CHUNK_SCHEMA else None


def _collect(chunks_dir: Path, specs: list[str], n: int, k: int):
    rows: dict[str, list[dict]] = {}
    hist: dict[str, list[dict]] = {}
    cases: list[dict] = []
    for pi, spec in enumerate(specs):
        rows[spec], h = [], {}
        for start in range(0, n, k):
            doc = _read_chunk(chunks_dir / f"p{pi:03d}_c{start // k:07d}.json")
            if doc is None or doc["spec"] != spec or doc["start"] != start:
                raise RunError(f"{chunks_dir}: chunk of {spec} at case {start} missing or torn")
            rows[spec] += doc["rows"]
            h.update(doc["histories"])
            if pi == 0:
                cases += doc["cases"]
        import numpy as np

        hist[spec] = [
            {name: np.asarray(v) for name, v in h[str(i)].items()}
            for i in range(min(n, N_HISTORIES))
        ]
    return rows, hist, cases


# ------------------------------------------------------------------------- training sweeps
def train_task(task: dict) -> dict:
    """Train one run folder: ``{"config": TrainConfig dump, "run": folder, "command": str}``.

    A folder that holds a checkpoint (an interrupted earlier session) is resumed."""
    from agents.config import TrainConfig
    from agents.train import checkpoints, train
    from entry_gym.config import validate

    cfg = validate(TrainConfig, task["config"], "campaign train config")
    warm_kernels({"env": json.loads(json.dumps(cfg.env.model_dump(mode="json"))), "pc": False})
    run = Path(task["run"])
    resume = run.is_dir() and bool(checkpoints(run))
    stats = train(cfg, run, resume=resume, progress=False, force=not resume and run.is_dir(),
                  command=task.get("command", ""))  # fmt: skip
    return {"run": str(run), "seed": cfg.seed, "stats": stats, "best_J": best_eval_J(run)}


def _trial_task(task: dict) -> dict:
    """A tuning trial: :func:`train_task`, with a failure reported as a value, not raised."""
    try:
        return train_task(task)
    except Exception as err:  # a diverged or invalid trial fails alone; the study goes on
        return {"run": task["run"], "best_J": None, "error": f"{type(err).__name__}: {err}"}


def best_eval_J(run: Path) -> float:
    """The lowest mean J on the evaluation cases in a run's ``eval_curve.csv`` (inf if none)."""
    import csv

    curve = Path(run) / "eval_curve.csv"
    if not curve.is_file():
        return float("inf")
    with curve.open() as fh:
        vals = [float(r["J_mean"]) for r in csv.DictReader(fh)]
    return min(vals) if vals else float("inf")


def _run_done(run: Path, cfg) -> bool:
    """A complete run folder (manifest written) that reached ``n_timesteps``."""
    f = run / "train_stats.json"
    if not f.is_file() or not (run / "manifest.json").is_file():
        return False
    try:
        return json.loads(f.read_text()).get("timesteps", 0) >= cfg.n_timesteps
    except (OSError, json.JSONDecodeError):
        return False


def train_seeds(cfg, seeds: list[int], out_dir: str | Path, backend: str = "serial",
                workers: int | None = None, address: str | None = None,
                command: str = "", progress: bool = True) -> dict:  # fmt: skip
    """One complete run folder per seed (``OUT/seed_<S>``) and the aggregated learning curve.

    Finished seeds (``train_stats.json`` at ``n_timesteps``) are kept, not retrained.
    """
    from tqdm.auto import tqdm

    if not seeds or len(set(seeds)) != len(seeds):
        raise InputError(f"--seeds {seeds} must be distinct integers")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tasks, runs = [], []
    for s in seeds:
        run = out / f"seed_{s}"
        runs.append(run)
        c = cfg.model_copy(update={"seed": int(s)})
        if not _run_done(run, c):
            tasks.append({"config": json.loads(json.dumps(c.model_dump(mode="json"))),
                          "run": str(run), "command": command})  # fmt: skip
    with _sweep_lock(out, command):
        if tasks:
            bar = tqdm(total=len(seeds), initial=len(seeds) - len(tasks), desc="train",
                       unit="seed", disable=not progress)  # fmt: skip
            with Pool(backend, workers, address) as pool:
                for _ in pool.imap_unordered(train_task, tasks):
                    bar.update(1)
            bar.close()
        curve = aggregate_curves(runs, out)
    return {"runs": [str(r) for r in runs], "curve": curve}


CURVE_KEYS = ("J_mean", "J_p95", "miss_p95_m", "failed")


def aggregate_curves(runs: list[Path], out: Path) -> dict:
    """``learning_curve.csv`` and ``.png``: per evaluation point, the mean, standard deviation
    (ddof=1), min and max over seeds of each run's evaluation statistics."""
    import csv

    import numpy as np

    per_run = []
    for run in runs:
        f = Path(run) / "eval_curve.csv"
        if not f.is_file():
            raise RunError(f"{run}: no eval_curve.csv (training wrote no evaluation)")
        with f.open() as fh:
            per_run.append({int(float(r["timesteps"])): r for r in csv.DictReader(fh)})
    steps = sorted(set.intersection(*(set(d) for d in per_run)))
    if not steps:
        raise RunError(f"{out}: the seeds share no evaluation timesteps")
    table = []
    for t in steps:
        rec: dict[str, float] = {"timesteps": t, "n_seeds": len(per_run)}
        for key in CURVE_KEYS:
            v = np.array([float(d[t][key]) for d in per_run])
            rec[f"{key}_mean"] = float(v.mean())
            rec[f"{key}_std"] = float(v.std(ddof=1)) if v.size > 1 else 0.0
            rec[f"{key}_min"] = float(v.min())
            rec[f"{key}_max"] = float(v.max())
        table.append(rec)
    with (out / "learning_curve.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(table[0]))
        w.writeheader()
        w.writerows(table)
    _plot_curve(table, out / "learning_curve.png", [Path(r).name for r in runs])
    return {"timesteps": steps, "J_mean": [r["J_mean_mean"] for r in table]}


def _plot_curve(table: list[dict], path: Path, names: list[str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    ts = np.array([r["timesteps"] for r in table], dtype=float)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, label in ((axes[0], "J_mean", "mean J on the evaluation cases"),
                           (axes[1], "miss_p95_m", "p95 judged miss [m]")):  # fmt: skip
        m = np.array([r[f"{key}_mean"] for r in table])
        s = np.array([r[f"{key}_std"] for r in table])
        lo = np.array([r[f"{key}_min"] for r in table])
        hi = np.array([r[f"{key}_max"] for r in table])
        ax.fill_between(ts, lo, hi, alpha=0.15, label="min-max over seeds")
        ax.fill_between(ts, m - s, m + s, alpha=0.3, label="mean +- 1 std")
        ax.plot(ts, m, "o-", label=f"mean of {len(names)} seeds")
        ax.set_xlabel("timesteps")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------------- tuning
def sample_ppo_params(trial, n_envs: int) -> dict:
    """The PPO search space (a subset of RL Zoo's ``sample_ppo_params``), as config updates."""
    n_steps = trial.suggest_categorical("n_steps", [64, 128, 256, 512])
    batch = trial.suggest_categorical("batch_size", [64, 128, 256, 512])
    arch = trial.suggest_categorical("net_arch", ["small", "medium"])
    return {
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 1e-3, log=True),
        "n_steps": n_steps,
        "batch_size": min(batch, n_steps * n_envs),
        "n_epochs": trial.suggest_categorical("n_epochs", [5, 10, 20]),
        "gamma": trial.suggest_categorical("gamma", [0.99, 0.995, 0.999, 0.9999]),
        "gae_lambda": trial.suggest_categorical("gae_lambda", [0.9, 0.95, 0.98, 0.99]),
        "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3]),
        "ent_coef": trial.suggest_float("ent_coef", 1e-8, 1e-2, log=True),
        "log_std_init": trial.suggest_float("log_std_init", -2.0, 0.0),
        "net_arch": {"small": [64, 64], "medium": [256, 256]}[arch],
    }


def tune(cfg, n_trials: int, out_dir: str | Path, backend: str = "serial",
         workers: int | None = None, address: str | None = None,
         command: str = "", progress: bool = True) -> dict:  # fmt: skip
    """Optuna search over PPO hyperparameters; each trial a complete run folder.

    The study lives in ``OUT/optuna_journal.log`` (Optuna's journal storage, as RL Zoo uses), so
    a rerun with the same ``OUT`` continues it up to ``n_trials`` finished trials. Objective:
    the best mean J on the evaluation cases during the trial (minimised; TPE seeded with the
    config's seed). Writes ``trials.csv``, ``best_trial.json`` and ``best_config.yaml`` (a
    training config: ``entry-gym train --config OUT/best_config.yaml``).
    """
    import yaml
    from tqdm.auto import tqdm

    if cfg.algo not in ("ppo", "recurrent_ppo"):
        raise InputError(f"entry-gym tune searches PPO's settings (ppo:); the config's algo is "
                         f"{cfg.algo!r}: use algo ppo or recurrent_ppo, or RL Zoo's "
                         "hyperparameter search for the others")  # fmt: skip
    try:
        import optuna
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend
    except ImportError:
        raise InputError("entry-gym tune needs Optuna: pip install -e '.[ray]'") from None
    if n_trials < 1:
        raise InputError(f"--trials {n_trials} must be >= 1")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = JournalStorage(JournalFileBackend(str(out / "optuna_journal.log")))
    study = optuna.create_study(study_name=cfg.name, storage=storage, direction="minimize",
                                sampler=optuna.samplers.TPESampler(seed=cfg.seed),
                                load_if_exists=True)  # fmt: skip
    TS = optuna.trial.TrialState
    for t in study.get_trials(deepcopy=False, states=(TS.RUNNING,)):
        study.tell(t.number, state=TS.FAIL)  # an interrupted earlier session: rerun its slot
    done = len(study.get_trials(deepcopy=False, states=(TS.COMPLETE,)))
    todo = max(n_trials - done, 0)
    with _sweep_lock(out, command):
        if todo:
            bar = tqdm(total=n_trials, initial=done, desc="tune", unit="trial",
                       disable=not progress)  # fmt: skip
            with Pool(backend, workers, address) as pool:
                running: dict[int, Any] = {}
                asked = 0
                while asked < todo or running:
                    while asked < todo and len(running) < pool.workers:
                        trial = study.ask()
                        ppo = cfg.ppo.model_copy(update=sample_ppo_params(trial, cfg.n_envs))
                        c = cfg.model_copy(update={"ppo": ppo})
                        run = out / f"trial_{trial.number:03d}"
                        trial.set_user_attr("run", str(run))
                        h = pool.submit(_trial_task, {
                            "config": json.loads(json.dumps(c.model_dump(mode="json"))),
                            "run": str(run), "command": command})  # fmt: skip
                        running[h] = trial
                        asked += 1
                    h, res = pool.wait_one()
                    trial = running.pop(h)
                    if res["best_J"] is None or not math.isfinite(res["best_J"]):
                        trial.set_user_attr("error", res.get("error", "no evaluation"))
                        study.tell(trial, state=TS.FAIL)
                    else:
                        study.tell(trial, res["best_J"])
                    bar.update(1)
            bar.close()
        if not study.get_trials(deepcopy=False, states=(TS.COMPLETE,)):
            raise RunError(f"{out}: no trial finished (see trials.csv for their errors)")
        best = study.best_trial
        run = Path(best.user_attrs["run"])
        doc = yaml.safe_load((run / "resolved_config.yaml").read_text())
        if doc.get("eval_cases_path"):
            doc["eval"]["cases"] = doc["eval_cases_path"]
        (out / "best_config.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
        info = {"number": best.number, "value": best.value, "params": best.params,
                "run": str(run)}  # fmt: skip
        (out / "best_trial.json").write_text(json.dumps(info, indent=2))
        _write_trials_csv(study, out / "trials.csv")
    return info


def _write_trials_csv(study, path: Path) -> None:
    import csv

    trials = study.get_trials(deepcopy=False)
    names = sorted({k for t in trials for k in t.params})
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["number", "state", "value", *names, "run"])
        for t in trials:
            w.writerow([t.number, t.state.name, t.value, *[t.params.get(k) for k in names],
                        t.user_attrs.get("run", "")])  # fmt: skip
