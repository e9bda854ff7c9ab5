"""Timing helpers shared by the benchmarks."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_time(fn: Callable[[], object], repeat: int = 5, number: int = 1) -> float:
    """Best wall time of ``number`` calls of ``fn`` over ``repeat`` rounds, in seconds per call."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - start) / number)
    return best


def report(name: str, ours: float, reference: float, unit: str = "s") -> None:
    """Print one benchmark line: ``name: ours X, reference Y, ratio Y/X``."""
    print(f"{name}: ours {ours:.4g} {unit}, reference {reference:.4g} {unit}, ratio {reference / ours:.2f}")
