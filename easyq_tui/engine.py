"""The session object: the one place that owns the question loop's state.

`LoopSession` ties the pool, the posterior(s), the acquisition and the stopping rule to the
session file. The Textual app, the browser buttons (through the app) and the user study only
call it; it imports neither Textual nor viser. Every answer is saved atomically before
`answer()` returns, and the whole state (posterior samples and the random generator) is
rebuilt from the file on resume, so a resumed session asks exactly the question it would have
asked.

One learner (a posterior) per method: `easyq run` has one; the study has two, each learning
only from the questions it chose (`SessionConfig.schedule` says which learner asks question k).

Over 400 lines because creating, opening, answering, undoing and closing a session share one
lock, one file and one record; the schema, the file I/O and the config are in `session/`.
"""

from __future__ import annotations

import os
import threading
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import msgspec
import numpy as np

from easyq_tui import learner
from easyq_tui import session as store
from easyq_tui.errors import EasyqError, SessionError
from easyq_tui.learner import LearnerConfig
from easyq_tui.posterior import Samples
from easyq_tui.session import (
    Finished,
    PoolInfo,
    Posterior,
    QueryRecord,
    RngState,
    SessionConfig,
    SessionRecord,
    batching,
)
from easyq_tui.session.records import LETTERS, SKIPPED_ITEMS, Given, ProbWord
from easyq_tui.vocab import Answer, Method, answers_of

if TYPE_CHECKING:  # pragma: no cover - types only
    from easyq_tui.pool import Pool
    from easyq_tui.scenes.base import Scene

Progress = Callable[[int, int], None]

__all__ = ["Belief", "LoopSession", "Question", "SessionConfig"]


@dataclass(frozen=True)
class Question:
    """The question on screen, with what the robot expects of it.

    A pair (A, B), or (K > 2) options A, B, C (, D): then `i`, `j` are A and B and `more` the
    rest, and the person picks the best (or, `ranking`, orders them all).
    """

    number: int
    learner: Method
    method: Method
    i: int
    """Pool index of option A."""
    j: int
    """Pool index of option B."""
    features_a: np.ndarray
    """(d,) normalised features of A."""
    features_b: np.ndarray
    weak: bool
    info_gain: float
    """Expected information of the answer, bits."""
    value: float
    """The method's own objective."""
    probs: dict[ProbWord, float]
    """Predicted chance of each answer, by its word (K > 2: of each option being the best, by
    its letter)."""
    cost: float
    stop_value: float
    """r* = max_Q [IG(Q) - c(Q)] (Theorem 3)."""
    worth_asking: bool
    """r* >= 0: the best question is still worth its cost."""
    batch: batching.Place | None = None
    """Its place in its batch (`use_batches`); None when asked on its own."""
    more: tuple[int, ...] = ()
    """Pool indices of options C (and D) when K > 2."""
    more_features: tuple[np.ndarray, ...] = field(default=())
    """(d,) normalised features of each of `more`."""
    ranking: bool = False
    """K > 2: the person orders all the options."""

    @property
    def answers(self) -> tuple[Answer, ...]:
        return answers_of(self.weak)

    @property
    def options(self) -> tuple[int, ...]:
        """(K,) pool indices of the options A, B, C, D."""
        return (self.i, self.j, *self.more)

    @property
    def choices(self) -> int:
        """K, the number of options."""
        return 2 + len(self.more)

    @property
    def letters(self) -> tuple[str, ...]:
        """The options' names on screen: A, B (, C, D)."""
        return LETTERS[: self.choices]

    @property
    def option_features(self) -> np.ndarray:
        """(K, d) normalised features of the options."""
        return np.vstack([self.features_a, self.features_b, *self.more_features])


@dataclass(frozen=True)
class Belief:
    """What the robot believes about the person's weights."""

    mean: np.ndarray
    """(d,) posterior mean of the normalised weights w/|w|. Its length is near 0 when the robot
    knows nothing (the prior) and grows toward 1 as it becomes sure of the direction."""
    std: np.ndarray
    """(d,) posterior spread of each unit weight."""
    delta_mean: float | None
    delta_std: float | None
    n_answers: int


class _Stale(Exception):
    """The question a lookahead branch was computed for is no longer open."""


@dataclass(frozen=True)
class _Branch:
    """What one answer to the open question leads to, computed ahead (`LoopSession.lookahead`)."""

    samples: Samples
    rng: RngState
    """The generator after the update (the answer's record holds it)."""
    next: Question | None
    """The question after it (None: the session's last question, or the pool asked out)."""
    rng_next: dict[str, Any]
    """The generator after the branch: after choosing `next` (after the update without one)."""


class LoopSession:
    """A question-asking session backed by its session file (see the module docstring)."""

    def __init__(self, path: Path, config: SessionConfig, record: SessionRecord, pool: Pool,
                 read_only: bool = False, lock: store.SessionLock | None = None,
                 scene: Scene | None = None) -> None:
        from easyq_tui import scenes

        self.path = Path(path)
        self.config = config
        self.record = record
        self.pool = pool
        self.scene: Scene = scene if scene is not None else scenes.load(config.scene)
        self.read_only = read_only
        self._lock = threading.RLock()
        self._question: Question | None = None
        self.search_progress: learner.Progress | None = None
        """progress(done, total) in pairs of the pool search for the next question (the app
        shows it; called on the search's thread)."""
        self._rollouts: dict[int, Any] = {}
        self._file_lock = lock
        self._created: int | None = None
        """The size of the file as created here (its header), while nothing was added to it."""
        self._closed = False
        self.lookahead = False
        """Compute, in a background thread while the person reads a question (`look_ahead`),
        the update and the next question for each answer (the app turns it on): the answer
        then finds them ready. Exact: each branch starts from a copy of the generator, so the file and the
        questions are those computed after the answer (tests/unit/test_lookahead.py)."""
        self._ahead: dict[Answer, _Branch] = {}
        self._ahead_for: Question | None = None
        self._computing: Answer | None = None
        """The answer whose branch is being computed (an answer that comes meanwhile waits)."""
        self._ahead_ready = threading.Condition(self._lock)
        self._batch: batching.Batch | None = None
        """The batch being asked (chosen again after a resume or an undo)."""
        self.batch_mode = batching.mode_of(record.queries)
        """How new questions are asked: as the last answer was, until `use_batches`."""
        if lock is not None:
            # A session object dropped without close() (tests, the bench) gives its lock back.
            self._finalizer = weakref.finalize(self, lock.release)
        self._restore()

    # ---- construction -------------------------------------------------------------------

    @classmethod
    def create(cls, config: SessionConfig, path: Path | str | None = None, *,
               progress: Progress | None = None,
               before_pool: Callable[[SessionConfig], None] | None = None) -> LoopSession:
        """Start a new session and write its file (never over an existing one).

        With no `path` the file is `sessions/<date>-<time>-<scene>.json`, or `...-2.json`,
        `...-3.json` when that name is taken (even by a session started the same second).
        The folder is checked (and locked) before the pool is built; `before_pool(config)` is
        called just before that (e.g. to refuse a pool too large to ask from).

        Raises:
            EasyqError: the file exists, its folder cannot be written, or it is open in another
                easyq; nothing is written then.
        """
        from easyq_tui import locations

        if path is None:
            stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
            path, lock = _claim(locations.sessions_dir(), f"{stamp}-{_scene_name(config)}")
        else:
            path = Path(path)
            _check_folder(path)
            if path.exists() or path.is_symlink():
                raise EasyqError(f"{path}: already exists (resume it with --session, or choose "
                                 "another path)")
            lock = store.SessionLock.acquire(path)
        try:
            if path.exists() or path.is_symlink():
                raise EasyqError(f"{path}: already exists (resume it with --session, or choose "
                                 "another path)")
            if before_pool is not None:
                before_pool(config)
            scene, pool = _source(config, path, progress)
            rng = _session_rng(config.seed)
            d = pool.features.shape[1]
            prior = {m: _to_record(_prior(d, rng, config, m))
                     for m in config.methods}
            record = SessionRecord(
                config=config,
                pool=PoolInfo(scene=pool.scene, size=pool.size, seed=pool.seed,
                              fingerprint=pool.fingerprint,
                              definition=None if config.trajectories is not None
                              else scene.definition_hash),
                rng=RngState.of(rng.bit_generator.state),
                prior=prior,
            )
            session = cls(path, config, record, pool, lock=lock, scene=scene)
            try:
                store.create(record, path)
            except FileExistsError:
                raise EasyqError(f"{path}: already exists (made by another program as this "
                                 "session started; nothing was written)") from None
            except OSError as exc:
                raise EasyqError(f"{path}: cannot write ({exc.strerror or exc})") from None
        except BaseException:
            lock.release()
            raise
        session._created = record.disk.end if record.disk is not None else None
        return session

    @classmethod
    def open(cls, path: Path | str, *, progress: Progress | None = None,
             read_only: bool = False,
             before_pool: Callable[[SessionConfig], None] | None = None) -> LoopSession:
        """Resume (or, read-only, replay) a session from its file.

        Resuming locks the file for this process (see `store.SessionLock`) and removes the
        temporary files a kill during a save left beside it; replay reads only. The whole file
        is checked before anything is built; `before_pool(config)` is called just before the
        pool is loaded or built.

        Raises:
            SessionError: the file is corrupt, truncated, of a newer schema, from an unknown scene,
                made with a different pool, or open for writing in another easyq. The file is
                left untouched.
        """
        from easyq_tui import scenes

        path = Path(path)
        lock = None if read_only else store.SessionLock.acquire(path)
        try:
            record = store.load(path)  # the config too is checked, the scene known
            config = record.config
            if config.mode == "study":
                _check_study_data(record, path)
            if config.trajectories is None:
                try:
                    scene = scenes.load(config.scene)
                except EasyqError as exc:
                    raise SessionError(f"{path}: {exc}") from None
                made_with = record.pool.definition
                if made_with is not None and made_with != scene.definition_hash:
                    raise SessionError(
                        f"{path}: made with another version of the scene {scene.name!r} "
                        f"({scene.locator}: definition {made_with[:12]}, now "
                        f"{scene.definition_hash[:12]}); restore that version or start a new "
                        "session")
                d = scene.d
                if store.dimension(record) != d:
                    raise SessionError(f"{path}: its samples have {store.dimension(record)} "
                                       f"features, the {config.scene} scene has {d}")
            # Everything the file says is checked; only now is the pool loaded (or built).
            if before_pool is not None:
                before_pool(config)
            try:
                scene, pool = _source(config, path, progress)
            except EasyqError as exc:
                if config.trajectories is None:
                    raise
                raise SessionError(f"{path}: its trajectories: {exc}") from None
            if config.trajectories is not None and (
                    pool.fingerprint != record.pool.fingerprint
                    or store.dimension(record) != pool.features.shape[1]):
                raise SessionError(f"{path}: its trajectories {pool.cache_path} changed since "
                                   "the session began (their sha256 differs)")
            if pool.fingerprint != record.pool.fingerprint:
                raise SessionError(f"{path}: made with a different pool (its trajectories are not "
                                   f"this machine's {config.scene} pool of {config.pool_size}, "
                                   f"seed {config.seed})")
            session = cls(path, config, record, pool, read_only=read_only, lock=lock,
                          scene=scene)
        except BaseException:
            if lock is not None:
                lock.release()
            raise
        if lock is not None:
            store.remove_stale_temporaries(path)
        return session

    def close(self) -> bool:
        """End this process's hold on the file: unlock it, and delete it if nothing was recorded.

        A file this object created and never added to (no answer, not even one taken back, no
        data, no end) is removed, so starting easyq and quitting leaves no empty file behind
        (docs/sessions.md).

        Returns:
            True if the empty file was deleted.
        """
        with self._lock:
            self._ahead, self._ahead_for = {}, None
            if self._closed:
                return False
            self._closed = True
            deleted = False
            disk = self.record.disk
            if (self._created is not None and disk is not None and disk.end == self._created
                    and not self.records):
                try:
                    if self.path.stat().st_size == self._created:  # still only its header
                        self.path.unlink()
                        deleted = True
                except OSError:
                    pass
            if self._file_lock is not None:
                self._finalizer.detach()
                self._file_lock.release()
            return deleted

    def _restore(self) -> None:
        """Rebuild the posteriors and the generator from the record."""
        self.samples: dict[Method, Samples] = {}
        for name, prior in self.record.prior.items():
            self.samples[name] = _from_record(prior)
        for q in self.record.queries:
            self.samples[q.learner] = _from_record(q.posterior)
        state = self.record.queries[-1].rng if self.record.queries else self.record.rng
        self.rng = np.random.Generator(np.random.PCG64())
        try:
            self.rng.bit_generator.state = state.to_numpy()
        except (TypeError, ValueError, KeyError) as exc:
            raise SessionError(f"{self.path}: bad generator state ({exc})") from None

    # ---- state --------------------------------------------------------------------------

    @property
    def records(self) -> list[QueryRecord]:
        return self.record.queries

    @property
    def meta(self) -> dict[str, Any]:
        return self.record.meta

    @property
    def finished(self) -> bool:
        return self.record.finished is not None

    @property
    def stop_reason(self) -> str | None:
        return None if self.record.finished is None else self.record.finished.reason

    @property
    def exhausted(self) -> bool:
        """All the questions this session may ask have been answered."""
        return len(self.records) >= self.config.limit

    def learner_for(self, number: int) -> Method:
        """The learner that asks question `number` (1-based)."""
        if self.config.schedule is not None:
            return self.config.schedule[number - 1]
        return self.config.methods[0]

    def learner_config(self, learner: Method | str) -> LearnerConfig:
        """The learner that asks for method `learner` (the study has two)."""
        return self.config.learner_config(learner)

    # ---- the loop -----------------------------------------------------------------------

    def next_question(self) -> Question | None:
        """The question to ask now (computed once, then cached); None once finished."""
        with self._lock:
            if self.finished or self.exhausted:
                return None
            if self._question is None:
                self._question = self._ask(len(self.records) + 1)
            return self._question

    @property
    def question_ready(self) -> bool:
        """Whether `next_question` returns at once: computed already (e.g. by the lookahead's
        branch of the last answer), or none is left to ask."""
        with self._lock:
            return self._question is not None or self.finished or self.exhausted

    # ---- lookahead ------------------------------------------------------------------------

    def look_ahead(self) -> None:
        """Start computing, in a daemon thread, what each answer to the open question leads to
        (with `lookahead` on; once per question). The app calls it once the question is on
        screen: started earlier, the branches' searches take the cores from drawing it."""
        with self._lock:
            question = self._question
            if question is not None and self._ahead_for is not question:
                self._look_ahead(question)

    def _look_ahead(self, question: Question) -> None:
        """Start computing the branches of `question` (lock held), if they can be exact."""
        self._ahead, self._ahead_for = {}, None
        if (not self.lookahead or self.read_only or question.batch is not None
                or question.choices > 2 or self.batch_mode.size > 1
                or len(self.config.methods) > 1 or self.config.schedule is not None):
            return
        self._ahead_for = question
        state = self.rng.bit_generator.state
        records = [r for r in self.records if r.learner == question.learner]
        asked = {r.pair for r in self.records} | {(question.i, question.j)}
        more = len(self.records) + 1 < self.config.limit
        # the likelier answers first: the person is likelier to give them before all are done
        order = sorted(question.answers, key=lambda a: -question.probs.get(a.word, 0.0))
        threading.Thread(target=self._branches, name="easyq-lookahead", daemon=True,
                         args=(question, order, records, asked, state, more)).start()

    def _branches(self, question: Question, order: list[Answer], records: list[QueryRecord],
                  asked: set[tuple[int, int]], state: dict[str, Any], more: bool) -> None:
        config = self.learner_config(question.learner)
        base = history_of(records, len(question.features_a))

        def stale(done: int, total: int) -> None:
            # a branch no answer will use stops searching: it would take the cores from the
            # answer's own computation
            if self._ahead_for is not question:
                raise _Stale

        try:
            for given in order:
                with self._lock:
                    if self._ahead_for is not question:
                        return  # answered, undone or closed meanwhile
                    self._computing = given
                if not self._branch(question, given, config, base, asked, state, more, stale):
                    return
        finally:
            with self._lock:
                self._computing = None
                self._ahead_ready.notify_all()

    def _branch(self, question: Question, given: Answer, config: LearnerConfig,
                base: learner.History, asked: set[tuple[int, int]], state: dict[str, Any],
                more: bool, stale: learner.Progress) -> bool:
        """Compute one answer's branch; False: stop (stale, or it failed)."""
        rng = np.random.Generator(np.random.PCG64())
        rng.bit_generator.state = state
        history = base.with_answer(question.features_a - question.features_b, given,
                                   question.weak)
        try:
            samples = learner.update(history, config, rng)
            after = RngState.of(rng.bit_generator.state)
            nxt = (self._question_of(learner.choose(samples, self.pool.features, config,
                                                    asked, rng, progress=stale),
                                     question.number + 1, question.learner)
                   if more and len(asked) < self.pool.size * (self.pool.size - 1) // 2
                   else None)
        except Exception:  # noqa: BLE001 - stale, or the answer computes it (and raises)
            return False
        with self._lock:
            if self._ahead_for is not question:
                return False
            self._ahead[given] = _Branch(samples, after, nxt, rng.bit_generator.state)
            self._ahead_ready.notify_all()
        return True

    def wait_for_lookahead(self, timeout: float = 60.0) -> bool:
        """Wait until every branch of the open question is ready (tests and the bench)."""
        with self._lock:
            self._ahead_ready.wait_for(lambda: self._ahead_for is None
                                       or len(self._ahead) == len(self._ahead_for.answers),
                                       timeout=timeout)
            q = self._ahead_for
            return q is not None and len(self._ahead) == len(q.answers)

    def use_batches(self, size: int, how: str = "greedy") -> None:
        """Ask new questions in batches of `size` (1: one at a time) picked by `how` (greedy,
        medoids, dpp), with one posterior update per batch. A batch already begun is
        finished first, as it was chosen.

        Raises:
            EasyqError: a bad size or rule, or batches in a session of several learners.
        """
        mode = batching.BatchMode(size, how)  # type: ignore[arg-type]  # checked there
        if mode.size > 1 and (len(self.config.methods) > 1 or self.config.schedule is not None):
            raise EasyqError("batches are asked by one learner, not a study's schedule")
        if mode.size > 1 and self.config.choices > 2:
            raise EasyqError(f"batches hold questions of 2 options, not {self.config.choices} "
                             "(--batch with --choices 2)")
        with self._lock:
            if self._question is not None:
                # its choice drew from the generator: a resume would not ask the same questions
                raise EasyqError("choose batches before the next question is chosen")
            self.batch_mode = mode

    def _ask_in_batch(self, number: int) -> Question | None:
        """The next question of the batch being asked (or of a new one); None when questions
        are asked one at a time."""
        name = self.learner_for(number)
        records = self.records
        batch = self._batch
        if batch is None or not batch.current(records):
            batch = batching.choose(self.samples[name], self.pool.features,
                                    self.learner_config(name), records, self.rng,
                                    self.batch_mode, self.config.limit - len(records))
            self._batch = batch
            if batch is None:
                return None
        place, q = batch.rest(records)[0]
        features = self.pool.features
        return Question(
            number=number, learner=name, method=name, i=q.i, j=q.j,
            features_a=features[q.i].copy(), features_b=features[q.j].copy(),
            weak=self.config.weak, info_gain=q.info_gain, value=q.value,
            probs={a.word: float(p) for a, p in zip(q.answers, q.probs, strict=True)},
            cost=q.cost, stop_value=batch.stop_value, worth_asking=batch.stop_value >= 0,
            batch=place,
        )

    def _learned(self, question: Question, history: learner.History) -> tuple[Samples, RngState]:
        """The posterior and generator state after an answer: updated, except inside a batch
        (before its last answer), where both stay as the batch was chosen."""
        name = question.learner
        if question.batch is not None and not question.batch.last and self._batch is not None:
            return self.samples[name], self._batch.rng_before
        samples = learner.update(history, self.learner_config(name), self.rng)
        return samples, RngState.of(self.rng.bit_generator.state)

    def _ask(self, number: int) -> Question:
        batched = self._ask_in_batch(number)
        if batched is not None:
            return batched
        name = self.learner_for(number)
        config = self.learner_config(name)
        features = self.pool.features
        if config.choices > 2:
            return self._ask_options(number, name)
        q = learner.choose(self.samples[name], features, config,
                           {r.pair for r in self.records}, self.rng,
                           progress=self.search_progress)
        return self._question_of(q, number, name)

    def _question_of(self, q: learner.Question, number: int, name: Method) -> Question:
        features = self.pool.features
        stop_value = float("nan") if q.stop_value is None else q.stop_value
        return Question(
            number=number, learner=name, method=name, i=q.i, j=q.j,
            features_a=features[q.i].copy(), features_b=features[q.j].copy(),
            weak=self.config.weak, info_gain=q.info_gain, value=q.value,
            probs={a.word: float(p) for a, p in zip(q.answers, q.probs, strict=True)},
            cost=q.cost, stop_value=stop_value, worth_asking=q.worth_asking,
        )

    def _ask_options(self, number: int, name: Method) -> Question:
        """A question of K > 2 options (`learner.choose_options`); no subset is asked twice."""
        config = self.learner_config(name)
        features = self.pool.features
        q = learner.choose_options(self.samples[name], features, config,
                                   {r.options for r in self.records}, self.rng)
        a, b, *more = q.options
        return Question(
            number=number, learner=name, method=name, i=a, j=b,
            features_a=features[a].copy(), features_b=features[b].copy(), weak=False,
            info_gain=q.info_gain, value=q.value,
            probs={LETTERS[k]: float(p) for k, p in enumerate(q.probs)}, cost=q.cost,
            stop_value=float("nan") if q.stop_value is None else q.stop_value,
            worth_asking=q.worth_asking, more=tuple(more),
            more_features=tuple(features[m].copy() for m in more), ranking=q.ranking,
        )

    def answer(self, answer: Answer | str | Sequence[int | str], seconds: float = 0.0
               ) -> QueryRecord:
        """Record the answer to the current question, update its learner's posterior, save.

        Args:
            answer: for a pair, an `Answer` or its word ("A", "B", "equal"); for K > 2 options
                the best option, or (a ranking) every option from most preferred: letters
                ("C", "C A B", ["C", "A", "B"]) or positions (0 = A).
            seconds: the time the person took.

        Raises:
            EasyqError: no question is open, or the answer is not one it offers.
        """
        with self._lock:
            self._writable()
            question = self._open_question()
            return self._record(question, given_answer(question, answer), seconds)

    def skip(self, seconds: float = 0.0) -> QueryRecord:
        """The person cannot tell ("can't tell"): record the question as skipped, save.

        Nothing is learned from it (no likelihood term; the posterior and the generator stay as
        they are) and it is never asked again; `skips` counts it.

        Raises:
            EasyqError: no question is open.
        """
        with self._lock:
            self._writable()
            return self._record(self._open_question(), None, seconds)

    @property
    def skips(self) -> int:
        """Questions the person could not tell (skipped)."""
        return sum(1 for q in self.records if q.skipped)

    def _open_question(self) -> Question:
        question = self.next_question()
        if question is None:
            raise EasyqError("no question is open")
        return question

    def _record(self, question: Question, given: Given, seconds: float) -> QueryRecord:
        name = question.learner
        history = history_of([q for q in self.records if q.learner == name],
                             len(question.features_a))
        if isinstance(given, Answer):
            history = history.with_answer(question.features_a - question.features_b,
                                          given, question.weak)
        elif given is not None:
            history = history.with_order(question.option_features, given)
        if (isinstance(given, Answer) and self._ahead_for is question
                and given not in self._ahead and self._computing is given):
            # its branch is half done: waiting for it beats computing it again beside it
            self._ahead_ready.wait_for(lambda: given in self._ahead or self._computing is not given
                                       or self._ahead_for is not question, timeout=120)
        branch = (self._ahead.get(given) if isinstance(given, Answer)
                  and self._ahead_for is question else None)
        self._ahead, self._ahead_for = {}, None  # the running branches stop at their next check
        if branch is not None:
            samples, rng_state = branch.samples, branch.rng
        elif given is None and question.batch is None:
            samples = self.samples[name]  # a skip teaches nothing: no update, no draw
            rng_state = RngState.of(self.rng.bit_generator.state)
        else:
            # a batch's last question ends it even when skipped: its update learns the others
            samples, rng_state = self._learned(question, history)
        record = QueryRecord(
            number=question.number, learner=name, method=question.method,
            pair=(question.i, question.j),
            features_a=question.features_a.tolist(), features_b=question.features_b.tolist(),
            weak=question.weak, info_gain=question.info_gain, value=question.value,
            probs=question.probs, cost=question.cost, stop_value=question.stop_value,
            answer=given, seconds=round(float(seconds), 3), timestamp=store.now(),
            posterior=_to_record(samples), rng=rng_state,
            more_options=question.more,
            more_features=tuple(tuple(float(x) for x in f) for f in question.more_features),
            extra=dict(SKIPPED_ITEMS) if given is None else {},
            batch=None if question.batch is None else question.batch.tag,
        )
        self.records.append(record)
        try:
            store.append(self.record, self.path, store.answer_line(record))
        except BaseException:
            self.records.pop()
            raise
        self.samples[name] = samples
        self._question = None
        if branch is not None:
            # the generator where the branch left it: after the update and the next choice
            self.rng.bit_generator.state = branch.rng_next
            self._question = branch.next
        return record

    def annotate_last(self, **extra: Any) -> None:
        """Add items to the last answered question (e.g. the study's questionnaire); saves."""
        with self._lock:
            self._writable()
            if not self.records:
                raise EasyqError("no answered question to annotate")
            last = self.records[-1]
            line = store.extra_line(last.number, extra)
            self.records[-1] = msgspec.structs.replace(last, extra={**last.extra, **extra})
            try:
                store.append(self.record, self.path, line)
            except BaseException:
                self.records[-1] = last
                raise

    def set_meta(self, **meta: Any) -> None:
        """Store session-level data (participant, feature ranking, final rating); saves."""
        with self._lock:
            self._writable()
            line = store.meta_line(meta)
            before = dict(self.record.meta)
            self.record.meta.update(meta)
            try:
                store.append(self.record, self.path, line)
            except BaseException:
                self.record.meta.clear()
                self.record.meta.update(before)
                raise

    def undo(self) -> QueryRecord | None:
        """Take back the last answer; the same question is asked again. Saves."""
        with self._lock:
            self._writable()
            if not self.records:
                return None
            removed = self.records.pop()
            finished, self.record.finished = self.record.finished, None
            try:
                store.append(self.record, self.path, store.undo_line(removed.number))
            except BaseException:
                self.records.append(removed)
                self.record.finished = finished
                raise
            self._restore()
            self._question = None
            self._ahead, self._ahead_for = {}, None
            self._batch = None  # chosen again from the state the file now ends in
            return removed

    def finish(self, reason: str) -> None:
        """End the session (the person may not be asked more); saves."""
        with self._lock:
            self._writable()
            finished = Finished(reason=str(reason), timestamp=store.now(),
                                questions=len(self.records))
            line = store.finish_line(finished)
            before, self.record.finished = self.record.finished, finished
            try:
                store.append(self.record, self.path, line)
            except BaseException:
                self.record.finished = before
                raise
            self._question = None
            self._ahead, self._ahead_for = {}, None

    def _writable(self) -> None:
        if self.read_only:
            raise EasyqError(f"{self.path}: opened read-only")
        if self._closed:
            raise EasyqError(f"{self.path}: closed")

    # ---- what the robot believes --------------------------------------------------------

    def belief(self, learner: Method | str | None = None) -> Belief:
        """The current belief of a learner (the first one by default)."""
        name = Method(learner) if learner else self.config.methods[0]
        answered = _learned_count([q for q in self.records if q.learner == name])
        return _belief(self.samples[name], answered)

    def belief_after(self, k: int) -> Belief:
        """The belief stored with record k (0-based), for replay."""
        q = self.records[k]
        answered = _learned_count([r for r in self.records[: k + 1] if r.learner == q.learner])
        return _belief(_from_record(q.posterior), answered)

    def belief_before(self, k: int) -> Belief:
        """The belief of record k's learner before that answer, for replay."""
        q = self.records[k]
        earlier = [r for r in self.records[:k] if r.learner == q.learner]
        if earlier:
            return _belief(_from_record(earlier[-1].posterior), _learned_count(earlier))
        return _belief(_from_record(self.record.prior[q.learner]), 0)

    def best_index(self, learner: Method | str | None = None) -> int:
        """The pool trajectory with the highest reward under the posterior mean."""
        name = Method(learner) if learner else self.config.methods[0]
        w = np.asarray(self.samples[name].w).mean(axis=0)
        return int(np.argmax(self.pool.features @ w))

    def rollout(self, index: int) -> Any:
        """The viewer's poses of pool trajectory `index` (cached)."""
        with self._lock:
            if index not in self._rollouts:
                self._rollouts[index] = self.scene.rollout(self.pool.controls[index])
            return self._rollouts[index]


def _check_study_data(record: SessionRecord, path: Path) -> None:
    """The study's data and items decode as `session.items` types (before a pool is built).

    Raises:
        SessionError: one line naming the file and the bad field.
    """
    from easyq_tui.session import items

    try:
        items.read_meta(record.meta)
        for q in record.queries:
            items.read_items(q.extra, q.number)
    except SessionError as exc:
        raise SessionError(f"{path}: {exc}") from None


def _check_folder(path: Path) -> None:
    """Make sure a new session file can go in its folder (which must exist), before anything
    is built; whether it can be written is found by `store.SessionLock.acquire`.

    Raises:
        EasyqError: one line: the folder is missing or is not a folder.
    """
    folder = path.parent
    if not folder.exists():
        raise EasyqError(f"{path}: the folder {folder} does not exist")
    if not folder.is_dir():
        raise EasyqError(f"{path}: {folder} is not a folder")


def _scene_name(config: SessionConfig) -> str:
    """The scene's short name, for file names (a plug-in's locator is a path)."""
    from easyq_tui import scenes

    return config.scene if config.trajectories is not None else scenes.load(config.scene).name


def _claim(folder: Path, stem: str) -> tuple[Path, store.SessionLock]:
    """A free name `<stem>.json` (or `<stem>-2.json`, ...) in `folder`, locked for this process.

    A name is taken if its file exists or another easyq holds its lock (it is starting a session
    there right now); the file itself is created exclusively later (`store.create`).
    """
    for n in range(1, 10_000):
        path = folder / (f"{stem}.json" if n == 1 else f"{stem}-{n}.json")
        if path.exists() or path.is_symlink():
            continue
        if n == 1:
            _check_folder(path)
        try:
            lock = store.SessionLock.acquire(path)
        except store.SessionBusy:
            continue
        if lock.count > 1 or path.exists():  # this process holds it, or it appeared meanwhile
            lock.release()
            continue
        return path, lock
    raise EasyqError(f"{folder}: no free session name for {stem}")


def _source(config: SessionConfig, path: Path, progress: Progress | None) -> tuple[Scene, Pool]:
    """The session's scene and pool: recorded trajectories, or the scene's (cached) pool."""
    if config.trajectories is not None:
        from easyq_tui import trajectories

        recorded = trajectories.load(trajectories.resolve(config.trajectories, path))
        if recorded.size != config.pool_size:
            raise trajectories.TrajectoriesError(
                f"{recorded.path}: {recorded.size} trajectories, the session has "
                f"{config.pool_size} (the file changed since the session began?)")
        return recorded.scene, recorded.pool(config.seed)  # type: ignore[return-value]
    from easyq_tui import scenes
    from easyq_tui.pool import load_pool

    return scenes.load(config.scene), load_pool(config.scene, config.pool_size, config.seed,
                                                workers=os.cpu_count() or 1, progress=progress)


def _session_rng(seed: int) -> np.random.Generator:
    # A stream of its own, apart from the one that built the pool from the same seed.
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), 0xEA5E])))


def _prior(d: int, rng: np.random.Generator, config: SessionConfig, method: Method) -> Samples:
    """The prior samples of `method`'s learner (the Python API draws its own with this)."""
    return learner.prior(d, config.learner_config(method), rng)


def history_of(records: Sequence[QueryRecord], d: int) -> learner.History:
    """What a learner learns from its answered questions: pairs as answers, K-way answers as
    Plackett-Luce terms (`History.with_order`), skips not at all."""
    pairs = [q for q in records if isinstance(q.answer, Answer)]
    history = learner.History.of([np.subtract(q.features_a, q.features_b) for q in pairs],
                                 [q.answer for q in pairs if isinstance(q.answer, Answer)],
                                 [q.weak for q in pairs], d)
    for q in records:
        if isinstance(q.answer, tuple):
            history = history.with_order(np.asarray(q.option_features, dtype=float), q.answer)
    return history


def given_answer(question: Question, answer: Answer | str | Sequence[int | str]) -> Given:
    """The answer to `question` as the learner takes it (an `Answer`, or option positions).

    Raises:
        EasyqError: one line: not an answer this question offers.
    """
    if question.choices == 2:
        if isinstance(answer, Answer):
            given = answer
        elif isinstance(answer, str):
            given = _answer(answer)
        else:
            raise EasyqError(f"answer a pair with one of {', '.join(a.word for a in question.answers)}")
        if given not in question.answers:
            raise EasyqError(f"answer must be one of {', '.join(a.word for a in question.answers)}")
        return given
    return parse_order(answer, question.choices, question.ranking)


def parse_order(answer: object, k: int, ranking: bool) -> tuple[int, ...]:
    """Option positions (0 = A) from most preferred, of an answer to a question of `k` options.

    Takes letters ("C", "C A B", "CAB", ["C", "A", "B"]) or positions ([2, 0, 1]). A best-of-K
    question takes one option; a ranking every option once (or all but the last, which is then
    the least preferred).

    Raises:
        EasyqError: one line saying what it takes.
    """
    letters = LETTERS[:k]
    what = (f"every option once, from most preferred ({' '.join(letters)} in some order)" if ranking
            else f"the best option, one of {', '.join(letters)}")
    items: list[object]
    if isinstance(answer, str):
        words = answer.replace(",", " ").replace(">", " ").split()
        items = list(words[0]) if len(words) == 1 and len(words[0]) > 1 else list(words)
    elif isinstance(answer, (Sequence, np.ndarray)) and not isinstance(answer, bytes):
        items = list(answer)
    else:
        items = [answer]
    order: list[int] = []
    for item in items:
        if isinstance(item, str) and item.upper() in letters:
            order.append(letters.index(item.upper()))
        elif isinstance(item, (int, np.integer)) and not isinstance(item, bool) and 0 <= item < k:
            order.append(int(item))
        else:
            raise EasyqError(f"answer with {what}, not {answer!r}")
    if len(set(order)) != len(order):
        raise EasyqError(f"answer with {what}, not {answer!r} (an option twice)")
    if ranking and len(order) == k - 1:
        order += [p for p in range(k) if p not in order]
    if len(order) != (k if ranking else 1):
        raise EasyqError(f"answer with {what}, not {answer!r}")
    return tuple(order)


def _answer(word: str) -> Answer:
    try:
        return Answer.from_word(word)
    except ValueError as exc:
        raise EasyqError(str(exc)) from None


def _to_record(samples: Samples) -> Posterior:
    return Posterior(
        w=np.asarray(samples.w, dtype=float).tolist(),
        delta=None if samples.delta is None else np.asarray(samples.delta, dtype=float).tolist(),
        beta=None if samples.beta is None else np.asarray(samples.beta, dtype=float).tolist(),
    )


def _from_record(record: Posterior) -> Samples:
    return Samples(
        w=np.asarray(record.w, dtype=float),
        delta=None if record.delta is None else np.asarray(record.delta, dtype=float),
        beta=None if record.beta is None else np.asarray(record.beta, dtype=float),
        acceptance=float("nan"),
    )


def _learned_count(records: list[QueryRecord]) -> int:
    """Answers the posterior after the last of `records` has learned from: not the skipped ones,
    nor those of a batch not yet finished (`batching.learned_from`)."""
    return sum(1 for r in records[: batching.learned_from(records)] if not r.skipped)


def _belief(samples: Samples, answered: int) -> Belief:
    w = np.asarray(samples.w, dtype=float)
    norms = np.linalg.norm(w, axis=1, keepdims=True)
    unit = w / np.where(norms > 0, norms, 1.0)
    mean = unit.mean(axis=0)
    delta = None if samples.delta is None else np.asarray(samples.delta, dtype=float)
    return Belief(
        mean=mean,
        std=unit.std(axis=0),
        delta_mean=None if delta is None else float(delta.mean()),
        delta_std=None if delta is None else float(delta.std()),
        n_answers=answered,
    )
