"""Results pages of the documentation site, made from a study's own output files (``netlfd report``).

A page ``<name>.md`` sits beside a folder ``<name>/`` that holds the small files it is made from: the
study's ``config.json`` and ``provenance.json``, its tables (``results.csv``, ``stats.csv``,
``analysis.json``, ``headroom.csv``, ``demos.csv``, ``checks.json``), the ``report.md`` the study wrote
from them, and the figures that report shows; never trajectories, models or ``units.jsonl``. The page is
a function of those files alone, so it can be made again from the committed folder and compared byte for
byte. Its headline number (one per study, the one the README's table shows) is computed here from the
tables, not read from the report's text.
"""

from __future__ import annotations

import csv
import json
import re
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from netlfd.data.atomic import write_text
from netlfd.studies.provenance import PROVENANCE_FILE, read_provenance

__all__ = [
    "STUDIES",
    "SOURCE_FILES",
    "Headline",
    "study_kind",
    "headline",
    "render_page",
    "write_page",
    "headline_table",
    "update_readme",
]

#: The files a page may be made from, in the order its file list shows them.
SOURCE_FILES = (
    "config.json",
    PROVENANCE_FILE,
    "results.csv",
    "stats.csv",
    "analysis.json",
    "headroom.csv",
    "headroom.json",
    "demos.csv",
    "checks.json",
    "summary.csv",
    "report.md",
)
#: A page folder's optional note comparing this run with earlier ones (their numbers are not remade from
#: files here: the earlier runs' folders are not committed), shown at the page's end under its own heading.
COMPARISON_FILE = "comparison.md"
#: A page folder's optional sub-folder with the small files of the run this one replaced (config.json,
#: provenance.json, results.csv), from which the page's comparison table is made.
PREVIOUS_FOLDER = "previous"
#: The files of the replaced run a page keeps.
PREVIOUS_FILES = ("config.json", PROVENANCE_FILE, "results.csv")
#: A source file larger than this is refused (a page's folder is committed to the repository).
MAX_FILE_BYTES = 3_000_000


@dataclass(frozen=True)
class Headline:
    """One study's headline: what is measured, the simulation's value and the paper's (text)."""

    measure: str
    ours: str
    paper: str


@dataclass(frozen=True)
class Study:
    """How a study's page is titled and its headline computed."""

    title: str
    command: str  # the sub-command that writes such a folder (the first words of provenance's command)
    headline: Callable[[Path], Headline]
    task: str | None = None  # a study run per task: the config.json "task" its pages hold


# -- reading the tables -----------------------------------------------------------------------------
def _rows(folder: Path, name: str) -> list[dict[str, str]]:
    path = folder / name
    if not path.exists():
        raise ValueError(f"{folder} has no {name}, which its page needs")
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _succeeded(row: dict[str, str]) -> bool:
    """Whether a results.csv row's ``success`` is true (written 1, True or true)."""
    return row["success"] in ("1", "True", "true")


def _mean(rows: list[dict[str, str]], column: str, **where: str) -> float:
    values = [float(r[column]) for r in rows if all(r[k] == v for k, v in where.items())]
    if not values:
        raise ValueError(f"no rows with {where} for {column}")
    return float(np.mean(values))


def _reduction(rows: list[dict[str, str]], method: str, column: str, **where: str) -> float:
    """Reduction of the mean of ``column`` against No-Weight, % (positive: lower error)."""
    base = _mean(rows, column, method="no_weight", **where)
    return 100.0 * (base - _mean(rows, column, method=method, **where)) / base


def _letter_headline(folder: Path) -> Headline:
    rows = _rows(folder, "results.csv")
    pos = _reduction(rows, "oracle", "position_rmse_cm", experiment="constant")
    force = _reduction(rows, "oracle", "force_rmse_n", experiment="constant")
    return Headline(
        "Oracle against No-Weight, constant delay: lower mean position / force error",
        f"{pos:+.0f} % / {force:+.0f} %",
        "up to 34 % / 42 %, best metric",
    )


def _headroom_headline(folder: Path) -> Headline:
    rows = [r for r in _rows(folder, "headroom.csv") if r["measure"] == "force" and r["method"] == "oracle"]
    if not rows:
        raise ValueError(f"{folder}/headroom.csv has no Oracle force rows")
    gains = [float(r["gain_pct"]) for r in rows]
    spread = [float(r["median_worst_best"]) for r in rows]
    if len(rows) == 1:
        ours = f"{gains[0]:+.0f} % at {spread[0]:.2f}"
    else:
        ours = f"{min(gains):+.0f} to {max(gains):+.0f} % at {min(spread):.2f}-{max(spread):.2f}"
    return Headline(
        "Oracle's force gain over the operator's worst/best force spread",
        ours,
        "42 % at 3.6, one example",
    )


def _network_headline(folder: Path) -> Headline:
    rows = _rows(folder, "results.csv")
    experiments = list(dict.fromkeys(r["experiment"] for r in rows))
    gains = [_reduction(rows, "oracle", "force_rmse_n", experiment=e) for e in experiments]
    return Headline(
        f"Oracle against No-Weight, lower mean force error ({' / '.join(experiments)})",
        " / ".join(f"{g:+.0f} %" for g in gains),
        "foreseen, not measured",
    )


def _rubber_band_headline(folder: Path) -> Headline:
    rows = _rows(folder, "results.csv")

    def rate(method: str) -> float:
        by: dict[str, list[float]] = {}
        for r in rows:
            if r["method"] == method:
                by.setdefault(r["participant"], []).append(float(_succeeded(r)))
        if not by:
            raise ValueError(f"{folder}/results.csv has no rows of {method}")
        return 100.0 * float(np.mean([np.mean(v) for v in by.values()]))

    return Headline(
        "success on novel configurations: No delay / No-Weight / 1-RATE",
        f"{rate('no_delay'):.1f} / {rate('no_weight'):.1f} / {rate('one_minus_rate'):.1f} %",
        "75 / 45.6 / 74.3 %",
    )


def _insertion_headline(folder: Path) -> Headline:
    every = _rows(folder, "results.csv")
    rows = [r for r in every if r["method"] == "ohmm-pa"]
    tasks = list(dict.fromkeys(r["task"] for r in rows))
    paper = {"gear": 95, "plug": 95, "key": 90, "screw": 95}

    def rates(method_rows: list[dict]) -> str:
        won = [[_succeeded(r) for r in method_rows if r["task"] == t] for t in tasks]
        return " / ".join(f"{100.0 * np.mean(w):.0f}" for w in won)

    ours = rates(rows) + " %"
    # The ceiling reference beside it, where the run has it on every task (runs before it do not).
    ceiling = [r for r in every if r["method"] == "demonstrator"]
    if {r["task"] for r in ceiling} >= set(tasks):
        ours += f" (the demonstrator at the same poses: {rates(ceiling)} %)"
    return Headline(
        f"oHMM-PA success ({' / '.join(tasks)})",
        ours,
        " / ".join(str(paper[t]) for t in tasks if t in paper) + " %",
    )


def _tolerance_headline(folder: Path) -> Headline:
    rows = _rows(folder, "summary.csv")
    config = json.loads((folder / "config.json").read_text())["config"]
    rates = [f"{100 * float(r['rate']):.0f}" if r["rate"] != "" else "-" for r in rows]
    from netlfd.studies.insertion.tolerance import GRIDS  # its name and unit; only when a page needs it

    label = GRIDS[config["task"]].label
    return Headline(
        f"oHMM-PA success at {label}: {' / '.join(r['value'] for r in rows)}",
        " / ".join(rates) + " %",
        "95 % at the lab's own hold and recess",
    )


def _population_headline(folder: Path) -> Headline:
    path = folder / "checks.json"
    if not path.exists():
        raise ValueError(f"{folder} has no checks.json, which its page needs")
    checks = json.loads(path.read_text())
    free = next((v for d, v in checks["by_delay"].items() if float(d) == 0.0), None)
    if free is None:
        raise ValueError(f"{path} has no delay 0")
    return Headline(
        "d = 0: position error / force error / time in contact",
        f"{10 * free['pos_rmse_cm_mean']:.2f} mm / {free['force_rmse_n_mean']:.3f} N / "
        f"{free['contact_s_mean']:.1f} s",
        "the specification's 1-2 mm / 0.3-0.7 N / 5-10 s",
    )


#: Study kinds by name: the name of a page, ``docs/results/<name>.md``.
STUDIES: dict[str, Study] = {
    "main_job": Study("Main job (netlfd run)", "netlfd run", _letter_headline),
    "letter": Study("Letter writing (NetLfD Sec. V-A)", "netlfd study letter", _letter_headline),
    "letter_headroom": Study(
        "Letter headroom curve (beyond the paper)", "netlfd study letter-headroom", _headroom_headline
    ),
    "network": Study("Network faults (beyond the paper)", "netlfd study network", _network_headline),
    "rubber_band": Study("Rubber band (NetLfD Sec. V-B)", "netlfd study rubber-band", _rubber_band_headline),
    "insertion": Study("Insertion, Table I (oHMM-PA)", "netlfd study insertion", _insertion_headline),
    "insertion_tolerance_gear": Study(
        "Insertion tolerance: gear hold (beyond the paper)",
        "netlfd study insertion-tolerance",
        _tolerance_headline,
        task="gear",
    ),
    "insertion_tolerance_screw": Study(
        "Insertion tolerance: screw recess (beyond the paper)",
        "netlfd study insertion-tolerance",
        _tolerance_headline,
        task="screw",
    ),
    "population": Study(
        "Operator population (Sec. 6.6 checks)", "netlfd teleop population", _population_headline
    ),
}


def study_kind(folder: str | Path) -> str:
    """The kind of study a results folder holds, from the command in its ``provenance.json``.

    Raises
    ------
    ValueError
        When the folder has no provenance file or its command is not a study's.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"{folder} is not a results folder")
    prov = read_provenance(folder)
    if prov is None:
        raise ValueError(
            f"{folder} has no {PROVENANCE_FILE}: it was not written by a study command of this netlfd version"
        )
    words = prov["runs"][0]["command"].split()
    config_path = folder / "config.json"
    task = json.loads(config_path.read_text()).get("config", {}).get("task") if config_path.exists() else None
    # the longest matching command first: "netlfd study letter-headroom" is not "netlfd study letter"
    for name, study in sorted(STUDIES.items(), key=lambda kv: -len(kv[1].command)):
        n = len(study.command.split())
        if words[:n] == study.command.split() and study.task in (None, task):
            return name
    raise ValueError(f"{folder}/{PROVENANCE_FILE}: {prov['runs'][0]['command']!r} is not a study command")


def headline(folder: str | Path) -> Headline:
    """The headline of the study in ``folder`` (a study's results folder or a page's folder)."""
    return STUDIES[study_kind(folder)].headline(Path(folder))


# -- the page ----------------------------------------------------------------------------------------
_LINK = re.compile(r"(!?\[[^\]]*\]\()([^)\s]+)(\))")


def _report_body(folder: Path) -> list[str]:
    """The study's report.md below its title, with relative links pointing into ``folder``."""
    path = folder / "report.md"
    if not path.exists():
        return []
    lines = path.read_text().splitlines()
    if lines and lines[0].startswith("# "):
        lines = lines[1:]

    def relink(m: re.Match) -> str:
        target = m.group(2)
        if re.match(r"^[a-z]+:|^#|^/", target):
            return m.group(0)
        return f"{m.group(1)}{folder.name}/{target}{m.group(3)}"

    return [_LINK.sub(relink, line) for line in lines]


def _data_facts(folder: Path) -> list[tuple[str, str]]:
    """What the tables hold (a stopped run's page says how much of the configured study finished)."""
    for name in ("results.csv", "demos.csv"):
        if (folder / name).exists():
            rows = _rows(folder, name)
            facts = [(f"rows of {name}", str(len(rows)))]
            if rows and "participant" in rows[0]:
                facts.append((f"participants in {name}", str(len({r["participant"] for r in rows}))))
            if rows and "seed" in rows[0]:
                facts.append((f"seeds in {name}", ", ".join(sorted({r["seed"] for r in rows}, key=int))))
            return facts
    return []


def _config_facts(config: dict) -> list[tuple[str, str]]:
    facts = []
    if "base" in config:  # a headroom curve: the letter study's configuration at every factor
        facts.append((f"factors on {config['parameter']}", ", ".join(f"{s:g}" for s in config["scales"])))
        config = config["base"]
    for key, label in (
        ("participants", "participants"),
        ("seed", "seed"),
        ("seeds", "seeds"),
        ("poses", "poses per task, method and seed"),
    ):
        if key in config:
            facts.append((label, str(config[key])))
    return facts


def _run_text(run: dict, show_command: bool) -> str:
    wall = float(run["wall_s"])
    text = (
        f"commit `{run['commit']}`, started {run['started_utc']}, {wall:.0f} s wall ({wall / 60:.1f} min) "
        f"on {run['cpus']} CPUs"
    )
    if run.get("units_before"):
        text += f"; resumed with {run['units_before']} work units on disk"
    text += f"; {run['units_after']} work units on disk at its end"
    if not run.get("finished", True):
        text += "; **stopped before the end (Ctrl-C)**"
    if show_command:
        text += f"; `{run['command']}`"
    return text


def render_page(folder: str | Path) -> str:
    """The page of the study whose files are in ``folder`` (a page's folder): Markdown text."""
    folder = Path(folder)
    name = study_kind(folder)
    study = STUDIES[name]
    prov = read_provenance(folder)
    config_path = folder / "config.json"
    config = json.loads(config_path.read_text()).get("config", {}) if config_path.exists() else {}
    head = study.headline(folder)
    runs = prov["runs"]
    facts = [("command", f"`{runs[0]['command']}`"), *_config_facts(config), *_data_facts(folder)]
    for i, run in enumerate(runs):
        label = "run" if len(runs) == 1 else f"run {i + 1} of {len(runs)}"
        facts.append((label, _run_text(run, show_command=i > 0)))
    # report.md is not listed: it is the page's body (and no page of the site on its own)
    files = [f"[{f}]({folder.name}/{f})" for f in SOURCE_FILES if f != "report.md" and (folder / f).exists()]
    lines = [
        f"# {study.title}",
        "",
        "<!-- Made by `netlfd report` from the files beside it; do not edit (tests/docs regenerates it). -->",
        "",
        "| provenance | |",
        "|---|---|",
        *[f"| {k} | {v} |" for k, v in facts],
        f"| files | {' · '.join(files)} |",
        "",
        f"**Headline.** {head.measure}: **{head.ours}** (paper or target: {head.paper}).",
        "",
        "The rest of this page is the study's own `report.md`, written by the study from these files.",
        "",
        *_report_body(folder),
    ]
    if (folder / PREVIOUS_FOLDER / "results.csv").is_file():
        lines += ["", *_previous_section(folder)]
    if (folder / COMPARISON_FILE).is_file():
        lines += [
            "",
            "## Compared with earlier runs",
            "",
            f"From `{folder.name}/{COMPARISON_FILE}`, written when this run replaced them; the earlier runs' "
            "own files are not committed.",
            "",
            *(folder / COMPARISON_FILE).read_text().rstrip().splitlines(),
        ]
    return "\n".join(lines).rstrip() + "\n"


#: The columns a results.csv's success is compared by, the first pair it has: a method per task (the
#: insertion study), or a grid point's value per task (a tolerance study).
_COMPARED_BY = (("task", "method"), ("task", "value"))


def _compared_by(*tables: list[dict[str, str]]) -> tuple[str, str]:
    """The pair of :data:`_COMPARED_BY` that every row of ``tables`` has."""
    for pair in _COMPARED_BY:
        if all(set(pair) <= set(r) for rows in tables for r in rows):
            return pair
    raise ValueError(f"results.csv has none of the column pairs {_COMPARED_BY} to compare runs by")


def _success_by(rows: list[dict[str, str]], by: tuple[str, str]) -> dict[tuple[str, str], tuple[int, int]]:
    """(the ``by`` columns' values) -> (successes, trials) of a results.csv's rows."""
    counts: dict[tuple[str, str], tuple[int, int]] = {}
    for r in rows:
        key = (r[by[0]], r[by[1]])
        k, n = counts.get(key, (0, 0))
        counts[key] = (k + _succeeded(r), n + 1)
    return counts


def _config_changes(old: dict, new: dict, prefix: str = "") -> list[str]:
    """The configuration fields whose values differ, as ``name: old -> new`` (missing: absent); fields that
    are dictionaries on both sides are compared field by field (``defaults.grasp``)."""
    changes = []
    for key in sorted(set(old) | set(new)):
        before, after = old.get(key, "absent"), new.get(key, "absent")
        if isinstance(before, dict) and isinstance(after, dict):
            changes += _config_changes(before, after, f"{prefix}{key}.")
        elif before != after:
            changes.append(f"`{prefix}{key}`: {json.dumps(before)} -> {json.dumps(after)}")
    return changes


def _previous_section(folder: Path) -> list[str]:
    """The page's comparison with the run it replaced, made from ``previous/``'s files and this run's."""
    prev = folder / PREVIOUS_FOLDER
    old_cfg = json.loads((prev / "config.json").read_text()).get("config", {})
    new_cfg = json.loads((folder / "config.json").read_text()).get("config", {})
    old_run = read_provenance(prev)["runs"][0] if read_provenance(prev) else None
    old_rows, new_rows = _rows(prev, "results.csv"), _rows(folder, "results.csv")
    by = _compared_by(old_rows, new_rows)
    old, new = _success_by(old_rows, by), _success_by(new_rows, by)
    lines = [
        "## Compared with the previous run",
        "",
        f"Made from `{folder.name}/{PREVIOUS_FOLDER}/` (the previous run's config.json, provenance.json and "
        "results.csv)"
        + (f", commit `{old_run['commit']}`, `{old_run['command']}`" if old_run else "")
        + ". Configuration fields that differ (previous -> this run):",
        "",
        *[f"- {c}" for c in _config_changes(old_cfg, new_cfg)],
        "",
        f"| {by[0]} | {by[1]} | previous | this run |",
        "|---|---|---|---|",
    ]
    for key in dict.fromkeys([*new, *old]):  # this run's order, then what only the previous ran
        cells = []
        for counts in (old, new):
            if key in counts:
                k, n = counts[key]
                cells.append(f"{100 * k / n:.0f} % ({k}/{n})")
            else:
                cells.append("not run")
        lines.append(f"| {key[0]} | {key[1]} | {cells[0]} | {cells[1]} |")
    return lines


def _figures(report: Path) -> list[str]:
    """Relative paths of the images a report shows."""
    if not report.exists():
        return []
    return [m.group(2) for m in _LINK.finditer(report.read_text()) if m.group(1).startswith("!")]


def write_page(study_dir: str | Path, page: str | Path, previous: str | Path | None = None) -> Path:
    """Copy a study's small files beside ``page`` (into ``page`` without ``.md``) and write the page.

    When ``study_dir`` is that folder already, nothing is copied: the page is made again from it.

    Parameters
    ----------
    study_dir : str or Path
        A study's results folder (``results/letter``) or a page's folder (``docs/results/letter``).
    page : str or Path
        The page to write, ``<name>.md``.
    previous : str or Path, optional
        The results folder of the run this one replaces: its config.json, provenance.json and results.csv
        go into ``<name>/previous/``, and the page compares the two.

    Returns
    -------
    Path
        The page.
    """
    study_dir, page = Path(study_dir), Path(page)
    if page.suffix != ".md":
        raise ValueError(f"--out: the page must be a .md file, got {page}")
    study_kind(study_dir)  # refuse a folder that is not a study's before anything is written
    folder = page.with_suffix("")
    if study_dir.resolve() != folder.resolve():
        wanted = [f for f in SOURCE_FILES if (study_dir / f).exists()]
        wanted += [f for f in _figures(study_dir / "report.md") if (study_dir / f).is_file()]
        for f in wanted:
            size = (study_dir / f).stat().st_size
            if size > MAX_FILE_BYTES:
                raise ValueError(
                    f"{study_dir / f} is {size} bytes, over the {MAX_FILE_BYTES} a page may hold"
                )
        # only what a page's folder holds is replaced: anything else there stays
        for f in SOURCE_FILES:
            (folder / f).unlink(missing_ok=True)
        for png in folder.glob("*.png") if folder.is_dir() else []:
            png.unlink()
        if (folder / "figures").is_dir():
            shutil.rmtree(folder / "figures")
        for f in wanted:
            (folder / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(study_dir / f, folder / f)
    if previous is not None:
        previous = Path(previous)
        study_kind(previous)
        missing = [f for f in PREVIOUS_FILES if not (previous / f).is_file()]
        if missing:
            raise ValueError(f"--previous: {previous} has no {', '.join(missing)}")
        (folder / PREVIOUS_FOLDER).mkdir(parents=True, exist_ok=True)
        for f in PREVIOUS_FILES:
            shutil.copyfile(previous / f, folder / PREVIOUS_FOLDER / f)
    return write_text(page, render_page(folder))


# -- the README's headline table ---------------------------------------------------------------------
README_START = "<!-- headline table: made by `netlfd report --readme`; do not edit -->"
README_END = "<!-- end of headline table -->"


def headline_table(results: str | Path, link_prefix: str = "docs/results/") -> str:
    """The README's table: one headline per results page in ``results`` (``docs/results``), in
    :data:`STUDIES` order, each linked to its page, beside the paper's value."""
    results = Path(results)
    lines = ["| study | what is measured | here | paper (or target) |", "|---|---|---|---|"]
    for name, study in STUDIES.items():
        folder = results / name
        if not (results / f"{name}.md").exists():
            continue
        head = study.headline(folder)
        lines.append(
            f"| [{study.title}]({link_prefix}{name}.md) | {head.measure} | {head.ours} | {head.paper} |"
        )
    return "\n".join(lines)


def update_readme(readme: str | Path, results: str | Path, link_prefix: str = "docs/results/") -> Path:
    """Replace the headline table between the markers of ``readme`` with :func:`headline_table` (links
    to the pages with ``link_prefix``: ``""`` for the results index beside them)."""
    readme = Path(readme)
    text = readme.read_text()
    if README_START not in text or README_END not in text:
        raise ValueError(f"{readme} has no headline table markers ({README_START!r} ... {README_END!r})")
    before, rest = text.split(README_START, 1)
    _, after = rest.split(README_END, 1)
    table = headline_table(results, link_prefix)
    return write_text(readme, f"{before}{README_START}\n{table}\n{README_END}{after}")
