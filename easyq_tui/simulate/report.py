"""What one experiment's command writes: the results JSON, summary.json and the markdown table.

The figures are drawn by `easyq_tui.figures` (the command calls it), so nothing here imports
matplotlib.
"""

from __future__ import annotations

import gzip
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from easyq_tui.atomic import write_atomic
from easyq_tui.simulate.analysis import analyse
from easyq_tui.simulate.results import FORMAT, AnyRecord, document_text, to_json


def pools_text(pool: int | Sequence[int]) -> str:
    """A pool setting as the command line spells it: 1000, or 250,1000,4000."""
    return ",".join(str(n) for n in pool) if isinstance(pool, list | tuple) else str(pool)


def _fmt(pair: Sequence[float], digits: int = 3, users: int | None = None, sign: str = "+") -> str:
    m, h = pair
    if users is not None and users < 2:  # one user has no confidence interval (not ± 0)
        return f"{m:{sign}.{digits}f} (1 user, no CI)"
    return f"{m:{sign}.{digits}f} ± {h:.{digits}f}"


def report_markdown(meta: dict[str, Any], analysis: dict[str, Any]) -> str:
    """The markdown tables of one experiment (the figures sit next to it)."""
    lines = [f"# easyq simulate: {meta['experiment']}", "",
             f"{meta['finished_runs']}/{meta['planned_runs']} runs, {meta['users']} users, "
             f"{meta['queries']} questions, pool {pools_text(meta['pool'])}, M = {meta['samples']}, "
             f"seed {meta['seed']}, wall {meta['wall_seconds']} s"
             + (" (INTERRUPTED)" if meta.get("interrupted") else ""), "",
             "| scene | condition | users | final alignment (95% CI) | wrong answers | About Equal |",
             "|---|---|---:|---|---:|---:|"]
    for c in analysis["conditions"]:
        (m, h), w, e = c["final_alignment"], c["wrong"][0], c["about_equal"][0]
        label = " ".join(p for p in (c["method"], c["query_type"], c["variant"]) if p)
        ci = f"[{m - h:.3f}, {m + h:.3f}]" if c["users"] > 1 else "(1 user, no CI)"
        lines.append(f"| {c['scene']} | {label} | {c['users']} | {m:.3f} {ci} "
                     f"| {w:.2f} | {e:.2f} |")
    if analysis["comparisons"]:
        lines += ["", "Paired differences a − b over the same users (mean ± 95% CI half-width):", "",
                  "| scene | a | b | final alignment | mean alignment over questions | wrong | wrong in q1-10 |",
                  "|---|---|---|---|---|---|---|"]
        for c in analysis["comparisons"]:
            n = c["users"]
            lines.append(f"| {c['scene']} | {c['a']} | {c['b']} | {_fmt(c['final_alignment'], 3, n)} | "
                         f"{_fmt(c['mean_alignment'], 3, n)} | {_fmt(c['wrong'], 2, n)} | "
                         f"{_fmt(c['wrong_first10'], 2, n)} |")
    timed = [c for c in analysis["conditions"] if "seconds_median" in c]
    if timed:
        lines += ["", "Pool size: alignment (mean ± 95% CI half-width over users) and wall seconds "
                  "per question (median over all questions of all users; search = choosing the "
                  "pair, total = search, answer and posterior update):", "",
                  "| scene | condition | pool N | users | mean alignment over questions "
                  "| final alignment | information gain per question (bits) "
                  "| search s/question | total s/question |",
                  "|---|---|---:|---:|---|---|---|---:|---:|"]
        for c in timed:
            label = " ".join(p for p in (c["method"], c["query_type"]) if p)
            n = c["users"]
            lines.append(f"| {c['scene']} | {label} | {c['pool_size']} | {n} | "
                         f"{_fmt(c['mean_alignment'], 3, n, '')} | "
                         f"{_fmt(c['final_alignment'], 3, n, '')} | "
                         f"{_fmt(c['info_gain'], 3, n, '')} | "
                         f"{c['search_seconds_median']:.3f} | {c['seconds_median']:.3f} |")
    if analysis.get("pooled"):
        lines += ["", "Pool size, the scenes pooled: bigger pool a − smaller pool b, paired by "
                  "scene and user (mean ± 95% CI half-width; pairs = user-scene pairs):", "",
                  "| method | query | a − b | pairs | mean alignment over questions "
                  "| final alignment | information gain per question (bits) |",
                  "|---|---|---|---:|---|---|---|"]
        for c in analysis["pooled"]:
            n = c["pairs"]
            lines.append(f"| {c['method']} | {c['query_type']} | {c['a']} − {c['b']} | {n} | "
                         f"{_fmt(c['mean_alignment'], 3, n)} | {_fmt(c['final_alignment'], 3, n)} "
                         f"| {_fmt(c['info_gain'], 3, n)} |")
    if analysis.get("stopping"):
        lines += ["", "Optimal stopping (epsilon tuned on the first users, tested on the others):", "",
                  "| scene | query | cost | epsilon | asked at stop | best in hindsight | stop − best "
                  "| within ±2 | regret (reward) | regret / reward range | alignment settled at "
                  "| alignment at stop | alignment after all |",
                  "|---|---|---|---:|---|---|---|---:|---|---:|---|---|---|"]
        for s in analysis["stopping"]:
            lines.append(f"| {s['scene']} | {s['query_type']} | {s['cost']} | {s['epsilon']:.3f} | "
                         f"{s['asked'][0]:.1f} ± {s['asked'][1]:.1f} | {s['best'][0]:.1f} ± {s['best'][1]:.1f} "
                         f"| {_fmt(s['asked_minus_best'], 1)} | {s['within_2']:.0%} | "
                         f"{s['regret'][0]:.3f} ± {s['regret'][1]:.3f} | {s['regret_fraction']:.1%} | "
                         f"{s['test_settled'][0]:.1f} ± {s['test_settled'][1]:.1f} | "
                         f"{s['alignment_at_stop'][0]:.3f} ± {s['alignment_at_stop'][1]:.3f} | "
                         f"{s['alignment_final'][0]:.3f} ± {s['alignment_final'][1]:.3f} |")
    return "\n".join(lines) + "\n"


def write_outputs(runs: Sequence[AnyRecord], meta: dict[str, Any], out_dir: str | Path,
                  json_path: str | Path | None = None) -> list[Path]:
    """Write the results JSON (runs, meta, analysis), summary.json and the markdown table.

    Args:
        runs: run records.
        meta: the command's settings and timing.
        out_dir: the output folder.
        json_path: an extra copy of the JSON (gzip when it ends with .gz).

    Returns:
        The paths written, the JSON first.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    analysis = analyse(runs, meta["experiment"], n_train=meta.get("users")) if runs else dict(
        conditions=[], comparisons=[])
    text = document_text(dict(format=FORMAT, meta=meta, analysis=analysis, runs=to_json(runs)))
    paths = [_write(out / "results.json", text)]
    if json_path:
        jp = Path(json_path)
        jp.parent.mkdir(parents=True, exist_ok=True)
        if jp.suffix == ".gz":
            write_atomic(jp, gzip.compress(text.encode("utf-8"), compresslevel=9))
            paths.append(jp)
        else:
            paths.append(_write(jp, text))
    summary = dict(format=FORMAT, meta=meta, analysis=analysis)
    paths.append(_write(out / "summary.json", json.dumps(summary, indent=1)))
    paths.append(_write(out / "table.md", report_markdown(meta, analysis)))
    return paths


def _write(path: Path, text: str) -> Path:
    write_atomic(path, text.encode("utf-8"))
    return path
