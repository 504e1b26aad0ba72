"""How rubdx words a count in what it prints (one rule, used by every layer)."""
from __future__ import annotations


def plural(n: int, noun: str) -> str:
    """``1 file``, ``2 files``, ``0 files`` (a regular English plural: the noun plus s)."""
    return f"{n} {noun}{'' if n == 1 else 's'}"
