"""The one interface every provider speaks: a request in, the model's raw reply text out.

A request is plain data (texts, PNG bytes, sampling parameters) so it can be digested for the
response cache and replay, and logged without its image bytes. Adapters turn every SDK failure
into a ``ProviderError`` that says whether trying again can help, so retries live in one place
(``client.py``) instead of in each SDK.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Literal, Protocol

from collabot.errors import CollabotError

Role = Literal["user", "assistant"]


@dataclass(frozen=True)
class Turn:
    """One message of the conversation; images ride on the first user turn."""

    role: Role
    text: str


@dataclass(frozen=True)
class VLMRequest:
    """Everything a provider needs for one completion, and everything the cache digest covers.

    Args:
        model: the provider's model name.
        turns: the conversation, starting and ending with a user turn, roles alternating.
        images: PNG bytes attached (before the text) to the first user turn.
        system: the system prompt; empty for none.
        temperature: sampling temperature (0 for the most repeatable answers).
        max_tokens: the most tokens the reply may have.
        seed: the sampling seed where the provider supports one.
    """

    model: str
    turns: tuple[Turn, ...]
    images: tuple[bytes, ...] = ()
    system: str = ""
    temperature: float = 0.0
    max_tokens: int = 2048
    seed: int | None = None

    def __post_init__(self) -> None:
        roles = [turn.role for turn in self.turns]
        if not roles or roles[0] != "user" or roles[-1] != "user":
            raise ValueError(f"a request's turns must start and end with a user turn, got {roles}")
        if any(a == b for a, b in itertools.pairwise(roles)):
            raise ValueError(f"a request's turn roles must alternate, got {roles}")


class ProviderError(CollabotError):
    """A provider call that failed; ``retryable`` says whether the same call may succeed later.

    Args:
        message: one line saying what failed (never containing a key).
        retryable: rate limits, server errors, timeouts and lost connections are; the rest are not.
        status: the HTTP status, where there was a response.
    """

    def __init__(self, message: str, *, retryable: bool, status: int | None = None) -> None:
        self.retryable = retryable
        self.status = status
        super().__init__(message)


class Provider(Protocol):
    """Anything that answers a ``VLMRequest`` with the model's raw text."""

    def complete(self, request: VLMRequest) -> str:
        """The reply text; raises ``ProviderError`` on failure."""
        ...


def status_is_retryable(status: int) -> bool:
    """Whether an HTTP status is worth retrying: request timeout, rate limit or a server error."""
    return status in (408, 429) or status >= 500


def one_line(text: str, limit: int = 300) -> str:
    """An SDK's error text folded to one short line, for ``ProviderError`` messages and logs."""
    flat = " ".join(str(text).split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


def sdk_error(kind: str, error: Exception, status_error: type, connection_error: type) -> ProviderError:
    """The ProviderError for an exception of an SDK whose errors have the common shape (the OpenAI and
    Anthropic SDKs): HTTP status errors retryable by status, connection errors and timeouts
    retryable, anything else not."""
    if isinstance(error, status_error):
        return ProviderError(f"{kind}: HTTP {error.status_code}: {one_line(error.message)}",
                             retryable=status_is_retryable(error.status_code), status=error.status_code)
    if isinstance(error, connection_error):  # timeouts included
        return ProviderError(f"{kind}: {error.__class__.__name__}: {one_line(error.message)}", retryable=True)
    return ProviderError(f"{kind}: {error.__class__.__name__}: {one_line(str(error))}", retryable=False)
