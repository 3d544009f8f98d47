"""From a language instruction to the object to move and the constraints on its motion.

Two questions go to a language or vision-language model, each with a prompt file under
``prompts/target`` and ``prompts/constraints``: which object the instruction is about
(``OBJECT: <noun>``), and, shown that object with its local frame drawn, how it must move (four
lines: ``KEEP_LEVEL``, ``TILT_TOLERANCE_DEG``, ``KEEP_Z_UP``, ``END_POSE``). Both answers are
parsed strictly, and a rejected reply is fed back with the parser's reason, as the grasp selection
does; bad output never raises. The rule-based answers are the offline stand-in: keyword rules
that give the same typed results without a model, for runs and tests with no provider.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from importlib import resources
from typing import Literal, TypeVar, get_args

from collabot.vlm.parsing import AnswerError, check_length
from collabot.vlm.providers.client import ProviderClient
from collabot.vlm.select import Answer, ask_until_parsed

EndPose = Literal["unchanged", "upright", "on_back"]
END_POSES: tuple[str, ...] = get_args(EndPose)
DEFAULT_TILT_TOLERANCE_DEG = 10.0  # the keep-level tasks' limit on tilt while carried
NO_TILT_LIMIT_DEG = 90.0  # what TILT_TOLERANCE_DEG must say when the object need not stay level
MAX_OBJECT_WORDS = 3

T = TypeVar("T")


@dataclass(frozen=True)
class MotionConstraints:
    """How the object must be held while it moves, and how it must end up.

    Args:
        keep_level: the object's top stays horizontal (within ``tilt_tolerance_deg``) the whole time.
        tilt_tolerance_deg: the most it may tilt from level [deg]; 90 (no limit) when not ``keep_level``.
        keep_z_up: the object's z axis keeps pointing above the horizon the whole time.
        end_pose: ``unchanged`` (the way up it started), ``upright`` (on its legs) or ``on_back``.
    """

    keep_level: bool
    tilt_tolerance_deg: float
    keep_z_up: bool
    end_pose: EndPose


KEEP_LEVEL = MotionConstraints(True, DEFAULT_TILT_TOLERANCE_DEG, True, "unchanged")
SET_UPRIGHT = MotionConstraints(False, NO_TILT_LIMIT_DEG, True, "upright")
LAY_ON_BACK = MotionConstraints(False, NO_TILT_LIMIT_DEG, False, "on_back")



# ------------------------------------------------------------------------------------------------ prompts

TARGET_FORMAT = "OBJECT: <noun>"
CONSTRAINTS_FORMAT = ("KEEP_LEVEL: yes|no\nTILT_TOLERANCE_DEG: <number>\nKEEP_Z_UP: yes|no\n"
                      "END_POSE: unchanged|upright|on_back")
FOLLOW_UP = ("Your answer could not be used: {error}. Answer again. End your reply with {what} in exactly this "
             "form, and nothing after it:\n{form}")


def _template(folder: str) -> str:
    return resources.files("collabot.vlm").joinpath("prompts", folder, "task.txt").read_text()


def target_prompt(instruction: str) -> str:
    """The question that names the object an instruction is about."""
    return _template("target").strip().format(instruction=instruction) + "\n"


def constraints_prompt(instruction: str, object_name: str) -> str:
    """The question, asked with the frame image, of how ``object_name`` must move."""
    return _template("constraints").strip().format(instruction=instruction, object_name=object_name) + "\n"


# ------------------------------------------------------------------------------------------------ parsers

_OBJECT = re.compile(r"^\s*\**\s*object\s*\**\s*:\s*\**(.*?)\**\s*$", re.IGNORECASE | re.MULTILINE)
_NOUN = re.compile(r"^[a-z]+(?:[ -][a-z]+)*$")  # ASCII letters, words joined by one space or hyphen
_NO_OBJECT = {"none", "nothing", "unknown", "object"}
_KEYS = ("KEEP_LEVEL", "TILT_TOLERANCE_DEG", "KEEP_Z_UP", "END_POSE")
_FIELD = re.compile(r"^\s*\**\s*(" + "|".join(_KEYS) + r")\s*\**\s*:\s*\**(.*?)\**\s*$",
                    re.IGNORECASE | re.MULTILINE)
_NUMBER = re.compile(r"^[+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)$")  # ASCII digits only: the prompt asks for them


def parse_target(text: str) -> str:
    """The object named by the reply's one ``OBJECT: <noun>`` line, lower-cased."""
    check_length(text)
    found = _OBJECT.findall(text)
    if not found:
        raise AnswerError("no line of the form OBJECT: <noun> was found")
    if len(found) > 1:
        raise AnswerError(f"{len(found)} OBJECT lines were given; give exactly one")
    noun = found[0].strip().lower()
    if not noun:
        raise AnswerError("the OBJECT line names nothing")
    if not _NOUN.match(noun):
        raise AnswerError(f"the object must be a plain noun of letters, without quotes or punctuation, got {noun!r}")
    if len(noun.replace("-", " ").split()) > MAX_OBJECT_WORDS:
        raise AnswerError(f"the object must be at most {MAX_OBJECT_WORDS} words, got {noun!r}")
    if noun in _NO_OBJECT:
        raise AnswerError(f"{noun!r} names no object; name the object the instruction moves")
    return noun


def _yes_no(key: str, value: str) -> bool:
    if value.lower() not in ("yes", "no"):
        raise AnswerError(f"{key} must be yes or no, got {value!r}")
    return value.lower() == "yes"


def parse_constraints(text: str) -> MotionConstraints:
    """The constraints of the reply's four lines, each given once, checked for consistency."""
    check_length(text)
    values: dict[str, list[str]] = {key: [] for key in _KEYS}
    for key, value in _FIELD.findall(text):
        values[key.upper()].append(value.strip())
    missing = [key for key, given in values.items() if not given]
    if missing:
        raise AnswerError(f"no line {', '.join(missing)} was found; give all four: {', '.join(_KEYS)}")
    repeated = [f"{key} ({len(given)} times)" for key, given in values.items() if len(given) > 1]
    if repeated:
        raise AnswerError(f"lines were repeated: {', '.join(repeated)}; give each exactly once")
    level, tolerance, z_up, end_pose = (values[key][0] for key in _KEYS)
    keep_level, keep_z_up = _yes_no("KEEP_LEVEL", level), _yes_no("KEEP_Z_UP", z_up)
    if not _NUMBER.match(tolerance):
        raise AnswerError(f"TILT_TOLERANCE_DEG must be a plain number of degrees, got {tolerance!r}")
    tilt = float(tolerance)
    if end_pose.lower() not in END_POSES:
        raise AnswerError(f"END_POSE must be one of {', '.join(END_POSES)}, got {end_pose!r}")
    pose: EndPose = end_pose.lower()  # type: ignore[assignment]
    if keep_level and not 0 < tilt < NO_TILT_LIMIT_DEG:
        raise AnswerError(f"with KEEP_LEVEL yes, TILT_TOLERANCE_DEG must be above 0 and below 90, got {tolerance}")
    if not keep_level and tilt != NO_TILT_LIMIT_DEG:
        raise AnswerError(f"with KEEP_LEVEL no, TILT_TOLERANCE_DEG must be 90 (no limit), got {tolerance}")
    if keep_level and not keep_z_up:
        raise AnswerError("KEEP_LEVEL yes with KEEP_Z_UP no contradicts itself: a level object keeps z up")
    if pose == "on_back" and (keep_level or keep_z_up):
        raise AnswerError("END_POSE on_back needs KEEP_LEVEL no and KEEP_Z_UP no: it is turned over")
    return MotionConstraints(keep_level, tilt, keep_z_up, pose)


# ------------------------------------------------------------------------------------------------- asking


def _ask(provider: ProviderClient, prompt_text: str, images: Sequence[bytes], parse: Callable[[str], T],
         what: str, form: str, max_answer_retries: int) -> Answer[T]:
    """Ask, parse, and feed a rejected reply's reason back up to ``max_answer_retries`` times."""
    return ask_until_parsed(provider, prompt_text, images, parse,
                            lambda error: FOLLOW_UP.format(error=error, what=what, form=form), max_answer_retries)


def ask_target(provider: ProviderClient, instruction: str, max_answer_retries: int = 2) -> Answer[str]:
    """The object ``instruction`` is about, asked of ``provider`` (text only)."""
    return _ask(provider, target_prompt(instruction), (), parse_target, "one line", TARGET_FORMAT,
                max_answer_retries)


def ask_constraints(provider: ProviderClient, instruction: str, object_name: str, image_png: bytes,
                    max_answer_retries: int = 2) -> Answer[MotionConstraints]:
    """The motion constraints, asked of ``provider`` with ``image_png`` showing the object's frame.

    The image is ``collabot.vlm.frame_image.draw_object_frame``'s output, PNG-encoded.
    """
    return _ask(provider, constraints_prompt(instruction, object_name), (image_png,), parse_constraints,
                "these four lines", CONSTRAINTS_FORMAT, max_answer_retries)


# ---------------------------------------------------------------------------------------------- rule-based

OBJECT_NOUNS = ("table", "chair", "desk", "bench", "shelf", "bookshelf", "bookcase", "cabinet", "cupboard",
                "stool", "crate", "box", "sofa", "couch", "bed", "dresser", "wardrobe", "drawer", "door",
                "board", "plank", "panel", "ladder")
"""The nouns the offline rules recognise: furniture and other large things a team carries."""
_PLURALS = {"shelf": "shelves", "bookshelf": "bookshelves"}
_NOUN_IN_TEXT = re.compile(r"\b(" + "|".join(
    f"(?P<{noun}>{noun}(?:e?s)?" + (f"|{_PLURALS[noun]}" if noun in _PLURALS else "") + ")"
    for noun in OBJECT_NOUNS) + r")\b")
ON_BACK_PHRASES = ("flip", "on its back", "on its top", "upside down", "turn it over", "tip it over")
LAY_DOWN_PHRASES = ("lay it down", "lay it on its side")
"""Turning over too, unless a level carry is asked for: then "lay it down" only means put it down."""
UPRIGHT_PHRASES = ("upright", "stand it up", "stand it back up", "back on its legs", "on its feet")
LEVEL_PHRASES = ("level", "items on it", "things on it", "don't spill", "do not spill", "keep flat", "keep it flat",
                 "horizontal")
"""A level carry asked for in words; it is also the default when nothing else is asked."""
_TILT_LIMIT_IN_TEXT = re.compile(r"\b(?:within|under|below|at most|less than|no more than)\s+(\d+(?:\.\d+)?)\s*"
                                 r"(?:°|deg\b|degrees?\b)")


def _normalised(instruction: str) -> str:
    return " ".join(instruction.lower().replace("\u2019", "'").split())


def _mentions(text: str, phrases: Sequence[str]) -> bool:
    """Whether ``text`` holds one of ``phrases`` as whole words ("flip" is not in "flipchart")."""
    return any(re.search(rf"\b{re.escape(phrase)}\b", text) for phrase in phrases)


def rule_based_target(instruction: str) -> str:
    """The first known object noun the instruction mentions (``OBJECT_NOUNS``), singular.

    Raises:
        AnswerError: the instruction mentions none of them.
    """
    match = _NOUN_IN_TEXT.search(_normalised(instruction))
    if match is None:
        raise AnswerError(f"the instruction names none of the known objects ({', '.join(OBJECT_NOUNS)})")
    return next(noun for noun, found in match.groupdict().items() if found)


def rule_based_constraints(instruction: str) -> MotionConstraints:
    """Constraints from keywords: turning over beats standing up, and anything else is a level carry.

    Turning over ("flip", "on its back"; "lay it down" unless a level carry is asked for) ends
    ``on_back`` with neither level nor z up; standing up ("upright", "stand it up") ends ``upright``,
    z kept up but not level (the object starts tilted); otherwise — ``LEVEL_PHRASES`` or no keyword
    at all — the object is kept level, within the angle the instruction gives ("within 5°", "less
    than 3 degrees") or 10°.
    """
    text = _normalised(instruction)
    level = _mentions(text, LEVEL_PHRASES)
    if _mentions(text, ON_BACK_PHRASES) or (_mentions(text, LAY_DOWN_PHRASES) and not level):
        return LAY_ON_BACK
    if _mentions(text, UPRIGHT_PHRASES):
        return SET_UPRIGHT
    limit = _TILT_LIMIT_IN_TEXT.search(text)
    if limit and 0 < float(limit.group(1)) < NO_TILT_LIMIT_DEG:
        return replace(KEEP_LEVEL, tilt_tolerance_deg=float(limit.group(1)))
    return KEEP_LEVEL
