"""provenance.json: the code version, a stable digest of each config, package versions, machine and date."""

from __future__ import annotations

import json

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
