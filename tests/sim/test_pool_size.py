"""The pool-size experiment (does a bigger pool learn faster?): pairing, results, --pool, --resume."""

from __future__ import annotations

import gzip
import json
import subprocess
import sys

import numpy as np
import pytest

from easyq_tui import simulate
from easyq_tui.cli import main as cli_main

POOLS = (20, 40)
TIMING = ("search_seconds", "seconds")


def _simulate(out, users, *extra, pools="20,40"):
    return cli_main(["simulate", "--experiment", "pool-size", "--scene", "lds",
                     "--methods", "information", "--query-type", "strict,weak",
                     "--users", str(users), "--queries", "3", "--pool", pools,
                     "--workers", "0", "--out", str(out), *extra])


def _untimed(runs):
    """The runs without their wall times (the only part that differs between two runs)."""
    return [{k: v for k, v in r.items() if k not in TIMING} for r in runs]


@pytest.fixture(scope="module")
def two_users(tmp_path_factory):
    out = tmp_path_factory.mktemp("pool-size")
    assert _simulate(out, 2, "--json", str(out / "copy.json.gz")) == 0
    return out


def test_the_plan_pairs_each_user_across_pool_sizes(two_users):
    specs = simulate.plan("pool-size", ["lds"], ["information"], ["strict", "weak"], 2, 3,
                          pool_size=list(POOLS))
    assert len(specs) == 8 and len({s.key for s in specs}) == 8
    assert {(s.pool_size, s.variant) for s in specs} == {(20, "pool 20"), (40, "pool 40")}
    runs = json.loads((two_users / "results.json").read_text())["runs"]
    assert [r.key for r in simulate.from_json(runs, "pool-size")] == [s.key for s in specs]
    by = {(r["query_type"], r["user"], r["pool_size"]): r for r in runs}
    for qt in ("strict", "weak"):
        for user in (0, 1):
            small, big = by[(qt, user, 20)], by[(qt, user, 40)]
            # the same person (true w) with the same prior samples, so the same prior alignment
            assert small["true_w"] == big["true_w"]
            assert small["prior_alignment"] == big["prior_alignment"]
        assert by[(qt, 0, 20)]["true_w"] != by[(qt, 1, 20)]["true_w"]
    # the pool-size users are the alignment experiment's users too
    alignment = simulate.plan("alignment", ["lds"], ["information"], ["strict"], 2, 3, pool_size=20)
    assert [simulate.make_user(s, 4).w.tolist() for s in alignment] == \
        [simulate.make_user(s, 4).w.tolist() for s in specs if s.pool_size == 40
         and s.query_type == "strict"]


def test_the_results_json_holds_what_the_analysis_needs(two_users):
    doc = json.loads((two_users / "results.json").read_text())
    with gzip.open(two_users / "copy.json.gz", "rt") as fh:
        assert json.load(fh)["runs"] == doc["runs"]
    meta, runs, analysis = doc["meta"], doc["runs"], doc["analysis"]
    assert meta["pool"] == [20, 40] and "--pool 20,40" in meta["command"]
    assert len(runs) == 8
    for r in runs:
        assert r["variant"] == f"pool {r['pool_size']}"
        assert len(r["search_seconds"]) == len(r["seconds"]) == 3
        # a question's time holds its search; the numba compilation is not in question 1
        assert all(0 < s <= t < 5 for s, t in zip(r["search_seconds"], r["seconds"], strict=True))
    rows = {(c["query_type"], c["pool_size"]): c for c in analysis["conditions"]}
    assert set(rows) == {(q, n) for q in ("strict", "weak") for n in POOLS}
    for (qt, n), c in rows.items():
        mine = [r for r in runs if r["query_type"] == qt and r["pool_size"] == n]
        assert c["users"] == 2
        assert c["seconds_median"] == pytest.approx(np.median([t for r in mine for t in r["seconds"]]),
                                                    abs=1e-6)
        assert c["mean_alignment"][0] == pytest.approx(
            np.mean([np.mean(r["alignment"]) for r in mine]), abs=1e-6)
        assert c["info_gain"][0] == pytest.approx(
            np.mean([np.mean(r["info_gain"]) for r in mine]), abs=1e-6)
    comparisons = analysis["comparisons"]
    assert [(c["a"], c["b"]) for c in comparisons] == [
        (f"information {q} pool 40", f"information {q} pool 20") for q in ("strict", "weak")]
    for c in comparisons:
        q = c["a"].split()[1]
        by_user = {n: {r["user"]: r for r in runs if r["query_type"] == q and r["pool_size"] == n}
                   for n in POOLS}
        for name, f in (("final_alignment", lambda r: r["alignment"][-1]),
                        ("mean_alignment", lambda r: np.mean(r["alignment"])),
                        ("info_gain", lambda r: np.mean(r["info_gain"]))):
            diffs = [f(by_user[40][u]) - f(by_user[20][u]) for u in (0, 1)]
            assert c[name][0] == pytest.approx(np.mean(diffs), abs=1e-6)
            assert c[name][1] > 0 or diffs[0] == diffs[1]
        assert c["users"] == 2
    table = (two_users / "table.md").read_text()
    assert "Pool size" in table and "| lds | information weak | 40 | 2 |" in table
    assert (two_users / "pool-size.png").stat().st_size > 10_000


@pytest.mark.parametrize("argv, message", [
    (["--experiment", "pool-size", "--pool", "20,x"],
     "--pool must be a whole number of trajectories or a comma list, got '20,x'"),
    (["--experiment", "pool-size", "--pool", "20,,40"], "got '20,,40'"),
    (["--experiment", "pool-size", "--pool", "1,40"], "--pool: expected a pool size from 2 to 200000, got 1"),
    (["--experiment", "pool-size", "--pool", "40,40"], "--pool lists a size twice: 40,40"),
    (["--pool", "20,40"], "--pool takes one size except with --experiment pool-size, got 20,40"),
    (["--experiment", "stopping", "--pool", "20,40"], "--pool takes one size except"),
])
def test_a_bad_pool_list_is_one_line_exit_2(tmp_path, capsys, argv, message):
    # a small run if the check ever let it through
    rc = cli_main(["simulate", "--scene", "lds", "--users", "1", "--queries", "1", "--workers", "0",
                   "--out", str(tmp_path / "o"), *argv])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "o").exists()


def test_the_installed_command_refuses_a_pool_list_outside_pool_size(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "easyq_tui", "simulate", "--scene", "lds",
                           "--users", "1", "--queries", "1", "--workers", "0", "--pool", "250,1000",
                           "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() == ("easyq simulate: error: --pool takes one size except with "
                                   "--experiment pool-size, got 250,1000")


def test_resume_adds_the_missing_users_and_pool_sizes(two_users, tmp_path, capsys):
    # one user on the small pool only, then two users on both pools
    assert _simulate(tmp_path, 1, pools="20") == 0
    first = json.loads((tmp_path / "results.json").read_text())["runs"]
    assert len(first) == 2
    assert _simulate(tmp_path, 2, "--resume", str(tmp_path / "results.json")) == 0
    assert "2 of 8 runs kept" in capsys.readouterr().err
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["meta"]["resumed"]["runs"] == 2 and doc["meta"]["finished_runs"] == 8
    assert [r for r in doc["runs"] if r["user"] == 0 and r["pool_size"] == 20] == first
    # the same runs as one command makes in one go (wall times aside)
    fresh = json.loads((two_users / "results.json").read_text())["runs"]
    assert _untimed(doc["runs"]) == _untimed(fresh)
    assert len(doc["analysis"]["comparisons"]) == 2


def test_resume_refuses_runs_on_a_pool_this_command_drops(two_users, tmp_path, capsys):
    saved = two_users / "results.json"
    before = saved.read_bytes()
    assert _simulate(tmp_path, 2, "--resume", str(saved), pools="20,80") == 2
    err = capsys.readouterr().err
    assert "holds runs this command would not make (first: lds information strict pool 40 " \
           "user 0); widen --users, --scene, --methods, --pool or --query-type" in err
    assert len(err.strip().splitlines()) == 1
    assert saved.read_bytes() == before


def test_one_user_gets_no_confidence_interval_in_the_table(two_users):
    doc = json.loads((two_users / "results.json").read_text())
    one = [r for r in doc["runs"] if r["user"] == 0]
    meta = dict(doc["meta"], finished_runs=len(one))
    table = simulate.report_markdown(meta, simulate.analyse(simulate.from_json(one, "pool-size"),
                                                             "pool-size"))
    # conditions, comparisons, pool rows, and the pooled rows of one query type (one pair each;
    # "both" pools two)
    assert table.count("(1 user, no CI)") == 4 + 2 * 4 + 4 * 3 + 2 * 3
    assert "± 0.000" not in table


def test_the_pooled_differences_pair_each_user_of_each_scene(two_users):
    # A second scene: the same runs relabelled, with other alignments and gains, so a pairing
    # across scenes (or across query types) would give other numbers.
    runs = json.loads((two_users / "results.json").read_text())["runs"]
    rng = np.random.default_rng(3)
    other = []
    for r in runs:
        copy = dict(r, scene="driver")
        copy["alignment"] = np.clip(np.asarray(r["alignment"]) + rng.normal(0, 0.1, 3),
                                    -1, 1).tolist()
        copy["info_gain"] = (np.asarray(r["info_gain"]) * rng.uniform(0.5, 1.5)).tolist()
        other.append(copy)
    both = simulate.from_json(runs + other, "pool-size")
    rows = simulate.analyse(both, "pool-size")["pooled"]
    assert [(c["query_type"], c["a"], c["b"], c["pairs"]) for c in rows] == [
        ("strict", 40, 20, 4), ("weak", 40, 20, 4), ("both", 40, 20, 8)]
    by = {(r["scene"], r["query_type"], r["pool_size"], r["user"]): r for r in runs + other}
    metrics = {"mean_alignment": lambda r: np.mean(r["alignment"]),
               "final_alignment": lambda r: r["alignment"][-1],
               "info_gain": lambda r: np.mean(r["info_gain"])}
    for c in rows:
        qts = ("strict", "weak") if c["query_type"] == "both" else (c["query_type"],)
        for name, f in metrics.items():
            diffs = [f(by[(sc, q, 40, u)]) - f(by[(sc, q, 20, u)])
                     for sc in ("lds", "driver") for q in qts for u in (0, 1)]
            mean, half = simulate.analysis.mean_ci(np.array(diffs))
            assert c[name] == pytest.approx([mean, half], abs=1e-6), (c, name)
    table = simulate.report_markdown({**json.loads((two_users / "results.json").read_text())["meta"]},
                                     simulate.analyse(both, "pool-size"))
    assert "| information | both | 40 − 20 | 8 |" in table
