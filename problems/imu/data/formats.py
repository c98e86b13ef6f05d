"""Readers for IMU recordings: plain text, CSV, Xsens MT Manager export, Excel.

Each reader turns one file into a :class:`Columns` table: the time column and the 3-axis
triads the file holds, as float arrays, before any unit handling or validation of the
values. :mod:`problems.imu.data.recording` checks the values and assembles an
:class:`~problems.imu.data.recording.ImuRecording`. Nothing here writes a file.

Formats
-------
``txt``
    Whitespace (or comma) separated numbers, no header: ``t x y z`` (one triad) or
    ``t ax ay az gx gy gz`` (both). The IMU-TK sample recording (``xsens_acc.mat``,
    ``xsens_gyro.mat``, ASCII despite the name) is of this kind.
``csv``
    Delimited text with one header line (a leading ``#`` is allowed, as in EuRoC files).
    Columns are found by name (``columns=`` mapping, else the guesses of :func:`guess_role`);
    a unit in brackets after a name (``acc_x [m/s^2]``, ``time (ms)``) is honoured.
``xsens``
    MT Manager text export: ``//`` header lines, then a column-name line (``PacketCounter``,
    ``SampleTimeFine``, ``Acc_X`` ... ``Gyr_Z``), tab or comma separated. Time comes from
    ``SampleTimeFine`` (units of 1e-4 s, unsigned 32-bit, unwrapped), else from
    ``PacketCounter`` (16-bit, unwrapped) divided by the update rate of the header or ``rate=``.
``xlsx``
    First (or ``sheet=``) worksheet of an Excel file, read with pandas + openpyxl; columns as
    for ``csv`` (a sheet without a header row is read positionally, as ``txt``).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.space import FloatArray

if TYPE_CHECKING:  # pandas is imported where a file is read: a synthetic run never needs it
    import pandas as pd

FORMATS = ("auto", "txt", "csv", "xsens", "xlsx")
KEYS = ("t", "ax", "ay", "az", "gx", "gy", "gz")
ACC_KEYS = ("ax", "ay", "az")
GYRO_KEYS = ("gx", "gy", "gz")

# Name fragments that mark a column, best first (a tie at the best rank is an ambiguity error).
_TIME_WORDS = ("t", "time", "timestamp", "timestamps", "times", "timesec", "ts", "sec", "seconds", "sampletime")
_ACC_WORDS = ("acc", "a", "accel", "accelerometer", "acceleration", "rawacc")
_GYRO_WORDS = ("gyr", "gyro", "g", "w", "gyroscope", "omega", "angvel", "angularvelocity", "angularrate", "rawgyr")
_UNIT_SUFFIX = re.compile(r"^(.*?)\s*[\[(]([^\])]*)[\])]\s*$")
_RATE_LINE = re.compile(r"rate\s*:?\s*([0-9]+(?:\.[0-9]*)?)\s*hz", re.IGNORECASE)
_TIME_UNITS = {"s": 1.0, "sec": 1.0, "secs": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "μs": 1e-6, "ns": 1e-9}
_SAMPLETIMEFINE_TICK = 1e-4  # s per SampleTimeFine tick (Xsens MT Low-Level Communication Protocol)


@dataclass(frozen=True, eq=False)
class Columns:
    """What one file holds, as floats: time ``t`` (N,) in s, triads ``acc``/``gyro`` (N, 3) or None.

    ``acc_unit``/``gyro_unit`` are units named in the file's header (``"m/s^2"``, ``"g"``,
    ``"rad/s"``, ``"deg/s"``, ``"counts"``), or None.
    """

    path: Path
    t: FloatArray
    acc: FloatArray | None
    gyro: FloatArray | None
    acc_unit: str | None = None
    gyro_unit: str | None = None


# -- format detection ----------------------------------------------------------------------
def _first_lines(path: Path, n: int = 64) -> list[str]:
    with path.open("rb") as fh:
        head = fh.read(8192)
    if head.startswith(b"MATLAB") or b"\x00" in head:
        raise MetaoptError(
            f"{path}: binary file (a MATLAB .mat or other binary format), not text; "
            "export the samples as text (t x y z per line) or CSV and load that"
        )
    lines = head.decode("utf-8-sig", errors="replace").splitlines()  # without a UTF-8 BOM (Excel, Notepad)
    return [ln for ln in lines[:n] if ln.strip()]


def _is_numeric_line(line: str) -> bool:
    tokens = [tok for tok in re.split(r"[\s,;]+", line.strip()) if tok]
    try:
        [float(tok) for tok in tokens]
    except ValueError:
        return False
    return bool(tokens)


def detect_format(path: Path) -> str:
    """The format of ``path``: by extension for Excel, else by the first lines of the text."""
    if path.suffix.lower() in (".xlsx", ".xlsm", ".xls"):
        return "xlsx"
    lines = _first_lines(path)
    if not lines:
        raise MetaoptError(f"{path}: the file is empty; record or export the samples again")
    first = lines[0].lstrip()
    if first.startswith("//") or any("SampleTimeFine" in ln or "PacketCounter" in ln for ln in lines[:40]):
        return "xsens"
    return "txt" if _is_numeric_line(first) else "csv"


# -- column names --------------------------------------------------------------------------
def _split_unit(name: str) -> tuple[str, str | None]:
    m = _UNIT_SUFFIX.match(name.strip())
    return (m.group(1), m.group(2).strip()) if m else (name.strip(), None)


def normalise_unit(unit: str | None) -> str | None:
    """Map a header unit (``"m s^-2"``, ``"deg/s"``, ``"LSB"`` ...) to a canonical name, or None."""
    if unit is None:
        return None
    u = unit.lower().replace(" ", "").replace("^", "").replace("²", "2").replace("°", "deg")
    table = {
        "m/s2": "m/s^2", "ms-2": "m/s^2", "m/s/s": "m/s^2", "mps2": "m/s^2", "m/sec2": "m/s^2",
        "g": "g", "mg": "mg",
        "rad/s": "rad/s", "rads-1": "rad/s", "rad/sec": "rad/s", "rps": "rad/s",
        "deg/s": "deg/s", "degs-1": "deg/s", "dps": "deg/s", "deg/sec": "deg/s",
        "counts": "counts", "count": "counts", "lsb": "counts", "raw": "counts", "adc": "counts",
    }  # fmt: skip
    return table.get(u)


def guess_role(name: str) -> tuple[str, int] | None:
    """The key (``"t"``, ``"ax"`` ... ``"gz"``) a column name suggests, with its rank (0 = best).

    Matching is case-insensitive on the name's alphanumeric tokens, unit suffix removed:
    ``Acc_X``, ``accel x``, ``a_RS_S_x`` (EuRoC), ``ax`` are accelerometer x; ``Gyr_Y``,
    ``w_RS_S_y``, ``omega_y`` are gyroscope y; ``time``, ``timestamp [ns]`` are time.
    ``FreeAcc_X`` (gravity removed) matches nothing.
    """
    base, _ = _split_unit(str(name))
    tokens = re.findall(r"[a-z0-9]+", base.lower())
    if not tokens:
        return None
    joined = "".join(tokens)
    if joined in _TIME_WORDS:
        return "t", _TIME_WORDS.index(joined)
    for prefix, words in (("a", _ACC_WORDS), ("g", _GYRO_WORDS)):
        for axis in "xyz":
            for rank, w in enumerate(words):
                if joined in (w + axis, axis + w) or (len(tokens) >= 2 and tokens[0] == w and tokens[-1] == axis):
                    return prefix + axis, rank
    return None


def _resolve(names: list[str], keys: tuple[str, ...], path: Path) -> dict[str, str]:
    """Column name for each wanted key that the names suggest; ambiguity is an error."""
    best: dict[str, tuple[int, list[str]]] = {}
    for name in names:
        role = guess_role(name)
        if role is None or role[0] not in keys:
            continue
        key, rank = role
        if key not in best or rank < best[key][0]:
            best[key] = (rank, [name])
        elif rank == best[key][0]:
            best[key][1].append(name)
    for key, (_, found) in best.items():
        if len(found) > 1:
            raise MetaoptError(
                f"{path}: several columns could be {key!r}: {found}; pass columns={{{key!r}: <name>}} to choose"
            )
    return {key: found[0] for key, (_, found) in best.items()}


# -- numeric extraction --------------------------------------------------------------------
def _numeric(frame: pd.DataFrame, cols: Mapping[str, object], path: Path) -> dict[str, FloatArray]:
    """Float arrays of the chosen columns; non-numeric cells are an error naming column and row."""
    import pandas as pd

    out: dict[str, FloatArray] = {}
    bad: list[str] = []
    for key, col in cols.items():
        s = frame[col]
        if pd.api.types.is_numeric_dtype(s.dtype):
            out[key] = s.to_numpy(dtype=float)
            continue
        num = pd.to_numeric(s, errors="coerce")
        text = s.astype(str).str.strip()
        wrong = (num.isna() & s.notna() & (text != "") & (text.str.lower() != "nan")).to_numpy()
        if wrong.any():
            i = int(np.flatnonzero(wrong)[0])
            what = "is not numeric" if wrong.all() else f"has {int(wrong.sum())} non-numeric value(s)"
            bad.append(f"column {col!r} ({key}) {what}, first at data row {i + 1}: {s.iloc[i]!r}")
        out[key] = num.to_numpy(dtype=float)
    if bad:
        raise MetaoptError(
            f"{path}: " + "; ".join(bad) + ". Check the column mapping (columns=...) or fix those rows in the file"
        )
    return out


def _pick(
    frame: pd.DataFrame | _Numbers,
    path: Path,
    columns: Mapping[str, object] | None,
    wanted: tuple[str, ...],
    optional: tuple[str, ...],
    positional: bool,
) -> dict[str, object]:
    """Map keys to frame columns: the user's mapping first, then name guesses (or positions)."""
    names = [str(c) for c in frame.columns]
    chosen: dict[str, object] = {}
    user = dict(columns or {})
    unknown = sorted(set(user) - set(KEYS))
    if unknown:
        raise MetaoptError(f"columns= has unknown key(s) {unknown}; the keys are {list(KEYS)}")
    for key in (*wanted, *optional):
        if key not in user:
            continue
        val = user[key]
        if isinstance(val, int | np.integer) and not isinstance(val, bool):
            if not 0 <= int(val) < frame.shape[1]:
                raise MetaoptError(f"{path}: columns[{key!r}] = {val} but the file has {frame.shape[1]} columns")
            chosen[key] = frame.columns[int(val)]
        else:
            match = [c for c in frame.columns if str(c).strip().lower() == str(val).strip().lower()]
            if not match:
                match = [c for c in frame.columns if _split_unit(str(c))[0].lower() == str(val).strip().lower()]
            if not match:
                raise MetaoptError(
                    f"{path}: columns[{key!r}] = {val!r} is not a column of the file (its columns: {names})"
                )
            chosen[key] = match[0]
    by_column: dict[str, list[str]] = {}
    for key, col in chosen.items():
        by_column.setdefault(str(col), []).append(key)
    for col, keys in by_column.items():
        if len(keys) > 1:
            raise MetaoptError(
                f"{path}: columns= maps {', '.join(keys)} to the same column {col!r}; "
                "each of t, ax, ay, az (gx, gy, gz) needs a column of its own"
            )
    if not positional:
        guessed = _resolve(names, (*wanted, *optional), path)
        by_name = {str(c): c for c in frame.columns}
        for key, name in guessed.items():
            if key not in chosen and by_name[name] not in chosen.values():
                chosen[key] = by_name[name]
    missing = [k for k in wanted if k not in chosen]
    if missing:
        raise MetaoptError(
            f"{path}: no column found for {', '.join(missing)} (columns in the file: {names}); "
            f"pass columns={{'{missing[0]}': <column name or 0-based position>, ...}}"
        )
    return chosen


def _triads(values: dict[str, FloatArray], keys: tuple[str, ...]) -> FloatArray | None:
    if not all(k in values for k in keys):
        return None
    return np.column_stack([values[k] for k in keys])


def _header_unit(chosen: Mapping[str, object], keys: tuple[str, ...]) -> str | None:
    units = {normalise_unit(_split_unit(str(chosen[k]))[1]) for k in keys if k in chosen}
    return units.pop() if len(units) == 1 else None


def _time_scale(chosen: Mapping[str, object]) -> float:
    if "t" not in chosen:
        return 1.0
    unit = _split_unit(str(chosen["t"]))[1]
    return _TIME_UNITS.get(unit.lower().replace(" ", ""), 1.0) if unit else 1.0


# -- readers -------------------------------------------------------------------------------
def _sep_of(line: str) -> str:
    for sep in ("\t", ",", ";"):
        if sep in line:
            return sep
    return r"\s+"


def _read_text(path: Path, *, skip: int, names: list[str] | None, sep: str) -> pd.DataFrame:
    import pandas as pd

    try:
        return pd.read_csv(
            path,
            sep=sep,
            header=None,
            names=names,
            skiprows=skip,
            engine="c",
            skipinitialspace=True,
            encoding_errors="replace",
            low_memory=False,
        )
    except pd.errors.EmptyDataError:
        raise MetaoptError(f"{path}: no data rows; record or export the samples again") from None
    except pd.errors.ParserError as exc:
        raise MetaoptError(f"{path}: cannot be parsed as a table ({exc}); every row needs the same columns") from None


def _header_index(lines: list[str], path: Path) -> int:
    for i, ln in enumerate(lines):
        if not ln.lstrip().startswith("//"):
            return i
    raise MetaoptError(f"{path}: only '//' header lines found, no column-name line and no data")


def _count_skipped(path: Path, header_line: str) -> int:
    """Number of physical lines up to and including the header line (blank lines count)."""
    with path.open("r", encoding="utf-8-sig", errors="replace") as fh:
        for n, line in enumerate(fh, start=1):
            if line.strip() and line.rstrip("\r\n") == header_line:
                return n
    raise MetaoptError(f"{path}: header line not found again while reading")  # pragma: no cover


def _role_keys(role: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(wanted, optional) keys of one file: the main file needs acc, the second file gyro."""
    if role == "gyro":
        return ("t", *GYRO_KEYS), ()
    return ("t", *ACC_KEYS), GYRO_KEYS


def _bare_xyz(frame: pd.DataFrame, columns: Mapping[str, object] | None, role: str) -> dict[str, object]:
    """In a file with only ``x, y, z`` columns, these are its triad (acc, or gyro for the gyro file)."""
    lower = {str(c).strip().lower(): c for c in frame.columns}
    keys = GYRO_KEYS if role == "gyro" else ACC_KEYS
    if columns or not all(a in lower for a in "xyz"):
        return dict(columns or {})
    return {**dict(zip(keys, (lower["x"], lower["y"], lower["z"]), strict=True)), **dict(columns or {})}


class _Numbers:
    """A headerless table of numbers read by numpy, with the ``columns`` (0 .. n-1) and ``shape``
    of the DataFrame the readers otherwise use; its columns are floats already."""

    def __init__(self, data: FloatArray) -> None:
        self.data = data
        self.shape = data.shape
        self.columns = list(range(data.shape[1]))


# from this size on the file is parsed by pandas' C reader, 4 times faster than np.loadtxt; below it
# pandas' import (0.2 s) costs more than it saves. Both round every number correctly: the same floats.
FAST_READER_BYTES = 8 << 20


def _read_numbers(path: Path, sep: str) -> _Numbers | None:
    """A file of plain numbers as floats (``np.loadtxt``, or for a large file pandas' C reader), or
    None when a line is anything else: pandas then reads it as a table and says what is wrong."""
    if path.stat().st_size >= FAST_READER_BYTES:
        data = _read_numbers_fast(path, sep)
        if data is not None:
            return _Numbers(data)
    try:
        data = np.loadtxt(
            path, delimiter=None if sep == r"\s+" else sep, comments=None, ndmin=2, encoding="utf-8-sig", dtype=float
        )
    except (ValueError, UnicodeDecodeError):
        return None
    return _Numbers(data) if data.size else None


def _read_numbers_fast(path: Path, sep: str) -> FloatArray | None:
    """The numbers of ``path`` (rows, columns) by pandas' C reader straight into float64 columns (no Python
    object per number), or None for anything ``np.loadtxt`` might read differently or refuse (a short row,
    an empty or non-numeric field, a quote): the caller reads those the slow way."""
    import csv

    import pandas as pd

    try:
        frame = pd.read_csv(
            path,
            sep=sep,
            header=None,
            engine="c",
            dtype=np.float64,
            quoting=csv.QUOTE_NONE,
            na_filter=False,  # "nan", "NA" or "" are then errors, read by np.loadtxt's own rules
            encoding="utf-8-sig",
        )
    except (ValueError, UnicodeDecodeError, pd.errors.EmptyDataError):  # ParserError is a ValueError
        return None
    data = frame.to_numpy(dtype=np.float64)
    if data.size == 0 or np.isnan(data).any():  # a short row is padded with NaN by pandas, refused by loadtxt
        return None
    return np.ascontiguousarray(data)


def _from_frame(
    frame: pd.DataFrame | _Numbers, path: Path, columns: Mapping[str, object] | None, role: str, positional: bool
) -> Columns:
    wanted, optional = _role_keys(role)
    if positional:
        columns = _positional_defaults(frame, path, columns, role)
    else:
        assert not isinstance(frame, _Numbers)
        columns = _bare_xyz(frame, columns, role)
    chosen = _pick(frame, path, columns, wanted, optional, positional)
    if isinstance(frame, _Numbers):
        values = {key: frame.data[:, int(str(col))] for key, col in chosen.items()}
    else:
        values = _numeric(frame, chosen, path)
    acc = _triads(values, ACC_KEYS)
    gyro = _triads(values, GYRO_KEYS)
    return Columns(
        path=path,
        t=values["t"] * _time_scale(chosen),
        acc=acc,
        gyro=gyro,
        acc_unit=_header_unit(chosen, ACC_KEYS) if not positional else None,
        gyro_unit=_header_unit(chosen, GYRO_KEYS) if not positional else None,
    )


def _positional_defaults(
    frame: pd.DataFrame | _Numbers, path: Path, columns: Mapping[str, object] | None, role: str
) -> dict[str, object]:
    if columns:
        return dict(columns)
    n = frame.shape[1]
    if role == "gyro" and n == 4:
        return {"t": 0, "gx": 1, "gy": 2, "gz": 3}
    if role == "main" and n in (4, 7):
        return dict(zip(KEYS[:n], range(n), strict=True))
    raise MetaoptError(
        f"{path}: {n} columns per row; expected 4 (t x y z) or, for one file with both triads, "
        "7 (t ax ay az gx gy gz); pass columns={'t': 0, 'ax': 1, ...} with 0-based positions"
    )


def read_txt(path: Path, columns: Mapping[str, object] | None = None, role: str = "main") -> Columns:
    """Headerless whitespace/comma-separated numbers (see the module docstring)."""
    lines = _first_lines(path, 4)
    if not lines:
        raise MetaoptError(f"{path}: the file is empty; record or export the samples again")
    sep = _sep_of(lines[0].strip())
    frame = _read_numbers(path, sep) or _read_text(path, skip=0, names=None, sep=sep)
    return _from_frame(frame, path, columns, role, positional=True)


def read_csv(path: Path, columns: Mapping[str, object] | None = None, role: str = "main") -> Columns:
    """Delimited text with one header line (optionally starting with ``#``)."""
    lines = _first_lines(path, 64)
    if not lines:
        raise MetaoptError(f"{path}: the file is empty; record or export the samples again")
    header = _csv_header(lines)
    if _is_numeric_line(header):
        raise MetaoptError(f"{path}: no header line (the first line is numbers); use format='txt' or 'auto'")
    sep = _sep_of(header.strip())
    names = [n.strip() for n in (header.strip().lstrip("#").split(sep) if sep != r"\s+" else header.split())]
    names = [n if n else f"column{i}" for i, n in enumerate(names)]
    frame = _read_text(path, skip=_count_skipped(path, header.rstrip("\r\n")), names=names, sep=sep)
    return _from_frame(frame, path, columns, role, positional=False)


def _csv_header(lines: list[str]) -> str:
    """The header line: the first line, or the last of leading ``#`` lines (comments, then a ``#`` header)."""
    i = 0
    while i + 1 < len(lines) and lines[i].lstrip().startswith("#") and lines[i + 1].lstrip().startswith("#"):
        i += 1
    if lines[i].lstrip().startswith("#") and i + 1 < len(lines) and not _is_numeric_line(lines[i + 1]):
        i += 1  # comment lines, then a plain header line
    return lines[i]


def _unwrap(counter: FloatArray, modulus: float) -> FloatArray:
    """Undo the wrap-around of an unsigned hardware counter (each backward jump adds one modulus)."""
    jumps = np.diff(counter) < -modulus / 2
    return counter + modulus * np.concatenate(([0.0], np.cumsum(jumps)))


def read_xsens(
    path: Path, columns: Mapping[str, object] | None = None, role: str = "main", rate: float | None = None
) -> Columns:
    """Xsens MT Manager text export (see the module docstring); time starts at 0."""
    lines = _first_lines(path, 200)
    i = _header_index(lines, path)
    header = lines[i]
    sep = _sep_of(header.strip())
    names = [n.strip() for n in header.strip().split(sep)] if sep != r"\s+" else header.split()
    names = [n if n else f"column{j}" for j, n in enumerate(names)]
    frame = _read_text(path, skip=_count_skipped(path, header.rstrip("\r\n")), names=names, sep=sep)
    user = dict(columns or {})
    if "t" not in user:
        header_rate = next((float(m.group(1)) for ln in lines[:i] if (m := _RATE_LINE.search(ln))), None)
        frame["__time_s__"] = _xsens_time(frame, path, rate if rate is not None else header_rate)
        user["t"] = "__time_s__"
    return _from_frame(frame, path, user, role, positional=False)


def _xsens_time(frame: pd.DataFrame, path: Path, rate: float | None) -> FloatArray:
    import pandas as pd

    if "SampleTimeFine" in frame.columns:
        stf = pd.to_numeric(frame["SampleTimeFine"], errors="coerce").to_numpy(dtype=float)
        if np.isfinite(stf).any():
            t = _unwrap(stf, 2.0**32) * _SAMPLETIMEFINE_TICK
            return t - t[np.isfinite(t)][0]
    if "PacketCounter" in frame.columns and rate is not None:
        if not rate > 0:
            raise MetaoptError(f"{path}: rate={rate} must be a positive sampling rate in Hz")
        pc = pd.to_numeric(frame["PacketCounter"], errors="coerce").to_numpy(dtype=float)
        t = _unwrap(pc, 2.0**16) / rate
        return t - t[np.isfinite(t)][0] if np.isfinite(t).any() else t
    raise MetaoptError(
        f"{path}: no usable time: SampleTimeFine is missing or empty"
        + (" and the update rate is unknown" if "PacketCounter" in frame.columns else " and there is no PacketCounter")
        + "; export SampleTimeFine from MT Manager, or pass rate=<Hz> (with PacketCounter) or columns={'t': ...}"
    )


def read_xlsx(
    path: Path, columns: Mapping[str, object] | None = None, role: str = "main", sheet: int | str = 0
) -> Columns:
    """First (or ``sheet``) worksheet of an Excel file; header row optional."""
    import pandas as pd

    try:
        frame = pd.read_excel(path, sheet_name=sheet, header=0, engine="openpyxl")
    except ImportError:
        raise MetaoptError(f"{path}: reading Excel files needs openpyxl: pip install 'metaopt[xlsx]'") from None
    except (ValueError, KeyError) as exc:
        raise MetaoptError(f"{path}: cannot read worksheet {sheet!r} ({exc})") from None
    except Exception as exc:  # openpyxl raises zipfile/XML errors on a corrupt file
        raise MetaoptError(f"{path}: not a readable Excel file ({type(exc).__name__}: {exc})") from None
    if frame.shape[1] and all(_is_numeric_line(str(c)) for c in frame.columns):  # no header row
        frame = pd.read_excel(path, sheet_name=sheet, header=None, engine="openpyxl")
        return _from_frame(frame, path, columns, role, positional=True)
    return _from_frame(frame, path, columns, role, positional=False)


def read_columns(
    path: Path,
    fmt: str = "auto",
    *,
    columns: Mapping[str, object] | None = None,
    role: str = "main",
    rate: float | None = None,
    sheet: int | str = 0,
) -> Columns:
    """Read one file in format ``fmt`` (one of :data:`FORMATS`); ``role`` is ``"main"`` or ``"gyro"``."""
    if fmt not in FORMATS:
        raise MetaoptError(f"format={fmt!r} is not known; use one of {list(FORMATS)}")
    if not path.exists():
        raise MetaoptError(f"{path}: file not found (working directory {Path.cwd()}); check the path")
    if path.is_dir():
        raise MetaoptError(f"{path}: is a directory; pass the recording file inside it")
    if fmt == "auto":
        fmt = detect_format(path)
    if fmt == "txt":
        return read_txt(path, columns, role)
    if fmt == "csv":
        return read_csv(path, columns, role)
    if fmt == "xsens":
        return read_xsens(path, columns, role, rate)
    return read_xlsx(path, columns, role, sheet)
