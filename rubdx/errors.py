"""Errors every stage raises for refused input (the command line turns them into exit code 2)."""


class ConfigError(ValueError):
    """A config or argument refused before any work is done; the message names the key."""
