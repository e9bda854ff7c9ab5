"""oHMM-PA path planner: criteria 1-5 on hand-built matrices, Eq. 5-9, greedy against exact and references.

Each criterion test asserts the planner's answer derived by hand and that the spec-literal reference with that
criterion removed answers differently, so the test fails if the criterion is dropped.
"""

from __future__ import annotations

import importlib.util
import pathlib
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from netlfd.online import _kernels
from netlfd.online.pathplan import PathPlanner, history_size, path_consideration_size

_spec = importlib.util.spec_from_file_location(
    "reference_planner", pathlib.Path(__file__).with_name("reference_planner.py")
)
ref = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ref)


def model(A, means):
    means = np.asarray(means, dtype=float)
    covs = np.broadcast_to(0.01 * np.eye(means.shape[1]), (len(means),) + (means.shape[1],) * 2)
    return SimpleNamespace(transmat_=np.asarray(A, float), means_=means, covariances_=covs.copy())


def line_means(n):
    return np.stack([np.arange(n, dtype=float), np.zeros(n)], axis=1)


def planner(A, means, finals, m, h=0, method="greedy", history=()):
    p = PathPlanner(
        model(A, means),
        finals,
        n_demos=1,
        method=method,
        n_candidates=m,
        n_history=h,
        distance_scale=np.ones(np.asarray(means).shape[1]),
    )
    p.reset(history=history)
    return p


def decide(A, means, finals, m, sc, h=0, history=(), method="greedy"):
    p = planner(A, means, finals, m, h=h, method=method, history=history)
    return p.next_state(np.asarray(means, float)[sc])


def test_eq6_eq7():
    assert (path_consideration_size(48, 5), history_size(48, 5)) == (7, 10)
    assert (path_consideration_size(82, 5), history_size(82, 5)) == (14, 17)
    assert (path_consideration_size(35, 5), history_size(35, 5)) == (4, 7)
    assert (path_consideration_size(6, 5), history_size(6, 5)) == (1, 2)  # clamped: ceil(1.2) - 3 < 1
    assert path_consideration_size(20, 5) == 1
    p = PathPlanner(model(np.eye(48), np.random.default_rng(0).normal(size=(48, 3))), [47], 5)
    assert (p.m, p.h) == (7, 10)


def test_eq5_current_state_is_the_most_likely_gaussian():
    rng = np.random.default_rng(1)
    n, d = 12, 9
    means = rng.normal(size=(n, d))
    covs = []
    for _ in range(n):
        b = rng.normal(size=(d, d))
        covs.append(b @ b.T / d + 0.1 * np.eye(d))
    mdl = SimpleNamespace(transmat_=np.eye(n), means_=means, covariances_=np.asarray(covs))
    p = PathPlanner(mdl, [n - 1], 3)
    for _ in range(200):
        x = rng.normal(size=d) * 2
        logp = [multivariate_normal(means[i], covs[i]).logpdf(x) for i in range(n)]
        assert p.current_state(x) == int(np.argmax(logp))
    far = np.full(d, 1e6)  # far away: still a state, never NaN
    assert 0 <= p.current_state(far) < n
    with pytest.raises(ValueError, match="finite"):
        p.current_state(np.full(d, np.nan))


def test_criterion1_paths_must_reach_a_final_state():
    A = np.zeros((6, 6))
    A[0, 1], A[0, 2] = 0.6, 0.4
    A[1, 3] = A[3, 4] = A[4, 5] = A[2, 5] = A[5, 5] = 1.0
    # via 1: 0-1-3-4-5, score 4 / 0.6 = 6.67; via 2: 0-2-5, score 2 / 0.4 = 5
    assert decide(A, line_means(6), [5], m=2, sc=0) == 2
    assert ref.greedy_decision(0, A, line_means(6), [5], [], 2)[0] == 2
    assert ref.greedy_decision(0, A, line_means(6), [5], [], 2, use1=False)[0] == 1


def test_criterion2_follows_the_best_of_m_candidates():
    A = np.zeros((7, 7))
    A[0, 1], A[0, 2], A[0, 3] = 0.5, 0.3, 0.2
    A[1, 4] = A[4, 5] = A[5, 6] = 1.0  # via 1: length 4 -> 8.0
    A[2, 6] = 1.0  # via 2: length 2 -> 6.67
    A[3, 6] = 1.0  # via 3: length 2 -> 10, only seen with M = 3
    means = line_means(7)
    assert decide(A, means, [6], m=3, sc=0) == 2
    assert ref.greedy_decision(0, A, means, [6], [], 3, use2=False)[0] == 1
    # inside a path the most probable candidate is followed even when another one is final
    B = np.zeros((6, 6))
    B[0, 1] = 1.0
    B[1, 2], B[1, 5] = 0.7, 0.3
    B[2, 3] = B[3, 4] = B[4, 5] = 1.0
    p = planner(B, line_means(6), [5], m=2)
    p.next_state(line_means(6)[0])
    assert p.last_decision_.length == 5  # 0-1-2-3-4-5, not 0-1-5


def test_criterion3_states_of_the_current_path_are_skipped():
    A = np.zeros((5, 5))
    A[0, 1], A[0, 2] = 0.6, 0.4
    A[1, 0], A[1, 4] = 0.9, 0.1  # the best way out of 1 leads back to 0
    A[2, 3] = A[3, 4] = 1.0
    means = line_means(5)
    # with criterion 3: 0-1-4, 2 / 0.6; via 2: 0-2-3-4, 3 / 0.4
    assert decide(A, means, [4], m=2, sc=0) == 1
    assert ref.greedy_decision(0, A, means, [4], [], 2, use3=False, max_depth=6)[0] != 1


def test_criterion4_states_in_the_history_are_skipped():
    A = np.zeros((5, 5))
    A[0, 1], A[0, 2] = 0.6, 0.4
    A[1, 4] = A[2, 3] = A[3, 4] = 1.0
    means = line_means(5)
    assert decide(A, means, [4], m=2, sc=0, h=3) == 1
    assert decide(A, means, [4], m=2, sc=0, h=3, history=[1]) == 2
    assert ref.greedy_decision(0, A, means, [4], [1], 2)[0] == 2
    assert ref.greedy_decision(0, A, means, [4], [1], 2, use4=False)[0] == 1


def test_criterion5_dead_ends_continue_through_the_nearest_state():
    A = np.zeros((6, 6))
    A[0, 1], A[0, 2] = 0.6, 0.4
    A[1, 1] = 1.0  # dead end: no way out of 1 above the threshold
    A[2, 3] = A[3, 4] = A[4, 5] = 1.0
    means = np.array([[0, 0], [5, 0], [0, 1], [0, 2], [0, 3], [5.5, 0]], float)  # 5 is next to 1
    # with criterion 5: 0-1-5 through the filler, 2 / 0.6; without: only 0-2-3-4-5, 4 / 0.4
    assert decide(A, means, [5], m=2, sc=0) == 1
    assert ref.greedy_decision(0, A, means, [5], [], 2, use5=False)[0] == 2


def test_eq8_filler_probabilities_and_threshold():
    A = np.zeros((6, 6))
    A[0, 3] = 0.5
    A[0, 4] = 0.0009  # below the threshold: replaced
    means = line_means(6)
    p = planner(A, means, [5], m=4)
    idx = np.empty(4, np.int64)
    prob = np.empty(4)
    excluded = np.zeros(6, np.bool_)
    n = _kernels.candidates(0, p.transmat, p._order_prob, p._order_dist, excluded, 4, 1e-3, 0, idx, prob)
    assert n == 4
    np.testing.assert_array_equal(idx, [3, 1, 2, 4])
    np.testing.assert_allclose(prob, [0.5, 0.004, 0.003, 0.002])


def test_history_holds_h_states_without_finals():
    n = 8
    A = np.zeros((n, n))
    for i in range(n - 1):
        A[i, i + 1] = 1.0
    p = planner(A, line_means(n), [n - 1], m=1, h=3)
    means = line_means(n)
    visited = [p.next_state(means[i]) for i in range(n - 1)]
    assert visited == list(range(1, n))
    assert p.history == [4, 5, 6]
    assert p.next_state(means[n - 1]) == n - 1  # at a final state: stay
    assert n - 1 not in p.history


def random_graph(rng, n, density=0.35):
    A = rng.random((n, n)) * (rng.random((n, n)) < density)
    A[rng.random((n, n)) < 0.1] = 5e-4  # some transitions below the threshold
    A /= np.maximum(A.sum(axis=1, keepdims=True), 1e-12)
    return A


def random_problem(rng):
    """A random planning problem: n states, transitions (n, n), 2-D means and one or two final states."""
    n = int(rng.integers(4, 9))
    A = random_graph(rng, n)
    means = rng.normal(size=(n, 2))
    finals = rng.choice(n, size=int(rng.integers(1, 3)), replace=False)
    return n, A, means, finals


def test_greedy_matches_the_spec_literal_reference_on_random_graphs():
    rng = np.random.default_rng(7)
    for _ in range(150):
        n, A, means, finals = random_problem(rng)
        sc = int(rng.choice(np.setdiff1d(np.arange(n), finals)))
        hist = [int(s) for s in rng.choice(np.setdiff1d(np.arange(n), finals), size=rng.integers(0, 3))]
        m = int(rng.integers(1, 4))
        p = planner(A, means, finals, m=m, h=5, history=hist)
        want, want_score = ref.greedy_decision(sc, A, means, finals, hist, m, max_depth=n + 1)
        got = p.plan(sc)
        assert got.next == (sc if want is None else want)
        if want is not None:
            assert got.score == pytest.approx(want_score)


def test_exact_matches_brute_force_shortest_paths():
    rng = np.random.default_rng(11)
    for _ in range(150):
        n, A, means, finals = random_problem(rng)
        sc = int(rng.choice(np.setdiff1d(np.arange(n), finals)))
        hist = [int(s) for s in rng.choice(np.setdiff1d(np.arange(n), finals), size=rng.integers(0, 3))]
        m = int(rng.integers(1, 4))
        got = planner(A, means, finals, m=m, h=5, method="exact", history=hist).plan(sc)
        want, want_score = ref.exact_decision(sc, A, means, finals, hist, m)
        assert got.next == (sc if want is None else want)
        if want is not None:
            assert got.score == pytest.approx(want_score)


def hmm_tree(rng, branch_lengths):
    """The HMM tree of key-point chains: root 0, one chain per demonstration, chains far apart.

    Gaps grow along each chain and M - 1 dead-end states sit next to each chain's first state, so that the
    nearest-state fillers of criterion 5 always lead backwards: following the chain is a shortest path.
    """
    m = len(branch_lengths)
    n = 1 + sum(branch_lengths) + m * (m - 1)
    A = np.zeros((n, n))
    means = np.zeros((n, 2))
    finals = []
    k = 1
    p_first = rng.dirichlet(np.ones(m))
    for b, length in enumerate(branch_lengths):
        A[0, k] = p_first[b]
        for q in range(length):
            s = k + q
            means[s] = (1e3 * (b + 1), 2.0**q - 1.0)
            if q + 1 < length:
                A[s, s], A[s, s + 1] = 0.8, 0.2
            else:
                A[s, s] = 1.0
        finals.append(k + length - 1)
        k += length
    for b in range(m):
        for q in range(m - 1):
            means[k] = (1e3 * (b + 1) + 0.05 * (q + 1), -0.05 * (q + 1))
            k += 1
    return A, means, finals


def test_greedy_equals_exact_on_hmm_trees_where_greedy_is_optimal():
    rng = np.random.default_rng(5)
    optimal = 0
    for _ in range(60):
        lengths = list(rng.integers(1, 7, size=int(rng.integers(2, 5))))
        A, means, finals = hmm_tree(rng, lengths)
        m = len(lengths)
        # greedy is optimal when, for every first candidate, its path is a shortest one (brute force)
        gp = ref.greedy_paths(0, A, means, finals, [], m, max_depth=len(A) + 1)
        ep = ref.exact_paths(0, A, means, finals, [], m)
        if gp != ep:
            continue
        optimal += 1
        g = planner(A, means, finals, m=m).plan(0)
        e = planner(A, means, finals, m=m, method="exact").plan(0)
        assert (g.next, g.length) == (e.next, e.length)
        assert g.score == pytest.approx(e.score)
        want = min(range(m), key=lambda b: lengths[b] / A[0, 1 + sum(lengths[:b])])
        assert g.next == 1 + sum(lengths[:want])
    assert optimal >= 50


def test_exact_finds_a_shorter_path_where_greedy_does_not():
    A = np.zeros((6, 6))
    A[0, 1] = 1.0
    A[1, 2], A[1, 5] = 0.7, 0.3
    A[2, 3] = A[3, 4] = A[4, 5] = 1.0
    g = planner(A, line_means(6), [5], m=2).plan(0)
    e = planner(A, line_means(6), [5], m=2, method="exact").plan(0)
    assert g.next == e.next == 1
    assert (g.length, e.length) == (5, 2)


def test_no_path_keeps_the_current_state():
    A = np.zeros((3, 3))
    A[0, 1] = 1.0
    p = planner(A, line_means(3), [2], m=1, h=2, history=[1])
    # 1 is in the history, and the filler of 0 is its nearest allowed state 2, final: still reachable
    assert p.plan(0).next == 2
    with pytest.raises(ValueError, match="method"):
        PathPlanner(model(A, line_means(3)), [2], 1, method="dijkstra")
    with pytest.raises(ValueError, match="final_states"):
        PathPlanner(model(A, line_means(3)), [3], 1)


def test_every_final_excluded_is_no_path():
    # Graphs where both searches find a path; with each final state in the history (remembered as failed)
    # both answer "no path" (the greedy search now before searching, as its exhausted search did after).
    rng = np.random.default_rng(11)
    with_path = 0
    for _ in range(100):
        n, A, means, finals = random_problem(rng)
        finals = [int(f) for f in finals]
        sc = int(rng.choice(np.setdiff1d(np.arange(n), finals)))
        m = int(rng.integers(1, 4))
        for method in ("greedy", "exact"):
            p = planner(A, means, finals, m=m, h=n, method=method)
            with_path += bool(np.isfinite(p.plan(sc).score))
            for f in finals:
                p.remember(f)
            got = p.plan(sc)
            assert (got.next, got.score, got.length) == (sc, np.inf, 0)
    assert with_path > 100


def test_decide_is_plan_then_commit():
    rng = np.random.default_rng(5)
    for _ in range(50):
        n, A, means, finals = random_problem(rng)
        one, two = planner(A, means, finals, m=2, h=4), planner(A, means, finals, m=2, h=4)
        for sc in rng.integers(0, n, size=6):
            want = one.decide(int(sc))
            assert two.commit(two.plan(int(sc))) == want
            assert two.history == one.history and two.last_decision_ == one.last_decision_


def test_leaving_a_final_state_searches_the_other_finals():
    A = np.zeros((5, 5))
    A[0, 1], A[0, 2] = 0.5, 0.5
    A[1, 1] = A[2, 3] = A[3, 3] = 1.0
    A[2, 2] = 0.0
    means = line_means(5)
    p = planner(A, means, [1, 3], m=1, h=3)
    assert p.plan(1).next == 1 and p.plan(1).length == 0
    away = p.plan(1, leave_final=True)
    assert away.next != 1 and away.length >= 1 and np.isfinite(away.score)
    p.remember(3)
    assert 3 in p.history
    p.forget_finals()
    assert 3 not in p.history


def test_dead_end_filling_keeps_learned_transitions_alone():
    A = 0.97 * np.eye(5)
    A[0, 1] = A[1, 2] = A[2, 3] = A[3, 4] = 0.03
    A[4, 4] = 1.0
    means = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [0.5, 0.1]], float)  # final 4 next to 0
    # with a large M (many states), the first filler's 0.001 M outbids the chain: 1 / 0.04 < 4 / 0.03
    always = planner(A, means, [4], m=40).plan(0)
    assert always.next == 4 and always.length == 1
    p = PathPlanner(
        model(A, means), [4], 1, n_candidates=40, n_history=0, distance_scale=np.ones(2), fill="dead_end"
    )
    chained = p.plan(0)
    assert chained.next == 1 and chained.length == 4
    idx, prob = np.empty(2, np.int64), np.empty(2)
    excluded = np.zeros(5, np.bool_)
    n = _kernels.candidates(1, p.transmat, p._order_prob, p._order_dist, excluded, 2, 1e-3, 1, idx, prob)
    assert n == 1 and idx[0] == 2
    excluded[2] = True  # blocked: now a dead end, filled by the nearest states
    n = _kernels.candidates(1, p.transmat, p._order_prob, p._order_dist, excluded, 2, 1e-3, 1, idx, prob)
    assert n == 2 and set(idx[:n]) == {0, 4}
    np.testing.assert_allclose(prob, [0.002, 0.001])
    with pytest.raises(ValueError, match="fill"):
        PathPlanner(model(A, means), [4], 1, fill="never")


def test_decision_says_whether_its_first_transition_is_learned_or_replaced():
    # A long-dwelling state 0 (self-transition 0.99, learned exit 0.01 to 1, then 1-2-3 to the final 3) next
    # to a final 4 it has no transition to. With M = 30 the nearest replacement, 4, gets 0.001 (30 - 0) = 0.03
    # (Eq. 8) and a path of one transition: score 1 / 0.03 = 33 against 3 / 0.01 = 300 for the learned exit
    # (Eq. 9).
    A = np.zeros((5, 5))
    A[0, 0], A[0, 1] = 0.99, 0.01
    A[1, 2] = A[2, 3] = 1.0
    A[3, 3] = A[4, 4] = 1.0
    means = np.array([[0, 0], [3, 0], [6, 0], [9, 0], [0, 1]], float)
    p = planner(A, means, [3, 4], m=30)
    d = p.plan(0)
    assert (d.next, d.replaced) == (4, True)
    assert d.first_probability == pytest.approx(0.03) and d.score == pytest.approx(1 / 0.03)
    # With the paper's few candidates per state (M = 1 here) the learned exit is taken.
    d = planner(A, means, [3, 4], m=1).plan(0)
    assert (d.next, d.replaced, d.length) == (1, False, 3)
    assert d.first_probability == pytest.approx(0.01) and d.score == pytest.approx(300.0)
