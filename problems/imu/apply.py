"""``python -m problems.imu.apply CALIBRATION RECORDING``: calibrate a recording with a calibration file.

Usage::

    python -m problems.imu.apply calibration.yaml recording.csv [--gyro GYRO_FILE] [--format auto]
        [--out calibrated.csv] [--gravity G] [--t-init 50]

Loads the calibration (:func:`problems.imu.output.calibration.load_calibration`, or imucal's JSON by
:func:`problems.imu.ferraris.interchange.read_calibration`) and the recording
(:func:`problems.imu.data.recording.load_recording`), applies ``K (y - b)`` to each sensor the
calibration holds (seed paper, Sinha and Maurya, Eq. 1-5; a gyro with a g-sensitivity matrix
``G`` gets ``K (y - b - G a)``, ``a`` the calibrated accelerometer), and writes a CSV
``t [s], ax [m/s^2], ay, az[, gx [rad/s], gy, gz]`` atomically; the header names the units,
so the file loads back with ``load_recording``. It reports the RMS of ``||a|| - g`` over the
static samples (:func:`problems.imu.data.static.detect_static`) before (no fit: mid-range bias,
isotropic scale; raw values for SI recordings) and after, and, with both sensors, the
gravity-direction residual per transition of the calibrated gyro (Tedaldi et al. 2014).

Bad input (missing or malformed files, units that do not match the calibration, a sensor
the recording lacks): one line ``error: ...`` on stderr, exit code 2, nothing written.
"""

from __future__ import annotations

import argparse
import io
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from metaopt.errors import MetaoptError
from metaopt.result import write_atomic
from metaopt.space import FloatArray
from problems.imu.constants import STANDARD_GRAVITY
from problems.imu.data.plausibility import check_static_poses
from problems.imu.data.recording import ImuRecording, load_recording
from problems.imu.data.static import StaticIntervals, detect_static
from problems.imu.ferraris.interchange import read_calibration
from problems.imu.output.calibration import (
    Calibration,
    apply_calibration,
    nominal_accelerometer,
    norm_rms,
)

DEFAULT_T_INIT = 50.0  # s, the initial still period assumed by the static detector


@dataclass(frozen=True)
class Applied:
    """Calibrated samples and the statistics of one application.

    Attributes
    ----------
    t : (N,) array
        Sample times, s.
    acc, gyro : (N, 3) arrays or None
        Calibrated accelerometer (m/s^2) and gyroscope (rad/s), for the sensors calibrated.
    gravity : float
        G used for the statistics, m/s^2.
    static_samples, static_intervals : int
        What the static detector found (0 when it found nothing).
    acc_rms_before, acc_rms_after : float or None
        RMS of ``||a|| - G`` over the static samples, m/s^2.
    before_method : str
        How "before" was formed.
    gyro_direction_rms_deg : float or None
        RMS gravity-direction residual per transition of the calibrated gyro, degrees.
    notes : tuple of str
        What was skipped and why.
    """

    t: FloatArray
    acc: FloatArray | None
    gyro: FloatArray | None
    gravity: float
    static_samples: int
    static_intervals: int
    acc_rms_before: float | None
    acc_rms_after: float | None
    before_method: str
    gyro_direction_rms_deg: float | None
    notes: tuple[str, ...]


def _check_units(cal: Calibration, rec: ImuRecording, recording: str) -> None:
    for sec in cal.sensors:
        have = getattr(rec, "acc_units" if sec.sensor == "accelerometer" else "gyro_units")
        if have is None:
            raise MetaoptError(
                f"{recording}: the calibration has a {sec.sensor} section but the recording has no {sec.sensor} "
                "samples (pass the gyroscope file with --gyro)"
            )
        if have != sec.input_units:
            raise MetaoptError(
                f"{recording}: {sec.sensor} samples are in {have} but the calibration expects {sec.input_units}; "
                "apply a calibration made from a recording in the same units"
            )


def apply_to_recording(cal: Calibration, rec: ImuRecording, *, gravity: float, t_init: float) -> Applied:
    """Calibrate ``rec`` (a :class:`~problems.imu.data.recording.ImuRecording`) with ``cal``; compute statistics."""
    t = np.asarray(rec.t, dtype=float)
    acc_raw = np.asarray(rec.acc, dtype=float)
    gyro_raw = None if rec.gyro is None else np.asarray(rec.gyro, dtype=float)
    acc = None if cal.accelerometer is None else cal.accelerometer.apply(acc_raw)
    if cal.gyroscope is not None and cal.gyroscope.G is not None and acc is None:
        raise MetaoptError(
            f"the gyroscope model {cal.gyroscope.model} subtracts G a (g-sensitivity) but the calibration has no "
            "accelerometer section to calibrate a with"
        )
    gyro = None if cal.gyroscope is None or gyro_raw is None else cal.gyroscope.apply(gyro_raw, acc)
    notes: list[str] = []
    det = cal.accelerometer.data.get("static_detection", {}) if cal.accelerometer is not None else {}
    try:
        st: StaticIntervals | None = detect_static(
            t,
            acc_raw,
            t_init=t_init,
            k=float(det.get("k", 6.0)),
            window=int(det.get("window", 101)),
            min_length=int(det.get("min_length", 100)),
            min_intervals=1,
        )
    except MetaoptError as exc:
        st = None
        notes.append(f"no static statistics for {rec.source}: {exc}")
    before = after = direction = None
    method = ""
    if st is not None:  # a recording of the other sensor (or in mixed units) is refused here
        check_static_poses(acc_raw, st, "accelerometer", rec.source)
        if gyro_raw is not None:
            check_static_poses(gyro_raw, st, "gyroscope", rec.source)
        Y = st.samples(acc_raw)
        if rec.acc_units == "m/s^2":
            K0, b0 = np.eye(3), np.zeros(3)
            method = "before = the recorded values"
        else:
            K0, b0 = nominal_accelerometer(Y, gravity)
            method = "before = no fit: mid-range bias, isotropic scale 2 g / mean axis range"
        before = norm_rms(apply_calibration(K0, b0, Y), gravity)
        if acc is not None:
            after = norm_rms(st.samples(acc), gravity)
        if acc is not None and gyro is not None and gyro_raw is not None and len(st) >= 2:
            sd = gyro_raw[: max(int(np.searchsorted(t, t[0] + t_init)), 2)].std(axis=0)
            direction = _direction_rms(t, acc, gyro, st.trimmed_for_gyro(gyro_raw, sd, int(det.get("window", 101))))
    return Applied(
        t=t,
        acc=acc,
        gyro=gyro,
        gravity=gravity,
        static_samples=0 if st is None else int(st.lengths.sum()),
        static_intervals=0 if st is None else len(st),
        acc_rms_before=before,
        acc_rms_after=after,
        before_method=method,
        gyro_direction_rms_deg=direction,
        notes=tuple(notes),
    )


def _direction_rms(t: FloatArray, acc: FloatArray, gyro: FloatArray, st: StaticIntervals) -> float:
    """RMS angle (degrees) between integrated and measured gravity directions over the transitions."""
    from problems.imu.model.kinematics import Motions, direction_residual_degrees, gravity_residuals

    u = st.means(acc)
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    motions = Motions(t, st.starts, st.stops)
    R = motions.rotations(np.eye(3)[None], np.zeros((1, 3)), gyro)  # gyro already calibrated: K = I, b = 0
    ang = direction_residual_degrees(gravity_residuals(R, u))[0]
    return float(np.sqrt(np.mean(ang**2)))


def calibrated_csv(applied: Applied) -> str:
    """The CSV text: header with units, then one row per sample (``%.10g`` time, ``%.9g`` values)."""
    cols, fmts = [applied.t[:, None]], ["%.10g"]
    names = ["t [s]"]
    if applied.acc is not None:
        cols.append(applied.acc)
        fmts += ["%.9g"] * 3
        names += [f"a{c} [m/s^2]" for c in "xyz"]
    if applied.gyro is not None:
        cols.append(applied.gyro)
        fmts += ["%.9g"] * 3
        names += [f"g{c} [rad/s]" for c in "xyz"]
    buf = io.StringIO()
    np.savetxt(buf, np.hstack(cols), fmt=fmts, delimiter=",", header=",".join(names), comments="")
    return buf.getvalue()


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        print(
            f"error: {message} (usage: python -m problems.imu.apply CALIBRATION RECORDING [options])", file=sys.stderr
        )
        raise SystemExit(2)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m problems.imu.apply", description=__doc__.split("\n")[0])
    p.add_argument("calibration", help="calibration file (YAML or JSON) written by metaopt, or imucal's JSON")
    p.add_argument("recording", help="the recording: one file with both triads, or the accelerometer file")
    p.add_argument("--gyro", default=None, help="separate gyroscope file with the same timestamps")
    p.add_argument("--format", default="auto", help="recording format: auto, txt, csv, xsens, xlsx")
    p.add_argument("--out", default="calibrated.csv", help="output CSV (default calibrated.csv)")
    p.add_argument("--gravity", type=float, default=None, help="local gravity in m/s^2 (default: the calibration's)")
    p.add_argument(
        "--t-init", type=float, default=None, help="initial still period in s (default: the calibration's, else 50)"
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="write the output even when the calibrated residual is worse than the raw one",
    )
    return p


def _check_orientation(cal: Calibration, path: str) -> None:
    """Refuse a K that reverses orientation (det K <= 0): the residual of ||K (y - b)|| cannot tell it from
    its reflection, and every axis it writes would be sign-flipped (a mirrored sensor frame is never a calibration)."""
    for sec in cal.sensors:
        det = float(np.linalg.det(np.asarray(sec.K, dtype=float)))
        if not det > 0:
            raise MetaoptError(
                f"{path}: the {sec.sensor} K has det K = {det:.4g} < 0, a reflection: it would flip the sign "
                "of the calibrated axes without changing the residual; refit it (a K with det K > 0)"
            )


def _check_out(out: Path, inputs: Sequence[str]) -> None:
    """Refuse an ``--out`` that is one of the input files, or an existing file this command did not write
    (apply writes over only a CSV of its own, recognised by its header)."""
    for name in inputs:
        if Path(name).exists() and out.exists() and out.resolve() == Path(name).resolve():
            raise MetaoptError(f"--out {out} is one of the input files; nothing written: give another output file name")
    if out.exists():
        try:
            with out.open(encoding="utf-8", errors="replace") as fh:
                first = fh.readline()
        except OSError as exc:
            raise MetaoptError(f"cannot write {out}: {exc.strerror or exc}") from None
        if not first.startswith("t [s],"):
            raise MetaoptError(
                f"--out {out} exists and is not a calibrated CSV written by apply; nothing written: "
                "give a new file name (or remove that file)"
            )


def run(argv: Sequence[str]) -> str:
    """Do the work of the command; return the report. Raises :class:`MetaoptError` on bad input, before writing."""
    args = _parser().parse_args(list(argv))
    cal = read_calibration(args.calibration)  # the project's file, or imucal's calibration JSON
    _check_orientation(cal, str(args.calibration))
    ref = cal.accelerometer or cal.gyroscope
    assert ref is not None
    gravity = args.gravity if args.gravity is not None else ref.data.get("gravity_m_s2") or STANDARD_GRAVITY
    if not (np.isfinite(gravity) and gravity > 0):
        raise MetaoptError(f"--gravity must be a positive number of m/s^2, got {args.gravity!r}")
    t_init = args.t_init
    if t_init is None:
        t_init = float(ref.data.get("static_detection", {}).get("t_init", DEFAULT_T_INIT))
    rec = load_recording(args.recording, args.gyro, format=args.format)
    _check_units(cal, rec, str(args.recording))
    out = Path(args.out)
    if out.is_dir():
        raise MetaoptError(f"--out {out} is a directory; give a file name such as {out / 'calibrated.csv'}")
    _check_out(out, [args.calibration, args.recording, *([args.gyro] if args.gyro else [])])
    applied = apply_to_recording(cal, rec, gravity=float(gravity), t_init=float(t_init))
    worse = applied.acc_rms_after is not None and applied.acc_rms_before is not None
    if worse and applied.acc_rms_after > applied.acc_rms_before and not args.force:  # type: ignore[operator]
        raise MetaoptError(
            f"{args.recording}: the calibrated residual ({applied.acc_rms_after:.4g} m/s^2) is worse than the raw one "
            f"({applied.acc_rms_before:.4g} m/s^2): this calibration does not fit this recording (another sensor, "
            "another unit, or a failed fit); nothing written. Pass --force to write it anyway"
        )
    text = calibrated_csv(applied)
    try:
        write_atomic(out, text)
    except OSError as exc:
        raise MetaoptError(f"cannot write {out}: {exc.strerror or exc}") from None
    return report(cal, rec, applied, out, str(args.calibration))


def report(cal: Calibration, rec: ImuRecording, applied: Applied, out: Path, cal_path: str) -> str:
    """The lines printed after a successful application."""
    models = ", ".join(f"{s.sensor} {s.model}" for s in cal.sensors)
    lines = [
        f"calibration   {cal_path} ({models})",
        f"recording     {rec.source}: {rec.n_samples} samples, {rec.duration:.4g} s",
        f"static        {applied.static_intervals} intervals, {applied.static_samples} samples",
    ]
    if applied.acc_rms_before is not None and applied.acc_rms_after is not None:
        lines.append(
            f"||a|| - g     RMS over static samples: before {applied.acc_rms_before:.6g} m/s^2, after "
            f"{applied.acc_rms_after:.6g} m/s^2 (g = {applied.gravity:g}; {applied.before_method})"
        )
    if applied.gyro_direction_rms_deg is not None:
        lines.append(
            f"gyro          gravity-direction residual per transition: RMS {applied.gyro_direction_rms_deg:.4g} deg "
            f"({applied.static_intervals - 1} transitions)"
        )
    for sensor, raw in (("accelerometer", rec.acc), ("gyroscope", rec.gyro)):
        if raw is not None and getattr(cal, sensor) is None:
            lines.append(f"note          the recording's {sensor} is not in the calibration file; left out of the CSV")
    lines += [f"note          {n}" for n in applied.notes]
    for sec in cal.sensors:  # the calibration's own warnings (non-identifiable model, degenerate gyro method)
        lines += [f"warning       {sec.sensor}: {n}" for n in sec.notes if "NOT identifiable" in n or "degenerate" in n]
    lines.append(f"written       {out}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    """Console entry point: one ``error:`` line and exit code 2 on bad input."""
    try:
        print(run(sys.argv[1:] if argv is None else argv))
    except MetaoptError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
