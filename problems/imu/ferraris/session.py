"""A Ferraris session: one recording with six static faces and three turns, and where each section lies.

Ferraris, Grimaldi and Parvis (1995), as imucal (mad-lab-fau/imucal, MIT) records it: the
sensor rests on each face, ``x_p`` (+x up: the accelerometer's x reads +g), ``x_a`` (-x up),
``y_p``, ``y_a``, ``z_p``, ``z_a``, and turns once about each of its axes (``x_rot`` in the
``x_p`` pose about x, and so on) by a known angle. :func:`load_session` reads imucal's CSV
(columns ``acc_x..acc_z`` in m/s^2, ``gyr_x..gyr_z`` in deg/s, one row per sample) and either
its section list (JSON ``{name: {start, end}}``, half-open sample ranges) or, without one,
finds the sections in the data (:func:`find_sections`): the faces by the project's static
detector (windowed accelerometer variance, :mod:`problems.imu.data.static`), the turns by the
rate integrated over the motions between them. A face or turn that is not there is one line
naming it.

Units inside: accelerometer m/s^2, gyroscope rad/s (deg/s are converted on reading, as every
recording of the project is), times s.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.space import FloatArray
from problems.imu.data.recording import ImuRecording
from problems.imu.data.static import rolling_variance_norm, runs

FACES = ("x_p", "x_a", "y_p", "y_a", "z_p", "z_a")
TURNS = ("x_rot", "y_rot", "z_rot")
SECTIONS = FACES + TURNS
FACE_AXIS_SIGN = {f: ("xyz".index(f[0]), 1.0 if f[2] == "p" else -1.0) for f in FACES}
EXAMPLE_DIR = Path(__file__).parent / "data"
EXAMPLE_SESSION = EXAMPLE_DIR / "example_ferraris_session.csv.gz"
EXAMPLE_SECTIONS = EXAMPLE_DIR / "example_ferraris_session_list.json"
EXAMPLE_RATE = 102.4  # Hz, imucal's examples/basic_ferraris.py
ACC_COLUMNS = ("acc_x", "acc_y", "acc_z")
GYR_COLUMNS = ("gyr_x", "gyr_y", "gyr_z")

# find_sections: a face is a still run whose mean reads at least this share of g along one axis,
# a turn a motion whose integrated rate about one axis is at least this share of a full turn
FACE_SHARE = 0.8
TURN_SHARE = 0.75


@dataclass(frozen=True, eq=False)
class FerrarisSession:
    """The samples of a Ferraris session and its nine sections.

    Attributes
    ----------
    acc, gyr : (N, 3) arrays
        Accelerometer (m/s^2) and gyroscope (rad/s) samples, as recorded (uncalibrated).
    rate : float
        Sampling rate, Hz.
    sections : dict
        ``{name: (start, end)}`` for every name of :data:`SECTIONS`, half-open sample ranges.
    source : str
        Where the samples came from.
    found_by : str
        ``"section list <path>"`` or how :func:`find_sections` found them.
    """

    acc: FloatArray
    gyr: FloatArray
    rate: float
    sections: dict[str, tuple[int, int]]
    source: str
    found_by: str

    def __post_init__(self) -> None:
        check_sections(self.sections, self.acc.shape[0], self.source)

    def part(self, name: str, x: FloatArray) -> FloatArray:
        """The rows of ``x`` (N, ...) in section ``name``."""
        start, end = self.sections[name]
        return x[start:end]

    @property
    def n_samples(self) -> int:
        return int(self.acc.shape[0])

    @property
    def t(self) -> FloatArray:
        return np.arange(self.n_samples) / self.rate

    def recording(self) -> ImuRecording:
        """The whole session as an :class:`~problems.imu.data.recording.ImuRecording` (SI units)."""
        return ImuRecording(self.t, self.acc, self.gyr, "m/s^2", "rad/s", self.source)


def check_sections(sections: dict[str, tuple[int, int]], n: int, source: str) -> None:
    """One line naming the first section that is missing, empty or outside the ``n`` samples."""
    missing = [s for s in SECTIONS if s not in sections]
    if missing:
        kind = "face" if missing[0] in FACES else "turn"
        raise MetaoptError(
            f"{source}: the Ferraris {kind} {missing[0]} is missing (sections missing: {', '.join(missing)}); "
            f"a Ferraris session needs the six faces {', '.join(FACES)} and the turns {', '.join(TURNS)}"
        )
    for name in SECTIONS:
        start, end = sections[name]
        if not 0 <= start < end <= n:
            raise MetaoptError(
                f"{source}: section {name} = [{start}, {end}) is empty or outside the {n} samples; fix the section list"
            )


def read_section_list(path: str | Path) -> dict[str, tuple[int, int]]:
    """imucal's section list: JSON ``{name: {"start": i, "end": j}}`` (``example_ferraris_session_list.json``)."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise MetaoptError(f"{p}: section list not found; check the path") from None
    except (OSError, ValueError) as exc:
        raise MetaoptError(f"{p}: not a JSON section list ({exc})") from None
    if not isinstance(doc, dict):
        raise MetaoptError(f"{p}: a section list is a mapping {{name: {{start, end}}}}")
    out: dict[str, tuple[int, int]] = {}
    for name, span in doc.items():
        try:
            out[str(name)] = (int(span["start"]), int(span["end"]))
        except (TypeError, KeyError, ValueError):
            raise MetaoptError(f"{p}: section {name} needs integer start and end, got {span!r}") from None
    return out


def read_session_csv(path: str | Path) -> tuple[FloatArray, FloatArray]:
    """imucal's session CSV (plain or gzipped): acc in m/s^2 and gyro in rad/s (converted from deg/s)."""
    import pandas as pd

    p = Path(path)
    try:
        frame = pd.read_csv(p)
    except FileNotFoundError:
        raise MetaoptError(f"{p}: session file not found; check the path") from None
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise MetaoptError(f"{p}: cannot read the session CSV ({exc})") from None
    absent = [c for c in ACC_COLUMNS + GYR_COLUMNS if c not in frame.columns]
    if absent:
        raise MetaoptError(
            f"{p}: columns {', '.join(absent)} missing (found {', '.join(map(str, frame.columns))}); imucal's session "
            "CSV has acc_x, acc_y, acc_z in m/s^2 and gyr_x, gyr_y, gyr_z in deg/s"
        )
    try:
        acc = frame[list(ACC_COLUMNS)].to_numpy(dtype=float)
        gyr = np.radians(frame[list(GYR_COLUMNS)].to_numpy(dtype=float))
    except ValueError as exc:
        raise MetaoptError(f"{p}: the sensor columns must be numbers ({exc})") from None
    if not (np.all(np.isfinite(acc)) and np.all(np.isfinite(gyr))):
        raise MetaoptError(f"{p}: the sensor columns hold missing or non-finite values")
    return acc, gyr


def load_session(
    path: str | Path,
    sections: str | Path | dict[str, tuple[int, int]] | None = None,
    *,
    rate: float = EXAMPLE_RATE,
    turn_angle_deg: float = -360.0,
) -> FerrarisSession:
    """Read a session; ``sections``: imucal's section list (path or mapping), or None to find them in the data."""
    if not (np.isfinite(rate) and rate > 0):
        raise MetaoptError(f"rate must be a positive number of Hz, got {rate!r}")
    acc, gyr = read_session_csv(path)
    if sections is None:
        found, how = find_sections(acc, gyr, rate, turn_angle_deg=turn_angle_deg, source=str(path))
    elif isinstance(sections, dict):
        found, how = dict(sections), "sections given"
    else:
        found, how = read_section_list(sections), f"section list {sections}"
    return FerrarisSession(acc, gyr, float(rate), found, str(path), how)


def find_sections(
    acc: FloatArray,
    gyr: FloatArray,
    rate: float,
    *,
    turn_angle_deg: float = -360.0,
    window: int = 101,
    k: float = 6.0,
    min_length: int = 100,
    source: str = "session",
) -> tuple[dict[str, tuple[int, int]], str]:
    """The nine sections of a session without a list; one line naming a face or turn not found.

    Faces: the static detector's windowed variance ``s(t)`` against ``k`` times a still
    reference (a session has no initial still period, so the reference is the 10th percentile
    of ``s(t)``), of the accelerometer and of the gyroscope (a turn about the vertical leaves
    the accelerometer still); each still run whose mean reads at least 0.8 g along one axis is that face,
    the longest run of each face is kept. Turns: each motion between two still runs, widened
    by half a window on each side (the centred window lets the ends of a motion into a run),
    whose rate integrated about one axis reaches 3/4 of ``turn_angle_deg`` (same sign) is that
    axis's turn; the largest of each is kept.
    """
    still = np.ones(acc.shape[0], dtype=bool)
    for x in (acc, gyr):  # a turn about the vertical leaves the accelerometer still: the gyro must be too
        s = rolling_variance_norm(x, window)
        with np.errstate(invalid="ignore"):
            still &= s < k * float(np.nanpercentile(s, 10.0))
    starts, stops = runs(still, min_length)
    g = float(np.median(np.linalg.norm(acc[still], axis=1))) if starts.size else 9.81
    faces: dict[str, tuple[int, int]] = {}
    for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
        mean = acc[a:b].mean(axis=0)
        axis = int(np.argmax(np.abs(mean)))
        if abs(mean[axis]) >= FACE_SHARE * g:
            face = "xyz"[axis] + ("_p" if mean[axis] > 0 else "_a")
            if face not in faces or b - a > faces[face][1] - faces[face][0]:
                faces[face] = (a, b)
    turns: dict[str, tuple[int, int]] = {}
    best: dict[str, float] = {}
    half = window // 2
    full = np.radians(turn_angle_deg)
    n = acc.shape[0]
    gaps = zip([0, *stops.tolist()], [*starts.tolist(), n], strict=True)  # the motions, and the two ends
    for a, b in gaps:
        lo, hi = max(a - half, 0), min(b + half, n)
        angle = gyr[lo:hi].sum(axis=0) / rate
        axis = int(np.argmax(np.abs(angle)))
        if hi > lo and angle[axis] / full >= TURN_SHARE and abs(angle[axis]) > best.get(TURNS[axis], 0.0):
            turns[TURNS[axis]] = (lo, hi)
            best[TURNS[axis]] = abs(float(angle[axis]))
    how = f"found in the data: static detector k = {k:g} x the 10th percentile of s(t) of both triads, window {window}"
    for name in SECTIONS:
        if name not in faces and name not in turns:
            what = (
                f"face {name} (no still run reads +-0.8 g along {name[0]} with that sign)"
                if name in FACES
                else f"turn {name} (no motion turns {abs(turn_angle_deg) * TURN_SHARE:g} deg about {name[0]} in the "
                f"sense of turn_angle_deg = {turn_angle_deg:g})"
            )
            raise MetaoptError(
                f"{source}: the Ferraris {what} was not found ({how}); record it, or give imucal's section list "
                "(problem.sections=<file.json>)"
            )
    return {**faces, **turns}, how


__all__ = [
    "EXAMPLE_RATE",
    "EXAMPLE_SECTIONS",
    "EXAMPLE_SESSION",
    "FACES",
    "FACE_AXIS_SIGN",
    "SECTIONS",
    "TURNS",
    "FerrarisSession",
    "check_sections",
    "find_sections",
    "load_session",
    "read_section_list",
]
