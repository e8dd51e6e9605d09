"""`easyq pool`: build (or reload from the cache) a pool of trajectories for a scene."""

from __future__ import annotations

import argparse

HELP = "build or reload a cached pool of trajectories (the pairs are the candidate questions)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """--scene, --size, --seed, --workers, --json."""
    from easyq_tui import options

    parser.add_argument("--scene", default="driver", type=options.scene,
                        help=options.SCENE_HELP + " (default driver)")
    parser.add_argument(
        "--size", type=options.pool, default=1000,
        help=f"number of trajectories N, {options.POOL_MIN}-{options.POOL_MAX} (default 1000)"
    )
    parser.add_argument(
        "--seed", type=options.seed, default=0, help="seed of the random controls (default 0)"
    )
    parser.add_argument("--workers", type=options.positive(1024, "a number of threads"), default=1,
                        help="worker threads (default 1)")
    parser.add_argument(
        "--json", action="store_true", help="print one JSON line instead of a table"
    )


def main(args: argparse.Namespace) -> int:
    """Build or reload the pool, then print its statistics."""
    import json
    import sys
    import time

    import numpy as np
    from rich.console import Console

    from easyq_tui import scenes
    from easyq_tui.commands.normalise import progress_bar
    from easyq_tui.pool import load_pool, psi_rank

    scene = scenes.load(args.scene)
    start = time.perf_counter()
    with progress_bar(f"pool {scene.name} N={args.size}") as progress:
        pool = load_pool(scene, args.size, args.seed, workers=args.workers, progress=progress)
    seconds = time.perf_counter() - start
    std = pool.features.std(axis=0)
    rank = psi_rank(pool.features, np.random.default_rng(args.seed))
    record = {
        "scene": scene.name,
        "locator": scene.locator,
        "size": pool.size,
        "seed": pool.seed,
        "d": scene.d,
        "feature_names": list(scene.feature_names),
        "feature_std": [round(float(s), 6) for s in std],
        "psi_rank": rank,
        "seconds": round(seconds, 4),
        "cache_path": pool.cache_path,
    }
    if args.json:
        sys.stdout.write(json.dumps(record) + "\n")
        return 0
    console = Console()
    how = "reloaded from cache" if pool.from_cache else "built"
    console.print(
        f"{scene.name}: {pool.size} trajectories {how} in {seconds:.2f} s -> {pool.cache_path}"
    )
    width = max(28, *(len(name) for name in scene.feature_names))
    for name, s in zip(scene.feature_names, std, strict=True):
        console.print(f"  {name:<{width}} std {s:.3f}")
    console.print(
        f"  psi rank {rank} of d = {scene.d}; {pool.size * (pool.size - 1) // 2} candidate pairs"
    )
    return 0
