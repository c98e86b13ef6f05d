"""The faster report says the same: its tables and text equal the report built before the speed work, and
a build is never silent for more than 5 s (progress k/N on the figures, a heartbeat in between)."""

from __future__ import annotations

import itertools
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from matplotlib.ticker import LogFormatterSciNotation

from metaopt.analysis import plots
from metaopt.analysis.build import build_report
from metaopt.analysis.heartbeat import Heartbeat
from metaopt.progress import Progress

REPO = Path(__file__).resolve().parents[1]
GOLDEN = REPO / "tests" / "data" / "report_golden"
"""A fixed 19-job sweep (its result.json files committed) and its report's tables as built before the change."""


def _without_figures(md: str) -> list[str]:
    """The report's text minus its figure links and the line naming the figure formats."""
    return [ln for ln in md.splitlines() if not ln.startswith("![") and not ln.startswith("Figures in `figures/`")]


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("golden")
    sweep = root / "sweep"
    shutil.copytree(GOLDEN / "sweep", sweep)
    build_report(sweep, root / "report")
    return root


def test_tables_and_text_are_those_of_the_report_before(built: Path) -> None:
    expected = GOLDEN / "expected"
    names = sorted(p.name for p in expected.iterdir())
    assert "report.md" in names and len(names) >= 14, names
    for name in names:
        got = (built / "report" / name).read_text().replace(str(built / "sweep"), "<SWEEP>")
        want = (expected / name).read_text()
        if name == "report.md":
            assert _without_figures(got) == _without_figures(want)
        elif name == "runs.csv":  # its last column is each result.json's mtime: the checkout's, not the data's
            assert [ln.rsplit(",", 1)[0] for ln in got.splitlines()] == [
                ln.rsplit(",", 1)[0] for ln in want.splitlines()
            ]
        else:
            assert got == want, name


def test_the_report_links_every_figure_it_drew(built: Path) -> None:
    md = (built / "report" / "report.md").read_text()
    links = re.findall(r"!\[[^]]*\]\((figures/[^)]+)\)", md)
    drawn = {p.relative_to(built / "report").as_posix() for p in (built / "report" / "figures").glob("*")}
    assert len(links) == 15 and set(links) == drawn  # PNG only by default: one file per figure
    assert "Figures in `figures/` as PNG (PNG at 150 dpi)" in md


def test_log_tick_labels_are_plain_text_with_the_same_notation() -> None:
    f = LogFormatterSciNotation()
    plain = plots.PlainLogFormatter()
    for x in (1.0, 10.0, 1e3, 1e-5):
        assert plain(x).startswith("10") and "$" not in plain(x)
    assert f(1e-5) == "$\\mathdefault{10^{-5}}$" and plain(1e-5) == "10\u207b\u2075"
    assert plain(1e3) == "10\u00b3"
    assert plain._non_decade_format("", "10", 2.30103, False) == f._non_decade_format("", "10", 2.30103, False)
    fig, ax = plots._figure(3, 2, fixed=True)
    ax.set_yscale("symlog", linthresh=1e-3)
    ax.set_xscale("log")
    plots.plain_log_labels(fig)
    assert isinstance(ax.xaxis.get_major_formatter(), plots.PlainLogFormatter)
    assert isinstance(ax.yaxis.get_major_formatter(), plots.PlainLogFormatter)
    assert isinstance(ax.xaxis.get_minor_formatter(), plots.PlainLogFormatter)
    assert plots.PlainLogFormatter()(-100.0) == "\u221210\u00b2"


def test_heartbeat_speaks_while_a_phase_prints_nothing() -> None:
    lines: list[str] = []

    class Sink:
        def write(self, text: str) -> int:
            lines.append(text)
            return len(text)

        def flush(self) -> None:
            pass

    with Heartbeat("report", "statistics", every=0.3, stream=Sink()) as hb:  # type: ignore[arg-type]
        time.sleep(1.0)
        hb.phase = "figures"
        time.sleep(0.6)
        hb.progress = Progress("report: figures", 3, every=60.0, stream=hb)  # type: ignore[arg-type]
        hb.progress.step()
        time.sleep(0.6)
    said = [t for t in lines if t.strip()]
    assert any(t.startswith("report: statistics [0:0") for t in said), said
    assert any(t.startswith("report: figures [") for t in said), said
    assert any(t.startswith("report: drawing figure 2 of 3 [") for t in said), said  # not a k/N line
    assert 4 <= len(said) <= 10, said


def _lines_with_times(cmd: list[str], cwd: Path) -> tuple[list[tuple[float, str]], float, int]:
    """Run ``cmd``; every stderr and stdout line with the seconds since the start, the total, the exit code."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    env.pop("METAOPT_PROGRESS_EVERY", None)  # the default cadence, as a user sees it
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    got: list[tuple[float, str]] = []

    def read(stream) -> None:  # type: ignore[no-untyped-def]
        for line in stream:
            got.append((time.monotonic() - t0, line.rstrip()))

    readers = [threading.Thread(target=read, args=(s,)) for s in (p.stdout, p.stderr)]
    for r in readers:
        r.start()
    code = p.wait(timeout=300)
    for r in readers:
        r.join()
    return sorted(got), time.monotonic() - t0, code


def test_the_report_command_is_never_silent_for_5_s(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    shutil.copytree(GOLDEN / "sweep", sweep)
    got, total, code = _lines_with_times(
        [sys.executable, "-m", "metaopt.report", str(sweep), "--out", str(tmp_path / "rep")], tmp_path
    )
    assert code == 0, got
    text = [line for _, line in got]
    assert text[0] == "report: 19 result files; loading pandas, scipy and matplotlib", text
    assert any(line.startswith("report written to") for line in text), text
    times = [0.0, *(t for t, _ in got), total]
    gaps = [b - a for a, b in itertools.pairwise(times)]
    # the interpreter's own start (before the first line) is included: it is part of what a user waits
    assert max(gaps) < 5.0, list(zip(gaps, ["(start)", *text], strict=False))
    figures = [line for line in text if line.startswith("report: figures: ")]
    if total > 8:  # a long build printed its k/N figures line, ending with 15/15
        assert figures and figures[-1].startswith("report: figures: 15/15 ["), text


def test_many_optimisers_draw_the_best_few_and_the_report_says_so(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from metaopt.analysis.build import MAX_CURVES
    from metaopt.job import run_job

    sizes = range(4, 4 + 2 * (MAX_CURVES + 2), 2)  # MAX_CURVES + 2 variants of random search
    for i, popsize in enumerate(sizes):
        cfg = {
            "problem": {"name": "sphere", "dim": 2, "instance": 1},
            "optimizer": {"name": "random_search", "popsize": popsize},
            "seed": i,  # different seeds: different errors, so the mean ranks differ
            "budget": 40,
            "progress": False,
        }
        run_job(cfg, tmp_path / "sweep" / str(i), brief=True)
    drawn: list[set[str]] = []
    convergence = plots.convergence

    def spy(runs, *a, **k):  # type: ignore[no-untyped-def]
        drawn.append(set(runs["optimizer"]))
        return convergence(runs, *a, **k)

    monkeypatch.setattr(plots, "convergence", spy)
    rep = build_report(tmp_path / "sweep", tmp_path / "rep")
    md = rep.markdown.read_text()
    n = MAX_CURVES + 2
    assert f"{n} optimisers: the convergence, ECDF and ERT figures draw the {MAX_CURVES} best by mean rank" in md
    best = [str(o) for o in rep.mean_ranks.index[:MAX_CURVES]]
    assert f"({', '.join(best)})" in md
    assert drawn == [set(best)]  # one setting, one convergence figure, the best MAX_CURVES in it
    runs = (tmp_path / "rep" / "runs.csv").read_text()
    assert all(f"random_search(popsize={p})" in runs for p in sizes)  # the tables hold all of them
    conv = next(p for p in rep.figures if p.startswith("figures/convergence_"))
    assert rep.figures[conv][0].is_file()
