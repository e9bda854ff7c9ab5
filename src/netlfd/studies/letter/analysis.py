"""Statistics of the study: relative reductions, ANOVA, Tukey HSD, paired tests, demo correlations."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from netlfd.studies.letter.config import METHODS, WEIGHT_METRICS, LetterStudyConfig
from netlfd.studies.runner import write_csv

# -- statistics and report -----------------------------------------------------------------------------
MEASURES = {"position_rmse_cm": "position RMSE (cm)", "force_rmse_n": "force RMSE (N)"}


def _methods_of(rows: list[dict], experiment: str) -> list[str]:
    present = {r["method"] for r in rows if r["experiment"] == experiment}
    return [m for m in METHODS if m in present]


def reductions(rows: list[dict], experiment: str, measure: str, methods: list[str]) -> dict:
    """Relative reduction of each method's error against No-Weight, % (positive = lower error).

    ``mean``: of the mean error over participants; ``median``: of the median error; both also
    ``without_failed``: leaving out every participant with a failed reproduction in this experiment (any
    method), so that the comparison stays paired. ``failed``: those participants.
    """
    mine = [r for r in rows if r["experiment"] == experiment]
    failed = sorted({r["participant"] for r in mine if r.get("failed") in (True, "True")})
    out: dict = {"failed_participants": failed}
    for key, keep in (("all", lambda r: True), ("without_failed", lambda r: r["participant"] not in failed)):
        vals = {m: [r[measure] for r in mine if r["method"] == m and keep(r)] for m in methods}
        base = vals.get("no_weight", [])
        out[key] = {}
        if not base:
            continue
        for m in methods:
            if m == "no_weight" or not vals[m]:
                continue
            out[key][m] = {
                stat: 100.0 * (f(base) - f(vals[m])) / f(base)
                for stat, f in (("mean", np.mean), ("median", np.median))
            }
    return out


def analyse(cfg: LetterStudyConfig, records: list[dict], rows: list[dict]) -> dict:
    """Per experiment and measure: relative reductions against No-Weight (mean and median, with and without
    failed reproductions), method means and standard deviations, ANOVA, Tukey pairs, paired tests; the
    numbers of states and whether their BIC minimum was interior; for constant delay, the correlation of
    demonstration errors with the raw metrics (Fig. 4)."""
    from scipy.stats import pearsonr

    from netlfd.studies.stats import one_way_anova, tukey_hsd

    result: dict = {}
    for experiment in cfg.experiments:
        methods = _methods_of(rows, experiment)
        exp: dict = {"methods": methods}
        for measure in MEASURES:
            groups = {
                m: [r[measure] for r in rows if r["experiment"] == experiment and r["method"] == m]
                for m in methods
            }
            entry: dict = {
                "summary": {
                    m: {
                        "mean": float(np.mean(v)),
                        "std": float(np.std(v, ddof=1)) if len(v) > 1 else 0.0,
                        "n": len(v),
                    }
                    for m, v in groups.items()
                }
            }
            testable = {m: v for m, v in groups.items() if len(v) >= 2}
            if len(testable) >= 2:
                entry["anova"] = asdict(one_way_anova(testable))
                entry["tukey"] = [asdict(p) | {"significant": p.significant} for p in tukey_hsd(testable)]
            entry["reductions"] = reductions(rows, experiment, measure, methods)
            if "no_weight" in groups:
                entry["paired"] = _paired_against_no_weight(rows, experiment, measure, methods)
                base = entry["summary"]["no_weight"]["mean"]
                entry["improvement_pct"] = {
                    m: 100.0 * (base - entry["summary"][m]["mean"]) / base
                    for m in methods
                    if m != "no_weight" and m != "lowest_delay_demo"
                }
            exp[measure] = entry
        if experiment == "constant":
            demos = [
                d
                for rec in records
                if rec["unit"]["experiment"] == "constant"
                for d in rec["result"]["demos"]
            ]
            corr = {}
            for measure in MEASURES:
                corr[measure] = {}
                for metric in WEIGHT_METRICS:
                    pairs = [(d["raw"][metric], d[measure]) for d in demos if d["raw"][metric] is not None]
                    x, y = np.array(pairs, dtype=float).T if pairs else (np.array([]), np.array([]))
                    ok = len(x) > 2 and np.ptp(x) > 0 and np.ptp(y) > 0
                    corr[measure][metric] = float(pearsonr(x, y).statistic) if ok else None
            exp["demo_correlation"] = corr
            exp["demo_error_by_delay"] = {
                f"{d:g}": {
                    measure: float(np.mean([x[measure] for x in demos if abs(x["delay_s"] - d) < 1e-9]))
                    for measure in MEASURES
                }
                for d in sorted({round(x["delay_s"], 6) for x in demos})
            }
        units = [rec for rec in records if rec["unit"]["experiment"] == experiment]
        bics = [rec["result"].get("bic") for rec in units if rec["result"].get("bic")]
        exp["states"] = {
            kind: {
                "chosen": [
                    int(r[f"n_states_{kind}"])
                    for r in rows
                    if r["experiment"] == experiment and r["method"] == "no_weight"
                ],
                "interior": [bool(b[f"interior_{kind}"]) for b in bics],
            }
            for kind in ("motion", "force")
        }
        exp["failed"] = [
            {"participant": r["participant"], "method": r["method"]}
            for r in rows
            if r["experiment"] == experiment and r.get("failed") in (True, "True")
        ]
        result[experiment] = exp
    return result


def _paired_against_no_weight(rows: list[dict], experiment: str, measure: str, methods: list[str]) -> dict:
    """Wilcoxon signed-rank test of each method against No-Weight, paired by participant."""
    from netlfd.studies.stats import paired_wilcoxon

    def by_participant(method: str) -> dict[int, float]:
        return {
            r["participant"]: r[measure]
            for r in rows
            if r["experiment"] == experiment and r["method"] == method
        }

    base = by_participant("no_weight")
    out = {}
    for m in methods:
        if m == "no_weight":
            continue
        other = by_participant(m)
        common = sorted(set(base) & set(other))
        if len(common) >= 5:
            res = paired_wilcoxon([other[p] for p in common], [base[p] for p in common])
            out[m] = asdict(res)
    return out


def write_stats(out: Path, analysis: dict) -> Path:
    """``stats.csv``: one row per method summary, ANOVA and Tukey pair."""
    rows = []
    for experiment, exp in analysis.items():
        for measure in MEASURES:
            entry = exp[measure]
            for m, s in entry["summary"].items():
                rows.append(
                    {
                        "experiment": experiment,
                        "measure": measure,
                        "test": "summary",
                        "a": m,
                        "b": "",
                        "statistic": s["mean"],
                        "std": s["std"],
                        "n": s["n"],
                        "pvalue": "",
                        "df": "",
                    }
                )
            if "anova" in entry:
                a = entry["anova"]
                rows.append(
                    {
                        "experiment": experiment,
                        "measure": measure,
                        "test": "anova",
                        "a": "",
                        "b": "",
                        "statistic": a["statistic"],
                        "std": "",
                        "n": "",
                        "pvalue": a["pvalue"],
                        "df": f"{a['df_between']},{a['df_within']}",
                    }
                )
                for p in entry["tukey"]:
                    rows.append(
                        {
                            "experiment": experiment,
                            "measure": measure,
                            "test": "tukey",
                            "a": p["a"],
                            "b": p["b"],
                            "statistic": p["diff"],
                            "std": "",
                            "n": "",
                            "pvalue": p["pvalue"],
                            "df": "",
                        }
                    )
    path = out / "stats.csv"
    return write_csv(path, rows)
