"""Two report folders compared table by table, timings aside: did a code change change a result?

Every CSV the folders share is read as text and compared cell by cell, except the columns that are
wall times (they differ on every run) and the stage-time table itself. Paths into an artifact store
are compared by the content of the file they name (by file name where the file is not on this
machine): the store's location differs between checkouts.
"""

from __future__ import annotations

import csv
from pathlib import Path

from collabot.artifacts import file_digest

TIMING_FILES = frozenset({"timings.csv"})  # nothing but wall times per stage
TIMING_COLUMNS = frozenset({"seconds", "samples_per_second"})


def is_timing_column(name: str) -> bool:
    """Whether a column holds a wall time (or a rate derived from one)."""
    return name in TIMING_COLUMNS or name.startswith("time_") or name.endswith("_seconds")


def _rows(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as handle:
        table = list(csv.reader(handle))
    return (table[0], table[1:]) if table else ([], [])


def _cell(value: str) -> str:
    """A cell as compared: a file path by its content when the file is here, else by its name."""
    if not value.startswith("/"):
        return value
    path = Path(value)
    return f"sha256:{file_digest(path)}" if path.is_file() else path.name


def compare_tables(a: Path, b: Path) -> list[str]:
    """The differences between two CSV files (non-timing columns only), one line each."""
    head_a, rows_a = _rows(a)
    head_b, rows_b = _rows(b)
    if head_a != head_b:
        return [f"{a.name}: columns differ: {head_a} vs {head_b}"]
    if len(rows_a) != len(rows_b):
        return [f"{a.name}: {len(rows_a)} rows vs {len(rows_b)}"]
    kept = [i for i, name in enumerate(head_a) if not is_timing_column(name)]
    problems = []
    for r, (row_a, row_b) in enumerate(zip(rows_a, rows_b, strict=True), start=1):
        for i in kept:
            if _cell(row_a[i]) != _cell(row_b[i]):
                problems.append(f"{a.name} row {r} column {head_a[i]!r}: {row_a[i]!r} vs {row_b[i]!r}")
    return problems


def compare_reports(a: Path, b: Path) -> tuple[list[str], int]:
    """Every difference between the CSV tables of two report folders, and how many tables were compared.

    A table present in one folder only is a difference; ``timings.csv`` is skipped.
    """
    tables_a = {p.relative_to(a) for p in Path(a).rglob("*.csv") if p.name not in TIMING_FILES}
    tables_b = {p.relative_to(b) for p in Path(b).rglob("*.csv") if p.name not in TIMING_FILES}
    problems = [f"{name}: only in {a}" for name in sorted(tables_a - tables_b)]
    problems += [f"{name}: only in {b}" for name in sorted(tables_b - tables_a)]
    for name in sorted(tables_a & tables_b):
        problems += [f"{name.parent / line}" if str(name.parent) != "." else line
                     for line in compare_tables(Path(a) / name, Path(b) / name)]
    return problems, len(tables_a & tables_b)
