"""How far a run has got: units of work done of total per section, cached against computed, ETA.

Flows announce a *section* (an experiment task's episodes, Table I's scenes, a dataset's task runs)
with its total, then report each unit as it finishes. What the user sees is the reporter the command
line installs for the run (``reporting``): bars with an ETA on a terminal, one plain line per
finished unit in a log or CI, nothing at all when a flow runs under a deployment, where Prefect's UI
shows the runs. Reports come from the flow's own process (episodes finish there, whichever runner
computed them), so no worker needs to know about the console.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import IO, Any, Protocol, TypeVar

from prefect.futures import PrefectFuture, as_completed

R = TypeVar("R")
CACHED = "Cached"


@dataclass
class Section:
    """One group of units: its counts and start time (wall clock of this process)."""

    name: str
    total: int
    unit: str
    done: int = 0
    cached: int = 0
    started: float = field(default_factory=time.perf_counter)

    @property
    def elapsed_s(self) -> float:
        return time.perf_counter() - self.started

    def eta_s(self) -> float | None:
        """Seconds left if every unit left is computed at the pace of those computed so far (a cached
        unit costs next to nothing, so it must not set the pace); None before the first computed one."""
        remaining = max(0, self.total - self.done)
        if remaining == 0:
            return 0.0
        computed = self.done - self.cached
        return None if computed == 0 else self.elapsed_s / computed * remaining


class ProgressReporter(Protocol):
    """What a flow tells the console: a section begins, a unit of it ends, the section ends."""

    def begin(self, section: Section) -> None: ...

    def advance(self, section: Section, cached: bool, note: str) -> None: ...

    def end(self, section: Section) -> None: ...


class SilentProgress:
    """The default: a flow run by a deployment or a test reports nothing to any console."""

    def begin(self, section: Section) -> None:
        pass

    def advance(self, section: Section, cached: bool, note: str) -> None:
        pass

    def end(self, section: Section) -> None:
        pass


def clock(seconds: float | None) -> str:
    """``1:05`` or ``1:02:09`` (``?`` when unknown): durations a person reads at a glance."""
    if seconds is None:
        return "?"
    minutes, secs = divmod(round(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


class PlainProgress:
    """One line per finished unit, for logs and CI, where a redrawn bar would be noise.

    Sections of more than ``max_lines`` units (a dataset's thousands of task runs) print at every
    ``1/max_lines`` of the way instead, and always at the end.
    """

    def __init__(self, stream: IO[str] | None = None, max_lines: int = 50) -> None:
        self.stream = stream or sys.stdout
        self.max_lines = max_lines

    def begin(self, section: Section) -> None:
        self._write(f"[{section.name}] {section.total} {section.unit}")

    def advance(self, section: Section, cached: bool, note: str) -> None:
        step = max(1, -(-section.total // self.max_lines))
        if section.done % step and section.done != section.total:
            return
        line = (f"[{section.name}] {section.done}/{section.total} {section.unit} "
                f"({section.cached} cached), {clock(section.elapsed_s)} elapsed, ETA {clock(section.eta_s())}")
        self._write(line + (f": {note}" if note else ""))

    def end(self, section: Section) -> None:
        pass

    def _write(self, line: str) -> None:
        """Straight to the stream: a flow's ``print`` goes to its log (``log_prints``), not here."""
        self.stream.write(line + "\n")
        self.stream.flush()


class RichProgress:
    """Bars on a terminal, one per section, with done / total, cached, elapsed and ETA."""

    def __init__(self, console: Any) -> None:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        self.progress = Progress(
            TextColumn("{task.description}"), BarColumn(bar_width=24), MofNCompleteColumn(),
            TextColumn("{task.fields[unit]}, {task.fields[cached]} cached"), TimeElapsedColumn(),
            TextColumn("ETA {task.fields[eta]}"), TextColumn("{task.fields[note]}", style="dim"),
            console=console, transient=False)
        self.ids: dict[int, Any] = {}

    def __enter__(self) -> RichProgress:
        self.progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.stop()

    def begin(self, section: Section) -> None:
        self.ids[id(section)] = self.progress.add_task(section.name, total=section.total, unit=section.unit,
                                                       cached=0, eta="?", note="")

    def advance(self, section: Section, cached: bool, note: str) -> None:
        self.progress.update(self.ids[id(section)], completed=section.done, cached=section.cached,
                             eta=clock(section.eta_s()), note=note[:60])

    def end(self, section: Section) -> None:
        self.progress.update(self.ids[id(section)], eta="done")


_reporter: list[ProgressReporter] = [SilentProgress()]


@contextmanager
def reporting(reporter: ProgressReporter) -> Iterator[ProgressReporter]:
    """Send the progress of every flow run in this process to ``reporter`` until the block ends."""
    _reporter.append(reporter)
    try:
        yield reporter
    finally:
        _reporter.pop()


class Tracker:
    """A section being worked through: ``tick`` once per finished unit."""

    def __init__(self, name: str, total: int, unit: str) -> None:
        self.section = Section(name, total, unit)
        self.reporter = _reporter[-1]
        self.reporter.begin(self.section)

    def tick(self, cached: bool, note: str = "") -> None:
        self.section.done += 1
        self.section.cached += int(cached)
        self.reporter.advance(self.section, cached, note)
        if self.section.done == self.section.total:
            self.reporter.end(self.section)

    def close(self) -> None:
        """End a section that stopped short of its total (a task whose expert attempts ran out)."""
        if self.section.done < self.section.total:
            self.reporter.end(self.section)


def all_cached(states: Iterable[str] | dict[str, int]) -> bool:
    """Whether every task run of a unit came from the cache (a unit with no task run is not cached)."""
    names = list(states)
    return bool(names) and all(name == CACHED for name in names)


def results_in_order(futures: Sequence[PrefectFuture[R]], finished: Callable[[int, R], None]) -> list[R]:
    """The futures' results in submission order; ``finished`` sees each (with its index) as soon as
    it is done, so a slow first episode does not hide the progress of the ones behind it."""
    index = {id(future): i for i, future in enumerate(futures)}
    for future in as_completed(list(futures)):
        finished(index[id(future)], future.result())
    return [future.result() for future in futures]
