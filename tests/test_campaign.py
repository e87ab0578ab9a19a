"""Campaigns on real Dask clusters: a LocalCluster of worker processes, and `dask scheduler` with
`dask worker` processes; the same table whatever flies it, and nothing lost to a kill."""

import json
import math
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import psutil
import pyarrow.parquet as pq
import pytest

from fwmav.components.registry import REGISTRY
from fwmav.tools.build import ROOT
from fwmav.tools.campaign.execute import campaign, check_runs
from fwmav.tools.campaign.spec import MAX_RUNS, ROW_FIELDS, parse_spec, read_spec
from fwmav.tools.cli import main
from fwmav.tools.cosim.master import Master
from fwmav.tools.experiments.run import resolve, run
from fwmav.tools.experiments.scenarios import SCENARIOS
from fwmav.tools.ssp.structure import open_system

SPEC = """
target = "robobee-hover"
stop_time = 2.0
seed = 11
runs = 3

[grid]
"actuation.saturation_mode" = [0, 1]

[random]
"plant.m" = {distribution = "normal", mean = 1.0, std = 0.03, relative = true, low = 0.9, high = 1.1}
"mocap.sigma_r" = {distribution = "uniform", low = 0.0, high = 2e-4}
"""
MACHINE = {"worker", "wall_time_s", "realtime_factor", "task_time_s", "started_at"}  # what differs from run to run


def table(out):
    """runs.parquet without the columns that name the machine's speed and worker."""
    return [
        {k: v for k, v in row.items() if k not in MACHINE} for row in pq.read_table(out / "runs.parquet").to_pylist()
    ]


def write_spec(folder, text=SPEC, name="spec.toml"):
    path = Path(folder) / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def reference(tmp_path_factory, build_dir):
    """The spec flown on a 1-worker LocalCluster."""
    folder = tmp_path_factory.mktemp("reference")
    summary, out = campaign(write_spec(folder), folder / "out", workers=1, build_dir=build_dir)
    assert summary["status"] == "completed" and summary["counts"] == {"completed": 6}
    return table(out)


# -- the spec: draws, determinism, refusals -----------------------------------------------


def test_each_run_draws_from_its_own_seed_sequence_whatever_the_count():
    nominal = {"plant.m": 7.5e-5, "mocap.sigma_r": 1e-4}
    spec = parse_spec(SPEC, Path("s.toml"))
    runs = spec.runs(nominal)
    assert [r.id for r in runs] == list(range(6)) and spec.size == 6
    assert [r.values["actuation.saturation_mode"] for r in runs] == [0, 0, 0, 1, 1, 1]
    more = parse_spec(SPEC.replace("runs = 3", "runs = 5"), Path("s.toml")).runs(nominal)
    assert more[:3] == runs[:3]  # run i's values do not depend on how many runs follow
    assert len({r.seed for r in runs}) == 6 and all(0 <= r.seed < 2**31 for r in runs)
    masses = np.array([r.values["plant.m"] for r in more]) / 7.5e-5
    assert np.all((0.9 <= masses) & (masses <= 1.1)) and len(set(masses)) == len(masses)
    assert runs[0].overrides["mocap.seed"] == runs[0].seed
    other = parse_spec(SPEC.replace("seed = 11", "seed = 12"), Path("s.toml")).runs(nominal)
    assert [r.seed for r in other] != [r.seed for r in runs]


def test_a_lognormal_draw_has_its_median_and_a_normal_its_mean():
    spec = parse_spec(
        'target = "robobee-hover"\nruns = 4000\n[random]\n'
        '"plant.m" = {distribution = "lognormal", median = 2.0, sigma = 0.1}\n'
        '"plant.J11" = {distribution = "normal", mean = 3.0, std = 0.5}\n',
        Path("s.toml"),
    )
    runs = spec.runs({})
    m = np.array([r.values["plant.m"] for r in runs])
    j = np.array([r.values["plant.J11"] for r in runs])
    assert abs(np.median(m) - 2.0) < 0.02 and abs(np.std(np.log(m)) - 0.1) < 0.005
    assert abs(j.mean() - 3.0) < 0.03 and abs(j.std() - 0.5) < 0.02


def test_a_choice_draws_its_values_as_often_as_their_weights_say_and_each_run_its_gust_seed():
    spec = parse_spec(
        'target = "robobee-hover"\nruns = 6000\n[random]\n'
        '"mocap.latency" = {distribution = "choice", values = [1, 2, 3], weights = [2, 1, 1]}\n',
        Path("s.toml"),
    )
    runs = spec.runs({"plant.gust_seed": 1})
    latency = np.array([r.values["mocap.latency"] for r in runs])
    shares = [np.mean(latency == k) for k in (1, 2, 3)]
    assert shares == pytest.approx([0.5, 0.25, 0.25], abs=4 * math.sqrt(0.25 / 6000))
    assert runs[0].overrides["plant.gust_seed"] == runs[0].gust_seed != runs[0].seed
    assert len({r.gust_seed for r in runs}) > 5990
    before = parse_spec(SPEC, Path("s.toml")).runs({"plant.m": 7.5e-5, "mocap.sigma_r": 1e-4})
    assert all(r.gust_seed is None for r in before)  # a target without gusts: nothing to seed
    kept = parse_spec('gust_seed = "scenario"\n' + SPEC, Path("s.toml"))
    nominal = {"plant.m": 7.5e-5, "mocap.sigma_r": 1e-4, "plant.gust_seed": 1}
    assert [r.values for r in kept.runs(nominal)] == [r.values for r in before]


REFUSALS = {
    "an unknown key": ("colour = 1", "unknown key 'colour'"),
    "an unknown component": ('[grid]\n"rotor.kf" = [1.0]', "rotor.kf: no component 'rotor'"),
    "an unknown parameter": ('[grid]\n"plant.lift" = [1.0]', "plant.lift: component plant has no parameter 'lift'"),
    "a distribution without its arguments": (
        '[random]\n"plant.m" = {distribution = "normal", mean = 1.0}',
        "random.plant.m: a normal distribution needs std",
    ),
    "a distribution with a wrong argument": (
        '[random]\n"plant.m" = {distribution = "uniform", low = 1.0, high = 2.0, mean = 1.5}',
        "random.plant.m: a uniform distribution takes no 'mean'",
    ),
    "an unknown distribution": ('[random]\n"plant.m" = {distribution = "cauchy"}', "random.plant.m: give distribution"),
    "a grid value outside the range": ('[grid]\n"plant.m" = [7.5e-5, -1.0]', "grid.plant.m: plant.m = -1.0"),
    "a draw that reaches outside the range": (
        '[random]\n"plant.m" = {distribution = "normal", mean = 7.5e-5, std = 1e-5}',
        "random.plant.m: the normal reaches -inf, outside the parameter's range",
    ),
    "a count of zero": ("runs = 0", "runs = 0: must be a positive whole number"),
    "a count that is not whole": ("runs = 2.5", "runs = 2.5: must be a positive whole number"),
    "more than a million runs": (
        f'runs = {MAX_RUNS // 2}\n[grid]\n"actuation.saturation_mode" = [0, 1, 0]',
        f"{3 * (MAX_RUNS // 2)} runs, more than {MAX_RUNS}: give --force",
    ),
    "an Integer drawn at random": (
        '[random]\n"actuation.saturation_mode" = {distribution = "uniform", low = 0.0, high = 1.0}',
        "saturation_mode is an Integer; draw it from a choice or vary it in [grid]",
    ),
    "a choice with a value that is not whole": (
        '[random]\n"mocap.latency" = {distribution = "choice", values = [1, 2.5]}',
        "random.mocap.latency: value 2.5: parameter latency = 2.5 must be an integer",
    ),
    "a choice with a value outside the range": (
        '[random]\n"mocap.latency" = {distribution = "choice", values = [1, 200]}',
        "random.mocap.latency: value 200: parameter latency = 200 must be <= 100",
    ),
    "a choice with a weight per value missing": (
        '[random]\n"mocap.latency" = {distribution = "choice", values = [1, 2], weights = [1]}',
        "random.mocap.latency: weights = [1] must be one number >= 0 per value",
    ),
    "a choice whose weights sum to infinity": (
        '[random]\n"mocap.latency" = {distribution = "choice", values = [1, 2], weights = [1e308, 1e308]}',
        "random.mocap.latency: weights = [1e+308, 1e+308] must be one number >= 0 per value, not all 0, with a finite",
    ),
    "a relative choice of an Integer": (
        '[random]\n"mocap.latency" = {distribution = "choice", values = [1, 2], relative = true}',
        "random.mocap.latency: latency is an Integer: a relative choice would give fractions",
    ),
    "a relative choice of a parameter that is 0": (
        '[random]\n"plant.tau_offset1" = {distribution = "choice", values = [1.0, 2.0], relative = true}',
        "random.plant.tau_offset1: relative to the target's value 0, every draw is 0",
    ),
    "a choice without values": (
        '[random]\n"mocap.latency" = {distribution = "choice", values = []}',
        "random.mocap.latency: values = [] must be a list of finite numbers",
    ),
    "a gust seed varied with per-run seeds": (
        '[grid]\n"plant.gust_seed" = [1, 2]',
        "plant.gust_seed varies in the spec",
    ),
    "a seed varied with per-run seeds": ('[grid]\n"mocap.seed" = [1, 2]', "mocap.seed varies in the spec"),
    "not TOML": ("runs = = 3", "not a TOML file"),
    "TOML nested too deeply": ("x = " + "[" * 50_000, "not a TOML file a spec can be: its arrays or tables nest"),
    "a number no double holds": (f'[grid]\n"plant.m" = [{10**400}]', "grid.plant.m: plant.m = 1000"),
    "a relative draw of a parameter that is 0": (
        '[random]\n"plant.tau_offset1" = {distribution = "normal", mean = 1.0, std = 0.1, relative = true}',
        "random.plant.tau_offset1: relative to the target's value 0, every draw is 0",
    ),
    "a label named as a field of the row": (
        '[grid.x]\nid = [1, 2]\n"plant.m" = [7e-5, 8e-5]',
        "grid.x: the label 'id' is a field of every run's row",
    ),
    "a whole number no TOML integer holds": (
        '[grid]\n"mocap.latency" = [99999999999999999999]',
        "grid.mocap.latency: mocap.latency = 99999999999999999999: a parameter's value must be a finite number",
    ),
    "a label no TOML integer holds": (
        '[grid.x]\nsize = [99999999999999999999]\n"plant.m" = [7e-5]',
        "grid.x: size = 99999999999999999999: a label is text, a boolean or a finite number",
    ),
    "a label that is not finite": ('[grid.x]\nsize = [nan]\n"plant.m" = [7e-5]', "grid.x: size = nan: a label is"),
    "a log-normal whose draws overflow": (
        'runs = 20\n[random]\n"plant.J1" = {distribution = "lognormal", median = 1.0, sigma = 1000, relative = true}',
        "random.plant.J1: run 13 draws OverflowError: math range error, no finite number; narrow the lognormal",
    ),
    "a uniform wider than a double": (
        '[random]\n"plant.tau_offset1" = {distribution = "uniform", low = -1.7e308, high = 1.7e308}',
        "random.plant.tau_offset1: run 0 draws OverflowError",
    ),
    "a label of numbers and text": (
        '[grid.x]\nsize = [1, "big"]\n"plant.m" = [7e-5, 8e-5]',
        "grid.x: the label size's values must all be numbers, or all text",
    ),
}


def test_a_worker_whose_first_import_of_fwmav_tools_is_in_a_thread_starts():
    """Dask unpickles a task of over 10 MiB (a large archive) in a thread: the worker's first import of
    fwmav.tools happens there, where it cannot set SIGINT's handler, and must not fail."""
    script = "import threading; t = threading.Thread(target=__import__, args=('fwmav.tools',)); t.start(); t.join()"
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            script + "; import sys; sys.exit('fwmav.tools' not in sys.modules)",
            "--multiprocessing-fork",
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0 and "Error" not in done.stderr, done.stderr


@pytest.mark.parametrize("case", REFUSALS, ids=list(REFUSALS))
def test_a_bad_spec_is_refused_by_name_before_any_worker_starts(tmp_path, build_dir, capsys, case):
    text, message = REFUSALS[case]
    spec = write_spec(tmp_path, f'target = "robobee-hover"\nstop_time = 1.0\n{text}\n')
    out = tmp_path / "deep" / "er" / "out"
    assert main(["campaign", str(spec), "--out", str(out), "--build", str(build_dir), "--workers", "1"]) == 1
    err = capsys.readouterr().err
    assert message in err and str(spec) in err and len(err.strip().splitlines()) == 1, err
    assert list(tmp_path.iterdir()) == [spec]  # refused before its first run: no folder, not even its parents


def test_a_scheduler_that_does_not_answer_is_named_with_the_time_waited(tmp_path, build_dir, capsys):
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    args = ["campaign", str(write_spec(tmp_path)), "--out", str(tmp_path / "out"), "--build", str(build_dir)]
    started = time.monotonic()
    assert main([*args, "--scheduler", address, "--timeout", "2"]) == 1
    assert 2 <= time.monotonic() - started < 30
    err = capsys.readouterr().err
    assert f"--scheduler {address}: no Dask scheduler answered within 2 s" in err
    assert not (tmp_path / "out").exists()  # nothing flown, nothing written


def test_a_scheduler_without_workers_is_named_before_anything_is_written(tmp_path, build_dir, capsys):
    log = open(tmp_path / "dask.log", "w")
    scheduler, address = start_scheduler(tmp_path, log)
    try:
        args = ["campaign", str(write_spec(tmp_path)), "--out", str(tmp_path / "out"), "--build", str(build_dir)]
        assert main([*args, "--scheduler", address, "--timeout", "1"]) == 1
        assert f"--scheduler {address}: no worker joined it within 1 s" in capsys.readouterr().err
        assert not (tmp_path / "out").exists()
    finally:
        end_cluster([scheduler])
        log.close()


BROKEN_AT_START = """
import importlib.abc, os, sys, time


class BrokenAtFwmav(importlib.abc.MetaPathFinder):
    "A worker that dies or hangs as its first task imports fwmav's campaign worker (a broken install)."

    def find_spec(self, name, path=None, target=None):
        if name == "fwmav.tools.campaign.worker":
            os._exit(1) if "{how}" == "dies" else time.sleep(600)


sys.meta_path.insert(0, BrokenAtFwmav())
"""


@pytest.mark.slow
@pytest.mark.parametrize(
    "how, message",
    [
        ("dies", "no worker could hold the archive: KilledWorker"),  # the nanny restarts it, it dies again
        ("hangs", "no worker held the archive within 5 s (--timeout)"),
    ],
)
def test_a_cluster_whose_workers_break_as_they_start_ends_the_campaign_with_an_error(
    tmp_path, build_dir, capsys, how, message
):
    """Within --timeout or Dask's allowed failures, with a message; before, a KilledWorker ended it with
    "Can not use replicate to delete data", and a worker that hangs kept it waiting for ever."""
    (tmp_path / "broken_at_start.py").write_text(BROKEN_AT_START.replace("{how}", how))
    log = open(tmp_path / "dask.log", "w")
    scheduler, address = start_scheduler(tmp_path, log)
    processes = [scheduler]
    try:
        processes.append(dask_process("worker", address, "--nthreads", "1",
                                      "--preload", str(tmp_path / "broken_at_start.py"), log=log))  # fmt: skip
        args = ["campaign", str(write_spec(tmp_path)), "--out", str(tmp_path / "out"), "--build", str(build_dir)]
        started = time.monotonic()
        assert main([*args, "--scheduler", address, "--timeout", "5"]) == 1
        assert time.monotonic() - started < 120
        assert message in capsys.readouterr().err
        summary = json.loads((tmp_path / "out" / "summary.json").read_text())
        assert summary["status"] == "error" and message in summary["reason"] and summary["flown_now"] == 0
    finally:
        end_cluster(processes, grace=0)  # a hanging worker does not end on SIGTERM
        log.close()


def test_a_corrupt_fmu_in_the_archive_is_refused_before_any_worker_starts(tmp_path, build_dir, capsys):
    archive = tmp_path / "bad.ssp"
    with zipfile.ZipFile(build_dir / "ssp" / "robobee-hover.ssp") as good, zipfile.ZipFile(archive, "w") as bad:
        for member in good.infolist():
            data = good.read(member)
            bad.writestr(member, data[:1000] if member.filename.endswith("Controller.fmu") else data)
    spec = write_spec(tmp_path, 'target = "bad.ssp"\nstop_time = 0.05\n')
    assert main(["campaign", str(spec), "--out", str(tmp_path / "out"), "--build", str(build_dir)]) == 1
    err = capsys.readouterr().err
    assert "Controller.fmu" in err and str(spec) in err and not (tmp_path / "out").exists()


def test_a_folder_of_another_campaign_is_refused(tmp_path, build_dir, capsys):
    spec = write_spec(tmp_path, SPEC.replace("stop_time = 2.0", "stop_time = 0.01").replace("runs = 3", "runs = 1"))
    assert (
        main(["campaign", str(spec), "--out", str(tmp_path / "out"), "--build", str(build_dir), "--workers", "1"]) == 0
    )
    other = write_spec(tmp_path, SPEC.replace("stop_time = 2.0", "stop_time = 0.02"), "other.toml")
    assert main(["campaign", str(other), "--out", str(tmp_path / "out"), "--build", str(build_dir)]) == 1
    assert "holds the runs of another spec" in capsys.readouterr().err
    assert len(table(tmp_path / "out")) == 2


@pytest.mark.parametrize("shipped", sorted(p.name for p in (ROOT / "ssp" / "campaigns").glob("*.toml")))
def test_every_shipped_campaign_spec_passes_its_checks(tmp_path, build_dir, shipped):
    spec = read_spec(ROOT / "ssp" / "campaigns" / shipped)
    archive, _ = resolve(spec.target, build_dir)
    runs = check_runs(spec, archive, open_system(archive, tmp_path / "system"))
    assert len(runs) == spec.size > 1
    if spec.per_run_gust_seed:  # every shipped target has gusts: each run flies its own wind
        assert len({r.overrides["plant.gust_seed"] for r in runs}) == len(runs) == len({r.gust_seed for r in runs})


def test_a_normal_truncated_far_in_its_upper_tail_is_drawn_there():
    spec = parse_spec(
        'target = "robobee-hover"\nruns = 50\n[random]\n'
        '"plant.m" = {distribution = "normal", mean = 1.0, std = 0.01, low = 1.09, high = 1.2}\n',
        Path("s.toml"),
    )
    drawn = [r.values["plant.m"] for r in spec.runs({})]
    assert all(1.09 <= x <= 1.2 for x in drawn) and np.mean(drawn) < 1.1  # hugging the truncation


def test_a_lognormal_may_vary_a_parameter_that_must_be_positive(tmp_path, build_dir):
    spec = parse_spec(
        'target = "robobee-hover"\nruns = 3\n[random]\n'
        '"plant.J1" = {distribution = "lognormal", median = 1.0, sigma = 0.2, relative = true}\n',
        tmp_path / "s.toml",
    )
    archive, _ = resolve(spec.target, build_dir)
    runs = check_runs(spec, archive, open_system(archive, tmp_path / "system"))
    assert all(r.overrides["plant.J1"] > 0 for r in runs) and len({r.overrides["plant.J1"] for r in runs}) == 3


# -- a worker reuses its FMUs -------------------------------------------------------------


def test_a_reset_rig_flies_as_a_fresh_one_to_the_bit(tmp_path, build_dir):
    system = open_system(build_dir / "ssp" / "robobee-hover.ssp", tmp_path / "system")
    fresh = Master(system, tmp_path / "a", overrides={"mocap.seed": 5}).run(0.5)
    with Master(system, tmp_path / "b") as master:
        master.fly(0.5, overrides={"mocap.seed": 9, "plant.m": 8e-5})
        again = master.fly(0.5, overrides={"mocap.seed": 5})
    columns = 1 + sum(len(c.outputs) for c in REGISTRY.values())  # time, then every registered output
    assert np.array_equal(fresh.data, again.data) and fresh.data.shape == again.data.shape == (1001, columns)


# -- the same table, whatever flies it ----------------------------------------------------


@pytest.mark.slow
def test_two_workers_give_the_table_of_one_and_of_the_runs_flown_one_by_one(tmp_path, build_dir, reference):
    summary, out = campaign(write_spec(tmp_path), tmp_path / "two", workers=2, build_dir=build_dir, keep="all")
    assert table(out) == reference
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert len({row["worker"] for row in rows}) == 2
    varied = set(parse_spec(SPEC, tmp_path / "spec.toml").varied())
    assert all(set(row) - varied <= ROW_FIELDS for row in rows)  # no label can take a field's name
    spec = parse_spec(SPEC, tmp_path / "spec.toml")
    nominal = {"plant.m": SCENARIOS["robobee-hover"].parameters()["plant"]["m"]}  # for the relative draw
    for row, drawn in zip(reference, spec.runs(nominal)):
        alone, folder = run("robobee-hover", tmp_path / f"alone-{row['id']}", 2.0, drawn.overrides, build_dir)
        assert {k: alone[k] for k in row if k in alone and k not in MACHINE} == {
            k: row[k] for k in row if k in alone and k not in MACHINE
        }
        assert (out / "runs" / str(row["id"]) / "result.csv").read_bytes() == (folder / "result.csv").read_bytes()
    assert summary["metrics"]["max_horizontal_error_m"]["runs"] == 6
    assert (out / "campaign.png").stat().st_size > 0


def dask_process(*argv, log):
    return subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_" + argv[0], *argv[1:]],
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def start_scheduler(folder, log):
    """A `dask scheduler` on a free local port, and its address once its scheduler file is written."""
    path = folder / "scheduler.json"
    scheduler = dask_process("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                             "--scheduler-file", str(path), log=log)  # fmt: skip
    deadline = time.monotonic() + 60
    while True:  # the file may exist before the scheduler has written it whole
        try:
            return scheduler, json.loads(path.read_text())["address"]
        except (OSError, ValueError, KeyError):
            if time.monotonic() > deadline:
                end_cluster([scheduler])
                raise
            time.sleep(0.1)


def end_cluster(processes, grace=20.0):
    """Stop [scheduler, worker, ...] from dask_process, the workers first: a nanny that sees its scheduler
    go first may start a new worker after the signal, which then waits for the scheduler for ever. A
    group still there after `grace` s (a hanging worker) is killed; no process outlives the test."""
    for process in processes[::-1]:
        os.killpg(process.pid, signal.SIGTERM)
        try:
            process.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            pass
        try:
            os.killpg(process.pid, signal.SIGKILL)  # what is left of its group: a worker its nanny started
        except ProcessLookupError:
            pass
        process.wait(timeout=60)


@pytest.mark.slow
def test_an_existing_cluster_flies_the_same_table_and_survives_a_killed_worker(
    tmp_path, build_dir, reference, wait_for_runs
):
    log = open(tmp_path / "dask.log", "w")
    scheduler, address = start_scheduler(tmp_path, log)
    processes = [scheduler]
    try:
        for i in range(2):
            processes.append(dask_process("worker", address, "--nthreads", "1", "--no-dashboard",
                                          "--local-directory", str(tmp_path / f"w{i}"), log=log))  # fmt: skip
        command = subprocess.Popen(
            [sys.executable, "-m", "fwmav.tools.cli", "campaign", str(write_spec(tmp_path)), "--out",
             str(tmp_path / "out"), "--scheduler", address, "--build", str(build_dir)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        wait_for_runs(tmp_path / "out" / "runs.sqlite", 1, command)
        flying = psutil.Process(processes[1].pid).children()  # the nanny's worker process
        assert flying
        for worker in flying:
            worker.kill()
        stdout, stderr = command.communicate(timeout=300)
        assert command.returncode == 0, stderr
        assert table(tmp_path / "out") == reference
    finally:
        end_cluster(processes)
        log.close()


LONG = """
target = "robobee-hover"
stop_time = 4.0
seed = 5
runs = 8

[random]
"mocap.sigma_r" = {distribution = "uniform", low = 0.0, high = 2e-4}
"""


def start_campaign(folder, build_dir, timeout):
    """`dask scheduler`, one `dask worker` and `fwmav campaign` of the 8 runs of LONG on them, with
    `--timeout`; (the processes, as for end_cluster, the command, the scheduler's address)."""
    (folder / "scheduler.json").unlink(missing_ok=True)  # a scheduler before this one's
    log = open(folder / "dask.log", "a")
    scheduler, address = start_scheduler(folder, log)
    worker = dask_process("worker", address, "--nthreads", "1", "--no-dashboard",
                          "--local-directory", str(folder / "w"), log=log)  # fmt: skip
    argv = [sys.executable, "-m", "fwmav.tools.cli", "campaign", str(write_spec(folder, LONG)), "--out",
            str(folder / "out"), "--timeout", str(timeout), "--build", str(build_dir)]  # fmt: skip
    command = subprocess.Popen(
        [*argv, "--scheduler", address], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    log.close()  # the processes have it
    return [scheduler, worker], command, address


def stop_all(processes, command):
    """The command killed if still there, the scheduler woken (SIGCONT) and the cluster ended."""
    if command.poll() is None:
        command.kill()
        command.communicate()
    try:
        os.kill(processes[0].pid, signal.SIGCONT)
    except ProcessLookupError:
        pass
    end_cluster(processes)


def kept_runs(out):
    """The runs in OUT's store; nothing else left behind (no .partial file, .work folder or lock)."""
    assert not [p.name for p in out.iterdir() if p.name.endswith(".partial") or p.name == ".work"]
    assert not (out.parent / f".{out.name}.lock").exists()
    with sqlite3.connect(out / "runs.sqlite") as store:
        return store.execute("SELECT count(*) FROM runs").fetchone()[0]


@pytest.mark.slow
@pytest.mark.parametrize("how", [signal.SIGSTOP, signal.SIGKILL], ids=["frozen", "killed"])
def test_a_scheduler_lost_mid_campaign_ends_it_within_the_timeout_and_the_same_command_completes_it(
    tmp_path, build_dir, wait_for_runs, how
):
    """Frozen (its connections stay open: nothing but its silence says so) or killed, the scheduler is
    the machine's failure: the runs recorded are kept, the missing ones flown by the same command."""
    processes, command, address = start_campaign(tmp_path, build_dir, timeout=3)
    try:
        wait_for_runs(tmp_path / "out" / "runs.sqlite", 1, command)
        os.kill(processes[0].pid, how)
        lost = time.monotonic()
        _, stderr = command.communicate(timeout=60)
        waited = time.monotonic() - lost
    finally:
        stop_all(processes, command)
    assert command.returncode == 1, stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "error" and address in summary["reason"], summary["reason"]
    if how == signal.SIGSTOP:
        assert "has not answered for 3." in summary["reason"] and "(--timeout 3)" in summary["reason"]
        assert 3 <= waited < 10  # the bound, then the table written (a Python that plots): not for ever
    else:
        assert waited < 10
    kept = kept_runs(tmp_path / "out")
    assert 1 <= kept < 8 and summary["counts"] == {"completed": kept} and summary["flown_now"] == kept
    assert len(pq.read_table(tmp_path / "out" / "runs.parquet")) == kept
    processes, command, _ = start_campaign(tmp_path, build_dir, timeout=3)  # a working scheduler
    try:
        stdout, stderr = command.communicate(timeout=300)
    finally:
        stop_all(processes, command)
    assert command.returncode == 0, stderr
    assert f"8 runs (8 completed); {8 - kept} flown now" in stdout


@pytest.mark.slow
@pytest.mark.parametrize("runs", [0, 1], ids=["before-the-first-run", "mid-campaign"])
def test_a_signal_ends_the_wait_on_a_frozen_scheduler_at_once(tmp_path, build_dir, wait_for_runs, runs):
    """Frozen as soon as the command has its client (then it asks for the workers, replicates the
    archive) or once a run is recorded (it waits for results); --timeout 60 does not end it, SIGTERM does."""
    processes, command, address = start_campaign(tmp_path, build_dir, timeout=60)
    try:
        if runs:
            wait_for_runs(tmp_path / "out" / "runs.sqlite", runs, command)
        else:
            deadline = time.monotonic() + 60
            while not (tmp_path / "out" / "summary.json").exists() and time.monotonic() < deadline:
                time.sleep(0.005)
        os.kill(processes[0].pid, signal.SIGSTOP)
        time.sleep(2)
        assert command.poll() is None
        command.send_signal(signal.SIGTERM)
        stopped = time.monotonic()
        _, stderr = command.communicate(timeout=60)
        waited = time.monotonic() - stopped
    finally:
        stop_all(processes, command)
    assert command.returncode == 143 and waited < 10, (waited, stderr)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["reason"] == "stopped by SIGTERM"
    assert summary["counts"] == ({"completed": kept_runs(tmp_path / "out")} if runs else {})


CRASHER = '''
"""A throwaway part whose process dies at t = 0.01 s when `crash` is 1, as an FMU that segfaults."""
import os
import signal

from fwmav.components.parameters import Parameter, check
from fwmav.components.registry import REGISTRY, Component, Port, register

PARAMETERS = (Parameter("period", "s", "sample period", positive=True), Parameter("crash", "1", "1: die", integer=True))


class Crasher:
    def __init__(self, params):
        self.crash = check(PARAMETERS, params)["crash"]

    def sample(self, t, inputs):
        if self.crash and t >= 0.01:
            os.kill(os.getpid(), signal.SIGKILL)

    def outputs(self):
        return (0.0,)


if "crasher" not in REGISTRY:  # in a worker's process, the FMU's import registers it
    from pathlib import Path

    here = Path(__file__).parent
    register(Component("crasher", "Crasher", "dies on request", Crasher, PARAMETERS,
                       inputs=(Port("z", "m", "altitude"),), outputs=(Port("alive", "1", "always 0"),),
                       sampled=True, defaults={"period": 0.002, "crash": 0},
                       sources=(here / "crasher_model.py",), wrapper=here / "Crasher.py"),
             connections=[("plant", "r3", "crasher", "z")])
'''


@pytest.fixture
def crasher(tmp_path, monkeypatch):
    """The crasher registered for one test, its FMUs and an archive with it; unregistered after."""
    from fwmav.components.registry import unregister
    from fwmav.tools.build import build_fmus
    from fwmav.tools.ssp.write import pack_archive, write_ssp_folder

    (tmp_path / "crasher_model.py").write_text(CRASHER)
    (tmp_path / "Crasher.py").write_text(
        "from fwmav_slave import Fmi2Slave\n\nimport crasher_model  # noqa: F401\n\n\n"
        'class Crasher(Fmi2Slave):\n    component = "crasher"\n'
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    import crasher_model  # noqa: F401  (registers it)

    try:
        build_fmus(tmp_path / "build")
        parameters = SCENARIOS["robobee-hover"].parameters()
        write_ssp_folder(
            tmp_path / "ssp", tmp_path / "build" / "fmus", {"robobee-hover": parameters}, "robobee-hover", 0.05
        )
        archive = tmp_path / "crasher.ssp"
        pack_archive(archive, tmp_path / "ssp", tmp_path / "build" / "fmus", "robobee-hover", parameters, 0.05)
        yield archive
    finally:
        unregister("crasher")
        monkeypatch.delitem(sys.modules, "crasher_model")


@pytest.mark.slow
def test_a_run_that_kills_its_worker_is_flown_once_more_then_left_unrecorded_for_the_next_command(tmp_path, crasher):
    """A worker that dies may be the run's crash or the machine's (killed, out of memory): no result of the run."""
    spec = write_spec(tmp_path, f'target = "{crasher}"\nstop_time = 0.05\n[grid]\n"crasher.crash" = [0, 1, 0]\n')
    summary, out = campaign(spec, tmp_path / "out", workers=2, build_dir=tmp_path / "build")
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert [(row["id"], row["status"]) for row in rows] == [(0, "completed"), (2, "completed")]
    assert summary["status"] == "error" and summary["lost_runs"] == [1] and summary["counts"] == {"completed": 2}
    assert "1 runs are not recorded: runs 1 lost their worker each time they flew" in summary["reason"]
    again, _ = campaign(spec, tmp_path / "out", workers=1, build_dir=tmp_path / "build")
    assert again["flown_now"] == 0 and again["lost_runs"] == [1]  # flown again, lost again


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.0, 0.3, 0.8])
def test_ctrl_c_while_the_local_cluster_starts_interrupts_the_campaign_and_no_worker(tmp_path, build_dir, delay):
    # at 0 s a worker's process would not ignore SIGINT yet: it starts with SIGINT blocked, so no
    # worker dies of it (with a traceback), and the command sees the interruption once it is up
    argv = [sys.executable, "-m", "fwmav.tools.cli", "campaign", str(write_spec(tmp_path)), "--out",
            str(tmp_path / "out"), "--workers", "2", "--build", str(build_dir)]  # fmt: skip
    command = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 60
    while not (tmp_path / "out" / ".work" / "dask").exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(delay)  # the workers' processes are starting
    os.killpg(command.pid, signal.SIGINT)
    _, stderr = command.communicate(timeout=120)
    assert command.returncode == 130 and "fwmav: error" not in stderr and "Traceback" not in stderr, stderr
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["status"] == "interrupted"


STOPS = {  # how the command is stopped: (signal, to its whole process group as a terminal's Ctrl-C, exit code)
    "ctrl-c": (signal.SIGINT, True, 130),
    "sigterm": (signal.SIGTERM, False, 143),
    "kill-9": (signal.SIGKILL, False, -9),
}


@pytest.mark.slow
@pytest.mark.parametrize("how", STOPS)
def test_a_stopped_campaign_keeps_its_runs_and_the_same_command_completes_it(
    tmp_path, build_dir, reference, how, wait_for_runs
):
    number, group, code = STOPS[how]
    spec = write_spec(tmp_path)
    argv = [sys.executable, "-m", "fwmav.tools.cli", "campaign", str(spec), "--out", str(tmp_path / "out"),
            "--workers", "2", "--build", str(build_dir)]  # fmt: skip
    (tmp_path / "tmp").mkdir()
    env = {**os.environ, "TMPDIR": str(tmp_path / "tmp")}
    command = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, env=env
    )
    wait_for_runs(tmp_path / "out" / "runs.sqlite", 2, command)
    workers = psutil.Process(command.pid).children(recursive=True)
    assert len(workers) >= 2
    os.killpg(command.pid, number) if group else command.send_signal(number)
    _, stderr = command.communicate(timeout=120)
    assert command.returncode == code, stderr
    assert "KeyboardInterrupt" not in stderr  # no worker took the Ctrl-C as its own
    assert list((tmp_path / "tmp").iterdir()) == []  # nothing written outside the campaign's folder
    psutil.wait_procs(workers, timeout=30)  # a worker whose command was killed outright ends too
    assert not [w for w in workers if w.is_running() and w.status() != psutil.STATUS_ZOMBIE]
    kept = sqlite3.connect(tmp_path / "out" / "runs.sqlite").execute("SELECT count(*) FROM runs").fetchone()[0]
    assert 2 <= kept < 6
    by_id = {row["id"]: row for row in reference}
    if number != signal.SIGKILL:
        assert f"campaign interrupted: stopped by {signal.Signals(number).name}" in stderr
        summary = json.loads((tmp_path / "out" / "summary.json").read_text())
        assert summary["status"] == "interrupted" and sum(summary["counts"].values()) == kept
        partial = table(tmp_path / "out")
        assert len(partial) == kept and partial == [by_id[row["id"]] for row in partial]
    else:
        assert json.loads((tmp_path / "out" / "summary.json").read_text())["status"] == "running"
    again = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"6 runs (6 completed); {6 - kept} flown now" in again.stdout
    assert table(tmp_path / "out") == reference
