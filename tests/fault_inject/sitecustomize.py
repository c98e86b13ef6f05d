"""Fault injection for tests/test_faults.py: a write that fails with ``OSError(errno)`` at the Nth point.

Python imports ``sitecustomize`` at start-up when this directory is on PYTHONPATH. With
``METAOPT_INJECT=<errno name>:<N>`` (``ENOSPC:3``) and ``METAOPT_INJECT_UNDER=<dir>``, the Nth opening
of a file for writing under that directory (``open`` in a write mode, ``os.open`` with ``O_CREAT`` or a
write flag, ``os.replace``/``os.rename`` onto it, ``os.mkdir``) raises ``OSError(errno.<name>)``, and so
does every later one: a disk that filled up (ENOSPC) or a directory whose permission was taken away
(EACCES) at that point of the run. Writes elsewhere (the system's temporary directory) are not counted.
A real full disk needs a tiny tmpfs (root); a real permission denial does not hold for root: hence this.
"""

import builtins
import errno
import io
import os

_SPEC = os.environ.get("METAOPT_INJECT", "")
_UNDER = os.environ.get("METAOPT_INJECT_UNDER", "")

if _SPEC and _UNDER:
    _name, _, _n = _SPEC.partition(":")
    _code = getattr(errno, _name)
    _at = int(_n)
    _seen = [0]
    _root = os.path.realpath(_UNDER)

    def _hit(path) -> None:
        try:
            p = os.path.realpath(os.fspath(path))
        except TypeError:  # a file descriptor
            return
        if not (p == _root or p.startswith(_root + os.sep)):
            return
        _seen[0] += 1
        if _seen[0] >= _at:
            raise OSError(_code, os.strerror(_code), os.fspath(path))

    _open, _os_open, _replace, _rename, _mkdir = builtins.open, os.open, os.replace, os.rename, os.mkdir

    def open(file, mode="r", *a, **kw):
        if any(c in mode for c in "wax+"):
            _hit(file)
        return _open(file, mode, *a, **kw)

    def os_open(path, flags, *a, **kw):
        if flags & (os.O_CREAT | os.O_WRONLY | os.O_RDWR | os.O_APPEND | os.O_TRUNC):
            _hit(path)
        return _os_open(path, flags, *a, **kw)

    def replace(src, dst, *a, **kw):
        _hit(dst)
        return _replace(src, dst, *a, **kw)

    def rename(src, dst, *a, **kw):
        _hit(dst)
        return _rename(src, dst, *a, **kw)

    def mkdir(path, *a, **kw):
        _hit(path)
        return _mkdir(path, *a, **kw)

    builtins.open = io.open = open
    os.open, os.replace, os.rename, os.mkdir = os_open, replace, rename, mkdir
