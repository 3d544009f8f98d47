"""Markdown and CSV table files, written atomically."""

from __future__ import annotations

import io
from pathlib import Path

import pandas as pd

from collabot.artifacts import atomic_write_text


def write_markdown_table(path: Path, heading: str, table: pd.DataFrame, footer: str, floatfmt: str) -> Path:
    """``# heading``, the table, then a footer paragraph (what the columns mean, where numbers came from)."""
    text = f"# {heading}\n\n{table.to_markdown(index=False, floatfmt=floatfmt)}\n\n{footer}\n"
    return atomic_write_text(path, text)


def write_csv(path: Path, table: pd.DataFrame) -> Path:
    buffer = io.StringIO()
    table.to_csv(buffer, index=False)
    return atomic_write_text(path, buffer.getvalue())
