"""Sweeps on a real SLURM cluster through ``hydra/launcher=slurm`` (metaopt's launcher on submitit).

The cluster is the one SLURM_CONF (or /etc/slurm) names; without one, a one-node cluster is
started from ``.ci/slurm.sh`` when Debian's slurm-wlm and munge are installed, and stopped at the
end. Without SLURM the cluster tests skip with the reason; in CI (``CI=true``) that skip is a failure.
The jobs import this work tree's code (PYTHONPATH, which sbatch passes on) and the fault-injection
problems of ``tests/fault_plugin``.
"""

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from conftest import REPO
from hydra_plugins.metaopt_slurm._launcher import SlurmSetupError, parse_squeue, time_limits
from metaopt.configs import config_dir

FAULT_PLUGIN = REPO / "tests" / "fault_plugin"
SLURM_SH = REPO / ".ci" / "slurm.sh"


# -- without a cluster ------------------------------------------------------------------------
def test_preset_is_metaopts_launcher():
    from metaopt.cli.generated import register_generated_configs

    register_generated_configs()  # the plugins' configs, as the command line stores them
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("config", overrides=["hydra/launcher=slurm"], return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.metaopt_slurm._launcher.MetaoptSlurmLauncher"
    assert launcher.name == "metaopt" and launcher.timeout_min is None
    assert "report" in cfg.hydra.callbacks


def test_every_setting_of_submitits_launcher_reaches_the_executor():
    """metaopt's launcher builds the executor as hydra-submitit-launcher's does (its launch cannot be
    called: it blocks on each job's result): each key of that plugin's config must be a key the
    executor's constructor takes (EXECUTOR_INIT_KEYS), a base queue parameter, or one of SLURM's, so a
    new upstream key fails here rather than in sbatch."""
    import dataclasses

    from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf, SlurmQueueConf
    from submitit.slurm.slurm import SlurmExecutor

    from hydra_plugins.metaopt_slurm._launcher import EXECUTOR_INIT_KEYS

    base = {f.name for f in dataclasses.fields(BaseQueueConf)}
    slurm = set(SlurmExecutor._valid_parameters())
    for field in dataclasses.fields(SlurmQueueConf):
        key = field.name
        if key in ("_target_", "submitit_folder") or key in EXECUTOR_INIT_KEYS or key in base:
            continue
        assert key in slurm, f"hydra-submitit-launcher's {key!r} is neither an executor nor a SLURM parameter"


def test_time_limit_follows_job_timeout():
    # 3600 s (job_timeout=auto in a sweep) + 120 s startup + 60 s USR2 warning -> 63 min
    assert time_limits(["auto", "auto"], timeout_min=None, startup_s=120, signal_delay_s=60) == (63, [3600.0] * 2)
    assert time_limits([10.0, 200.0], timeout_min=None, startup_s=120, signal_delay_s=60)[0] == 7
    with pytest.raises(SlurmSetupError, match="timeout_min"):  # in-process jobs: SLURM's limit must be given
        time_limits([None], timeout_min=None, startup_s=120, signal_delay_s=60)
    assert time_limits([None], timeout_min=30, startup_s=120, signal_delay_s=60) == (30, [None])
    # a partition's limit drives job_timeout=auto instead; explicit values must fit
    assert time_limits(["auto", 600, None], timeout_min=30, startup_s=120, signal_delay_s=60) == (
        30,
        [1620.0, 600.0, None],
    )


def test_time_limit_given_in_minutes_must_leave_room():
    with pytest.raises(SlurmSetupError, match=r"timeout_min=2 leaves -60 s .* use timeout_min >= 4"):
        time_limits([3600.0], timeout_min=2, startup_s=120, signal_delay_s=60)
    with pytest.raises(SlurmSetupError, match=r"job_timeout=3600 s does not fit .* raise timeout_min to 63"):
        time_limits([3600.0], timeout_min=30, startup_s=120, signal_delay_s=60)


def test_squeue_parsing():
    out = "12_0|COMPLETED\n12_1|RUNNING\n12_2|PENDING\n13|CANCELLED by 0\n\n"
    assert parse_squeue(out) == {"12_0": "COMPLETED", "12_1": "RUNNING", "12_2": "PENDING", "13": "CANCELLED"}


# -- the cluster ------------------------------------------------------------------------------
RUN_LOCALLY = (
    "to run them here: sudo apt-get install slurmctld slurmd slurm-client munge, then python -m pytest "
    "tests/test_slurm.py (it starts a one-node cluster itself, with .ci/slurm.sh, and stops it)"
)


def _no_slurm(reason: str) -> None:
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI must test SLURM, but: {reason} (.ci/run starts the cluster with .ci/slurm.sh)")
    pytest.skip(f"{reason}; {RUN_LOCALLY}")


def _reachable(env: dict[str, str]) -> bool:
    try:
        p = subprocess.run(["sinfo", "-h", "-o", "%t"], env=env, capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return p.returncode == 0 and any(s.strip("*~#") in ("idle", "mix", "alloc") for s in p.stdout.split())


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    """The environment of a reachable cluster (started here if need be), with this tree's code on PYTHONPATH."""
    env = dict(os.environ)
    env.pop("HYDRA_FULL_ERROR", None)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), str(FAULT_PLUGIN), *filter(None, [env.get("PYTHONPATH")])])
    env["MPLBACKEND"] = "Agg"
    if shutil.which("sbatch") is None:
        _no_slurm("SLURM is not installed (no sbatch)")
    started = None
    if not _reachable(env):
        if not all(shutil.which(d) for d in ("slurmctld", "slurmd", "munged")):
            _no_slurm("no reachable SLURM cluster (sinfo failed) and no slurmctld/slurmd/munged to start one")
        started = tmp_path_factory.mktemp("slurm")
        env["METAOPT_SLURM_DIR"] = str(started)
        p = subprocess.run(["bash", str(SLURM_SH), "start", "--no-install"], env=env, capture_output=True, text=True)
        if p.returncode != 0:
            _no_slurm(f"could not start a cluster with .ci/slurm.sh: {p.stderr.strip()[-2000:]}")
        env["SLURM_CONF"] = str(started / "slurm.conf")
    try:
        yield env
    finally:
        if started is not None:
            subprocess.run(["bash", str(SLURM_SH), "stop"], env=env, capture_output=True)


SWEEP_ARGS = ("hydra/launcher=slurm", "hydra.launcher.mem_gb=1", "hydra.launcher.poll_s=3", "progress=false")


def _sweep(env, sweep_dir: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "metaopt", "-m", *args, *SWEEP_ARGS, f"hydra.sweep.dir={sweep_dir}"],
        cwd=sweep_dir.parent,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def _records(sweep_dir: Path) -> dict[str, dict]:
    return {
        p.parent.name: json.loads(p.read_text())
        for p in sweep_dir.glob("*/result.json")
        if p.parent.name not in (".submitit", "report")
    }


def _submitted(output: str) -> list[str]:
    """SLURM job ids of the submissions a sweep reported."""
    return re.findall(r"as SLURM job (\d+)", output)


def _squeue(env, job: str, state: str) -> list[str]:
    p = subprocess.run(
        ["squeue", "-h", "-r", "-j", job, "-t", state, "-o", "%i"], env=env, capture_output=True, text=True
    )
    return p.stdout.split()


@pytest.mark.slow
def test_sweep_runs_on_slurm_and_builds_its_report(slurm, tmp_path):
    sweep = tmp_path / "sweep"
    setup = "hydra.launcher.setup=[echo setup-line-ran]"  # shell lines before the job, as for `module load`
    p = _sweep(slurm, sweep, "problem=sphere", "optimizer=pso,hod", "seed=0,1,2", "budget=500", setup)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out
    records = _records(sweep)
    assert len(records) == 6 and all(r["status"] == "ok" for r in records.values()), records
    assert "6/6 done" in out and len(_submitted(out)) == 1, out
    assert (sweep / "report" / "report.md").is_file(), out
    report = (sweep / "report" / "report.md").read_text()
    assert "pso" in report and "hod" in report
    script = next((sweep / ".submitit").glob("*/*_submission.sh")).read_text()
    assert "--job-name=metaopt" in script and "--time=63" in script, script  # 3600 s + 180 s margin
    logs = [p.read_text() for p in (sweep / ".submitit").glob("*/*_log.out")]
    assert len(logs) == 6 and all("setup-line-ran" in log for log in logs), logs


@pytest.mark.slow
def test_cancelled_job_is_recorded_failed_and_a_rerun_submits_only_it(slurm, tmp_path):
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    hold = tmp_path / "hold"
    hold.touch()
    env = {**slurm, "METAOPT_FAULT_HOLD": str(hold)}
    args = ("problem=sphere,fault_hold", "optimizer=pso", "seed=0", "budget=300")
    log = (tmp_path / "sweep.log").open("w+")
    cmd = [sys.executable, "-m", "metaopt", "-m", *args, *SWEEP_ARGS, f"hydra.sweep.dir={sweep}"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=log, stderr=subprocess.STDOUT, text=True)
    try:
        # (b) wait for the sphere job's result and the held job running, then cancel the held one
        deadline = time.monotonic() + 120
        job, running = None, []
        while time.monotonic() < deadline and proc.poll() is None:
            ids = _submitted(Path(log.name).read_text())
            job = ids[0] if ids else None
            sphere_done = any("problem=sphere" in n for n in _records(sweep))
            running = _squeue(env, job, "RUNNING") if job else []
            if sphere_done and len(running) == 1:
                break
            time.sleep(0.5)
        else:
            pytest.fail(f"the sphere job did not finish or the held job did not run:\n{Path(log.name).read_text()}")
        subprocess.run(["scancel", running[0]], env=env, check=True)
        proc.wait(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
            subprocess.run(["scancel", "--name=metaopt"], env=env)
    out = Path(log.name).read_text()
    assert proc.returncode == 1 and "1 of 2 jobs failed" in out, out  # the sweep went on, and says one failed
    records = _records(sweep)
    held = records["budget=300,optimizer=pso,problem=fault_hold,seed=0"]
    assert held["status"] == "failed" and held["message"].startswith("SLURM state CANCELLED"), held
    assert held["config"]["problem"]["name"] == "fault_hold" and held["seed"] == 0
    assert records["budget=300,optimizer=pso,problem=sphere,seed=0"]["status"] == "ok"
    assert "2/2 done (1 failed)" in out, out
    report = (sweep / "report" / "report.md").read_text()
    assert "(1 ok, 1 failed)" in report and "SLURM state CANCELLED" in report, report

    # (c) the same sweep again: only the cancelled job is submitted, and now it finishes
    hold.unlink()
    p = _sweep(env, sweep, *args)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out
    assert "1 already done there" in out and "submitted 1 job as" in out, out
    assert re.search(r"#1 : .*problem=fault_hold", out) and not re.search(r"#0 : ", out), out
    assert all(r["status"] == "ok" for r in _records(sweep).values()), _records(sweep)
    assert "2/2 done" in out and "(2 ok, 0 failed)" in (sweep / "report" / "report.md").read_text()


@pytest.mark.slow
def test_job_whose_python_dies_is_recorded_with_its_slurm_state(slurm, tmp_path):
    """In-process (job_timeout=null) a segfault kills the job itself: SLURM says FAILED, the sweep goes on."""
    sweep = tmp_path / "sweep"
    p = _sweep(
        slurm,
        sweep,
        "problem=fault",
        "problem.mode=ok,segfault",
        "optimizer=random_search",
        "budget=50",
        "job_timeout=null",
        "hydra.launcher.timeout_min=10",
    )
    out = p.stdout + p.stderr
    assert p.returncode == 1 and "1 of 2 jobs failed" in out, out  # the sweep went on, and says one failed
    records = {r["config"]["problem"]["mode"]: r for r in _records(sweep).values()}
    assert records["ok"]["status"] == "ok"
    assert records["segfault"]["status"] == "failed" and "SLURM state FAILED" in records["segfault"]["message"]
    assert (sweep / "report" / "report.md").is_file()


def test_time_limit_too_short_is_one_clear_line(slurm, tmp_path):
    p = _sweep(slurm, tmp_path / "sweep", "problem=sphere", "optimizer=pso", "hydra.launcher.timeout_min=2")
    assert p.returncode == 2
    assert "error: hydra.launcher.timeout_min=2 leaves" in p.stderr and "Traceback" not in p.stderr, p.stderr
