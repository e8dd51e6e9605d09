"""`easyq normalise`: compute a scene's normalisation divisors and write `<name>.norm.json`.

The divisors are the std of each raw feature under uniformly random controls (no centring,
spec "Common rules"), from a fixed-seed sample, so the file is reproducible. They are stored
beside the scene: `scenes/<name>.norm.json` for a built-in one, next to the scene's Python
file for a plug-in (`Scene.norm_path()`), and enter the scene's definition hash.
"""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Callable, Iterator

HELP = "recompute a scene's feature normalisation divisors (std under random controls)"
NORM_SEED = 20191  # fixed: the divisors are a property of the scene, not of a run


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """--scene, --n, --workers."""
    from easyq_tui import options

    parser.add_argument("--scene", required=True, type=options.scene, help=options.SCENE_HELP)
    parser.add_argument("--n", type=options.positive(10_000_000, "a number of rollouts"),
                        default=10000, help="random rollouts (default 10000)")
    parser.add_argument("--workers", type=options.positive(1024, "a number of threads"), default=1,
                        help="worker threads (default 1)")


@contextlib.contextmanager
def progress_bar(label: str) -> Iterator[Callable[[int, int], None]]:
    """A rich progress bar on stderr; yields the progress(done, total) callback."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    columns = (label, BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    console = Console(stderr=True)
    # Off when stderr is not a terminal: rich would leave a blank line in logs and pipes.
    with Progress(
        *columns, console=console, transient=True, disable=not console.is_terminal
    ) as bar:
        task = bar.add_task(label, total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update


def main(args: argparse.Namespace) -> int:
    """Simulate `--n` random rollouts and write the divisors beside the scene."""
    import json
    import sys
    import time

    import numpy as np

    from easyq_tui import scenes
    from easyq_tui.errors import EasyqError
    from easyq_tui.pool import psi_rank, raw_features

    if args.n < 10000:
        sys.stderr.write(
            f"easyq normalise: note: the spec asks for >= 10000 rollouts, using {args.n}\n"
        )
    if args.n < 2:
        raise EasyqError("--n must be at least 2")
    scene = scenes.load(args.scene)
    start = time.perf_counter()
    controls = scene.sample_controls(args.n, np.random.default_rng(NORM_SEED))
    with progress_bar(f"normalise {scene.name} n={args.n}") as progress:
        raw = raw_features(scene, controls, workers=args.workers, progress=progress)
    std = raw.std(axis=0)
    if not np.all(std > 0):
        flat = [n for n, s in zip(scene.feature_names, std, strict=True) if not s > 0]
        raise EasyqError(f"scene {scene.locator}: feature(s) {', '.join(map(repr, flat))} do not "
                         "vary under random controls (their std is 0), so they cannot be learned")
    rank = psi_rank(raw / std, np.random.default_rng(NORM_SEED))
    if rank < scene.d:
        sys.stderr.write(f"easyq normalise: warning: scene {scene.locator}: psi has rank {rank} "
                         f"of d = {scene.d} over random pairs; the weights along {scene.d - rank} "
                         "direction(s) of the features cannot be learned\n")
    record = {
        "scene": scene.name,
        "version": scene.version,
        "n": args.n,
        "seed": NORM_SEED,
        "feature_names": list(scene.feature_names),
        "feature_std": [float(s) for s in std],
        "seconds": round(time.perf_counter() - start, 2),
    }
    path = scene.norm_path()
    try:
        path.write_text(json.dumps(record, indent=2) + "\n")
    except OSError as exc:
        raise EasyqError(f"cannot write {path} ({exc.strerror or exc})") from None
    sys.stdout.write(f"{path}: feature_std = {np.array2string(std, precision=5)}\n")
    return 0
