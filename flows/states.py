"""Counting how many task runs a flow computed and how many came from the cache, and repairing
cached artifacts that were damaged since."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from collabot.store import ArtifactStore


class StateCounter:
    """Calls tasks for their state, counts Completed vs Cached, and returns the result.

    With a ``store``, a task whose result names an artifact of that store that is no longer intact
    (edited, truncated or deleted after it was written: ``ArtifactStore.intact``) runs again with its
    cache refreshed, so a damaged cache repairs itself instead of failing every rerun; the repeat is
    what is counted.
    """

    def __init__(self, store: ArtifactStore | None = None) -> None:
        self.states: Counter[str] = Counter()
        self.last = ""  # the state of the latest call
        self.store = store
        self.repaired: list[str] = []  # the damaged artifacts computed again

    def __call__(self, task, *args):
        state = task(*args, return_state=True)
        result = state.result()
        if state.name == "Cached" and self._damaged(result):  # a result written just now is intact
            self.repaired.append(result)
            state = task.with_options(refresh_cache=True)(*args, return_state=True)
            result = state.result()
        self.states[state.name] += 1
        self.last = state.name
        return result

    def _damaged(self, result: object) -> bool:
        if self.store is None or not isinstance(result, str) or not Path(result).is_absolute():
            return False
        return Path(result).resolve().is_relative_to(self.store.root) and not self.store.intact(result)
