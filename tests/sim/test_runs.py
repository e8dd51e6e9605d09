"""Small simulated runs end to end: determinism across backends, answer bookkeeping, the CLI."""

from __future__ import annotations

import gzip
import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from easyq_tui import simulate
from easyq_tui.cli import main as cli_main
from easyq_tui.simulate import results

POOL = 40


def _text(runs):
    return results.document_text({"runs": results.to_json(runs)})


def _specs(experiment="alignment", users=2, queries=4, **kw):
    return simulate.plan(experiment, kw.pop("scenes", ["driver"]),
                         kw.pop("methods", ["information", "volume", "random"]),
                         kw.pop("query_types", ["strict", "weak"]), users, queries,
                         pool_size=POOL, **kw)


@pytest.fixture(scope="module")
def in_process_runs():
    return simulate.execute(_specs(), workers=0).runs


def test_runs_have_the_documented_fields(in_process_runs):
    assert len(in_process_runs) == 12
    r = results.to_json(in_process_runs)[0]
    for k in ("scene", "method", "query_type", "user", "true_w", "alignment", "wrong",
              "about_equal", "info_gain", "pair"):
        assert k in r
    assert all(len(r[k]) == 4 for k in ("alignment", "wrong", "about_equal", "info_gain", "pair"))
    assert np.isclose(np.linalg.norm(r["true_w"]), 1.0, atol=1e-5)
    # strict questions never get About Equal; asked pairs never repeat
    for run in in_process_runs:
        if run.query_type == "strict":
            assert sum(run.about_equal) == 0
        assert len({tuple(p) for p in run.pair}) == len(run.pair)


@pytest.mark.slow
def test_local_processes_match_in_process(in_process_runs):
    out = simulate.execute(_specs(), workers=2)
    assert not out.failed
    assert _text(out.runs) == _text(in_process_runs)


def test_local_worker_processes_run_one_thread_each_and_the_parent_env_is_restored():
    before = {k: os.environ.get(k) for k in simulate.SINGLE_THREAD_ENV}
    with simulate.local_pool(2) as ex:
        threads = [f.result() for f in [ex.submit(simulate.worker_threads) for _ in range(4)]]
    assert threads == [1, 1, 1, 1]
    assert {k: os.environ.get(k) for k in simulate.SINGLE_THREAD_ENV} == before


@pytest.mark.slow
def test_dask_local_cluster_matches_local(in_process_runs):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp", host="127.0.0.1", dashboard_address=None) as cluster:
        out = simulate.execute(_specs(), scheduler=cluster.scheduler_address)
    assert not out.failed
    assert _text(out.runs) == _text(in_process_runs)


def test_wrong_answers_are_counted_from_the_true_reward_and_about_equal_is_never_wrong():
    from easyq_tui.pool import load_pool

    runs = simulate.execute(_specs(users=4, queries=8, methods=["volume"],
                                   query_types=["weak"]), workers=0).runs
    features = load_pool("driver", POOL, 0).features
    n_wrong = n_equal = 0
    for r in runs:
        w = np.array(r.true_w)
        for (i, j), ans, wrong, eq in zip(r.pair, r.answer, r.wrong, r.about_equal, strict=True):
            x = w @ (features[i] - features[j])
            assert eq == (ans == 2)
            expected = (ans == 0 and x < 0) or (ans == 1 and x > 0)
            assert wrong == int(expected)
            if eq:
                assert wrong == 0
            n_wrong += wrong
            n_equal += eq
    assert n_wrong > 0 and n_equal > 0  # the check above saw both kinds


def test_discarding_about_equal_keeps_the_question_out_of_the_pool():
    runs = simulate.execute(_specs("about-equal", users=3, queries=8, methods=["volume"]),
                            workers=0).runs
    assert {r.variant for r in runs} == {"use", "discard"}
    for r in runs:
        assert len({tuple(p) for p in r.pair}) == 8


def test_cli_writes_json_figures_and_table(tmp_path):
    out = tmp_path / "out"
    rc = cli_main(["simulate", "--scene", "driver", "--methods", "information,volume",
                   "--query-type", "strict,weak", "--users", "2", "--queries", "3",
                   "--pool", str(POOL), "--workers", "0", "--out", str(out),
                   "--json", str(tmp_path / "r.json.gz")])
    assert rc == 0
    doc = json.loads((out / "results.json").read_text())
    with gzip.open(tmp_path / "r.json.gz", "rt") as fh:
        assert json.load(fh)["runs"] == doc["runs"]
    assert len(doc["runs"]) == 8 and doc["meta"]["finished_runs"] == 8
    for name in ("alignment.png", "wrong.png", "table.md", "summary.json"):
        assert (out / name).stat().st_size > 0
    table = (out / "table.md").read_text()
    assert "information weak" in table and "volume strict" in table and "95% CI" in table


@pytest.mark.parametrize("argv, message", [
    (["--scene", "nowhere"], "unknown scene 'nowhere'"),
    (["--methods", "information,guess"], "unknown method 'guess'"),
    (["--query-type", "loose"], "unknown query type 'loose'"),
    (["--users", "0"], "--users: expected a number of users from 1"),
])
def test_cli_bad_input_is_one_line_exit_2(tmp_path, argv, message):
    proc = subprocess.run([sys.executable, "-m", "easyq_tui", "simulate", "--out", str(tmp_path),
                           *argv], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_ctrl_c_keeps_finished_runs_and_exits_130(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "easyq_tui", "simulate", "--scene", "driver",
                             "--users", "200", "--queries", "10", "--pool", str(POOL),
                             "--workers", "0", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "COLUMNS": "100"})
    first = ""
    while "1/1200 runs" not in first:  # the plain progress line of the first finished run
        first = proc.stderr.readline()
        assert first or proc.poll() is None, "simulate ended before the first run"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    doc = json.loads((out / "results.json").read_text())
    assert doc["meta"]["interrupted"] is True
    assert 0 < doc["meta"]["finished_runs"] < doc["meta"]["planned_runs"] == 1200
    assert len(doc["runs"]) == doc["meta"]["finished_runs"]


@pytest.mark.slow
def test_information_gain_beats_volume_removal_on_a_small_driver_weak_run():
    # 24 paired users, 10 questions, pool 150: over seeds 0-3 the paired gain in mean alignment
    # was 0.058-0.125 (CI half-width ~0.06); 0.03 is the margin asserted at the fixed seed 0.
    specs = simulate.plan("alignment", ["driver"], ["information", "volume"], ["weak"], 24, 10,
                          seed=0, pool_size=150)
    g = simulate.group(simulate.execute(specs, workers=0).runs)
    diff, half, n = simulate.paired_difference(g[("driver", "information", "weak", "")],
                                               g[("driver", "volume", "weak", "")],
                                               simulate.METRICS["mean_alignment"])
    assert n == 24
    assert diff > 0.03, (diff, half)


@pytest.mark.slow
def test_stopping_and_continuous_experiments_run_small(tmp_path):
    rc = cli_main(["simulate", "--experiment", "stopping", "--scene", "driver", "--query-type",
                   "weak", "--users", "2", "--queries", "4", "--pool", str(POOL), "--workers", "0",
                   "--out", str(tmp_path / "s")])
    assert rc == 0
    summary = json.loads((tmp_path / "s" / "summary.json").read_text())["analysis"]["stopping"]
    assert {s["cost"] for s in summary} == {"interpretability", "constant"}
    assert all(s["train_users"] == 2 and s["test_users"] == 2 for s in summary)
    assert (tmp_path / "s" / "stopping.png").stat().st_size > 0

    from easyq_tui import scenes

    spec = simulate.RunSpec("continuous", "driver", "information", "weak", 0, 0, 2)
    run = simulate.run_one(spec)
    scene = scenes.load("driver")
    for ua, ub in run.pair:
        for u in (ua, ub):
            assert np.all(np.array(u) >= scene.lower - 1e-6) and np.all(np.array(u) <= scene.upper + 1e-6)
    assert len(run.alignment) == 2


def _simulate(out, users, *extra, queries="3"):
    return cli_main(["simulate", "--scene", "lds", "--methods", "information,volume",
                     "--query-type", "weak", "--users", str(users), "--queries", queries,
                     "--pool", str(POOL), "--workers", "0", "--out", str(out), *extra])


def test_resume_keeps_the_saved_runs_and_adds_exactly_the_missing_ones(tmp_path, capsys):
    assert _simulate(tmp_path / "two", 2) == 0
    saved = json.loads((tmp_path / "two" / "results.json").read_text())["runs"]
    # resume into the same folder: the saved file is both the input and the output
    assert _simulate(tmp_path / "two", 3, "--resume", str(tmp_path / "two" / "results.json")) == 0
    assert "4 of 6 runs kept" in capsys.readouterr().err
    doc = json.loads((tmp_path / "two" / "results.json").read_text())
    assert doc["meta"]["resumed"]["runs"] == 4 and doc["meta"]["finished_runs"] == 6
    assert "--resume" not in doc["meta"]["command"]
    assert [r for r in doc["runs"] if r["user"] < 2] == saved
    assert _simulate(tmp_path / "fresh", 3) == 0
    fresh = json.loads((tmp_path / "fresh" / "results.json").read_text())["runs"]
    assert doc["runs"] == fresh


@pytest.fixture(scope="module")
def saved_results(tmp_path_factory):
    out = tmp_path_factory.mktemp("saved")
    assert _simulate(out, 2) == 0
    return out / "results.json"


@pytest.mark.parametrize("users, extra, message", [
    (2, ["--seed", "1"], "was run with --seed 0, this command has --seed 1"),
    (2, ["--pool", "50"], "was run with --pool 40, this command has --pool 50"),
    (1, [], "holds runs this command would not make (first: lds information weak user 1)"),
])
def test_resume_refuses_a_file_made_with_other_settings(saved_results, capsys, users, extra,
                                                        message):
    before = saved_results.read_bytes()
    assert _simulate(saved_results.parent, users, "--resume", str(saved_results), *extra) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert saved_results.read_bytes() == before


def test_resume_refuses_a_run_whose_settings_disagree_with_its_file(saved_results, tmp_path,
                                                                   capsys):
    doc = json.loads(saved_results.read_text())
    doc["runs"][1]["n_samples"] = 50
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(doc))
    assert _simulate(tmp_path / "o", 2, "--resume", str(edited)) == 2
    err = capsys.readouterr().err
    assert "run lds information weak user 1 has other settings" in err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("edit, problem", [
    (lambda run: run.pop("alignment"), "missing required field `alignment`"),
    (lambda run: run["info_gain"].pop(), "info_gain is not a list of 3"),
    (lambda run: run["wrong"].__setitem__(0, "x"), "Expected `int`, got `str` - at `$.wrong[0]`"),
    (lambda run: run["wrong"].__setitem__(1, True), "Expected `int`, got `bool` - at `$.wrong[1]`"),
    (lambda run: run["answer"].__setitem__(1, 3), "Invalid enum value 3 - at `$.answer[1]`"),
    (lambda run: run["pair"].__setitem__(1, [1, 2, 3]), "Expected `array` of length 2"),
    (lambda run: run.pop("prior_alignment"), "missing required field `prior_alignment`"),
    (lambda run: run.update(stop_value=[0.1, 0.2, 0.3]), "stop_value does not belong to alignment runs"),
    (lambda run: run.update(extra=1), "unknown field `extra`"),
])
def test_resume_refuses_an_incomplete_run_before_running_anything(saved_results, tmp_path, capsys,
                                                                 edit, problem):
    doc = json.loads(saved_results.read_text())
    edit(doc["runs"][1])
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(doc))
    assert _simulate(tmp_path / "o", 3, "--resume", str(edited)) == 2
    err = capsys.readouterr().err
    assert "run lds information weak user 1 is incomplete (" in err and problem in err, err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_resume_rejects_files_that_are_not_simulate_results(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"runs": []}')
    damaged = tmp_path / "damaged.json.gz"
    damaged.write_bytes(b"\x1f\x8b\x08 not really gzip")
    for path, message in ((bad, "is not an easyq simulate results file"),
                          (damaged, "is not JSON (or a damaged .gz)"),
                          (tmp_path / "missing.json", "cannot read --resume")):
        assert _simulate(tmp_path / "o", 1, "--resume", str(path)) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err


def test_the_crash_checkpoint_can_be_resumed(saved_results, tmp_path, capsys):
    runs = results.from_json(json.loads(saved_results.read_text())["runs"][:3], "alignment")
    results.write_checkpoint(runs, str(tmp_path), dict(experiment="alignment", seed=0, queries=3, pool=POOL,
                                          samples=100))
    assert _simulate(tmp_path / "o", 2, "--resume", str(tmp_path / "partial.json")) == 0
    assert "3 of 4 runs kept" in capsys.readouterr().err
    doc = json.loads((tmp_path / "o" / "results.json").read_text())
    assert doc["runs"] == json.loads(saved_results.read_text())["runs"]
