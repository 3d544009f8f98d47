"""Table I as a flow: model-free selectors and a VLM served by a local OpenAI-compatible server,
cached reruns, replay with the server stopped, and no trace of the key in anything written."""

from __future__ import annotations

import csv
import subprocess
from pathlib import Path

import pytest
import yaml
from cli_runner import ROOT, CliRunner
from vlm_server import ScriptedLLMServer

pytestmark = pytest.mark.slow
SECRET = "sk-test-SECRET-table1-7f3a"
KEY_ENV = "COLLABOT_TEST_VLM_KEY"


def _write_yaml(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data))
    return path


def _config(tmp_path: Path, provider: Path, report: Path) -> Path:
    stages = {"perception": {"source": "cameras", "segmenter": "geometric", "image_width": 240, "image_height": 180},
              "grasping": {"source": "analytic"}}
    return _write_yaml(tmp_path / f"table1_{report.name}.yaml", {
        "kind": "grasp_selection", "name": "table1_test",
        "scenes": [{"label": "TABLE-2", "task": str(ROOT / "configs/tasks/table2.yaml"), "seed": 3},
                   {"label": "CHAIR", "task": str(ROOT / "configs/tasks/chair.yaml"), "seed": 3}],
        "selectors": ["geometric", "optimal", "random"], "providers": [str(provider)],
        "candidate_sources": ["analytic", "lognet"], "stages": stages, "report_dir": str(report)})


def _run(run_cli: CliRunner, config: Path, state: str) -> subprocess.CompletedProcess[str]:
    """``collabot run config`` in the state folder ``state``, with the test key in the environment."""
    return run_cli("run", config, state=state, env={KEY_ENV: SECRET})


def _rows(report: Path) -> list[dict]:
    with open(report / "selections.csv") as handle:
        return list(csv.DictReader(handle))


def test_table1_flow_with_a_vlm_caches_replays_and_keeps_the_key_out(tmp_path: Path, run_cli: CliRunner) -> None:
    cache, log = tmp_path / "vlm_cache", tmp_path / "vlm_log"
    with ScriptedLLMServer(default="I pick the two far edges.\nANSWER: [1, 2]") as server:
        provider = _write_yaml(tmp_path / "local.yaml", {
            "kind": "openai", "model": "local-vlm", "base_url": server.url + "/v1", "api_key_env": KEY_ENV,
            "max_retries": 2, "backoff_s": 0.01, "timeout_s": 30, "cache_dir": str(cache), "log_dir": str(log)})
        first = _run(run_cli, _config(tmp_path, provider, tmp_path / "report"), "state")
        assert len(server.received) == 2  # one question per scene
        assert all(len(request.images()) == 1 for request in server.received)  # the numbered image went along
        second = _run(run_cli, _config(tmp_path, provider, tmp_path / "report"), "state")
        assert "nothing recomputed" in second.stdout and len(server.received) == 2

    table = (tmp_path / "report" / "table1.md").read_text()
    assert "Check: `optimal` has the lowest f_max in every scene." in table
    rows = _rows(tmp_path / "report")
    assert {r["selector"] for r in rows} == {"geometric", "optimal", "random", "local-vlm"}
    assert [r["labels"] for r in rows if r["selector"] == "local-vlm"] == ["1 2", "1 2"]
    for scene in ("TABLE-2", "CHAIR"):
        feasible = {r["selector"]: float(r["f_max"]) for r in rows if r["scene"] == scene and r["f_max"]}
        assert feasible["optimal"] == min(feasible.values())
    assert (tmp_path / "report" / "images" / "table_2.png").is_file()
    with open(tmp_path / "report" / "candidates.csv") as handle:  # both sources, the packaged LoGNet untrained here
        checks = {(r["scene"], r["source"]): r for r in csv.DictReader(handle)}
    assert set(checks) == {(scene, source) for scene in ("TABLE-2", "CHAIR") for source in ("analytic", "lognet")}
    for check in checks.values():  # at 240 x 180 LoGNet sees too few points for K (K at Table I's 320 x 240)
        assert 0 < int(check["proposed"]) <= int(check["K"]) == 10, check
        assert int(check["valid"]) + sum(int(check[name]) for name in ("no_contact", "width", "friction_cone",
                                                                       "collision", "not_finite")) == int(
            check["proposed"])
    assert all(checks[scene, "analytic"]["proposed"] == "10" and int(checks[scene, "analytic"]["valid"]) >= 8
               for scene in ("TABLE-2", "CHAIR"))

    # the server is gone: the replay provider answers from the recording, in a fresh artifact store
    replay = _write_yaml(tmp_path / "replay.yaml", {
        "kind": "replay", "replay_of": "openai", "model": "local-vlm", "cache_dir": str(cache)})
    _run(run_cli, _config(tmp_path, replay, tmp_path / "replayed"), "replay_state")
    assert (tmp_path / "replayed" / "table1.md").read_text().split("\n\n")[1] == table.split("\n\n")[1]

    for path in tmp_path.rglob("*"):
        if path.is_file():
            assert SECRET.encode() not in path.read_bytes(), path
    assert SECRET not in first.stdout + first.stderr + second.stdout + second.stderr


def test_table2_flow_asks_every_variant_and_counts_successes(tmp_path: Path, run_cli: CliRunner) -> None:
    views = [{"label": f"view {i}", "task": str(ROOT / "configs/tasks/table2_views.yaml"), "seed": 10 + i}
             for i in (1, 2)]
    with ScriptedLLMServer(default="ANSWER: [1, 2]") as server:
        provider = _write_yaml(tmp_path / "local.yaml", {
            "kind": "openai", "model": "local-vlm", "base_url": server.url + "/v1", "api_key_env": KEY_ENV,
            "backoff_s": 0.01, "cache_dir": str(tmp_path / "cache")})
        config = _write_yaml(tmp_path / "table2.yaml", {
            "kind": "prompt_ablation", "name": "table2_test", "views": views, "variants": ["w/o ABC", "full"],
            "providers": [str(provider)], "report_dir": str(tmp_path / "report"),
            "stages": {"perception": {"image_width": 240, "image_height": 180}}})
        _run(run_cli, config, "state")
        assert len(server.received) == 4  # 2 views × 2 variants
        module_a = "centre of mass"  # module A (the metrics) is in the full prompt only
        texts = [" ".join(r.texts()).lower() for r in server.received]
        assert sum(module_a in t for t in texts) == 2
    with open(tmp_path / "report" / "ablation.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 4 and {r["variant"] for r in rows} == {"w/o ABC", "full"}
    table = (tmp_path / "report" / "table2.md").read_text()
    assert "| w/o ABC" in table and "| full" in table and "local-vlm" in table
    successes = sum(r["success"] == "True" for r in rows)
    assert successes % 2 == 0  # both variants got the same labels on each view: the same verdicts
    assert table.count(f"({successes // 2}/2)") >= 2
