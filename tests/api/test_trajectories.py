"""Recorded trajectories (`--trajectories FILE.npz`): checked on load (one line, exit 2), asked
about exactly as the built-in pool they were exported from, refused on resume once changed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from easyq_tui import cli, scenes, study, trajectories
from easyq_tui.engine import LoopSession, SessionConfig
from easyq_tui.errors import SessionError
from easyq_tui.trajectories import RECORDED, TrajectoriesError
from tests.api.conftest import LDS


def arrays_of(path: Path) -> dict[str, np.ndarray]:
    """The file's arrays, with the model as an absolute path (so copies elsewhere still find it)."""
    with np.load(path) as z:
        out = {k: z[k] for k in z.files}
    out["model"] = np.asarray(str((path.parent / str(out["model"])).resolve()))
    return out


def answer_for(q, w: np.ndarray) -> str:
    x = float(w @ (np.asarray(q.features_a) - np.asarray(q.features_b)))
    return "equal" if q.weak and abs(x) < 0.2 else ("A" if x > 0 else "B")


def recorded_config(path: Path, **extra) -> SessionConfig:
    return SessionConfig(scene=RECORDED, trajectories=str(path), pool_size=LDS["size"],
                         seed=LDS["seed"], n_samples=40, **extra)


def test_export_then_ask_gives_the_scenes_questions(tmp_path: Path, capsys) -> None:
    out = tmp_path / "lds.npz"
    assert cli.main(["export-trajectories", "--scene", "lds", "--size", "30", "--seed", "3",
                     "--out", str(out)]) == 0
    assert "easyq run --trajectories" in capsys.readouterr().out
    recorded = trajectories.load(out)
    scene = scenes.load("lds")
    assert recorded.feature_names == scene.feature_names
    assert recorded.feature_units == scene.feature_units
    assert recorded.qpos is not None and recorded.qpos[0].shape[1] == scene.model.nq
    built = LoopSession.create(SessionConfig(scene="lds", pool_size=30, seed=3, n_samples=40),
                               tmp_path / "scene.json")
    asked = LoopSession.create(recorded_config(out), tmp_path / "file.json")
    np.testing.assert_array_equal(asked.pool.features, built.pool.features)
    w = np.array([1.0, -0.6, 0.3, 0.0, -0.4, 0.5])
    for _ in range(5):
        a, b = built.next_question(), asked.next_question()
        assert (a.i, a.j, a.info_gain, a.probs) == (b.i, b.j, b.info_gain, b.probs)
        built.answer(answer_for(a, w))
        asked.answer(answer_for(b, w))
    np.testing.assert_array_equal(asked.belief().mean, built.belief().mean)
    header = json.loads((tmp_path / "file.json").read_text().splitlines()[0])
    assert header["pool"]["fingerprint"] == trajectories.sha256_of(out)
    assert header["config"]["trajectories"] == str(out)
    # The file of a scene session is as before: no trajectories field.
    assert "trajectories" not in json.loads((tmp_path / "scene.json").read_text()
                                            .splitlines()[0])["config"]


def test_export_refuses_to_replace_a_file(tmp_path: Path, capsys) -> None:
    out = tmp_path / "x.npz"
    out.write_bytes(b"mine")
    assert cli.main(["export-trajectories", "--scene", "lds", "--size", "5", "--out", str(out)]) == 2
    assert out.read_bytes() == b"mine"
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def _broken(base: dict[str, np.ndarray], case: str, tmp_path: Path) -> dict[str, np.ndarray]:
    a = dict(base)
    if case == "nan":
        a["features"] = a["features"].copy()
        a["features"][4, 1] = np.nan
    elif case == "one trajectory":
        a["features"], a["qpos"] = a["features"][:1], a["qpos"][:1]
    elif case == "no features":
        a["features"] = np.zeros((30, 0))
        a["feature_names"] = np.zeros(0, dtype=str)
        a["feature_std"] = np.zeros(0)
        a["feature_units"] = np.zeros(0, dtype=str)
    elif case == "one-dimensional":
        a["features"] = a["features"][:, 0]
    elif case == "names":
        a["feature_names"] = a["feature_names"][:-1]
    elif case == "qpos width":
        a["qpos"] = a["qpos"][:, :, :2]
    elif case == "qpos count":
        a["qpos"] = a["qpos"][:10]
    elif case == "missing model":
        a["model"] = np.asarray(str(tmp_path / "nowhere.xml"))
    elif case == "broken model":
        (tmp_path / "bad.xml").write_text("<mujoco><worldbody><body></mujoco>")
        a["model"] = np.asarray(str(tmp_path / "bad.xml"))
    elif case == "qpos without model":
        del a["model"]
    elif case == "no fps":
        del a["fps"]
    elif case == "constant feature":
        del a["feature_std"]
        a["features"] = a["features"].copy()
        a["features"][:, 2] = 7.0
    elif case == "bad std":
        a["feature_std"] = -a["feature_std"]
    elif case == "unknown key":
        a["weights"] = np.ones(3)
    return a


CASES = {
    "nan": "not finite", "one trajectory": "at least 2", "no features": "0 features",
    "one-dimensional": "(N, d)", "names": "'feature_names' must be (6,)",
    "qpos width": "nq = 3", "qpos count": "'qpos' holds 10", "missing model": "does not exist",
    "broken model": "does not load", "qpos without model": "without a 'model'",
    "no fps": "needs 'fps'", "constant feature": "same value in every trajectory",
    "bad std": "positive", "unknown key": "unknown keys ['weights']",
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_bad_file_is_one_line_and_exit_2(case: str, lds_file: Path, tmp_path: Path,
                                           capsys, monkeypatch) -> None:
    def app_started(*_args, **_kwargs):
        raise AssertionError("the file was accepted: the app started")

    monkeypatch.setattr("easyq_tui.tui.app.make_app", app_started)  # fail fast, never hang
    bad = tmp_path / "bad.npz"
    np.savez(bad, **_broken(arrays_of(lds_file), case, tmp_path))
    session = tmp_path / "s.json"
    code = cli.main(["run", "--trajectories", str(bad), "--session", str(session), "--no-viewer"])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1, err
    assert str(bad) in err and CASES[case] in err, err
    assert not session.exists()


def test_not_an_npz_and_a_missing_file(tmp_path: Path) -> None:
    text = tmp_path / "runs.npz"
    text.write_text("features,names\n1,2\n")
    with pytest.raises(TrajectoriesError, match="not a readable .npz"):
        trajectories.load(text)
    with pytest.raises(TrajectoriesError, match="no such file"):
        trajectories.load(tmp_path / "none.npz")


def test_a_folder_of_ragged_trajectories(lds_file: Path, tmp_path: Path) -> None:
    base = arrays_of(lds_file)
    folder = tmp_path / "runs"
    folder.mkdir()
    lengths = (5, 9, 7)
    for k, t in enumerate(lengths):
        extra = {} if k else {key: base[key] for key in ("feature_names", "model", "fps")}
        np.savez(folder / f"run{k:02d}.npz", features=base["features"][k],
                 qpos=base["qpos"][k][:t], **extra)
    recorded = trajectories.load(folder)
    assert recorded.size == 3 and recorded.d == base["features"].shape[1]
    np.testing.assert_array_equal(recorded.raw_features, base["features"][:3])
    pool = recorded.pool()
    assert [recorded.scene.rollout(pool.controls[k]).T for k in range(3)] == list(lengths)
    before = recorded.sha256
    np.savez(folder / "run01.npz", features=base["features"][1] * 2, qpos=base["qpos"][1][:9])
    assert trajectories.load(folder).sha256 != before
    np.savez(folder / "run02.npz", features=base["features"][2],
             feature_names=base["feature_names"][::-1], qpos=base["qpos"][2][:7])
    with pytest.raises(TrajectoriesError, match="'feature_names' differs"):
        trajectories.load(folder)


def test_a_changed_file_is_refused_on_resume(lds_file: Path, tmp_path: Path, capsys) -> None:
    mine = tmp_path / "mine.npz"
    mine.write_bytes(lds_file.read_bytes())
    path = tmp_path / "s.json"
    session = LoopSession.create(recorded_config(mine), path)
    session.answer("A")
    session.close()
    LoopSession.open(path).close()  # unchanged: resumes
    changed = arrays_of(lds_file)
    changed["features"] = changed["features"] * 1.01
    np.savez(mine, **changed)
    saved = path.read_bytes()
    with pytest.raises(SessionError, match="changed since the session began"):
        LoopSession.open(path)
    assert cli.main(["run", "--session", str(path), "--no-viewer"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "changed since" in err
    assert path.read_bytes() == saved
    mine.unlink()
    with pytest.raises(SessionError, match=r"s\.json: its trajectories: .*mine\.npz: no such file"):
        LoopSession.open(path)


def test_the_status_line_says_why_there_is_no_3d_view(lds_file: Path, tmp_path: Path) -> None:
    import asyncio

    from easyq_tui.commands.run import make_viewer
    from easyq_tui.tui.app import make_app
    from tests.tui.helpers import settle, text_of

    plain = arrays_of(lds_file)
    for key in ("model", "qpos", "fps", "trace_bodies"):
        del plain[key]
    bare = tmp_path / "bare.npz"
    np.savez(bare, **plain)
    session = LoopSession.create(recorded_config(bare), tmp_path / "s.json")
    args = cli.build_parser().parse_args(["run", "--trajectories", str(bare)])
    assert make_viewer(args, session.scene) is None  # without --no-viewer

    async def status() -> str:
        app = make_app(session, viewer=None)
        async with app.run_test(size=(140, 30)) as pilot:
            await settle(pilot)
            return text_of(pilot, "#status")

    assert "no 3D view (bare.npz has no model)" in asyncio.run(status())
    session.close()


def test_the_viewer_shows_recorded_trajectories(lds_file: Path) -> None:
    from easyq_tui.viewer import Viewer

    recorded = trajectories.load(lds_file)
    pool, scene = recorded.pool(), recorded.scene
    a, b = scene.rollout(pool.controls[0]), scene.rollout(pool.controls[1])
    assert a.T == recorded.qpos[0].shape[0] and a.fps == recorded.fps
    assert not np.allclose(a.xpos, b.xpos)
    viewer = Viewer(scene, port=0)
    try:
        assert viewer.start().startswith("http://127.0.0.1:")
        viewer.show_pair(a, b, title="Question 1", weak=True,
                         features=(pool.features[0], pool.features[1]))
        assert viewer.last_switch_seconds is not None
    finally:
        viewer.stop()


def test_view_refuses_a_file_without_a_model(lds_file: Path, tmp_path: Path, capsys) -> None:
    plain = {k: v for k, v in arrays_of(lds_file).items()
             if k not in ("model", "qpos", "fps", "trace_bodies")}
    bare = tmp_path / "bare.npz"
    np.savez(bare, **plain)
    assert cli.main(["view", "--trajectories", str(bare), "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "has no model" in err


def test_simulate_over_recorded_trajectories(lds_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "sim"
    assert cli.main(["simulate", "--trajectories", str(lds_file), "--users", "1", "--queries", "3",
                     "--methods", "information", "--query-type", "weak", "--samples", "20",
                     "--workers", "0", "--out", str(out)]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert doc["meta"]["scenes"] == [str(lds_file)] and doc["meta"]["pool"] == LDS["size"]
    (run,) = doc["runs"]
    assert len(run["pair"]) == 3 and all(max(p) < LDS["size"] for p in run["pair"])
    assert cli.main(["simulate", "--trajectories", str(lds_file), "--experiment", "continuous",
                     "--out", str(out)]) == 2


def test_a_study_over_recorded_trajectories_skips_the_final_pair(lds_file: Path,
                                                                 tmp_path: Path) -> None:
    from easyq_tui.commands.study import open_or_create

    args = cli.build_parser().parse_args(
        ["study", "--trajectories", str(lds_file), "--participant", "p1", "--questions", "4",
         "--session", str(tmp_path / "st.json"), "--no-viewer"])
    session = open_or_create(args)
    try:
        assert session.config.trajectories == str(lds_file) and session.pool.size == LDS["size"]
        assert not study.final_is_tractable(session.scene)
        assert session.next_question() is not None
    finally:
        session.close()


def test_resuming_with_another_file_is_refused(lds_file: Path, tmp_path: Path, capsys,
                                               monkeypatch) -> None:
    monkeypatch.setattr("easyq_tui.tui.app.make_app", lambda *a, **k: 1 / 0)  # must not start
    path = tmp_path / "s.json"
    session = LoopSession.create(recorded_config(lds_file), path)
    session.answer("B")
    session.close()
    other = tmp_path / "other.npz"
    other.write_bytes(lds_file.read_bytes())
    assert cli.main(["run", "--session", str(path), "--trajectories", str(other)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert f"--trajectories {other} conflicts with the session's trajectories {lds_file}" in err
