"""Faults injected into real ``collabot run`` processes, and what the next run makes of them.

Each fault runs the same small experiment the way a user would (``python -m flows.cli run``, its
own state folder) and compares the report it leaves with the report of an uninterrupted run:

- ``kill``: ``kill -9`` of the whole run once ``at`` cache records exist, then a rerun;
- ``truncate`` / ``delete`` / ``edit``: damage one stored artifact of a finished run, then a rerun
  (each on a state of its own: see ``damage``);
- ``pickle``: plant a pickle (one that would create a marker file when loaded) over a cache record
  and over a result file, then a rerun: the marker must never appear;
- ``concurrent``: two runs started together on one fresh state;
- ``vlm_outage``: a VLM whose endpoint is down, then up on the same address (needs a selection
  config with that provider).

``tests/test_faults.py`` runs each once on tiny configs; ``benchmarks/faults.py`` runs them at a
larger count and writes ``reports/reliability/``. Reports are compared without their timing columns.
"""

from __future__ import annotations

import csv
import os
import pickle
import re
import signal
import subprocess
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from cli_runner import ROOT, CliRunner
from vlm_server import ScriptedLLMServer

from collabot.artifacts import read_json

_STATES = re.compile(r"task runs: (.*)")
_TIMING = re.compile(r"^time_|seconds|_s$|duration|wall")
_STORED = re.compile(r"^/.*/(?=artifacts/)")  # an artifact's path, from its state folder on


@dataclass(frozen=True)
class Outcome:
    """One injected fault: where it went, what the run after it did, and whether its report matched."""

    fault: str
    where: str
    outcome: str
    recomputed: int
    matched: bool
    seconds: float


@dataclass
class Experiment:
    """A small experiment run through the command line in state folders under ``root``.

    Args:
        root: a scratch folder; every run gets ``<root>/<state>`` and a report folder of its own.
        config: the experiment file.
        overrides: ``--set`` overrides applied to every run.
        env: extra environment of every run (a provider's key, say).
    """

    root: Path
    config: Path
    overrides: tuple[str, ...] = ()
    env: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.cli = CliRunner(self.root)
        self._reports = Counter[str]()

    def command(self, report: Path) -> list[str]:
        sets = [arg for override in (*self.overrides, f"report_dir={report}") for arg in ("--set", override)]
        return self.cli.command("run", self.config, *sets)

    def report_dir(self, state: str) -> Path:
        self._reports[state] += 1
        return self.root / f"report-{state}-{self._reports[state]}"

    def start(self, state: str) -> tuple[subprocess.Popen[str], Path]:
        """A run in its own process group (so ``kill`` reaches its workers and Prefect's server)."""
        report = self.report_dir(state)
        process = subprocess.Popen(self.command(report), cwd=ROOT, env=self.cli.env(state, self.env),
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                   start_new_session=True)
        return process, report

    def run(self, state: str, timeout: float = 1800) -> tuple[Counter[str], Path]:
        """Run to the end (exit code 0): the task states it printed and its report folder."""
        process, report = self.start(state)
        return finish(process, timeout), report

    def records(self, state: str) -> list[Path]:
        """The cache records of ``state`` (their metadata files)."""
        folder = self.cli.state(state) / "results" / "records"
        return [path for path in folder.glob("*") if not path.name.startswith(".")] if folder.is_dir() else []

    def artifacts(self, state: str, stage: str) -> list[Path]:
        return sorted((self.cli.state(state) / "artifacts" / stage).glob("*.json"))


def finish(process: subprocess.Popen[str], timeout: float = 1800) -> Counter[str]:
    """Wait for ``process``; its printed task states (``task runs: 7 cached, 2 completed``)."""
    output, _ = process.communicate(timeout=timeout)
    if process.returncode != 0:
        raise AssertionError(f"run exited {process.returncode}:\n{output[-3000:]}")
    return task_states(output)


def task_states(output: str) -> Counter[str]:
    found = _STATES.findall(output)
    if not found:
        raise AssertionError(f"no 'task runs:' line in the output:\n{output[-3000:]}")
    return Counter({name: int(count) for count, name in (part.split(" ", 1) for part in found[-1].split(", "))})


def report_rows(folder: Path) -> dict[str, list[dict[str, str]]]:
    """Every CSV of a report folder, without its timing columns and with artifact paths taken from their
    state folder on: what two runs must agree on."""
    tables = {}
    for path in sorted(folder.glob("*.csv")):
        with open(path) as handle:
            rows = csv.DictReader(handle)
            tables[path.name] = [{k: _STORED.sub("", v) for k, v in row.items() if not _TIMING.search(k)}
                                 for row in rows]
    if not tables:
        raise AssertionError(f"{folder}: no CSV report")
    return tables


# ----------------------------------------------------------------------------------------------- faults


def baseline(experiment: Experiment, state: str = "baseline") -> tuple[Counter[str], dict]:
    """An uninterrupted cold run: its task states and report, the reference of every fault."""
    states, report = experiment.run(state)
    return states, report_rows(report)


def kill(experiment: Experiment, reference: dict, total: int, at: int, state: str) -> Outcome:
    """``kill -9`` once ``at`` cache records exist, rerun; at most the stages not yet recorded recompute."""
    clock = time.perf_counter()
    process, _ = experiment.start(state)
    while len(experiment.records(state)) < at and process.poll() is None:
        time.sleep(0.2)
    if process.poll() is not None:
        raise AssertionError(f"the run ended before {at} records existed")
    os.killpg(process.pid, signal.SIGKILL)
    process.communicate()
    kept = len(experiment.records(state))
    states, report = experiment.run(state)
    recomputed = states["completed"]
    lost = total - kept  # stages without a record when it died: the most a rerun may compute
    outcome = f"{kept} records kept, {recomputed} of {lost} unrecorded recomputed"
    return Outcome("kill -9", f"after {at} of {total} records", outcome, recomputed,
                   report_rows(report) == reference and recomputed <= lost, time.perf_counter() - clock)


def damage(experiment: Experiment, reference: dict, state: str, stage: str, how: str) -> Outcome:
    """Truncate, delete or edit one ``stage`` artifact of a finished run; the rerun recomputes it.

    ``state`` must hold only what its last run used: a cold run's state, or one resumed after a kill.
    After a fault it no longer does (a recomputed artifact records a new wall time, so it has a new
    digest and the tasks after it new keys, and the old files stay behind unused), so every fault
    that damages files gets a state of its own.
    """
    clock = time.perf_counter()
    (path, *_) = experiment.artifacts(state, stage)
    if how == "truncate":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif how == "delete":
        path.unlink()
    elif how == "edit":  # still valid JSON, with a different value
        path.write_text(path.read_text().replace('"value"', '"TAMPERED": true, "value"', 1))
    else:
        raise ValueError(f"unknown damage {how!r}")
    states, report = experiment.run(state)
    # the damaged task at least computes again (the state held nothing unused), and nothing edited shows
    matched = report_rows(report) == reference and "TAMPERED" not in _all_text(report) and states["completed"] >= 1
    return Outcome(how, f"{stage} artifact", f"{dict(states)}", states["completed"], matched,
                   time.perf_counter() - clock)


class _Planted:
    """A pickle that, if ever loaded, creates ``marker``."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def plant_pickles(experiment: Experiment, reference: dict, state: str) -> Outcome:
    """Replace one cache record and one other record's result file with pickles; none may run
    (``state`` as for ``damage``)."""
    clock = time.perf_counter()
    marker = experiment.root / f"pickle-ran-{state}"
    payload = pickle.dumps(_Planted(marker))
    first, second, *_ = sorted(experiment.records(state))
    first.write_bytes(payload)
    result_file = Path(read_json(second)["storage_key"])
    result_file.write_bytes(payload)
    states, report = experiment.run(state)
    matched = report_rows(report) == reference and not marker.exists() and states["completed"] >= 2
    return Outcome("planted pickle", "a cache record and a result file", f"{dict(states)}; marker "
                   f"{'CREATED' if marker.exists() else 'absent'}", states["completed"], matched,
                   time.perf_counter() - clock)


def concurrent(experiment: Experiment, reference: dict, total: int, state: str) -> Outcome:
    """Two runs of one experiment started together on a fresh state: both reports match, each task once."""
    clock = time.perf_counter()
    (one, report_one), (two, report_two) = experiment.start(state), experiment.start(state)
    states_one, states_two = finish(one), finish(two)
    computed = states_one["completed"] + states_two["completed"]
    matched = report_rows(report_one) == reference == report_rows(report_two) and computed == total
    return Outcome("two concurrent runs", "one fresh state", f"{dict(states_one)} | {dict(states_two)}",
                   computed, matched, time.perf_counter() - clock)


def vlm_outage(root: Path, config: dict, port: int) -> Outcome:
    """A Table I config (``config``, a dict) whose one provider's ``base_url`` is ``127.0.0.1:port``,
    run while nothing listens there, then with the server up: the second run must ask it again."""
    clock = time.perf_counter()
    path = root / "vlm_outage.yaml"
    path.write_text(yaml.safe_dump(config))
    experiment = Experiment(root, path, env={"COLLABOT_FAULTS_VLM_KEY": "sk-faults-0000"})
    _, down = experiment.run("vlm_outage")
    failed = _vlm_status(down)
    with ScriptedLLMServer(default="ANSWER: [1, 2]", port=port) as server:
        states_up, up = experiment.run("vlm_outage")
        asked = len(server.received)
    answered = _vlm_status(up)
    matched = failed.startswith("vlm_error") and asked == 1 and not answered.startswith("vlm_error")
    return Outcome("vlm endpoint down, then up", "the provider's address", f"down: {failed[:60]!r}; up: "
                   f"{asked} request(s), {answered[:40]!r}", states_up["completed"], matched,
                   time.perf_counter() - clock)


def selection_config(report: Path, providers: list[str] | tuple[str, ...] = ()) -> dict:
    """A one-scene Table I at a small camera resolution (the quickest run with cached stages), with
    the provider files ``providers``, reporting to ``report``."""
    return {"kind": "grasp_selection", "name": "faults",
            "scenes": [{"label": "TABLE-2", "task": str(ROOT / "configs/tasks/table2.yaml"), "seed": 3}],
            "selectors": ["geometric"], "providers": list(providers),
            "stages": {"perception": {"source": "cameras", "segmenter": "geometric", "image_width": 240,
                                      "image_height": 180}, "grasping": {"source": "analytic"}},
            "report_dir": str(report)}


def vlm_provider(root: Path, port: int) -> Path:
    """A provider file for ``vlm_outage``: an OpenAI-style endpoint at ``port``, one quick retry."""
    path = root / "faults-vlm.yaml"
    path.write_text(yaml.safe_dump({
        "kind": "openai", "model": "faults-vlm", "base_url": f"http://127.0.0.1:{port}/v1",
        "api_key_env": "COLLABOT_FAULTS_VLM_KEY", "max_retries": 1, "backoff_s": 0.01, "timeout_s": 30}))
    return path


def _vlm_status(report: Path) -> str:
    with open(report / "selections.csv") as handle:
        (row,) = [row for row in csv.DictReader(handle) if row["selector"] == "faults-vlm"]
    return row["status"]



def _all_text(folder: Path) -> str:
    return "".join(path.read_text(errors="replace") for path in folder.rglob("*") if path.suffix in {".csv", ".md"})
