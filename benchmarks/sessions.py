"""Benchmark of the session file (issue 19): the save after every answer, up to 200 answers.

Both ways are measured in one run, on the same records (d = 4 features, M = 100 posterior
samples per answer, the real PCG64 state), in a fresh folder of the sessions' file system:
- "append" (today, schema version 2): one checksummed line written and fsynced per answer;
- "rewrite" (before, schema version 1): the whole document re-encoded (each answer's JSON
  cached) and written atomically (temporary file, fsync, rename, fsync of the folder).
It reports the median and 90th percentile of the last 20 saves before answer 200, the file
size, the time to load the 200-answer file (a resume), and whether the target is met.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

TARGETS = {"save_ms_at_200_max": 10.0}


def _records(n: int, d: int, m: int, seed: int = 0) -> tuple[Any, list[Any]]:
    from easyq_tui import session as store
    from easyq_tui.engine import SessionConfig
    from easyq_tui.session import PosteriorRecord, QueryRecord, SessionRecord

    rng = np.random.default_rng(seed)
    gen = np.random.Generator(np.random.PCG64(seed))

    def posterior() -> PosteriorRecord:
        return PosteriorRecord(w=(rng.standard_normal((m, d)) * 0.3).tolist())

    config = SessionConfig(scene="driver", pool_size=1000, n_samples=m).to_json()
    record = SessionRecord(config=config, pool={"scene": "driver", "size": 1000, "seed": 0,
                                                "fingerprint": "f" * 64},
                           rng=gen.bit_generator.state, prior={"information": posterior()})
    queries = []
    for k in range(n):
        gen.random(10)
        queries.append(QueryRecord(
            number=k + 1, learner="information", method="information", pair=(2 * k, 2 * k + 1),
            features_a=rng.standard_normal(d).tolist(), features_b=rng.standard_normal(d).tolist(),
            weak=True, info_gain=0.51, value=0.51,
            probs={"A": 0.31, "B": 0.29, "equal": 0.4}, cost=0.1, stop_value=0.41,
            answer="A", seconds=2.5, timestamp=store.now(), posterior=posterior(),
            rng=gen.bit_generator.state))
    return record, queries


def _rewrite_v1(record: Any, path: Path, cache: dict[int, str]) -> None:
    """The save of schema version 1: the whole document, each answer's JSON encoded once."""
    from easyq_tui.atomic import write_atomic

    lines = []
    for k, q in enumerate(record.queries):
        if k not in cache:
            cache[k] = json.dumps(asdict(q), separators=(",", ":"), allow_nan=False)
        lines.append(cache[k])
    doc = record.to_json(queries=False)
    doc["queries"] = "\u0000q\u0000"
    head = json.dumps(doc, indent=1, allow_nan=False)
    text = head.replace(json.dumps("\u0000q\u0000"), "[\n" + ",\n".join(lines) + "\n ]", 1)
    write_atomic(path, text.encode())


def run(quick: bool = False, folder: str | None = None) -> dict[str, Any]:
    """Save 200 answers both ways; returns medians (ms), sizes (bytes) and `targets_met`.

    Args:
        quick: 60 answers instead of 200.
        folder: where to write (default: a temporary folder in the sessions folder, or in the
            current one, so the file system is the one sessions are saved on).
    """
    from easyq_tui import session as store

    n = 60 if quick else 200
    record_a, queries = _records(n, d=4, m=100)
    record_b, _ = _records(0, d=4, m=100)
    sessions = os.environ.get("EASYQ_SESSIONS_DIR", "sessions")
    base = folder or (sessions if os.path.isdir(sessions) else os.getcwd())
    times: dict[str, list[float]] = {"append": [], "rewrite": []}
    with tempfile.TemporaryDirectory(prefix=".easyq-bench-", dir=base) as tmp:
        path_a, path_b = Path(tmp) / "append.json", Path(tmp) / "rewrite.json"
        store.create(record_a, path_a)
        cache: dict[int, str] = {}
        _rewrite_v1(record_b, path_b, cache)
        for q in queries:  # interleaved, so that load from other processes hits both alike
            record_a.queries.append(q)
            start = time.perf_counter()
            store.append(record_a, path_a, store.answer_line(q))
            times["append"].append(time.perf_counter() - start)
            record_b.queries.append(q)
            start = time.perf_counter()
            _rewrite_v1(record_b, path_b, cache)
            times["rewrite"].append(time.perf_counter() - start)
        size_a, size_b = path_a.stat().st_size, path_b.stat().st_size
        start = time.perf_counter()
        loaded = store.load(path_a)
        load_ms = (time.perf_counter() - start) * 1e3
        assert len(loaded.queries) == n
        start = time.perf_counter()
        store.load(path_b)
        load_v1_ms = (time.perf_counter() - start) * 1e3
    last = {k: np.array(v[-20:]) * 1e3 for k, v in times.items()}
    res: dict[str, Any] = {
        "answers": n, "d": 4, "samples": 100,
        "save_append_ms_median": round(float(np.median(last["append"])), 3),
        "save_append_ms_p90": round(float(np.percentile(last["append"], 90)), 3),
        "save_rewrite_v1_ms_median": round(float(np.median(last["rewrite"])), 3),
        "save_rewrite_v1_ms_p90": round(float(np.percentile(last["rewrite"], 90)), 3),
        "save_first_append_ms": round(times["append"][0] * 1e3, 3),
        "rewrite_over_append": round(float(np.median(last["rewrite"]) / np.median(last["append"])), 2),
        "file_bytes_append": size_a, "file_bytes_rewrite_v1": size_b,
        "bytes_per_answer_append": round(size_a / n), "bytes_per_answer_rewrite_v1": round(size_b / n),
        "load_ms": round(load_ms, 2), "load_v1_ms": round(load_v1_ms, 2),
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }
    res["targets"] = TARGETS
    res["targets_met"] = {"save_ms_at_200": res["save_append_ms_median"]
                          <= TARGETS["save_ms_at_200_max"]}
    return res


if __name__ == "__main__":
    print(json.dumps(run()))
