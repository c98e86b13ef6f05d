"""``python -m metaopt``: see :mod:`metaopt.cli`.

The command ends without the interpreter's teardown (clearing every module of numpy, scipy,
Hydra, matplotlib: a tenth of a complete calibration's CPU) once its work is done: the exit
functions run (logging's flush, Hydra's and joblib's clean-ups), stdout and stderr are flushed,
then ``os._exit`` with the command's exit code. Every file a run writes is already closed and
synced by then (``write_atomic``). A non-daemon thread still running keeps the ordinary exit,
which waits for it.
"""

import atexit
import os
import sys
import threading

from metaopt.cli import main


def _exit_code(exc: SystemExit) -> int:
    """The process's exit code for ``SystemExit(exc.code)``, printing a message code as Python does."""
    if exc.code is None:
        return 0
    if isinstance(exc.code, int):
        return exc.code
    print(exc.code, file=sys.stderr)
    return 1


def _run() -> None:
    try:
        main()
        code = 0
    except SystemExit as exc:
        code = _exit_code(exc)
    if any(t.is_alive() and not t.daemon for t in threading.enumerate() if t is not threading.main_thread()):
        sys.exit(code)  # something still works: let the ordinary shutdown wait for it
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe (``| head``): nothing more can be written anyway
            pass
    os._exit(code)


if __name__ == "__main__":
    _run()
