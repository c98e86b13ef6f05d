"""problem=bbob (problems/bbob.py): cocoex's values, the runner's exact budget, COCO's observer fed every
counted evaluation in order, a real Hydra sweep post-processed by cocopp beside best-2009, and the one-line
message when cocoex is missing."""

import json
import math
import re
import sys

import cocoex  # the coco extra, part of the test extra
import numpy as np
import pytest

import metaopt
from conftest import run_cli
from metaopt.analysis.bbob import BBOB_GROUPS, COCO_TARGETS, ecdf_area, reference_table
from metaopt.errors import MetaoptError
from metaopt.record import RunRecord
from problems.bbob import BBOB


@pytest.mark.parametrize("dim", [2, 5, 10])
def test_values_equal_cocoex_for_every_function(dim):
    rng = np.random.default_rng(dim)
    X = rng.uniform(-5, 5, size=(7, dim))
    for function in range(1, 25):
        for instance in (1, 9):
            prob = BBOB(function=function, instance=instance, dim=dim, observe=False)
            suite = cocoex.Suite("bbob", f"instances: {instance}", f"dimensions: {dim} function_indices: {function}")
            ref = suite.get_problem_by_function_dimension_instance(function, dim, instance)
            assert np.array_equal(prob.evaluate(X), [ref(x) for x in X]), (function, instance)
            assert prob.evaluate(prob.x_opt)[0] == pytest.approx(prob.f_opt, abs=1e-9)  # f_opt: cocoex's best value
            assert np.all(prob.evaluate(X) > prob.f_opt)
            ref.free()


def test_bad_settings_are_one_line_errors():
    for kw, word in (({"function": 25}, "function"), ({"dim": 7}, "dim"), ({"instance": 0}, "instance")):
        with pytest.raises(MetaoptError, match=rf"bbob: {word} must be .*\(problem\.{word}\)"):
            BBOB(**kw)


def _dat_lines(folder):
    """(evaluations, best Δf) of each line of the run's COCO .dat file."""
    (dat,) = folder.glob("data_f*/*.dat")
    rows = [line.split() for line in dat.read_text().splitlines() if line and not line.startswith("%")]
    return [(int(r[0]), float(r[2])) for r in rows]


def test_budget_exact_and_the_observer_sees_every_counted_evaluation_in_order(tmp_path):
    prob = BBOB(function=8, instance=3, dim=5)
    budget = 333  # pso asks 40 points a round: the last round is cut
    result = metaopt.minimize(prob, "pso", budget=budget, seed=1)
    assert result.n_evals == budget == prob.n_evaluated
    record = RunRecord.from_run(prob, result, optimizer=metaopt.get_optimizer("pso"))
    (folder,) = prob.save_artifacts(record, tmp_path)
    assert folder == tmp_path / "coco"
    info = next(folder.glob("*.info")).read_text()
    assert "algId = 'pso'" in info and "funcId = 8" in info and "DIM = 5" in info
    assert re.search(rf"3:{budget}\|", info)  # instance 3, {budget} evaluations logged
    lines = _dat_lines(folder)
    assert lines[0][0] == 1 and lines[-1][0] == budget
    err = result.history - prob.f_opt  # the runner's best-so-far per evaluation
    for evals, best in lines:  # COCO logged the same best Δf at the same evaluation
        assert best == pytest.approx(err[evals - 1], rel=1e-8, abs=1e-12), evals
    assert lines[-1][1] == pytest.approx(result.f - prob.f_opt, rel=1e-8)
    again = prob.save_artifacts(record, tmp_path)  # a job run again: its folder replaced, no coco-0001 beside it
    assert again == [folder] and sorted(p.name for p in tmp_path.iterdir()) == ["coco"]


def test_coco_targets_and_groups():
    assert len(COCO_TARGETS) == 51 and COCO_TARGETS[0] == 100.0 and COCO_TARGETS[-1] == pytest.approx(1e-8)
    assert COCO_TARGETS[1] == pytest.approx(10**1.8)
    assert sorted(f for fs in BBOB_GROUPS.values() for f in fs) == list(range(1, 25))
    # every pair reached at the first evaluation: area 1; none within the budget: 0; half at sqrt: 0.25
    assert ecdf_area(np.array([2.0, 2.0]), dim=2, budget=200) == 1.0
    assert ecdf_area(np.array([np.inf, 1e6]), dim=2, budget=200) == 0.0
    assert ecdf_area(np.array([20.0, np.inf]), dim=2, budget=200) == pytest.approx(0.25)


def test_a_hydra_sweep_resumes_and_cocopp_post_processes_it_beside_best2009(tmp_path):
    sweep = tmp_path / "sweep"
    args = (
        "+experiment=bbob_quick",
        "optimizer=pso,random_search",
        "problem.function=21",
        "problem.instance=1,2",
        "problem.dim=2",
        "budget_per_dim=50",
        "job_timeout=120",  # each job in a forked child, as a sweep runs by default
        "hydra.launcher.n_jobs=1",
        "~hydra/callbacks",
        f"hydra.sweep.dir={sweep}",
    )
    first = run_cli(*args, cwd=tmp_path)
    assert first.returncode == 0, first.stderr[-2000:]
    jobs = sorted(p.parent for p in sweep.glob("*/result.json"))
    assert len(jobs) == 4
    for job in jobs:
        rec = json.loads((job / "result.json").read_text())
        assert rec["artifacts"] == ["coco"] and rec["config"]["budget"] == 100  # 50 x dim
        assert rec["n_evals"] == 100 and re.search(r"\d:100\|", next((job / "coco").glob("*.info")).read_text())

    from metaopt.coco import main

    assert main([str(sweep)]) == 0
    out = sweep / "coco"
    assert sorted(p.name for p in (out / "exdata").iterdir()) == ["pso", "random_search"]
    assert (out / "ppdata" / "index.html").is_file()
    (ecdf,) = (out / "ppdata").glob("*/pprldmany_02D_noiselessall.svg")  # cocopp's ECDF of both, with best-2009
    assert "best 2009" in ecdf.read_text()  # its legend's label
    assert list((out / "ppdata").glob("*/pptables_f021_02D.tex"))
    again = run_cli(*args, cwd=tmp_path)  # resume, <sweep>/coco beside the jobs: every job found finished
    assert again.returncode == 0 and again.stdout.count("skipped:") == 4, again.stdout[-2000:]
    table = (out / "reference.csv").read_text().splitlines()
    assert table[0].startswith("optimizer,dim,group,functions,aRT ratio @10")
    assert len(table) == 1 + 2 and all(",2,weakly structured,1," in row for row in table[1:])  # f21, 2-D


def test_an_isolated_single_run_writes_its_coco_data(tmp_path):
    """A single run whose output goes to a file or pipe runs in a forked child (metaopt.cli.task): the
    child's problem saw the evaluations, so the child writes the COCO data."""
    run = tmp_path / "run"
    args = ("problem=bbob", "problem.function=3", "optimizer=pso", "budget=70", f"hydra.run.dir={run}")
    p = run_cli(*args, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert json.loads((run / "result.json").read_text())["artifacts"] == ["coco"]
    lines = _dat_lines(run / "coco")
    assert lines[-1][0] == 70


def test_reference_table_from_cocopp_data(tmp_path):
    prob = BBOB(function=1, instance=1, dim=2)
    result = metaopt.minimize(prob, "random_search", budget=40, seed=0)
    prob.save_artifacts(RunRecord.from_run(prob, result, optimizer=metaopt.get_optimizer("random_search")), tmp_path)
    table = reference_table({"random_search": tmp_path / "coco"})
    (row,) = table.to_dict("records")
    assert (row["group"], row["dim"], row["functions"], row["budget / dim"]) == ("separable", 2, 1, 20.0)
    assert row["aRT ratio @10"] > 0 and math.isinf(row["aRT ratio @1e-08"])  # 40 random points do not reach 1e-8
    assert 0 < row["ECDF area"] < row["best2009 area"] <= 1


def test_without_cocoex_problem_bbob_fails_in_one_line(tmp_path):
    code = (
        "import sys; sys.modules['cocoex'] = None\n"  # as if it were not installed
        "from metaopt.cli import main\n"
        "sys.argv = ['metaopt', 'problem=bbob', 'optimizer=random_search', 'budget=10']\n"
        "main()\n"
    )
    import subprocess

    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert p.returncode != 0
    errors = [line for line in p.stderr.splitlines() if line.startswith("error:")]  # other plugins may warn
    assert len(errors) == 1 and errors[0].endswith('pip install "metaopt[coco]"'), p.stderr
    assert "Traceback" not in p.stderr
    assert not list(tmp_path.rglob("result.json"))
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(sys.modules, "cocoex", None)
        with pytest.raises(MetaoptError, match=r'pip install "metaopt\[coco\]"'):
            BBOB()
