"""Statistics of the studies: one-way ANOVA, Tukey's honestly significant difference, paired Wilcoxon.

Thin, checked wrappers of :func:`scipy.stats.f_oneway`, :func:`scipy.stats.tukey_hsd` and
:func:`scipy.stats.wilcoxon` that take named
groups and return plain records for reports and CSV files.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

__all__ = ["AnovaResult", "PairedResult", "TukeyPair", "one_way_anova", "paired_wilcoxon", "tukey_hsd"]


@dataclass(frozen=True)
class AnovaResult:
    """One-way ANOVA: ``F(df_between, df_within) = statistic``, p-value ``pvalue``."""

    statistic: float
    pvalue: float
    df_between: int
    df_within: int

    def __str__(self) -> str:
        p = "< 0.001" if self.pvalue < 1e-3 else f"= {self.pvalue:.3f}"
        return f"F({self.df_between}, {self.df_within}) = {self.statistic:.2f}, p {p}"


@dataclass(frozen=True)
class TukeyPair:
    """Tukey HSD comparison of groups ``a`` and ``b``: ``diff = mean(a) - mean(b)``, 95 % interval."""

    a: str
    b: str
    diff: float
    pvalue: float
    ci_low: float
    ci_high: float

    @property
    def significant(self) -> bool:
        """Whether the family-wise 95 % interval excludes 0 (``pvalue < 0.05``)."""
        return self.pvalue < 0.05


def _groups(groups: Mapping[str, Sequence[float]]) -> tuple[list[str], list[np.ndarray]]:
    if len(groups) < 2:
        raise ValueError(f"need at least 2 groups, got {len(groups)}")
    names, arrays = [], []
    for name, values in groups.items():
        arr = np.asarray(values, dtype=float).ravel()
        if arr.size < 2:
            raise ValueError(f"group {name!r} has {arr.size} value(s); each group needs at least 2")
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ValueError(f"group {name!r} has a non-finite value at index {bad[0]}")
        names.append(str(name))
        arrays.append(arr)
    return names, arrays


def one_way_anova(groups: Mapping[str, Sequence[float]]) -> AnovaResult:
    """One-way analysis of variance of named groups (:func:`scipy.stats.f_oneway`).

    Parameters
    ----------
    groups : mapping of str to array_like, shape (n_g,)
        Observations per group (at least 2 groups of at least 2 values).

    Returns
    -------
    AnovaResult
        ``df_between = k - 1``, ``df_within = N - k``.
    """
    names, arrays = _groups(groups)
    res = stats.f_oneway(*arrays)
    n = sum(a.size for a in arrays)
    return AnovaResult(float(res.statistic), float(res.pvalue), len(arrays) - 1, n - len(arrays))


def tukey_hsd(groups: Mapping[str, Sequence[float]], confidence: float = 0.95) -> list[TukeyPair]:
    """All pairwise comparisons with Tukey's HSD (:func:`scipy.stats.tukey_hsd`).

    Parameters
    ----------
    groups : mapping of str to array_like, shape (n_g,)
    confidence : float
        Family-wise confidence level of the intervals.

    Returns
    -------
    list of TukeyPair
        One per unordered pair ``(a, b)`` with ``a`` before ``b`` in ``groups``.
    """
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    names, arrays = _groups(groups)
    res = stats.tukey_hsd(*arrays)
    ci = res.confidence_interval(confidence)
    return [
        TukeyPair(
            names[i],
            names[j],
            float(res.statistic[i, j]),
            float(res.pvalue[i, j]),
            float(ci.low[i, j]),
            float(ci.high[i, j]),
        )
        for i in range(len(names))
        for j in range(i + 1, len(names))
    ]


@dataclass(frozen=True)
class PairedResult:
    """Wilcoxon signed-rank test of paired samples: ``median_diff = median(a - b)``."""

    statistic: float
    pvalue: float
    median_diff: float
    n: int


def paired_wilcoxon(a: Sequence[float], b: Sequence[float]) -> PairedResult:
    """Two-sided Wilcoxon signed-rank test of ``a`` against ``b`` paired by index
    (:func:`scipy.stats.wilcoxon`; exact distribution for small samples without ties).

    Parameters
    ----------
    a, b : array_like, shape (n,)
        Paired observations (e.g. two methods on the same participants), n >= 2.
    """
    _, (x, y) = _groups({"a": a, "b": b})
    if x.size != y.size:
        raise ValueError(f"paired_wilcoxon: a has {x.size} values, b has {y.size}; they must pair up")
    res = stats.wilcoxon(x, y)
    return PairedResult(float(res.statistic), float(res.pvalue), float(np.median(x - y)), int(x.size))
