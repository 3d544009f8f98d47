"""One record per finished episode: a rerun finds a cached episode without asking for its stages.

Every stage is a cached Prefect task, and a cached task still costs a task run (its key computed,
its record read, its state reported to the server), nine or ten an episode: on a busy machine the
flow of a cached ``make reproduce`` took 80 s with them and 21 s without its ten episodes' runs.
The memo maps a key of everything an episode's stages read (its run parameters whole, the report
folder its visuals go to, every stage's name and code version) to its stages' artifacts, so a rerun
of an unchanged experiment reads one small file per episode and submits nothing.

It is a shortcut, never the source of truth: a memo is used only if every artifact it names is
still intact in the store (else the episode's stage tasks run as before, and rewrite it); an
episode in which a stage failed for this run only (an unreachable provider) is never memoised,
so the next run asks again; and a change of any option misses it (the stage caches, keyed on the
parts each stage reads, still spare what did not change).
"""

from __future__ import annotations

import hashlib
import json
from collections import Counter
from pathlib import Path
from typing import Any

from collabot.artifacts import atomic_write_text
from collabot.pipeline import STAGES
from collabot.store import ArtifactStore
from tasks.cache import canonical

MEMO_FOLDER = "episode-memo"
MEMO_VERSION = "1"


def episode_key(parameters: dict[str, Any]) -> str:
    """The memo key of an episode's run parameters (as ``episode_parameters`` builds them)."""
    text = json.dumps({"memo": MEMO_VERSION, "stages": {s.name: s.version for s in STAGES},
                       "parameters": canonical(parameters, None)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def read_memo(store: ArtifactStore, key: str) -> dict[str, str] | None:
    """The episode's artifact paths by stage, or None when there is no memo or any of them is gone
    or damaged (a memo never vouches for a file the store cannot show intact)."""
    try:
        relative = json.loads((store.root / MEMO_FOLDER / f"{key}.json").read_text())["paths"]
    except (FileNotFoundError, json.JSONDecodeError, KeyError, TypeError):
        return None
    paths = {stage: str(store.root / path) for stage, path in relative.items()}
    return paths if all(store.intact(path) for path in paths.values()) else None


def write_memo(store: ArtifactStore, key: str, paths: dict[str, str], states: Counter[str]) -> None:
    """Record the episode's artifacts, unless a stage failed for this run only (``Failed`` states)."""
    if states.get("Failed", 0):
        return
    relative = {stage: str(Path(path).relative_to(store.root)) for stage, path in paths.items()}
    atomic_write_text(store.root / MEMO_FOLDER / f"{key}.json", json.dumps({"paths": relative}, sort_keys=True))
