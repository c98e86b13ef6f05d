"""Issue 22, a sweep's start: metaopt's sweeper composes each job's config as Hydra composes it (the
pickled copy of a cached composition, each override line parsed once), and Ctrl-C to the sweep's main
process alone stops the sweep, while it composes and while its jobs run."""

import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import OverrideParseException
from hydra.types import RunMode
from omegaconf import OmegaConf

from conftest import REPO
from metaopt.cli.task import MAIN_PID


def _flags(cfg):
    return [(node._get_flag("struct"), node._get_flag("readonly")) for node in (cfg, cfg.hydra, cfg.problem)]


def test_every_job_of_a_bbob_sweep_is_the_config_hydra_composes_for_it(loader):
    """The experiment of the issue's 2400-job sweep: each job's whole config (hydra node, its directory,
    flags) equals Hydra's own per-job composition, from a fresh cache and from a warm one."""
    from hydra_plugins.metaopt_sweeper import _sweeper

    inner, reusing = loader
    master = inner.load_configuration(
        "config", ["+experiment=bbob", "hydra.sweep.dir=/tmp/bbob"], run_mode=RunMode.MULTIRUN
    )
    jobs = [
        ["+experiment=bbob", f"problem.dim={d}", f"problem.function={f}", f"problem.instance={i}", "seed=0",
         f"optimizer={o}"]
        for d, f, i in ((2, 1, 1), (20, 24, 15))
        for o in ("pso", "random_search")
    ]  # fmt: skip
    expected = {tuple(job): inner.load_sweep_config(master, job) for job in jobs}  # Hydra's, each composed in full
    _sweeper._CACHE.clear()
    _sweeper._PARSED.clear()
    for overrides in jobs * 2:  # the second pass reads every composition and parse from the caches
        want = expected[tuple(overrides)]
        got = reusing.load_sweep_config(master, overrides)
        assert OmegaConf.to_container(got, resolve=False) == OmegaConf.to_container(want, resolve=False)
        assert OmegaConf.to_yaml(got) == OmegaConf.to_yaml(want), overrides
        assert _flags(got) == _flags(want)
        assert str(got.hydra.sweep.subdir) == str(want.hydra.sweep.subdir)  # the job's directory
        assert got.budget == want.budget == 1000 * int(overrides[1].split("=")[1])
    assert len(_sweeper._CACHE) == 2  # one composition per optimizer: the rest are the jobs' values
    assert isinstance(next(iter(_sweeper._CACHE.values())), bytes)


def test_the_parse_of_each_line_once_is_hydras_parse_and_its_first_error():
    from hydra_plugins.metaopt_sweeper._sweeper import _parse

    lines = ["problem.dim=2", "seed=0", "optimizer=pso", "problem.dim=2", "+problem.extra=[1,2]", "~target"]
    ours, hydras = _parse(lines), OverridesParser.create().parse_overrides(lines)
    assert [(o.key_or_group, o.value(), o.type, o.input_line) for o in ours] == [
        (o.key_or_group, o.value(), o.type, o.input_line) for o in hydras
    ]
    assert ours[0] is ours[3] and _parse(["seed=0"])[0] is ours[1]  # parsed once
    bad = ["seed=1", "problem.dim=[1,", "x=="]
    with pytest.raises(OverrideParseException) as theirs:
        OverridesParser.create().parse_overrides(bad)
    with pytest.raises(OverrideParseException) as mine:
        _parse(bad)
    assert str(mine.value) == str(theirs.value)


@dataclasses.dataclass
class Settings:
    n: int = 1


def test_a_config_that_does_not_pickle_is_deep_copied(monkeypatch):
    """A structured config whose class its module no longer holds (Hydra's plugin scan re-imports plugin
    modules) does not pickle: the cache keeps the config and hands out deep copies."""
    from hydra_plugins.metaopt_sweeper._sweeper import _frozen, _thawed

    cfg = OmegaConf.create({"launcher": OmegaConf.structured(Settings), "seed": 3})
    assert isinstance(_frozen(cfg), bytes) and _thawed(_frozen(cfg)) == cfg
    monkeypatch.setattr(sys.modules[__name__], "Settings", dataclasses.make_dataclass("Settings", [("n", int, 1)]))
    kept = _frozen(cfg)
    assert kept is cfg
    copy = _thawed(kept)
    assert copy == cfg and copy is not cfg
    copy.seed = 4
    assert cfg.seed == 3


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    env["PYTHONPATH"] = str(REPO) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _ours(main_pid: int) -> list[int]:
    """The processes of the sweep started as ``main_pid`` (its workers and jobs inherit its METAOPT_MAIN_PID)."""
    found = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit() or int(d.name) == main_pid:
            continue
        try:
            environ = (d / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if f"{MAIN_PID}={main_pid}".encode() in environ:
            found.append(int(d.name))
    return found


def _interrupt_when(args: list[str], ready, tmp_path: Path, deadline: float = 120.0) -> tuple[int, str, list[int]]:
    """Start ``python -m metaopt ARGS``, SIGINT its main process alone once ``ready(stderr so far)`` holds; its
    exit code, stderr and the processes of it still alive 10 s after the signal."""
    err_path = tmp_path / "stderr.txt"
    with open(err_path, "w") as err:
        proc = subprocess.Popen(
            [sys.executable, "-m", "metaopt", *args], cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=err, env=_env()
        )
    try:
        t0 = time.monotonic()
        while not ready(err_path.read_text()):
            assert proc.poll() is None, f"ended before the signal: {err_path.read_text()[-2000:]}"
            assert time.monotonic() - t0 < deadline, err_path.read_text()[-2000:]
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=60)
        t1 = time.monotonic()
        left = _ours(proc.pid)
        while left and time.monotonic() - t1 < 10:
            time.sleep(0.5)
            left = _ours(proc.pid)
        return code, err_path.read_text(), left
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_sigint_to_the_main_process_stops_a_sweep_while_it_composes_its_jobs(tmp_path):
    code, err, left = _interrupt_when(
        ["-m", "problem=sphere", "optimizer=random_search", "seed=range(20000)", "budget=10", "progress=false",
         "~hydra/callbacks", f"hydra.sweep.dir={tmp_path / 'sweep'}"],
        lambda err: "composing jobs:" in err,
        tmp_path,
    )  # fmt: skip
    assert code == 130, err[-2000:]
    assert "interrupted (Ctrl-C)" in err and not left
    assert not list((tmp_path / "sweep").glob("*/result.json"))  # nothing ran


def test_sigint_to_the_main_process_stops_a_sweep_and_its_workers_while_jobs_run(tmp_path):
    sweep = tmp_path / "sweep"
    code, err, left = _interrupt_when(
        ["-m", "problem=rastrigin", "optimizer=pso", "seed=range(4)", "budget=100000000", "progress=false",
         "hydra.launcher.n_jobs=2", "~hydra/callbacks", f"hydra.sweep.dir={sweep}"],
        lambda err: len(list(sweep.glob("*/.hydra"))) >= 2,  # two jobs started, in the workers' processes
        tmp_path,
    )  # fmt: skip
    assert code == 130, err[-2000:]
    assert "interrupted (Ctrl-C)" in err
    assert not left, f"still running after the sweep ended: {left}"
