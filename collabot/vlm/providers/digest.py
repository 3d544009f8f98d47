"""The identity of a request: a JSON record of what determines the reply, and its SHA-256.

The same digest keys the response cache and the replay recordings, so a cache directory filled by
one run replays the next. The record names images by their SHA-256 (never their bytes, which stay
out of logs) and holds no key, base URL or timeout: those change how a reply is fetched, not what
it says.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from collabot.vlm.providers.interface import VLMRequest

RECORD_VERSION = 1  # bump when the record's fields change, so old caches stop matching


def request_record(provider: str, request: VLMRequest) -> dict[str, Any]:
    """The request as JSON-ready data: provider kind, model, texts, image digests and parameters."""
    return {
        "version": RECORD_VERSION,
        "provider": provider,
        "model": request.model,
        "system": request.system,
        "turns": [{"role": turn.role, "text": turn.text} for turn in request.turns],
        "images_sha256": [hashlib.sha256(image).hexdigest() for image in request.images],
        "temperature": request.temperature,
        "max_tokens": request.max_tokens,
        "seed": request.seed,
    }


def record_digest(record: dict[str, Any]) -> str:
    """SHA-256 of a record's canonical JSON (sorted keys, no whitespace)."""
    canonical = json.dumps(record, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(canonical.encode()).hexdigest()


def request_digest(provider: str, request: VLMRequest) -> str:
    """The cache and replay key of ``request`` sent to ``provider`` (openai, gemini or anthropic)."""
    return record_digest(request_record(provider, request))
