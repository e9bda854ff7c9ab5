"""Jitted kernels of the oHMM-PA path planner (the only numba module of ``netlfd.online``).

Graph conventions shared by all kernels: ``order_prob[i]`` lists the states by decreasing a_ij,
``order_dist[i]`` by increasing distance of their means to state i; ``excluded`` marks states that
may not be entered (criteria 3 and 4); a candidate j of state i is j != i, not excluded, a_ij >=
threshold, the best ``m`` of them by a_ij, filled up to ``m`` by the nearest remaining states with
probability threshold * (m - k) (criterion 5, Eq. 8).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def candidates(i, transmat, order_prob, order_dist, excluded, m, threshold, fill, out_idx, out_prob):
    """Fill ``out_idx[:n]``, ``out_prob[:n]`` with the candidates of state ``i`` and return n <= m.

    ``fill`` 0: fill up to m with nearest states (Eq. 8); 1: only at a dead end (no transition
    above the threshold left).
    """
    n_states = transmat.shape[0]
    n = 0
    for r in range(n_states):
        j = order_prob[i, r]
        p = transmat[i, j]
        if p < threshold or n >= m:
            break
        if j == i or excluded[j]:
            continue
        out_idx[n] = j
        out_prob[n] = p
        n += 1
    if fill == 1 and n > 0:
        return n
    # Filling happens only with n < m, i.e. after the scan above ran out of transitions >= threshold: the
    # states it took are then exactly the eligible ones with a_ij >= threshold (an O(1) test).
    k = 0
    for r in range(n_states):
        if n >= m:
            break
        j = order_dist[i, r]
        if j == i or excluded[j] or transmat[i, j] >= threshold:
            continue
        out_idx[n] = j
        out_prob[n] = threshold * (m - k)
        n += 1
        k += 1
    return n


@njit(cache=True)
def _next_candidate(i, transmat, order_prob, order_dist, excluded, m, threshold, fill, cursor, d):
    """The next candidate of state ``i`` in the order of :func:`candidates`, or -1 when there is none.

    Generates the list lazily: ``cursor[d]`` holds (phase, position in the ordering, candidates produced) of
    the search at depth ``d``. The list equals :func:`candidates`' as long as
    ``excluded`` is the same at every call, which the depth-first search guarantees (deeper states are
    un-excluded before it comes back to depth ``d``).
    """
    n_states = transmat.shape[0]
    if cursor[d, 0] == 0:  # transitions by decreasing probability
        r = cursor[d, 1]
        while r < n_states:
            j = order_prob[i, r]
            if transmat[i, j] < threshold or cursor[d, 2] >= m:
                break
            r += 1
            if j == i or excluded[j]:
                continue
            cursor[d, 1] = r
            cursor[d, 2] += 1
            return j
        cursor[d, 0] = 2 if (fill == 1 and cursor[d, 2] > 0) else 1
        cursor[d, 1] = 0
    if cursor[d, 0] == 1:  # nearest states not taken above, while fewer than m candidates
        r = cursor[d, 1]
        while r < n_states and cursor[d, 2] < m:
            j = order_dist[i, r]
            r += 1
            if j == i or excluded[j] or transmat[i, j] >= threshold:
                continue
            cursor[d, 1] = r
            cursor[d, 2] += 1
            return j
        cursor[d, 0] = 2
    return -1


@njit(cache=True)
def greedy_plan(
    start, transmat, order_prob, order_dist, is_final, excluded_in, m, threshold, fill, max_expansions
):
    """The paper's search: for each first candidate, depth-first by probability until a final state.

    Candidates below the first level are generated one at a time (:func:`_next_candidate`): a path that
    runs straight to a final state costs one short scan per state instead of a full candidate list.

    Returns
    -------
    best : int
        First state of the best path (-1 when no candidate has a path).
    best_score : float
        Its score, path length / probability of the first transition (Eq. 9).
    best_len : int
        Its length in transitions from ``start``.
    """
    n_states = transmat.shape[0]
    excluded = excluded_in.copy()
    excluded[start] = True
    # No path can end in a final state that may not be entered, so with every final state excluded (the
    # executor's history holding each as failed) the answer is "no path" without the search, which would
    # spend its whole budget of expansions on every first candidate before giving it (17 ms a call in a
    # gear trial, 129 states and M = 40: more than the 10 ms decision step it is made in).
    enterable = False
    for i in range(n_states):
        if is_final[i] and not excluded[i]:
            enterable = True
            break
    if not enterable:
        return -1, np.inf, 0
    first_idx = np.empty(m, np.int64)
    first_prob = np.empty(m, np.float64)
    n_first = candidates(
        start, transmat, order_prob, order_dist, excluded, m, threshold, fill, first_idx, first_prob
    )
    cursor = np.zeros((n_states, 3), np.int64)
    stack = np.empty(n_states, np.int64)
    best = -1
    best_score = np.inf
    best_len = 0
    for f in range(n_first):
        c = first_idx[f]
        length = -1
        if is_final[c]:
            length = 1
        else:
            depth = 0
            stack[0] = c
            excluded[c] = True
            cursor[0, :] = 0
            expansions = 0
            while depth >= 0 and expansions < max_expansions:
                i = stack[depth]
                j = _next_candidate(
                    i, transmat, order_prob, order_dist, excluded, m, threshold, fill, cursor, depth
                )
                if j >= 0:
                    expansions += 1
                    if is_final[j]:
                        length = depth + 2
                        break
                    depth += 1
                    stack[depth] = j
                    excluded[j] = True
                    cursor[depth, :] = 0
                else:
                    excluded[stack[depth]] = False
                    depth -= 1
            for q in range(depth + 1):
                excluded[stack[q]] = False
        if length > 0:
            score = length / first_prob[f]
            if score < best_score:
                best_score = score
                best = c
                best_len = length
    return best, best_score, best_len


@njit(cache=True)
def exact_plan(start, transmat, order_prob, order_dist, is_final, excluded_in, m, threshold, fill):
    """Shortest-path variant: score (1 + d(c)) / a_sc for each first candidate c, d by breadth-first search.

    Edges i -> j are the candidates of i with the states of ``excluded_in`` and ``start`` excluded; d(c) is
    the number of transitions from c to the nearest final state in that graph (0 for a final c).
    Returns the same triple as :func:`greedy_plan`.
    """
    n_states = transmat.shape[0]
    excluded = excluded_in.copy()
    excluded[start] = True
    adj = np.empty((n_states, m), np.int64)
    adj_n = np.zeros(n_states, np.int64)
    prob = np.empty(m, np.float64)
    indeg = np.zeros(n_states + 1, np.int64)
    for i in range(n_states):
        if excluded[i] or is_final[i]:
            continue
        adj_n[i] = candidates(i, transmat, order_prob, order_dist, excluded, m, threshold, fill, adj[i], prob)
        for q in range(adj_n[i]):
            indeg[adj[i, q] + 1] += 1
    # reverse adjacency in CSR form
    for i in range(n_states):
        indeg[i + 1] += indeg[i]
    rev = np.empty(indeg[n_states], np.int64)
    slot = indeg[:n_states].copy()
    for i in range(n_states):
        for q in range(adj_n[i]):
            j = adj[i, q]
            rev[slot[j]] = i
            slot[j] += 1
    dist = np.full(n_states, -1, np.int64)
    queue = np.empty(n_states, np.int64)
    head = 0
    tail = 0
    for i in range(n_states):
        if is_final[i] and not excluded[i]:
            dist[i] = 0
            queue[tail] = i
            tail += 1
    while head < tail:
        j = queue[head]
        head += 1
        for r in range(indeg[j], indeg[j + 1]):
            i = rev[r]
            if dist[i] < 0:
                dist[i] = dist[j] + 1
                queue[tail] = i
                tail += 1
    first_idx = np.empty(m, np.int64)
    first_prob = np.empty(m, np.float64)
    n_first = candidates(
        start, transmat, order_prob, order_dist, excluded, m, threshold, fill, first_idx, first_prob
    )
    best = -1
    best_score = np.inf
    best_len = 0
    for f in range(n_first):
        c = first_idx[f]
        if dist[c] < 0:
            continue
        length = 1 + dist[c]
        score = length / first_prob[f]
        if score < best_score:
            best_score = score
            best = c
            best_len = length
    return best, best_score, best_len


@njit(cache=True)
def current_state(x, means, prec_chol, log_norm):
    """argmax_i log N(x | mu_i, Sigma_i) (Eq. 5) with ``prec_chol[i]`` = L_i^{-1}, Sigma_i = L_i L_i^T."""
    n_states, dim = means.shape
    best = 0
    best_val = -np.inf
    z = np.empty(dim)
    for i in range(n_states):
        for a in range(dim):
            z[a] = x[a] - means[i, a]
        maha = 0.0
        for a in range(dim):
            s = 0.0
            for b in range(a + 1):
                s += prec_chol[i, a, b] * z[b]
            maha += s * s
        val = log_norm[i] - 0.5 * maha
        if val > best_val:
            best_val = val
            best = i
    return best
