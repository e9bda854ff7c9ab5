"""The insertion trial benchmark runs the trial as the study does: a short trial through it (its timing is
not checked here, only that the bench still calls the study's code as it is)."""

from __future__ import annotations

import importlib
from pathlib import Path


def test_the_insertion_trial_bench_runs_a_short_trial(monkeypatch):
    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1]))
    bench = importlib.import_module("benchmarks.bench_insertion_trials")
    total, loop, simulated = bench._trial("plug", bench._model("plug"), 0.1)
    assert simulated > 0.09 and 0.0 < loop <= total
