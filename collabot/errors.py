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

    def __init__(self, category: str, reason: str, pose: np.ndarray | None = None) -> None:
        self.category = category
        self.reason = reason
        self.pose = pose  # where it happened, when a planner can route around it (an object pose)
        super().__init__(f"{category}: {reason}")
