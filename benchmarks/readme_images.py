"""The README's IMU pictures, from the README's main command.

    python benchmarks/readme_images.py            # writes docs/images/imu_residuals.png and docs/images/imu_allan.png

Runs ``python -m metaopt problem=imu_accel optimizer=hod`` (the README's main command, on its built-in
synthetic recording) in a temporary directory, copies the ``allan.png`` it wrote, and draws the residual
``||a|| - g`` of every static pose before calibration (nominal scale, mid-range bias: what the verdict calls
"no calibration"), with HOD's own result and after the LM polish, from the ``result.json`` and
``calibration.yaml`` the run wrote.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

import metaopt  # noqa: E402
from problems.imu.model.triad import nominal_accelerometer  # noqa: E402
from problems.imu.output.calibration import load_calibration  # noqa: E402

COMMAND = [sys.executable, "-m", "metaopt", "problem=imu_accel", "optimizer=hod"]


def pose_residuals(acc: np.ndarray, starts: np.ndarray, stops: np.ndarray, K: np.ndarray, b: np.ndarray, g: float):
    """(poses,) RMS of ||K (y - b)|| - g over each static interval."""
    out = []
    for i, j in zip(starts, stops, strict=True):
        a = (acc[i:j] - b) @ K.T
        out.append(float(np.sqrt(np.mean((np.linalg.norm(a, axis=1) - g) ** 2))))
    return np.array(out)


def main() -> None:
    images = REPO / "docs" / "images"
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        subprocess.run([*COMMAND, f"hydra.run.dir={run}"], check=True, cwd=tmp, stdout=subprocess.DEVNULL)
        shutil.copyfile(run / "allan.png", images / "imu_allan.png")
        cal = load_calibration(run / "calibration.yaml").accelerometer
        hod_alone = json.loads((run / "result.json").read_text())["before_polish"]["x"]

    problem = metaopt.get_problem("imu_accel")  # the same default recording the command used
    data = problem.dataset
    acc, g = data.recording.acc, data.gravity
    starts, stops = data.static.starts, data.static.stops
    static = np.concatenate([acc[i:j] for i, j in zip(starts, stops, strict=True)])
    Kn, bn = nominal_accelerometer(static, g)
    K_hod, b_hod = (m[0] for m in problem.triad_model.Kb(np.asarray(hod_alone, dtype=float)[None]))
    rows = {
        "no calibration (nominal scale)": pose_residuals(acc, starts, stops, Kn, bn, g),
        "hod alone (the paper's HOD)": pose_residuals(acc, starts, stops, K_hod, b_hod, g),
        "after the LM polish": pose_residuals(acc, starts, stops, np.asarray(cal.K), np.asarray(cal.b), g),
    }
    fig, ax = plt.subplots(figsize=(8, 4.0), layout="constrained")
    poses = np.arange(len(starts))
    for (label, r), marker in zip(rows.items(), "os^", strict=True):
        ax.semilogy(poses, r, marker=marker, linestyle="-", linewidth=0.8, label=label)
    ax.axhline(cal.verdict.predicted_floor, color="0.3", linestyle="--", linewidth=1, label="predicted noise floor")
    ax.set_xlabel("static pose")
    ax.set_ylabel(r"RMS of $\|a\| - g$ (m/s$^2$)")
    ax.set_title("python -m metaopt problem=imu_accel optimizer=hod: residual per pose")
    fig.legend(fontsize=8, loc="outside lower center", ncols=4)
    fig.savefig(images / "imu_residuals.png", dpi=110)
    for label, r in rows.items():
        print(f"{label:32s} median per-pose RMS {np.median(r):.4g} m/s^2")
    print(f"wrote {images / 'imu_residuals.png'} and {images / 'imu_allan.png'}")


if __name__ == "__main__":
    main()
