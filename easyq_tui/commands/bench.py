"""`easyq bench`: run the benchmark suites (easyq_tui/bench/<suite>.py) and print their numbers."""

from __future__ import annotations

import argparse

HELP = ("measure the speed of the learning core, pools, viewer, app, simulate scaling and the "
        "session file's save (medians, ratios, targets)")
SUITES = ("core", "pools", "viewer", "app", "simulate", "sessions")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """--suite, --json, --quick."""
    parser.add_argument("--suite", default="all", choices=(*SUITES, "all"),
                        help="which suite to run (default: all)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")


def run_suites(names: tuple[str, ...], quick: bool) -> dict[str, dict]:
    """Each suite's `run(quick)` result; a suite whose module is missing is {"skipped": ...}."""
    import importlib

    results: dict[str, dict] = {}
    for name in names:
        module_name = f"easyq_tui.bench.{name}"
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise
            results[name] = {"skipped": f"{module_name} is not built yet"}
            continue
        try:
            results[name] = module.run(quick=quick)
        except Exception as exc:  # noqa: BLE001 - one broken suite must not hide the others
            results[name] = {"error": f"{type(exc).__name__}: {exc}"}
    return results


def _lines(prefix: str, value: object) -> list[str]:
    if isinstance(value, dict):
        out = []
        for key, item in value.items():
            out += _lines(f"{prefix}.{key}" if prefix else str(key), item)
        return out
    return [f"  {prefix:<48} {value}"]


def main(args: argparse.Namespace) -> int:
    """Run the chosen suites; print JSON or a readable table. Exit 1 if a suite raised."""
    import json

    names = SUITES if args.suite == "all" else (args.suite,)
    results = run_suites(names, args.quick)
    failed = any("error" in res for res in results.values())
    if args.json:
        print(json.dumps(results))
    else:
        for name, res in results.items():
            print(f"{name}:")
            print("\n".join(_lines("", res)))
    return 1 if failed else 0
