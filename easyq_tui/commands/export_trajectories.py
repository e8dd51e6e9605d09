"""`easyq export-trajectories`: write a built-in pool as a recorded-trajectories `.npz`.

The file holds the pool's raw features, its names, units and divisors, and (unless
`--no-poses`) every trajectory's joint positions with the path of the scene's MJCF, in the
format `easyq run --trajectories` reads (docs/api.md). Asking from it asks the same questions
as `--scene` with the same `--pool` and `--seed`.
"""

from __future__ import annotations

import argparse

HELP = "write a built-in scene's pool as recorded trajectories (.npz) for --trajectories"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """--scene, --size, --seed, --out, --no-poses, --fps, --workers, --force."""
    from easyq_tui import options

    parser.add_argument("--scene", default="driver", help="lds, driver (default), tosser or fetch")
    parser.add_argument("--size", type=options.pool, default=1000, metavar="N",
                        help=f"trajectories, {options.POOL_MIN}-{options.POOL_MAX} (default 1000)")
    parser.add_argument("--seed", type=options.seed, default=0, metavar="K",
                        help="seed of the random controls, as `easyq run --seed` (default 0)")
    parser.add_argument("--out", required=True, metavar="FILE.npz", help="the file to write")
    parser.add_argument("--no-poses", action="store_true",
                        help="features only: no joint positions or model (no 3D view)")
    parser.add_argument("--fps", type=float, default=30.0,
                        help="frames per second of the stored joint positions (default 30)")
    parser.add_argument("--workers", type=options.positive(1024, "a number of threads"),
                        default=None, help="simulation threads (default: the number of cores)")
    parser.add_argument("--force", action="store_true", help="replace FILE if it exists")


def main(args: argparse.Namespace) -> int:
    """Simulate the pool and write it."""
    import math
    import os
    import time
    from pathlib import Path

    from easyq_tui import scenes, trajectories
    from easyq_tui.commands.normalise import progress_bar
    from easyq_tui.errors import EasyqError

    out = Path(args.out)
    if out.suffix != ".npz":
        raise EasyqError(f"--out {out}: the file name must end in .npz")
    if (out.exists() or out.is_symlink()) and not args.force:
        raise EasyqError(f"--out {out}: already exists (use --force to replace it)")
    if not out.parent.is_dir():
        raise EasyqError(f"--out {out}: the folder {out.parent} does not exist")
    if not (math.isfinite(args.fps) and 1 <= args.fps <= 1000):
        raise EasyqError(f"--fps must be from 1 to 1000, got {args.fps:g}")
    scene = scenes.load(args.scene)
    start = time.perf_counter()
    with progress_bar(f"{scene.name} N={args.size}") as progress:
        try:
            record = trajectories.export(scene, args.size, args.seed, out,
                                         poses=not args.no_poses, fps=args.fps,
                                         workers=args.workers or os.cpu_count() or 1,
                                         progress=progress)
        except OSError as exc:
            raise EasyqError(f"--out {out}: cannot write ({exc.strerror or exc})") from None
    seconds = time.perf_counter() - start
    what = ("features only" if record.qpos is None else
            f"{record.qpos.shape[1]} frames at {args.fps:g} fps each, model {record.model}")
    print(f"{out}: {args.size} {scene.name} trajectories (seed {args.seed}), {scene.d} features, "
          f"{what}; {seconds:.1f} s")
    print(f"ask about them with: easyq run --trajectories {out}")
    return 0
