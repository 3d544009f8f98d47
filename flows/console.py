"""What ``collabot run`` prints, and where the rest goes.

Prefect logs every task run at INFO ("Task run 'plan-motion' - Finished in state Completed()"):
hundreds of lines in a paper run. Those lines go to a log file of the run under
``<state>/logs/`` (and, as always, to the Prefect server's UI); the console keeps warnings and
errors, unless ``--verbose`` asks for everything. The set-up is a Prefect logging file written
from Prefect's own default plus a file handler, named by environment variables, so the flow's
worker processes log to the same file.

Two known, harmless shutdown messages are kept off the console (they stay in the log file):
the temporary Prefect server's task-run recorder, cancelled while it flushes its last events
("Error flushing 1 events", a CancelledError traceback), and nanobind's "leaked" report that
OMPL's bindings print while the interpreter finalises.
"""

from __future__ import annotations

import asyncio
import atexit
import importlib.util
import logging
import os
import sys
import time
from pathlib import Path

import yaml

SHUTDOWN_LOGGERS = ("prefect.server", "uvicorn", "asyncio")


class ShutdownCancellationFilter(logging.Filter):
    """Drops the records of the temporary server's services cancelled at shutdown: an error
    record from the server's own loggers whose exception (or one it was raised from) is a
    CancelledError. Any other error of the server still shows."""

    def filter(self, record: logging.LogRecord) -> bool:
        if not record.name.startswith(SHUTDOWN_LOGGERS) or not record.exc_info:
            return True
        error: BaseException | None = record.exc_info[1]
        while error is not None:
            if isinstance(error, asyncio.CancelledError):
                return False
            error = error.__cause__ or error.__context__
        return True


def prefect_default_logging() -> dict:
    """Prefect's own logging configuration, read without importing Prefect (importing it sets up
    logging from the settings, which must be in place first)."""
    spec = importlib.util.find_spec("prefect")
    assert spec is not None and spec.origin is not None, "prefect is a dependency"
    return yaml.safe_load((Path(spec.origin).parent / "logging" / "logging.yml").read_text())


def configure_logging(state: Path, verbose: bool) -> Path:
    """Point this process (and the workers it starts) at a logging set-up with a log file for this
    run; returns the log file. Call before Prefect is imported."""
    config = prefect_default_logging()
    config.setdefault("filters", {})["shutdown_cancellation"] = {"()": f"{__name__}.ShutdownCancellationFilter"}
    console = config["handlers"]["console"]
    console["filters"] = [*console.get("filters", []), "shutdown_cancellation"]
    config["handlers"]["file"] = {"class": "logging.FileHandler", "level": 0, "formatter": "standard",
                                  "filename": str(state / "logs" / "collabot.log"), "delay": True,
                                  "encoding": "utf-8"}
    for name in ("uvicorn", "fastapi"):  # the server's loggers do not propagate: give them the file too
        if name in config["loggers"]:
            config["loggers"][name]["handlers"] = [*config["loggers"][name].get("handlers", []), "file"]
    config["root"]["handlers"] = [*config["root"]["handlers"], "file"]
    (state / "logs").mkdir(parents=True, exist_ok=True)
    settings = state / "prefect" / "logging.yml"
    settings.parent.mkdir(parents=True, exist_ok=True)
    settings.write_text(yaml.safe_dump(config, sort_keys=False))
    log = state / "logs" / f"run-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.log"
    os.environ["PREFECT_LOGGING_SETTINGS_PATH"] = str(settings)
    os.environ["PREFECT_LOGGING_HANDLERS_FILE_FILENAME"] = str(log)
    if not verbose:
        os.environ["PREFECT_LOGGING_HANDLERS_CONSOLE_LEVEL"] = "WARNING"
    return log


def send_exit_output_to(log: Path) -> None:
    """Whatever is written to stderr once the interpreter finalises (nanobind's leak report) goes
    to ``log`` instead of the console. Registered first, so it runs after every other exit hook."""
    def redirect() -> None:
        sys.stderr.flush()
        descriptor = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        os.dup2(descriptor, 2)
        os.close(descriptor)
    atexit.register(redirect)
