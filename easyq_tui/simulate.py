"""Simulated-user experiments of the paper (Sec. 7.2 and the appendix), on local processes or Dask.

One *run* is one simulated user learning with one method and query type for `queries` questions.
A run is described by a small frozen `RunSpec` (names and integers only: the pool is loaded, once
per process, from its spec and the disk cache, never pickled), and `run_one(spec)` returns a
JSON-able dict. Every run's random streams come from `np.random.SeedSequence` keyed by
(seed, scene, user, ...) so that

- results do not depend on the worker count, the order of completion or the backend;
- the same user index has the same true w (and delta) under every method, query type and variant,
  so comparisons between methods are paired.

Experiments (`EXPERIMENTS`): "alignment" (H1/H2), "stopping" (H3), "about-equal", "unknown-delta",
"continuous" (appendix) and "pool-size" (does a bigger pool N learn faster? the same users, their
answer streams and their prior samples under every pool size; variant "pool N").
"""

from __future__ import annotations

import contextlib
import functools
import os
import signal
import zlib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from easyq_tui import learner
from easyq_tui import users as users_mod
from easyq_tui.atomic import write_atomic
from easyq_tui.vocab import CostKind, Delta, Known, Learned, Method, QueryType

EXPERIMENTS = ("alignment", "stopping", "about-equal", "unknown-delta", "continuous", "pool-size")
QUERY_TYPES = ("strict", "weak")
CONTINUOUS_SCENES = ("lds", "driver", "tosser")
# Optimiser budget per query of the continuous experiment. A Tosser rollout is a 1000-step MuJoCo
# simulation (~8 ms) and its contact dynamics make finite differences rough: fewer iterations.
CONTINUOUS_BUDGET = {"lds": dict(n_candidates=60, restarts=2, maxiter=15),
                     "driver": dict(n_candidates=60, restarts=2, maxiter=15),
                     "tosser": dict(n_candidates=40, restarts=1, maxiter=5)}
FORMAT = "easyq-simulate/1"
WINDOW = 0.02  # the paper's convergence window for epsilon tuning
# Set in every local worker process (and to be set on Dask workers): one process per core.
SINGLE_THREAD_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


@dataclass(frozen=True)
class RunSpec:
    """One simulated run: small and picklable (the pool travels as its spec, not its arrays).

    Attributes:
        experiment: one of `EXPERIMENTS`.
        scene: scene name.
        method: "information", "volume" or "random".
        query_type: "strict" or "weak" (About Equal offered).
        user: the simulated user's index (its true w depends on seed, scene and user only).
        seed: the experiment's seed.
        queries: questions asked.
        pool_size: N, the pool's trajectory count (unused by "continuous").
        pool_seed: the pool's seed.
        variant: about-equal "use"/"discard"; unknown-delta "known"/"learn" (weak) or "" (strict);
            stopping "interpretability"/"constant"; pool-size "pool N" (N = pool_size); otherwise "".
        n_samples: M, posterior samples.
        delta_prior_max: upper end of the learned delta's uniform prior U[0, delta_prior_max].
    """

    experiment: str
    scene: str
    method: str
    query_type: str
    user: int
    seed: int
    queries: int
    pool_size: int = 1000
    pool_seed: int = 0
    variant: str = ""
    n_samples: int = 100
    delta_prior_max: float = 3.0

    @property
    def key(self) -> tuple:
        return (self.scene, self.method, self.query_type, self.variant, self.user)


def _word(name: str) -> int:
    """A stable 32-bit integer for a name (Python's hash() is salted per process)."""
    return zlib.crc32(name.encode())


def stream(seed: int, *keys: str | int) -> np.random.Generator:
    """An independent generator for (seed, keys): identical in every process and on every backend.

    Args:
        seed: the experiment seed.
        *keys: names (hashed with crc32) and integers identifying the stream.

    Returns:
        A fresh generator.
    """
    words = tuple(k if isinstance(k, int) else _word(k) for k in keys)
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=words))


def make_user(spec: RunSpec, d: int) -> users_mod.SimulatedUser:
    """The simulated user of a run: depends only on (seed, scene, user) and the experiment's delta law.

    w is drawn first from the same stream in every experiment, so user k of scene s has the same
    true w everywhere; in the unknown-delta experiment delta ~ U[0, 2] is drawn after it.
    """
    rng = stream(spec.seed, "user", spec.scene, spec.user)
    if spec.experiment == "unknown-delta":
        return users_mod.make_user(d, rng, delta=(0.0, 2.0))
    return users_mod.make_user(d, rng, delta=1.0)


@functools.lru_cache(maxsize=16)  # pool-size: 3 sizes x 4 scenes, cycled user by user
def cached_pool(scene: str, size: int, seed: int):
    """The pool, loaded once per process (from the disk cache after the first build); a
    recorded-trajectories path (`easyq simulate --trajectories`) reads that file."""
    from easyq_tui import trajectories
    from easyq_tui.pool import load_pool

    if trajectories.is_path(scene):
        return trajectories.load(scene).pool(seed)
    return load_pool(scene, size, seed)


@functools.lru_cache(maxsize=8)
def cached_scene(scene: str):
    """The scene object, loaded once per process."""
    from easyq_tui import scenes

    return scenes.load(scene)


def _r(x: float) -> float:
    return round(float(x), 6)


def learner_config(spec: RunSpec, user: users_mod.SimulatedUser) -> learner.LearnerConfig:
    """The learner of a run. Its delta: 0 for strict questions, 1 (the paper's), the user's
    true one, or learned; the stopping experiment's cost is c(Q) with epsilon = 0 (epsilon
    shifts every value equally)."""
    if spec.query_type == "strict":
        delta: Delta = Known(0.0)
    elif spec.experiment == "unknown-delta":
        delta = Learned(spec.delta_prior_max) if spec.variant == "learn" else Known(user.delta)
    else:
        delta = Known(1.0)
    kind = CostKind(spec.variant) if spec.experiment == "stopping" else CostKind.CONSTANT
    return learner.LearnerConfig(method=Method(spec.method), query_type=QueryType(spec.query_type),
                                 delta=delta, cost=0.0, cost_kind=kind, n_samples=spec.n_samples)


def run_series(spec: RunSpec) -> tuple[str, ...]:
    """The names of the per-question lists in `spec`'s run record."""
    names = ("alignment", "wrong", "about_equal", "answer", "info_gain", "value", "pair")
    if spec.experiment == "pool-size":
        names += ("search_seconds", "seconds")
    if spec.experiment == "stopping":
        names += ("stop_value", "cost")
    if spec.experiment == "unknown-delta" and spec.query_type == "weak" and spec.variant == "learn":
        names += ("delta_mean",)
    return names


def run_problem(run: dict, spec: RunSpec) -> str | None:
    """Why `run` is not a complete record of `spec`'s run (as `run_one` makes it), or None."""
    number = (int, float)
    if not isinstance(run.get("prior_alignment"), number):
        return "no prior_alignment"
    if not isinstance(run.get("true_delta"), number):
        return "no true_delta"
    for name in run_series(spec):
        series = run.get(name)
        if not (isinstance(series, list) and len(series) == spec.queries):
            return f"{name} is not a list of {spec.queries}"
        if name != "pair" and not all(isinstance(x, number) and not isinstance(x, bool)
                                      for x in series):
            return f"{name} holds a non-number"
    return None


def run_one(spec: RunSpec) -> dict:
    """Simulate one run and return its record (JSON-able).

    Args:
        spec: the run.

    Returns:
        A dict with the run's identity, `true_w`, `true_delta`, `prior_alignment` and per-question
        lists `alignment`, `wrong`, `about_equal`, `answer`, `info_gain`, `value`, `pair`
        (pool indices, or the two control vectors for "continuous"), plus `stop_value` and
        `cost` (stopping), `delta_mean` (learned delta) or, for "pool-size", the wall seconds
        per question: `search_seconds` (choosing the pair) and `seconds` (the whole question:
        search, answer and posterior update).
    """
    import time

    from easyq_tui import acquisition, metrics

    if spec.experiment == "continuous":
        scene = cached_scene(spec.scene)
        features, d = None, scene.d
    else:
        pool = cached_pool(spec.scene, spec.pool_size, spec.pool_seed)
        features = pool.features
        d = features.shape[1]
    user = make_user(spec, d)
    # pool-size: every pool size gets the same prior samples and answer noise stream, so the
    # pool is the only difference between paired runs
    variant = "" if spec.experiment == "pool-size" else spec.variant
    rng = stream(spec.seed, "run", spec.experiment, spec.scene, spec.user, spec.method,
                 spec.query_type, variant)
    answer_rng = stream(spec.seed, "answers", spec.experiment, spec.scene, spec.user,
                        spec.method, spec.query_type, variant)
    timed = spec.experiment == "pool-size"
    weak = spec.query_type == "weak"
    config = learner_config(spec, user)
    samples = learner.prior(d, config, rng)
    stopping = spec.experiment == "stopping"

    history = learner.History.empty(d)
    asked: list[tuple[int, int]] = []
    rec: dict = {k: [] for k in run_series(spec)}
    prior_alignment = metrics.alignment(user.w, samples.w)
    if timed:
        # compile numba's kernels first (tens of seconds), so question 1's time is a question's
        _warm_up(features, samples, config)
    for _ in range(spec.queries):
        t0 = time.perf_counter()
        if features is None:
            ua, ub, value = continuous_query(cached_scene(spec.scene), samples.w,
                                             config.model_delta(samples), spec.method, rng,
                                             **CONTINUOUS_BUDGET.get(spec.scene, {}))
            fa, fb = cached_scene(spec.scene).features(np.stack([ua, ub]))
            psi = fa - fb
            rec["pair"].append([[_r(v) for v in ua], [_r(v) for v in ub]])
            gain = float(acquisition.information_gain(psi[None, :], samples.w,
                                                      config.model_delta(samples))[0])
        else:
            q = learner.choose(samples, features, config, asked, rng, stop_value=stopping)
            if timed:
                rec["search_seconds"].append(_r(time.perf_counter() - t0))
            asked.append((q.i, q.j))
            psi, gain = q.psi, q.info_gain
            # the stopping experiment's value is r* (epsilon = 0: IG - the cost's shape)
            value = q.stop_value if stopping else q.value
            rec["pair"].append([q.i, q.j])
            if stopping:
                rec["stop_value"].append(_r(q.stop_value))
                rec["cost"].append(_r(q.cost))
        ans = users_mod.answer(user, psi, weak, answer_rng)
        rec["answer"].append(ans)
        rec["wrong"].append(int(metrics.is_wrong(user.w, psi, ans)))
        rec["about_equal"].append(int(ans == users_mod.EQUAL))
        rec["info_gain"].append(_r(gain))
        rec["value"].append(_r(value))
        if not (spec.variant == "discard" and ans == users_mod.EQUAL):
            history = history.with_answer(psi, ans, weak)
        if len(history):
            samples = learner.update(history, config, rng)
        rec["alignment"].append(_r(metrics.alignment(user.w, samples.w)))
        if config.learns_delta:
            rec["delta_mean"].append(_r(np.mean(samples.delta)))
        if timed:
            rec["seconds"].append(_r(time.perf_counter() - t0))
    out = {k: v for k, v in asdict(spec).items() if k not in ("seed", "pool_seed")}
    out.update(true_w=[_r(v) for v in user.w], true_delta=_r(user.delta),
               prior_alignment=_r(prior_alignment))
    out.update(rec)
    return out


def _warm_up(features: np.ndarray, samples, config: learner.LearnerConfig) -> None:
    """One search on 4 trajectories and one posterior update, on a private generator."""
    rng = np.random.default_rng(0)
    learner.choose(samples, features[:4], config, (), rng, stop_value=False)
    psi = features[:1] - features[1:2]
    learner.update(learner.History.of(psi, [0], [config.weak], psi.shape[1]), config, rng)


# --- continuous query optimisation (appendix: no query-space discretisation) ----------------

def continuous_query(scene, samples_w: np.ndarray, delta, method: str, rng: np.random.Generator,
                     *, n_candidates: int = 60, restarts: int = 2, maxiter: int = 15
                     ) -> tuple[np.ndarray, np.ndarray, float]:
    """Optimise the two control vectors of a query over the scene's continuous control box.

    Starts from the best pair of a small fresh random set of trajectories and `restarts - 1`
    random pairs; each start is refined by L-BFGS-B with forward-difference gradients, all
    perturbed rollouts of one gradient evaluated in one batched `scene.features` call.

    Args:
        scene: the scene (`features`, `lower`, `upper`, `z`, `sample_controls`).
        samples_w: (M, d) posterior samples of w.
        delta: the learner's delta (scalar or (M,)).
        method: "information" or "volume" (the paper's appendix compares these two).
        rng: the random source of the starts.
        n_candidates: random trajectories whose best pair is the first start.
        restarts: number of starts.
        maxiter: L-BFGS-B iterations per start.

    Returns:
        (u_a (z,), u_b (z,), the objective value of the best query found).
    """
    from scipy.optimize import minimize

    from easyq_tui import acquisition

    score = acquisition.OBJECTIVES[method]
    lo, hi, z = np.asarray(scene.lower, float), np.asarray(scene.upper, float), scene.z
    h = 1e-4 * (hi - lo)

    def objective(psi: np.ndarray) -> np.ndarray:
        return np.asarray(score(psi, samples_w, delta), dtype=float)

    def fun_jac(x: np.ndarray) -> tuple[float, np.ndarray]:
        ua, ub = x[:z], x[z:]
        # step inward at the upper bound so every probe stays inside the box
        sa = np.where(ua + h > hi, -h, h)
        sb = np.where(ub + h > hi, -h, h)
        probes = np.concatenate([ua[None], ub[None], ua + np.diag(sa), ub + np.diag(sb)])
        f = scene.features(probes)
        fa, fb, fa_k, fb_k = f[0], f[1], f[2:2 + z], f[2 + z:]
        psi = np.concatenate([(fa - fb)[None], fa_k - fb, fa - fb_k])
        v = -objective(psi)
        grad = np.concatenate([(v[1:1 + z] - v[0]) / sa, (v[1 + z:] - v[0]) / sb])
        return float(v[0]), grad

    cand = scene.sample_controls(n_candidates, rng)
    feats = scene.features(cand)
    i, j, _ = acquisition.best_pair(feats, samples_w, delta, method=method, rng=rng)
    starts = [np.concatenate([cand[i], cand[j]])]
    starts += [np.concatenate(scene.sample_controls(2, rng)) for _ in range(restarts - 1)]
    bounds = list(zip(np.tile(lo, 2), np.tile(hi, 2), strict=True))
    best_x, best_v = starts[0], -np.inf
    for x0 in starts:
        res = minimize(fun_jac, x0, jac=True, method="L-BFGS-B", bounds=bounds,
                       options={"maxiter": maxiter, "maxfun": 2 * maxiter})
        x = np.clip(res.x, np.tile(lo, 2), np.tile(hi, 2))
        v = float(objective(scene.features(x[:z][None]) - scene.features(x[z:][None]))[0])
        if v > best_v:
            best_x, best_v = x, v
    return best_x[:z], best_x[z:], best_v


# --- the grid of runs --------------------------------------------------------------------

def plan(experiment: str, scenes: Sequence[str], methods: Sequence[str],
         query_types: Sequence[str], n_users: int, queries: int, seed: int = 0,
         pool_size: int | Sequence[int] = 1000, n_samples: int = 100,
         delta_prior_max: float = 3.0) -> list[RunSpec]:
    """Every run of an experiment, in a fixed order.

    Args:
        experiment: one of `EXPERIMENTS`.
        scenes: scene names.
        methods: objectives for "alignment", "about-equal", "continuous" and "pool-size" (the
            others use information gain, as in the paper).
        query_types: "strict" and/or "weak" ("about-equal" is weak only; "unknown-delta" uses
            strict, weak with known delta and weak with learned delta).
        n_users: users per condition ("stopping": this many to tune epsilon plus as many to test).
        queries: questions per run.
        seed: the experiment seed (also the pool's seed).
        pool_size: N; for "pool-size" the sizes to compare (an int is one size), each run of
            user k with the same true w, prior samples and answer stream whatever its pool.
        n_samples: M.
        delta_prior_max: the learned delta's prior is U[0, delta_prior_max] ("unknown-delta").

    Returns:
        The runs.
    """
    if experiment not in EXPERIMENTS:
        raise ValueError(experiment)
    if experiment == "pool-size":
        sizes = [pool_size] if isinstance(pool_size, int) else list(dict.fromkeys(pool_size))
        return [RunSpec(experiment=experiment, scene=s, method=m, query_type=q,
                        variant=pool_variant(n), user=u, seed=seed, queries=queries,
                        pool_size=int(n), pool_seed=seed, n_samples=n_samples,
                        delta_prior_max=delta_prior_max)
                for s in scenes for m in methods for q in query_types for n in sizes
                for u in range(n_users)]
    if not isinstance(pool_size, int):
        raise ValueError(f"{experiment} takes one pool size, got {pool_size}")
    base = dict(experiment=experiment, seed=seed, queries=queries, pool_size=pool_size,
                pool_seed=seed, n_samples=n_samples, delta_prior_max=delta_prior_max)
    combos: list[tuple[str, str, str, int]] = []  # (method, query_type, variant, n_users)
    if experiment == "alignment":
        combos = [(m, q, "", n_users) for m in methods for q in query_types]
    elif experiment == "continuous":
        combos = [(m, q, "", n_users) for m in methods if m != "random" for q in query_types]
        scenes = [s for s in scenes if s in CONTINUOUS_SCENES]
    elif experiment == "about-equal":
        combos = [(m, "weak", v, n_users) for m in methods if m != "random"
                  for v in ("use", "discard")]
    elif experiment == "unknown-delta":
        combos = [("information", "strict", "", n_users), ("information", "weak", "known", n_users),
                  ("information", "weak", "learn", n_users)]
    elif experiment == "stopping":
        combos = [("information", q, k, 2 * n_users) for q in query_types
                  for k in ("interpretability", "constant")]
    return [RunSpec(scene=s, method=m, query_type=q, variant=v, user=u, **base)
            for s in scenes for (m, q, v, n) in combos for u in range(n)]


def pool_variant(size: int) -> str:
    """The variant name of the pool-size experiment's runs on a pool of `size`: "pool 1000"."""
    return f"pool {int(size)}"


def pool_of_variant(variant: str) -> int | None:
    """The pool size N of a pool-size variant ("pool 1000" -> 1000), else None."""
    head, _, tail = variant.partition(" ")
    return int(tail) if head == "pool" and tail.isdigit() else None


def _init_worker() -> None:
    # Ctrl-C goes to the whole process group; only the parent decides what to keep.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_one_single_threaded(spec: RunSpec) -> dict:
    """`run_one` with numba's kernels on the calling thread only (a Dask task: one per core)."""
    import numba

    numba.set_num_threads(1)  # per thread, so it holds however the worker was started
    return run_one(spec)


def worker_threads() -> int:
    """The number of threads numba's parallel kernels use in this process."""
    import numba

    return int(numba.get_num_threads())


@dataclass
class Outcome:
    """What a batch of runs produced.

    Attributes:
        runs: finished run records, in plan order.
        interrupted: True when Ctrl-C stopped the batch early.
        failed: one-line errors of runs that raised.
    """

    runs: list[dict]
    interrupted: bool = False
    failed: list[str] = field(default_factory=list)


def run_key(run: dict) -> tuple:
    """The `RunSpec.key` of a run record."""
    return (run["scene"], run["method"], run["query_type"], run["variant"], run["user"])


def in_plan_order(specs: Sequence[RunSpec], done: dict[tuple, dict]) -> list[dict]:
    """The run records of `done` (by key) that `specs` plans, in the plan's order."""
    return [done[s.key] for s in specs if s.key in done]


def execute(specs: Sequence[RunSpec], *, workers: int | None = None, scheduler: str | None = None,
            progress: Callable[[int, int], None] | None = None,
            checkpoint: Callable[[list[dict]], None] | None = None,
            checkpoint_seconds: float = 300.0) -> Outcome:
    """Run every spec on local processes (default) or a Dask cluster; Ctrl-C keeps finished runs.

    Work is handed out user by user (all conditions of user 0, then user 1, ...), so a batch cut
    short has about the same users in every condition.

    Args:
        specs: the runs.
        workers: local worker processes (default: the number of cores); 0 runs in this process.
        scheduler: a Dask scheduler address (tcp://host:port) or a `distributed.Client`-compatible
            object (e.g. a LocalCluster); overrides `workers`.
        progress: called with (finished, total) after each run.
        checkpoint: called with the finished runs (plan order) every `checkpoint_seconds`.
        checkpoint_seconds: the checkpoint interval.

    Returns:
        The outcome, with runs in the order of `specs`.
    """
    import time

    done: dict[tuple, dict] = {}
    failed: list[str] = []
    total = len(specs)
    last = [time.monotonic()]
    order = sorted(specs, key=lambda s: (s.user, s.scene, s.method, s.query_type, s.variant))

    def finish(result: dict) -> None:
        done[run_key(result)] = result
        if progress:
            progress(len(done) + len(failed), total)
        if checkpoint and time.monotonic() - last[0] > checkpoint_seconds:
            last[0] = time.monotonic()
            checkpoint(in_plan_order(specs, done))

    try:
        if scheduler is not None:
            _execute_dask(order, scheduler, finish, failed)
        elif workers == 0 or total <= 1:
            for s in order:
                finish(run_one(s))
        else:
            _execute_local(order, workers or os.cpu_count() or 1, finish, failed)
    except KeyboardInterrupt:
        return Outcome(in_plan_order(specs, done), interrupted=True, failed=failed)
    return Outcome(in_plan_order(specs, done), failed=failed)


@contextlib.contextmanager
def local_pool(workers: int):
    """A spawn-context process pool whose workers run one thread each and ignore Ctrl-C."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    # One thread per worker process: numba's and OpenBLAS's own threads would oversubscribe
    # the cores the processes share (measured: each worker ran 2 OpenMP threads that spun at
    # every barrier). The variables must stay set until the last process has been spawned, and
    # ProcessPoolExecutor spawns them lazily, on submit.
    saved = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}
    os.environ.update(SINGLE_THREAD_ENV)
    try:
        ex = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                 initializer=_init_worker)
        try:
            yield ex
        except BaseException:
            procs = list((getattr(ex, "_processes", None) or {}).values())
            ex.shutdown(wait=False, cancel_futures=True)
            for p in procs:  # the runs in flight are lost; the finished ones are kept
                p.terminate()
            raise
        ex.shutdown(wait=True)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _execute_local(specs: Sequence[RunSpec], workers: int, finish, failed: list[str]) -> None:
    from concurrent.futures import FIRST_COMPLETED, wait

    with local_pool(workers) as ex:
        # bounded in-flight work keeps Ctrl-C responsive and memory flat
        pending = set()
        it = iter(specs)
        for s in it:
            pending.add(ex.submit(run_one, s))
            if len(pending) >= 4 * workers:
                break
        while pending:
            ready, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in ready:
                _collect(fut, finish, failed)
                nxt = next(it, None)
                if nxt is not None:
                    pending.add(ex.submit(run_one, nxt))


def _collect(fut, finish, failed: list[str]) -> None:
    try:
        result = fut.result()
    except Exception as exc:  # a failed run is reported, the others are kept
        failed.append(f"{type(exc).__name__}: {exc}")
        return
    finish(result)


def _execute_dask(specs: Sequence[RunSpec], scheduler, finish, failed: list[str]) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError as exc:  # optional extra
        from easyq_tui.errors import EasyqError

        raise EasyqError("--scheduler needs the 'distributed' package (pip install easyq[dask])") from exc
    client = Client(scheduler)
    try:
        futures = client.map(run_one_single_threaded, list(specs), pure=False)
        try:
            for fut in as_completed(futures):
                _collect(fut, finish, failed)
        except KeyboardInterrupt:
            client.cancel(futures)
            raise
    finally:
        client.close()


# --- analysis ----------------------------------------------------------------------------

def converged_index(m: np.ndarray, window: float = WINDOW) -> int:
    """The smallest i >= 2 with m[i], m[i-1], m[i-2] inside one window [x, x + window].

    Args:
        m: (n + 1,) alignment after 0, 1, ..., n answers.
        window: the window width (paper: 0.02).

    Returns:
        i, or n when the sequence never settles.
    """
    m = np.asarray(m, float)
    for i in range(2, len(m)):
        trio = m[i - 2:i + 1]
        if trio.max() - trio.min() <= window + 1e-9:  # inclusive, robust to rounding
            return i
    return len(m) - 1


def tune_epsilon(alignments: np.ndarray, stop_values: np.ndarray, window: float = WINDOW
                 ) -> tuple[float, np.ndarray, np.ndarray]:
    """The paper's epsilon tuning (Sec. 7.2 H3): average over users of the epsilon that zeroes the
    stopping objective at the query where alignment has settled.

    For user u, i_u is `converged_index(alignments[u])`; the stopping objective at query k is
    `stop_values[u, k - 1] - epsilon` (its value with epsilon = 0, minus epsilon), so the epsilon
    that makes it zero at query i_u is `stop_values[u, i_u - 1]`.

    Args:
        alignments: (U, n + 1) alignment after 0..n answers.
        stop_values: (U, n) max_Q [IG(Q) - c(Q)] with epsilon = 0, when choosing query 1..n.
        window: the convergence window.

    Returns:
        (epsilon, (U,) per-user epsilons, (U,) per-user i).
    """
    idx = np.array([converged_index(m, window) for m in alignments])
    eps = np.asarray(stop_values, float)[np.arange(len(idx)), idx - 1]
    return float(eps.mean()), eps, idx


def stopping_outcome(stop_values: np.ndarray, info_gains: np.ndarray, costs: np.ndarray,
                     epsilon: float) -> dict:
    """Test the Theorem 3 stop rule with a tuned epsilon against the best point in hindsight.

    Args:
        stop_values: (U, n) objective with epsilon = 0 when choosing query 1..n.
        info_gains: (U, n) information gain of the asked query.
        costs: (U, n) c(Q_t) with epsilon = 0 (the interpretability term; 0 for a constant cost).
        epsilon: the tuned epsilon.

    Returns:
        Per-user `asked` (queries asked before the rule stops; n if it never does), `best`
        (argmax_n of the cumulative reward, 0..n), `reward` (U, n + 1) cumulative reward curves
        starting at 0, and the rewards at the stop and at the best point.
    """
    from easyq_tui.stopping import cumulative_reward, should_stop

    sv = np.asarray(stop_values, float)
    U, n = sv.shape
    asked = np.full(U, n)
    for u in range(U):
        for k in range(n):
            if should_stop(sv[u, k] - epsilon):
                asked[u] = k
                break
    reward = np.zeros((U, n + 1))
    for u in range(U):
        reward[u, 1:] = cumulative_reward(np.asarray(info_gains[u], float),
                                          np.asarray(costs[u], float) + epsilon)
    best = reward.argmax(axis=1)
    return dict(asked=asked, best=best, reward=reward,
                reward_at_stop=reward[np.arange(U), asked], reward_best=reward[np.arange(U), best])


def mean_ci(x: np.ndarray, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Mean and the half-width of its 95% t confidence interval."""
    from scipy import stats

    x = np.asarray(x, float)
    n = x.shape[axis]
    if n < 2:
        return x.mean(axis=axis), np.zeros_like(x.mean(axis=axis))
    se = x.std(axis=axis, ddof=1) / np.sqrt(n)
    return x.mean(axis=axis), se * stats.t.ppf(0.975, n - 1)


def group(runs: Iterable[dict]) -> dict[tuple, list[dict]]:
    """Runs by condition (scene, method, query_type, variant), each list sorted by user."""
    out: dict[tuple, list[dict]] = {}
    for r in runs:
        out.setdefault((r["scene"], r["method"], r["query_type"], r["variant"]), []).append(r)
    for v in out.values():
        v.sort(key=lambda r: r["user"])
    return out


def condition_label(key: tuple) -> str:
    """A short name for a condition: "information weak", "volume weak discard"..."""
    _, method, qt, variant = key
    return " ".join(p for p in (method, qt, variant) if p)


def summary_table(runs: Sequence[dict]) -> str:
    """Markdown: final alignment (mean, 95% CI), mean wrong and About-Equal counts per condition."""
    lines = ["| scene | condition | users | final alignment (95% CI) | wrong answers | About Equal |",
             "|---|---|---:|---|---:|---:|"]
    for key, rs in group(runs).items():
        final = np.array([r["alignment"][-1] for r in rs])
        m, h = mean_ci(final)
        wrong = np.mean([sum(r["wrong"]) for r in rs])
        eq = np.mean([sum(r["about_equal"]) for r in rs])
        lines.append(f"| {key[0]} | {condition_label(key)} | {len(rs)} | "
                     f"{m:.3f} [{m - h:.3f}, {m + h:.3f}] | {wrong:.2f} | {eq:.2f} |")
    return "\n".join(lines) + "\n"


def paired_difference(a: Sequence[dict], b: Sequence[dict], metric: Callable[[dict], float]
                      ) -> tuple[float, float, int]:
    """Mean and 95% CI half-width of metric(a) - metric(b) over users present in both."""
    bu = {r["user"]: r for r in b}
    diffs = np.array([metric(r) - metric(bu[r["user"]]) for r in a if r["user"] in bu])
    if len(diffs) == 0:
        return float("nan"), float("nan"), 0
    m, h = mean_ci(diffs)
    return float(m), float(h), len(diffs)


# --- comparisons and outputs -------------------------------------------------------------

METRICS: dict[str, Callable[[dict], float]] = {
    "final_alignment": lambda r: r["alignment"][-1],
    "mean_alignment": lambda r: float(np.mean(r["alignment"])),
    "wrong": lambda r: float(sum(r["wrong"])),
    "wrong_first10": lambda r: float(sum(r["wrong"][:10])),
    "about_equal": lambda r: float(sum(r["about_equal"])),
}


# pool-size: the mean information gain (bits, Eq. 4, under the posterior it was asked from) of
# the questions asked, per user: a bigger pool offers better questions; does it learn faster?
POOL_SIZE_METRICS: dict[str, Callable[[dict], float]] = {
    "info_gain": lambda r: float(np.mean(r["info_gain"])),
}


def _pairs(experiment: str, keys: Sequence[tuple]) -> list[tuple[tuple, tuple]]:
    """The condition pairs (a, b) whose paired difference a - b answers a claim of the paper."""
    ks = set(keys)
    out = []
    for k in keys:
        scene, method, qt, variant = k
        cand: list[tuple] = []
        if experiment in ("alignment", "continuous"):
            if method == "information":
                cand += [(scene, "volume", qt, variant), (scene, "random", qt, variant)]
            if qt == "weak":
                cand.append((scene, method, "strict", variant))
        elif experiment == "about-equal":
            if variant == "use":
                cand.append((scene, method, qt, "discard"))
            if method == "information":
                cand.append((scene, "volume", qt, variant))
        elif experiment == "unknown-delta":
            if variant == "known":
                cand.append((scene, method, "weak", "learn"))
            if variant == "learn":
                cand.append((scene, method, "strict", ""))
        elif experiment == "pool-size":
            # each pool size against the next smaller one: 1000 - 250, 4000 - 1000
            n = pool_of_variant(variant)
            smaller = [pool_of_variant(o[3]) for o in ks if o[:3] == k[:3]]
            smaller = [m for m in smaller if m is not None and n is not None and m < n]
            if smaller:
                cand.append((scene, method, qt, pool_variant(max(smaller))))
        out += [(k, c) for c in cand if c in ks]
    return out


def analyse(runs: Sequence[dict], experiment: str, n_train: int | None = None) -> dict:
    """A small JSON-able summary: per-condition curves and counts, paired comparisons, stopping.

    Args:
        runs: run records.
        experiment: the experiment they belong to.
        n_train: stopping only: users with index < n_train tune epsilon, the others test it.

    Returns:
        {"conditions": [...], "comparisons": [...], "stopping": [...]}.
    """
    groups = group(runs)
    conditions = []
    for key, rs in groups.items():
        m = np.array([[r["prior_alignment"], *r["alignment"]] for r in rs])
        row = dict(scene=key[0], method=key[1], query_type=key[2], variant=key[3], users=len(rs),
                   alignment_mean=[_r(v) for v in m.mean(axis=0)],
                   alignment_se=[_r(v) for v in (m.std(axis=0, ddof=1) / np.sqrt(len(m))
                                                 if len(m) > 1 else np.zeros(m.shape[1]))],
                   wrong_ratio=[_r(v) for v in np.mean([r["wrong"] for r in rs], axis=0)])
        for name, f in METRICS.items():
            mean, half = mean_ci(np.array([f(r) for r in rs]))
            row[name] = [_r(mean), _r(half)]
        if "delta_mean" in rs[0]:
            err = np.array([r["delta_mean"][-1] - r["true_delta"] for r in rs])
            row["delta_error_final"] = [_r(v) for v in mean_ci(err)]
        if "seconds" in rs[0]:
            # wall seconds per question over every question of every user (noisy on a shared
            # machine: the median is the robust figure)
            search = np.concatenate([r["search_seconds"] for r in rs])
            total = np.concatenate([r["seconds"] for r in rs])
            row.update(pool_size=rs[0]["pool_size"],
                       search_seconds_median=_r(np.median(search)),
                       search_seconds_mean=_r(search.mean()),
                       seconds_median=_r(np.median(total)), seconds_mean=_r(total.mean()),
                       info_gain=[_r(v) for v in mean_ci(np.array([POOL_SIZE_METRICS["info_gain"](r)
                                                                   for r in rs]))])
        conditions.append(row)
    comparisons = []
    for a, b in _pairs(experiment, list(groups)):
        item = dict(scene=a[0], a=condition_label(a), b=condition_label(b))
        for name in ("final_alignment", "mean_alignment", "wrong", "wrong_first10"):
            mean, half, n = paired_difference(groups[a], groups[b], METRICS[name])
            item[name] = [_r(mean), _r(half)]
        if experiment == "pool-size":
            mean, half, _ = paired_difference(groups[a], groups[b], POOL_SIZE_METRICS["info_gain"])
            item["info_gain"] = [_r(mean), _r(half)]
        item["users"] = n
        comparisons.append(item)
    out = dict(conditions=conditions, comparisons=comparisons)
    if experiment == "stopping":
        out["stopping"] = [s for s in (_stopping_summary(k, rs, n_train) for k, rs in groups.items())
                           if s is not None]
    return out


def _stopping_summary(key: tuple, rs: Sequence[dict], n_train: int | None) -> dict | None:
    n_train = n_train if n_train is not None else len(rs) // 2
    train = [r for r in rs if r["user"] < n_train]
    test = [r for r in rs if r["user"] >= n_train]
    if not train or not test:
        return None
    m = np.array([[r["prior_alignment"], *r["alignment"]] for r in train])
    eps, per_user, idx = tune_epsilon(m, np.array([r["stop_value"] for r in train]))
    res = stopping_outcome(np.array([r["stop_value"] for r in test]),
                           np.array([r["info_gain"] for r in test]),
                           np.array([r["cost"] for r in test]), eps)
    gap = res["asked"] - res["best"]
    # a check that is not implied by Theorem 3: where each test user's alignment actually settles
    settled = np.array([converged_index([r["prior_alignment"], *r["alignment"]]) for r in test])
    regret = res["reward_best"] - res["reward_at_stop"]
    span = res["reward_best"] - np.minimum(res["reward"].min(axis=1), 0.0)
    return dict(scene=key[0], query_type=key[2], cost=key[3], epsilon=_r(eps),
                epsilon_users_sd=_r(per_user.std()), converged_query_mean=_r(idx.mean()),
                train_users=len(train), test_users=len(test),
                asked=[_r(v) for v in mean_ci(res["asked"])],
                best=[_r(v) for v in mean_ci(res["best"])],
                asked_minus_best=[_r(v) for v in mean_ci(gap)],
                abs_gap_mean=_r(np.abs(gap).mean()),
                test_settled=[_r(v) for v in mean_ci(settled)],
                asked_minus_settled=[_r(v) for v in mean_ci(res["asked"] - settled)],
                alignment_at_stop=[_r(v) for v in mean_ci(np.array(
                    [([r["prior_alignment"], *r["alignment"]])[k] for r, k in zip(test, res["asked"],
                                                                              strict=True)]))],
                alignment_final=[_r(v) for v in mean_ci(np.array([r["alignment"][-1] for r in test]))],
                within_2=_r(np.mean(np.abs(gap) <= 2)),
                regret=[_r(v) for v in mean_ci(regret)],
                reward_at_stop=[_r(v) for v in mean_ci(res["reward_at_stop"])],
                reward_best=[_r(v) for v in mean_ci(res["reward_best"])],
                regret_fraction=_r(np.mean(regret / np.maximum(span, 1e-12))),
                reward_mean_curve=[_r(v) for v in res["reward"].mean(axis=0)],
                asked_hist=np.bincount(res["asked"], minlength=len(rs[0]["alignment"]) + 1).tolist(),
                best_hist=np.bincount(res["best"], minlength=len(rs[0]["alignment"]) + 1).tolist(),
                _outcome=res)


def _pools_text(pool) -> str:
    """A pool setting as the command line spells it: 1000, or 250,1000,4000."""
    return ",".join(str(n) for n in pool) if isinstance(pool, list | tuple) else str(pool)


def _fmt(pair: Sequence[float], digits: int = 3, users: int | None = None, sign: str = "+") -> str:
    m, h = pair
    if users is not None and users < 2:  # one user has no confidence interval (not ± 0)
        return f"{m:{sign}.{digits}f} (1 user, no CI)"
    return f"{m:{sign}.{digits}f} ± {h:.{digits}f}"


def report_markdown(meta: dict, analysis: dict) -> str:
    """The markdown tables of one experiment (the figures sit next to it)."""
    lines = [f"# easyq simulate: {meta['experiment']}", "",
             f"{meta['finished_runs']}/{meta['planned_runs']} runs, {meta['users']} users, "
             f"{meta['queries']} questions, pool {_pools_text(meta['pool'])}, M = {meta['samples']}, "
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


def write_outputs(runs: Sequence[dict], meta: dict, out_dir, json_path=None, *,
                  figures: bool = True) -> list:
    """Write the results JSON (runs, meta, analysis), the figures and the markdown table.

    Args:
        runs: run records.
        meta: the command's settings and timing.
        out_dir: the output folder.
        json_path: an extra copy of the JSON (gzip when it ends with .gz).
        figures: False skips the PNGs (used after Ctrl-C, to save fast).

    Returns:
        The paths written, the JSON first.
    """
    import gzip
    import json
    from pathlib import Path

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    experiment = meta["experiment"]
    analysis = analyse(runs, experiment, n_train=meta.get("users")) if runs else dict(
        conditions=[], comparisons=[])
    outcomes = {}
    for s in analysis.get("stopping", []):
        outcomes[(s["scene"], f"{s['query_type']} {s['cost']}")] = s.pop("_outcome")
    doc = dict(format=FORMAT, meta=meta, analysis=analysis, runs=list(runs))
    text = json.dumps(doc, separators=(",", ":"))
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
    if figures and runs:
        from easyq_tui import figures as fig

        if experiment == "pool-size":
            paths.append(fig.pool_size_figure(runs, out / "pool-size.png"))
        elif experiment == "stopping":
            paths.append(fig.stopping_figure(outcomes, out / "stopping.png"))
            paths.append(fig.alignment_figure(runs, out / "alignment.png", title="stopping runs"))
        else:
            paths.append(fig.alignment_figure(runs, out / "alignment.png",
                                              by_variant=experiment == "unknown-delta"))
            paths.append(fig.wrong_figure(runs, out / "wrong.png"))
    return paths


def _write(path, text: str):
    write_atomic(path, text.encode("utf-8"))
    return path
