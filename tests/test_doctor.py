"""``collabot doctor`` reports rendering, packages and providers without printing any key."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_doctor_reports_and_never_prints_a_key():
    env = {**os.environ, "OPENAI_API_KEY": "sk-test-secret-value"}
    env.pop("ANTHROPIC_API_KEY", None)
    done = subprocess.run([sys.executable, "-m", "flows.cli", "doctor"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert "rendering: egl: working" in out
    assert "mujoco 3.3.7" in out and "robosuite 1.5.1" in out
    assert "openai: configured" in out and "anthropic: not configured (set ANTHROPIC_API_KEY)" in out
    assert "sk-test-secret-value" not in out + done.stderr
