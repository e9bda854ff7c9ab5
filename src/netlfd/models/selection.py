"""Choosing the number of states by an information criterion."""

from __future__ import annotations

from collections.abc import Callable, Iterable


def select_n_states(
    model_factory: Callable[[int], object],
    X,
    candidates: Iterable[int],
    criterion: str = "bic",
    sample_weight=None,
    frames=None,
) -> tuple[object, dict[int, float]]:
    """Fit one model per candidate number of states and keep the one with the lowest criterion.

    Parameters
    ----------
    model_factory : callable ``n_states -> unfitted model``
    X : demonstrations, as for ``fit``
    candidates : iterable of int
    criterion : {"bic", "aic"}
    sample_weight : as for ``fit``
    frames : list of per-demonstration frame lists, for the task-parameterized models

    Returns
    -------
    best : the fitted model with the lowest criterion
    scores : dict ``n_states -> criterion value``
    """
    if criterion not in ("bic", "aic"):
        raise ValueError(f"criterion must be 'bic' or 'aic', got {criterion!r}")
    scores: dict[int, float] = {}
    best, best_score = None, float("inf")
    for n in candidates:
        args = (X,) if frames is None else (X, frames)
        model = model_factory(int(n)).fit(*args, sample_weight=sample_weight)
        scores[int(n)] = float(getattr(model, criterion)(*args))
        if scores[int(n)] < best_score:
            best, best_score = model, scores[int(n)]
    if best is None:
        raise ValueError("candidates is empty")
    return best, scores
