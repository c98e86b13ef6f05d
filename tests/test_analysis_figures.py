"""Report figures for papers and results for IOHanalyzer: formats, styles, statistics, exports."""

from __future__ import annotations

import math
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.lines import Line2D
from omegaconf import OmegaConf

from metaopt.analysis import export, load_results, plots, ranking, tables
from metaopt.analysis.build import build_report
from metaopt.analysis.markdown import column_format, markdown_table
from metaopt.analysis.names import setting_title
from metaopt.analysis.page import ert_wide
from metaopt.analysis.style import KNOWN, PALETTE, optimizer_label, style_for, styles
from metaopt.job import run_job, write_failure
from metaopt.report import main as report_main

REPO = Path(__file__).resolve().parents[1]
OPTIMIZERS = ("pso", "hod", "random_search")


def _config(problem: str, optimizer: str, seed: int, dim: int = 3, budget: int = 200) -> dict:
    return {
        "problem": {"name": problem, "dim": dim, "instance": 1},
        "optimizer": {"name": optimizer},
        "seed": seed,
        "budget": budget,
        "progress": False,
    }


@pytest.fixture(scope="module")
def sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Real runs: 3 optimisers x (sphere 3-D, rastrigin 3-D, sphere 5-D) x 2 seeds, and one failed job."""
    root = tmp_path_factory.mktemp("sweep")
    job = 0
    for problem, dim in (("sphere", 3), ("rastrigin", 3), ("sphere", 5)):
        for optimizer in OPTIMIZERS:
            for seed in range(2):
                run_job(_config(problem, optimizer, seed, dim), root / str(job), brief=True)
                job += 1
    (root / str(job)).mkdir()
    write_failure(_config("sphere", "pso", 9), root / str(job), "RuntimeError: crashed")
    return root


@pytest.fixture(scope="module")
def report(sweep: Path, tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    out = tmp_path_factory.mktemp("report")
    return build_report(sweep, out, formats=("png", "svg", "pdf"), dpi=100, ioh=out / "ioh")


# -- figures: every requested format --------------------------------------------------------
MAGIC = {".png": b"\x89PNG\r\n\x1a\n", ".svg": b"<?xml", ".pdf": b"%PDF-"}


def test_every_figure_exists_in_every_requested_format(report) -> None:  # type: ignore[no-untyped-def]
    names = set(report.figures)
    assert {
        "figures/cd_diagram",
        "figures/win_rate",
        "figures/convergence_sphere-d3-i1",
        "figures/ert_vs_target_sphere-d3-i1",
        "figures/fixed_budget_ecdf_sphere-d3-i1",
        "figures/ecdf_runtimes_d3",
        "figures/ecdf_runtimes_d5",
        "figures/ecdf_runtimes_d3_unimodal",
        "figures/ecdf_runtimes_d3_multimodal",
    } <= names
    for name, paths in report.figures.items():
        assert sorted(p.suffix for p in paths) == [".pdf", ".png", ".svg"], name
        for p in paths:
            assert p.read_bytes().startswith(MAGIC[p.suffix]), p
            assert p.stat().st_size > 2000, p
            if p.suffix == ".pdf":
                assert b"/Type3" not in p.read_bytes(), p  # TrueType fonts: publishers reject Type 3
    md = report.markdown.read_text()
    assert "](figures/cd_diagram.png)" in md  # the Markdown links the PNG


def _png_width(path: Path) -> int:
    return int(struct.unpack(">I", path.read_bytes()[16:20])[0])


def test_formats_and_dpi_from_the_command_line(sweep: Path, tmp_path: Path) -> None:
    out = tmp_path / "rep"
    assert report_main([str(sweep), "--out", str(out), "--formats", "svg,png", "--dpi", "200", "--no-tidy"]) == 0
    figs = out / "figures"
    assert (figs / "win_rate.svg").is_file() and not list(figs.glob("*.pdf"))
    assert not (out / "results_tidy.csv").exists()
    w200 = _png_width(figs / "convergence_sphere-d3-i1.png")
    assert w200 == pytest.approx(7.0 * 200, abs=2)  # 7-inch figure at 200 dpi
    assert report_main([str(sweep), "--out", str(out), "--formats", "png,eps"]) == 2  # unknown format: exit 2


def test_the_hydra_callback_config_selects_formats(sweep: Path, tmp_path: Path) -> None:
    from hydra.utils import instantiate

    cfg = OmegaConf.load(REPO / "conf" / "hydra" / "callbacks" / "report.yaml").report
    cfg.formats = ["svg"]
    cfg.out = str(tmp_path / "cb")
    cb = instantiate(cfg)
    cb.on_multirun_end(OmegaConf.create({"hydra": {"sweep": {"dir": str(sweep)}}}))
    figs = tmp_path / "cb" / "figures"
    assert (figs / "cd_diagram.svg").is_file() and not list(figs.glob("*.png"))


# -- one style per optimiser, fixed by name ---------------------------------------------------
def test_known_styles_are_fixed_and_distinct() -> None:
    keys = {(s.color, s.marker, s.linestyle) for s in map(style_for, KNOWN)}
    assert len(keys) == len(KNOWN)  # no two registered optimisers alike
    assert style_for("pso").color == PALETTE[1] and style_for("pso").label == "PSO"
    assert optimizer_label("ng_cma") == "CMA-ES (Nevergrad)"
    # the style of a name does not depend on which other optimisers are in the report
    assert styles(["pso", "hod"])["pso"] == styles(["pso", "random_search", "my_plugin"])["pso"] == style_for("pso")
    # a variant keeps its base optimiser's colour
    assert style_for("pso(space=native)").color == style_for("pso").color
    # within one report all styles differ, even for hashed names
    many = styles([f"plugin_{i}" for i in range(60)] + list(KNOWN))
    assert len({(s.color, s.marker, s.linestyle) for s in many.values()}) == len(many)


def test_hashed_style_is_the_same_in_another_process() -> None:
    code = (
        "from metaopt.analysis.style import style_for as s; "
        "x = s('my_plugin_opt'); print(x.color, x.marker, x.linestyle)"
    )
    outs = {
        subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            cwd=REPO,
            timeout=60,
            env={**__import__("os").environ, "PYTHONHASHSEED": seed},
        ).stdout.strip()
        for seed in ("1", "2")
    }
    s = style_for("my_plugin_opt")
    assert outs == {f"{s.color} {s.marker} {s.linestyle}"}


def _lines(fig) -> dict[str, Line2D]:  # type: ignore[no-untyped-def]
    return {
        str(ln.get_label()): ln for ax in fig.axes for ln in ax.get_lines() if not str(ln.get_label()).startswith("_")
    }


def test_every_figure_draws_an_optimizer_in_its_style(sweep: Path, report) -> None:  # type: ignore[no-untyped-def]
    runs = load_results(sweep).runs
    st = report.styles
    table = pd.read_csv(report.out / "styles.csv").set_index("optimizer")
    assert set(table.index) == set(OPTIMIZERS)
    for opt in OPTIMIZERS:
        assert table.loc[opt, "color"] == st[opt].color and table.loc[opt, "marker"] == st[opt].marker
    g = runs[(runs["setting"] == "sphere-d3-i1") & (runs["status"] == "ok")]
    ft = tables.fixed_target_table(g, [1e2, 1e1, 1.0])
    figures = [
        plots.convergence(g, "Sphere", 200, st),
        plots.runtime_ecdf(runs, [1e2, 1.0], "3-D", st),
        plots.ert_vs_target(ft, "Sphere", st),
        plots.fixed_budget_ecdf(g, [0.1, 1.0], "Sphere", st),
    ]
    for fig in figures:
        lines = _lines(fig)
        for opt in OPTIMIZERS:
            (line,) = [ln for lab, ln in lines.items() if lab == st[opt].label or lab.startswith(st[opt].label + " (")]
            assert line.get_color() == st[opt].color
            assert line.get_marker() == st[opt].marker
            assert line.get_linestyle() == Line2D([], [], linestyle=st[opt].linestyle).get_linestyle()
    cd = plots.cd_diagram(report.tests, st)
    for opt in OPTIMIZERS:
        markers = [ln for ln in cd.axes[0].get_lines() if ln.get_marker() == st[opt].marker]
        assert markers and all(ln.get_color() == st[opt].color for ln in markers)


# -- readable names, one number format per column -------------------------------------------
def test_readable_setting_names_in_titles_and_report(report) -> None:  # type: ignore[no-untyped-def]
    assert setting_title("rastrigin", 10, 1, {"shift": True}) == "Rastrigin, 10-D, shifted, instance 1"
    assert (
        setting_title("sphere", 2, 3, {"shift": False, "rotate": True}) == "Sphere, 2-D, unshifted, rotated, instance 3"
    )
    assert setting_title("cec2013", 10, None, {"function": 5}) == "CEC-2013 F5, 10-D"
    md = report.markdown.read_text()
    assert "### Rastrigin, 3-D, shifted, instance 1" in md and "### Sphere, 5-D, shifted, instance 1" in md
    assert "HOD, PSO, Random search" in md


def test_one_number_format_per_column() -> None:
    ft = pd.DataFrame(
        {
            "setting": ["s"] * 3,
            "optimizer": ["a", "b", "c"],
            "target": [1.0] * 3,
            "ert": [1020.3, 1138.0, math.inf],
            "successes": [3, 3, 0],
            "runs": [3, 3, 3],
        }
    )
    cells = ert_wide(ft)["1e+00"].tolist()
    assert cells == ["1020 (3/3)", "1138 (3/3)", "inf (0/3)"]  # not 1.02e+03 beside 1138
    f = column_format([1e-9, 0.5, 20.0])
    assert [f(v) for v in (1e-9, 0.5, 20.0)] == ["1.00e-09", "5.00e-01", "2.00e+01"]
    md = markdown_table(pd.DataFrame({"x": [1.5, 2.0, 3.25], "n": [1, 2, 3]}))
    assert "| 2.00 | 2 |" in md


# -- statistics: Iman-Davenport, tie floor, CD diagram ties -------------------------------------
def test_iman_davenport_against_demsars_worked_example() -> None:
    # Demšar (2006) Sec. 3.2.2: four classifiers on 14 data sets, mean ranks 3.143, 2.000, 2.893, 1.964
    chi2 = ranking.friedman_chi2([3.143, 2.000, 2.893, 1.964], 14)
    assert chi2 == pytest.approx(9.28, abs=0.01)
    f, p = ranking.iman_davenport(9.28, 14, 4)
    assert f == pytest.approx(3.69, abs=0.01)
    assert 0.01 < p < 0.05  # F(3, 39) critical value at 0.05 is 2.85 < 3.69


def test_rank_tests_report_iman_davenport_by_the_formula() -> None:
    rng = np.random.default_rng(3)
    n, k = 12, 4
    m = pd.DataFrame(rng.uniform(size=(n, k)) * np.array([1.0, 1.3, 1.6, 2.0]), columns=list("abcd"))
    t = ranking.rank_tests(m)
    chi2 = ranking.friedman_chi2(ranking.rank_matrix(m).mean(axis=0).to_numpy(), n)  # no ties: scipy's == Demšar's
    assert t.friedman_statistic == pytest.approx(chi2)
    by_hand = (n - 1) * chi2 / (n * (k - 1) - chi2)
    assert t.iman_davenport_statistic == pytest.approx(by_hand)
    from scipy import stats

    assert t.iman_davenport_p == pytest.approx(stats.f.sf(by_hand, k - 1, (k - 1) * (n - 1)))


def test_errors_below_the_floor_tie(report) -> None:  # type: ignore[no-untyped-def]
    runs = pd.DataFrame(
        {
            "setting": ["s", "s", "s", "t", "t", "t"],
            "optimizer": ["a", "b", "c"] * 2,
            "status": ["ok"] * 6,
            "error": [1e-10, 1e-12, 1.0, 1e-9, 2e-9, 0.5],
            "f_opt": [0.0] * 6,
        }
    )
    floored = ranking.rank_matrix(tables.final_error_matrix(runs, floor=ranking.TIE_FLOOR))
    assert floored.loc["s"].tolist() == [1.5, 1.5, 3.0] and floored.loc["t"].tolist() == [1.5, 1.5, 3.0]
    exact = ranking.rank_matrix(tables.final_error_matrix(runs))
    assert exact.loc["s"].tolist() == [2.0, 1.0, 3.0]
    raw = runs.assign(f_opt=np.nan)  # raw f (f_opt unknown) has no natural zero: no floor
    assert ranking.rank_matrix(tables.final_error_matrix(raw, floor=1e-8)).loc["s"].tolist() == [2.0, 1.0, 3.0]
    assert "Final errors below 1e-08 count as equal" in report.markdown.read_text()


def test_cd_diagram_shows_tied_mean_ranks_apart() -> None:
    m = pd.DataFrame([[1.0, 1.0, 3.0, 4.0]] * 6 + [[1.0, 1.0, 4.0, 3.0]] * 4, columns=["pso", "hod", "lm", "ng"])
    t = ranking.rank_tests(m)
    assert plots.tie_groups(t.mean_ranks) == [["pso", "hod"]]
    fig = plots.cd_diagram(t)
    texts = [x.get_text() for x in fig.axes[0].texts]
    assert "PSO (1.50, tied)" in texts and "HOD (1.50, tied)" in texts and "tie x2" in texts
    assert any(x.startswith("CD = ") for x in texts)  # the CD scale bar
    y = {
        (ln.get_marker(), ln.get_color()): ln.get_ydata()[0]
        for ln in fig.axes[0].get_lines()
        if ln.get_marker() not in ("None", "")
    }
    pso, hod = style_for("pso"), style_for("hod")
    assert y[pso.marker, pso.color] != y[hod.marker, hod.color]  # one marker never hides the other
    (bar,) = [ln for ln in fig.axes[0].get_lines() if ln.get_gid() == "cd_bar"]
    assert np.ptp(bar.get_xdata()) == pytest.approx(t.cd)


# -- interchange: tidy table, IOHprofiler files read by iohinspector ----------------------------
def test_tidy_table_reconstructs_every_history(sweep: Path, report) -> None:  # type: ignore[no-untyped-def]
    runs = load_results(sweep).runs
    tidy = pd.read_csv(report.out / "results_tidy.csv")
    assert list(tidy.columns) == list(export.TIDY_COLUMNS)
    assert tidy["job"].nunique() == len(runs) == 19
    failed = tidy[tidy["status"] == "failed"]
    assert len(failed) == 1 and failed["evaluation"].isna().all()
    for job, row in enumerate(runs.itertuples(index=False)):
        if row.status != "ok":
            continue
        rec = tidy[tidy["job"] == job]
        assert rec["evaluation"].iloc[0] == 1 and rec["evaluation"].iloc[-1] == len(row.history)
        # best-so-far after t evaluations = the last record at or before t
        idx = np.searchsorted(rec["evaluation"].to_numpy(), np.arange(1, len(row.history) + 1), side="right") - 1
        assert np.array_equal(rec["best_error"].to_numpy()[idx], row.history)
    assert set(tidy["title"]) >= {"Sphere, 3-D, shifted, instance 1"}
    pytest.importorskip("pyarrow")
    assert pd.read_parquet(report.out / "results_tidy.parquet").shape == tidy.shape


def test_ioh_export_is_read_back_by_iohinspector(sweep: Path, report) -> None:  # type: ignore[no-untyped-def]
    iohinspector = pytest.importorskip("iohinspector")
    runs = load_results(sweep).runs
    ok = runs[runs["status"] == "ok"]
    dm = iohinspector.DataManager()
    dm.add_folder(str(report.out / "ioh"))
    overview = dm.overview.to_pandas()
    assert len(overview) == len(ok) == 18
    assert sorted(overview["algorithm_name"].unique()) == sorted(OPTIMIZERS)
    assert sorted(overview["dimension"].unique()) == [3, 5]
    assert sorted(overview["function_name"].unique()) == ["rastrigin", "sphere"]
    # the final best-so-far error of every run survives the round trip
    got = sorted(overview["best_y"].round(9))
    assert got == sorted(np.round(ok["error"].astype(float), 9))
    assert (overview["evals"] == 200).all()
    data = dm.load(monotonic=True, include_meta_data=True).to_pandas()
    assert data.groupby("data_id")["run_id"].nunique().eq(1).all()  # one run per data id
    last = data.sort_values("evaluations").groupby("data_id")["raw_y"].last()
    assert np.allclose(sorted(last), sorted(ok["error"].astype(float)))
    assert "IOHprofiler export" in report.markdown.read_text()


def test_ioh_export_from_the_command_line(sweep: Path, tmp_path: Path) -> None:
    out = tmp_path / "ioh"
    assert report_main([str(sweep), "--out", str(tmp_path / "rep"), "--formats", "png", "--ioh", str(out)]) == 0
    metas = sorted(p.relative_to(out).as_posix() for p in out.rglob("*.json"))
    assert metas == [
        f"{o}/IOHprofiler_f{i}_{f}.json" for o in sorted(OPTIMIZERS) for i, f in ((1, "sphere"), (5, "rastrigin"))
    ]  # the functions' own ids (export.function_id), whatever else the export holds
    dat = (out / "pso" / "data_f1_sphere" / "IOHprofiler_f1_DIM3.dat").read_text().splitlines()
    assert dat[0] == "evaluations raw_y" and dat[1].startswith("1 ")


def test_ioh_export_matches_the_ioh_loggers_own_files(tmp_path: Path) -> None:
    """Replay one run through the ``ioh`` package's Analyzer logger: same files, same records."""
    ioh = pytest.importorskip("ioh")
    run_job(_config("sphere", "pso", 0, budget=150), tmp_path / "sweep" / "0", brief=True)
    runs = load_results(tmp_path / "sweep").runs
    ours_dir = tmp_path / "ours"
    export.write_ioh(runs, ours_dir)
    history = runs["history"].iloc[0]
    values = iter(history.tolist())
    prob = ioh.wrap_problem(
        lambda x: next(values),
        name="sphere",
        optimization_type=ioh.OptimizationType.MIN,
        dimension=3,
        instance=1,
        lb=-5,
        ub=5,
    )
    logger = ioh.logger.Analyzer(root=str(tmp_path), folder_name="theirs", algorithm_name="pso", store_positions=False)
    prob.attach_logger(logger)
    for _ in range(len(history)):
        prob(np.zeros(3))
    prob.reset()
    logger.close()
    (theirs_json,) = (tmp_path / "theirs").glob("IOHprofiler_f*_sphere.json")
    (theirs_dat,) = (tmp_path / "theirs").glob("data_f*_sphere/IOHprofiler_f*_DIM3.dat")
    ours_json = ours_dir / "pso" / "IOHprofiler_f1_sphere.json"
    ours_dat = ours_dir / "pso" / "data_f1_sphere" / "IOHprofiler_f1_DIM3.dat"
    import json

    a, b = json.loads(theirs_json.read_text()), json.loads(ours_json.read_text())
    assert set(a) == set(b) and set(a["scenarios"][0]) == set(b["scenarios"][0])
    assert set(a["scenarios"][0]["runs"][0]) == set(b["scenarios"][0]["runs"][0])
    assert a["attributes"] == b["attributes"] and a["maximization"] == b["maximization"] is False

    def records(path: Path) -> list[tuple[int, float]]:
        lines = path.read_text().splitlines()
        return [(int(e), float(v)) for e, v in (ln.split() for ln in lines if not ln.startswith("evaluations"))]

    theirs, ours = records(theirs_dat), records(ours_dat)
    assert theirs_dat.read_text().splitlines()[0] == ours_dat.read_text().splitlines()[0] == "evaluations raw_y"
    # the same improvements (ioh writes 10 decimals, we write 10 significant digits, which keeps
    # errors below 1e-10); ours adds the last evaluation when it was no improvement
    t_evals, o_evals = [e for e, _ in theirs], [e for e, _ in ours]
    assert o_evals in (t_evals, [*t_evals, len(history)]) and o_evals[-1] == len(history)
    assert np.allclose([v for _, v in theirs], [v for _, v in ours[: len(theirs)]], rtol=1e-9, atol=1e-10)


def test_a_command_line_sweep_ends_with_figures_and_an_ioh_export(tmp_path: Path) -> None:
    """The real thing: a Hydra multirun whose report callback (conf/hydra/callbacks/report.yaml) is configured."""
    iohinspector = pytest.importorskip("iohinspector")
    sweep_dir = tmp_path / "sweep"
    cmd = [
        sys.executable,
        "-m",
        "metaopt",
        "-m",
        "problem=sphere",
        "problem.dim=2",
        "optimizer=pso,random_search",
        "seed=0,1",
        "budget=200",
        f"hydra.sweep.dir={sweep_dir}",
        "hydra.launcher.n_jobs=1",
        "hydra.callbacks.report.formats=[png,svg]",
        "hydra.callbacks.report.ioh=ioh",
    ]
    env = {**__import__("os").environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    figs = sweep_dir / "report" / "figures"
    assert (figs / "win_rate.svg").is_file() and (figs / "ecdf_runtimes_d2.png").is_file()
    assert not list(figs.glob("*.pdf"))
    dm = iohinspector.DataManager()
    dm.add_folder(str(sweep_dir / "ioh"))
    overview = dm.overview.to_pandas()
    assert len(overview) == 4 and set(overview["algorithm_name"]) == {"pso", "random_search"}
    assert set(overview["dimension"]) == {2} and (overview["evals"] == 200).all()


def test_runtime_ecdfs_leave_out_problems_without_a_known_optimum(tmp_path: Path) -> None:
    """An IMU calibration's f is a residual whose floor is the recording's noise, not a distance to a known optimum:
    COCO-style targets on it would mislead, so its settings get no runtime ECDF, and the report says why."""
    root = tmp_path / "sweep"
    job = 0
    imu = {"name": "imu_accel", "model": "tri9", "cost": "squared"}
    for optimizer in ("pso", "random_search"):
        for seed in range(2):
            run_job(_config("sphere", optimizer, seed, dim=3), root / str(job), brief=True)
            run_job({**_config("sphere", optimizer, seed), "problem": imu, "budget": 200}, root / f"{job}i", brief=True)
            job += 1
    rep = build_report(root, tmp_path / "report", formats=("png",), dpi=60)
    figures = {p.name for p in (tmp_path / "report" / "figures").iterdir()}
    assert "ecdf_runtimes_d3.png" in figures, figures  # the sphere's, with its known optimum
    assert not any(name.startswith("ecdf_runtimes_d9") for name in figures), figures  # no ECDF on raw residuals
    assert any("f_opt unknown" in note and "runtime ECDFs leave them out" in note for note in rep.notes), rep.notes
    assert (root / "0i" / "result.json").is_file()  # the IMU runs are in the sweep: left out, not missing
