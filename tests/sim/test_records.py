"""Run records: every experiment's results file is the same whether made in one go or resumed
from a checkpoint of half its runs, and the typed record reads the published results back
byte for byte."""

from __future__ import annotations

import gzip
import json
import re
from pathlib import Path

import pytest

from easyq_tui.cli import main as cli_main
from easyq_tui.simulate import results

ROOT = Path(__file__).resolve().parents[2]
# one published file of each record shape: timings and the prior max, delta_mean, control
# pairs (an older file without the prior max), stop values and costs
PUBLISHED = ("pool-size", "unknown-delta-prior30", "continuous-tosser", "stopping")
# the only parts of a results file that differ between two identical runs: wall times
TIMED = {"wall_seconds", "search_seconds", "seconds", "search_seconds_median",
         "search_seconds_mean", "seconds_median", "seconds_mean"}


def _untimed(x):
    if isinstance(x, dict):
        return {k: _untimed(v) for k, v in x.items() if k not in TIMED}
    if isinstance(x, list):
        return [_untimed(v) for v in x]
    return x


def _simulate(experiment: str, out: Path, *extra: str) -> int:
    pools = ["--pool", "20,40"] if experiment == "pool-size" else ["--pool", "20"]
    return cli_main(["simulate", "--experiment", experiment, "--scene", "lds", "--users", "1",
                     "--queries", "3", "--methods", "information,random", *pools,
                     "--workers", "0", "--out", str(out), *extra])


@pytest.mark.parametrize("experiment", ["stopping", "pool-size", "unknown-delta"])
def test_resuming_half_the_runs_gives_the_file_of_one_go(tmp_path, experiment):
    assert _simulate(experiment, tmp_path / "one") == 0
    text = (tmp_path / "one" / "results.json").read_text()
    doc = json.loads(text)
    half = doc["runs"][: len(doc["runs"]) // 2]
    assert 0 < len(half) < len(doc["runs"])
    results.write_checkpoint(results.from_json(half, experiment), tmp_path / "half",
                             {k: doc["meta"][k] for k in results.RESUME_SETTINGS})
    assert _simulate(experiment, tmp_path / "two", "--resume",
                     str(tmp_path / "half" / "partial.json")) == 0
    resumed_text = (tmp_path / "two" / "results.json").read_text()
    resumed = json.loads(resumed_text)
    assert resumed["meta"].pop("resumed")["runs"] == len(half)
    # the kept runs are written back exactly as they were read (their wall times included)
    kept = json.dumps(half, separators=(",", ":"))
    assert kept[1:-1] in resumed_text
    # and the whole file (key order included) is the one-go file but for wall times and --out
    for d in (doc, resumed):
        d["meta"]["command"] = re.sub(r"--out \S+", "--out X", d["meta"]["command"])
    assert json.dumps(_untimed(resumed)) == json.dumps(_untimed(doc))


@pytest.mark.parametrize("name", PUBLISHED)
def test_the_published_runs_read_back_byte_for_byte(name):
    raw = gzip.decompress((ROOT / "docs" / "results" / name / "runs.json.gz").read_bytes())
    doc = json.loads(raw)
    runs = results.from_json(doc["runs"], doc["meta"]["experiment"])
    assert results.document_text(dict(doc, runs=results.to_json(runs))).encode() == raw


def test_the_package_loads_its_parts_on_first_use():
    import subprocess
    import sys

    code = ("import sys, easyq_tui.figures, easyq_tui.simulate as s\n"
            "print('easyq_tui.simulate.run' in sys.modules, s.run_one.__module__,"
            " sorted(n for n in s.__all__ if not hasattr(s, n)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=ROOT)
    assert out.stdout.split() == ["False", "easyq_tui.simulate.run", "[]"]
