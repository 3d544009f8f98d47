"""``collabot doctor`` reports rendering, the installed packages' versions and the providers without
printing any key, and says what is missing or broken instead of failing."""

from __future__ import annotations

import importlib.metadata
import os
import sys

import mujoco
import pytest
from cli_runner import CliRunner

from collabot import doctor

pytestmark = pytest.mark.slow  # a MuJoCo render and every provider SDK imported: seconds per test

SECRET = "sk-test-secret-value"


def installed(distribution: str) -> str:
    """What doctor must print for ``distribution``: its installed version, or ``missing``."""
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return "missing"


def test_doctor_reports_what_is_installed_and_never_prints_a_key(run_cli: CliRunner) -> None:
    done = run_cli("doctor", env={"OPENAI_API_KEY": SECRET, "ANTHROPIC_API_KEY": None}, timeout=120)
    lines = done.stdout.splitlines()
    assert f"rendering: {os.environ['MUJOCO_GL']}: working" in lines  # the backend collabot chose
    packages = lines[lines.index("packages:") + 1:lines.index("providers:")]
    assert packages == [f"  {name} {installed(name)}" for name in doctor.PACKAGES]
    providers = {line.split(":")[0].strip(): line for line in lines[lines.index("providers:") + 1:]}
    assert providers["openai"].startswith("  openai: configured (OPENAI_API_KEY set), sdk openai ")
    assert providers["anthropic"].startswith("  anthropic: not configured (set ANTHROPIC_API_KEY), ")
    assert providers["anthropic"].endswith(": not usable")  # no key, whatever the SDK
    for kind, (_, distribution) in doctor.PROVIDER_SDKS.items():
        if installed(distribution) != "missing":
            assert f"sdk {distribution} {installed(distribution)}" in providers[kind]
    assert SECRET not in done.stdout + done.stderr


def test_a_missing_package_is_named_not_raised(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(doctor, "rendering_backend", lambda: "egl: working")  # no GL context in this process
    monkeypatch.setattr(doctor, "PACKAGES", ("numpy", "collabot-no-such-package"))
    monkeypatch.setattr(doctor, "PROVIDER_SDKS", {})  # not the subject here, and slow to import
    lines = doctor.report().splitlines()
    packages = lines[lines.index("packages:") + 1:lines.index("providers:")]
    assert packages == [f"  numpy {importlib.metadata.version('numpy')}", "  collabot-no-such-package missing"]


def test_a_provider_sdk_that_does_not_import_makes_it_unusable_even_with_a_key(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ANTHROPIC_API_KEY", SECRET)
    monkeypatch.setitem(sys.modules, "anthropic", None)  # its import fails as if it were not installed
    status = doctor.provider_status("anthropic")
    assert status.startswith("configured (ANTHROPIC_API_KEY set), sdk anthropic does not import (ModuleNotFoundError: ")
    assert status.endswith(": not usable") and SECRET not in status


def test_a_rendering_failure_is_reported_with_its_reason(monkeypatch: pytest.MonkeyPatch) -> None:
    def no_display(*args: object) -> None:
        raise RuntimeError("no EGL display")

    monkeypatch.setenv("MUJOCO_GL", "egl")
    monkeypatch.setattr(mujoco, "Renderer", no_display)
    assert doctor.rendering_backend() == "egl: not working (RuntimeError: no EGL display)"
