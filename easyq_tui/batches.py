"""Batches of questions: B questions chosen at once from the top candidates of an objective.

For answers collected from several people, or offline, without a posterior update between the
questions of a batch. The candidates are the C = CANDIDATES_PER_QUESTION * B best unasked pairs
under the method's objective (`acquisition.top_pairs`; 100 for B = 5, 200 for B = 10); a batch
rule then picks B of them, by their feature differences psi (C, d) and values (C,):

- `greedy`: the B best values (the batch is the top of the ranking; its questions are often
  near-copies of each other).
- `medoids`: Biyik and Sadigh 2018, "Batch active preference-based learning of reward
  functions" (CoRL; arXiv:1810.04303): the B medoids of a k-medoids clustering of the
  candidates' psi (Euclidean), so the batch covers the candidates' spread.
- `dpp`: Biyik, Wang, Anari and Sadigh 2019, "Batch active learning using determinantal point
  processes" (arXiv:1906.07975): the greedy mode of the DPP with kernel L = diag(q) S diag(q),
  S_kl = exp(-|psi_k - psi_l|^2 / (2 s^2)) with s the median distance between candidates, and
  quality q_k = exp(GAMMA (v_k - v_max) / (v_max - v_min)) (scale-free: the objectives' units
  differ), so a batch trades value against similarity.

Boundary medoids and successive elimination (also in Biyik and Sadigh 2018) are not built: the
first needs the candidates' convex hull in d = 4..8 dimensions (qhull's cost grows steeply with
d) for a variant the paper found no better than medoids.

Pure functions over numpy arrays; `learner.choose_batch` calls them.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np

CANDIDATES_PER_QUESTION = 20
"""Candidates C per question of a batch: C = 20 B."""
GAMMA = 1.0
"""Weight of value against diversity in the DPP's quality q = exp(GAMMA * normalised value)."""
MEDOID_ITERATIONS = 50


class BatchHow(StrEnum):
    """How a batch is picked from the candidates."""

    GREEDY = "greedy"
    MEDOIDS = "medoids"
    DPP = "dpp"


def greedy(values: np.ndarray, size: int) -> np.ndarray:
    """Indices of the `size` largest values, best first (ties: the first).

    Args:
        values: (C,) objective values.
        size: B.

    Returns:
        (min(B, C),) int64 indices.
    """
    return np.argsort(-np.asarray(values, dtype=float), kind="stable")[:size].astype(np.int64)


def _distances(psi: np.ndarray) -> np.ndarray:
    x = np.asarray(psi, dtype=float)
    sq = (x * x).sum(axis=1)
    out: np.ndarray = np.sqrt(np.maximum(sq[:, None] + sq[None, :] - 2 * x @ x.T, 0.0))
    return out


def medoids(psi: np.ndarray, values: np.ndarray, size: int) -> np.ndarray:
    """The medoids of `size` clusters of psi (k-medoids by alternating assignment and update).

    Deterministic: the medoids start from farthest-point traversal begun at the best candidate;
    each round assigns every candidate to its nearest medoid and moves each medoid to the member
    with the least summed distance to its cluster, until nothing changes. The batch is ordered
    by value.

    Args:
        psi: (C, d) candidates' feature differences.
        values: (C,) their objective values.
        size: B.

    Returns:
        (min(B, C),) distinct int64 indices, best value first.
    """
    dist = _distances(psi)
    c = len(dist)
    k = min(size, c)
    med = [int(np.argmax(values))]
    near = dist[med[0]].copy()
    while len(med) < k:
        nxt = int(np.argmax(near))
        if near[nxt] <= 0:  # duplicates only: fill by value
            rest = [q for q in greedy(values, c) if q not in med]
            med += [int(q) for q in rest[:k - len(med)]]
            break
        med.append(nxt)
        near = np.minimum(near, dist[nxt])
    m = np.asarray(med, dtype=np.int64)
    for _ in range(MEDOID_ITERATIONS):
        label = np.argmin(dist[:, m], axis=1)
        new = m.copy()
        for g in range(k):
            members = np.flatnonzero(label == g)
            if len(members):
                new[g] = members[np.argmin(dist[np.ix_(members, members)].sum(axis=0))]
        if len(set(new.tolist())) < k or np.array_equal(new, m):
            break
        m = new
    return m[np.argsort(-np.asarray(values, dtype=float)[m], kind="stable")]


def dpp(psi: np.ndarray, values: np.ndarray, size: int, gamma: float = GAMMA) -> np.ndarray:
    """The greedy mode of the DPP L = diag(q) S diag(q) (see the module docstring).

    Adds, one at a time, the candidate that most increases log det L_Y (the first candidate is
    the best value); an incremental Cholesky factor keeps each step O(C B).

    Args:
        psi: (C, d) candidates' feature differences.
        values: (C,) their objective values.
        size: B.
        gamma: the quality's weight.

    Returns:
        (min(B, C),) distinct int64 indices, in the order they were added.
    """
    v = np.asarray(values, dtype=float)
    dist = _distances(psi)
    c = len(v)
    k = min(size, c)
    off = dist[np.triu_indices(c, 1)]
    s = float(np.median(off)) if len(off) else 1.0
    s = s if s > 0 else 1.0
    span = float(v.max() - v.min())
    q = np.exp(gamma * (v - v.max()) / span) if span > 0 else np.ones(c)
    kernel = q[:, None] * np.exp(-dist**2 / (2 * s * s)) * q[None, :]
    gain = kernel.diagonal().copy()  # d_k^2: the log det increase of adding k, as exp
    factor = np.zeros((k, c))
    chosen: list[int] = []
    for t in range(k):
        g = gain.copy()
        g[chosen] = -np.inf
        nxt = int(np.argmax(g))
        if g[nxt] <= 1e-12:  # the rest repeat the chosen: fill by value
            rest = [int(x) for x in greedy(v, c) if x not in chosen]
            chosen += rest[:k - len(chosen)]
            break
        chosen.append(nxt)
        e = (kernel[nxt] - factor[:t].T @ factor[:t, nxt]) / np.sqrt(g[nxt])
        factor[t] = e
        gain = np.maximum(gain - e * e, 0.0)
    return np.asarray(chosen, dtype=np.int64)


def select(how: BatchHow | str, psi: np.ndarray, values: np.ndarray, size: int) -> np.ndarray:
    """The batch rule `how` ("greedy", "medoids", "dpp") applied to the candidates.

    Raises:
        ValueError: unknown rule, or size < 1.
    """
    if size < 1:
        raise ValueError(f"a batch holds at least 1 question, not {size}")
    how = BatchHow(how)
    if how is BatchHow.GREEDY:
        return greedy(values, size)
    if how is BatchHow.MEDOIDS:
        return medoids(psi, values, size)
    return dpp(psi, values, size)


def diversity(psi: np.ndarray) -> float:
    """Mean pairwise Euclidean distance of a batch's psi (0 for a batch of one)."""
    dist = _distances(psi)
    n = len(dist)
    return float(dist[np.triu_indices(n, 1)].mean()) if n > 1 else 0.0
