"""Target and motion-constraint extraction: strict parsers, the offline rules, the model exchange, the frame image.

The parsers must accept well-formed answers and reject malformed or self-contradictory ones with a
reason the model can act on; the rules must read the project's task instructions the way the tasks
mean them; a bad reply from a real SDK against the local server must be fed back and recovered
from; and the frame drawn for the constraints prompt must sit where the object's axes project.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from vlm_server import HTTPFailure, ScriptedLLMServer

from collabot.grasping.numbered_image import png_bytes
from collabot.options import read_yaml
from collabot.perception.camera import CameraIntrinsics, look_at, project
from collabot.vlm.constraints import (
    KEEP_LEVEL,
    LAY_ON_BACK,
    SET_UPRIGHT,
    MotionConstraints,
    ask_constraints,
    ask_target,
    constraints_prompt,
    parse_constraints,
    parse_target,
    rule_based_constraints,
    rule_based_target,
    target_prompt,
)
from collabot.vlm.frame_image import AXES, draw_object_frame
from collabot.vlm.parsing import AnswerError
from collabot.vlm.providers import ProviderConfig, provider_from_config

TASKS = Path(__file__).resolve().parents[1] / "configs" / "tasks"
GOOD_CONSTRAINTS = "KEEP_LEVEL: yes\nTILT_TOLERANCE_DEG: 10\nKEEP_Z_UP: yes\nEND_POSE: unchanged"


def instruction_of(task: str) -> str:
    return read_yaml(TASKS / f"{task}.yaml")["instruction"]


# ------------------------------------------------------------------------------------------------ prompts


def test_prompts_carry_the_instruction_the_object_and_the_answer_format():
    target = target_prompt("Lift the desk.")
    assert '"Lift the desk."' in target and target.rstrip().endswith("OBJECT: <noun>")
    constraints = constraints_prompt("Lift the desk.", "desk")
    assert '"Lift the desk."' in constraints and "the desk" in constraints
    assert "red" in constraints and "green" in constraints and "blue" in constraints
    assert parse_constraints(constraints) == KEEP_LEVEL  # the example it ends with is a valid answer


# ------------------------------------------------------------------------------------------------ parsers


@pytest.mark.parametrize(("text", "noun"), [
    ("OBJECT: table", "table"),
    ("The instruction is about the table.\nOBJECT: Table", "table"),
    ("**OBJECT:** coffee table", "coffee table"),
    ("object: side-board", "side-board"),
])
def test_parse_target_accepts_good_answers(text, noun):
    assert parse_target(text) == noun


@pytest.mark.parametrize(("text", "reason"), [
    ("", "empty"),
    ("   \n ", "empty"),
    ("x" * 20_001, "characters long"),
    ("The table.", "no line of the form OBJECT"),
    ("OBJECT: table\nOBJECT: chair", "2 OBJECT lines"),
    ("OBJECT:", "names nothing"),
    ("OBJECT: table.", "plain noun"),
    ('OBJECT: "table"', "plain noun"),
    ("OBJECT: table 2", "plain noun"),
    ("OBJECT: the big wooden dining table", "at most 3 words"),
    ("OBJECT: none", "names no object"),
    ("OBJECT: 桌子", "plain noun"),
])
def test_parse_target_rejects_bad_answers_with_a_reason(text, reason):
    with pytest.raises(AnswerError, match=reason):
        parse_target(text)


@pytest.mark.parametrize(("text", "expected"), [
    (GOOD_CONSTRAINTS, KEEP_LEVEL),
    ("Reasoning first.\n**KEEP_LEVEL:** YES\nTILT_TOLERANCE_DEG: 7.5\nkeep_z_up: yes\nEND_POSE: Unchanged",
     MotionConstraints(True, 7.5, True, "unchanged")),
    ("END_POSE: upright\nKEEP_Z_UP: yes\nTILT_TOLERANCE_DEG: 90\nKEEP_LEVEL: no", SET_UPRIGHT),
    ("KEEP_LEVEL: no\nTILT_TOLERANCE_DEG: 90\nKEEP_Z_UP: no\nEND_POSE: on_back", LAY_ON_BACK),
])
def test_parse_constraints_accepts_good_answers_in_any_order(text, expected):
    assert parse_constraints(text) == expected


def replaced(key: str, value: str) -> str:
    return "\n".join(f"{key}: {value}" if line.startswith(key + ":") else line
                     for line in GOOD_CONSTRAINTS.splitlines())


@pytest.mark.parametrize(("text", "reason"), [
    ("", "empty"),
    ("x" * 20_001, "characters long"),
    ("keep it level please", "no line KEEP_LEVEL, TILT_TOLERANCE_DEG, KEEP_Z_UP, END_POSE"),
    ("KEEP_LEVEL: yes\nTILT_TOLERANCE_DEG: 10\nKEEP_Z_UP: yes", "no line END_POSE"),
    (GOOD_CONSTRAINTS + "\nKEEP_LEVEL: no", r"repeated: KEEP_LEVEL \(2 times\)"),
    (replaced("KEEP_LEVEL", "true"), "KEEP_LEVEL must be yes or no"),
    (replaced("KEEP_Z_UP", "maybe"), "KEEP_Z_UP must be yes or no"),
    (replaced("TILT_TOLERANCE_DEG", "10 degrees"), "plain number"),
    (replaced("TILT_TOLERANCE_DEG", "-5"), "plain number"),
    (replaced("TILT_TOLERANCE_DEG", "１０"), "plain number"),
    (replaced("TILT_TOLERANCE_DEG", "0"), "above 0 and below 90"),
    (replaced("TILT_TOLERANCE_DEG", "90"), "above 0 and below 90"),
    (replaced("END_POSE", "sideways"), "END_POSE must be one of unchanged, upright, on_back"),
    ("KEEP_LEVEL: no\nTILT_TOLERANCE_DEG: 10\nKEEP_Z_UP: yes\nEND_POSE: upright", "must be 90"),
    (replaced("KEEP_Z_UP", "no"), "contradicts itself"),
    ("KEEP_LEVEL: no\nTILT_TOLERANCE_DEG: 90\nKEEP_Z_UP: yes\nEND_POSE: on_back", "on_back needs"),
])
def test_parse_constraints_rejects_bad_answers_with_a_reason(text, reason):
    with pytest.raises(AnswerError, match=reason):
        parse_constraints(text)


# ---------------------------------------------------------------------------------------------- rule-based


@pytest.mark.parametrize(("task", "target", "constraints"), [
    ("table2", "table", KEEP_LEVEL),
    ("table3", "table", KEEP_LEVEL),
    ("chair", "chair", KEEP_LEVEL),
    ("tilted_table", "table", SET_UPRIGHT),
])
def test_rules_read_the_task_instructions(task, target, constraints):
    instruction = instruction_of(task)
    assert rule_based_target(instruction) == target
    assert rule_based_constraints(instruction) == constraints


@pytest.mark.parametrize(("instruction", "target", "constraints"), [
    ("Flip the table and leave it on its back.", "table", LAY_ON_BACK),
    ("Turn the bench upside down.", "bench", LAY_ON_BACK),
    ("Carry the desk to the wall and lay it down.", "desk", LAY_ON_BACK),
    ("Carry the desk level to the wall and lay it down.", "desk", KEEP_LEVEL),
    ("Move the shelf; there are items on it.", "shelf", KEEP_LEVEL),
    ("Don\u2019t spill anything: bring the cabinet over.", "cabinet", KEEP_LEVEL),
    ("Keep flat while you carry the Bookshelves.", "bookshelf", KEEP_LEVEL),
    ("The stool fell over. Stand it up.", "stool", SET_UPRIGHT),
    ("Take the crate next to the flipchart.", "crate", KEEP_LEVEL),
    ("Put the boxes onto the table.", "box", KEEP_LEVEL),
    ("Carry the table level, within 5° of horizontal.", "table", replace(KEEP_LEVEL, tilt_tolerance_deg=5.0)),
    ("Move the desk, tilting it no more than 2.5 degrees.", "desk", replace(KEEP_LEVEL, tilt_tolerance_deg=2.5)),
    ("Flip the bench within 5° of the wall.", "bench", LAY_ON_BACK),
])
def test_rules_on_more_phrases(instruction, target, constraints):
    assert rule_based_target(instruction) == target
    assert rule_based_constraints(instruction) == constraints


def test_rules_refuse_an_instruction_without_a_known_object():
    with pytest.raises(AnswerError, match="none of the known objects"):
        rule_based_target("Carry it over there.")


def test_every_rule_answer_passes_the_strict_parser():
    for constraints in (KEEP_LEVEL, SET_UPRIGHT, LAY_ON_BACK):
        text = (f"KEEP_LEVEL: {'yes' if constraints.keep_level else 'no'}\n"
                f"TILT_TOLERANCE_DEG: {constraints.tilt_tolerance_deg:g}\n"
                f"KEEP_Z_UP: {'yes' if constraints.keep_z_up else 'no'}\nEND_POSE: {constraints.end_pose}")
        assert parse_constraints(text) == constraints


# ------------------------------------------------------------------------------------------------- asking


@pytest.fixture
def server():
    with ScriptedLLMServer(default="no answer here") as running:
        yield running


def client(server: ScriptedLLMServer):
    config = ProviderConfig(kind="openai", model="gpt-4.1", base_url=server.url + "/v1", api_key_env=None,
                            max_retries=0, timeout_s=10)
    return provider_from_config(config)


PNG = png_bytes(np.full((12, 16, 3), 90, np.uint8))


def test_ask_target_feeds_a_bad_answer_back_and_takes_the_good_one(server):
    server.script("It is the table.", "OBJECT: table")
    answer = ask_target(client(server), instruction_of("table2"))
    assert answer.value == "table" and answer.error is None and answer.attempts == 2
    assert answer.answer_errors == ("no line of the form OBJECT: <noun> was found",)
    first, second = server.received
    assert first.images() == [] and first.texts() == [target_prompt(instruction_of("table2"))]
    assert second.roles() == ["user", "assistant", "user"]
    assert "no line of the form OBJECT" in second.texts()[-1] and "OBJECT: <noun>" in second.texts()[-1]


def test_ask_constraints_sends_the_image_and_recovers_from_a_contradiction(server):
    server.script("KEEP_LEVEL: no\nTILT_TOLERANCE_DEG: 90\nKEEP_Z_UP: yes\nEND_POSE: on_back",
                  "KEEP_LEVEL: no\nTILT_TOLERANCE_DEG: 90\nKEEP_Z_UP: yes\nEND_POSE: upright")
    answer = ask_constraints(client(server), instruction_of("tilted_table"), "table", PNG)
    assert answer.value == SET_UPRIGHT and answer.attempts == 2 and len(answer.responses) == 2
    assert all(received.images() == [PNG] for received in server.received)
    assert "on_back needs" in server.received[1].texts()[-1]


def test_ask_gives_an_error_not_an_exception_when_answers_stay_bad(server):
    answer = ask_constraints(client(server), "Lift the table.", "table", PNG)
    assert answer.value is None and answer.attempts == 3 and len(server.received) == 3
    assert answer.error.startswith("no valid answer in 3 replies; last: no line KEEP_LEVEL")


def test_ask_reports_a_provider_failure(server):
    server.script(HTTPFailure(400, "malformed request"))
    answer = ask_target(client(server), "Lift the table.")
    assert answer.value is None and answer.error.startswith("provider failed") and "400" in answer.error


# ---------------------------------------------------------------------------------------------- frame image


def test_the_frame_is_drawn_where_its_axes_project():
    K = CameraIntrinsics.from_fovy(320, 240, 60.0)
    T_w_c = look_at(np.array([1.6, -1.4, 1.3]), np.array([0.0, 0.0, 0.4]))
    yaw = np.deg2rad(25.0)
    T_w_o = np.eye(4)
    T_w_o[:3, :3] = [[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]]
    T_w_o[:3, 3] = [0.0, 0.0, 0.4]
    background = np.full((240, 320, 3), 128, np.uint8)
    drawn = draw_object_frame(background, T_w_o, T_w_c, K, length_m=0.3)
    assert drawn.shape == background.shape and (background == 128).all()  # the input is left alone
    origin = project(T_w_o[None, :3, 3], T_w_c, K)[0][0]
    for column, (_, color) in enumerate(AXES):
        tip = project((T_w_o[:3, 3] + 0.3 * T_w_o[:3, column])[None], T_w_c, K)[0][0]
        u, v = np.rint(origin + 0.85 * (tip - origin)).astype(int)  # near the tip, short of the letter
        patch = drawn[v - 2:v + 3, u - 2:u + 3].reshape(-1, 3)
        assert (patch == color).all(axis=1).any(), (column, tip)


def test_a_frame_behind_the_camera_is_not_drawn():
    K = CameraIntrinsics.from_fovy(64, 48, 60.0)
    T_w_c = look_at(np.array([2.0, 0.0, 0.5]), np.array([3.0, 0.0, 0.5]))  # looking away from the origin
    background = np.full((48, 64, 3), 128, np.uint8)
    assert (draw_object_frame(background, np.eye(4), T_w_c, K) == background).all()
