"""The study runner shared by every netlfd study: fan-out, checkpoint on every unit, resume, config
guard.

A study is a list of independent work units (JSON-able dicts, e.g. ``{"task": "gear", "method":
"gmm10", "pose": 3}``) and one function ``fn(unit) -> dict`` that runs a unit. :func:`run_units`
runs the units that are not yet on disk, over local processes with joblib (default) or on a Dask
cluster (``scheduler`` address), and appends each finished unit at once to ``<out>/units.jsonl``
(one JSON line, flushed and fsynced), so that a run killed at any moment resumes and loses only the
units in flight. The study's configuration is stored in ``<out>/config.json`` with its hash; a
different configuration in the same folder is refused with :class:`ConfigMismatchError`.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

__all__ = [
    "ConfigMismatchError",
    "config_hash",
    "unit_key",
    "prepare_folder",
    "load_records",
    "run_units",
]

UNITS_FILE = "units.jsonl"
CONFIG_FILE = "config.json"


class ConfigMismatchError(ValueError):
    """The results folder holds a run made with a different configuration."""


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=_json_default)


def config_hash(config: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical JSON of ``config`` (key order does not matter)."""
    return hashlib.sha256(_canonical(dict(config)).encode()).hexdigest()


def unit_key(unit: Mapping[str, Any]) -> str:
    """The identity of a work unit: its canonical JSON."""
    return _canonical(dict(unit))


def _differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    keys = sorted(set(old) | set(new))
    missing = "<absent>"
    return [
        f"{k}: {old.get(k, missing)!r} -> {new.get(k, missing)!r}"
        for k in keys
        if _canonical(old.get(k, missing)) != _canonical(new.get(k, missing))
    ]


def prepare_folder(out: Path, config: Mapping[str, Any]) -> Path:
    """Create ``out`` and store ``config``, or check that the stored configuration is the same.

    Raises
    ------
    ConfigMismatchError
        When ``out`` already holds a run with another configuration.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / CONFIG_FILE
    digest = config_hash(config)
    if path.exists():
        stored = json.loads(path.read_text())
        if stored.get("hash") != digest:
            diff = "; ".join(_differences(stored.get("config", {}), json.loads(_canonical(config))))
            raise ConfigMismatchError(
                f"results folder {out} holds a run made with a different configuration "
                f"({diff or 'hash differs'}). Use another output folder, or delete {out} to start over."
            )
        return out
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(
        json.dumps({"hash": digest, "config": config}, indent=2, sort_keys=True, default=_json_default)
    )
    os.replace(tmp, path)
    return out


def load_records(out: Path) -> dict[str, dict[str, Any]]:
    """Finished units of a results folder, by unit key.

    A last line cut short by a kill is removed from the file, so that appending continues on a clean line.
    """
    path = Path(out) / UNITS_FILE
    if not path.exists():
        return {}
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        cut = data.rfind(b"\n") + 1
        with open(path, "r+b") as fh:
            fh.truncate(cut)
            fh.flush()
            os.fsync(fh.fileno())
        data = data[:cut]
    records = {}
    for number, line in enumerate(data.decode().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as err:
            raise ValueError(f"{path}, line {number}: not a JSON record ({err})") from err
        records[unit_key(rec["unit"])] = rec
    return records


def _call(fn: Callable[[dict], Mapping[str, Any]], unit: dict) -> dict[str, Any]:
    start = time.perf_counter()
    result = fn(unit)
    return {"unit": unit, "result": dict(result), "elapsed_s": time.perf_counter() - start}


def _local(fn, units: list[dict], workers: int) -> Iterator[dict[str, Any]]:
    if workers == 1:
        for unit in units:
            yield _call(fn, unit)
        return
    from joblib import Parallel, delayed

    parallel = Parallel(n_jobs=workers, return_as="generator_unordered")
    yield from parallel(delayed(_call)(fn, unit) for unit in units)


def _dask(fn, units: list[dict], scheduler: str) -> Iterator[dict[str, Any]]:
    from distributed import Client, as_completed

    with Client(scheduler) as client:
        futures = client.map(_call, [fn] * len(units), units, pure=False)
        for future in as_completed(futures):
            yield future.result()


def run_units(
    fn: Callable[[dict], Mapping[str, Any]],
    units: Sequence[Mapping[str, Any]],
    out: Path,
    config: Mapping[str, Any],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    description: str = "units",
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run the units not yet on disk and return the records of all units, in the order of ``units``.

    Parameters
    ----------
    fn : callable
        ``fn(unit) -> dict`` of JSON-able values; must be picklable (a module-level function) for
        process and Dask workers.
    units : sequence of dict
        Work units (JSON-able, unique).
    out : Path
        Results folder (``config.json`` and ``units.jsonl``).
    config : mapping
        Everything that determines the results; compared with the folder's stored configuration.
    workers : int or None
        Local processes for joblib (None: all cores; 1: in this process, in order).
    scheduler : str or None
        Address of a Dask scheduler (``tcp://host:port``); overrides ``workers``.
    description : str
        Label of the progress bar.
    progress : bool
        Show a rich progress bar.

    Returns
    -------
    list of dict
        One record per unit: ``{"unit": ..., "result": ..., "elapsed_s": ...}``.
    """
    out = prepare_folder(Path(out), config)
    units = [json.loads(_canonical(dict(u))) for u in units]
    keys = [unit_key(u) for u in units]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise ValueError(f"work units must be unique; {dup} appears more than once")
    done = load_records(out)
    todo = [u for u, k in zip(units, keys, strict=True) if k not in done]
    n_workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if n_workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    if todo:
        stream = _dask(fn, todo, scheduler) if scheduler else _local(fn, todo, n_workers)
        columns = (
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeRemainingColumn(),
        )
        with (
            Progress(*columns, disable=not progress) as bar,
            open(out / UNITS_FILE, "a", encoding="utf-8") as fh,
        ):
            task = bar.add_task(description, total=len(units), completed=len(units) - len(todo))
            for record in stream:
                fh.write(_canonical(record) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
                done[unit_key(record["unit"])] = json.loads(_canonical(record))
                bar.advance(task)
    return [done[k] for k in keys]
