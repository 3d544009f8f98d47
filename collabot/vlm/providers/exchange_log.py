"""Every call to a provider as one JSON file, so a run's prompts and raw replies can be inspected later.

Each attempt (and each cache hit) is a file holding the request record (texts, image digests and
parameters — no image bytes, no key), the raw reply or the error, the HTTP status and the time it
took. Names start with a UTC timestamp so a listing reads in call order. A reply is kept once: where
the response cache holds it, the exchange names that file (``response_file``) instead of repeating
it; otherwise it is here, capped (``capping.cap_reply``), with its true length (``response_chars``).
"""

from __future__ import annotations

import datetime
import json
import uuid
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from collabot.artifacts import atomic_write_text
from collabot.vlm.providers.capping import cap_reply


@dataclass(frozen=True)
class Exchange:
    """One attempt at a request, or a cache hit (``cached``): the reply (``response``, capped when
    written) or the cache file that holds it (``response_file``), or the error."""

    digest: str
    request: dict[str, Any]
    attempt: int
    started_utc: str
    duration_s: float
    response: str | None = None
    response_chars: int | None = None  # the reply's length, before any cap
    response_file: str | None = None
    error: str | None = None
    status: int | None = None
    cached: bool = False


class ExchangeLog:
    """The folder ``root`` the exchanges are written to."""

    def __init__(self, root: Path | str) -> None:
        self.root = Path(root)

    def write(self, exchange: Exchange) -> Path:
        stamp = exchange.started_utc.replace(":", "").replace("-", "").replace("+0000", "Z")
        name = f"{stamp}-{exchange.digest[:12]}-a{exchange.attempt}-{uuid.uuid4().hex[:6]}.json"
        entry = asdict(exchange)
        if exchange.response is not None:
            entry["response"] = cap_reply(exchange.response)
        return atomic_write_text(self.root / name, json.dumps(entry, indent=1, ensure_ascii=False))


def utc_now() -> str:
    """The current UTC time in ISO 8601 with microseconds, as exchange files record it."""
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="microseconds")
