"""`easyq simulate`: reproduce the paper's experiments with simulated users."""

from __future__ import annotations

import argparse

HELP = "Reproduce the paper's experiments with simulated users (local processes or Dask)."

EXPERIMENTS = ("alignment", "stopping", "about-equal", "unknown-delta", "continuous")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The experiment grid, the scale and the backend."""
    parser.add_argument("--experiment", default="alignment", choices=EXPERIMENTS,
                        help="alignment (H1/H2, default), stopping (H3), about-equal, unknown-delta, continuous")
    parser.add_argument("--scene", default="all", help="a scene name, a comma list, or 'all'")
    parser.add_argument("--methods", default="information,volume,random",
                        help="comma list of information, volume, random")
    parser.add_argument("--query-type", default="strict,weak", help="comma list of strict, weak")
    parser.add_argument("--users", type=int, default=100, help="simulated users per condition")
    parser.add_argument("--queries", type=int, default=30, help="questions per user")
    parser.add_argument("--seed", type=int, default=0, help="seed of users, answers and the pool")
    parser.add_argument("--pool", type=int, default=1000, help="pool size N")
    parser.add_argument("--samples", type=int, default=100, help="posterior samples M")
    backend = parser.add_mutually_exclusive_group()
    backend.add_argument("--workers", type=int, default=None,
                         help="local worker processes (default: the number of cores; 0 = in process)")
    backend.add_argument("--scheduler", default=None, metavar="ADDRESS",
                         help="run on a Dask distributed cluster, e.g. tcp://127.0.0.1:8786")
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for results, figures, table")
    parser.add_argument("--json", default=None, metavar="FILE",
                        help="also write the results JSON here (.json or .json.gz)")


def _names(text: str, valid: tuple[str, ...], what: str) -> list[str]:
    from easyq_tui.errors import EasyqError

    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise EasyqError(f"no {what} given (choose from {', '.join(valid)})")
    for n in names:
        if n not in valid:
            raise EasyqError(f"unknown {what} '{n}' (choose from {', '.join(valid)})")
    return list(dict.fromkeys(names))


def _validate(args: argparse.Namespace) -> tuple[list[str], list[str], list[str]]:
    from easyq_tui import scenes as scenes_mod
    from easyq_tui.errors import EasyqError

    all_scenes = tuple(scenes_mod.names())
    scenes = list(all_scenes) if args.scene == "all" else _names(args.scene, all_scenes, "scene")
    methods = _names(args.methods, ("information", "volume", "random"), "method")
    qtypes = _names(args.query_type, ("strict", "weak"), "query type")
    for name, value, low in (("--users", args.users, 1), ("--queries", args.queries, 1),
                             ("--pool", args.pool, 2), ("--samples", args.samples, 2)):
        if value < low:
            raise EasyqError(f"{name} must be at least {low}, got {value}")
    if args.workers is not None and args.workers < 0:
        raise EasyqError(f"--workers must be 0 or more, got {args.workers}")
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
                          seed=args.seed, pool_size=args.pool, n_samples=args.samples)
    console = Console(stderr=True)
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    start = time.perf_counter()
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=False) as bar:
        if args.experiment != "continuous":
            _build_pools(bar, {s.scene for s in specs}, args.pool, args.seed, max(workers, 1))
        task = bar.add_task(f"{args.experiment}: runs", total=len(specs))
        outcome = simulate.execute(
            specs, workers=workers, scheduler=args.scheduler,
            progress=_progress(bar, task, console),
            checkpoint=lambda runs: _checkpoint(runs, args.out))
    wall = time.perf_counter() - start
    # the runs are in memory now: a second Ctrl-C must not lose them while they are written
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    meta = dict(experiment=args.experiment, scenes=scenes, methods=methods, query_types=qtypes,
                users=args.users, queries=args.queries, seed=args.seed, pool=args.pool,
                samples=args.samples, workers=None if args.scheduler else workers,
                scheduler=args.scheduler, wall_seconds=round(wall, 1),
                planned_runs=len(specs), finished_runs=len(outcome.runs),
                interrupted=outcome.interrupted, failed=outcome.failed[:20],
                command=_command(args))
    paths = simulate.write_outputs(outcome.runs, meta, args.out, args.json, figures=not outcome.interrupted)
    # results.json now holds every finished run; the checkpoint would only be a stale copy
    (Path(args.out) / "partial.json").unlink(missing_ok=True)
    console.print(f"{len(outcome.runs)}/{len(specs)} runs in {wall:.0f} s -> {paths[0]}")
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


def _checkpoint(runs: list[dict], out: str) -> None:
    """Save the finished runs so far (out/partial.json), so a crash loses little."""
    import json
    from pathlib import Path

    from easyq_tui.atomic import write_atomic

    path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    write_atomic(path / "partial.json", json.dumps({"runs": runs}, separators=(",", ":")).encode())


def _command(args: argparse.Namespace) -> str:
    """The command line that reproduces this run."""
    parts = ["easyq simulate", f"--experiment {args.experiment}", f"--scene {args.scene}",
             f"--methods {args.methods}", f"--query-type {args.query_type}",
             f"--users {args.users}", f"--queries {args.queries}", f"--seed {args.seed}",
             f"--pool {args.pool}", f"--samples {args.samples}"]
    if args.scheduler:
        parts.append(f"--scheduler {args.scheduler}")
    elif args.workers is not None:
        parts.append(f"--workers {args.workers}")
    return " ".join(parts + [f"--out {args.out}"])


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
