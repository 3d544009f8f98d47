"""One strict parser for every provider's answer: exactly N distinct labels within 1..K.

The prompt asks for a last line ``ANSWER: [a, b, ...]``. Anything else — no answer line, two
answer lines, labels out of range, repeated, too few or too many, non-integers, an answer buried
in a reply longer than ``MAX_ANSWER_CHARS`` — is an ``AnswerError`` whose message is fed back to
the model on a retry and recorded as ``vlm_error`` when retries run out.
"""

from __future__ import annotations

import re

from collabot.errors import CollabotError

MAX_ANSWER_CHARS = 20_000
_ANSWER = re.compile(r"^\s*\**\s*answer\s*\**\s*:\s*\**\s*\[([^\]\n]*)\]\s*\**\s*$", re.IGNORECASE | re.MULTILINE)
_LOOSE = re.compile(r"answer\s*:", re.IGNORECASE)
_INTEGER = re.compile(r"^[+]?[0-9]+$")  # ASCII digits only: the prompt asks for them


class AnswerError(CollabotError):
    """A model's answer that does not follow the required format; the message says what is wrong."""


def check_length(text: str) -> None:
    """Reject an empty reply or one over ``MAX_ANSWER_CHARS``. The reason names the limit, not the
    length, so a reply judged whole and its capped copy in the response cache get the same follow-up."""
    if not isinstance(text, str) or not text.strip():
        raise AnswerError("the answer is empty")
    if len(text) > MAX_ANSWER_CHARS:
        raise AnswerError(f"the answer is more than {MAX_ANSWER_CHARS} characters long")


def parse_labels(text: str, num_robots: int, num_candidates: int) -> tuple[int, ...]:
    """The labels of an ``ANSWER: [..]`` line, checked: exactly ``num_robots`` distinct ints in 1..K."""
    check_length(text)
    found = _ANSWER.findall(text)
    if not found:
        if _LOOSE.search(text):
            raise AnswerError("the ANSWER line is not in the form ANSWER: [a, b, ...]")
        raise AnswerError("no line of the form ANSWER: [a, b, ...] was found")
    if len(found) > 1:
        raise AnswerError(f"{len(found)} ANSWER lines were given; give exactly one")
    items = [item.strip() for item in found[0].split(",")] if found[0].strip() else []
    bad = [item for item in items if not _INTEGER.match(item)]
    if bad:
        raise AnswerError(f"labels must be whole numbers, got {', '.join(repr(b) for b in bad[:3])}")
    labels = tuple(int(item) for item in items)
    if len(labels) != num_robots:
        raise AnswerError(f"{len(labels)} labels were given; exactly {num_robots} are needed")
    if len(set(labels)) != len(labels):
        raise AnswerError("a label was repeated; each robot needs a different grasp point")
    outside = [label for label in labels if not 1 <= label <= num_candidates]
    if outside:
        raise AnswerError(f"labels {outside} are outside 1..{num_candidates}")
    return labels
