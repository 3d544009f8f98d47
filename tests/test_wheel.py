"""The built wheel works without the repository: its package data (MJCF assets, prompts) travels in it.

The wheel goes into a fresh virtual environment outside the repository. Its dependencies are the
ones this suite runs on (that environment's site-packages on the path, after the new one's own):
installing them again would take minutes and gigabytes and test pip, not the wheel.
"""

from __future__ import annotations

import site
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]


def _run(command: list, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([str(part) for part in command], cwd=cwd, capture_output=True, text=True, timeout=timeout)


def test_the_wheel_carries_its_data_and_runs_doctor_and_an_episode_outside_the_repository(tmp_path):
    built = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                  "-w", tmp_path / "wheels", ROOT], cwd=tmp_path)
    assert built.returncode == 0, built.stderr[-3000:]
    (wheel,) = (tmp_path / "wheels").glob("collabot-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "collabot/sim/assets/room.xml" in names
    for prompt in ("grasp_selection/task.txt", "grasp_selection/module_a_metrics.txt", "constraints/task.txt"):
        assert f"collabot/vlm/prompts/{prompt}" in names, prompt
    assert {"flows/experiment.py", "tasks/episode.py"} <= set(names)
    assert not [name for name in names if name.startswith(("tests/", "configs/", "reports/"))]

    venv = tmp_path / "venv"
    made = _run([sys.executable, "-m", "venv", venv], cwd=tmp_path)
    assert made.returncode == 0, made.stderr
    python = venv / "bin" / "python"
    purelib = _run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=tmp_path)
    dependencies = [sysconfig.get_paths()["purelib"], *site.getsitepackages()]
    Path(purelib.stdout.strip(), "suite_dependencies.pth").write_text("\n".join(dict.fromkeys(dependencies)) + "\n")
    installed = _run([python, "-m", "pip", "install", "-q", "--no-deps", wheel], cwd=tmp_path)
    assert installed.returncode == 0, installed.stderr[-3000:]

    where = _run([python, "-c", "import collabot, flows; print(collabot.__file__, flows.__file__)"], cwd=tmp_path)
    assert where.returncode == 0, where.stderr
    assert all(Path(line).is_relative_to(venv) for line in where.stdout.split()), where.stdout  # not the checkout
    prompt = _run([python, "-c", "from collabot.vlm.prompt import grasp_selection_prompt as p; "
                   "print(p('full', 'carry it', 'table', 2, 10))"], cwd=tmp_path)
    assert prompt.returncode == 0 and "table" in prompt.stdout, prompt.stderr

    doctor = _run([venv / "bin" / "collabot", "doctor"], cwd=tmp_path)
    assert doctor.returncode == 0, doctor.stderr
    assert "rendering: egl: working" in doctor.stdout and "robosuite 1.5.1" in doctor.stdout

    task = tmp_path / "table2.yaml"
    task.write_text((ROOT / "configs" / "tasks" / "table2.yaml").read_text())
    episode = _run([venv / "bin" / "collabot", "episode", task, "--seed", "3"], cwd=tmp_path)
    assert episode.returncode in (0, 1), episode.stderr[-3000:]
    assert episode.stdout.splitlines()[1].startswith("verdict: "), episode.stdout
