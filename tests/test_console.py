"""What a researcher sees: progress with an ETA, no known noise, no traceback, a short episode verdict."""

from __future__ import annotations

import asyncio
import io
import json
import logging
import os
import pty
import re
import select
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from cli_runner import ROOT, CliRunner

from collabot.report.episode_summary import episode_json, episode_summary
from collabot.result import EpisodeResult
from collabot.third_party import OptionalPartsFilter
from flows.console import ShutdownCancellationFilter
from flows.progress import PlainProgress, Section, clock

# lines a successful run must not print: third-party start-up noise and Prefect's per-task chatter
NOISE = ("No private macro file", "private macro file", "robosuite_models", "mink-based", "Finished in state",
         "Starting temporary server", "Traceback", "CancelledError", "leaked", "Error flushing")


def test_eta_follows_the_computed_units_not_the_cached_ones():
    section = Section("s", total=4, unit="episodes", done=1, cached=1)
    assert section.eta_s() is None  # only a cached unit so far: nothing says how long one takes
    section.done, section.started = 3, section.started - 20.0  # 2 computed in 20 s, 1 left
    assert section.eta_s() == pytest.approx(10.0, rel=0.05)
    section.done = 4
    assert section.eta_s() == 0.0
    assert clock(None) == "?" and clock(65.4) == "1:05" and clock(3729) == "1:02:09"


def test_plain_progress_prints_one_line_per_unit_and_thins_out_long_sections():
    stream = io.StringIO()
    reporter = PlainProgress(stream, max_lines=10)
    short, long = Section("tbl", 3, "episodes"), Section("dataset", 100, "task runs")
    for section in (short, long):
        reporter.begin(section)
        for _ in range(section.total):
            section.done += 1
            reporter.advance(section, cached=False, note="")
    lines = stream.getvalue().splitlines()
    assert sum(line.startswith("[tbl] ") for line in lines) == 1 + 3
    assert sum(line.startswith("[dataset] ") for line in lines) == 1 + 10
    assert lines[3].startswith("[tbl] 3/3 episodes (0 cached)") and "ETA 0:00" in lines[3]


def _record(name: str, error: BaseException | None) -> logging.LogRecord:
    exc_info = (type(error), error, None) if error is not None else None
    return logging.LogRecord(name, logging.ERROR, __file__, 1, "Error flushing 1 events", None, exc_info)


def test_the_shutdown_filter_drops_only_the_servers_cancellations():
    shutdown = ShutdownCancellationFilter()
    try:
        try:
            raise asyncio.CancelledError("cancel scope")
        except asyncio.CancelledError as cancelled:
            raise RuntimeError("while flushing") from cancelled
    except RuntimeError as chained:
        assert not shutdown.filter(_record("prefect.server.services.task_run_recorder", chained))
        assert shutdown.filter(_record("prefect.flow_runs", chained))  # not the server's: it stays
    assert shutdown.filter(_record("prefect.server.services.task_run_recorder", ValueError("a real error")))
    assert shutdown.filter(_record("prefect.server.api", None))


def test_only_robosuites_optional_part_warnings_are_dropped():
    optional = OptionalPartsFilter()
    made = lambda text: logging.LogRecord("robosuite_logs", logging.WARNING, __file__, 1, text, None, None)  # noqa: E731
    assert not optional.filter(made("Could not import robosuite_models. Some robots may not be available."))
    assert optional.filter(made("Controller config is invalid"))


def test_importing_the_simulator_prints_no_robosuite_noise():
    """Python 3.12+ also warns as robosuite's and toppra's files are first compiled: those stay quiet."""
    done = subprocess.run([sys.executable, "-X", "pycache_prefix=" + str(Path(tempfile.mkdtemp())), "-c",
                           "import collabot.sim.env, collabot.planning.timing"], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    noise = [line for line in (done.stdout + done.stderr).splitlines() if "robosuite" in line or "Warning" in line]
    assert not noise, done.stderr


def test_torch_trains_after_a_camera_render_without_loading_triton():
    """PyPI's torch on Python 3.12+ brings triton; loaded after Mesa's llvmpipe rendered, it crashed
    the Diffusion Policy flow (SIGSEGV). With collabot imported, torch runs without it."""
    script = ("import collabot, mujoco, torch\n"
              "m = mujoco.MjModel.from_xml_string(\"<mujoco><worldbody><geom size='1 1 0.1' type='plane'/>"
              "</worldbody></mujoco>\")\n"
              "r = mujoco.Renderer(m, 32, 32); r.update_scene(mujoco.MjData(m)); r.render()\n"
              "from torch.utils._triton import has_triton_package\n"
              "net = torch.nn.Linear(4, 1); step = torch.optim.AdamW(net.parameters())\n"
              "net(torch.ones(2, 4)).sum().backward(); step.step()\n"
              "print('trained', has_triton_package())\n")
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.split() == ["trained", "False"], done.stderr[-2000:]


def _result(**changes) -> EpisodeResult:
    base = {"task": "tbl", "episode": 3, "seed": 7, "success": False, "failure_category": "slip_or_drop",
            "failure_reason": "the object slipped 4.1 cm in the grippers", "object_id": "table-01",
            "object_mass_kg": 10.0, "num_robots": 2, "perception_source": "cameras", "selector": "geometric",
            "num_candidates": 10, "selected_labels": "3 7", "max_slip_m": 0.041,
            "timings": {"scene": 0.1, "perception": 4.0, "capture": 2.0, "rollout": 20.0}}
    return EpisodeResult(**{**base, **changes})


def test_the_episode_verdict_is_short_and_says_why():
    text = episode_summary(_result(), Path("out/tbl.mp4"))
    lines = text.splitlines()
    assert len(lines) <= 25
    assert lines[1] == "verdict: FAILED (slip_or_drop): the object slipped 4.1 cm in the grippers"
    assert "max slip 4.10 cm" in text and "lift –" in text  # NaN: the episode never measured it
    assert "total 24.1" in text  # perception's parts (capture) are not counted twice
    assert lines[-1] == "video: out/tbl.mp4"
    assert "verdict: SUCCESS" in episode_summary(_result(success=True, failure_category="", failure_reason=""))
    row = json.loads(episode_json(_result()))
    assert row["lift_height_m"] is None and row["time_rollout_s"] == 20.0 and row["failure_category"] == "slip_or_drop"


TERMINAL = {"TERM": "xterm-256color", "COLUMNS": "160"}  # what the runs below see of the terminal


def _run_in_terminal(command: list[str], env: dict[str, str], timeout_s: float) -> tuple[int, str]:
    """``command`` with a pseudo-terminal as stdout and stderr: what a user at a terminal sees."""
    leader, follower = pty.openpty()
    process = subprocess.Popen(command, cwd=ROOT, env=env, stdin=subprocess.DEVNULL, stdout=follower,
                               stderr=follower, close_fds=True)
    os.close(follower)
    chunks = []
    while True:
        ready, _, _ = select.select([leader], [], [], timeout_s)
        if not ready:
            process.kill()
            raise AssertionError(f"no output for {timeout_s:.0f} s")
        try:
            chunk = os.read(leader, 65536)
        except OSError:  # the terminal closed: the process is done
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(leader)
    return process.wait(timeout=60), b"".join(chunks).decode(errors="replace")


@pytest.mark.slow
def test_collabot_run_shows_progress_on_a_terminal_and_in_a_log_and_no_noise(tmp_path: Path,
                                                                           run_cli: CliRunner) -> None:
    state = run_cli.state()
    args = ("run", "configs/experiments/smoke.yaml", "--set", "tasks.0.episodes=1",
            "--set", f"report_dir={tmp_path / 'report'}")

    code, screen = _run_in_terminal(run_cli.command(*args), run_cli.env(extra=TERMINAL), timeout_s=600)
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", screen)  # the terminal's control sequences
    assert code == 0, text[-3000:]
    assert re.search(r"smoke table2 .*1/1 episodes, 0 cached .*ETA", text), text[-3000:]
    assert not [line for line in text.splitlines() if any(noise in line for noise in NOISE)], text[-3000:]
    logs = list((state / "logs").glob("run-*.log"))
    assert len(logs) == 1 and "Finished in state Completed()" in logs[0].read_text()  # the chatter is kept there
    assert f"full log: {logs[0]}" in text

    done = run_cli(*args, env=TERMINAL, timeout=600)
    lines = done.stdout.splitlines()
    assert lines[:2] == ["[smoke table2] 1 episodes", lines[1]]
    assert re.fullmatch(r"\[smoke table2\] 1/1 episodes \(1 cached\), \d+:\d\d elapsed, ETA 0:00: episode 0: \w+",
                        lines[1]), lines[1]
    output = done.stdout + done.stderr
    assert not [line for line in output.splitlines() if any(noise in line for noise in NOISE)], output[-3000:]
    assert "nothing recomputed" in done.stdout


@pytest.mark.slow
def test_collabot_episode_prints_a_verdict_block_that_fits_a_screen(run_cli: CliRunner) -> None:
    done = run_cli("episode", "configs/tasks/table2.yaml", "--seed", "3", env=TERMINAL, check=False, timeout=600)
    lines = done.stdout.splitlines()
    assert done.returncode in (0, 1), done.stderr[-3000:]
    assert 5 <= len(lines) <= 25, done.stdout
    assert lines[1].startswith("verdict: SUCCESS" if done.returncode == 0 else "verdict: FAILED (")
    assert lines[-1].startswith("stage times [s]: scene ")
    assert not [line for line in done.stderr.splitlines() if any(noise in line for noise in NOISE)], done.stderr
