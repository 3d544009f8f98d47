"""The fault-injection suite at a larger count: ``reports/reliability/faults.{md,csv}``.

Usage: ``.venv/bin/python benchmarks/faults.py [--count C] [--out reports/reliability]``. Runs real
``collabot run`` processes in a scratch folder (``tests/fault_injection.py`` says what each fault
does) on two small experiments: a one-scene Table I (quick, five cached stages) and the smoke
experiment's two episodes on two worker processes (eighteen stages, where a kill catches stages in
flight). ``--count`` scales how many points and artifacts are hit. Prints one line per fault and
writes the table with each fault, where it was injected, the outcome, the tasks the next run
computed and whether its report matched the uninterrupted run's.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from dataclasses import asdict
from pathlib import Path

import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # the suite lives beside the tests that run it once

import fault_injection as faults  # noqa: E402
from vlm_server import free_port  # noqa: E402

from collabot.artifacts import atomic_write_text  # noqa: E402
from collabot.config import load_run_config  # noqa: E402
from collabot.provenance import write_provenance  # noqa: E402

SMOKE = ROOT / "configs/experiments/smoke.yaml"
TWO_WORKERS = ("tasks.0.episodes=2", "runner.kind=processes", "runner.workers=2",
               "stages.perception.image_width=240", "stages.perception.image_height=180")
SELECTION_STAGES = ("candidates", "perception", "score", "scene")
EPISODE_STAGES = ("result", "rollout", "motion", "refine")
DAMAGE = ("truncate", "delete", "edit")


def selection_faults(root: Path, count: int) -> list[faults.Outcome]:
    """Damage and pickles, each on a fresh state (``faults.damage`` says why), and concurrent runs."""
    config = root / "table1.yaml"
    config.write_text(yaml.safe_dump(faults.selection_config(root / "report")))
    experiment = faults.Experiment(root, config)
    states, reference = faults.baseline(experiment)
    total = sum(states.values())
    outcomes = []
    for index in range(count * len(DAMAGE)):
        stage, how = SELECTION_STAGES[index % len(SELECTION_STAGES)], DAMAGE[index % len(DAMAGE)]
        faults.baseline(experiment, f"{how}-{index}")
        outcomes.append(faults.damage(experiment, reference, f"{how}-{index}", stage, how))
    for round_ in range(count):
        faults.baseline(experiment, f"planted-{round_}")
        outcomes.append(faults.plant_pickles(experiment, reference, f"planted-{round_}"))
        outcomes.append(faults.concurrent(experiment, reference, total, f"together-{round_}"))
    return outcomes


def episode_faults(root: Path, count: int) -> list[faults.Outcome]:
    """Kills at spread points, then one damaged artifact in each resumed state (whole again by then)."""
    experiment = faults.Experiment(root, SMOKE, TWO_WORKERS)
    states, reference = faults.baseline(experiment)
    total = sum(states.values())
    points = sorted({max(1, round(total * (i + 1) / (2 * count + 1))) for i in range(2 * count)})
    outcomes = []
    for index, at in enumerate(points):
        outcomes.append(faults.kill(experiment, reference, total, at, f"killed-{at}"))
        stage, how = EPISODE_STAGES[index % len(EPISODE_STAGES)], DAMAGE[index % len(DAMAGE)]
        outcomes.append(faults.damage(experiment, reference, f"killed-{at}", stage, how))
    return outcomes


def vlm_faults(root: Path, count: int) -> list[faults.Outcome]:
    outcomes = []
    for round_ in range(count):
        folder = root / f"vlm-{round_}"
        folder.mkdir()
        port = free_port()
        provider = faults.vlm_provider(folder, port)
        outcomes.append(faults.vlm_outage(folder, faults.selection_config(folder / "report", [str(provider)]), port))
    return outcomes


def markdown(table: pd.DataFrame, seconds: float, count: int) -> str:
    matched = int(table["matched"].sum())
    lines = [f"# Fault injection ({len(table)} faults, count {count})", "",
             f"{matched} of {len(table)} runs after a fault left the uninterrupted run's report "
             f"(timing columns aside); the suite took {seconds / 60:.1f} min. Made by `benchmarks/faults.py "
             f"--count {count}`; what each fault does: `tests/fault_injection.py`.", "",
             table.to_markdown(index=False, floatfmt=".1f"), ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=2)
    parser.add_argument("--out", type=Path, default=ROOT / "reports" / "reliability")
    args = parser.parse_args()
    clock = time.perf_counter()
    outcomes = []
    with tempfile.TemporaryDirectory(prefix="collabot-faults-") as scratch:
        for name, suite in (("selection", selection_faults), ("episodes", episode_faults), ("vlm", vlm_faults)):
            folder = Path(scratch) / name
            folder.mkdir()
            for outcome in suite(folder, args.count):
                print(f"{outcome.fault:<22} {outcome.where:<34} matched={outcome.matched!s:<5} "
                      f"recomputed={outcome.recomputed:<3} {outcome.outcome}", flush=True)
                outcomes.append(outcome)
    seconds = time.perf_counter() - clock
    table = pd.DataFrame([asdict(outcome) for outcome in outcomes])
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / "faults.csv", table.to_csv(index=False))
    atomic_write_text(args.out / "faults.md", markdown(table, seconds, args.count))
    configs = {"smoke": load_run_config(SMOKE, list(TWO_WORKERS))}
    write_provenance(args.out, configs, run={"count": args.count, "seconds": round(seconds, 1),
                                             "faults": len(table), "matched": int(table["matched"].sum())})
    print(f"{int(table['matched'].sum())}/{len(table)} matched in {seconds:.0f} s: {args.out / 'faults.md'}")


if __name__ == "__main__":
    main()
