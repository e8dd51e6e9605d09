"""`easyq simulate`: reproduce the paper's experiments with simulated users."""

from __future__ import annotations

import argparse

from easyq_tui.vocab import Method, names

HELP = "Reproduce the paper's experiments with simulated users (local processes or Dask)."

EXPERIMENTS = ("alignment", "stopping", "about-equal", "unknown-delta", "continuous", "pool-size")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The experiment grid, the scale and the backend."""
    from easyq_tui import options

    parser.add_argument("--experiment", default="alignment", choices=EXPERIMENTS,
                        help="alignment (H1/H2, default), stopping (H3), about-equal, unknown-delta, "
                             "continuous, pool-size (does a bigger pool learn faster?)")
    parser.add_argument("--scene", default="all", help="a scene name, a comma list, or 'all'")
    parser.add_argument("--methods", default="information,volume,random",
                        help=f"comma list of {', '.join(names(Method))}")
    parser.add_argument("--query-type", default="strict,weak", help="comma list of strict, weak")
    parser.add_argument("--users", type=options.positive(1_000_000, "a number of users"),
                        default=100, help="simulated users per condition")
    parser.add_argument("--queries", type=options.positive(options.QUESTIONS_MAX, "a number of questions"),
                        default=30, help="questions per user")
    parser.add_argument("--seed", type=options.seed, default=0,
                        help="seed of users, answers and the pool")
    parser.add_argument("--pool", default="1000", metavar="N",
                        help=f"pool size N, {options.POOL_MIN}-{options.POOL_MAX} "
                             "(pool-size: a comma list, e.g. 250,1000,4000)")
    parser.add_argument("--samples", type=options.samples, default=100,
                        help=f"posterior samples M, {options.SAMPLES_MIN}-{options.SAMPLES_MAX}")
    parser.add_argument("--delta-prior-max", type=float, default=3.0, metavar="X",
                        help="unknown-delta: the learned delta's prior is U[0, X] (default: 3)")
    backend = parser.add_mutually_exclusive_group()
    backend.add_argument("--workers", type=options.count(1024, "a number of processes"), default=None,
                         help="local worker processes (default: the number of cores; 0 = in process)")
    backend.add_argument("--scheduler", default=None, metavar="ADDRESS",
                         help="run on a Dask distributed cluster, e.g. tcp://127.0.0.1:8786")
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for results, figures, table")
    parser.add_argument("--json", default=None, metavar="FILE",
                        help="also write the results JSON here (.json or .json.gz)")
    parser.add_argument("--resume", default=None, metavar="FILE",
                        help="the results.json, partial.json or .json.gz of an earlier run with "
                             "the same settings: keep its runs, run only the missing ones")


def _names(text: str, valid: tuple[str, ...], what: str) -> list[str]:
    from easyq_tui.errors import EasyqError

    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise EasyqError(f"no {what} given (choose from {', '.join(valid)})")
    for n in names:
        if n not in valid:
            raise EasyqError(f"unknown {what} '{n}' (choose from {', '.join(valid)})")
    return list(dict.fromkeys(names))


def _pools(text: str, experiment: str) -> int | list[int]:
    """--pool: one size N, or for the pool-size experiment a comma list of sizes (in that order)."""
    import re

    from easyq_tui import options
    from easyq_tui.errors import EasyqError

    parts = [t.strip() for t in str(text).split(",")]
    if experiment != "pool-size" and len(parts) > 1:
        raise EasyqError(f"--pool takes one size except with --experiment pool-size, got {text}")
    sizes = []
    for t in parts:
        if not re.fullmatch(r"[0-9]+", t):
            raise EasyqError(f"--pool must be a whole number of trajectories"
                             f"{' or a comma list' if experiment == 'pool-size' else ''}, got {text!r}")
        if not options.POOL_MIN <= int(t) <= options.POOL_MAX:
            raise EasyqError(f"--pool: expected a pool size from {options.POOL_MIN} to "
                             f"{options.POOL_MAX}, got {int(t)}")
        sizes.append(int(t))
    if len(set(sizes)) < len(sizes):
        raise EasyqError(f"--pool lists a size twice: {text}")
    return sizes if experiment == "pool-size" else sizes[0]


def _validate(args: argparse.Namespace) -> tuple[list[str], list[str], list[str]]:
    from easyq_tui import scenes as scenes_mod
    from easyq_tui.errors import EasyqError

    # one int, or the pool-size experiment's list of ints, from here on
    args.pool = _pools(args.pool, args.experiment)

    all_scenes = tuple(scenes_mod.names())
    scenes = list(all_scenes) if args.scene == "all" else _names(args.scene, all_scenes, "scene")
    methods = _names(args.methods, names(Method), "method")
    qtypes = _names(args.query_type, ("strict", "weak"), "query type")
    for name, value, low in (("--users", args.users, 1), ("--queries", args.queries, 1),
                             ("--samples", args.samples, 2)):
        if value < low:
            raise EasyqError(f"{name} must be at least {low}, got {value}")
    if not 0 < args.delta_prior_max < 1e6:  # also refuses nan and inf
        raise EasyqError(f"--delta-prior-max must be a number in (0, 1e6), got {args.delta_prior_max}")
    if args.workers is not None and args.workers < 0:
        raise EasyqError(f"--workers must be 0 or more, got {args.workers}")
    if args.experiment == "continuous" and set(methods) - {"information", "volume", "random"}:
        raise EasyqError("--experiment continuous compares information, volume and random only")
    if args.experiment == "continuous" and not any(s in ("lds", "driver", "tosser") for s in scenes):
        raise EasyqError("--experiment continuous runs on lds, driver and tosser only")
    return scenes, methods, qtypes


def main(args: argparse.Namespace) -> int:
    """Run the experiment, write JSON, figures and the table; exit 130 after saving on Ctrl-C."""
    import signal

    # Restore the caller's handlers: a process that calls main() in-process (the tests) must
    # not be left ignoring Ctrl-C, or every child it starts would inherit that.
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        return _main(args)
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)


def _main(args: argparse.Namespace) -> int:
    import os
    import signal
    import time
    from pathlib import Path

    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from easyq_tui import simulate

    scenes, methods, qtypes = _validate(args)
    # a background job may start with SIGINT ignored; SIGTERM saves the finished runs too
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    specs = simulate.plan(args.experiment, scenes, methods, qtypes, args.users, args.queries,
                          seed=args.seed, pool_size=args.pool, n_samples=args.samples,
                          delta_prior_max=args.delta_prior_max)
    reused, reused_meta = _load_resume(args.resume, args, specs) if args.resume else ({}, {})
    todo = [s for s in specs if s.key not in reused]

    def merged(runs: list[dict]) -> list[dict]:
        return simulate.in_plan_order(specs, {**reused, **{simulate.run_key(r): r for r in runs}})

    console = Console(stderr=True)
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    start = time.perf_counter()
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=False) as bar:
        if args.experiment != "continuous":
            for size in dict.fromkeys(s.pool_size for s in todo):
                _build_pools(bar, {s.scene for s in todo if s.pool_size == size}, size,
                             args.seed, max(workers, 1))
        if reused:
            console.print(f"{len(reused)} of {len(specs)} runs kept from {args.resume}")
        task = bar.add_task(f"{args.experiment}: runs", total=len(todo))
        outcome = simulate.execute(
            todo, workers=workers, scheduler=args.scheduler,
            progress=_progress(bar, task, console),
            checkpoint=lambda runs: _checkpoint(merged(runs), args.out, _settings(args)))
    wall = time.perf_counter() - start
    runs = merged(outcome.runs)
    # the runs are in memory now: a second Ctrl-C must not lose them while they are written
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    meta = dict(experiment=args.experiment, scenes=scenes, methods=methods, query_types=qtypes,
                users=args.users, queries=args.queries, seed=args.seed, pool=args.pool,
                samples=args.samples, delta_prior_max=args.delta_prior_max,
                workers=None if args.scheduler else workers,
                scheduler=args.scheduler, wall_seconds=round(wall, 1),
                planned_runs=len(specs), finished_runs=len(runs),
                interrupted=outcome.interrupted, failed=outcome.failed[:20],
                command=_command(args))
    if reused:
        # the command above (without --resume) makes the same runs in one go
        meta["resumed"] = dict(file=str(args.resume), runs=len(reused),
                               wall_seconds=reused_meta.get("wall_seconds"))
    paths = simulate.write_outputs(runs, meta, args.out, args.json, figures=not outcome.interrupted)
    # results.json now holds every finished run; the checkpoint would only be a stale copy
    (Path(args.out) / "partial.json").unlink(missing_ok=True)
    console.print(f"{len(runs)}/{len(specs)} runs ({len(outcome.runs)} new) in {wall:.0f} s "
                  f"-> {paths[0]}")
    if outcome.failed:
        console.print(f"{len(outcome.failed)} runs failed; first: {outcome.failed[0]}")
    if outcome.interrupted:
        console.print("interrupted: finished runs saved")
        return 130
    return 1 if outcome.failed else 0


def _build_pools(bar, scenes: set[str], size: int, seed: int, workers: int) -> None:
    """Build (or load from the cache) each pool once here, before the workers need it."""
    from easyq_tui.pool import load_pool

    for scene in sorted(scenes):
        task = bar.add_task(f"pool {scene} ({size})", total=size)
        load_pool(scene, size, seed, workers=workers,
                  progress=lambda k, n, t=task: bar.update(t, completed=k, total=n))
        bar.update(task, completed=size)


def _checkpoint(runs: list[dict], out: str, settings: dict) -> None:
    """Save the finished runs so far (out/partial.json), so a crash loses little (`--resume` it)."""
    import json
    from pathlib import Path

    from easyq_tui.atomic import write_atomic
    from easyq_tui.simulate import FORMAT

    path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    doc = {"format": FORMAT, "meta": settings, "runs": runs}
    write_atomic(path / "partial.json", json.dumps(doc, separators=(",", ":")).encode())


# The settings every kept run must share with the command that resumes it.
RESUME_SETTINGS = ("experiment", "seed", "queries", "pool", "samples")
# A run record's settings beyond its key, which must equal its RunSpec's (the rest are results).
RUN_SETTINGS = ("experiment", "queries", "pool_size", "n_samples")


def _settings(args: argparse.Namespace) -> dict:
    return dict(experiment=args.experiment, seed=args.seed, queries=args.queries, pool=args.pool,
                samples=args.samples)


def _load_resume(path: str, args: argparse.Namespace, specs) -> tuple[dict, dict]:
    """The runs of an earlier results file that this command would make, by key, and its meta.

    Every run in the file must belong to this command's plan with the same settings, so that
    writing the merged results can never drop a saved run.
    """
    import gzip
    import json
    import zlib
    from pathlib import Path

    from easyq_tui.errors import EasyqError
    from easyq_tui.simulate import FORMAT, RunSpec, run_key, run_problem

    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise EasyqError(f"cannot read --resume {path}: {exc.strerror or exc}") from None
    try:
        if raw[:2] == b"\x1f\x8b":
            raw = gzip.decompress(raw)
        doc = json.loads(raw)
    except (ValueError, EOFError, OSError, zlib.error):  # gzip.BadGzipFile is an OSError
        raise EasyqError(f"--resume {path} is not JSON (or a damaged .gz)") from None
    if not (isinstance(doc, dict) and doc.get("format") == FORMAT and isinstance(doc.get("runs"), list)
            and isinstance(doc.get("meta"), dict)):
        raise EasyqError(f"--resume {path} is not an easyq simulate results file ({FORMAT} with meta)")
    meta, settings = doc["meta"], _settings(args)
    for name in RESUME_SETTINGS:
        if name == "pool" and args.experiment == "pool-size":
            continue  # each run's own pool_size is checked against the plan below
        if meta.get(name) != settings[name]:
            flag = "--experiment" if name == "experiment" else f"--{name}"
            raise EasyqError(f"--resume {path} was run with {flag} {meta.get(name)}, "
                             f"this command has {flag} {settings[name]}")
    planned = {s.key: s for s in specs}
    kept: dict[tuple, dict] = {}
    for run in doc["runs"]:
        try:
            key = run_key(run)
            spec: RunSpec | None = planned.get(key)
            same = spec is not None and all(run[f] == getattr(spec, f) for f in RUN_SETTINGS) \
                and run.get("delta_prior_max", 3.0) == spec.delta_prior_max  # older files: 3
        except (KeyError, TypeError):
            raise EasyqError(f"--resume {path} holds a run without its settings") from None
        name = " ".join(str(k) for k in key[:4] if k) + f" user {key[4]}"
        if spec is None:
            widen = "--users, --scene, --methods" + (", --pool" if args.experiment == "pool-size"
                                                     else "") + " or --query-type"
            raise EasyqError(f"--resume {path} holds runs this command would not make (first: "
                             f"{name}); widen {widen}")
        if not same:
            raise EasyqError(f"--resume {path}: run {name} has other settings")
        problem = run_problem(run, spec)
        if problem:
            raise EasyqError(f"--resume {path}: run {name} is incomplete ({problem})")
        kept[key] = run
    return kept, meta


def _command(args: argparse.Namespace) -> str:
    """The command line that reproduces this run."""
    parts = ["easyq simulate", f"--experiment {args.experiment}", f"--scene {args.scene}",
             f"--methods {args.methods}", f"--query-type {args.query_type}",
             f"--users {args.users}", f"--queries {args.queries}", f"--seed {args.seed}",
             f"--pool {_pool_text(args.pool)}", f"--samples {args.samples}"]
    if args.delta_prior_max != 3.0:
        parts.append(f"--delta-prior-max {args.delta_prior_max:g}")
    if args.scheduler:
        parts.append(f"--scheduler {args.scheduler}")
    elif args.workers is not None:
        parts.append(f"--workers {args.workers}")
    return " ".join(parts + [f"--out {args.out}"])


def _pool_text(pool: int | list[int]) -> str:
    return ",".join(map(str, pool)) if isinstance(pool, list) else str(pool)


def _progress(bar, task, console):
    """Update the bar; when stderr is not a terminal (a log file), also print a line every 30 s."""
    import time

    start = last = time.monotonic()

    def update(k: int, n: int) -> None:
        nonlocal last
        bar.update(task, completed=k)
        now = time.monotonic()
        if not console.is_terminal and (now - last > 30 or k in (1, n)):
            last = now
            eta = (now - start) / k * (n - k)
            console.print(f"{k}/{n} runs, {now - start:.0f} s elapsed, ETA {eta:.0f} s")

    return update
