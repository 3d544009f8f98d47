"""VLM failures, classified: what the model answered is a result and is cached; an endpoint that is
down, a refused key or server errors after the retries are not, and the next run asks again. A key
never reaches anything stored or printed, not even as a piece or as the masked echo a provider puts
in its 401, and a huge reply is stored once, capped, with its true length.

The flow tests run a tiny Table I (one scene, one selector, the VLMs) through ``collabot run`` with its
own state folder, against the local fake API server (``vlm_server``).
"""

from __future__ import annotations

import csv
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from cli_runner import ROOT, CliRunner
from vlm_server import HTTPFailure, ScriptedLLMServer, free_port

from collabot.errors import StageFailure, TransientFailure
from collabot.grasping.numbered_image import NumberedCandidates, png_bytes
from collabot.grasping.options import GraspOptions, SelectionOptions
from collabot.pipeline import steps
from collabot.vlm.parsing import MAX_ANSWER_CHARS
from collabot.vlm.providers import ProviderConfig, Turn, provider_from_config
from collabot.vlm.providers.capping import REPLY_CAP_CHARS, cap_reply
from collabot.vlm.providers.redaction import MARK, MIN_FRAGMENT, redact

KEY_ENV = "COLLABOT_TEST_VLM_FAILURE_KEY"
SECRET = "sk-Qz7vTq3XwP9LmK2bRn8YcD4HjF6GsA1e"
MASKED = SECRET[:7] + "*" * 20 + SECRET[-4:]  # how OpenAI's 401 shows a refused key
REFUSED = (f"Incorrect API key provided: {MASKED}. You can find your API key at "
           "https://platform.openai.com/account/api-keys.")
HUGE_CHARS = 10_000_000


def traces(secret: str = SECRET) -> list[str]:
    """What must not be found: the key, each piece of it of MIN_FRAGMENT characters, its masked echo."""
    return [secret, MASKED, *{secret[i:i + MIN_FRAGMENT] for i in range(len(secret) - MIN_FRAGMENT + 1)}]


def leaks(text: str | bytes) -> list[str]:
    data = text.encode() if isinstance(text, str) else text
    return [trace for trace in traces() if trace.encode() in data]


# ------------------------------------------------------------------------------------------------ units


@pytest.mark.parametrize("text", [
    f"key {SECRET} here", f"{SECRET}{SECRET}", REFUSED, f"a piece: {SECRET[9:15]}.", f"cut short: {SECRET[:20]}...",
    f"'{SECRET[:3]}...{SECRET[-4:]}'", f"{SECRET[:5]}…{SECRET[-3:]}", f"{SECRET[:4]}***{SECRET[-2:]}",
    f"Bearer {SECRET[:8]}****", "another key: sk-proj-ab12********************zz9Q"])
def test_redact_removes_the_key_its_pieces_and_masked_echoes(text):
    redacted = redact(text, SECRET)
    assert not leaks(redacted) and MARK in redacted
    assert "*" * 4 not in redacted and SECRET[:4] + "***" not in redacted


def test_redact_leaves_ordinary_text_alone():
    text = "**ANSWER:** [1, 2] ... the long edges (labels 3...7), a.b.c and a short piece Qz7vT."
    assert redact(text, SECRET) == text
    assert redact("masked sk-ab12****wxyz", None) == f"masked {MARK}"  # any masked key, even without ours


def test_a_capped_reply_is_within_the_cap_names_the_cut_and_is_judged_like_the_whole():
    whole = "y" * HUGE_CHARS
    capped = cap_reply(whole)
    assert len(capped) <= REPLY_CAP_CHARS and cap_reply(capped) == capped and whole.startswith(capped[:1000])
    assert capped.endswith(f"[... {HUGE_CHARS - len(capped.splitlines()[0])} characters cut]")
    assert cap_reply("short") == "short" and REPLY_CAP_CHARS > MAX_ANSWER_CHARS


def _config(server_url: str, tmp_path: Path, **fields) -> ProviderConfig:
    return ProviderConfig(**{"kind": "openai", "model": "local-vlm", "base_url": server_url + "/v1",
                             "api_key_env": KEY_ENV, "max_retries": 1, "backoff_s": 0.001, "timeout_s": 30,
                             "cache_dir": str(tmp_path / "cache"), "log_dir": str(tmp_path / "log"), **fields})


def test_a_huge_reply_reaches_the_caller_whole_and_is_stored_once_capped(tmp_path, monkeypatch):
    monkeypatch.setenv(KEY_ENV, SECRET)
    with ScriptedLLMServer(default="z" * HUGE_CHARS) as server:
        client = provider_from_config(_config(server.url, tmp_path))
        request = client.new_request([Turn("user", "pick two")])
        assert client.complete(request) == "z" * HUGE_CHARS  # the parser sees the whole reply
        assert client.complete(request) == cap_reply("z" * HUGE_CHARS)  # the cache answers with its copy
        assert len(server.received) == 1
    (entry,) = [json.loads(path.read_text()) for path in (tmp_path / "cache").iterdir()]
    assert entry["response"] == cap_reply("z" * HUGE_CHARS) and entry["response_chars"] == HUGE_CHARS
    logs = [json.loads(path.read_text()) for path in sorted((tmp_path / "log").iterdir())]
    assert [log["response"] for log in logs] == [None, None]  # the reply is named, not repeated
    assert {log["response_file"] for log in logs} == {str(tmp_path / "cache" / f"{entry['digest']}.json")}
    assert sum(path.stat().st_size for path in tmp_path.rglob("*") if path.is_file()) < 2 * REPLY_CAP_CHARS


@pytest.fixture
def numbered(tmp_path) -> NumberedCandidates:
    png = tmp_path / "numbered.png"
    png.write_bytes(png_bytes(np.full((48, 64, 3), 200, np.uint8)))
    return NumberedCandidates(str(png), {}, {})


def _choose(scene, cloud, numbered, provider: ProviderConfig):
    candidates = steps.propose_candidates(scene, cloud, GraspOptions(), 10)
    return steps.choose_grasps(scene, np.zeros(3), candidates, SelectionOptions(provider="x"), numbered, provider)


def test_the_selection_stage_fails_transiently_for_an_unreachable_endpoint_and_caches_nothing(
        scene, cloud, numbered, tmp_path, monkeypatch):
    monkeypatch.setenv(KEY_ENV, SECRET)
    with pytest.raises(TransientFailure) as caught:
        _choose(scene, cloud, numbered, _config(f"http://127.0.0.1:{free_port()}", tmp_path))
    failure = caught.value
    assert (failure.stage, failure.category) == ("selection", "vlm_error")
    assert failure.reason.startswith("local-vlm: provider failed: ") and "\n" not in failure.reason
    assert not (tmp_path / "cache").exists() or not list((tmp_path / "cache").iterdir())


def test_a_refused_key_fails_the_selection_stage_transiently_without_its_echo(scene, cloud, numbered, tmp_path,
                                                                              monkeypatch):
    monkeypatch.setenv(KEY_ENV, SECRET)
    with ScriptedLLMServer(default=HTTPFailure(401, REFUSED)) as server:
        with pytest.raises(TransientFailure) as caught:
            _choose(scene, cloud, numbered, _config(server.url, tmp_path))
        assert len(server.received) == 1  # a 401 is not retried
    assert "401" in caught.value.reason and MARK in caught.value.reason and not leaks(caught.value.reason)
    written = [path.read_bytes() for path in tmp_path.rglob("*") if path.is_file()]
    assert written and not [data for data in written if leaks(data)]


def test_a_bad_answer_stays_an_outcome_of_the_selection_stage(scene, cloud, numbered, tmp_path, monkeypatch):
    monkeypatch.setenv(KEY_ENV, SECRET)
    with ScriptedLLMServer(default="no answer line") as server, pytest.raises(StageFailure) as caught:
        _choose(scene, cloud, numbered, _config(server.url, tmp_path))
    assert caught.value.category == "vlm_error" and "no valid answer in 3 replies" in caught.value.reason


# ------------------------------------------------------------------------------------------------ flows


def _write_yaml(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data))
    return path


def _provider_file(tmp_path: Path, run_cli: CliRunner, url: str, model: str = "local-vlm") -> Path:
    """A provider config whose response cache and exchange log sit in the state folder."""
    state = run_cli.state()
    return _write_yaml(tmp_path / f"{model}.yaml", {
        "kind": "openai", "model": model, "base_url": url + "/v1", "api_key_env": KEY_ENV, "max_retries": 1,
        "backoff_s": 0.01, "timeout_s": 60, "cache_dir": str(state / "vlm_cache"),
        "log_dir": str(state / "vlm_log")})


def _table1(tmp_path: Path, providers: list[Path]) -> Path:
    return _write_yaml(tmp_path / "table1.yaml", {
        "kind": "grasp_selection", "name": "vlm_failures",
        "scenes": [{"label": "TABLE-2", "task": str(ROOT / "configs/tasks/table2.yaml"), "seed": 3}],
        "selectors": ["geometric"], "providers": [str(p) for p in providers],
        "stages": {"perception": {"source": "cameras", "segmenter": "geometric", "image_width": 240,
                                  "image_height": 180}, "grasping": {"source": "analytic"}},
        "report_dir": str(tmp_path / "report")})


def _run(run_cli: CliRunner, config: Path) -> subprocess.CompletedProcess[str]:
    return run_cli("run", config, env={KEY_ENV: SECRET})


def _vlm_rows(tmp_path: Path) -> dict[str, dict]:
    with open(tmp_path / "report" / "selections.csv") as handle:
        return {row["selector"]: row for row in csv.DictReader(handle) if row["selector"] != "geometric"}


def _files(*folders: Path) -> list[Path]:
    return [path for folder in folders for path in folder.rglob("*") if path.is_file()]


@pytest.mark.slow
def test_outages_are_asked_again_by_the_next_run_and_a_bad_answer_is_not(tmp_path, run_cli):
    """Three VLMs on one scene: one answers badly (a result), one gives server errors past its retries,
    one's endpoint is down (a closed port). The rerun asks the two failed ones again and gets answers."""
    port = free_port()
    with ScriptedLLMServer(default="I pick the far edges.\nANSWER: [1, 2]") as server:
        server.script("I like them all.", "Still all of them.", "ANSWER: [1, 1]", HTTPFailure(500), HTTPFailure(500))
        config = _table1(tmp_path, [_provider_file(tmp_path, run_cli, server.url, "bad-vlm"),
                                    _provider_file(tmp_path, run_cli, server.url, "busy-vlm"),
                                    _provider_file(tmp_path, run_cli, f"http://127.0.0.1:{port}", "down-vlm")])
        first = _run(run_cli, config)
        assert [request.body["model"] for request in server.received] == ["bad-vlm"] * 3 + ["busy-vlm"] * 2
        assert "vlm_error" in (tmp_path / "report" / "table1.md").read_text()  # this run's failure row
        assert "not cached; the next run tries again" in first.stdout + first.stderr
        with ScriptedLLMServer(default="ANSWER: [2, 1]", port=port) as revived:
            _run(run_cli, config)
            assert len(revived.received) == 1
        assert [request.body["model"] for request in server.received[5:]] == ["busy-vlm"]
    rows = _vlm_rows(tmp_path)
    assert rows["bad-vlm"]["status"].startswith("vlm_error: no valid answer in 3 replies")
    assert not rows["bad-vlm"]["labels"]
    assert (rows["busy-vlm"]["labels"], rows["down-vlm"]["labels"]) == ("1 2", "2 1")


@pytest.mark.slow
def test_a_refused_key_leaves_no_trace_of_it_in_any_file_or_output(tmp_path, run_cli):
    with ScriptedLLMServer(default=HTTPFailure(401, REFUSED)) as server:
        config = _table1(tmp_path, [_provider_file(tmp_path, run_cli, server.url)])
        done = _run(run_cli, config)
        assert len(server.received) == 1 and SECRET in server.received[0].headers["authorization"]
    assert "vlm_error" in (tmp_path / "report" / "table1.md").read_text()
    status = _vlm_rows(tmp_path)["local-vlm"]["status"]
    assert "401" in status and MARK in status and "not cached" in status  # the failure is reported, the echo is not
    written = _files(run_cli.state(), tmp_path / "report")
    assert len(written) > 10
    assert not [(path, leaks(path.read_bytes())) for path in written if leaks(path.read_bytes())]
    assert not leaks(done.stdout + done.stderr)


@pytest.mark.slow
def test_a_huge_reply_is_stored_once_capped_with_its_true_length(tmp_path, run_cli):
    with ScriptedLLMServer(default="x" * HUGE_CHARS) as server:
        config = _table1(tmp_path, [_provider_file(tmp_path, run_cli, server.url)])
        _run(run_cli, config)
        assert len(server.received) == 3  # the first reply and two follow-ups, each 10 MB
    assert _vlm_rows(tmp_path)["local-vlm"]["status"].startswith("vlm_error: no valid answer in 3 replies")
    entries = [json.loads(path.read_text()) for path in _files(run_cli.state() / "vlm_cache")]
    assert len(entries) == 3 and {entry["response_chars"] for entry in entries} == {HUGE_CHARS}
    assert all(entry["response"] == cap_reply("x" * HUGE_CHARS) for entry in entries)
    logs = [json.loads(path.read_text()) for path in _files(run_cli.state() / "vlm_log")]
    assert [(log["response"], log["response_chars"]) for log in logs] == [(None, HUGE_CHARS)] * 3  # named, not copied
    # every file holding any of the reply (the cache entries; the follow-ups' echoes of its start): < 1 MB in all
    holding = [path for path in _files(run_cli.state()) if b"x" * 1000 in path.read_bytes()]
    assert holding and sum(path.stat().st_size for path in holding) < 1_000_000


@pytest.mark.slow
def test_a_vlm_that_could_not_be_asked_is_a_failed_row_of_table2(tmp_path, run_cli):
    """Not a row left out (which would shrink the denominator of the success rate without a word)."""
    provider = _provider_file(tmp_path, run_cli, f"http://127.0.0.1:{free_port()}", "down-vlm")
    config = _write_yaml(tmp_path / "table2.yaml", {
        "kind": "prompt_ablation", "name": "down", "variants": ["full"], "providers": [str(provider)],
        "views": [{"label": "view 1", "task": str(ROOT / "configs/tasks/table2_views.yaml"), "seed": 11}],
        "stages": {"perception": {"image_width": 240, "image_height": 180}}, "report_dir": str(tmp_path / "report")})
    _run(run_cli, config)
    with open(tmp_path / "report" / "ablation.csv") as handle:
        (row,) = list(csv.DictReader(handle))
    assert row["status"].startswith("vlm_error: down-vlm: provider failed") and row["success"] == "False"
