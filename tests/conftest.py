"""Shared fixtures: small scenes and configs (no network, no downloads)."""

from __future__ import annotations

import gc
import os
import tempfile
from pathlib import Path

# Isolate Prefect before any test module imports it: a throwaway home, no API server.
os.environ.setdefault("PREFECT_HOME", tempfile.mkdtemp(prefix="collabot-prefect-"))
os.environ.pop("PREFECT_API_URL", None)

import numpy as np
import pytest
from cli_runner import CliRunner

from collabot.perception import sample_object_cloud
from collabot.pipeline.options import StageOptions
from collabot.scene import sample_scene
from collabot.scene.options import TaskConfig


@pytest.fixture(autouse=True, scope="module")
def _collect_garbage_after_each_module():
    """Environments a test builds outside the pool hold reference cycles (``collabot.sim.env_pool``):
    collected now, they do not pile up over the session (it reached 19 GB of address space, and
    forking ffmpeg from it failed)."""
    yield
    gc.collect()


@pytest.fixture(scope="session")
def task_config() -> TaskConfig:
    return TaskConfig(name="table2", instruction="carry the table")


@pytest.fixture(scope="session")
def stages() -> StageOptions:
    return StageOptions()


@pytest.fixture(scope="session")
def scene(task_config):
    return sample_scene(task_config, seed=3)


@pytest.fixture(scope="session")
def cloud(scene):
    return sample_object_cloud(scene.object, scene.T_w_init, 6000, 0.002, np.random.default_rng(0))


@pytest.fixture
def run_cli(tmp_path: Path) -> CliRunner:
    """``run_cli(*args, state="state", env=None, check=True, timeout=900)`` runs ``collabot *args`` in the
    repository root with the state folder ``tmp_path / state`` (see ``cli_runner.CliRunner``)."""
    return CliRunner(tmp_path)
