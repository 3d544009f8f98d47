"""Answers from a recording instead of a model: reruns and tests without network, key or cost.

A recording is a cache directory (``ResponseStore``) filled by a run of the recorded kind. The
request digest must match exactly (model, texts, image bytes and sampling parameters); a request
that was never recorded is a one-line error naming the digest and the folder, never a guess.
"""

from __future__ import annotations

from collabot.vlm.providers.digest import request_digest
from collabot.vlm.providers.interface import ProviderError, VLMRequest
from collabot.vlm.providers.response_store import ResponseStore


class Replay:
    """A ``Provider`` reading replies that ``recorded_kind`` gave, from ``store``."""

    def __init__(self, store: ResponseStore, recorded_kind: str) -> None:
        self.store = store
        self.recorded_kind = recorded_kind

    def complete(self, request: VLMRequest) -> str:
        digest = request_digest(self.recorded_kind, request)
        text = self.store.get(digest)
        if text is None:
            raise ProviderError(f"replay: no recorded {self.recorded_kind} response for digest {digest} "
                                f"in {self.store.root}", retryable=False)
        return text
