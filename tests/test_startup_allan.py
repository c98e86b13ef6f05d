"""Issue 22, the complete calibration's start and end: ``allan.png`` drawn with matplotlib imported without its
docstring tables is the same PNG, byte for byte, as with matplotlib imported as usual."""

import os
import subprocess
import sys

from conftest import REPO

DRAW = """
import sys
import numpy as np
{first}
from problems.imu.data.recording import ImuRecording
from problems.imu.model.noise import noise_model
from problems.imu.output.allan_plot import save_allan_plot

rate, n = 100.0, 6000
rng = np.random.default_rng(2)
acc = np.array([0.1, 0.2, 9.8]) + rng.normal(0, 0.008, (n, 3))
gyro = rng.normal(0, 0.002, (n, 3))
rec = ImuRecording(t=np.arange(n) / rate, acc=acc, gyro=gyro, acc_units="m/s^2", gyro_units="rad/s", source="w")
save_allan_plot(noise_model(rec, None), sys.argv[1])
import matplotlib.artist
print(matplotlib.artist.kwdoc.__name__, bool(matplotlib.lines.Line2D.set.__doc__))
"""


def _draw(first: str, out) -> str:
    env = dict(os.environ, PYTHONPATH=str(REPO), MPLBACKEND="Agg")
    done = subprocess.run(
        [sys.executable, "-c", DRAW.format(first=first), str(out)],
        capture_output=True,
        text=True,
        env=env,
        cwd=REPO,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout.split()


def test_the_allan_plot_is_the_same_png_whether_matplotlib_was_imported_before_or_not(tmp_path):
    lean, usual = tmp_path / "lean.png", tmp_path / "usual.png"
    assert _draw("", lean) == ["kwdoc", "True"]  # matplotlib's own kwdoc back in place after the import
    assert _draw("import matplotlib.figure, matplotlib.lines", usual) == ["kwdoc", "True"]
    data = lean.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 10_000
    assert data == usual.read_bytes()
