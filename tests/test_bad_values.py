"""Every number is checked where it enters: one line naming it, exit 1, before time 0.

Also: an Integer set through the wrong FMI call is refused by the FMU itself, seeds past an FMI
Integer go through `seed_high`, and a signal stops each of the other hosts at a tick as it
stops our master.
"""

import json
import os
import signal
import threading
import time
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from fwmav.tools.cli import main
from fwmav.tools.cosim.master import FmuLog
from fwmav.tools.experiments.run import run


def refused(capsys, build_dir, tmp_path, *argv):
    """Run robobee-hover with argv; assert exit 1 and one stderr line, nothing written; return the line."""
    out = tmp_path / "out"
    code = main(["run", "robobee-hover", "--build", str(build_dir), "--out", str(out), *argv])
    err = capsys.readouterr().err.strip()
    assert code == 1 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []
    return err


@pytest.mark.parametrize(
    "argv, named",
    [
        (["--stop-time", "inf"], "--stop-time inf: must be a finite number of seconds > 0"),
        (["--stop-time", "nan"], "--stop-time nan: must be a finite number of seconds > 0"),
        (["--stop-time", "-1"], "--stop-time -1.0: must be a finite number of seconds > 0"),
        (["--stop-time", "0.0001"], "stop time 0.0001 s is shorter than one base step (0.0005 s)"),
        (["--stop-time", "0.0012"], "stop time 0.0012 s is not a whole number of base steps (0.0005 s)"),
        (["--base-step", "0"], "--base-step 0.0: must be a finite number of seconds > 0"),
        (["--base-step", "inf"], "--base-step inf: must be a finite number of seconds > 0"),
        (["--base-step", "1e-9"], "base step 1e-09 s: must be at least 1e-06 s"),
        (["--record-every", "0"], "--record-every 0: must be a whole number from 1 to 2147483647"),
        (["--record-every", "99999999999999999999"], "--record-every 99999999999999999999: must be a whole number"),
        (["--set", "mocap.seed=1e400"], "--set 'mocap.seed=1e400': '1e400' is not a finite number"),
        (["--set", "mocap.seed=2147483648"], "parameter seed = 2147483648.0 is outside an FMI Integer's range"),
        (["--set", "mocap.seed=4294967296"], "parameter seed = 4294967296.0 is outside an FMI Integer's range"),
        (["--set", "mocap.seed=1.5"], "parameter seed = 1.5 must be an integer"),
        (["--set", "plant.a1=1"], "component plant has no parameter 'a1' in its parameter set"),
        (["--set", "plant.r1=1"], "component plant has no parameter 'r1' in its parameter set"),
        (
            ["--set", "mocap.period=1e-9"],
            "mocap: parameter period = 1e-09 s is not a whole multiple of the step size 0.002",
        ),
        (["--set", "plant.period=0.00051"], "plant: parameter period = 0.00051 s is not a whole multiple of the step"),
        (
            ["--set", "plant.drive_layout=1"],
            "parameter drive_layout must be the same in every component that has it: plant 1.0, actuation 0",
        ),
        (["--set", "plant.gain_error4=0.1"], "plant: parameters gain_error3 = 0.0 and gain_error4 = 0.1 must be 0"),
        (
            ["--set", "plant.gain_error3=1e-300"],
            "plant: parameters gain_error3 = 1e-300 and gain_error4 = 0.0 must be 0",
        ),
        (["--set", "plant.com_offset1=1e300"], "parameter com_offset1 = 1e+300 must be <= 0.01 (m)"),
        (["--set", "plant.gust_sigma=1e5"], "parameter gust_sigma = 100000.0 must be <= 10.0 (m/s)"),
        (["--set", "plant.wing1_detuning=0.02"], "parameter wing1_detuning = 0.02: a wing's resonance is the flapping"),
    ],
)
def test_a_bad_number_is_refused_by_name(capsys, build_dir, tmp_path, argv, named):
    assert named in refused(capsys, build_dir, tmp_path, *argv)


def edited(build_dir, tmp_path, old, new):
    """The robobee-hover archive with one string of its .ssd replaced."""
    source, target = build_dir / "ssp" / "robobee-hover.ssp", tmp_path / "edited.ssp"
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                assert old.encode() in data
                data = data.replace(old.encode(), new.encode(), 1)
            zout.writestr(item.filename, data)
    return target


def test_a_step_size_hint_that_shares_no_sane_base_step_is_refused_at_once_with_both_numbers(
    build_dir, tmp_path, capsys
):
    """0.002000001 s against 0.0005 s: a 1-ns base step, 2e12 schedule entries, was built before."""
    archive = edited(build_dir, tmp_path, 'osp:StepSizeHint value="0.002"', 'osp:StepSizeHint value="0.002000001"')
    started = time.perf_counter()
    code = main(["run", str(archive), "--out", str(tmp_path / "out")])
    assert code == 1 and time.perf_counter() - started < 10
    err = capsys.readouterr().err
    assert "component mocap: step size 0.002000001 s is not a whole multiple of the base step 0.0005 s" in err
    assert not (tmp_path / "out").exists()


def test_an_inline_override_of_an_input_through_the_master_is_refused(build_dir, tmp_path):
    """The master itself refuses to set anything but a parameter (an FMU's input is the wiring's)."""
    from fwmav.tools.cosim.master import Master, MasterError
    from fwmav.tools.ssp.structure import open_system

    system = open_system(build_dir / "ssp" / "robobee-hover.ssp", tmp_path)
    with pytest.raises(MasterError, match="plant.a1 is an input, not a parameter"):
        Master(system, tmp_path, overrides={"plant.a1": 1.0}).run(0.01)


def test_an_integer_set_through_fmi2SetReal_is_refused_by_the_fmu(build_dir, tmp_path):
    fmu = build_dir / "fmus" / "Mocap.fmu"
    description = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    log = FmuLog()
    slave = FMU2Slave(
        guid=description.guid,
        unzipDirectory=extract(str(fmu), unzipdir=str(tmp_path / "mocap")),
        modelIdentifier="Mocap",
        instanceName="mocap",
    )
    slave.instantiate(callbacks=log.callbacks, loggingOn=True)
    try:
        slave.setupExperiment(startTime=0.0)
        slave.setReal([vr["seed"]], [5.0])
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        assert (
            "fmi2SetReal on value reference" in log.errors("mocap")[0] and "seed (an Integer)" in log.errors("mocap")[0]
        )
        with pytest.raises(FMICallException, match="discard"):
            slave.doStep(0.0, 0.002)
    finally:
        slave.terminate()
        slave.freeInstance()


@pytest.mark.slow
def test_seed_high_reaches_seeds_past_an_fmi_integer_deterministically(build_dir, tmp_path):
    """seed + 2^31 seed_high: seed_high = 0 is the old generator; another seed_high another flight."""

    def fly(name, **seeds):
        summary, out = run(
            "robobee-hover",
            out=tmp_path / name,
            build_dir=build_dir,
            stop_time=0.1,
            overrides={f"mocap.{k}": v for k, v in seeds.items()},
        )
        assert summary["status"] == "completed"
        return np.loadtxt(out / "result.csv", delimiter=",", skiprows=1)

    default, zero_high = fly("a"), fly("b", seed=1, seed_high=0)
    high, high_again = fly("c", seed=1, seed_high=3), fly("d", seed=1, seed_high=3)
    assert np.array_equal(default, zero_high) and np.array_equal(high, high_again)
    assert not np.array_equal(default, high)


@pytest.mark.hosts
@pytest.mark.parametrize("host", ["fmpy", "ecos", "libcosim", "container"])
@pytest.mark.slow
def test_sigint_stops_every_host_at_a_tick_with_its_files(build_dir, tmp_path, host):
    """SIGINT from another thread 1.5 s in: the handler the run installs catches it in the main thread. The
    flight is 60 s, which no host flies in 1.5 s (ours flies 20 s in about 1 s)."""
    timer = threading.Timer(1.5, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        summary, out = run(
            "robobee-hover", out=tmp_path / host, build_dir=build_dir, stop_time=60.0, host=host, draw_figures=True
        )
    finally:
        timer.cancel()
    assert summary["status"] == "interrupted" and summary["signal"] == "SIGINT"
    assert 0 < summary["end_time"] < 60.0
    data = np.loadtxt(out / "result.csv", delimiter=",", skiprows=1)
    assert data[-1, 0] == pytest.approx(summary["end_time"], abs=1e-12)
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    assert (out / "figure.png").is_file() and not (tmp_path / f"{host}.partial").exists()
