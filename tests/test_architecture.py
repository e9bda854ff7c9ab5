"""The data flow runs one way: no two packages of netlfd import each other (DESIGN.md)."""

import ast
import itertools
from pathlib import Path

import netlfd

ROOT = Path(netlfd.__file__).parent


def _imports() -> dict[str, set[str]]:
    uses: dict[str, set[str]] = {}
    for f in ROOT.rglob("*.py"):
        rel = f.relative_to(ROOT).parts
        pkg = rel[0] if len(rel) > 1 else rel[0][:-3]
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                mods = [node.module or ""]
            else:
                continue
            for m in mods:
                if m.startswith("netlfd.") and m.split(".")[1] != pkg:
                    uses.setdefault(pkg, set()).add(m.split(".")[1])
    return uses


def test_no_two_packages_import_each_other():
    uses = _imports()
    cycles = [
        (a, b) for a, b in itertools.combinations(sorted(uses), 2) if b in uses[a] and a in uses.get(b, ())
    ]
    assert cycles == []


def test_models_know_no_robots_and_teleop_no_learning():
    uses = _imports()
    assert uses.get("models", set()) <= {"models"}
    assert not uses.get("teleop", set()) & {
        "models",
        "quality",
        "studies",
        "plots",
        "envs",
        "control",
        "online",
    }


def test_the_visual_coarse_stage_sits_between_the_worlds_and_the_studies():
    uses = _imports()
    assert "vision" in uses.get("studies", set())
    assert uses.get("vision", set()) <= {"envs", "data"}
    assert not any(
        "vision" in uses.get(pkg, set()) for pkg in ("envs", "models", "control", "online", "data")
    )
