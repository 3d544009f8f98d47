"""provenance.json: the code version, a stable digest of each config, package versions, machine and date."""

from __future__ import annotations

import json
import subprocess

from collabot import provenance
from collabot.lognet.options import TrainingConfig
from collabot.provenance import write_provenance


def test_provenance_records_config_digests_and_versions(tmp_path):
    config = TrainingConfig(name="a", dataset="d")
    first = json.loads(write_provenance(tmp_path / "one", {"training": config}).read_text())
    again = json.loads(write_provenance(tmp_path / "two", {"training": TrainingConfig(name="a", dataset="d")})
                       .read_text())
    other = json.loads(write_provenance(tmp_path / "three", {"training": TrainingConfig(name="a", dataset="e")})
                       .read_text())
    assert first["configs"]["training"] == again["configs"]["training"] != other["configs"]["training"]
    assert {"numpy", "torch", "prefect"} <= set(first["packages"])
    assert first["code_version"] and first["machine"]["cpus"] >= 1 and first["date"].endswith("+00:00")


def test_rewritten_reports_leave_the_code_version_clean(tmp_path, monkeypatch):
    """A run rewrites the committed reports: its provenance still names the code as committed."""
    def git(*args: str) -> None:
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    (tmp_path / "reports").mkdir()
    (tmp_path / "code.py").write_text("x = 1\n")
    (tmp_path / "reports" / "table.md").write_text("| a |\n")
    git("init", "-q")
    git("-c", "user.email=a@b", "-c", "user.name=a", "commit", "-q", "--allow-empty", "-m", "empty")
    git("add", ".")
    git("-c", "user.email=a@b", "-c", "user.name=a", "commit", "-q", "-m", "first")
    monkeypatch.setattr(provenance, "_ROOT", tmp_path)
    (tmp_path / "reports" / "table.md").write_text("| b |\n")
    assert not provenance.code_version().endswith("-dirty")
    (tmp_path / "code.py").write_text("x = 2\n")
    assert provenance.code_version().endswith("-dirty")
