"""Known, harmless start-up messages of third-party packages, silenced where they are made.

robosuite warns on every import that it found no private macros file, that the optional
``robosuite_models`` package is absent and that the mink whole-body IK (an example controller its
wheel does not ship) cannot load. None of that concerns this project, which builds its own robots
and controllers, and each warning was printed twice: by robosuite's own handler and again through
the root logger. Here the private macros module is provided (empty: robosuite's defaults hold),
the two optional-part warnings are dropped, and robosuite's records stop propagating, so a real
robosuite warning still shows, once.
"""

from __future__ import annotations

import importlib.util
import logging
import os
import sys
import types
import warnings
from pathlib import Path

ROBOSUITE_LOGGER = "robosuite_logs"
OPTIONAL_PARTS = ("Could not import robosuite_models", "Could not load the mink-based whole-body IK")


class OptionalPartsFilter(logging.Filter):
    """Drops robosuite's warnings about optional packages this project never uses."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith(OPTIONAL_PARTS)


def quiet_robosuite() -> None:
    """Call before robosuite is first imported (``collabot/__init__`` does). A user's own
    ``robosuite/macros_private.py`` is left to robosuite to import."""
    spec = importlib.util.find_spec("robosuite")  # locates the package without importing it
    origin = spec.origin if spec is not None else None
    has_own = origin is not None and (Path(origin).parent / "macros_private.py").is_file()
    if not has_own and "robosuite.macros_private" not in sys.modules:
        sys.modules["robosuite.macros_private"] = types.ModuleType(
            "robosuite.macros_private", "robosuite's private macros for collabot: none changed (its defaults hold).")
    logger = logging.getLogger(ROBOSUITE_LOGGER)
    logger.propagate = False
    if not any(isinstance(f, OptionalPartsFilter) for f in logger.filters):
        logger.addFilter(OptionalPartsFilter())


def ignore_installed_packages_syntax_warnings() -> None:
    """Python 3.12 and newer flag invalid escape sequences (a SyntaxWarning as each file is first
    compiled) in the docstrings of installed packages (robosuite, toppra): nothing a user of this
    project can act on. Ignored for files under a ``site-packages`` folder only; ours still warn."""
    warnings.filterwarnings("ignore", category=SyntaxWarning, module=r".*[/\\]site-packages[/\\]")


def keep_triton_out() -> None:
    """PyPI's Linux torch builds (Python 3.12 and 3.13 here) bring triton, which torch imports on
    first use when present. After Mesa's llvmpipe has rendered (EGL on a CPU machine: every camera
    episode), loading triton's LLVM crashes the process (SIGSEGV in LLVM's static initialisers,
    two LLVMs in one process). Nothing here uses triton (no ``torch.compile``), so its import is
    refused and torch runs without it. ``COLLABOT_ALLOW_TRITON=1`` lifts this."""
    if os.environ.get("COLLABOT_ALLOW_TRITON") != "1":
        sys.modules.setdefault("triton", None)
