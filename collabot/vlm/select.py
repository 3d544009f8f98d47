"""Grasp selection by a vision-language model: ask, parse strictly, and on a bad answer ask again.

A reply the parser rejects is sent back to the model with the parser's reason in a follow-up turn,
at most ``max_answer_retries`` times. Bad output never raises: when retries run out, or the provider
fails after its own retries, the result carries ``error``. The two differ in kind, and
``provider_failed`` says which: no valid answer is what the model said, an outcome the episode
records as ``vlm_error`` and the caches keep; a provider failure (the endpoint unreachable, a
timeout, a refused key, any HTTP error) says nothing about the model, so the stages raise
``TransientFailure`` for it and the next run asks again.

The parser sees each whole reply; what is kept of it (``responses``, the echo in a follow-up) is
the capped copy the response cache holds, so a rerun answered from the cache sends the same
follow-ups and repeats the whole exchange at no cost.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

from collabot.vlm.parsing import AnswerError, parse_labels
from collabot.vlm.providers.capping import cap_reply
from collabot.vlm.providers.client import ProviderClient
from collabot.vlm.providers.interface import ProviderError, Turn

ECHO_CHARS = 4000  # how much of a rejected reply is repeated back to the model (a 1 MB reply is not)
FOLLOW_UP = ("Your answer could not be used: {error}. Answer again. End your reply with one line in exactly "
             "this form, with {num_robots} different numbers between 1 and {num_candidates}, and nothing "
             "after it:\nANSWER: [{example}]")


T = TypeVar("T")


@dataclass(frozen=True)
class Answer(Generic[T]):
    """What one question produced: ``value`` or ``error``, and the exchange that led there.

    Args:
        value: the parsed answer, or None when no valid answer was obtained.
        error: why there is no value (the last parser reason, or the provider failure).
        attempts: how many replies were asked for.
        responses: each raw reply (redacted, capped), in order.
        answer_errors: the parser's reason for each rejected reply.
        durations_s: the wall time of each request, retries and backoff included.
        provider_failed: ``error`` is the provider's failure, not the model's answer: not an outcome.
    """

    value: T | None
    error: str | None
    attempts: int
    responses: tuple[str, ...]
    answer_errors: tuple[str, ...]
    durations_s: tuple[float, ...]
    provider_failed: bool = False


class VLMSelection(Answer[tuple[int, ...]]):
    """A grasp selection's answer: ``labels`` (1-based) are its value."""

    @property
    def labels(self) -> tuple[int, ...] | None:
        return self.value


def ask_until_parsed(provider: ProviderClient, prompt_text: str, images: Sequence[bytes],
                     parse: Callable[[str], T], follow_up: Callable[[str], str], max_answer_retries: int,
                     answer: type[Answer] = Answer) -> Answer[T]:
    """Ask, parse, and on a rejected reply send ``follow_up(reason)`` back, at most
    ``max_answer_retries`` times; a provider failure after the client's retries ends in ``error`` with
    ``provider_failed`` set."""
    turns = [Turn("user", prompt_text)]
    responses: list[str] = []
    answer_errors: list[str] = []
    durations: list[float] = []

    def result(value: T | None, error: str | None, provider_failed: bool = False) -> Answer[T]:
        return answer(value, error, len(durations), tuple(responses), tuple(answer_errors), tuple(durations),
                      provider_failed)

    for _ in range(1 + max_answer_retries):
        clock = time.perf_counter()
        try:
            text = provider.complete(provider.new_request(turns, images=images))
        except ProviderError as error:
            durations.append(time.perf_counter() - clock)
            return result(None, f"provider failed: {error}", provider_failed=True)
        durations.append(time.perf_counter() - clock)
        responses.append(cap_reply(text))
        try:
            return result(parse(text), None)
        except AnswerError as error:
            answer_errors.append(str(error))
            turns += [Turn("assistant", _echo(responses[-1])), Turn("user", follow_up(str(error)))]
    return result(None, f"no valid answer in {len(responses)} replies; last: {answer_errors[-1]}")


def follow_up_text(error: str, num_robots: int, num_candidates: int) -> str:
    """The follow-up turn after a rejected reply: the reason and the required answer line again."""
    example = ", ".join(str(label + 1) for label in range(num_robots))
    return FOLLOW_UP.format(error=error, num_robots=num_robots, num_candidates=num_candidates, example=example)


def _echo(text: str) -> str:
    """The start of a rejected reply as repeated back to the model (of its stored copy: see the module)."""
    return text if len(text) <= ECHO_CHARS else text[:ECHO_CHARS] + f"\n[... {len(text) - ECHO_CHARS} characters cut]"


def select_with_provider(provider: ProviderClient, prompt_text: str, image_png: bytes, num_robots: int,
                         num_candidates: int, max_answer_retries: int = 2) -> VLMSelection:
    """Ask ``provider`` for N of the K numbered candidates drawn on ``image_png``.

    Args:
        provider: a client from ``provider_from_config``.
        prompt_text: the grasp-selection prompt (``collabot.vlm.prompt.grasp_selection_prompt``).
        image_png: the numbered candidate image, PNG-encoded.
        num_robots: N, the labels to choose.
        num_candidates: K, the labels drawn (1..K).
        max_answer_retries: follow-ups after a reply the parser rejects.
    """
    return ask_until_parsed(provider, prompt_text, (image_png,),
                            lambda text: parse_labels(text, num_robots, num_candidates),
                            lambda error: follow_up_text(error, num_robots, num_candidates), max_answer_retries,
                            answer=VLMSelection)
