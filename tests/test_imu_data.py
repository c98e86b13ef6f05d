"""Loading and validating IMU recordings: every format, unit inference, and every refusal.

Fixture files are written into ``tmp_path`` from a small synthetic recording, so each test
knows the exact values the loader must return.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import xsens_dir
from metaopt.errors import MetaoptError
from problems.imu.constants import STANDARD_GRAVITY
from problems.imu.data.formats import detect_format, guess_role
from problems.imu.data.recording import ImuRecording, load_recording, saturated_axes
from problems.imu.data.synthetic import make_synthetic


@pytest.fixture(scope="module")
def synth():
    rec, truth = make_synthetic(3, n_poses=4, t_init=5.0, truth=None)
    return rec, truth


def write_txt(path: Path, t, x) -> Path:
    np.savetxt(path, np.column_stack((t, x)), fmt="%.7e", delimiter="   ")
    return path


# -- formats ------------------------------------------------------------------------------
def test_txt_two_files_round_trip(tmp_path, synth):
    rec, _ = synth
    a = write_txt(tmp_path / "acc.mat", rec.t, rec.acc)
    g = write_txt(tmp_path / "gyro.mat", rec.t, rec.gyro)
    out = load_recording(a, g)
    assert out.acc_units == "counts" and out.gyro_units == "counts"
    np.testing.assert_allclose(out.t, rec.t, rtol=1e-7, atol=1e-9)
    np.testing.assert_array_equal(out.acc, rec.acc)
    np.testing.assert_array_equal(out.gyro, rec.gyro)
    assert str(a) in out.source and str(g) in out.source
    assert detect_format(a) == "txt"


def test_txt_one_file_with_both_triads(tmp_path, synth):
    rec, _ = synth
    p = tmp_path / "both.txt"
    np.savetxt(p, np.column_stack((rec.t, rec.acc, rec.gyro)), fmt="%.7e")
    out = load_recording(p)
    np.testing.assert_array_equal(out.gyro, rec.gyro)
    acc_only = load_recording(write_txt(tmp_path / "acc.txt", rec.t, rec.acc))
    assert acc_only.gyro is None and acc_only.gyro_units is None


def test_csv_default_guesses_and_header_units(tmp_path, synth):
    rec, truth = synth
    acc_si, gyro_si = truth.calibrate_acc(rec.acc), truth.calibrate_gyro(rec.gyro)
    frame = pd.DataFrame(
        {
            "time (ms)": rec.t * 1e3,
            "Accel X [g]": acc_si[:, 0] / STANDARD_GRAVITY,  # g is the unit, not the local gravity
            "Accel Y [g]": acc_si[:, 1] / STANDARD_GRAVITY,  # g is the unit, not the local gravity
            "Accel Z [g]": acc_si[:, 2] / STANDARD_GRAVITY,  # g is the unit, not the local gravity
            "gyro_x (deg/s)": np.degrees(gyro_si[:, 0]),
            "gyro_y (deg/s)": np.degrees(gyro_si[:, 1]),
            "gyro_z (deg/s)": np.degrees(gyro_si[:, 2]),
            "temperature": 25.0,
        }
    )
    p = tmp_path / "imu.csv"
    frame.to_csv(p, index=False)
    out = load_recording(p, gravity=truth.gravity)
    assert (out.acc_units, out.gyro_units) == ("m/s^2", "rad/s")
    np.testing.assert_allclose(out.t, rec.t, atol=1e-9)
    np.testing.assert_allclose(out.acc, acc_si, rtol=1e-9)
    np.testing.assert_allclose(out.gyro, gyro_si, rtol=1e-9, atol=1e-12)


def test_csv_explicit_mapping_semicolons_and_euroc_header(tmp_path, synth):
    rec, truth = synth
    p = tmp_path / "custom.csv"
    frame = pd.DataFrame({"stamp": rec.t, "u": rec.acc[:, 0], "v": rec.acc[:, 1], "w": rec.acc[:, 2]})
    frame.to_csv(p, index=False, sep=";")
    with pytest.raises(MetaoptError, match=r"no column found for t, ax, ay, az.*stamp"):
        load_recording(p)
    out = load_recording(p, columns={"t": "stamp", "ax": "u", "ay": "v", "az": "w"})
    np.testing.assert_array_equal(out.acc, rec.acc)

    # EuRoC: '#' before the header, time in ns, gyro before acc, units in brackets
    acc_si, gyro_si = truth.calibrate_acc(rec.acc), truth.calibrate_gyro(rec.gyro)
    e = tmp_path / "euroc.csv"
    cols = ["w_RS_S_x [rad s^-1]", "w_RS_S_y [rad s^-1]", "w_RS_S_z [rad s^-1]"]
    cols += ["a_RS_S_x [m s^-2]", "a_RS_S_y [m s^-2]", "a_RS_S_z [m s^-2]"]
    body = np.column_stack(((rec.t * 1e9 + 1.4e18).astype(np.int64), gyro_si, acc_si))
    with e.open("w") as fh:
        fh.write("#timestamp [ns]," + ",".join(cols) + "\n")
        for row in body:
            fh.write(f"{int(row[0])}," + ",".join(f"{v:.9g}" for v in row[1:]) + "\n")
    out = load_recording(e)
    assert (out.acc_units, out.gyro_units) == ("m/s^2", "rad/s")
    np.testing.assert_allclose(np.diff(out.t), np.diff(rec.t), atol=1e-6)
    np.testing.assert_allclose(out.gyro, gyro_si, rtol=1e-8, atol=1e-12)


def test_csv_two_files_with_bare_xyz(tmp_path, synth):
    rec, _ = synth
    a, g = tmp_path / "acc.csv", tmp_path / "gyro.csv"
    pd.DataFrame({"time": rec.t, "x": rec.acc[:, 0], "y": rec.acc[:, 1], "z": rec.acc[:, 2]}).to_csv(a, index=False)
    pd.DataFrame({"time": rec.t, "x": rec.gyro[:, 0], "y": rec.gyro[:, 1], "z": rec.gyro[:, 2]}).to_csv(g, index=False)
    out = load_recording(a, g)
    np.testing.assert_array_equal(out.acc, rec.acc)
    np.testing.assert_array_equal(out.gyro, rec.gyro)
    with pytest.raises(MetaoptError, match=r"both\.txt already holds gyroscope columns"):
        load_recording(write_txt(tmp_path / "both.txt", rec.t, np.column_stack((rec.acc, rec.gyro))), g)
    headerless = write_txt(tmp_path / "plain.csv", rec.t, rec.acc)
    assert load_recording(headerless).n_samples == rec.n_samples  # auto: content wins over the extension
    with pytest.raises(MetaoptError, match=r"plain\.csv: no header line.*format='txt'"):
        load_recording(headerless, format="csv")


def xsens_text(rec, truth, *, sep="\t", stf0=2**32 - 30_000, with_stf=True, rate_line=True) -> str:
    acc_si, gyro_si = truth.calibrate_acc(rec.acc), truth.calibrate_gyro(rec.gyro)
    n = rec.n_samples
    stf = (stf0 + np.round(rec.t * 1e4)).astype(np.int64) % 2**32  # wraps after 3 s
    pc = (65_000 + np.arange(n)) % 2**16
    head = ["// General information:", "//  MT Manager version: 2022.2.0", "// Device information:"]
    head += ["//  ProductCode: MTi-G-700"] + (["// Update Rate: 100.0Hz"] if rate_line else [])
    names = ["PacketCounter", "SampleTimeFine", "Acc_X", "Acc_Y", "Acc_Z", "Gyr_X", "Gyr_Y", "Gyr_Z", "FreeAcc_X"]
    lines = [*head, sep.join(names)]
    for i in range(n):
        vals = [str(pc[i]), str(stf[i]) if with_stf else "NaN"]
        vals += [f"{v:.6f}" for v in (*acc_si[i], *gyro_si[i], 0.0)]
        lines.append(sep.join(vals))
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("sep", ["\t", ","])
def test_xsens_export_sample_time_fine_unwrapped(tmp_path, synth, sep):
    rec, truth = synth
    p = tmp_path / "MT_01.txt"
    p.write_text(xsens_text(rec, truth, sep=sep))
    assert detect_format(p) == "xsens"
    out = load_recording(p)
    assert (out.acc_units, out.gyro_units) == ("m/s^2", "rad/s")
    np.testing.assert_allclose(out.t, rec.t - rec.t[0], atol=1e-4)  # across the 2^32 wrap
    np.testing.assert_allclose(out.acc, truth.calibrate_acc(rec.acc), atol=1e-6)


def test_xsens_packet_counter_fallback(tmp_path, synth):
    rec, truth = synth
    p = tmp_path / "MT_02.txt"
    p.write_text(xsens_text(rec, truth, with_stf=False))
    out = load_recording(p)  # rate from "// Update Rate: 100.0Hz", PacketCounter wraps at 65536
    np.testing.assert_allclose(out.t, np.arange(rec.n_samples) / 100.0, atol=1e-12)
    q = tmp_path / "MT_03.txt"
    q.write_text(xsens_text(rec, truth, with_stf=False, rate_line=False))
    with pytest.raises(MetaoptError, match=r"MT_03.*no usable time.*rate="):
        load_recording(q)
    assert load_recording(q, rate=50.0).duration == pytest.approx((rec.n_samples - 1) / 50.0)


def test_xlsx_with_and_without_header(tmp_path, synth):
    rec = synth[0].slice(0, 600)  # openpyxl is slow; 600 rows are enough
    frame = pd.DataFrame(np.column_stack((rec.t, rec.acc, rec.gyro)), columns=["t", "ax", "ay", "az", "gx", "gy", "gz"])
    p = tmp_path / "paper.xlsx"
    frame.to_excel(p, index=False)
    assert detect_format(p) == "xlsx"
    out = load_recording(p)
    np.testing.assert_array_equal(out.acc, rec.acc)
    np.testing.assert_array_equal(out.gyro, rec.gyro)
    q = tmp_path / "noheader.xlsx"
    frame.to_excel(q, index=False, header=False)
    np.testing.assert_array_equal(load_recording(q).gyro, rec.gyro)


def test_guess_role():
    assert guess_role("Acc_X") == ("ax", 0)
    assert guess_role("gyro z [rad/s]")[0] == "gz"
    assert guess_role("w_RS_S_y [rad s^-1]")[0] == "gy"
    assert guess_role("timestamp")[0] == "t"
    assert guess_role("FreeAcc_X") is None and guess_role("Mag_X") is None and guess_role("Roll") is None


# -- units ----------------------------------------------------------------------------------
def test_unit_inference_and_mismatch(synth):
    rec, truth = synth
    si = ImuRecording.from_arrays(rec.t, truth.calibrate_acc(rec.acc), truth.calibrate_gyro(rec.gyro))
    assert (si.acc_units, si.gyro_units) == ("m/s^2", "rad/s")
    with pytest.raises(MetaoptError, match=r"acc_units='m/s\^2' but the median norm .* is 5\d{4}.*raw counts"):
        ImuRecording.from_arrays(rec.t, rec.acc, acc_units="m/s^2")
    with pytest.raises(MetaoptError, match=r"acc_units='counts'.*looks like m/s\^2"):
        ImuRecording.from_arrays(rec.t, truth.calibrate_acc(rec.acc), acc_units="counts")
    with pytest.raises(MetaoptError, match=r"units of g; pass acc_units='g'"):
        ImuRecording.from_arrays(rec.t, truth.calibrate_acc(rec.acc) / 9.81)
    deg = np.degrees(truth.calibrate_gyro(rec.gyro)) * 10  # about 640 deg/s at the peak
    with pytest.raises(MetaoptError, match=r"above 35 rad/s.*gyro_units='deg/s'"):
        ImuRecording.from_arrays(rec.t, rec.acc, deg)
    conv = ImuRecording.from_arrays(rec.t, rec.acc, deg, gyro_units="deg/s")
    np.testing.assert_allclose(conv.gyro, np.radians(deg))


# -- refusals ------------------------------------------------------------------------------
def test_missing_file_and_binary_file(tmp_path):
    with pytest.raises(MetaoptError, match=r"nope\.txt: file not found"):
        load_recording(tmp_path / "nope.txt")
    b = tmp_path / "real.mat"
    b.write_bytes(b"MATLAB 5.0 MAT-file, Platform: GLNXA64" + bytes(200))
    with pytest.raises(MetaoptError, match=r"real\.mat: binary file"):
        load_recording(b)


def test_non_numeric_and_nan_rows_name_the_row(tmp_path, synth):
    rec, _ = synth
    frame = pd.DataFrame(np.column_stack((rec.t, rec.acc)), columns=["t", "ax", "ay", "az"])
    bad = frame.astype(object)
    bad.loc[6, "ay"] = "1.2.3"
    p = tmp_path / "bad.csv"
    bad.to_csv(p, index=False)
    with pytest.raises(
        MetaoptError, match=r"bad\.csv: column 'ay' \(ay\) has 1 non-numeric value.*data row 7: '1\.2\.3'"
    ):
        load_recording(p)
    holes = frame.copy()
    holes.loc[[41, 99, 100], "az"] = np.nan
    q = tmp_path / "holes.csv"
    holes.to_csv(q, index=False)
    with pytest.raises(MetaoptError, match=r"holes\.csv: 3 row\(s\) contain NaN.*first at data row 42"):
        load_recording(q)


def test_non_increasing_and_mismatched_timestamps(tmp_path, synth):
    rec, _ = synth
    t = rec.t.copy()
    t[250] = t[249]
    with pytest.raises(MetaoptError, match=r"acc\.txt: timestamps are not strictly increasing at data row 251"):
        load_recording(write_txt(tmp_path / "acc.txt", t, rec.acc))
    a = write_txt(tmp_path / "a.txt", rec.t, rec.acc)
    short = write_txt(tmp_path / "g_short.txt", rec.t[:-5], rec.gyro[:-5])
    with pytest.raises(
        MetaoptError, match=rf"a\.txt has {rec.n_samples} rows but .*g_short\.txt has {rec.n_samples - 5}"
    ):
        load_recording(a, short)
    shifted = rec.t.copy()
    shifted[1000:] += 0.003
    g = write_txt(tmp_path / "g_shift.txt", shifted, rec.gyro)
    with pytest.raises(MetaoptError, match=r"timestamps differ from data row 1001"):
        load_recording(a, g)


def test_constant_saturated_and_too_short(synth):
    rec, _ = synth
    acc = rec.acc.copy()
    acc[:, 1] = 33000.0
    with pytest.raises(MetaoptError, match=r"accelerometer axis y is constant"):
        ImuRecording.from_arrays(rec.t, acc)
    gyro = rec.gyro.copy()
    top = np.quantile(gyro[:, 2], 0.97)
    gyro[:, 2] = np.minimum(gyro[:, 2], top)  # clipped at the top of its range
    with pytest.raises(MetaoptError, match=r"gyroscope looks saturated \(axis z: \d+ samples"):
        ImuRecording.from_arrays(rec.t, rec.acc, gyro)
    ImuRecording.from_arrays(rec.t, rec.acc, gyro, check_saturation=False)  # the escape hatch works
    rail = rec.acc.copy()
    rail[100:104, 0] = 0.0
    with pytest.raises(MetaoptError, match=r"axis x: 4 samples .* at 0"):
        ImuRecording.from_arrays(rec.t, rail)
    with pytest.raises(MetaoptError, match=r"only 150 samples; at least 200"):
        ImuRecording.from_arrays(rec.t[:150], rec.acc[:150])


def test_saturation_check_passes_clean_data(synth):
    rec, _ = synth
    assert saturated_axes(rec.acc, counts=True) == []
    assert saturated_axes(rec.gyro, counts=True) == []


def test_loading_writes_nothing(tmp_path, synth):
    rec, _ = synth
    a = write_txt(tmp_path / "acc.mat", rec.t, rec.acc)
    before = {p: p.stat().st_mtime_ns for p in tmp_path.iterdir()}
    cwd_before = set(Path.cwd().iterdir())
    load_recording(a)
    assert {p: p.stat().st_mtime_ns for p in tmp_path.iterdir()} == before
    assert set(Path.cwd().iterdir()) == cwd_before


def test_recording_helpers(synth):
    rec, _ = synth
    part = rec.slice(100, 400)
    assert part.n_samples == 300 and part.t[0] == rec.t[100] and len(part) == 300
    win = rec.between(1.0, 2.0)
    assert win.t[0] >= 1.0 and win.t[-1] < 2.0 and win.n_samples == 100
    assert rec.rate == pytest.approx(100.0) and rec.dt == pytest.approx(0.01)
    with pytest.raises(MetaoptError, match="gyro has shape"):
        ImuRecording(rec.t, rec.acc, rec.gyro[:-1], "counts", "counts", "x")


# -- the shared recording --------------------------------------------------------------------
def test_shared_recording_loads_fast():
    d = xsens_dir()
    if not (d / "xsens_acc.mat").exists():
        pytest.skip(f"shared Xsens recording not found in {d} (set METAOPT_XSENS_DIR)")
    t0 = time.perf_counter()
    rec = load_recording(d / "xsens_acc.mat", d / "xsens_gyro.mat")
    elapsed = time.perf_counter() - t0
    assert rec.n_samples == 51_175 and (rec.acc_units, rec.gyro_units) == ("counts", "counts")
    assert rec.duration == pytest.approx(511.7, abs=0.1)
    assert np.all((rec.acc > 20_000) & (rec.acc < 45_000))  # raw 16-bit counts centred near 32768
    assert elapsed < 2.0, f"loading took {elapsed:.2f} s"


def test_plain_number_files_are_read_without_pandas_and_match_its_values(synth, tmp_path):
    """A headerless file of numbers is read by numpy (pandas is not imported: 0.2 s of a run's
    start-up); the values are pandas' to the bit, and a file with a bad cell still gets pandas'
    message naming the row."""
    import subprocess
    import sys

    from problems.imu.data import formats

    rec, _ = synth
    good = write_txt(tmp_path / "acc.txt", rec.t, rec.acc)
    fast = formats.read_txt(good)
    slow = formats._from_frame(
        formats._read_text(good, skip=0, names=None, sep=r"\s+"), good, None, "main", positional=True
    )
    assert np.array_equal(fast.acc, slow.acc) and np.array_equal(fast.t, slow.t)
    probe = (
        "import sys; from pathlib import Path; from problems.imu.data.formats import read_txt; "
        f"read_txt(Path({str(good)!r})); print('pandas' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
    lines = good.read_text().splitlines()
    lines[3] = lines[3].replace(lines[3].split()[2], "oops", 1)
    bad = tmp_path / "bad.txt"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(MetaoptError, match=r"non-numeric value.*data row 4"):
        formats.read_txt(bad)
