"""One error hierarchy for the whole library.

Every error a user can cause carries enough context to print as one line that names the
offending field or file; the CLI prints ``str(error)`` and exits with code 2.
"""

from __future__ import annotations

import numpy as np


class CollabotError(Exception):
    """Base class of every error raised on purpose by collabot."""


class ConfigError(CollabotError):
    """A configuration file is missing, malformed or fails validation.

    Args:
        message: what is wrong.
        file: the file the value came from, if any.
        field: dotted path of the offending field, if any.
    """

    def __init__(self, message: str, *, file: str | None = None, field: str | None = None) -> None:
        self.file = file
        self.field = field
        where = ": ".join(part for part in (file, field) if part)
        super().__init__(f"{where}: {message}" if where else message)


class ArtifactError(CollabotError):
    """An artifact a stage needs is missing or unreadable."""


class StageFailure(CollabotError):
    """A pipeline stage could not produce its output for this episode.

    The episode is not a crash: the failure is recorded in the result under ``category``
    (the taxonomy of PROTOCOL.md) with ``reason`` as detail.
    """

    def __init__(self, category: str, reason: str, pose: np.ndarray | None = None, *,
                 robots: tuple[int, ...] = (), culprits: tuple[int, ...] = (), attempts: int = 0) -> None:
        self.category = category
        self.reason = reason
        self.pose = pose  # where it happened, when a planner can route around it (an object pose)
        # the robots whose grasps it depends on (where the planner raised it) and those grasps'
        # candidate labels (filled where the robots' grasps are known): any grasp set holding all
        # the culprits fails the same way, so the planner's fallback skips it
        self.robots = robots
        self.culprits = culprits
        self.attempts = attempts  # grasp sets the planner tried before giving up (stored with the failure)
        super().__init__(f"{category}: {reason}")

    def blaming(self, label_of: dict[int, int]) -> StageFailure:
        """This failure with its robots' grasp labels as culprits (``label_of``: robot -> label)."""
        culprits = tuple(sorted({label_of[r] for r in self.robots if r in label_of})) or self.culprits
        return StageFailure(self.category, self.reason, self.pose, robots=self.robots, culprits=culprits,
                            attempts=self.attempts)


class TransientFailure(CollabotError):
    """A stage could not run because something outside the experiment was unavailable (a hosted
    model's endpoint down, a timeout, an expired or wrong key): not an outcome of the episode.

    The flows record it as the episode's failure for this run (``category``, ``reason``) but leave no
    cache record, so the next run tries the stage again instead of replaying the outage.

    Args:
        stage: the stage that could not run.
        category: the failure category the episode records for this run (PROTOCOL.md's taxonomy).
        reason: one line saying what was unavailable (never containing a key).
    """

    def __init__(self, stage: str, category: str, reason: str) -> None:
        self.stage = stage
        self.category = category
        self.reason = reason
        super().__init__(f"{stage}: {category}: {reason} (not cached; the next run tries again)")

    def __reduce__(self):  # keyword-free arguments, so it crosses process boundaries intact
        return (type(self), (self.stage, self.category, self.reason))
