"""``collabot`` (``python -m flows.cli``) as the flow tests run it: in the repository root, with its own
state folder (Prefect home, results, artifact store) under the test's temporary folder and no Prefect API.
The ``run_cli`` fixture of ``conftest.py`` gives one per test."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TAIL_CHARS = 3000  # of stdout and of stderr, shown when a run that must succeed fails


@dataclass(frozen=True)
class CliRunner:
    """Runs ``collabot`` commands with every state folder ``<tmp_path>/<state>`` apart from the project's."""

    tmp_path: Path

    def state(self, name: str = "state") -> Path:
        """The state folder ``name``: ``COLLABOT_STATE`` of the runs given ``state=name``."""
        return self.tmp_path / name

    def env(self, state: str = "state", extra: Mapping[str, str | None] | None = None) -> dict[str, str]:
        """This process's environment with the state folder ``state`` and without ``PREFECT_API_URL``;
        ``extra`` entries are merged in last, and one whose value is None is removed."""
        folder = self.state(state)
        env = {**os.environ, "COLLABOT_STATE": str(folder), "PREFECT_HOME": str(folder / "prefect"),
               "PREFECT_RESULTS_LOCAL_STORAGE_PATH": str(folder / "results"),
               "COLLABOT_ARTIFACTS": str(folder / "artifacts")}
        env.pop("PREFECT_API_URL", None)
        for key, value in (extra or {}).items():
            if value is None:
                env.pop(key, None)
            else:
                env[key] = value
        return env

    @staticmethod
    def command(*args: str | Path) -> list[str]:
        """The command line of ``collabot *args`` with this interpreter."""
        return [sys.executable, "-m", "flows.cli", *map(str, args)]

    def __call__(self, *args: str | Path, state: str = "state", env: Mapping[str, str | None] | None = None,
                 check: bool = True, timeout: float = 900) -> subprocess.CompletedProcess[str]:
        """``collabot *args``, its output captured as text; with ``check`` its exit code must be 0."""
        done = subprocess.run(self.command(*args), cwd=ROOT, env=self.env(state, env), capture_output=True,
                              text=True, timeout=timeout)
        if check:
            assert done.returncode == 0, done.stdout[-TAIL_CHARS:] + done.stderr[-TAIL_CHARS:]
        return done
