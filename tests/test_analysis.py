"""The benchmark analysis: metrics on hand-made histories, rankings, win rates, loading, the report."""

from __future__ import annotations

import json
import logging
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf
from scipy import stats

from metaopt import FunctionProblem, minimize
from metaopt.analysis import load_results, metrics, ranking, tables
from metaopt.analysis.build import build_report
from metaopt.analysis.callback import ReportCallback
from metaopt.errors import MetaoptError
from metaopt.job import run_job, write_failure
from metaopt.report import main as report_main

REPO = Path(__file__).resolve().parents[1]


# -- metrics ------------------------------------------------------------------------------
def test_checkpoints_are_the_hod_papers_fractions() -> None:
    assert metrics.checkpoints(1000).tolist() == [10, 100, 1000]
    assert metrics.checkpoints(50).tolist() == [1, 5, 50]  # 1 % of 50 evaluations rounds up to 1
    assert metrics.checkpoints(3000, [0.1]).tolist() == [300]  # not 301 from 0.1 * 3000 = 300.00000000000006
    with pytest.raises(ValueError, match="fractions"):
        metrics.checkpoints(100, [0.0])


def test_error_at_fractions_of_a_known_history() -> None:
    h = 100.0 / np.arange(1, 101)  # error 100/t after t evaluations
    assert metrics.error_at(h, metrics.checkpoints(100)).tolist() == [100.0, 10.0, 1.0]
    # a run that stopped after 40 evaluations keeps its last best-so-far for the rest of the budget
    assert metrics.error_at(h[:40], [1, 10, 100]).tolist() == [100.0, 10.0, 2.5]
    assert np.isnan(metrics.error_at(np.empty(0), [1])).all()


def test_runtimes_success_rate_and_ert_by_hand() -> None:
    h = 100.0 / np.arange(1, 101)
    rt = metrics.runtimes(h, [10.0, 1.0, 0.5, 1e3])
    assert rt.tolist() == [10.0, 100.0, math.inf, 1.0]
    before_finite = np.array([np.inf, np.inf, 5.0, 0.0])
    assert metrics.runtimes(before_finite, [5.0, 0.0]).tolist() == [3.0, 4.0]
    # three runs of 100 evaluations: target hit after 10 and 30, one miss -> (10 + 30 + 100) / 2
    rts, n = np.array([10.0, 30.0, np.inf]), np.array([100, 100, 100])
    assert metrics.ert(rts, n) == pytest.approx(70.0)
    assert metrics.success_rate(rts) == pytest.approx(2 / 3)
    assert metrics.ert(np.array([np.inf, np.inf]), np.array([100, 100])) == math.inf
    # unsuccessful runs count all their evaluations, even when shorter (early stop)
    assert metrics.ert(np.array([5.0, np.inf]), np.array([5, 40])) == pytest.approx(45.0)


def test_summary_over_seeds() -> None:
    s = metrics.summary(np.array([1.0, 2.0, 3.0, 10.0, np.nan]))
    assert s == pytest.approx(
        {"best": 1.0, "worst": 10.0, "mean": 4.0, "median": 2.5, "std": np.std([1, 2, 3, 10], ddof=1)}
    )


def test_ecdf_counts_pairs_solved() -> None:
    rt = np.array([[1.0, 10.0], [np.inf, 100.0]])  # 2 runs x 2 targets
    assert metrics.ecdf_of_runtimes(rt, [1, 9, 10, 100, 1000]).tolist() == [0.25, 0.25, 0.5, 0.75, 0.75]


# -- ranking ------------------------------------------------------------------------------
def _matrix(values: list[list[float]], names: str = "abc") -> pd.DataFrame:
    return pd.DataFrame(values, columns=list(names), index=[f"s{i}" for i in range(len(values))])


def _cell(df: pd.DataFrame, row: str, col: str) -> float:
    return float(df.to_numpy(dtype=float)[df.index.get_loc(row), df.columns.get_loc(col)])


def test_mean_ranks_known_order_with_averaged_ties() -> None:
    m = _matrix([[1.0, 2.0, 3.0], [0.1, 0.1, 5.0], [3.0, 2.0, 1.0], [1e-9, 1.0, np.inf]])
    ranks = ranking.rank_matrix(m)
    assert ranks.loc["s1"].to_numpy().tolist() == [1.5, 1.5, 3.0]
    mr = ranking.mean_ranks(m)
    assert list(mr.index) == ["a", "b", "c"]
    assert mr.tolist() == pytest.approx([(1 + 1.5 + 3 + 1) / 4, (2 + 1.5 + 2 + 2) / 4, (3 + 3 + 1 + 3) / 4])


def test_friedman_nemenyi_find_a_clear_winner() -> None:
    rng = np.random.default_rng(0)
    base = rng.uniform(1, 10, size=(12, 1))
    m = _matrix((base * np.array([1.0, 2.0, 4.0]) + rng.uniform(0, 0.1, size=(12, 3))).tolist())
    t = ranking.rank_tests(m)
    assert t.skipped is None and t.friedman_p is not None and t.friedman_p < 1e-4
    assert list(t.mean_ranks.index) == ["a", "b", "c"]
    assert t.nemenyi_p is not None and t.cd is not None and _cell(t.nemenyi_p, "a", "c") < 1e-3
    # Nemenyi: a pair differs at alpha exactly when its mean ranks differ by more than CD
    for x, y in (("a", "b"), ("a", "c"), ("b", "c")):
        gap = abs(t.mean_ranks[x] - t.mean_ranks[y])
        assert (_cell(t.nemenyi_p, x, y) < t.alpha) == (gap > t.cd)
    # Demšar (2006) Table 5(a): q_0.05 = 2.343 (k = 3), 2.569 (k = 4)
    assert ranking.critical_difference(3, 12) == pytest.approx(2.343 * math.sqrt(3 * 4 / (6 * 12)), rel=1e-3)
    assert ranking.critical_difference(4, 10) == pytest.approx(2.569 * math.sqrt(4 * 5 / (6 * 10)), rel=1e-3)


def test_nemenyi_p_values_match_scikit_posthocs_and_demsars_table() -> None:
    # scikit-posthocs 0.11's posthoc_nemenyi_friedman on its own docstring example (the value it printed while
    # it was a dependency), and a mean-rank gap of exactly CD (Demšar's table) has p = alpha
    x = np.array([[31, 27, 24], [31, 28, 31], [45, 29, 46], [21, 18, 48], [42, 36, 46], [32, 17, 40]], dtype=float)
    ranks = pd.DataFrame(stats.rankdata(x, axis=1), columns=["a", "b", "c"])
    p = ranking.nemenyi_p(ranks)
    assert p.to_numpy() == pytest.approx(
        np.array([[1.0, 0.14553486869064602, 0.8322292181161419], [0.14553486869064602, 1.0, 0.03760991481961706],
         [0.8322292181161419, 0.03760991481961706, 1.0]]), rel=1e-9)  # fmt: skip
    n, k = 10, 4
    gap = pd.DataFrame(np.tile([1.0, 2.0, 3.0, 4.0], (n, 1)))
    gap.iloc[:, 3] = 1.0 + ranking.critical_difference(k, n)  # mean rank 1 + CD against mean rank 1
    assert ranking.nemenyi_p(gap).iloc[0, 3] == pytest.approx(0.05, rel=1e-6)


def test_rank_tests_say_why_they_are_skipped() -> None:
    one_setting = ranking.rank_tests(_matrix([[1.0, 2.0, 3.0]]))
    assert one_setting.friedman_p is None and "at least 2 problem settings" in str(one_setting.skipped)
    one_opt = ranking.rank_tests(_matrix([[1.0], [2.0]], "a"))
    assert one_opt.friedman_p is None and "nothing to compare" in str(one_opt.skipped)
    two = ranking.rank_tests(_matrix([[1.0, 2.0], [1.0, 3.0], [2.0, 2.5], [0.5, 9.0], [1.0, 1.5], [3.0, 4.0]], "ab"))
    assert two.friedman_p is None and "at least 3 optimisers" in str(two.skipped)
    assert two.wilcoxon_p is not None and two.wilcoxon_p < 0.05


def test_seed_ranks_use_only_seeds_every_optimizer_ran() -> None:
    runs = pd.DataFrame(
        {
            "setting": ["s"] * 5,
            "optimizer": ["a", "b", "a", "b", "b"],
            "seed": [0, 0, 1, 1, 2],  # seed 2: b alone, must not count as a win for b
        }
    )
    scores = pd.Series([1.0, 2.0, np.inf, 0.5, 9.0])  # a failed on seed 1 (+inf)
    sr = ranking.seed_ranks(runs, scores).set_index("optimizer")["seed_rank"]
    assert sr.to_dict() == {"a": 1.5, "b": 1.5}


def test_win_rate_matrix_values() -> None:
    m = _matrix([[1.0, 2.0, 3.0], [2.0, 1.0, 3.0], [1.0, 1.0, np.nan], [0.5, 0.7, 0.1]])
    rate, decided = ranking.win_rate_matrix(m)
    # a vs b: a wins s0, s3, loses s1, ties s2 -> 2 / 3
    assert rate.loc["a", "b"] == pytest.approx(2 / 3) and decided.loc["a", "b"] == 3
    assert rate.loc["b", "a"] == pytest.approx(1 / 3)
    # a vs c: s2 skipped (c not run); a wins s0, s1, loses s3
    assert rate.loc["a", "c"] == pytest.approx(2 / 3) and decided.loc["a", "c"] == 3
    assert np.isnan(_cell(rate, "a", "a"))
    tie_rate, tie_decided = ranking.win_rate_matrix(_matrix([[1.0, 1.0]], "ab"))
    assert np.isnan(_cell(tie_rate, "a", "b")) and tie_decided.loc["a", "b"] == 0


# -- real runs in a sweep layout ------------------------------------------------------------
def _config(problem: str, optimizer: str, seed: int, budget: int = 300) -> dict:
    return {
        "problem": {"name": problem, "dim": 3, "instance": 1},
        "optimizer": {"name": optimizer},
        "seed": seed,
        "budget": budget,
        "progress": False,
    }


@pytest.fixture(scope="module")
def sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A multirun directory of real runs (3 optimisers x 2 problems x 3 seeds) and one failed job."""
    root = tmp_path_factory.mktemp("sweep")
    job = 0
    for problem in ("sphere", "rastrigin"):
        for optimizer in ("pso", "hod", "random_search"):
            for seed in range(3):
                run_job(_config(problem, optimizer, seed), root / str(job), brief=True)
                job += 1
    (root / str(job)).mkdir()
    write_failure(_config("sphere", "pso", 3), root / str(job), "RuntimeError: the optimiser crashed")
    return root


def test_load_keeps_failed_jobs(sweep: Path) -> None:
    res = load_results(sweep)
    runs = res.runs
    assert len(runs) == 19 and (runs["status"] == "failed").sum() == 1
    failed = runs[runs["status"] == "failed"].iloc[0]
    assert failed["setting"] == "sphere-d3-i1"  # the dimension comes from the ok jobs of that problem
    assert "crashed" in failed["message"]
    assert set(runs["setting"]) == {"sphere-d3-i1", "rastrigin-d3-i1"}
    ok = res.ok
    assert (ok["n_evals"] == 300).all() and (ok["evals_per_s"] > 0).all()
    assert all(len(h) == 300 for h in ok["history"])
    # error histories end at the final error f - f_opt
    assert np.allclose([h[-1] for h in ok["history"]], ok["error"].astype(float))

    fb = tables.fixed_budget_table(runs)
    row = fb[(fb["setting"] == "sphere-d3-i1") & (fb["optimizer"] == "pso") & (fb["fraction"] == 1.0)].iloc[0]
    assert row["runs"] == 3 and row["failed"] == 1
    pso_final = ok[(ok["setting"] == "sphere-d3-i1") & (ok["optimizer"] == "pso")]["error"].astype(float)
    assert row["median"] == pytest.approx(pso_final.median()) and row["best"] == pytest.approx(pso_final.min())
    ft = tables.fixed_target_table(runs, [1e2])
    pso_ft = ft[(ft["setting"] == "sphere-d3-i1") & (ft["optimizer"] == "pso")].iloc[0]
    assert pso_ft["runs"] == 4 and pso_ft["failed"] == 1 and pso_ft["success_rate"] <= 0.75


def test_duplicates_keep_the_newest(sweep: Path, tmp_path: Path) -> None:
    again = tmp_path / "again"
    run_job(_config("sphere", "hod", 0, budget=300), again / "0", brief=True)
    old = next(
        p for p in sweep.rglob("result.json") if json.loads(p.read_text())["config"] == _config("sphere", "hod", 0)
    )
    os.utime(again / "0" / "result.json", (old.stat().st_mtime + 10,) * 2)
    res = load_results([sweep, again])
    assert len(res.runs) == 19
    kept = res.runs[
        (res.runs["optimizer"] == "hod") & (res.runs["setting"] == "sphere-d3-i1") & (res.runs["seed"] == 0)
    ]
    assert kept["path"].tolist() == [str(again / "0" / "result.json")]
    assert any("duplicate job hod on sphere-d3-i1 seed 0" in n and str(old) in n for n in res.notes)


def test_varying_hyperparameters_label_optimizer_variants(tmp_path: Path) -> None:
    for i, popsize in enumerate((10, 40)):
        cfg = _config("sphere", "random_search", 0, budget=100)
        cfg["optimizer"]["popsize"] = popsize
        run_job(cfg, tmp_path / str(i), brief=True)
    assert sorted(load_results(tmp_path).runs["optimizer"]) == [
        "random_search(popsize=10)",
        "random_search(popsize=40)",
    ]


def test_budget_and_run_option_sweeps_are_not_duplicates(tmp_path: Path) -> None:
    for i, (budget, space) in enumerate(((100, "unit"), (200, "unit"), (100, "native"))):
        run_job(_config("sphere", "pso", 0, budget=budget) | {"space": space}, tmp_path / str(i), brief=True)
    res = load_results(tmp_path)
    assert not res.notes
    pairs = sorted(zip(res.runs["setting"], res.runs["optimizer"], strict=True))
    assert pairs == [
        ("sphere-d3-i1-b100", "pso(space=native)"),
        ("sphere-d3-i1-b100", "pso(space=unit)"),
        ("sphere-d3-i1-b200", "pso(space=unit)"),
    ]


def test_report_command_end_to_end(sweep: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "rep"
    assert report_main([str(sweep), "--out", str(out), "--latex", "--targets", "100", "1", "1e-2"]) == 0
    assert "report written" in capsys.readouterr().out
    for name in ("report.md", "fixed_budget.csv", "fixed_target.csv", "timing.csv", "mean_ranks.csv", "win_rate.csv"):
        assert (out / name).stat().st_size > 0, name
    for name in ("fixed_budget.tex", "fixed_target.tex", "mean_ranks.tex"):
        assert "\\begin{tabular}" in (out / name).read_text()
    tex = (out / "fixed_budget.tex").read_text()
    assert "f\\_opt" in tex  # LaTeX-escaped
    assert "Random search" in tex and "Sphere, 3-D, shifted, instance 1" in tex  # readable names for a paper
    pngs = sorted((out / "figures").glob("*.png"))
    assert {p.name for p in pngs} >= {
        "convergence_sphere-d3-i1.png",
        "convergence_rastrigin-d3-i1.png",
        "ecdf_runtimes_d3.png",
        "ecdf_runtimes_d3_unimodal.png",
        "ert_vs_target_sphere-d3-i1.png",
        "fixed_budget_ecdf_sphere-d3-i1.png",
        "cd_diagram.png",
        "win_rate.png",
    }
    for p in pngs:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000
    md = (out / "report.md").read_text()
    for opt in ("pso", "hod", "random_search"):
        assert opt in md
    assert "19 jobs (18 ok, 1 failed)" in md and "## Failed jobs" in md and "the optimiser crashed" in md
    assert "Friedman test over 2 settings" in md
    for link in ("figures/cd_diagram.png", "figures/win_rate.png", "figures/convergence_sphere-d3-i1.png"):
        assert f"]({link})" in md
    ft = pd.read_csv(out / "fixed_target.csv")
    assert sorted(ft["target"].unique()) == [1e-2, 1.0, 100.0]
    # the overall ranking in the Markdown is the mean-rank order
    mr = pd.read_csv(out / "mean_ranks.csv")
    first = mr["optimizer"].iloc[0]
    assert f"1st: {first} (mean rank {mr['mean_rank'].iloc[0]:.2f})" in md
    # random search is the floor: never the best mean rank on these problems
    assert mr["optimizer"].iloc[-1] == "random_search"


def test_report_command_bad_directory_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "missing"
    proc = subprocess.run(
        [sys.executable, "-m", "metaopt.report", str(missing)], capture_output=True, text=True, cwd=REPO, timeout=60
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"error: {str(missing)!r} is not a directory; " + proc.stderr.split("; ", 1)[1].strip()
    ]
    assert "Traceback" not in proc.stderr and "sweep or run directory" in proc.stderr
    empty = tmp_path / "empty"
    empty.mkdir()
    assert report_main([str(empty)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no result.json found" in err and str(empty) in err
    with pytest.raises(MetaoptError, match=r"no result\.json"):
        load_results(empty)


def test_hydra_callback_builds_the_report_and_never_raises(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    cfg_file = REPO / "conf" / "hydra" / "callbacks" / "report.yaml"
    from hydra.utils import instantiate

    cb = instantiate(OmegaConf.load(cfg_file).report)
    assert isinstance(cb, ReportCallback)
    sweep = tmp_path / "sweep"
    for i, optimizer in enumerate(("pso", "hod")):
        run_job(_config("sphere", optimizer, 0, budget=100), sweep / str(i), brief=True)
    cb.on_multirun_end(OmegaConf.create({"hydra": {"sweep": {"dir": str(sweep)}}}))
    md = (sweep / "report" / "report.md").read_text()
    assert "pso" in md and "hod" in md
    with caplog.at_level(logging.WARNING):
        cb.on_multirun_end(OmegaConf.create({"hydra": {"sweep": {"dir": str(tmp_path / "nothing")}}}))
    assert "could not build the benchmark report" in caplog.text


def test_build_report_with_one_optimizer_explains_skips(tmp_path: Path) -> None:
    run_job(_config("sphere", "random_search", 0, budget=100), tmp_path / "0", brief=True)
    rep = build_report(tmp_path)
    md = rep.markdown.read_text()
    assert rep.out == tmp_path / "report"
    assert "Skipped: only 1 optimiser(s)" in md and "win-rate matrix needs at least 2 optimisers" in md
    assert (tmp_path / "report" / "figures" / "convergence_sphere-d3-i1.png").stat().st_size > 0


def test_unknown_f_opt_history_csv_fallback_and_unreadable_files(tmp_path: Path) -> None:
    prob = FunctionProblem(lambda X: (X**2).sum(axis=1) + 5.0, -np.ones(2), np.ones(2))  # f_opt unknown
    res = minimize(prob, "random_search", budget=50, seed=1)
    cfg = {
        "problem": {"name": "shifted_bowl", "dim": 2},
        "optimizer": {"name": "random_search"},
        "seed": 1,
        "budget": 50,
    }
    res.save_json(tmp_path / "a" / "result.json", status="ok", message=None, problem_info=prob.info(), config=cfg)
    res.save_history_csv(tmp_path / "a" / "history.csv")
    raw = json.loads((tmp_path / "a" / "result.json").read_text())
    del raw["history"]  # only history.csv holds it now
    (tmp_path / "a" / "result.json").write_text(json.dumps(raw))
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "result.json").write_text("{not json")
    loaded = load_results(tmp_path)
    assert len(loaded.runs) == 1 and any("skipped unreadable" in n for n in loaded.notes)
    row = loaded.runs.iloc[0]
    assert row["setting"] == "shifted_bowl-d2" and row["error"] == pytest.approx(res.f)  # error is the raw f
    assert np.array_equal(row["history"], res.history)
    fb = tables.fixed_budget_table(loaded.runs)
    assert fb["evaluations"].tolist() == [1, 5, 50]
    assert fb["median"].tolist() == pytest.approx(res.history[[0, 4, 49]].tolist())


def test_callback_import_is_light() -> None:
    """Hydra imports the callback at the start of every run: no pandas, scipy.stats or matplotlib then."""
    heavy = "{'pandas', 'scipy.stats', 'matplotlib'}"
    code = f"import sys, metaopt.analysis.callback; print(sorted({heavy} & set(sys.modules)))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", proc.stderr
