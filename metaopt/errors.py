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


class UnwritableError(MetaoptError):
    """A run's directory cannot be written (disk full, read-only, permission denied, a file in the way):
    exit code :data:`UNWRITABLE_EXIT_CODE`; what the run had written of its files is removed."""


UNWRITABLE_EXIT_CODE = 5
INTERRUPTED_EXIT_CODE = 130  # Ctrl-C (SIGINT), as a shell reports it


def check_choice(name: str, value: object, choices: tuple[str, ...]) -> str:
    """``value`` if it is one of ``choices``, else a :class:`MetaoptError` naming the option and the choices."""
    if value not in choices:
        raise MetaoptError(f"option {name}={value!r} is not valid; choose one of {', '.join(map(repr, choices))}")
    return str(value)


def cut_by_ctrl_c(exc: BaseException | None) -> bool:
    """Whether ``exc`` is Ctrl-C, or an error raised while a Ctrl-C unwound: a library's cleanup can fail on
    the state the interrupt left half-done and replace the KeyboardInterrupt (omegaconf restoring a node's
    flags in a ``finally``: "'NoneType' object has no attribute '_invalidate_flags_cache'")."""
    seen: set[int] = set()
    stack = [exc]
    while stack:
        e = stack.pop()
        if e is None or id(e) in seen:
            continue
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        stack += [e.__cause__, e.__context__]
    return False


def reraise_ctrl_c(exc: BaseException) -> None:
    """Raise KeyboardInterrupt if ``exc`` was caused by one (:func:`cut_by_ctrl_c`): an ``except Exception``
    that records a failure and goes on must not swallow the user's Ctrl-C."""
    if cut_by_ctrl_c(exc) and not isinstance(exc, KeyboardInterrupt):
        raise KeyboardInterrupt from exc


def fail(message: str, code: int = 2) -> NoReturn:
    """A user's mistake on the command line: ``error: <message>`` on stderr and exit code 2 (or ``code``)."""
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(code)
