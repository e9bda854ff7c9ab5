"""Success rates per participant and method, the ANOVA and Tukey HSD over the delayed methods, the
demonstration repeats and the observer error."""

from __future__ import annotations

import numpy as np

from netlfd.studies.rubber_band.config import DELAYED_METHODS, METHODS

__all__ = ["RESULT_COLUMNS", "analyse", "result_rows", "success_rates"]

#: Columns of ``results.csv``, in order.
RESULT_COLUMNS = ("participant", "method", "condition", "trial", "success")


def result_rows(records: list[dict]) -> list[dict]:
    """One row per participant, method, novel configuration and trial (``results.csv``), in unit order."""
    return [{k: row[k] for k in RESULT_COLUMNS} for rec in records for row in rec["result"]["rows"]]


def success_rates(rows: list[dict]) -> dict[str, dict[int, float]]:
    """A participant's success rate per method: its share of successful rows, %.

    Returns
    -------
    dict of method to dict of participant to float
    """
    out: dict[str, dict[int, list[int]]] = {}
    for r in rows:
        out.setdefault(r["method"], {}).setdefault(int(r["participant"]), []).append(int(r["success"]))
    return {m: {p: 100.0 * float(np.mean(v)) for p, v in sorted(ps.items())} for m, ps in out.items()}


def analyse(records: list[dict], rows: list[dict]) -> dict:
    """Everything the report states, as plain data (written to ``analysis.json``).

    Returns
    -------
    dict
        ``rates`` (method -> participant -> %), ``summary`` (method -> mean, sd, n), ``anova`` (over the
        delayed methods present, or None with fewer than 2 participants), ``tukey`` (pairs), ``repeats``
        (per condition: attempts per configuration, demonstrations needing a repeat, configurations left
        undemonstrated), ``observer`` (RMS error of the force estimate, N), ``failures`` (method -> reason ->
        count), ``n_states`` (condition -> chosen numbers of states), ``replay`` (condition -> successes of
        the demonstrations' own attractors replayed), ``training`` (method -> mean success on the training
        configurations, %).
    """
    from netlfd.studies.stats import one_way_anova, tukey_hsd

    rates = success_rates(rows)
    summary = {
        m: {
            "mean": float(np.mean(list(rates[m].values()))),
            "sd": float(np.std(list(rates[m].values()), ddof=1)) if len(rates[m]) > 1 else 0.0,
            "n": len(rates[m]),
        }
        for m in METHODS
        if m in rates
    }
    groups = {m: list(rates[m].values()) for m in DELAYED_METHODS if m in rates}
    anova, tukey = None, []
    if len(groups) >= 2 and all(len(v) >= 2 for v in groups.values()):
        if np.ptp(np.concatenate([np.asarray(v) for v in groups.values()])) > 0:
            res = one_way_anova(groups)
            anova = {
                "F": res.statistic,
                "p": res.pvalue,
                "df_between": res.df_between,
                "df_within": res.df_within,
                "text": str(res),
            }
            tukey = [
                {"a": t.a, "b": t.b, "diff": t.diff, "p": t.pvalue, "significant": t.significant}
                for t in tukey_hsd(groups)
            ]
    repeats: dict[str, dict] = {}
    observer: list[float] = []
    for rec in records:
        for d in rec["result"]["demos"]:
            c = repeats.setdefault(
                d["condition"], {"attempts": [], "repeated": 0, "undemonstrated": [], "demonstrations": 0}
            )
            c["attempts"].append(int(d["attempts"]))
            c["demonstrations"] += 1
            if d["demonstrated"]:
                c["repeated"] += int(d["attempts"] > 1)
                observer.append(float(d["observer_rms_n"]))
            else:
                c["undemonstrated"].append(f"p{rec['unit']['participant']:02d} {d['config']}")
    for c in repeats.values():
        c["repeats_total"] = int(sum(a - 1 for a in c["attempts"]))
        c["mean_attempts"] = float(np.mean(c["attempts"]))
    true_rms = [
        float(d["observer_true_rms_n"]) for r in records for d in r["result"]["demos"] if d["demonstrated"]
    ]
    failures: dict[str, dict[str, int]] = {}
    for rec in records:
        for r in rec["result"]["rows"]:
            if not r["success"]:
                f = failures.setdefault(r["method"], {})
                f[r["reason"]] = f.get(r["reason"], 0) + 1
    replay: dict[str, list[int]] = {}
    training: dict[str, list[float]] = {}
    for rec in records:
        for d in rec["result"]["demos"]:
            if d["demonstrated"] and "replay_success" in d:
                replay.setdefault(d["condition"], []).append(int(d["replay_success"]))
        for m, ok in rec["result"].get("training_success", {}).items():
            training.setdefault(m, []).append(100.0 * float(np.mean(ok)))
    n_states: dict[str, list[int]] = {}
    for rec in records:
        for c, k in rec["result"]["n_states"].items():
            n_states.setdefault(c, []).append(int(k))
    return {
        "rates": {m: {str(p): v for p, v in ps.items()} for m, ps in rates.items()},
        "summary": summary,
        "anova": anova,
        "tukey": tukey,
        "repeats": repeats,
        "observer": {
            "rms_mean_n": float(np.mean(observer)) if observer else None,
            "rms_max_n": float(np.max(observer)) if observer else None,
            "true_force_rms_mean_n": float(np.mean(true_rms)) if true_rms else None,
            "n": len(observer),
        },
        "failures": failures,
        "n_states": n_states,
        "replay": {c: {"success": int(sum(v)), "n": len(v)} for c, v in replay.items()},
        "training": {m: float(np.mean(v)) for m, v in training.items()},
    }
