"""Tab completion's fast path: Hydra's answers, remembered. Run by path (``python .../completion_cache.py``) from
the installed bash function, so it imports neither metaopt nor Hydra: only the standard library.

Hydra answers a query by composing the config (seconds: imports, plugin scan, composition). Its answer for a
word depends only on the word's stem (``problem=``, ``optimizer.``, the empty word) and the config-group
choices before it on the line (``problem=imu_accel``), so it is kept under that key in
``$XDG_CACHE_HOME/metaopt/completion.json`` and bash filters it by the word (``compgen``). The cache is
dropped when what Hydra would read changes: metaopt's config files, a ``--config-dir``'s, or the installed
packages (a plugin installed adds options). ``-sc install=bash`` fills the common stems; a miss asks Hydra
(``$helper -sc query=bash``) once.

usage: python completion_cache.py CONF_DIR [GROUP ...] -- HELPER...   (COMP_LINE in the environment)
"""

from __future__ import annotations

import itertools
import json
import os
import re
import site
import subprocess
import sys
from pathlib import Path

MAX_ENTRIES = 512
_CONFIG_DIR_FLAGS = ("--config-dir", "-cd", "--config-name", "-cn")


def cache_file() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "metaopt" / "completion.json"


def split_line(line: str) -> tuple[list[str], str]:
    """The words after the program (``metaopt`` or ``python -m metaopt``) and the word being completed."""
    words = line.split()
    current = "" if not words or line.endswith((" ", "\t")) else words.pop()
    skip = 3 if len(words) >= 3 and "python" in os.path.basename(words[0]) and words[1] == "-m" else 1
    return words[skip:], current


def stem(word: str) -> str:
    """The part of ``word`` Hydra's candidates share: up to its last ``=``, ``.`` or ``/`` (``problem.mo`` ->
    ``problem.``), else the empty word (the top level)."""
    m = re.match(r"^(.*[=./])", word)
    return m.group(1) if m else ""


def context(words: list[str], groups: set[str], word_stem: str = "") -> list[str]:
    """The words before the current one that change Hydra's candidates for ``word_stem``: the config directory
    and search path always; for a group's options (``optimizer=``) nothing more; for a group's keys
    (``problem.``) that group's choice; else every config-group choice (``seed=3`` changes nothing)."""
    head = word_stem[:-1].lstrip("+~")
    out: list[str] = []
    it = iter(words)
    for w in it:
        if w in _CONFIG_DIR_FLAGS:
            out += [w, next(it, "")]
            continue
        key = w.split("=", 1)[0].lstrip("+~") if "=" in w else None
        if key is None:
            continue
        if key.startswith("hydra.searchpath"):
            out.append(w)
        elif head in groups and word_stem.endswith("="):
            continue
        elif head in groups and word_stem.endswith("."):
            if key == head:
                out.append(w)
        elif key in groups or (not groups and "." not in key):
            out.append(w)
    return out


def _tree_stamp(root: Path) -> int:
    total = 0
    for dirpath, _, files in os.walk(root):
        for name in files:
            try:
                total = max(total, os.stat(os.path.join(dirpath, name)).st_mtime_ns)
            except OSError:
                pass
    return total


def stamp(conf_dir: str, ctx: list[str]) -> str:
    """What the answers depend on: config files (metaopt's and a --config-dir's) and installed packages."""
    parts = [str(_tree_stamp(Path(conf_dir)))]
    for sp in [*site.getsitepackages(), site.getusersitepackages()]:
        try:
            parts.append(str(os.stat(sp).st_mtime_ns))
        except OSError:
            pass
    for flag, value in itertools.pairwise(ctx):
        if flag in ("--config-dir", "-cd"):
            parts.append(f"{os.path.abspath(value)}:{_tree_stamp(Path(value))}")
    return "|".join(parts)


def load(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def save(path: Path, data: dict) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(data))
        os.replace(tmp, path)
    except OSError:  # a cache that cannot be written: completion stays right, only slower
        pass


def answer(conf_dir: str, groups: list[str], helper: list[str], line: str) -> str:
    """The candidates for the line's current word's stem (bash filters them by the word)."""
    words, current = split_line(line)
    ctx = context(words, set(groups), stem(current))
    key = json.dumps([ctx, stem(current)])
    path = cache_file()
    data = load(path)
    now = stamp(conf_dir, ctx)
    if data.get("stamp") != now:
        data = {"stamp": now, "entries": {}}
    entries = data.setdefault("entries", {})
    if key in entries:
        return str(entries[key])
    query_line = " ".join(["metaopt", *ctx, stem(current)])
    env = {**os.environ, "COMP_LINE": query_line, "COMP_POINT": str(len(query_line))}
    p = subprocess.run([*helper, "-sc", "query=bash"], env=env, capture_output=True, text=True)
    if p.returncode != 0:
        return ""
    entries[key] = p.stdout.strip()
    while len(entries) > MAX_ENTRIES:
        entries.pop(next(iter(entries)))
    save(path, data)
    return entries[key]


def remember(conf_dir: str, groups: list[str], line: str, candidates: str) -> None:
    """Store Hydra's answer for ``line`` (``-sc install=bash`` fills the common stems this way)."""
    words, current = split_line(line)
    ctx = context(words, set(groups), stem(current))
    path = cache_file()
    data = load(path)
    now = stamp(conf_dir, ctx)
    if data.get("stamp") != now:
        data = {"stamp": now, "entries": {}}
    data.setdefault("entries", {})[json.dumps([ctx, stem(current)])] = candidates.strip()
    save(path, data)


def main(argv: list[str]) -> None:
    sep = argv.index("--")
    conf_dir, groups, helper = argv[0], argv[1:sep], argv[sep + 1 :]
    print(answer(conf_dir, groups, helper, os.environ.get("COMP_LINE", "")))


if __name__ == "__main__":
    main(sys.argv[1:])
