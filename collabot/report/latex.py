"""LaTeX tables in the paper's style: booktabs rules, the best cell of a column in bold."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import pandas as pd

from collabot.artifacts import atomic_write_text

_ESCAPES = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
            "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}


def escape(text: str) -> str:
    """``text`` with LaTeX's special characters escaped."""
    return "".join(_ESCAPES.get(ch, ch) for ch in text)


def latex_table(table: pd.DataFrame, caption: str, label: str, bold: Iterable[tuple[int, str]] = ()) -> str:
    """A ``table`` environment with a booktabs ``tabular``; cells in ``bold`` as (row position, column)."""
    emphasised = set(bold)
    align = "l" + "c" * (len(table.columns) - 1)
    lines = [r"\begin{table}[t]", r"\centering", rf"\caption{{{escape(caption)}}}", rf"\label{{{label}}}",
             rf"\begin{{tabular}}{{{align}}}", r"\toprule",
             " & ".join(rf"\textbf{{{escape(str(c))}}}" for c in table.columns) + r" \\", r"\midrule"]
    for row, values in enumerate(table.itertuples(index=False)):
        cells = []
        for column, value in zip(table.columns, values, strict=True):
            cell = escape(str(value))
            cells.append(rf"\textbf{{{cell}}}" if (row, column) in emphasised else cell)
        lines.append(" & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def write_latex_table(path: Path, table: pd.DataFrame, caption: str, label: str,
                      bold: Iterable[tuple[int, str]] = ()) -> Path:
    """Write ``latex_table`` to ``path`` atomically."""
    return atomic_write_text(path, latex_table(table, caption, label, bold))
