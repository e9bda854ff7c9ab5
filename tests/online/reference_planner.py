"""A plain-Python, spec-literal oHMM-PA decision (online-hmm.md steps 3-5) with switches to drop a criterion.

Used as an independent reference for the jitted planner and to show that each criterion test discriminates:
the test matrix must give a different answer when the criterion is removed.
"""

from __future__ import annotations

import numpy as np


def candidates(i, A, dist, excluded, m, thr, *, use5=True, use2=True):
    """Candidates of state i: the best m transitions >= thr (criterion 2), filled by nearest states (5)."""
    m_eff = m if use2 else 1
    real = [j for j in range(A.shape[0]) if j != i and j not in excluded and A[i, j] >= thr]
    real.sort(key=lambda j: (-A[i, j], j))
    out = [(j, A[i, j]) for j in real[:m_eff]]
    if use5:
        chosen = {j for j, _ in out}
        near = [j for j in np.argsort(dist[i], kind="stable") if j != i and j not in excluded]
        k = 0
        for j in near:
            if len(out) >= m_eff:
                break
            if j in chosen:
                continue
            out.append((int(j), thr * (m_eff - k)))
            k += 1
    return out


def greedy_paths(
    sc,
    A,
    means,
    finals,
    history,
    m,
    thr=1e-3,
    *,
    use1=True,
    use2=True,
    use3=True,
    use4=True,
    use5=True,
    max_depth=50,
):
    """First candidates of sc -> (path length, first-transition probability) by the greedy search."""
    finals = set(int(f) for f in finals)
    dist = np.linalg.norm(means[:, None] - means[None], axis=-1)
    hist = set(history) if use4 else set()

    def search(path):
        # depth-first: follow candidates of the tail by probability until a final state
        if len(path) > max_depth:
            return None
        excl = hist | (set(path) if use3 else {path[-1]})
        for j, _ in candidates(path[-1], A, dist, excl, m, thr, use5=use5, use2=use2):
            if j in finals:
                return path + [j]
            found = search(path + [j])
            if found is not None:
                return found
        return None

    out = {}
    for c, p in candidates(sc, A, dist, hist | {sc}, m, thr, use5=use5, use2=use2):
        if not use1 or c in finals:
            path = [sc, c]
        else:
            path = search([sc, c])
        if path is not None:
            out[c] = (len(path) - 1, p)
    return out


def best_of(paths):
    """The first state of the lowest-score path (Eq. 9), first in candidate order on ties."""
    best, best_score = None, np.inf
    for c, (length, p) in paths.items():
        if length / p < best_score:
            best, best_score = c, length / p
    return best, best_score


def greedy_decision(sc, A, means, finals, history, m, thr=1e-3, **switches):
    """Next state by the paper's greedy depth-first search; None when no path exists."""
    return best_of(greedy_paths(sc, A, means, finals, history, m, thr, **switches))


def exact_paths(sc, A, means, finals, history, m, thr=1e-3):
    """First candidates -> (1 + shortest d(c), probability), brute force over simple paths."""
    finals = set(int(f) for f in finals)
    dist = np.linalg.norm(means[:, None] - means[None], axis=-1)
    excl = set(history) | {sc}
    n = A.shape[0]
    adj = {i: [j for j, _ in candidates(i, A, dist, excl, m, thr)] for i in range(n)}

    def shortest(c):
        best = np.inf
        stack = [(c, [c])]
        while stack:
            node, path = stack.pop()
            if node in finals:
                best = min(best, len(path) - 1)
                continue
            for j in adj[node]:
                if j not in path:
                    stack.append((j, path + [j]))
        return best

    out = {}
    for c, p in candidates(sc, A, dist, excl, m, thr):
        d = shortest(c)
        if np.isfinite(d):
            out[c] = (1 + int(d), p)
    return out


def exact_decision(sc, A, means, finals, history, m, thr=1e-3):
    """Brute force over all simple paths of the static candidate graph: min (1 + d(c)) / a_sc."""
    return best_of(exact_paths(sc, A, means, finals, history, m, thr))
