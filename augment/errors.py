"""Exceptions the CLI turns into clean messages (exit code 2) instead of tracebacks."""

from __future__ import annotations


class AugmentError(Exception):
    """Base class for every error the package raises on purpose."""


class InputError(AugmentError):
    """Bad user input: a file, field or value that is not what was expected.

    The message names the file or field and what was expected.
    """


class RigMismatchError(AugmentError):
    """Data made for one rig (a checkpoint, a performance) used with another."""


QUOTE_LIMIT = 80
"""Characters of a value quoted in an error message (a pasted blob must not become the message)."""


def quoted(value: object, limit: int = QUOTE_LIMIT) -> str:
    """``repr(value)``, cut to ``limit`` characters with a note of the full length."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit - 3]}... ({len(text):,} characters)"


PATH_LIMIT = 1024
"""Characters of a file path quoted in an error message: every real path, and a bound on a pasted blob."""


def quoted_path(path: object) -> str:
    """``repr(str(path))``, cut like ``quoted`` but only past ``PATH_LIMIT`` characters."""
    return quoted(str(path), PATH_LIMIT)
