"""Every error rubdx raises for refused input, in one place.

The command layer (``rubdx.commands``) turns ``ConfigError``, ``UsageError``, ``DatasetError``
and ``ModelError`` into one line on stderr and exit code 2; ``RecordingError`` names one file and
becomes an ``error`` row of the predictions table (the other files are still classified).
"""
from __future__ import annotations

from pathlib import Path


class ConfigError(ValueError):
    """A config or argument refused before any work is done; the message names the key."""


class UsageError(ValueError):
    """A command line that cannot be run as given (a missing input, a record that is not there)."""


class DatasetError(ValueError):
    """A DATASET directory that is missing, incomplete, of another format, or inconsistent."""


class ModelError(ValueError):
    """A model URI that does not exist, or a model this rubdx cannot use."""


class RecordingError(ValueError):
    """A recording (or metadata) file that cannot be read as one signal; the message names it."""

    def __init__(self, path: Path | str, reason: str):
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{path}: {reason}")


REFUSALS = (ConfigError, UsageError, DatasetError, ModelError)  # exit code 2 at the command line
