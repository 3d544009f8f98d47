"""Calling a flow's tasks: counting how many were computed and how many came from the cache, keeping
outages out of the cache, and committing each cache record as soon as its task ends."""

from __future__ import annotations

from collections import Counter

from prefect.transactions import CommitMode, transaction

from collabot.errors import StageFailure, TransientFailure
from collabot.store import ArtifactStore


class StateCounter:
    """Calls tasks for their state, counts Completed vs Cached, and returns the result.

    Each call runs in an eagerly committed transaction: a task called from inside another task (an
    episode's stages inside its episode task) would otherwise leave its cache record to the outer
    task's commit, so killing a run would lose every finished stage of the episodes in flight.

    A task that raised ``TransientFailure`` (an endpoint down, a key refused) left no cache record;
    with a ``store``, its failure is stored for this run only, as the stage's artifact, so the episode
    ends in a failure row and the next run asks again. Its state is counted as ``Failed``.

    (A cached record whose artifact was damaged never comes back as ``Cached``: ``tasks.records``
    reads it as absent, so the task computes again.)
    """

    def __init__(self, store: ArtifactStore | None = None) -> None:
        self.states: Counter[str] = Counter()
        self.last = ""  # the state of the latest call
        self.store = store

    def __call__(self, task, *args):
        with transaction(commit_mode=CommitMode.EAGER):
            state = task(*args, return_state=True)
        self.states[state.name] += 1
        self.last = state.name
        if state.is_failed() and self.store is not None:
            error = state.result(raise_on_failure=False)
            if isinstance(error, TransientFailure):
                return self.store.store_failure(error.stage, StageFailure(error.category, error.reason))
        return state.result()
