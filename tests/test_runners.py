"""The task runner is a config choice: each kind builds its runner, a flow on a local pool runs as many
tasks at once as the config asks, nonsense is a one-line error, and a dask LocalCluster gives the same
episode results as the sequential runner."""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

import pytest
from prefect import flow, task
from prefect.cache_policies import NO_CACHE
from prefect.task_runners import ProcessPoolTaskRunner, ThreadPoolTaskRunner
from prefect.testing.utilities import prefect_test_harness

from collabot.config import load_experiment
from collabot.errors import ConfigError
from collabot.experiment_options import RunnerOptions
from flows.runners import run_flow, task_runner_for

SMOKE = Path(__file__).resolve().parents[1] / "configs" / "experiments" / "smoke.yaml"


def test_local_kinds_build_pools_of_the_asked_size() -> None:
    """Prefect's pool runners compare equal when their sizes are: a pool of the asked size, one way or the other."""
    assert task_runner_for(RunnerOptions()) == ThreadPoolTaskRunner(max_workers=1)
    assert task_runner_for(RunnerOptions(kind="threads", workers=3)) == ThreadPoolTaskRunner(max_workers=3)
    assert task_runner_for(RunnerOptions(kind="threads", workers=3)) != ThreadPoolTaskRunner(max_workers=2)
    assert task_runner_for(RunnerOptions(kind="processes", workers=2)) == ProcessPoolTaskRunner(max_workers=2)


class Span(NamedTuple):
    """Where and when one task run ran [s since the epoch], and whether its rendezvous was met."""

    pid: int
    thread: int
    start: float
    end: float
    met: bool


@task(cache_policy=NO_CACHE)  # the runs are identical: a cached one would not occupy a worker
def occupy(index: int, rendezvous: str, together: int) -> Span:
    """Wait until ``together`` runs have started (60 s at most), then hold the worker 0.5 s more.

    On a pool of ``together`` workers or more, the first ``together`` runs are then running at once.
    """
    start = time.time()
    folder = Path(rendezvous)
    (folder / f"{index}.started").touch()
    while not (met := len(list(folder.glob("*.started"))) >= together) and time.time() < start + 60:
        time.sleep(0.05)
    time.sleep(0.5)
    return Span(os.getpid(), threading.get_ident(), start, time.time(), met)


@flow
def occupy_workers(runs: int, rendezvous: str, together: int) -> list[Span]:
    futures = [occupy.submit(index, rendezvous, together) for index in range(runs)]
    return [future.result() for future in futures]


def most_at_once(spans: list[Span]) -> int:
    """The largest number of spans that overlap in time."""
    events = sorted([(span.start, 1) for span in spans] + [(span.end, -1) for span in spans])
    running = most = 0
    for _, change in events:
        running += change
        most = max(most, running)
    return most


@pytest.fixture(scope="module")
def prefect_server() -> Iterator[None]:
    """A temporary Prefect server for the flows and (through the flows' settings) their workers, stopped
    here rather than at exit, when pytest has closed the output its log lines would go to."""
    with prefect_test_harness(server_startup_timeout=None):  # None: prefect.toml's startup timeout
        yield


@pytest.mark.slow
@pytest.mark.parametrize(("options", "workers"), [(RunnerOptions(), 1), (RunnerOptions(kind="threads", workers=3), 3),
                                                  (RunnerOptions(kind="processes", workers=2), 2)],
                         ids=["sequential", "threads", "processes"])
def test_a_flow_on_a_local_pool_runs_as_many_tasks_at_once_as_it_has_workers(
        tmp_path: Path, prefect_server: None, options: RunnerOptions, workers: int) -> None:
    spans = run_flow(occupy_workers, options, 2 * workers, str(tmp_path), workers)
    assert len(spans) == 2 * workers and all(span.met for span in spans)  # at least `workers` ran at once
    assert most_at_once(spans) == workers  # and never more
    assert len({(span.pid, span.thread) for span in spans}) == workers  # each worker took its share
    pids = {span.pid for span in spans}
    if options.kind == "processes":
        assert len(pids) == workers and os.getpid() not in pids
    else:
        assert pids == {os.getpid()}


def test_dask_starts_a_local_cluster_or_joins_a_scheduler():
    from prefect_dask import DaskTaskRunner

    local = task_runner_for(RunnerOptions(kind="dask", workers=2))
    remote = task_runner_for(RunnerOptions(kind="dask", address="tcp://127.0.0.1:8786"))
    assert isinstance(local, DaskTaskRunner) and local.address is None
    assert local.cluster_kwargs == {"n_workers": 2, "threads_per_worker": 1, "processes": True}
    assert isinstance(remote, DaskTaskRunner) and remote.address == "tcp://127.0.0.1:8786"


def test_ray_joins_its_cluster():
    prefect_ray = pytest.importorskip("prefect_ray")
    runner = task_runner_for(RunnerOptions(kind="ray", address="ray://127.0.0.1:10001"))
    assert isinstance(runner, prefect_ray.RayTaskRunner) and runner.address == "ray://127.0.0.1:10001"


@pytest.mark.parametrize(("options", "module", "package"),
                         [(RunnerOptions(kind="ray", address="auto"), "prefect_ray", "prefect-ray"),
                          (RunnerOptions(kind="dask"), "prefect_dask", "prefect-dask")])
def test_a_missing_package_names_the_kind(monkeypatch, options, module, package):
    monkeypatch.setitem(sys.modules, module, None)  # makes the import fail as if not installed
    with pytest.raises(ConfigError, match=rf"^runner\.kind: kind {options.kind} needs {package}") as error:
        task_runner_for(options)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["runner.kind=cluster"], "runner.kind: Input should be 'sequential'"),
        (["runner.kind=ray"], "kind ray needs address"),
        (["runner.kind=threads", "runner.address=tcp://127.0.0.1:8786"], "address is for kind dask or ray"),
        (["runner.kind=dask", "runner.address=tcp://127.0.0.1:8786", "runner.workers=2"], "a running cluster has"),
        (["runner.workers=4"], "workers sizes a local pool"),
        (["runner.kind=threads", "runner.workers=0"], "runner.workers: Input should be greater than or equal to 1"),
        (["runner.result_storage=s3://bucket/runs"], "s3:// is not supported"),
        (["runner.nodes=3"], "runner.nodes: unknown key"),
    ],
)
def test_nonsense_is_a_one_line_error(overrides, message):
    with pytest.raises(ConfigError) as error:
        load_experiment(SMOKE, overrides)
    assert str(error.value).startswith(str(SMOKE)) and message in str(error.value) and "\n" not in str(error.value)


def test_result_storage_is_a_folder(tmp_path):
    assert RunnerOptions().storage_path is None
    assert RunnerOptions(result_storage=f"file://{tmp_path}").storage_path == tmp_path.resolve()
    assert RunnerOptions(kind="dask", result_storage="shared/runs").storage_path == Path("shared/runs").resolve()


def _rows(outcome) -> list[dict]:
    """Result rows without their wall times, the numbered image by its (content-addressed) name."""
    return [{key: Path(value).name if key == "numbered_image" else value for key, value in result.as_row().items()
             if not key.startswith("time_")} for result in outcome.results]


def _differences(actual: list[dict], expected: list[dict]) -> list[tuple]:
    """(episode, column, value, expected) wherever two runs' rows differ by more than float rounding.

    grasp_f_max's last digits depend on what the process solved before: the sequential run's
    second episode follows its first in one process (a worker's need not, and ``collabot episode``
    alone gives the worker's value), so floats are compared to 1e-9."""
    def same(a, b) -> bool:
        if isinstance(a, float) and isinstance(b, float):
            return math.isclose(a, b, rel_tol=1e-9) or (math.isnan(a) and math.isnan(b))
        return a == b

    assert [list(row) for row in actual] == [list(row) for row in expected]
    return [(index, key, row[key], want[key]) for index, (row, want) in enumerate(zip(actual, expected, strict=True))
            for key in row if not same(row[key], want[key])]


@pytest.mark.slow
def test_dask_local_cluster_gives_the_sequential_results(tmp_path, prefect_server):
    from flows.experiment import run_experiment

    def run(name: str, *runner: str):
        config = load_experiment(SMOKE, ["tasks.0.episodes=2", "stages.perception.source=mesh",
                                         f"report_dir={tmp_path / name / 'report'}",
                                         f"runner.result_storage={tmp_path / name}", *runner])
        return run_experiment(config)

    before = os.environ.get("COLLABOT_ARTIFACTS")
    sequential = run("sequential")
    on_dask = run("dask", "runner.kind=dask", "runner.workers=2")
    assert sequential.task_states == on_dask.task_states == {"Completed": 18}  # 9 stages x 2 episodes, each store
    assert [(r.task, r.episode) for r in on_dask.results] == [("table2", 0), ("table2", 1)]
    assert _differences(_rows(on_dask), _rows(sequential)) == []
    assert any((tmp_path / "dask" / "artifacts" / "result").iterdir())
    assert any((tmp_path / "dask" / "results").iterdir())
    assert os.environ.get("COLLABOT_ARTIFACTS") == before  # result_storage set it for the run only

    again = run("dask", "runner.kind=dask", "runner.workers=2")  # the workers find the cache records too
    assert again.task_states == {"Cached": 18}
    assert _differences(_rows(again), _rows(on_dask)) == []
