"""The ahead-of-time search kernels (`easyq_tui._aot`): built by the editable install, ranking as
the JIT's do (the same best pair), used only when current, and only until the JIT has loaded."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from easyq_tui import _aot, _kernels, acquisition
from easyq_tui.posterior import uniform_ball
from easyq_tui.stopping import Cost


def _inputs(weak: bool, per_sample: bool, seed: int) -> tuple:
    rng = np.random.default_rng(seed)
    f = rng.normal(size=(60, 4))
    w = uniform_ball(100, 4, rng) * 3
    delta = rng.uniform(0.2, 2.0, 100) if per_sample else np.full(100, 1.0)
    r, _ = acquisition._shifted_rewards(f, w, 1.0)
    ar, cst, c = acquisition.kernel_inputs(r, delta if weak else None, np.float32)
    return f, ar, cst, c


@pytest.mark.parametrize("weak,per_sample", [(False, False), (True, False), (True, True)])
@pytest.mark.parametrize("volume", [False, True])
@pytest.mark.parametrize("cost", [None, Cost(0.05), Cost(0.3, "interpretability")])
def test_aot_kernels_rank_as_the_jit(weak, per_sample, volume, cost) -> None:  # noqa: ANN001
    # The same source through the same LLVM, but not the same compile: float32 sums may differ
    # in their last bit (1.8e-7 seen), far inside the rank tolerance (3e-5) that best_pair
    # rescores in float64.
    kernels = _aot.search_kernels()
    assert kernels is not None, "pip install -e . builds easyq_tui/_kernels_aot*.so (hatch_build.py)"
    f, ar, cst, c = _inputs(weak, per_sample, seed=3)
    n = len(f)
    mode, eps, cost_vec = acquisition._cost_args(cost, f)
    ptr, idx = acquisition._excluded([(0, 1), (5, 9), (20, 59)], n)
    rows = np.arange(n, dtype=np.int64)
    out = {}
    for kind, fn in (("jit", getattr(_kernels, "weak_rows" if weak else "strict_rows")),
                     ("aot", kernels["weak_rows" if weak else "strict_rows"])):
        vals, js = np.full(n, -np.inf), np.full(n, -1, np.int64)
        none = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
        head = (ar, cst, c) if weak else (ar, c, 120)
        fn(*head, volume, mode, eps, f, cost_vec, ptr, idx, rows, np.inf, vals, js, *none)
        out[kind] = vals
    assert np.isfinite(out["jit"]).sum() == n - 1
    assert np.array_equal(np.isfinite(out["jit"]), np.isfinite(out["aot"]))
    finite = np.isfinite(out["jit"])
    assert np.abs(out["jit"][finite] - out["aot"][finite]).max() <= 1e-6


@pytest.mark.parametrize("delta", [0.0, 1.0, "per-sample"])
@pytest.mark.parametrize("method", ["information", "volume"])
def test_best_pair_is_the_same_with_either_kernel(monkeypatch, delta, method) -> None:  # noqa: ANN001
    kernels = _aot.search_kernels()
    assert kernels is not None
    for seed in range(4):
        rng = np.random.default_rng(seed)
        f = rng.normal(size=(80, 4))
        w = uniform_ball(100, 4, rng) * (1 + 2 * seed)
        dl = rng.uniform(0.2, 2.0, 100) if delta == "per-sample" else delta
        exclude = [(0, 1), (2, 3)]
        with monkeypatch.context() as m:
            m.setattr(acquisition, "row_kernel", lambda weak, ft: (
                (kernels["weak_rows" if weak else "strict_rows"], 1) if ft is np.float32
                else (getattr(_kernels, "weak_rows" if weak else "strict_rows"), None)))
            aot = acquisition.best_pair(f, w, dl, method, exclude, cost=Cost(0.01))
        jit = acquisition.best_pair(f, w, dl, method, exclude, cost=Cost(0.01))
        assert aot == jit


def test_a_stale_or_foreign_module_is_not_used(monkeypatch) -> None:  # noqa: ANN001
    assert _aot.search_kernels() is not None
    real = _aot.stamp()
    for changed in ({**real, "source_sha256": "0" * 64}, {**real, "cpu": "another-cpu"}):
        monkeypatch.setattr(_aot, "_loaded", {})
        monkeypatch.setattr(_aot, "stamp", lambda changed=changed: changed)
        assert _aot.search_kernels() is None
    monkeypatch.setattr(_aot, "stamp", lambda: real)
    monkeypatch.setattr(_aot, "_loaded", {})
    monkeypatch.setenv("EASYQ_NO_AOT", "1")
    assert _aot.search_kernels() is None
    monkeypatch.delenv("EASYQ_NO_AOT")
    monkeypatch.setattr(_aot, "_loaded", {})
    assert _aot.search_kernels() is not None
    assert json.loads(_aot.STAMP.read_text()) == real


def test_a_process_searches_with_the_aot_kernels_until_the_jit_has_loaded() -> None:
    # A new process: its first search must not wait for numba's JIT (1.8 s even cached, 6-9 s
    # compiling), and once the JIT kernel has loaded in the background the searches use it.
    script = """
import time, numpy as np
from easyq_tui import _kernels, acquisition as a
rng = np.random.default_rng(0)
f, w = rng.normal(size=(300, 4)), rng.normal(size=(100, 4)) * 0.4
first = a.best_pair(f, w, 1.0)
before = len(_kernels.weak_rows.overloads)
deadline = time.time() + 300
while True not in a._JIT_READY and time.time() < deadline:
    time.sleep(0.05)
fn, threads = a.row_kernel(True, np.float32)
print(before, len(_kernels.weak_rows.overloads), fn is _kernels.weak_rows, threads,
      first == a.best_pair(f, w, 1.0))
"""
    env = {k: v for k, v in os.environ.items() if k != "EASYQ_NO_AOT"}
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=400)
    assert out.stdout.split() == ["0", "1", "True", "None", "True"], out.stderr[-2000:]


def test_a_search_while_another_thread_imports_the_jit_kernels() -> None:
    # The app's sampler warm-up imports `_kernels` (numba: ~0.6 s) while a search may start; a
    # search must not touch the half-imported module (it once failed with AttributeError).
    script = """
import threading, time, numpy as np
from easyq_tui import posterior, acquisition as a
threading.Thread(target=posterior.warm_up, daemon=True).start()
time.sleep(0.05)
rng = np.random.default_rng(0)
print(a.best_pair(rng.normal(size=(50, 4)), rng.normal(size=(100, 4)) * 0.4, 1.0)[:2])
"""
    env = {k: v for k, v in os.environ.items() if k != "EASYQ_NO_AOT"}
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=400)
    assert out.returncode == 0 and out.stdout.startswith("("), out.stderr[-2000:]


def test_asking_whether_the_search_is_compiled_imports_no_numba() -> None:
    # The app asks at start, on a thread, while the first question is searched: with the
    # install's kernels it must not spend 0.6 s of the GIL importing numba.
    script = ("import sys; from easyq_tui import acquisition as a; "
              "print(a.search_compiled(True), 'numba' in sys.modules)")
    env = {k: v for k, v in os.environ.items() if k != "EASYQ_NO_AOT"}
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=120)
    assert out.stdout.split() == ["True", "False"], out.stderr[-2000:]
