"""Key points on synthetic polylines with known corners, the distance rule and the mandatory points."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from netlfd.online.keypoints import angle_candidates, extract_keypoints


def polyline(vertices, n_per_segment=10):
    """Dense samples on straight segments between vertices; each vertex is itself a sample."""
    vertices = np.asarray(vertices, dtype=float)
    out = [vertices[0]]
    for a, b in zip(vertices[:-1], vertices[1:], strict=True):
        for s in np.linspace(0.0, 1.0, n_per_segment + 1)[1:]:
            out.append(a + s * (b - a))
    return np.asarray(out)


def brute_force_candidates(x, angle_deg, ties=False):
    """Angle test by an explicit loop over samples and variable pairs with atan2.

    With ``ties``, also the samples whose angle equals the threshold to within 1e-6 deg in some pair
    (rounding decides those in any implementation, the reference's included).
    """
    T, D = x.shape
    out = np.zeros(T, dtype=bool)
    tie = np.zeros(T, dtype=bool)
    for t in range(1, T - 1):
        for u in range(D):
            for v in range(D):
                if u == v:
                    continue
                a = (x[t, u] - x[t - 1, u], x[t, v] - x[t - 1, v])
                b = (x[t + 1, u] - x[t, u], x[t + 1, v] - x[t, v])
                if math.hypot(*a) <= 1e-12 or math.hypot(*b) <= 1e-12:
                    continue
                ang = abs(math.atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1]))
                if abs(math.degrees(ang) - angle_deg) <= 1e-6:
                    tie[t] = True
                elif math.degrees(ang) > angle_deg:
                    out[t] = True
    return (out, tie & ~out) if ties else out


def test_corners_of_axis_aligned_polylines_are_the_exact_key_point_set():
    # right-angle corners survive any per-axis normalisation; the corner vertices are samples 10, 20, 30
    d0 = polyline([(0, 0, 0), (1, 0, 0), (1, 1, 0), (1, 1, 1), (2, 1, 1)])
    d1 = polyline([(0, 0, 0), (0, 0, 1), (0, 2, 1), (1, 2, 1)])
    kp = extract_keypoints([d0, d1], angle_deg=45.0, min_distance=0.0)
    got = {(int(m), int(t)) for m, t in zip(kp.demo, kp.index, strict=True)}
    expected = {(0, 0), (0, 40), (1, 30), (0, 10), (0, 20), (0, 30), (1, 10), (1, 20)}
    assert got == expected
    assert kp.n_points == len(expected)
    np.testing.assert_array_equal(kp.points[kp.demo == 1][kp.index[kp.demo == 1] == 20][0], [0, 2, 1])
    np.testing.assert_array_equal(kp.final_states, [1, 2])
    assert kp.is_final.sum() == 2 and kp.n_demos == 2


def test_angle_threshold_is_a_strict_direction_change():
    # a 30 degree turn and a 60 degree turn (both variables have l_norm = 1)
    turn30 = (0.5 + math.cos(math.radians(30)) * 0.5, math.sin(math.radians(30)) * 0.5)
    d = polyline([(0, 0), (0.5, 0), turn30])
    d = np.vstack([d, polyline([turn30, (turn30[0], 1.0), (-1.0, 1.0)])[1:]])
    d = np.vstack([d, [[-1.0, -1.0]]])
    d[:, 0] /= np.abs(d[:, 0]).max()
    d[:, 1] /= np.abs(d[:, 1]).max()
    c45 = np.flatnonzero(angle_candidates(d, 45.0))
    c20 = np.flatnonzero(angle_candidates(d, 20.0))
    assert 10 not in c45 and 10 in c20
    assert set(c45) <= set(c20)
    np.testing.assert_array_equal(angle_candidates(d, 45.0), brute_force_candidates(d, 45.0))


def test_a_corner_seen_in_only_one_variable_pair_is_found():
    # straight in (x, y) and (x, z) ... except the turn in the (y, z) plane at sample 10
    d = polyline([(0, 0, 0), (0, 1, 0), (0, 1, 1)])
    d[:, 0] = np.linspace(0, 1, len(d))  # x moves uniformly: every (x, .) projection bends less
    cand = np.flatnonzero(angle_candidates(d, 60.0))
    np.testing.assert_array_equal(cand, [10])


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(3, 12), st.integers(2, 4)), elements=st.floats(-1, 1)))
def test_angle_test_matches_a_brute_force_loop(x):
    expected, tie = brute_force_candidates(x, 45.0, ties=True)
    got = angle_candidates(x, 45.0)
    np.testing.assert_array_equal(got[~tie], expected[~tie])


def test_an_exact_threshold_angle_is_a_tie_either_answer_may_take():
    # the case hypothesis found: a 45 deg turn in the (0, 1) projection, decided by rounding
    x = np.array([[-1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]])
    expected, tie = brute_force_candidates(x, 45.0, ties=True)
    assert tie[1] and not expected[1]


def test_distance_rule_keeps_a_candidate_only_far_from_all_kept_points():
    # zigzag whose corners are 0.1 apart along x (normalised: x / 2); start (0,0), final (2, 0)
    verts = [(0.0, 0.0)]
    for k in range(1, 20):
        verts.append((0.1 * k, 0.5 if k % 2 else 0.0))
    verts.append((2.0, 0.0))
    d = polyline(verts, n_per_segment=4)
    kp = extract_keypoints([d], angle_deg=45.0, min_distance=0.3)
    z = kp.points / kp.scale
    # independent scan: corners in time order, kept when farther than 0.3 from start, final and kept ones
    corners = np.asarray(verts[1:-1]) / kp.scale
    kept = [np.array(verts[0]) / kp.scale, np.array(verts[-1]) / kp.scale]
    for c in corners:
        if all(np.linalg.norm(c - k) > 0.3 for k in kept):
            kept.append(c)
    assert kp.n_points == len(kept) < 21
    np.testing.assert_allclose(z, np.asarray(kept), atol=1e-12)
    for i in range(kp.n_points):
        for j in range(i):
            assert np.linalg.norm(z[i] - z[j]) > 0.3


def test_mandatory_points_are_kept_whatever_their_distance():
    rng = np.random.default_rng(3)
    demos = []
    for _ in range(4):
        t = np.linspace(0, 1, 80)[:, None]
        demos.append(np.hstack([t, np.sin(3 * t), np.zeros_like(t)]) + 1e-3 * rng.normal(size=(80, 3)))
    demos[2][-1] = demos[1][-1]  # two identical final samples
    kp = extract_keypoints(demos, angle_deg=45.0, min_distance=0.3)
    np.testing.assert_array_equal(kp.points[0], demos[0][0])
    for m, d in enumerate(demos):
        np.testing.assert_array_equal(kp.points[kp.final_states[m]], d[-1])
    assert kp.final_states.tolist() == [1, 2, 3, 4]
    z = kp.points / kp.scale
    for i in range(5, kp.n_points):  # every non-mandatory key point respects Eq. 4 to all others
        others = np.delete(z, i, axis=0)
        assert np.all(np.linalg.norm(others - z[i], axis=1) > 0.3)
    # variable 2 is ~0 everywhere but not exactly; a variable that is exactly zero gets scale 1
    demos[0][:, 2] = 0.0
    for d in demos:
        d[:, 2] = 0.0
    assert extract_keypoints(demos).scale[2] == 1.0


def test_chains_start_at_the_common_first_state_and_follow_time():
    d0 = polyline([(0, 0), (1, 0), (1, 1)])
    d1 = polyline([(0, 0), (0, -1), (-1, -1)])
    kp = extract_keypoints([d0, d1], min_distance=0.0)
    for m in range(2):
        chain = kp.chain(m)
        assert chain[0] == 0 and chain[-1] == kp.final_states[m]
        assert np.all(np.diff(kp.index[chain[1:]]) > 0)


def test_bad_input_names_the_demonstration():
    good = np.zeros((5, 3))
    with pytest.raises(ValueError, match="demonstration 1 has 2 variables"):
        extract_keypoints([good, np.zeros((5, 2))])
    bad = good.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="demonstration 1 has a non-finite value at sample 3"):
        extract_keypoints([good, bad])
    with pytest.raises(ValueError, match="at least one"):
        extract_keypoints([])
