"""Where a result came from: the code's commit and the versions of the packages that made it."""

from __future__ import annotations

import hashlib
import json
import os
import platform
import subprocess
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

from pydantic import BaseModel

from collabot.artifacts import atomic_write_text

_ROOT = Path(__file__).resolve().parents[1]
TRACKED_PACKAGES = ("collabot", "numpy", "torch", "open3d", "trimesh", "mujoco", "robosuite", "prefect", "cvxpy",
                    "h5py", "manifold3d")


def code_version() -> str:
    """``<commit>`` of the checkout, with ``-dirty`` when tracked files changed; the package version otherwise.

    The committed reports (``reports/``) are outputs, not code: a run rewriting them, or an earlier
    interrupted run's files there, leaves the code as committed.
    """
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=_ROOT, capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".",
                                ":(exclude)reports"], cwd=_ROOT, capture_output=True, text=True, timeout=10,
                               check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return f"collabot-{metadata.version('collabot')}"
    return commit + ("-dirty" if dirty else "")


def package_versions() -> dict[str, str]:
    """Installed versions of the packages that shape results (absent ones are left out)."""
    versions = {}
    for name in TRACKED_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return versions


def write_provenance(folder: Path, configs: dict[str, BaseModel], run: dict | None = None) -> Path:
    """``provenance.json`` beside a report: commit, config digests, package versions, machine, date,
    and ``run`` (facts of the run itself, such as its wall time) when given.

    A config enters as the SHA-256 of its canonical JSON dump, so two reports made from the same
    settings show the same digest whatever file they were loaded from.
    """
    record = {
        "code_version": code_version(),
        "configs": {name: hashlib.sha256(json.dumps(config.model_dump(mode="json"), sort_keys=True).encode())
                    .hexdigest() for name, config in configs.items()},
        "packages": package_versions(),
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "processor": platform.machine(), "cpus": os.cpu_count()},
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    if run is not None:
        record["run"] = run
    return atomic_write_text(Path(folder) / "provenance.json", json.dumps(record, indent=1, sort_keys=True))
