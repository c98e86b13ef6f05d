"""Errors that mean "the user asked for something wrong".

The command line prints a :class:`MetaoptError` as one line, without a traceback,
and exits non-zero. Everything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import sys
from typing import NoReturn


class MetaoptError(ValueError):
    """Bad input or configuration; the message says what was wrong and what to do."""


class UnknownNameError(MetaoptError, KeyError):
    """A registry lookup for a name that is not registered."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


def check_choice(name: str, value: object, choices: tuple[str, ...]) -> str:
    """``value`` if it is one of ``choices``, else a :class:`MetaoptError` naming the option and the choices."""
    if value not in choices:
        raise MetaoptError(f"option {name}={value!r} is not valid; choose one of {', '.join(map(repr, choices))}")
    return str(value)


def fail(message: str) -> NoReturn:
    """A user's mistake on the command line: ``error: <message>`` on stderr and exit code 2."""
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)
