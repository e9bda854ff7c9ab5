"""The letter study's state-count search, reproduction coverage and relative reductions."""

import numpy as np
import pytest

from netlfd.envs.writing import WritingTask
from netlfd.studies.letter.analysis import reductions
from netlfd.studies.letter.learning import StateSearch, fit_whsmm, is_interior
from netlfd.studies.letter.units import coverage


def _segments(rng, n_demos=3, per=60):
    """Demonstrations that visit three well-separated 2-D regions in order."""
    centres = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0]])
    return [
        np.concatenate([c + 0.3 * rng.standard_normal((per, 2)) for c in centres]) for _ in range(n_demos)
    ]


def test_search_widens_until_an_interior_minimum_and_stops():
    seqs = _segments(np.random.default_rng(0))
    ones = [np.ones(len(s)) for s in seqs]
    search = StateSearch(start=1, step=1, stop=9, patience=2)
    model, scores = fit_whsmm(seqs, ones, search, n_iter=30, random_state=0)
    best = min(scores, key=scores.get)
    assert model.n_states == best == 3
    assert sorted(scores) == list(range(1, best + search.patience + 1))  # stopped after two rises
    assert is_interior(scores)
    assert not is_interior({4: 1.0, 8: 2.0, 12: 3.0}) and not is_interior({4: 3.0, 8: 2.0, 12: 1.0})
    with pytest.raises(ValueError):
        StateSearch(start=5, stop=4)


def test_coverage_of_the_letter():
    task = WritingTask()
    ref, f = task.reference(400)
    assert coverage(task, ref, f) == pytest.approx(1.0)
    half = ref[: len(ref) // 2]
    # half the letter, plus the 5 mm reach of its last point along the rest
    assert coverage(task, half, f[: len(ref) // 2]) == pytest.approx(0.5 + 5e-3 / task.arc_length, abs=0.01)
    assert coverage(task, ref, np.zeros(len(ref))) == 0.0  # nothing written on the paper
    assert coverage(task, ref + [0.01, 0, 0], f) < 0.5  # 1 cm off: beyond the 5 mm radius


def test_reductions_against_no_weight_with_and_without_failed():
    rows = []
    for p, (nw, w, failed) in enumerate([(2.0, 1.0, False), (4.0, 3.0, False), (10.0, 1.0, True)]):
        rows.append({"experiment": "c", "participant": p, "method": "no_weight", "e": nw, "failed": False})
        rows.append({"experiment": "c", "participant": p, "method": "hssim", "e": w, "failed": failed})
    red = reductions(rows, "c", "e", ["no_weight", "hssim"])
    assert red["failed_participants"] == [2]
    assert red["all"]["hssim"]["mean"] == pytest.approx(100 * (16 / 3 - 5 / 3) / (16 / 3))
    assert red["all"]["hssim"]["median"] == pytest.approx(100 * (4 - 1) / 4)
    assert red["without_failed"]["hssim"]["mean"] == pytest.approx(100 * (3 - 2) / 3)
