"""A sweep's own cost per job: Hydra's basic sweeper beside metaopt's (``hydra_plugins/metaopt_sweeper``).

Runs the sweep of ``--jobs`` trivial jobs (random search, 1 evaluation of the sphere) through the
command line as a whole process,

    python -m metaopt -m problem=sphere optimizer=random_search budget=1 'seed=range(N)' progress=false
        hydra.sweep.dir=<tmp> hydra/launcher=<basic|local> [hydra/sweeper=basic]

with Hydra's basic sweeper (``hydra/sweeper=basic``: every job's config composed twice, once by
``validate_batch_is_legal`` and once by the launcher) and with metaopt's (the default: each set of
config-group choices composed once, each job's values applied to a copy), for the sequential
``basic`` launcher and the default ``local`` one (joblib/loky workers), side by side, interleaved,
``--repeats`` times. The same sweep of ``--base`` jobs is run just before each: CPU per job is the
median over the repeats of ``(CPU(N jobs) - CPU(base jobs)) / (N - base)``, the start-up, the metaopt
check, the end-of-sweep report and the start of the joblib workers left out; the whole sweep's CPU over
N is printed too. CPU is user + sys of the process and of the processes it waited for (joblib's workers, each job's
child process: in a sweep ``job_timeout=auto`` is 3600 s, so every job runs in a forked child).

Compositions: one more run of each sweep with every process counting Hydra's
``ConfigLoaderImpl.load_configuration`` calls (a ``sitecustomize`` on ``PYTHONPATH``, workers included),
by caller. Where the CPU goes: one ``cProfile`` run (CPU clock) of the parent of each sequential
sweep, the cumulative seconds of its parts (profiled, so slower than the timed runs).

    python benchmarks/bench_sweep_overhead.py [--jobs 32] [--base 2] [--repeats 3]
        [--out benchmarks/results/sweep_overhead.md]
"""

from __future__ import annotations

import argparse
import collections
import os
import pstats
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

from _imu_common import REPO, header, table, write_output

SWEEPERS = {"Hydra's basic (before)": ["hydra/sweeper=basic"], "metaopt's (after)": []}
LAUNCHERS = ("basic", "local")

# every Python process of a counted run (joblib workers too) appends the caller of each composition
_COUNTER = textwrap.dedent(
    """
    import os, sys, traceback
    _out = os.environ.get("BENCH_COMPOSITIONS")
    if _out:
        from hydra._internal import config_loader_impl as _cli

        _orig = _cli.ConfigLoaderImpl.load_configuration

        def load_configuration(self, *args, **kwargs):
            via = ""
            for frame in reversed(traceback.extract_stack()[:-1]):
                if "metaopt_sweeper" in frame.filename:
                    via = "(metaopt-sweeper-cache-miss)"
                elif "config_loader_impl.py" not in frame.filename:
                    where = f"{os.path.basename(frame.filename)}:{frame.name}{via}"
                    break
            with open(_out, "a") as fh:
                fh.write(where + "\\n")
            return _orig(self, *args, **kwargs)

        _cli.ConfigLoaderImpl.load_configuration = load_configuration
    """
)


def command(jobs: int, launcher: str, extra: list[str], sweep_dir: Path) -> list[str]:
    return [
        "-m",
        "metaopt",
        "-m",
        "problem=sphere",
        "optimizer=random_search",
        "budget=1",
        f"seed=range({jobs})",
        "progress=false",
        f"hydra.sweep.dir={sweep_dir}",
        f"hydra/launcher={launcher}",
        *extra,
    ]


def run(argv: list[str], sweep_dir: Path, jobs: int, env: dict[str, str] | None = None) -> tuple[float, float]:
    """(CPU seconds of the process and the ones it waited for, wall seconds) of one sweep."""
    shutil.rmtree(sweep_dir, ignore_errors=True)
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, *argv], capture_output=True, text=True, env=env, cwd=REPO)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"{' '.join(argv)} failed ({done.returncode}):\n{done.stderr[-3000:]}")
    results = len(list(sweep_dir.glob("*/result.json")))
    if results != jobs:
        sys.exit(f"{' '.join(argv)}: {results} results, expected {jobs}")
    return r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime, wall


def count_compositions(argv: list[str], sweep_dir: Path, jobs: int, work: Path) -> collections.Counter[str]:
    site = work / "site"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(_COUNTER)
    log = work / "compositions.txt"
    log.unlink(missing_ok=True)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")])
    env["BENCH_COMPOSITIONS"] = str(log)
    run(argv, sweep_dir, jobs, env)
    return collections.Counter(log.read_text().split())


PROFILE_PARTS = {  # (file, function) in the profile -> what it is
    "validation (validate_batch_is_legal)": ("plugins/sweeper.py", "validate_batch_is_legal"),
    "launcher: composing the jobs": ("basic_launcher.py", "launch", "load_sweep_config"),
    "Hydra's run_job (log set-up, .hydra files, callbacks, the task)": ("hydra/core/utils.py", "run_job"),
    "metaopt's task (task: check, fork, run, write)": ("metaopt/cli/task.py", "task"),
    "report at the sweep's end (callback)": ("analysis/callback.py", "on_multirun_end"),
    "metaopt's check before Hydra (check_command)": ("metaopt/cli/check.py", "check_command"),
}


def profile(argv: list[str], sweep_dir: Path, work: Path) -> dict[str, float]:
    out = work / "profile.out"
    shutil.rmtree(sweep_dir, ignore_errors=True)
    script = (  # cProfile on the CPU clock: the parent's own CPU, not its waits for the jobs' children
        "import cProfile, runpy, sys, time\n"
        f"sys.argv = ['metaopt', *{argv[2:]!r}]\n"
        "p = cProfile.Profile(time.process_time)\n"
        "p.enable()\n"
        "try:\n    runpy.run_module('metaopt', run_name='__main__', alter_sys=True)\n"
        f"finally:\n    p.disable()\n    p.dump_stats({str(out)!r})\n"
    )
    subprocess.run([sys.executable, "-c", script], capture_output=True, check=True, cwd=REPO)
    stats = pstats.Stats(str(out)).stats  # type: ignore[attr-defined]
    total = max(v[3] for v in stats.values())
    found = {"total (profiled)": total}
    for label, (file, func, *inner) in PROFILE_PARTS.items():
        if inner:  # the part of a function spent in one callee: the callee's cumulative time from that caller
            t = 0.0
            for (_f, _, name), v in stats.items():
                if name == inner[0]:
                    t += sum(c[3] for (cf, _, cn), c in v[4].items() if cf.endswith(file) and cn == func)
            found[label] = t
        else:
            found[label] = sum(v[3] for (f, _, name), v in stats.items() if f.endswith(file) and name == func)
    return found


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--jobs", type=int, default=32)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--base", type=int, default=2, help="jobs of the baseline sweep (2: both joblib workers start)")
    ap.add_argument("--out", help="write the Markdown here too")
    args = ap.parse_args()
    n, base = args.jobs, args.base

    cpu: dict[tuple[str, str, int], list[float]] = collections.defaultdict(list)
    wall: dict[tuple[str, str, int], list[float]] = collections.defaultdict(list)
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        work = Path(tmp)
        for rep in range(args.repeats):  # interleaved: each repeat runs every variant once, both sizes
            for launcher in LAUNCHERS:
                for name, extra in SWEEPERS.items():
                    for jobs in (base, n):
                        c, w = run(command(jobs, launcher, extra, work / "sweep"), work / "sweep", jobs)
                        cpu[(launcher, name, jobs)].append(c)
                        wall[(launcher, name, jobs)].append(w)
                        print(f"repeat {rep + 1}: {launcher} {name} {jobs} jobs: CPU {c:.2f} s", file=sys.stderr)
        counts = {
            (launcher, name, jobs): count_compositions(
                command(jobs, launcher, extra, work / "sweep"), work / "sweep", jobs, work
            )
            for launcher in LAUNCHERS
            for name, extra in SWEEPERS.items()
            for jobs in (base, n)
        }
        profiles = {
            name: profile(command(n, "basic", extra, work / "sweep"), work / "sweep", work)
            for name, extra in SWEEPERS.items()
        }

    med = {k: statistics.median(v) for k, v in cpu.items()}
    rows = []
    for launcher in LAUNCHERS:
        per_job = {}
        for name in SWEEPERS:  # each repeat's pair of sweeps, run one after the other, then the median
            pairs = zip(cpu[(launcher, name, n)], cpu[(launcher, name, base)], strict=True)
            per_job[name] = statistics.median((big - small) / (n - base) for big, small in pairs)
        before = per_job[next(iter(SWEEPERS))]
        for name in SWEEPERS:
            comp = counts[(launcher, name, n)]
            comp1 = counts[(launcher, name, base)]
            rows.append(
                [
                    launcher,
                    name,
                    f"{med[(launcher, name, n)]:.2f}",
                    f"{statistics.median(wall[(launcher, name, n)]):.2f}",
                    f"{med[(launcher, name, base)]:.2f}",
                    f"{1000 * per_job[name]:.0f}",
                    f"{per_job[name] / before:.2f}",
                    f"{1000 * med[(launcher, name, n)] / n:.0f}",
                    f"{(sum(comp.values()) - sum(comp1.values())) / (n - base):.2f}",
                    str(sum(comp.values())),
                ]
            )
    columns = [
        "launcher",
        "sweeper",
        f"CPU s, {n} jobs",
        f"wall s, {n} jobs",
        f"CPU s, {base} jobs",
        "CPU ms per job",
        "ratio to Hydra's",
        f"CPU ms / {n} (all in)",
        "compositions per job",
        f"compositions, {n} jobs",
    ]
    where_rows = []
    for launcher in LAUNCHERS:
        for name in SWEEPERS:
            for caller, k in sorted(counts[(launcher, name, n)].items(), key=lambda kv: -kv[1]):
                where_rows.append([launcher, name, f"`{caller}`", str(k)])
    prof_rows = [
        [label, *(f"{profiles[name][label]:.2f}" for name in SWEEPERS)]
        for label in ["total (profiled)", *PROFILE_PARTS]
    ]
    text = "\n".join(
        [
            header(f"Sweep overhead per job: Hydra's basic sweeper and metaopt's ({n} trivial jobs)"),
            f"Medians of {args.repeats} interleaved repeats. A job: `problem=sphere optimizer=random_search budget=1`, "
            "its own work a few milliseconds. CPU = user + sys of the sweep's process and of those it waited for "
            "(joblib workers, the forked child of each job). CPU per job = median over the repeats of (CPU of the "
            f"{n}-job sweep - CPU of the {base}-job sweep run just before it) / {n - base}: start-up, metaopt's check, "
            "the report and "
            f"the start of the joblib workers (two on two cores; {base} jobs start them) left out; "
            f"`/ {n} (all in)` divides the whole sweep's CPU by {n}. Compositions: calls of Hydra's "
            "`ConfigLoaderImpl.load_configuration` in every process of one more run.\n",
            table(columns, rows),
            f"Where the compositions of the {n}-job sweeps happen (calls, by the caller; `execute_job` is joblib's "
            "worker, "
            "`validate_batch_is_legal` the sweeper's check, `launch` the basic launcher, `compose` metaopt's check, "
            "`compose_config` Hydra's composition of the sweep's own config; `(metaopt-sweeper-cache-miss)`: "
            "metaopt's sweeper composing a set of config-group choices it had not composed in that process):\n",
            table(["launcher", "sweeper", "caller", "compositions"], where_rows, align="lllr"),
            f"Where the CPU of the parent goes, one cProfile run (on the CPU clock) of each sequential "
            f"(`hydra/launcher=basic`) {n}-job sweep, cumulative CPU seconds of the parent alone (profiled: slower "
            "than above; the forked child of each job is not in it; parts overlap: the task runs inside run_job):\n",
            table(["part", *SWEEPERS], prof_rows),
        ]
    )
    print(text)
    write_output([text], args.out)


if __name__ == "__main__":
    main()
