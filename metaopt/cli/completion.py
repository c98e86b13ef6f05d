"""Hydra's shell completion (``-sc install=bash``, ``-sc query=bash``), for ``python -m metaopt`` too."""

from __future__ import annotations

import contextlib
import io
import os
import re
import sys
from collections.abc import Callable
from typing import Any

from metaopt.configs import SIGNATURE_GROUP

_MODULE_LINE = re.compile(r"^\s*(\S*/)?python[\w.]*\s+-m\s+metaopt(?=\s|$)")
_BASH_PYTHON_BRANCH = '    if [ "${words[0]}" == "python" ]; then\n'
_BASH_MODULE_BRANCH = (
    '    if [[ "${words[0]}" == *python* && "${words[1]}" == "-m" && "${words[2]}" == "metaopt" ]]; then\n'
    '        helper="${words[0]} -m metaopt"\n'
    '    elif [ "${words[0]}" == "python" ]; then\n'
)


def shell_completion(run: Callable[[], Any], overrides: list[str]) -> None:
    """Hydra's shell completion (``-sc install=bash``, ``-sc query=bash``), for ``python -m metaopt``
    too: the installed function also completes ``python -m metaopt ...``, whose command line a query
    reads as ``metaopt ...``; the generated ``signature/`` configs are not offered."""
    query = any(o.startswith("query=") for o in overrides)
    if query and "COMP_LINE" in os.environ:
        os.environ["COMP_LINE"] = _MODULE_LINE.sub("metaopt", os.environ["COMP_LINE"], count=1)
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out):
            run()
    finally:
        text = out.getvalue()
        if query:
            words = [w for w in text.split() if not w.lstrip("+~").startswith(f"{SIGNATURE_GROUP}/")]
            text = " ".join(words) + "\n"
        else:
            text = text.replace(_BASH_PYTHON_BRANCH, _BASH_MODULE_BRANCH, 1)
        sys.stdout.write(text)
