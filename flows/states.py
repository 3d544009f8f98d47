"""Counting how many task runs a flow computed and how many came from the cache."""

from __future__ import annotations

from collections import Counter


class StateCounter:
    """Calls tasks for their state, counts Completed vs Cached, and returns the result."""

    def __init__(self) -> None:
        self.states: Counter[str] = Counter()
        self.last = ""  # the state of the latest call

    def __call__(self, task, *args):
        state = task(*args, return_state=True)
        self.states[state.name] += 1
        self.last = state.name
        return state.result()
