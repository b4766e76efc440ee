"""fibreflow from Python: cases, runs, H_fcrit, populations and sweeps.

A thin layer over the C++ library (docs/python.md). Every call validates
the case as the command line does, works with the GIL released (threads=
sets the library's own thread count) and stops on Ctrl-C with
KeyboardInterrupt after writing what it has. Runs, populations and sweeps
write the same files as `fibreflow run`, `population` and `sweep` into
their output folder (a temporary one when none is given, removed when the
result is garbage-collected) and return them as NumPy arrays, pandas
tables and dicts read from those files, so a result equals what the
command writes.

    import fibreflow
    case = fibreflow.load("examples/slot/kraft_straight.toml")
    longer = case.with_(fibre={"length": 2.4e-3})
    result = fibreflow.run(longer)
    result.time_series["Y_m"], result.summary["status"]
"""

from __future__ import annotations

import copy
import json
import os
import shutil
import tempfile
import tomllib
import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import _fibreflow
from ._fibreflow import Error, InputError, NumericalFailure, OutputError, SolverFailure

__version__ = _fibreflow.__version__
__all__ = [
    "Case", "load", "from_dict", "run", "hfcrit", "population", "sweep",
    "RunResult", "TableResult",
    "Error", "InputError", "OutputError", "NumericalFailure", "SolverFailure",
]


class Case:
    """A case: its TOML tables as a dict, and where it came from.

    `source` names the case in messages and anchors its relative paths
    (flow files, rest shapes, class tables): the case file itself, or for
    a case made from a dict a name in the current folder.
    """

    def __init__(self, tables: Mapping[str, Any], source: str | os.PathLike = "case.toml",
                 text: str | None = None):
        self._tables = copy.deepcopy(dict(tables))
        self.source = str(source)
        # The file's own text while unchanged, so messages give its lines.
        self._text = text

    @property
    def tables(self) -> dict:
        """A copy of the case's tables."""
        return copy.deepcopy(self._tables)

    @property
    def text(self) -> str:
        """The case as TOML text (the file's own text if unchanged)."""
        if self._text is None:
            self._text = _fibreflow.toml_text(self._tables)
        return self._text

    def with_(self, **changes: Mapping[str, Any] | Any) -> "Case":
        """A copy with tables changed key by key, e.g.
        case.with_(fibre={"length": 2e-3}, integrator={"end_time": 0.2}).
        A dict merges into the table of that name (nested dicts merge too);
        any other value replaces it; None removes a key."""
        tables = copy.deepcopy(self._tables)
        _merge(tables, changes)
        # Messages of a changed case give lines of its text (Case.text), not
        # of the file: it is named apart, in the file's folder so that its
        # relative paths still resolve.
        source = Path(self.source)
        if not source.stem.endswith("+changes"):
            source = source.with_name(source.stem + "+changes" + (source.suffix or ".toml"))
        return Case(tables, source)

    def check(self) -> dict:
        """Validates the case (as `fibreflow check`): its echo, every default
        filled in, in SI units. Raises InputError naming the key."""
        return json.loads(_fibreflow.check(self.text, self.source))

    def __repr__(self) -> str:
        name = self._tables.get("case", {}).get("name", Path(self.source).stem)
        return f"fibreflow.Case({name!r}, source={self.source!r})"


def _merge(into: dict, changes: Mapping[str, Any]) -> None:
    for key, value in changes.items():
        if value is None:
            into.pop(key, None)
        elif isinstance(value, Mapping) and isinstance(into.get(key), dict):
            _merge(into[key], value)
        else:
            into[key] = copy.deepcopy(dict(value)) if isinstance(value, Mapping) else value


def load(path: str | os.PathLike) -> Case:
    """The case in a TOML file (as `fibreflow run path` reads it)."""
    path = Path(path)
    # As the command line: a regular file only (a device or a pipe may never
    # end), in UTF-8.
    try:
        if not path.is_file():
            reason = "no such file" if not path.exists() else "not a regular file"
            raise InputError(f"{path}: cannot read the case file: {reason}")
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise InputError(f"{path}: cannot read the case file: {error.strerror}") from None
    except UnicodeDecodeError as error:
        raise InputError(f"{path}: the case file is not UTF-8 text (byte {error.start})") from None
    try:
        tables = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{path}: TOML syntax error: {error}") from None
    return Case(tables, path, text)


def from_dict(tables: Mapping[str, Any], source: str | os.PathLike = "case.toml") -> Case:
    """A case from nested dicts ({"fibre": {...}, "flow": {...}, ...})."""
    return Case(tables, source)


def _as_case(case: Case | str | os.PathLike | Mapping[str, Any]) -> Case:
    if isinstance(case, Case):
        return case
    if isinstance(case, Mapping):
        return from_dict(case)
    return load(case)


class _Folder:
    """An output folder: the one given, or a temporary one removed with
    the result that holds it."""

    def __init__(self, folder: str | os.PathLike | None, owner: object):
        if folder is None:
            scratch = tempfile.mkdtemp(prefix="fibreflow-")
            self.path = Path(scratch) / "out"
            weakref.finalize(owner, shutil.rmtree, scratch, True)
        else:
            self.path = Path(folder)


@dataclass
class RunResult:
    """One run: time_series (column name -> array, time_series.csv),
    shapes (column name -> array, shapes.csv: one row per point and output
    time), summary (summary.json) and the folder holding the files."""

    folder: Path
    report: dict
    time_series: dict[str, np.ndarray] = field(repr=False)
    shapes: dict[str, np.ndarray] = field(repr=False)
    summary: dict = field(repr=False)

    def shape_at(self, k: int) -> tuple[float, np.ndarray, np.ndarray]:
        """The k-th output shape: (time, x, y) of its centreline points."""
        times = np.unique(self.shapes["time_s"])
        t = times[k]
        rows = self.shapes["time_s"] == t
        return float(t), self.shapes["x_m"][rows], self.shapes["y_m"][rows]


def run(case: Case | str | os.PathLike | Mapping[str, Any], output: str | os.PathLike | None = None,
        *, overwrite: bool = False, start_height: float | None = None,
        reference: str = "") -> RunResult:
    """Runs a case (as `fibreflow run`, with --start-height and --reference
    when given). Returns a RunResult; raises InputError, OutputError,
    NumericalFailure or SolverFailure (each with .status, the command's
    exit status), KeyboardInterrupt on Ctrl-C."""
    if reference and start_height is None:
        raise InputError("reference= needs start_height= (as --reference needs --start-height)")
    case = _as_case(case)
    result = object.__new__(RunResult)
    folder = _Folder(output, result)
    report = _fibreflow.run(case.text, case.source, str(folder.path), overwrite or output is None,
                            start_height, reference)
    # The arrays come from the run itself (the library keeps its rows in
    # memory as it writes them), equal to the files' values.
    time_series, shapes = report.pop("time_series"), report.pop("shapes")
    RunResult.__init__(
        result, folder=folder.path, report=report, time_series=time_series, shapes=shapes,
        summary=json.loads((folder.path / "summary.json").read_text()))
    result._folder = folder
    return result


def hfcrit(case: Case | str | os.PathLike | Mapping[str, Any], *, high: float = 3e-3,
           tolerance: float = 1e-6, scan_points: int | None = None, low: float | None = None,
           rule: str = "", output: str | os.PathLike | None = None) -> dict:
    """H_fcrit (as `fibreflow hfcrit`): the largest starting height from
    which the fibre enters the slot. Returns the search as a dict, the
    content of the command's hfcrit.json: critical_height_m,
    lowest_passing_height_m, the search, the fibre's inertia and its trials.
    scan_points: the heights scanned before bisecting, by default 12 (48 in
    a pulsating flow). output: a folder to write hfcrit.json into, as the
    command's -o does."""
    case = _as_case(case)
    return _fibreflow.hfcrit(case.text, case.source, low, high, tolerance, scan_points, rule,
                             "" if output is None else os.fspath(output))


@dataclass
class TableResult:
    """A population or sweep: its rows (fibres.csv or sweep.csv) and, for a
    population, passage (passage.csv), as pandas DataFrames; the summary
    (summary.json), the report and the folder holding the files."""

    folder: Path
    report: dict
    rows: Any = field(repr=False)
    passage: Any = field(repr=False)
    summary: dict = field(repr=False)


def _table_result(kind: str, case: Case, output, threads: int, resume: bool) -> TableResult:
    import pandas as pd

    result = object.__new__(TableResult)
    folder = _Folder(output, result)
    call = _fibreflow.population if kind == "population" else _fibreflow.sweep
    report = call(case.text, case.source, str(folder.path), threads, resume)
    rows_file = "fibres.csv" if kind == "population" else "sweep.csv"
    rows = pd.read_csv(folder.path / rows_file, float_precision="round_trip")
    passage = None
    if kind == "population":
        passage = pd.read_csv(folder.path / "passage.csv", float_precision="round_trip")
    TableResult.__init__(result, folder=folder.path, report=report, rows=rows, passage=passage,
                         summary=json.loads((folder.path / "summary.json").read_text()))
    result._folder = folder
    return result


def population(case: Case | str | os.PathLike | Mapping[str, Any],
               output: str | os.PathLike | None = None, *, threads: int = 0,
               resume: bool = False) -> TableResult:
    """A population (as `fibreflow population`): rows are fibres.csv,
    passage is passage.csv. threads=0 uses every core."""
    return _table_result("population", _as_case(case), output, threads, resume)


def sweep(case: Case | str | os.PathLike | Mapping[str, Any],
          output: str | os.PathLike | None = None, *, threads: int = 0,
          resume: bool = False) -> TableResult:
    """A sweep (as `fibreflow sweep`): rows are sweep.csv."""
    return _table_result("sweep", _as_case(case), output, threads, resume)
