"""The README's promises that are code: its Python calibration block runs as written."""

import re

from conftest import REPO

MARKER = "<!-- this block runs as written in tests/test_readme.py -->"


def test_the_python_calibration_block_runs_as_written(tmp_path, monkeypatch, capsys):
    text = (REPO / "README.md").read_text()
    after = text.split(MARKER, 1)[1]
    block = re.search(r"```python\n(.*?)```", after, re.S)
    assert block, "the README lost its Python calibration block"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(block.group(1), "README.md", "exec"), namespace)
    out = capsys.readouterr().out
    assert "{'accelerometer': 'at the noise floor', 'gyroscope': 'at the noise floor'}" in out
    assert len(list((tmp_path / "calibrations").glob("imu-17_*.yaml"))) == 1
    calibrated = namespace["calibrated"]
    assert set(calibrated) == {"acc", "gyro"} and calibrated["acc"].shape[1] == 3
