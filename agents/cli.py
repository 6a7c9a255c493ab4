"""``entry-gym train | evaluate | make-cases | demo | import-zoo | oracle`` (added to
entry-gym)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from agents.resources import PRETRAINED_DIR, resolve_cases
from entry_gym.errors import InputError

DEFAULT_ENV = "entry_guidance"  # configs/env/entry_guidance.yaml, found by entry_gym.resources
DEFAULT_CASES = "dispersed_200"  # agents/cases/dispersed_200.json, found by agents.resources
PRETRAINED = PRETRAINED_DIR / "ppo_entry"
TRUST_PICKLE_HELP = (
    "allow loading pickle-based stable-baselines3 zips and vecnormalize.pkl files: this RUNS "
    "CODE from those files; use it only for files from a source you trust"
)


def _protect_shipped() -> None:
    from entry_gym.outdir import protect

    here = Path(__file__).resolve().parent
    protect(here / "cases")
    protect(here / "pretrained")
    protect(here / "oracles")


_protect_shipped()


def _command(args: argparse.Namespace) -> str:
    import shlex

    return shlex.join(["entry-gym", *getattr(args, "argv", [])])


def _env_config(path: str | Path | None):
    """The env config of ``--env`` (a path, a ``configs/env/...`` path or a shipped name;
    default the shipped one), checked by building the env."""
    from entry_gym.config import ConfigError, load_config
    from entry_gym.envs import make_env
    from entry_gym.resources import resolve_config

    cfg = load_config(resolve_config(path or DEFAULT_ENV, "env", "--env"), "env")
    try:
        make_env(cfg)  # e.g. a nominal deboost that misses the interface
    except ConfigError as err:
        raise ConfigError(f"{path or DEFAULT_ENV}: {err}") from None
    return cfg


def cmd_train(args: argparse.Namespace) -> int:
    from agents.train import checkpoints, load_resolved, load_train_config, train
    from entry_gym.cli import check_out_dir
    from entry_gym.config import override
    from entry_gym.envs.dispersions import read_case_file
    from entry_gym.errors import InputError

    if args.seeds is not None:
        return _train_seeds(args)
    if args.backend != "serial" or args.workers is not None or args.address is not None:
        raise InputError("--backend, --workers and --address need --seeds (one run per seed)")
    if args.resume is not None:
        run = Path(args.resume)
        if not run.is_dir():
            raise InputError(f"--resume {str(run)!r}: the run folder does not exist")
        if (args.config is not None or args.seed is not None or args.out is not None
                or args.init_from is not None):  # fmt: skip
            raise InputError("--resume RUN_DIR continues that run: give no --config, --seed, "
                             "--init-from or --out with it (only --timesteps)")  # fmt: skip
        cfg = load_resolved(run)
        if not checkpoints(run):
            raise InputError(f"--resume {str(run)!r}: no checkpoint to resume from "
                             "(checkpoints/step_*)")  # fmt: skip
        cfg = override(cfg, {"n_timesteps": ("--timesteps", args.timesteps)})
    else:
        if args.config is None:
            raise InputError("--config is required (or --resume RUN_DIR)")
        from entry_gym.resources import resolve_config

        cfg = load_train_config(resolve_config(args.config, "train"))
        cfg = override(cfg, {"n_timesteps": ("--timesteps", args.timesteps),
                             "seed": ("--seed", args.seed)})  # fmt: skip
        if args.init_from is not None:
            cur = cfg.init_from.model_dump() if cfg.init_from is not None else {}
            cfg = override(cfg, {"init_from": ("--init-from", {**cur, "policy": args.init_from})})
        if cfg.init_from is not None:
            from agents.train import read_init_policy

            read_init_policy(cfg.init_from)  # a bad spec fails before any write
        run = Path(args.out) if args.out else Path("runs") / f"{cfg.name}_seed{cfg.seed}"
    if cfg.eval_cases_path is None:
        raise InputError(f"{args.config or run}: eval.cases must name a case file")
    read_case_file(cfg.eval_cases_path)  # a bad evaluation case file fails before any write
    check_out_dir("--out", run)
    if args.resume is None:
        from entry_gym.outdir import check_target

        check_target(run, args.force, allow="--force (or --resume)")  # before any work
    print(f"training {cfg.name} ({cfg.algo}): {cfg.n_timesteps} timesteps, {cfg.n_envs} envs, "
          f"seed {cfg.seed} -> {run}")  # fmt: skip
    stats = train(cfg, run, resume=args.resume is not None, progress=not args.no_progress,
                  force=args.force, command=_command(args))  # fmt: skip
    if stats["interrupted"]:
        print(f"interrupted at {stats['timesteps']} timesteps; saved a checkpoint. "
              f"Continue with: entry-gym train --resume {run}")  # fmt: skip
    print(
        f"done: {stats['timesteps']} timesteps, {stats['wall_s']:.1f} s, "
        f"{stats['frames_per_s']:.0f} frames/s, env {100 * stats['env_fraction']:.1f} % of "
        f"the time; policies in {run / 'final'} and {run / 'best'} (sb3:{run}@final, "
        f"sb3:{run})"
    )
    return 0


def _train_config(args: argparse.Namespace):
    from agents.train import load_train_config
    from entry_gym.config import override
    from entry_gym.envs.dispersions import read_case_file
    from entry_gym.errors import InputError

    if args.config is None:
        raise InputError("--config is required")
    cfg = load_train_config(args.config)
    cfg = override(cfg, {"n_timesteps": ("--timesteps", args.timesteps)})
    if cfg.eval_cases_path is None:
        raise InputError(f"{args.config}: eval.cases must name a case file")
    read_case_file(cfg.eval_cases_path)  # a bad evaluation case file fails before any work
    return cfg


def _train_seeds(args: argparse.Namespace) -> int:
    from agents.campaign import train_seeds
    from entry_gym.cli import check_out_dir
    from entry_gym.errors import InputError

    if args.init_from is not None:
        raise InputError("--seeds: --init-from does not apply (set init_from: in the config)")
    if args.resume is not None or args.seed is not None or args.force:
        raise InputError("--seeds trains one folder per seed: --seed, --resume and --force do "
                         "not apply (rerun the same command: finished seeds are kept, "
                         "interrupted ones resume)")  # fmt: skip
    cfg = _train_config(args)
    out = Path(args.out) if args.out else Path("runs") / f"{cfg.name}_seeds"
    check_out_dir("--out", out)
    print(f"training {cfg.name} with seeds {args.seeds} on backend {args.backend} -> {out}")
    t0 = time.perf_counter()
    res = train_seeds(cfg, args.seeds, out, backend=args.backend, workers=args.workers,
                      address=args.address, command=_command(args),
                      progress=not args.no_progress)  # fmt: skip
    j = res["curve"]["J_mean"]
    print(f"done ({time.perf_counter() - t0:.1f} s): runs {', '.join(res['runs'])}; mean J "
          f"over seeds at the last evaluation {j[-1]:.4f}; {out}/learning_curve.csv, "
          "learning_curve.png")  # fmt: skip
    return 0


def cmd_tune(args: argparse.Namespace) -> int:
    from agents.campaign import tune
    from entry_gym.cli import check_out_dir

    cfg = _train_config(args)
    out = Path(args.out) if args.out else Path("runs") / f"{cfg.name}_tune"
    check_out_dir("--out", out)
    print(f"tuning {cfg.name}: {args.trials} trials of {cfg.n_timesteps} timesteps on backend "
          f"{args.backend} -> {out}")  # fmt: skip
    best = tune(cfg, args.trials, out, backend=args.backend, workers=args.workers,
                address=args.address, command=_command(args),
                progress=not args.no_progress)  # fmt: skip
    print(f"best trial {best['number']}: best mean J {best['value']:.4f} ({best['run']}); "
          f"config in {out}/best_config.yaml, all trials in {out}/trials.csv")  # fmt: skip
    return 0


def _cases(args: argparse.Namespace, env_cfg) -> tuple[dict, str]:
    """The case source of evaluate: ``{"cases": [...]}`` (a frozen file) or ``{"cases": None,
    "seed": S, "n_cases": N}`` (cases from (seed, index), rebuilt by every worker)."""
    from agents.config import EvaluateFlags
    from entry_gym.config import check_flags
    from entry_gym.envs.dispersions import read_case_file
    from entry_gym.errors import InputError

    flags = check_flags(EvaluateFlags, {"--episodes": args.episodes, "--seed": args.seed})
    if args.cases is not None and args.episodes is not None:
        raise InputError("give either --cases FILE or --episodes N --seed S, not both")
    n_first = getattr(args, "n_cases", None)
    if n_first is not None and flags.episodes is not None:
        raise InputError("--n-cases takes the first N of a case file (--cases); with "
                         "--episodes give the number of cases there")  # fmt: skip
    if n_first is not None and n_first < 1:
        raise InputError(f"--n-cases {n_first}: must be an integer >= 1")
    if flags.episodes is not None:
        return {"cases": None, "seed": flags.seed, "n_cases": flags.episodes}, (
            f"{flags.episodes} cases drawn from '{env_cfg.dispersions.name}' with seed {flags.seed}"
        )
    path = resolve_cases(args.cases if args.cases is not None else DEFAULT_CASES)
    cases, meta = read_case_file(path)
    if not isinstance(meta.get("seed"), int):  # written by hand, not drawn by make-cases
        from entry_gym.envs import EntryGuidanceEnv

        env = EntryGuidanceEnv(env_cfg)
        for i, case in enumerate(cases):
            reason = env.interface_reason(case)
            if reason:
                raise InputError(f"{path}: case {i} (hand-written: the file has no draw seed) "
                                 f"cannot reach the interface: {reason}")  # fmt: skip
    if n_first is not None and n_first < len(cases):
        return {"cases": cases[:n_first]}, (
            f"the first {n_first} of the {len(cases)} cases of case file {path}"
        )
    return {"cases": cases}, f"case file {path} ({len(cases)} cases)"


def _check_out_file(flag: str, out: Path) -> None:
    """A file to write: not a folder, its parent not a regular file."""
    from entry_gym.errors import InputError

    if out.is_dir():
        raise InputError(f"{flag} {str(out)!r} is a folder; give the file to write")
    parent = next((q for q in [out, *out.parents] if q.exists()), None)
    if parent is not None and parent != out and not parent.is_dir():
        raise InputError(f"{flag} {str(out)!r}: {str(parent)!r} is a file, not a folder")


def cmd_evaluate(args: argparse.Namespace) -> int:
    import dataclasses

    from agents.evaluate import (
        dispersion_model_description,
        evaluate_policies,
        prepare_policies,
        summary_markdown,
    )
    from agents.statistics import RequirementSpec
    from entry_gym.cli import check_out_dir, write_run_metadata
    from entry_gym.envs.dispersions import read_case_file

    env_cfg = _env_config(args.env)
    requirements = RequirementSpec(
        miss_thresholds_km=tuple(args.miss_thresholds_km),
        confidence=args.confidence,
        target_probability=args.target_probability,
    )  # InputError (exit 2) naming the flag
    source, desc = _cases(args, env_cfg)
    if args.episodes is not None:
        model = env_cfg.dispersions.model_dump()
    else:
        model = read_case_file(resolve_cases(args.cases or DEFAULT_CASES))[1].get(
            "dispersions", "unrecorded"
        )
    requirements = dataclasses.replace(
        requirements, dispersion_model=dispersion_model_description(model, desc)
    )
    specs = args.policy or ["fixed:0", "fixed:15", "fixed:45"]
    from entry_gym.outdir import MANIFEST, check_target, staged_dir

    out = Path(args.out)
    check_out_dir("--out", out)
    policies = prepare_policies(specs, env_cfg, args.trust_pickle)  # a bad spec fails first
    campaign = {"backend": args.backend, "workers": args.workers, "address": args.address,
                "chunk_size": args.chunk_size, "batch_size": args.batch_size,
                "resume": args.resume}  # fmt: skip
    if args.oracle is not None:
        from agents.oracle import oracle_for_cases
        from entry_gym.envs import campaign_cases

        if source["cases"] is None:  # the oracle's cases are a list: materialise the draw
            source = {"cases": campaign_cases(env_cfg, source["seed"], 0, source["n_cases"])}
        oracle_for_cases(args.oracle, source["cases"], env_cfg)  # fails before any work
    kw = {"progress": not args.no_progress, "plots": not args.no_plots, "policies": policies,
          "trust_pickle": args.trust_pickle, "requirements": requirements,
          "oracle": args.oracle, **campaign, **source}  # fmt: skip
    t0 = time.perf_counter()
    if args.resume:  # a resumable campaign: OUT written in place, chunk by chunk
        from agents.campaign import campaign_folder

        with campaign_folder(out, args.force, _command(args)) as folder:
            write_run_metadata(out, env_cfg.model_dump(), args.argv)
            summary = evaluate_policies(specs, env_config=env_cfg, out_dir=out, **kw)
            folder.finish("evaluation")
    else:  # all or nothing: a temporary sibling renamed into place at the end
        check_target(out, args.force)  # a non-empty --out fails before any work
        with staged_dir(out, force=args.force, kind="evaluation", command=_command(args)) as tmp:
            write_run_metadata(tmp, env_cfg.model_dump(), args.argv)
            summary = evaluate_policies(specs, env_config=env_cfg, out_dir=tmp, **kw)
    print(summary_markdown(summary, f"{desc}, env '{env_cfg.name}'"))
    if args.oracle is not None:
        from agents.oracle import gaps_markdown

        print(gaps_markdown(json.loads((out / "summary.json").read_text())["oracle"]))
    files = sorted(p.name for p in out.iterdir() if p.is_file() and p.name != MANIFEST)
    print(f"({time.perf_counter() - t0:.1f} s, backend {args.backend}) wrote {out}/: "
          f"{', '.join(files)}, chunks/")  # fmt: skip
    return 0


def cmd_oracle(args: argparse.Namespace) -> int:
    from agents.oracle import OracleSettings, check_starts, make_env, run_oracle
    from entry_gym.cli import check_out_dir, write_run_metadata
    from entry_gym.envs.dispersions import read_case_file
    from entry_gym.errors import InputError
    from entry_gym.outdir import check_target, staged_dir

    if args.extend is not None:
        return _oracle_extend(args)
    for flag, on in (("--add-restarts", args.add_restarts != 0),
                     ("--only-unconverged", args.only_unconverged)):  # fmt: skip
        if on:
            raise InputError(f"{flag} applies with --extend DIR only (a fresh run sets its "
                             "restarts with --restarts)")  # fmt: skip
    args.env = "EntryGuidance-v0" if args.env is None else args.env
    args.cases = resolve_cases(DEFAULT_CASES if args.cases is None else args.cases)
    cases, _ = read_case_file(args.cases)
    if args.n_cases is not None:
        if args.n_cases < 1:
            raise InputError(f"--n-cases {args.n_cases} must be >= 1")
        cases = cases[: args.n_cases]
    if args.workers < 1:
        raise InputError(f"--workers {args.workers} must be >= 1")
    st = OracleSettings(n_knots=args.knots, n_reversals=args.reversals, restarts=args.restarts,
                        max_evals=args.max_evals, refine_knots=max(args.knots - 1, 0),
                        refine_evals=200 if args.refine_evals is None else args.refine_evals,
                        seed=args.seed, start=args.start,
                        popsize_growth=args.popsize_growth, start_sigma=args.start_sigma,
                        polish_evals=args.polish_evals, polish_sigma=args.polish_sigma,
                        reversal_evals=args.reversal_evals,
                        start_oracle=None if args.start_oracle is None else str(args.start_oracle),
                        sequence_knots=args.sequence_knots, tolfun=args.tolfun,
                        candidate_evals=args.candidate_evals,
                        refine_sigma=args.refine_sigma, refine_levels=args.refine_levels,
                        on_target=args.on_target,
                        refine_restarts=args.refine_restarts)  # fmt: skip
    env = make_env(args.env)  # a bad --env fails before any work
    check_starts(st, env, cases)  # so do a bad policy spec and a --start-oracle of other cases
    out = Path(args.out)
    check_out_dir("--out", out)
    t0 = time.perf_counter()
    meta = {"cases": str(args.cases)}
    if args.resume:  # written in place, case by case: an interrupted run keeps its cases
        from entry_gym.outdir import RunFolder

        exists = out.is_dir() and any(out.iterdir())
        if exists and not (out / "oracle.json").is_file():
            raise InputError(f"--resume {str(out)!r} holds no oracle.json (not an oracle "
                             "folder); choose another --out")  # fmt: skip
        folder = RunFolder(out, resume=exists, command=_command(args), break_stale=True)

        def before_write():  # only once the folder is known to be this run's
            folder.invalidate()
            write_run_metadata(out, argv=args.argv)

        try:
            summary = run_oracle(args.env, cases, st, out, meta=meta, workers=args.workers,
                                 progress=not args.no_progress, resume=True,
                                 before_write=before_write)  # fmt: skip
            folder.finish("oracle")
        finally:
            folder.close()
    else:
        check_target(out, args.force)
        with staged_dir(out, force=args.force, kind="oracle", command=_command(args)) as tmp:
            write_run_metadata(tmp, argv=args.argv)
            summary = run_oracle(args.env, cases, st, tmp, meta=meta, workers=args.workers,
                                 progress=not args.no_progress)  # fmt: skip
    j = summary["J"]
    print(f"oracle on {args.env}, {summary['n_cases']} cases: J mean {j['mean']:.4f} median "
          f"{j['median']:.4f} max {j['max']:.4f}; converged {summary['converged']}/"
          f"{summary['n_cases']} ({time.perf_counter() - t0:.1f} s); wrote {out}/oracle.csv, "
          "oracle.json, summary.json, summary.md")  # fmt: skip
    return 0


def _oracle_extend(args: argparse.Namespace) -> int:
    """``entry-gym oracle --extend DIR --out OUT``: more finer-knot levels on DIR's cases."""
    from agents.oracle import extend_oracle, read_oracle
    from entry_gym.cli import check_out_dir, write_run_metadata
    from entry_gym.errors import InputError
    from entry_gym.outdir import check_target, staged_dir

    for flag, value in (("--env", args.env), ("--cases", args.cases),
                        ("--n-cases", args.n_cases)):  # fmt: skip
        if value is not None:
            raise InputError(f"--extend takes the env and cases of {str(args.extend)!r}; "
                             f"leave out {flag}")  # fmt: skip
    applies = {"extend", "out", "refine_levels", "refine_evals", "refine_sigma", "seed",
               "workers", "no_progress", "force", "resume", "func", "_defaults", "argv",
               "command", "env", "cases", "n_cases", "add_restarts",
               "only_unconverged"}  # fmt: skip
    for dest, default in sorted(args._defaults.items()):
        if dest not in applies and getattr(args, dest, default) != default:
            flag = "--" + dest.replace("_", "-")
            raise InputError(
                f"{flag} does not apply with --extend (DIR's settings are kept; "
                "only --refine-levels, --refine-evals, --refine-sigma, "
                "--add-restarts, --only-unconverged, --seed and --workers do)"
            )
    if args.resume:
        raise InputError("--extend writes a new folder; --resume does not apply")
    if args.workers < 1:
        raise InputError(f"--workers {args.workers} must be >= 1")
    if args.add_restarts < 0:
        raise InputError(f"--add-restarts {args.add_restarts} must be an integer >= 0")
    if args.refine_levels < (0 if args.add_restarts > 0 else 1):
        raise InputError(f"--refine-levels {args.refine_levels} must be an integer >= 1 "
                         "(>= 0 with --add-restarts)")  # fmt: skip
    if args.refine_evals is not None and args.refine_evals < 1:
        raise InputError(f"--refine-evals {args.refine_evals} must be an integer >= 1 with "
                         "--extend (each new level runs that many candidates)")  # fmt: skip
    src = Path(args.extend)
    if src.is_file():  # an oracle file: its folder is what --out must not replace
        src = src.parent
    try:
        read_oracle(args.extend)  # a bad DIR fails before any work
    except InputError as err:
        raise InputError(str(err).replace("--oracle", "--extend", 1)) from None
    out = Path(args.out)
    check_out_dir("--out", out)
    if src.resolve().is_relative_to(out.resolve()):  # DIR itself, or a folder holding it
        raise InputError("--out must differ from --extend DIR and not hold it (the source "
                         "stays as it is)")  # fmt: skip
    check_target(out, args.force)
    t0 = time.perf_counter()
    with staged_dir(out, force=args.force, kind="oracle", command=_command(args)) as tmp:
        write_run_metadata(tmp, argv=args.argv)
        summary = extend_oracle(args.extend, tmp, args.refine_levels, args.refine_evals,
                                args.refine_sigma, args.seed, workers=args.workers,
                                progress=not args.no_progress, add_restarts=args.add_restarts,
                                unconverged_only=args.only_unconverged)  # fmt: skip
    j = summary["J"]
    which = " (the unconverged cases)" if args.only_unconverged else ""
    print(f"oracle {args.extend} extended by {args.refine_levels} level(s) and "
          f"{args.add_restarts} restart(s){which}, "
          f"{summary['n_cases']} cases: J mean {j['mean']:.4f}; converged "
          f"{summary['converged']}/{summary['n_cases']} ({time.perf_counter() - t0:.1f} s); "
          f"wrote {out}/")  # fmt: skip
    return 0


def cmd_make_cases(args: argparse.Namespace) -> int:
    from agents.config import MakeCasesFlags
    from entry_gym.config import check_flags
    from entry_gym.envs import campaign_cases
    from entry_gym.envs.dispersions import CASE_RNG, nominal_case, write_case_file
    from entry_gym.outdir import check_target

    flags = check_flags(MakeCasesFlags, {"--n": args.n, "--seed": args.seed})
    out = Path(args.out)
    _check_out_file("--out", out)
    env_cfg = _env_config(args.env)
    check_target(out, args.force)
    if args.nominal:
        cases = [nominal_case()]
        meta = {"dispersions": "nominal", "seed": None}
    else:
        # the same cases as ``evaluate --episodes N --seed S``: case i from (seed, i)
        cases = campaign_cases(env_cfg, flags.seed, 0, flags.n)
        meta = {"dispersions": env_cfg.dispersions.model_dump(), "seed": flags.seed,
                "rng": CASE_RNG}  # fmt: skip
    from entry_gym.outdir import staged_file

    meta["env"] = env_cfg.name
    if env_cfg.v1 is not None and not args.nominal:
        meta["v1"] = {
            "navigation": env_cfg.v1.navigation,
            "winds": env_cfg.v1.winds,
            "note": "deboost delta-V error 1.5 m/s 1-sigma (about 31 km of interface shift "
            "per m/s) is conservative; normal dispersions clipped at 5 sigma",
        }
    meta["command"] = _command(args)
    with staged_file(out, force=args.force) as tmp:
        write_case_file(tmp, cases, meta)
    print(f"wrote {len(cases)} cases to {out}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """The main job: nominal mission, then fixed banks and the pretrained PPO on dispersed
    cases, the comparison table printed and the plots written."""
    from agents.config import DemoFlags
    from agents.evaluate import prepare_policies
    from entry_gym.cli import check_out_dir
    from entry_gym.config import check_flags, load_config
    from entry_gym.envs.dispersions import read_case_file
    from entry_gym.outdir import check_target, staged_dir
    from entry_gym.resources import resolve_config

    flags = check_flags(DemoFlags, {"--n-cases": args.n_cases})
    out = Path(args.out)
    check_out_dir("--out", out)
    check_target(out, args.force)
    mission_cfg = load_config(resolve_config("leo400_deboost165", "mission"), "mission")
    env_cfg = _env_config(None)
    cases_path = resolve_cases(DEFAULT_CASES)
    cases, _ = read_case_file(cases_path)
    cases = cases[: flags.n_cases]
    specs = ["fixed:0", "fixed:15", "fixed:45"]
    if (PRETRAINED / "best" / "policy.json").is_file():
        specs.append(f"pretrained:{PRETRAINED.name}")
    if not args.no_pc:
        specs.append("pc")
    policies = prepare_policies(specs, env_cfg)
    record = {"mission": mission_cfg.model_dump(), "env": env_cfg.model_dump(),
              "cases": str(cases_path), "n_cases": len(cases), "policies": specs}  # fmt: skip
    with staged_dir(out, force=args.force, kind="demo", command=_command(args)) as tmp:
        _demo_write(args, tmp, mission_cfg, cases, specs, env_cfg, policies, record)
    print(
        f"wrote {out}/mission (trajectory.csv, summary.json, plots) and {out}/evaluation "
        "(episodes.csv, summary.json, summary.md, corridors.png, bank_histories.png, "
        "distributions.png)"
    )
    return 0


def _demo_write(args, out: Path, mission_cfg, cases, specs, env_cfg, policies, record) -> None:
    from agents.evaluate import evaluate_policies, summary_markdown
    from entry_gym.cli import _fmt_summary, write_run_metadata
    from entry_gym.plotting import plot_trajectory
    from entry_gym.sim import simulate_mission

    write_run_metadata(out, record, args.argv)
    traj = simulate_mission(mission_cfg)
    (out / "mission").mkdir(parents=True, exist_ok=True)
    traj.to_csv(out / "mission" / "trajectory.csv")
    (out / "mission" / "summary.json").write_text(json.dumps(traj.summary(), indent=2))
    plot_trajectory(traj, out / "mission", title=mission_cfg.name)
    print("1) nominal end-to-end mission (seed ch. 6), lift-up entry:")
    keys = ("duration_s", "peak_drag_load_g", "peak_heat_flux_indicator", "peak_heat_rate_wm2",
            "downrange_km", "entry_interface")  # fmt: skip
    print(_fmt_summary({k: v for k, v in traj.summary().items() if k in keys}))
    name = Path(record["cases"]).name
    print(f"\n2) {len(cases)} dispersed cases of {name}, policies: {', '.join(specs)}")
    summary = evaluate_policies(specs, cases, env_cfg, out / "evaluation", progress=True,
                                policies=policies)  # fmt: skip
    print(summary_markdown(summary, "fixed banks vs guidance on the dispersed cases"))


def cmd_import_zoo(args: argparse.Namespace) -> int:
    from agents.zoo import import_zoo
    from entry_gym.cli import check_out_dir

    check_out_dir("--out", Path(args.out))
    out = import_zoo(args.run, args.out, trust_pickle=args.trust_pickle, algo=args.algo,
                     no_normalization=args.no_normalization, force=args.force,
                     command=_command(args))  # fmt: skip
    print(f"converted {args.run} -> {out} (best/, final/); evaluate it with sb3:{out}")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from agents.replay import check_arguments, prepare_policy, replay
    from entry_gym.cli import check_out_dir, write_run_metadata
    from entry_gym.envs.dispersions import read_case_file
    from entry_gym.outdir import check_target, staged_dir

    check_arguments(args.video, args.every, args.fps)
    out = Path(args.out)
    check_out_dir("--out", out)
    check_target(out, args.force)
    env_cfg = _env_config(args.env)
    path = resolve_cases(args.cases)
    cases, _ = read_case_file(path)
    if not 0 <= args.index < len(cases):
        raise InputError(f"--index {args.index}: {path} holds cases 0..{len(cases) - 1}")
    policy = prepare_policy(args.policy, env_cfg)  # a bad spec fails before anything is written
    meta = {"env": env_cfg.model_dump(), "cases": str(path), "index": args.index,
            "case": cases[args.index]}  # fmt: skip
    title = f"{args.policy} on case {args.index} of {path.name} ({env_cfg.name})"
    video = None if args.video is None else Path(args.video)
    with staged_dir(out, force=args.force, kind="replay", command=_command(args)) as tmp:
        write_run_metadata(tmp, meta, args.argv)
        inside = video is not None and video.resolve().is_relative_to(out.resolve())
        staged_video = tmp / video.resolve().relative_to(out.resolve()) if inside else video
        res = replay(args.policy, cases[args.index], env_cfg, tmp, video=staged_video,
                     every=args.every, fps=args.fps, title=title, policy=policy)  # fmt: skip
    files = [str(out / Path(f).relative_to(tmp)) if Path(f).is_relative_to(tmp) else f
             for f in res["files"]]  # fmt: skip
    g = res["gate"]
    print(f"{args.policy}, case {args.index} of {path}: {res['outcome']} after "
          f"{res['n_steps']} steps, J {res['J']:.3f} (heat {res['heat']:.3f}, load "
          f"{res['load']:.3f}, miss {res['miss']:.3f}, range {res['range']:.3f}, failure "
          f"{res['failure']:.3f}); gate {g['altitude_m'] / 1e3:.2f} km at {g['time_s']:.0f} s, "
          f"peak load {res['peak_drag_load_g']:.2f} g")  # fmt: skip
    print("wrote " + ", ".join(files))
    return 0


def _campaign_args(p) -> None:
    p.add_argument(
        "--backend",
        choices=("serial", "process", "ray"),
        default="serial",
        help="where tasks run: this process, a process pool on this machine, or "
        "Ray (needs the 'ray' extra)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="worker processes (process) or CPUs of a local Ray (default: all cores)",
    )
    p.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="join a running Ray cluster (e.g. auto or HEAD_IP:6379; see README)",
    )


def add_subcommands(sub) -> None:
    from entry_gym.cli import HelpFormatter

    tp = sub.add_parser(
        "train",
        help="train a bank-angle guidance policy (PPO, RecurrentPPO, A2C, TRPO, SAC, TD3, DDPG, "
        "TQC, CrossQ)",
        description="Train a stable-baselines3 / sb3-contrib algorithm (the config's algo:) on "
        "EntryGuidance-v0 with dispersions, per a training YAML. Writes a run folder: resolved "
        "config, commands.txt, version, final/ and best/ policy folders (safetensors + JSON), "
        "checkpoints/, eval_curve.csv/png, tb/, manifest.json last. Ctrl-C saves a checkpoint "
        "and exits; --resume continues from the newest intact checkpoint.",
        formatter_class=HelpFormatter,
    )
    tp.add_argument("--config", help="training YAML, or a shipped name: ppo, ppo_range "
                    "(required unless --resume; default: none)")  # fmt: skip
    tp.add_argument("--timesteps", type=int, default=None,
                    help="override n_timesteps (default: the config's)")  # fmt: skip
    tp.add_argument(
        "--seed", type=int, default=None, help="override the seed (default: the config's)"
    )
    tp.add_argument("--init-from", default=None, metavar="SPEC",
                    help="start from this trained policy (pretrained:<name>, sb3:<run>); "
                    "sets init_from.policy (default: the config's)")  # fmt: skip
    tp.add_argument("--out", type=Path, default=None,
                    help="run folder (default: runs/NAME_seedS)")  # fmt: skip
    tp.add_argument("--resume", type=Path, default=None, metavar="RUN_DIR",
                    help="continue the run in RUN_DIR from its latest checkpoint "
                    "(default: a new run)")  # fmt: skip
    tp.add_argument("--force", action="store_true",
                    help="replace a non-empty --out (its old contents are removed) and break a "
                    "stale lock; refused otherwise")  # fmt: skip
    tp.add_argument("--no-progress", action="store_true", help="no progress bar")
    tp.add_argument("--seeds", type=int, nargs="+", default=None, metavar="S",
                    help="train one complete run per seed (OUT/seed_S, default OUT "
                    "runs/NAME_seeds) and aggregate their learning curves")  # fmt: skip
    _campaign_args(tp)
    tp.set_defaults(func=cmd_train)

    up = sub.add_parser(
        "tune",
        help="tune PPO hyperparameters with Optuna, trials as tasks on a backend",
        description="Optuna (TPE, journal storage in OUT/optuna_journal.log) over the PPO "
        "hyperparameters of a training config; each trial is a complete run folder "
        "(OUT/trial_NNN), scored by its best mean J on the evaluation cases. Writes "
        "trials.csv, best_trial.json and best_config.yaml. Rerunning with the same --out "
        "continues the study.",
        formatter_class=HelpFormatter,
    )
    up.add_argument("--config", type=Path,
                    help="training YAML (configs/train/ppo.yaml; default: none)")  # fmt: skip
    up.add_argument("--trials", type=int, required=True, help="finished trials wanted")
    up.add_argument("--timesteps", type=int, default=None,
                    help="override n_timesteps (default: the config's)")  # fmt: skip
    up.add_argument("--out", type=Path, default=None,
                    help="study folder (default: runs/NAME_tune)")  # fmt: skip
    up.add_argument("--no-progress", action="store_true", help="no progress bar")
    _campaign_args(up)
    up.set_defaults(func=cmd_tune)

    ep = sub.add_parser(
        "evaluate",
        help="fly policies on the same frozen cases and compare them",
        description="Evaluate policies on the same cases (paired): per-episode CSV, summary "
        "table (Markdown, JSON) with mean/median/p95 of J and each term, outcome counts, paired "
        "bootstrap CI against the best fixed bank, the requirement report (P(miss <= X) with "
        "one-sided Clopper-Pearson bounds, runs needed for a target probability, limit "
        "violations, failure taxonomy, bank activity, downrange/crossrange split, what drives "
        "the miss), and plots.",
        formatter_class=HelpFormatter,
    )
    ep.add_argument("--policy", action="append", metavar="SPEC",
                    help="fixed:<deg>, sb3:<run>[@best|@final], ppo:<run>, pretrained:<name> or "
                    "pc; repeat for several (default: fixed:0, fixed:15, fixed:45)")  # fmt: skip
    ep.add_argument("--cases", default=None,
                    help=f"case file or a shipped name (default: {DEFAULT_CASES})")  # fmt: skip
    ep.add_argument("--n-cases", type=int, default=None,
                    help="only the first N cases of the case file (default: all)")  # fmt: skip
    ep.add_argument("--episodes", type=int, default=None,
                    help="instead of --cases: draw N cases from the env's dispersions "
                    "(default: use --cases)")  # fmt: skip
    ep.add_argument("--seed", type=int, default=0, help="seed for --episodes")
    ep.add_argument("--env", default=DEFAULT_ENV,
                    help="env YAML, or entry_guidance, entry_guidance_range")  # fmt: skip
    ep.add_argument("--out", type=Path, required=True, help="output folder")
    ep.add_argument("--oracle", type=Path, default=None, metavar="DIR",
                    help="an entry-gym oracle folder on the same cases: J / J_oracle and the "
                    "gaps term by term")  # fmt: skip
    ep.add_argument("--miss-thresholds-km", type=float, nargs="+", default=[2.5, 5.0, 10.0],
                    metavar="X", help="report P(miss <= X) for each X [km] "
                    "(default 2.5 5 10)")  # fmt: skip
    ep.add_argument("--confidence", type=float, default=0.9,
                    help="one-sided confidence of every bound (default 0.9)")  # fmt: skip
    ep.add_argument("--target-probability", type=float, default=0.99865,
                    help="P(miss <= X) to show: the runs needed are reported "
                    "(default 0.99865)")  # fmt: skip
    ep.add_argument("--no-plots", action="store_true", help="skip the figures")
    ep.add_argument("--force", action="store_true", help="replace a non-empty --out")
    ep.add_argument("--trust-pickle", action="store_true", help=TRUST_PICKLE_HELP)
    _campaign_args(ep)
    ep.add_argument(
        "--chunk-size",
        type=int,
        default=None,
        metavar="K",
        help="cases per task (default 100); chunks are stored as they finish",
    )
    ep.add_argument(
        "--batch-size",
        type=int,
        default=None,
        metavar="B",
        help="cases flown in lockstep, one predict() per guidance cycle for the "
        "batch (default: the chunk size; 1 = unbatched)",
    )
    ep.add_argument("--resume", action="store_true",
                    help="keep the chunks already stored in --out (same campaign) and fly "
                    "the rest")  # fmt: skip
    ep.add_argument("--no-progress", action="store_true", help="no progress bar")
    ep.set_defaults(func=cmd_evaluate)

    op = sub.add_parser(
        "oracle",
        help="per-case optimum: the open-loop bank profile minimising the env's J (CMA-ES)",
        description="For every case, search the open-loop bank profile (magnitude knots over "
        "speed, reversal speeds where crossrange counts) that minimises the env's J with full "
        "knowledge of the case (CMA-ES, restarts, a finer-knot check), flown through the env "
        "itself. A case is converged when at least two independent restarts (each random "
        "start, one per fixed start such as nominal; not a restart from the earlier oracle's "
        "profile or a policy's flight, which are candidates only) end within 0.5 % of the "
        "best restart's J and the finer knots lower J by < 0.5 %. Writes oracle.csv, "
        "oracle.json, summary.json/md and the command/version.",
        formatter_class=HelpFormatter,
    )
    op.add_argument("--env", default=None,
                    help="env id (EntryGuidance-v0, EntryGuidanceRange-v0, "
                    "EntryGuidanceRange-v1), a YAML file or a shipped config name "
                    "(on v1 the oracle knows the truth: a clairvoyant bound; default: "
                    "EntryGuidance-v0)")  # fmt: skip
    op.add_argument(
        "--cases",
        default=None,
        help=f"frozen case file or a shipped name (default: {DEFAULT_CASES})",
    )
    op.add_argument("--extend", type=Path, default=None, metavar="DIR",
                    help="add --refine-levels finer-knot levels (--refine-evals each, step "
                    "--refine-sigma, default DIR's) to every case of the oracle folder DIR "
                    "and write the result to --out: DIR's env, cases, restarts and evidence, "
                    "the new levels' gains appended and the last one the evidence (as a run "
                    "with that many more levels); only --refine-levels, --refine-evals, "
                    "--refine-sigma, --add-restarts, --only-unconverged, --seed and --workers "
                    "apply")  # fmt: skip
    op.add_argument("--add-restarts", type=int, default=0, metavar="N",
                    help="with --extend: N more independent random restarts per case (DIR's "
                    "search settings, --seed of their own, refined as DIR's restarts were "
                    "through DIR's levels, its extensions' and --refine-levels), compared "
                    "with DIR's restarts; the case takes a new restart's profile where it is "
                    "lower")  # fmt: skip
    op.add_argument("--only-unconverged", action="store_true",
                    help="with --extend: work on the cases not yet converged only (the "
                    "others are copied as they are)")  # fmt: skip
    op.add_argument("--n-cases", type=int, default=None, help="only the first N cases")
    op.add_argument("--out", type=Path, required=True, help="output folder")
    op.add_argument("--knots", type=int, default=6, help="bank-magnitude knots over speed")
    op.add_argument("--reversals", type=int, default=2,
                    help="reversal speeds of the knots-over-speed family (range variants; 2 "
                    "beat 4 on 3 of the first 4 v1 test cases at equal budget); a policy-flight "
                    "start keeps all of that flight's reversals")  # fmt: skip
    op.add_argument(
        "--start",
        default="random",
        help="comma-separated start kinds, one restart each (the other --restarts from random "
        "points): random; nominal: the oracle of the nominal case (solved first, same budget); "
        "oracle: this case's profile in --start-oracle DIR; or a policy spec (pc, "
        "pc:informed=true, fixed:45, pretrained:NAME): that policy's flight of the case, "
        "replayed exactly (its J is a candidate) and searched with --sequence-knots magnitude "
        "offsets over time and a shift per reversal; e.g. "
        "pc:informed=true,pc,oracle,nominal,random",
    )
    op.add_argument(
        "--start-sigma",
        type=float,
        default=0.1,
        help="initial CMA-ES step of a restart from a given start (not random)",
    )
    op.add_argument("--start-oracle", type=Path, default=None, metavar="DIR",
                    help="oracle folder on the same cases for --start oracle (e.g. "
                    "agents/oracles/...)")  # fmt: skip
    op.add_argument("--sequence-knots", type=int, default=8,
                    help="magnitude-offset knots over time of a policy-flight start "
                    "(the finer-knot run halves their intervals)")  # fmt: skip
    op.add_argument("--restarts", type=int, default=2, help="CMA-ES runs in all (--start's, "
                    "then random ones)")  # fmt: skip
    op.add_argument("--max-evals", type=int, default=400,
                    help="episodes (cap) of a restart's CMA-ES run")  # fmt: skip
    op.add_argument("--popsize-growth", type=float, default=1.0,
                    help="IPOP: the i-th random restart has this**i times the population and "
                    "the episodes of the first (1: all alike)")  # fmt: skip
    op.add_argument(
        "--polish-evals",
        type=int,
        default=0,
        help="episodes of a local CMA-ES run (step --polish-sigma) from each "
        "restart's best; with it the finer-knot run takes that step too",
    )
    op.add_argument(
        "--polish-sigma", type=float, default=0.01, help="initial step of the polish runs on [0, 1]"
    )
    op.add_argument("--reversal-evals", type=int, default=0,
                    help="episodes of a first stage per restart over the reversal speeds "
                    "alone (range variants; 0: none)")  # fmt: skip
    op.add_argument(
        "--refine-evals",
        type=int,
        default=None,
        help="episodes (cap) of the finer-knot (2 knots - 1) convergence run (default: 200; "
        "with --extend, DIR's)",
    )
    op.add_argument(
        "--refine-levels",
        type=int,
        default=1,
        help="finer-knot runs in a row, each halving every knot interval of the best so far "
        "(6 -> 11 -> 21 knots) and warm-started from it; the convergence evidence is the "
        "last one's gain (does the finest family still lower J by 0.5 %%?)",
    )
    op.add_argument("--refine-restarts", action="store_true",
                    help="carry every independent restart through the finer-knot levels "
                    "before the restarts are compared, so that agreement is judged in the "
                    "finest family (where a candidate from --start oracle already is); costs "
                    "--refine-levels x --refine-evals more candidates per independent "
                    "restart")  # fmt: skip
    op.add_argument("--refine-sigma", type=float, default=None,
                    help="initial step on [0, 1] of the finer-knot run from the best profile "
                    "(default: --polish-sigma with polish runs, else 0.125); a small step "
                    "probes the optimum's neighbourhood in the finer family")  # fmt: skip
    op.add_argument("--candidate-evals", type=int, default=None,
                    help="episodes (cap) of a restart from a known point (--start oracle or a "
                    "policy's flight: a candidate that can only lower J, no convergence "
                    "evidence); 0: the start point alone; default: --max-evals")  # fmt: skip
    op.add_argument("--tolfun", type=float, default=1e-9,
                    help="[J] cma's stop on the function value: a CMA-ES run ends when its "
                    "recent best J vary by less, or at its episode cap (the default leaves the "
                    "cap to end it; 1e-3 runs each to its own stop)")  # fmt: skip
    op.add_argument("--on-target", action="store_true",
                    help="range variants: put every candidate on the target first (a Newton "
                    "solve of its downrange and crossrange miss over a uniform magnitude "
                    "offset and its last reversal; in the range variant also of its gate "
                    "altitude miss, over the knot at the gate) and score it by the lowest J "
                    "flown on the way: CMA-ES then searches the smooth on-target surface "
                    "rather than the cones of J's miss terms; the caps count candidates "
                    "(1-17 episodes each)")  # fmt: skip
    op.add_argument("--seed", type=int, default=0, help="seed of the search")
    op.add_argument("--workers", type=int, default=1, help="processes (one case each)")
    op.add_argument("--no-progress", action="store_true", help="no progress bar")
    op.add_argument("--force", action="store_true", help="replace a non-empty --out")
    op.add_argument("--resume", action="store_true",
                    help="write --out in place after every case and keep the cases already "
                    "solved there (same env, cases and settings): an interrupted run keeps "
                    "its cases")  # fmt: skip
    # --extend refuses the search flags it does not use when they are given (not defaults)
    op.set_defaults(func=cmd_oracle, _defaults={a.dest: a.default for a in op._actions})

    mp = sub.add_parser(
        "make-cases",
        help="write a frozen set of dispersed cases (values, not seeds)",
        description="Draw N cases from the env's dispersion config with a seed and write their "
        "values to a JSON case file that evaluate and train read.",
        formatter_class=HelpFormatter,
    )
    mp.add_argument("--env", default=DEFAULT_ENV,
                    help="env YAML or a shipped name (its dispersions are used)")  # fmt: skip
    mp.add_argument("--n", type=int, default=200, help="number of cases")
    mp.add_argument("--seed", type=int, default=0, help="seed of the draw")
    mp.add_argument("--nominal", action="store_true", help="write the single nominal case")
    mp.add_argument("--out", type=Path, required=True, help="case file to write")
    mp.add_argument("--force", action="store_true",
                    help="replace an existing case file (shipped sets too)")  # fmt: skip
    mp.set_defaults(func=cmd_make_cases)

    dp = sub.add_parser(
        "demo",
        help="the main job: nominal mission + baselines and pretrained PPO on dispersed cases",
        description="Simulate the nominal mission, then fly the fixed banks 0/15/45 deg, the "
        "pretrained PPO policy and the predictor-corrector on the shipped dispersed cases; print "
        "the comparison table and write the plots.",
        formatter_class=HelpFormatter,
    )
    dp.add_argument("--out", type=Path, default=Path("runs/demo"), help="output folder")
    dp.add_argument("--n-cases", type=int, default=200,
                    help="how many shipped cases to fly (1-200)")  # fmt: skip
    dp.add_argument("--no-pc", action="store_true", help="skip the predictor-corrector")
    dp.add_argument("--force", action="store_true", help="replace a non-empty --out")
    dp.set_defaults(func=cmd_demo)

    rp = sub.add_parser(
        "replay",
        help="fly one case with one policy: flight report, trajectory and a GIF/MP4",
        description="Fly case INDEX of a frozen case file with one policy and write the "
        "one-page flight report (flight_report.png), trajectory.csv (one row per guidance "
        "cycle), summary.json (J, its terms, peaks, gate), the command, version and resolved "
        "config; with --video also the env's rgb_array frames as a GIF or MP4 (MP4 needs the "
        "'video' extra).",
        formatter_class=HelpFormatter,
    )
    rp.add_argument("--policy", required=True, metavar="SPEC",
                    help="fixed:<deg>, ppo:<run folder>, pretrained:<name> or pc")  # fmt: skip
    rp.add_argument("--cases", default=DEFAULT_CASES, help="frozen case file or a shipped name")
    rp.add_argument("--index", type=int, default=0, help="which case of the file (0-based)")
    rp.add_argument("--env", default=DEFAULT_ENV, help="env YAML or a shipped name")
    rp.add_argument("--video", type=Path, default=None, metavar="OUT.gif|OUT.mp4",
                    help="also write the frames as an animation (default: none)")  # fmt: skip
    rp.add_argument("--every", type=int, default=2,
                    help="one video frame every this many guidance cycles (1 s each)")  # fmt: skip
    rp.add_argument("--fps", type=float, default=15.0, help="video frames per second")
    rp.add_argument("--out", type=Path, default=Path("runs/replay"),
                    help="output folder (must be new or empty unless --force)")  # fmt: skip
    rp.add_argument("--force", action="store_true", help="replace a non-empty --out")
    rp.set_defaults(func=cmd_replay)

    zp = sub.add_parser(
        "import-zoo",
        help="convert an RL Zoo / stable-baselines3 run folder into safe policy folders",
        description="Convert a foreign run folder (an RL Zoo logs/<algo>/<ENV>_<n>/ folder: "
        "<ENV>.zip, best_model.zip, <ENV>/vecnormalize.pkl; or an old entry-gym run with "
        "model.zip) into OUT/final and OUT/best policy folders (safetensors + JSON) that "
        "sb3:OUT reads without unpickling. The conversion itself UNPICKLES the foreign files, "
        "which RUNS CODE from them: it needs --trust-pickle.",
        formatter_class=HelpFormatter,
    )
    zp.add_argument("run", type=Path, metavar="RUN", help="the foreign run folder")
    zp.add_argument("--out", type=Path, required=True, help="the policy run folder to write")
    zp.add_argument("--trust-pickle", action="store_true", help=TRUST_PICKLE_HELP)
    zp.add_argument("--algo", default=None,
                    help="algorithm (ppo, sac, td3, recurrent_ppo, ...; default: RUN's parent "
                    "folder name, as RL Zoo lays runs out)")  # fmt: skip
    zp.add_argument(
        "--no-normalization",
        action="store_true",
        help="accept a run without vecnormalize.pkl (trained without normalisation)",
    )
    zp.add_argument("--force", action="store_true", help="replace a non-empty --out")
    zp.set_defaults(func=cmd_import_zoo)
