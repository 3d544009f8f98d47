"""Every call to a provider as one JSON file, so a run's prompts and raw replies can be inspected later.

Each attempt (and each cache hit) is a file holding the request record (texts, image digests and
parameters — no image bytes, no key), the raw reply or the error, the HTTP status and the time it
took. Names start with a UTC timestamp so a listing reads in call order.
"""

from __future__ import annotations

import datetime
import json
import uuid
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from collabot.artifacts import atomic_write_text


@dataclass(frozen=True)
class Exchange:
    """One attempt at a request, or a cache hit (``cached``)."""

    digest: str
    request: dict[str, Any]
    attempt: int
    started_utc: str
    duration_s: float
    response: str | None = None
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
        return atomic_write_text(self.root / name, json.dumps(asdict(exchange), indent=1, ensure_ascii=False))


def utc_now() -> str:
    """The current UTC time in ISO 8601 with microseconds, as exchange files record it."""
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="microseconds")
