"""Replies on disk, one JSON file per request digest: the response cache and the replay recording.

A run with ``cache_dir`` set writes every successful reply here; a rerun finds it and makes no
call, and a ``replay`` provider reads the same files with the network gone. Files are written
atomically, so a killed run never leaves a half reply that a later run would trust. Only replies
are stored, never a failure (the client puts nothing here when a call fails), so an outage is asked
again next time; a reply is kept capped (``capping.cap_reply``) with its true length beside it.
"""

from __future__ import annotations

import datetime
import json
from pathlib import Path
from typing import Any

from collabot.artifacts import atomic_write_text, read_json
from collabot.vlm.providers.capping import cap_reply


class ResponseStore:
    """The folder ``root`` holding ``<digest>.json`` files with the request record and the reply text
    (capped; ``response_chars`` is its length before capping)."""

    def __init__(self, root: Path | str) -> None:
        self.root = Path(root)

    def path(self, digest: str) -> Path:
        return self.root / f"{digest}.json"

    def get(self, digest: str) -> str | None:
        """The stored (capped) reply text, or None when this digest was never recorded."""
        path = self.path(digest)
        return read_json(path)["response"] if path.is_file() else None

    def put(self, digest: str, record: dict[str, Any], text: str) -> Path:
        """Store ``text``, capped, as the reply to the request ``record`` (whose digest is ``digest``)."""
        entry = {"digest": digest, "request": record, "response": cap_reply(text), "response_chars": len(text),
                 "recorded_utc": datetime.datetime.now(datetime.UTC).isoformat()}
        return atomic_write_text(self.path(digest), json.dumps(entry, indent=1, ensure_ascii=False))
