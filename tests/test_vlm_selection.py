"""The episode's selection stage with a VLM: the numbered image goes to a local OpenAI-compatible
server, a valid answer becomes the selection, and no valid answer ends the episode as vlm_error."""

from __future__ import annotations

import numpy as np
import pytest
from vlm_server import ScriptedLLMServer

from collabot.errors import StageFailure
from collabot.grasping.numbered_image import NumberedCandidates, png_bytes
from collabot.grasping.options import GraspOptions, SelectionOptions
from collabot.pipeline import steps
from collabot.vlm.providers import ProviderConfig

KEY_ENV = "COLLABOT_TEST_SELECTION_KEY"


@pytest.fixture
def candidates(scene, cloud):
    return steps.propose_candidates(scene, cloud, GraspOptions(), 10)


@pytest.fixture
def image() -> bytes:
    return png_bytes(np.full((48, 64, 3), 200, np.uint8))


@pytest.fixture
def numbered(image, tmp_path) -> NumberedCandidates:
    png = tmp_path / "numbered.png"
    png.write_bytes(image)
    return NumberedCandidates(str(png), {}, {})


def _provider(server: ScriptedLLMServer) -> ProviderConfig:
    return ProviderConfig(kind="openai", model="local-vlm", base_url=server.url + "/v1", api_key_env=KEY_ENV,
                          backoff_s=0.001, max_retries=1)


def test_the_vlm_answer_becomes_the_selection(scene, candidates, image, numbered, monkeypatch):
    monkeypatch.setenv(KEY_ENV, "sk-local")
    with ScriptedLLMServer(default="ANSWER: [3, 8]") as server:
        selection = steps.choose_grasps(scene, np.zeros(3), candidates, SelectionOptions(provider="x"), numbered,
                                          _provider(server))
        assert server.received[0].images() == [image]
    assert selection.labels == (3, 8) and selection.selector == "vlm:local-vlm"


def test_no_valid_answer_is_a_vlm_error_failure(scene, candidates, numbered, monkeypatch):
    monkeypatch.setenv(KEY_ENV, "sk-local")
    with ScriptedLLMServer(default="I would rather not choose.") as server:
        with pytest.raises(StageFailure) as failure:
            steps.choose_grasps(scene, np.zeros(3), candidates, SelectionOptions(provider="x"), numbered,
                                  _provider(server))
        assert len(server.received) == 3  # the first answer and two retries with the parser's reason
    assert failure.value.category == "vlm_error"


def test_a_vlm_without_an_image_is_a_vlm_error(scene, candidates):
    with pytest.raises(StageFailure, match="no numbered image") as failure:
        steps.choose_grasps(scene, np.zeros(3), candidates, SelectionOptions(provider="x"), None,
                              ProviderConfig(kind="openai", model="m", api_key_env=KEY_ENV))
    assert failure.value.category == "vlm_error"


def test_a_missing_key_stops_the_run_with_one_line_before_anything_runs(monkeypatch, capsys):
    from flows.cli import main

    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    code = main(["run", "configs/experiments/table1.yaml", "--set", "providers=[configs/vlm/gpt41.yaml]"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err == ["collabot: api_key_env: environment variable OPENAI_API_KEY is not set (the openai key)"]
