"""The grid of runs: `RunSpec`, the experiments' conditions (`EXPERIMENTS`), `plan`, and the
random streams and simulated user of a run.

A run's random streams come from `np.random.SeedSequence` keyed by (seed, scene, user, ...), so
results do not depend on the worker count, the order of completion or the backend, and user k of
scene s has the same true w (and delta) under every method, query type and variant: comparisons
between conditions are paired.

To add an experiment: a member of `vocab.Experiment` and a row in `EXPERIMENTS` (its conditions);
then what it records (`results.series_names`) and compares (`analysis.PAIRS`).
"""

from __future__ import annotations

import functools
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from easyq_tui import learner
from easyq_tui import users as users_mod
from easyq_tui.vocab import (
    DEFAULT_DELTA_PRIOR_MAX,
    DEFAULT_POOL,
    DEFAULT_SAMPLES,
    CostKind,
    Delta,
    Experiment,
    Known,
    Learned,
    Method,
    QueryType,
)

if TYPE_CHECKING:
    from easyq_tui.pool import Pool
    from easyq_tui.scenes.base import Scene

CONTINUOUS_SCENES = ("lds", "driver", "tosser")
"""The scenes with a continuous control box the appendix's optimiser searches."""


class Variant(StrEnum):
    """The words of a run's variant (the pool-size experiment's "pool N" is `pool_variant(N)`;
    the stopping experiment's are `CostKind`s)."""

    NONE = ""
    USE = "use"
    """about-equal: an About Equal answer updates the posterior."""
    DISCARD = "discard"
    """about-equal: it is dropped (the question stays asked)."""
    KNOWN = "known"
    """unknown-delta: the learner knows the user's delta (`vocab.Known`)."""
    LEARN = "learn"
    """unknown-delta: the learner learns delta with w (`vocab.Learned`)."""


@dataclass(frozen=True)
class RunSpec:
    """One simulated run: small and picklable (the pool travels as its spec, not its arrays).

    Attributes:
        experiment: the experiment.
        scene: scene name.
        method: the acquisition method.
        query_type: strict, or weak (About Equal offered).
        user: the simulated user's index (its true w depends on seed, scene and user only).
        seed: the experiment's seed.
        queries: questions asked.
        pool_size: N, the pool's trajectory count (unused by "continuous").
        pool_seed: the pool's seed.
        variant: a `Variant`, a `CostKind` (stopping), `pool_variant(N)` (pool-size), or "".
        n_samples: M, posterior samples.
        delta_prior_max: upper end of the learned delta's uniform prior U[0, delta_prior_max].
    """

    experiment: Experiment
    scene: str
    method: Method
    query_type: QueryType
    user: int
    seed: int
    queries: int
    pool_size: int = DEFAULT_POOL
    pool_seed: int = 0
    variant: str = ""
    n_samples: int = DEFAULT_SAMPLES
    delta_prior_max: float = DEFAULT_DELTA_PRIOR_MAX

    def __post_init__(self) -> None:
        # the words may come spelled as strings (the Python API, tests)
        object.__setattr__(self, "experiment", Experiment(self.experiment))
        object.__setattr__(self, "method", Method(self.method))
        object.__setattr__(self, "query_type", QueryType(self.query_type))

    @property
    def key(self) -> tuple[str, str, str, str, int]:
        """(scene, method, query_type, variant, user): unique within a plan."""
        return (self.scene, self.method, self.query_type, self.variant, self.user)


@dataclass(frozen=True)
class Combo:
    """One condition of an experiment, run on every scene for every user.

    Attributes:
        method: the acquisition method.
        query_type: strict or weak.
        variant: see `RunSpec.variant`.
        pool_size: N of this condition; None: the plan's one pool size.
        users_per: runs per user index and scene, in units of the plan's user count (stopping
            tunes epsilon on n users and tests it on n more).
    """

    method: Method
    query_type: QueryType
    variant: str = ""
    pool_size: int | None = None
    users_per: int = 1


Conditions = Callable[[Sequence[Method], Sequence[QueryType], Sequence[int]], list[Combo]]
"""(methods, query types, pool sizes asked for) -> an experiment's conditions, in plan order."""


def pool_variant(size: int) -> str:
    """The variant name of the pool-size experiment's runs on a pool of `size`: "pool 1000"."""
    return f"pool {int(size)}"


def pool_of_variant(variant: str) -> int | None:
    """The pool size N of a pool-size variant ("pool 1000" -> 1000), else None."""
    head, _, tail = variant.partition(" ")
    return int(tail) if head == "pool" and tail.isdigit() else None


_IG, _STRICT, _WEAK = Method.INFORMATION, QueryType.STRICT, QueryType.WEAK

EXPERIMENTS: dict[Experiment, Conditions] = {
    # H1/H2: every method and query type
    Experiment.ALIGNMENT: lambda ms, qs, _: [Combo(m, q) for m in ms for q in qs],
    # H3: information gain; epsilon tuned on n users, tested on n more, for both costs
    Experiment.STOPPING: lambda _, qs, __: [Combo(_IG, q, k, users_per=2) for q in qs
                                            for k in (CostKind.INTERPRETABILITY, CostKind.CONSTANT)],
    # weak questions only: use or discard About Equal answers
    Experiment.ABOUT_EQUAL: lambda ms, _, __: [Combo(m, _WEAK, v) for m in ms if m != Method.RANDOM
                                               for v in (Variant.USE, Variant.DISCARD)],
    # information gain: strict, weak with the user's delta known, weak with delta learned
    Experiment.UNKNOWN_DELTA: lambda _, __, ___: [Combo(_IG, _STRICT), Combo(_IG, _WEAK, Variant.KNOWN),
                                                  Combo(_IG, _WEAK, Variant.LEARN)],
    # the appendix: the objectives optimised over the control box (random has nothing to optimise)
    Experiment.CONTINUOUS: lambda ms, qs, _: [Combo(m, q) for m in ms if m != Method.RANDOM
                                              for q in qs],
    # does a bigger pool learn faster? each size its own condition, the same users
    Experiment.POOL_SIZE: lambda ms, qs, sizes: [Combo(m, q, pool_variant(n), pool_size=n)
                                                 for m in ms for q in qs for n in sizes],
}
"""Each experiment's conditions; `plan` runs them on every scene for every user."""

SCENES_OF: dict[Experiment, tuple[str, ...]] = {Experiment.CONTINUOUS: CONTINUOUS_SCENES}
"""Experiments that run on some scenes only."""
POOL_LISTS = frozenset({Experiment.POOL_SIZE})
"""Experiments that take a list of pool sizes (the others take one)."""


def plan(experiment: str, scenes: Sequence[str], methods: Sequence[str],
         query_types: Sequence[str], n_users: int, queries: int, seed: int = 0,
         pool_size: int | Sequence[int] = DEFAULT_POOL, n_samples: int = DEFAULT_SAMPLES,
         delta_prior_max: float = DEFAULT_DELTA_PRIOR_MAX) -> list[RunSpec]:
    """Every run of an experiment, in a fixed order: scene, condition, user.

    Args:
        experiment: an `Experiment` (or its spelling).
        scenes: scene names.
        methods: the methods of "alignment", "about-equal", "continuous" and "pool-size" (the
            others use information gain, as in the paper).
        query_types: strict and/or weak ("about-equal" is weak only; "unknown-delta" uses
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

    Raises:
        ValueError: an unknown experiment, method or query type, or a list of pool sizes for an
            experiment that takes one.
    """
    exp = Experiment(experiment)
    if exp not in EXPERIMENTS:
        raise ValueError(f"no conditions for the {exp} experiment in simulate.spec.EXPERIMENTS")
    if not isinstance(pool_size, int) and exp not in POOL_LISTS:
        raise ValueError(f"{exp} takes one pool size, got {pool_size}")
    sizes = [pool_size] if isinstance(pool_size, int) else list(dict.fromkeys(pool_size))
    combos = EXPERIMENTS[exp]([Method(m) for m in methods], [QueryType(q) for q in query_types],
                              sizes)
    only = SCENES_OF.get(exp)
    return [RunSpec(experiment=exp, scene=s, method=c.method, query_type=c.query_type,
                    variant=c.variant, user=u, seed=seed, queries=queries,
                    pool_size=int(c.pool_size if c.pool_size is not None else sizes[0]),
                    pool_seed=seed, n_samples=n_samples, delta_prior_max=delta_prior_max)
            for s in scenes if only is None or s in only
            for c in combos for u in range(c.users_per * n_users)]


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
    if spec.experiment == Experiment.UNKNOWN_DELTA:
        return users_mod.make_user(d, rng, delta=(0.0, 2.0))
    return users_mod.make_user(d, rng, delta=1.0)


def learner_config(spec: RunSpec, user: users_mod.SimulatedUser) -> learner.LearnerConfig:
    """The learner of a run. Its delta: 0 for strict questions, 1 (the paper's), the user's
    true one, or learned; the stopping experiment's cost is c(Q) with epsilon = 0 (epsilon
    shifts every value equally)."""
    if spec.query_type == QueryType.STRICT:
        delta: Delta = Known(0.0)
    elif spec.experiment == Experiment.UNKNOWN_DELTA:
        delta = (Learned(spec.delta_prior_max) if spec.variant == Variant.LEARN
                 else Known(user.delta))
    else:
        delta = Known(1.0)
    kind = CostKind(spec.variant) if spec.experiment == Experiment.STOPPING else CostKind.CONSTANT
    return learner.LearnerConfig(method=spec.method, query_type=spec.query_type, delta=delta,
                                 cost=0.0, cost_kind=kind, n_samples=spec.n_samples)


@functools.lru_cache(maxsize=16)  # pool-size: 3 sizes x 4 scenes, cycled user by user
def cached_pool(scene: str, size: int, seed: int) -> Pool:
    """The pool, loaded once per process (from the disk cache after the first build); a
    recorded-trajectories path (`easyq simulate --trajectories`) reads that file."""
    from easyq_tui import trajectories
    from easyq_tui.pool import load_pool

    if trajectories.is_path(scene):
        return trajectories.load(scene).pool(seed)
    return load_pool(scene, size, seed)


@functools.lru_cache(maxsize=8)
def cached_scene(scene: str) -> Scene:
    """The scene object, loaded once per process."""
    from easyq_tui import scenes

    return scenes.load(scene)
