"""The state folder's Prefect database, created by one process while any other waits.

Each ``collabot run`` with the embedded default starts its own temporary Prefect server on the
state's SQLite database, and a server migrates the database when it starts. Two runs started
together on a fresh state both migrated it at once (``duplicate column name``), and a server
restarted. The first run therefore starts one server alone, holding an exclusive file lock,
which migrates the database and registers Prefect's block types, and leaves a marker naming the
Prefect version; a run that finds the marker skips all of it, and its server's own start-up checks
find nothing to do (the head revision, block types memoised), so they no longer race.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

from collabot.artifacts import atomic_write_text

MARKER = "initialised"


def initialise_once(prefect_home: Path) -> bool:
    """Create the Prefect database under ``prefect_home`` unless a run already did; True when this call did.

    Does nothing when a Prefect server is configured (``PREFECT_API_URL``): that server owns its database.
    """
    if os.environ.get("PREFECT_API_URL"):
        return False
    from prefect import __version__

    marker = prefect_home / MARKER
    if _marked(marker, __version__):
        return False
    prefect_home.mkdir(parents=True, exist_ok=True)
    with open(prefect_home / "initialise.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes, or by the kernel if killed
        if _marked(marker, __version__):
            return False
        _start_a_server_once()
        atomic_write_text(marker, __version__)
    return True


def _marked(marker: Path, version: str) -> bool:
    return marker.is_file() and marker.read_text().strip() == version


def _start_a_server_once() -> None:
    """Start and stop one temporary server: it migrates the database to the head revision, registers the
    block types and records that in Prefect's memo store, exactly as every later server would check."""
    from prefect.server.api.server import SubprocessASGIServer

    server = SubprocessASGIServer()
    try:
        server.start(timeout=int(os.environ.get("PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS", "120")))
    finally:
        server.stop()
