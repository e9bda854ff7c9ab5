"""The results pages and the README's headline table are what ``netlfd report`` makes from the committed
files: each is made again here and compared byte for byte."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from netlfd.cli import app
from netlfd.studies.pages import (
    COMPARISON_FILE,
    PREVIOUS_FILES,
    PREVIOUS_FOLDER,
    README_END,
    README_START,
    SOURCE_FILES,
    STUDIES,
    headline_table,
    render_page,
    study_kind,
)

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "results"


@pytest.mark.parametrize("name", list(STUDIES))
def test_page_is_what_report_makes_from_its_files(name):
    page, folder = RESULTS / f"{name}.md", RESULTS / name
    assert page.exists(), f"no results page {page}"
    assert (folder / "config.json").exists() and (folder / "provenance.json").exists()
    assert study_kind(folder) == name, f"{folder} holds a {study_kind(folder)} study"
    assert render_page(folder) == page.read_text(), f"{page} differs from `netlfd report {folder}`"


@pytest.mark.parametrize("name", list(STUDIES))
def test_page_folders_hold_only_small_source_files(name):
    folder = RESULTS / name
    for path in folder.rglob("*"):
        if path.is_file():
            rel = path.relative_to(folder).as_posix()
            previous = [f"{PREVIOUS_FOLDER}/{f}" for f in PREVIOUS_FILES]
            assert rel in (*SOURCE_FILES, COMPARISON_FILE, *previous) or rel.endswith(".png"), rel
            assert path.stat().st_size < 3_000_000, rel


@pytest.mark.parametrize("path, prefix", [("README.md", "docs/results/"), ("docs/results/index.md", "")])
def test_headline_tables_are_made_from_the_pages(path, prefix):
    text = (ROOT / path).read_text()
    table = text.split(README_START, 1)[1].split(README_END, 1)[0].strip()
    assert table == headline_table(RESULTS, prefix)
    for name in STUDIES:  # every study is in it, linked to its page
        assert f"({prefix}{name}.md)" in table


def test_readme_is_one_screen():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 200


def test_report_command_copies_and_remakes(tmp_path):
    """`netlfd report` from a page's folder copied elsewhere gives the same page, and the copy holds the
    source files; a folder without provenance is refused with a one-line error."""
    src = tmp_path / "study"
    shutil.copytree(RESULTS / "main_job", src)
    runner = CliRunner()
    res = runner.invoke(app, ["report", str(src), "--out", str(tmp_path / "docs" / "main_job.md")])
    assert res.exit_code == 0, res.output
    made = (tmp_path / "docs" / "main_job.md").read_text()
    assert made == (RESULTS / "main_job.md").read_text()
    assert json.loads((tmp_path / "docs" / "main_job" / "config.json").read_text())["config"]
    (src / "provenance.json").unlink()
    res = runner.invoke(app, ["report", str(src), "--out", str(tmp_path / "x.md")])
    assert res.exit_code == 2 and "provenance.json" in res.output
    assert not (tmp_path / "x.md").exists()


def test_version_and_report_help():
    import netlfd

    runner = CliRunner()
    res = runner.invoke(app, ["--version"])
    assert res.exit_code == 0 and res.output.strip() == f"netlfd {netlfd.__version__}"
    res = runner.invoke(app, ["report", "--help"])
    assert res.exit_code == 0 and "--out" in res.output


def test_readme_links_resolve():
    import re

    text = (ROOT / "README.md").read_text()
    targets = [t for t in re.findall(r"\]\(([^)\s]+)\)", text) if not re.match(r"^[a-z]+:|^#", t)]
    assert targets, "the README links to its pages"
    missing = [t for t in targets if not (ROOT / t.split("#")[0]).exists()]
    assert not missing, f"README links to missing files: {missing}"


def test_report_compares_with_the_run_it_replaces(tmp_path):
    """`--previous`: the page gets a table made from both runs' results.csv and the config fields that
    differ; remade from its own folder, it is the same page."""
    old, new = tmp_path / "old", tmp_path / "new"
    shutil.copytree(RESULTS / "insertion", old)
    shutil.copytree(RESULTS / "insertion", new)
    text = (new / "results.csv").read_text().splitlines()
    header = text[0].split(",")
    i_success = header.index("success")
    flipped = [text[0]] + [
        ",".join(c if j != i_success else "1" for j, c in enumerate(line.split(","))) for line in text[1:]
    ]
    (new / "results.csv").write_text("\n".join(flipped) + "\n")
    config = json.loads((new / "config.json").read_text())
    config["config"]["lock"] = "made-up"
    (new / "config.json").write_text(json.dumps(config))
    i_task, i_method = header.index("task"), header.index("method")
    by: dict[tuple[str, str], list[bool]] = {}
    for line in text[1:]:
        cells = line.split(",")
        by.setdefault((cells[i_task], cells[i_method]), []).append(cells[i_success] == "1")
    runner = CliRunner()
    page = tmp_path / "docs" / "insertion.md"
    res = runner.invoke(app, ["report", str(new), "--out", str(page), "--previous", str(old)])
    assert res.exit_code == 0, res.output
    made = page.read_text()
    assert "## Compared with the previous run" in made
    for (task, method), won in by.items():  # every task and method: the old rate, then all successes
        k, n = sum(won), len(won)
        assert f"| {task} | {method} | {100 * k / n:.0f} % ({k}/{n}) | 100 % ({n}/{n}) |" in made
    assert '`lock`: "fixed" -> "made-up"' in made
    assert sorted(p.name for p in (tmp_path / "docs" / "insertion" / PREVIOUS_FOLDER).iterdir()) == sorted(
        PREVIOUS_FILES
    )
    assert render_page(tmp_path / "docs" / "insertion") == made
    res = runner.invoke(app, ["report", str(new), "--out", str(page), "--previous", str(tmp_path)])
    assert res.exit_code == 2 and "provenance.json" in res.output


def test_a_tolerance_page_compares_by_the_swept_value_and_names_nested_config_fields(tmp_path):
    """A tolerance study's results.csv has no method: the comparison goes by task and grid value, and a
    field of its nested ``defaults`` that differs is named by its dotted path."""
    old, new = tmp_path / "old", tmp_path / "new"
    shutil.copytree(RESULTS / "insertion_tolerance_gear", old)
    shutil.copytree(RESULTS / "insertion_tolerance_gear", new)
    config = json.loads((new / "config.json").read_text())
    config["config"]["defaults"]["lock"] = "made-up"
    (new / "config.json").write_text(json.dumps(config))
    rows = list(csv.DictReader(open(old / "results.csv")))
    page = tmp_path / "docs" / "insertion_tolerance_gear.md"
    res = CliRunner().invoke(app, ["report", str(new), "--out", str(page), "--previous", str(old)])
    assert res.exit_code == 0, res.output
    made = page.read_text()
    assert "| task | value | previous | this run |" in made
    for value in dict.fromkeys(r["value"] for r in rows):
        won = [r["success"] == "1" for r in rows if r["value"] == value]
        cell = f"{100 * sum(won) / len(won):.0f} % ({sum(won)}/{len(won)})"
        assert f"| gear | {value} | {cell} | {cell} |" in made
    assert '`defaults.lock`: "fixed" -> "made-up"' in made
