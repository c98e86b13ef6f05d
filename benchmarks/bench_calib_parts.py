"""Where ``calibrate()``'s CPU goes, part by part (issue 22's profile of the in-process calibration).

Each part's entry point is wrapped with a CPU timer (``time.process_time``, the outermost call
only), one ``calibrate()`` runs in this process, and a Markdown table prints the seconds per
part, the whole call and the peak memory (``ru_maxrss``). Parts nest: *problem set-up* holds
*reading the files*, *static detection* and *accelerometer fit*; *report* holds both judges.

Usage::

    python benchmarks/bench_calib_parts.py --samples 1000000 [--cache /tmp/metaopt_lean_imu]
    python benchmarks/bench_calib_parts.py --xsens        # the shared recording (imports warmed first)
"""

from __future__ import annotations

import argparse
import functools
import importlib
import resource
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _imu_common import GRAVITY, REPO, header, table, write_output

SYNTHETIC_GRAVITY = 9.80665
# (module, attribute path, label, depth in the table): the entry point of each part
PARTS = (
    ("problems.imu.fit.gyro", "ImuGyro.__init__", "problem set-up (read, detect, accelerometer fit, scale scan)", 0),
    ("problems.imu.data.formats", "read_columns", "reading the two text files", 1),
    ("problems.imu.data.dataset", "load_dataset", "reading + static detection", 1),
    ("problems.imu.fit.moments", "calibrate_accelerometer", "accelerometer fit (LM on moments)", 1),
    ("metaopt.minimize", "minimize", "gyroscope fit (LM, integrations)", 0),
    ("metaopt.record", "RunRecord.from_run", "report: verdicts and uncertainties", 0),
    ("problems.imu.judge.gyro", "uncertainty", "gyroscope uncertainty (Jacobian, transition covariance)", 1),
    ("problems.imu.judge.gyro", "verdict", "gyroscope verdict", 1),
    ("problems.imu.fit.gyro", "ImuGyro.accelerometer_report", "accelerometer verdict + uncertainty", 1),
    ("problems.imu.output.artifacts", "calibration_of", "calibration sections", 0),
    ("problems.imu.output.artifacts", "with_noise_model", "noise model (Allan deviation)", 0),
)


def _wrap(cpu: dict[str, float], module: str, attr: str, label: str) -> None:
    owner: Any = importlib.import_module(module)
    *path, name = attr.split(".")
    for p in path:
        owner = getattr(owner, p)
    f: Callable[..., Any] = getattr(owner, name)
    depth = [0]

    @functools.wraps(f)
    def timed(*a: Any, **k: Any) -> Any:
        depth[0] += 1
        c0 = time.process_time()
        try:
            return f(*a, **k)
        finally:
            depth[0] -= 1
            if depth[0] == 0:
                cpu[label] += time.process_time() - c0

    setattr(owner, name, timed)
    for m in list(sys.modules.values()):  # the modules that imported the function by name
        if not path and m is not None and getattr(m, name, None) is f:
            setattr(m, name, timed)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=1_000_000, help="cached synthetic recording's length")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/metaopt_lean_imu"))
    ap.add_argument("--xsens", action="store_true", help="the shared Xsens recording instead")
    ap.add_argument("--out", help="write the Markdown here too")
    args = ap.parse_args()
    from problems.imu.calibrate import calibrate

    cpu: dict[str, float] = defaultdict(float)
    for module, attr, label, _ in PARTS:
        _wrap(cpu, module, attr, label)
    if args.xsens:
        d = REPO.parent / "shared" / "data" / "xsens"
        acc, gyro, g = d / "xsens_acc.mat", d / "xsens_gyro.mat", GRAVITY
        calibrate(acc, gyro_data=gyro, gravity=g)  # imports once (IMU-TK's timer excludes its start too)
        cpu.clear()
        what = "the shared Xsens recording"
    else:
        acc = args.cache / f"synthetic_{args.samples}_acc.txt"
        gyro = args.cache / f"synthetic_{args.samples}_gyro.txt"
        g = SYNTHETIC_GRAVITY
        what = f"the synthetic recording {acc.name} (fresh process, imports before the timer)"
    c0 = time.process_time()
    fit = calibrate(acc, gyro_data=gyro, gravity=g)
    total = time.process_time() - c0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    rows = [
        ["&nbsp;&nbsp;" * depth + label, f"{cpu[label]:.2f}", f"{cpu[label] / total:.0%}"] for *_, label, depth in PARTS
    ]
    rows.append(["**whole `calibrate()`**", f"{total:.2f}", "100%"])
    text = "\n".join(
        [
            header(f"calibrate()'s CPU by part, {what}"),
            table(["part", "CPU s", "share"], rows),
            f"Peak memory of the process (ru_maxrss): {rss:,.0f} MB; verdicts {fit.verdicts}.\n",
        ]
    )
    print(text)
    write_output([text], args.out)


if __name__ == "__main__":
    main()
