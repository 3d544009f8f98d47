"""The fault-injection suite once, on tiny configs (``benchmarks/faults.py`` runs it at a larger count).

Each case starts real ``collabot run`` processes with their own state folders and compares the
report the run after the fault leaves with an uninterrupted run's report (timing columns aside).
"""

from __future__ import annotations

from pathlib import Path

import fault_injection as faults
import pytest
import yaml
from cli_runner import ROOT
from vlm_server import free_port

pytestmark = pytest.mark.slow

SMOKE = ROOT / "configs/experiments/smoke.yaml"
# two episodes at once in worker processes: the case where finished stages used to be lost to a kill
TWO_WORKERS = ("tasks.0.episodes=2", "runner.kind=processes", "runner.workers=2",
               "stages.perception.image_width=240", "stages.perception.image_height=180")


@pytest.fixture
def selection(tmp_path: Path) -> faults.Experiment:
    config = tmp_path / "table1.yaml"
    config.write_text(yaml.safe_dump(faults.selection_config(tmp_path / "report")))
    return faults.Experiment(tmp_path, config)


def test_damaged_artifacts_and_planted_pickles_are_recomputed_to_the_same_report(selection):
    states, reference = faults.baseline(selection)
    assert states == {"completed": 5}
    outcomes = [faults.damage(selection, reference, "baseline", "candidates", "truncate")]
    for state, fault in (("edited", lambda: faults.damage(selection, reference, "edited", "score", "edit")),
                         ("planted", lambda: faults.plant_pickles(selection, reference, "planted"))):
        faults.baseline(selection, state)  # each fault on a state its last run used whole
        outcomes.append(fault())
    assert all(outcome.matched for outcome in outcomes), outcomes
    assert all(1 <= outcome.recomputed < 5 for outcome in outcomes), outcomes  # the damaged task on, not all


def test_two_runs_started_together_on_a_fresh_state_compute_each_task_once(selection):
    states, reference = faults.baseline(selection)
    outcome = faults.concurrent(selection, reference, sum(states.values()), "together")
    assert outcome.matched, outcome
    assert (selection.cli.state("together") / "prefect" / "initialised").is_file()


def test_kill_9_mid_run_loses_at_most_the_stages_in_flight(tmp_path):
    experiment = faults.Experiment(tmp_path, SMOKE, TWO_WORKERS)
    states, reference = faults.baseline(experiment)
    outcome = faults.kill(experiment, reference, sum(states.values()), 6, "killed")
    assert outcome.matched, outcome
    assert not list((experiment.cli.state("killed") / "results" / "locks").glob("*.lock"))


def test_an_endpoint_that_was_down_is_asked_by_the_next_run(tmp_path):
    port = free_port()
    provider = faults.vlm_provider(tmp_path, port)
    outcome = faults.vlm_outage(tmp_path, faults.selection_config(tmp_path / "report", [str(provider)]), port)
    assert outcome.matched, outcome
