"""Errors that mean "the user asked for something wrong".

The command line prints a :class:`MetaoptError` as one line, without a traceback,
and exits non-zero. Everything else is a bug and keeps its traceback.
"""

from __future__ import annotations


class MetaoptError(ValueError):
    """Bad input or configuration; the message says what was wrong and what to do."""


class UnknownNameError(MetaoptError, KeyError):
    """A registry lookup for a name that is not registered."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""
