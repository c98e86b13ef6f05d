"""The README's promises that are code: its opening is the main command's output, its Python block runs as written."""

import re

import pytest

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


def _opening_block() -> str:
    text = (REPO / "README.md").read_text()
    block = re.search(r"```text\n(.*?)```", text, re.S)
    assert block and text.index(block.group(0)) < text.index("---"), (
        "the README must open with the main command's output"
    )
    return block.group(1)


def test_the_readme_opens_with_a_calibration_at_the_floor_and_hods_own_result_beside_it():
    lines = [line for line in _opening_block().splitlines() if line.startswith("verdict")]
    assert len(lines) == 2, lines
    assert lines[0].startswith("verdict    hod alone: WORSE THAN NO CALIBRATION")
    assert lines[1].startswith("verdict    after the LM polish: AT THE NOISE FLOOR")
    head = (REPO / "README.md").read_text().split("---", 1)[0]
    assert "polish=null" in head and "benchmarks/results/imu_coverage.md" in head
    # the medians quoted are the benchmark's
    bench = (REPO / "benchmarks" / "results" / "imu_coverage.md").read_text()
    median = re.search(r"HOD alone ratio (\d+\.\d) \((\d+\.\d)-(\d+\.\d)\); after the polish (\d\.\d{3})", bench)
    assert median, "benchmarks/results/imu_coverage.md lost its median line"
    assert f"ratio {median.group(1)}" in head and f"{median.group(2)}-{median.group(3)}" in head
    assert median.group(4) in head


@pytest.mark.slow
def test_the_readme_opening_is_what_the_main_command_prints(main_command_run):
    _, p = main_command_run  # problem=imu_accel optimizer=hod, run once for the tests that read it
    assert p.returncode == 0, p.stderr
    printed = [line for line in p.stdout.splitlines() if line.startswith("verdict")]
    promised = [line for line in _opening_block().splitlines() if line.startswith("verdict")]
    assert [line.split(":")[:2] for line in printed] == [line.split(":")[:2] for line in promised]
    # the final residual is LM's, the same on every machine to the digits shown
    final = re.search(r"residual (\S+) m/s\^2", printed[1])
    assert final and final.group(1) in promised[1], (printed[1], promised[1])
