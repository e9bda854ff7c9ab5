"""The insertion study end to end on a tiny configuration, and the CLI's --quick run."""

from __future__ import annotations

import csv

import pytest
from typer.testing import CliRunner

from netlfd.cli import app
from netlfd.studies.insertion import METHODS, InsertionStudyConfig, run_insertion_study
from netlfd.studies.runner import ConfigMismatchError, load_records


def tiny(**kw):
    base = dict(tasks=["gear"], poses=1, hmm_iter=2, time_limit_s=4.0)
    base.update(kw)
    return InsertionStudyConfig(**base)


def test_tiny_study_writes_results_report_and_figures_and_resumes(tmp_path):
    report = run_insertion_study(tiny(), tmp_path, workers=1, progress=False)
    rows = list(csv.DictReader(open(tmp_path / "results.csv")))
    assert [r["method"] for r in rows] == list(METHODS)
    assert set(rows[0]) == {"task", "method", "pose", "success", "duration_s", "retries"}
    for r in rows:
        assert r["success"] in ("0", "1")
        assert 0.0 < float(r["duration_s"]) <= 4.0 + 0.011
        assert int(r["retries"]) >= 0
    text = report.read_text()
    assert "Table I" in text and "| gear |" in text and "[95 %]" in text and "| 48 |" in text
    for name in ("gear_demos.png", "gear_hmm.png", "gear_trial.png"):
        assert (tmp_path / "figures" / name).stat().st_size > 1000
    assert (tmp_path / "demos" / "gear.h5").exists()
    # the key-point trace of an oHMM-PA trial starts at the first state
    recs = load_records(tmp_path)
    ohmm = next(r for r in recs.values() if r["unit"]["method"] == "ohmm-pa")
    assert ohmm["result"]["trace"][0][1] == 0
    # resume: nothing recomputed, same rows
    before = (tmp_path / "units.jsonl").read_text()
    run_insertion_study(tiny(), tmp_path, workers=1, progress=False)
    assert (tmp_path / "units.jsonl").read_text() == before
    with pytest.raises(ConfigMismatchError, match="poses: 1 -> 2"):
        run_insertion_study(tiny(poses=2), tmp_path, workers=1, progress=False)


def test_unknown_task_or_method_is_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown task"):
        run_insertion_study(tiny(tasks=["peg"]), tmp_path / "a", workers=1)
    with pytest.raises(ValueError, match="unknown method"):
        run_insertion_study(tiny(methods=["dmp"]), tmp_path / "b", workers=1)


@pytest.mark.slow
def test_cli_quick_study(tmp_path):
    out = tmp_path / "quick"
    result = CliRunner().invoke(
        app, ["study", "insertion", "--quick", "--task", "gear", "--out", str(out), "--workers", "2"]
    )
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert len(rows) == 2 * len(METHODS)
    assert "Table I" in (out / "report.md").read_text()


def test_cli_tiny_study_in_suite(tmp_path):
    out = tmp_path / "cli"
    result = CliRunner().invoke(
        app,
        ["study", "insertion", "--quick", "--task", "gear", "--poses", "1", "--out", str(out)]
        + ["--workers", "1", "--methods", "ohmm-pa,gmm10"],
    )
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert [(r["method"], r["pose"]) for r in rows] == [("ohmm-pa", "0"), ("gmm10", "0")]
    again = CliRunner().invoke(
        app, ["study", "insertion", "--quick", "--task", "gear", "--poses", "3", "--out", str(out)]
    )
    assert again.exit_code == 2 and "different configuration" in again.output
