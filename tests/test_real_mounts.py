"""Issue 18 on real file systems: a read-only mount and a full disk, as tmpfs mounts (no simulated errno).

tests/test_faults.py injects ENOSPC/EACCES at every write point; these tests check that the kernel's own
errors on a real mount give the same one line and exit code 5, with nothing left behind. Mounting needs
root (CI runs as root); elsewhere they skip, and the injected faults still cover the code.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import run_cli

RUN = ("problem=sphere", "optimizer=random_search", "budget=50", "progress=false")
SWEEP = ("-m", "problem=sphere", "optimizer=random_search", "budget=50", "seed=0,1", "progress=false")


def _mount(where: Path, options: str) -> None:
    where.mkdir(parents=True, exist_ok=True)
    if sys.platform != "linux" or os.geteuid() != 0:
        pytest.skip("a real tmpfs mount needs root on Linux (CI runs as root); tests/test_faults.py covers the rest")
    p = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], capture_output=True, text=True)
    if p.returncode != 0:
        pytest.skip(f"mount -t tmpfs refused here: {p.stderr.strip()}")


@pytest.fixture
def mounted(tmp_path):
    points: list[Path] = []

    def mount(name: str, options: str) -> Path:
        where = tmp_path / name
        _mount(where, options)
        points.append(where)
        return where

    yield mount
    for where in points:
        subprocess.run(["umount", "-l", str(where)], check=False)


def _one_line_exit_5(p: subprocess.CompletedProcess, *words: str) -> None:
    assert p.returncode == 5, (p.returncode, p.stdout[-2000:], p.stderr[-2000:])
    assert "Traceback" not in p.stderr + p.stdout, p.stderr
    errors = [line for line in p.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, p.stderr
    for word in words:
        assert word in errors[0], errors[0]


def test_a_run_into_a_read_only_mount_is_one_line_exit_5(tmp_path, mounted):
    ro = mounted("ro", "ro,size=1m")
    p = run_cli(*RUN, f"hydra.run.dir={ro / 'run'}", cwd=tmp_path)
    _one_line_exit_5(p, "not writable")
    assert list(ro.iterdir()) == []


def test_a_sweep_into_a_read_only_mount_is_one_line_exit_5_before_any_job(tmp_path, mounted):
    ro = mounted("ro", "ro,size=1m")
    p = run_cli(*SWEEP, f"hydra.sweep.dir={ro / 'sweep'}", cwd=tmp_path)
    _one_line_exit_5(p, "not writable")
    assert list(ro.iterdir()) == []


def test_a_run_onto_a_full_disk_is_refused_before_anything_is_written(tmp_path, mounted):
    disk = mounted("full", "size=2m")
    filler = disk / "filler.bin"
    with open(filler, "wb") as f:  # leave less than the 1 MiB a run asks for
        f.write(b"\0" * (int(1.5 * (1 << 20))))
    p = run_cli(*RUN, f"hydra.run.dir={disk / 'run'}", cwd=tmp_path)
    _one_line_exit_5(p, "full")
    assert sorted(x.name for x in disk.iterdir()) == ["filler.bin"]
    assert filler.stat().st_size == int(1.5 * (1 << 20))  # the user's file is untouched


def test_a_read_only_mount_under_a_writable_run_directory_is_refused(tmp_path, mounted):
    """``hydra.run.dir`` itself read-only (not only its parent): the run cannot create its files there."""
    ro = mounted("ro_run", "ro,size=1m")
    p = run_cli(*RUN, f"hydra.run.dir={ro}", cwd=tmp_path)
    _one_line_exit_5(p, "not writable")
