"""Where a result came from: the code's commit and the versions of the packages that made it."""

from __future__ import annotations

import subprocess
from importlib import metadata
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
TRACKED_PACKAGES = ("collabot", "numpy", "torch", "open3d", "trimesh", "mujoco", "robosuite", "prefect", "cvxpy",
                    "h5py", "manifold3d")


def code_version() -> str:
    """``<commit>`` of the checkout, with ``-dirty`` when tracked files changed; the package version otherwise."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=_ROOT, capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=_ROOT,
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()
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
