"""The same archives in other FMI hosts: ecos (ecospy and its command line), libcosim, the rig
as one fmu-manipulation-toolbox container in fmpy.simulate_fmu, and fmpy's own SSP simulator.

ecos and the container step the rig with our coupling scheme, so their flights must equal our
master's. libcosim
publishes a multirate component's outputs only when its step ends (docs/hosts.md): its flights
must equal that scheme written out over the components, and, given a mocap step that equals the
base step, ours. The tolerance is the issue's: 1e-9 of each plant state's range.
"""

import csv
import os
import subprocess
import tempfile
from contextlib import contextmanager

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import Parameter, ParameterSet

from fwmav.components.registry import REGISTRY
from fwmav.tools.analysis.compare import compare, load_result
from fwmav.tools.cli import main
from fwmav.tools.cosim.environment import environment_lines
from fwmav.tools.cosim.hosts import ecos_command
from fwmav.tools.cosim.inprocess import fly_in_process
from fwmav.tools.cosim.master import FmuLog
from fwmav.tools.experiments.run import run
from fwmav.tools.experiments.scenarios import SCENARIOS
from fwmav.tools.ssp.archive import repack
from fwmav.tools.ssp.structure import open_system

PLANT_STATES = [f"plant.{n}" for n in ("r1", "r2", "r3", "v1", "v2", "v3", "q0", "q1", "q2", "q3", "w1", "w2", "w3")]
TOLERANCE = 1e-9
FLIGHT_S = {
    "robobee-hover": 2.5,
    "beeplus-altitude": 1.5,
    "beeplus-hover": 1.5,  # lift-off included
    "robobee-hover-flapping": 2.5,
    "quadrotor-hover": 2.5,  # lift-off included
}


def largest_state_difference(folder_a, folder_b):
    """The largest difference of any plant state, relative to its range in folder_a."""
    report, rows = compare(folder_a, folder_b)
    assert rows > 1000
    return max(relative for name, _, relative in report if name in PLANT_STATES)


def states(folder):
    columns, data = load_result(folder)
    return data[:, [columns.index(n) for n in PLANT_STATES]], data


@pytest.fixture(scope="module")
def ours(build_dir, tmp_path_factory):
    """Our master's flight of each scenario, {scenario: result folder}."""
    return {
        name: run(name, out=tmp_path_factory.mktemp(name), build_dir=build_dir, stop_time=stop)[1]
        for name, stop in FLIGHT_S.items()
    }


@pytest.mark.hosts
@pytest.mark.slow
@pytest.mark.parametrize("host", ["ecos", "container"])
@pytest.mark.parametrize("scenario", FLIGHT_S)
def test_each_scenario_flies_in_ecos_and_in_the_container_as_in_our_master(scenario, host, ours, build_dir, tmp_path):
    summary, out = run(
        scenario, out=tmp_path, build_dir=build_dir, stop_time=FLIGHT_S[scenario], host=host, draw_figures=True
    )
    assert summary["status"] == "completed" and summary["host"] == host
    assert (out / "figure.png").stat().st_size > 0
    _, data = states(out)
    assert data[:, 0][-1] == FLIGHT_S[scenario] and states(out)[0][:, 2].max() > 0.005  # it flew
    assert largest_state_difference(ours[scenario], out) <= TOLERANCE


@pytest.mark.hosts("libcosim")
@pytest.mark.slow
@pytest.mark.parametrize("scenario", FLIGHT_S)
def test_libcosim_flies_each_scenario_as_end_of_step_publication_predicts(scenario, build_dir, tmp_path):
    stop = FLIGHT_S[scenario]
    summary, out = run(scenario, out=tmp_path, build_dir=build_dir, stop_time=stop, host="libcosim")
    assert summary["status"] == "completed" and summary["host"] == "libcosim"
    through_libcosim, data = states(out)
    predicted = fly_in_process(SCENARIOS[scenario].parameters(), stop, publish_at_step_end=True)[1:]
    assert data[0, 0] == 0.0005 and len(through_libcosim) == len(predicted)  # libcosim rows begin after its first step
    assert through_libcosim[:, 2].max() > 0.005
    # 1e-9 of each state's range, or a unit in the last place of its values where the range is smaller
    # (a level quadrotor's q0 spans 2e-7: 1e-9 of that is below the 2.2e-16 that separates doubles near 1)
    allowed = np.maximum(TOLERANCE * np.ptp(predicted, axis=0), np.spacing(np.abs(predicted).max(axis=0)))
    assert np.all(np.abs(through_libcosim - predicted).max(axis=0) <= allowed)


@pytest.mark.hosts("libcosim")
@pytest.mark.slow
def test_libcosim_differs_from_our_master_by_the_mocap_publication_delay_only(ours, build_dir, tmp_path):
    """libcosim shows the mocap's frame 3 ticks (1.5 ms) later than we do: a measured, bounded difference."""
    stop = FLIGHT_S["robobee-hover"]
    _, out = run("robobee-hover", out=tmp_path, build_dir=build_dir, stop_time=stop, host="libcosim")
    # The cause, seen in the rows: a frame taken at tick k (k % 4 == 0) appears at row k + 1 in our
    # master and at row k + 4, when the 2-ms step ends, in libcosim.
    for folder, row_of_frame in ((ours["robobee-hover"], 1), (out, 0)):
        columns, data = load_result(folder)
        rows = np.rint(data[:, 0] / 0.0005).astype(int)
        changed = rows[1:][np.diff(data[:, columns.index("mocap.r3_meas")]) != 0]
        assert len(changed) > 0.9 * len(rows) / 4 and np.all(changed % 4 == row_of_frame)
    # Its effect on 2.5 s of robobee-hover, measured: 1.5e-4 m in r3, 2.2e-6 m in r1 and r2.
    report = {name: absolute for name, absolute, _ in compare(ours["robobee-hover"], out)[0]}
    assert 1e-5 < report["plant.r3"] < 2e-4
    assert 1e-7 < max(report["plant.r1"], report["plant.r2"]) < 3e-6
    # With the mocap's step size equal to the base step the delay is gone, and all three hosts agree.
    archive = repack(
        build_dir / "ssp" / "robobee-hover.ssp", tmp_path / "mocap-every-tick.ssp", step_sizes={"mocap": 0.0005}
    )
    folders = {
        host: run(str(archive), out=tmp_path / host, build_dir=build_dir, stop_time=stop, host=host)[1]
        for host in ("fmpy", "libcosim", "ecos")
    }
    assert largest_state_difference(ours["robobee-hover"], folders["fmpy"]) == 0.0  # the mocap keeps 500 Hz itself
    assert largest_state_difference(folders["fmpy"], folders["libcosim"]) <= TOLERANCE
    assert largest_state_difference(folders["fmpy"], folders["ecos"]) <= TOLERANCE


@pytest.mark.hosts
@pytest.mark.parametrize("host", ["fmpy", "ecos", "libcosim", "container"])
def test_a_changed_parameter_reaches_each_host(host, ours, build_dir, tmp_path):
    """A lower hover point changes the climb; the same override gives the same flight in every host."""
    stop = FLIGHT_S["robobee-hover"]
    _, changed = run(
        "robobee-hover",
        out=tmp_path / "changed",
        build_dir=build_dir,
        stop_time=stop,
        overrides={"controller.hover3": 0.08, "mocap.seed": 7.0},
        host=host,
    )  # as --set gives it
    _, reference = run(
        "robobee-hover",
        out=tmp_path / "reference",
        build_dir=build_dir,
        stop_time=stop,
        overrides={"controller.hover3": 0.08, "mocap.seed": 7},
    )
    _, data = load_result(changed)
    columns = load_result(changed)[0]
    assert largest_state_difference(ours["robobee-hover"], changed) > 1e-3
    assert data[:, columns.index("controller.rd3")].max() < largest_rd3(ours["robobee-hover"]) - 1e-4
    if host != "libcosim":  # libcosim flies its own scheme: checked against it above
        assert largest_state_difference(reference, changed) <= TOLERANCE


def largest_rd3(folder):
    columns, data = load_result(folder)
    return data[:, columns.index("controller.rd3")].max()


@pytest.mark.hosts
@pytest.mark.parametrize("host", ["ecos", "libcosim", "container"])
@pytest.mark.parametrize(
    "assignment, named",
    [
        ("plant.m=-1", "robobee-hover.ssp: plant: parameter m = -1.0 must be > 0"),
        # the controller's own cross-check: once only 'fmi2DoStep failed with status 3' in the container
        ("controller.t_land=2", "robobee-hover.ssp: controller: "),
    ],
)
def test_a_refused_parameter_stops_the_run_before_another_host_starts(
    host, assignment, named, build_dir, tmp_path, capsys
):
    out = tmp_path / host
    argv = ["--build", str(build_dir), "--out", str(out), "--host", host, "--set", assignment, "--stop-time", "0.5"]
    code = main(["run", "robobee-hover", *argv])
    err = capsys.readouterr().err.strip()
    assert code == 1 and len(err.splitlines()) == 1
    assert named in err and assignment.split("=")[0].split(".")[1] in err
    assert not out.exists()  # refused before time 0: nothing written


@pytest.mark.hosts
@pytest.mark.parametrize("host", ["ecos", "libcosim", "container"])
def test_a_failure_mid_flight_stops_each_host_and_keeps_the_rows(host, build_dir, tmp_path):
    """ecos ignores a failed doStep: the failed FMU's NaN outputs stop the run all the same."""
    summary, out = run(
        "robobee-hover", out=tmp_path, build_dir=build_dir, stop_time=0.5, host=host, overrides={"mocap.sigma_r": 1e308}
    )
    assert summary["status"] == "error" and summary["end_time"] < 0.05
    assert "mocap." in summary["reason"] and "not go on" in summary["reason"]
    _, data = load_result(out)
    assert data[-1, 0] == pytest.approx(summary["end_time"]) and len(data) > 2


def test_an_fmu_that_fails_publishes_nan_so_no_host_flies_on_stale_values(build_dir):
    with initialised(build_dir, "Controller") as (slave, vr, log):
        assert slave.getReal([vr["f"]]) == [0.0]
        slave.setReal([vr["r1"]], [float("inf")])
        with pytest.raises(FMICallException, match="discard"):
            slave.doStep(0.0, 0.0005)
        assert "non-finite" in log.last("controller")
        assert all(np.isnan(slave.getReal([vr[n] for n in ("f", "tau1", "tau2", "tau3", "rd3")])))


@pytest.mark.hosts("ecos")
@pytest.mark.slow
def test_the_ecos_command_line_flies_the_archive_with_the_fwmav_env_lines(ours, build_dir, tmp_path):
    """A C++ host loads the Python FMUs given the preload and search path that `fwmav env` prints."""
    environment = dict(os.environ)
    for line in environment_lines():
        name, _, value = line.removeprefix("export ").partition("=")
        environment[name] = value
    stop = 1.5
    archive = build_dir / "ssp" / "robobee-hover.ssp"
    done = subprocess.run(
        [
            *ecos_command(),
            "simulate",
            "--path",
            str(archive),
            "--stepSize",
            "0.0005",
            "--stopTime",
            str(stop),
            "--parameterSet",
            "robobee-hover",
        ],
        cwd=tmp_path,
        env=environment,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    written = sorted(tmp_path.glob("*.csv"))
    assert written, f"ecos wrote no CSV: {done.stdout[-2000:]}"
    with open(written[0]) as f:
        rows = list(csv.reader(f))
    header = [h.strip().removesuffix("[REAL]").replace("::", ".") for h in rows[0]]  # iterations, time, c::v[REAL]
    values = np.array(rows[1:], dtype=float)
    time = values[:, header.index("time")]
    assert time[-1] == pytest.approx(stop, abs=0.0005)
    columns, data = load_result(ours["robobee-hover"])
    ticks = np.rint(time / 0.0005).astype(int)
    assert data[ticks, columns.index("plant.r3")].max() > 0.005  # it flew
    for name in PLANT_STATES:
        difference = np.abs(values[:, header.index(name)] - data[ticks, columns.index(name)]).max()
        assert difference <= 5e-7 + 1e-12, name  # ecos writes 6 decimals


@pytest.mark.hosts("container")
def test_the_container_keeps_the_safety_cutoff_of_beeplus_altitude(build_dir, tmp_path):
    summary, out = run("beeplus-altitude", out=tmp_path / "container", build_dir=build_dir, host="container")
    reference, ours = run("beeplus-altitude", out=tmp_path / "fmpy", build_dir=build_dir)
    assert summary["status"] == reference["status"] == "safety_cutoff"
    assert summary["end_time"] == reference["end_time"]
    assert largest_state_difference(ours, out) <= TOLERANCE


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_fmpy_ssp_cannot_start_the_rig_because_its_connections_start_at_zero(scenario, build_dir):
    """fmpy.ssp.simulate_ssp passes 0.0 along every connection in its first step, so the mocap
    is handed the quaternion (0, 0, 0, 0), which is not an attitude, and refuses it."""
    archive = build_dir / "ssp" / f"{scenario}.ssp"
    parameters = ParameterSet()  # it ignores the .ssd's bindings: names are component.variable
    with tempfile.TemporaryDirectory() as folder:
        for component in open_system(archive, folder).components:
            for name, (kind, value) in component.parameters.items():
                parameters.parameters.append(Parameter(name=f"{component.name}.{name}", type=kind, value=value))
    with pytest.raises(FMICallException, match="fmi2DoStep"):
        simulate_ssp(str(archive), stop_time=0.01, step_size=0.0005, parameter_set=parameters)


def test_a_mocap_fed_zeros_refuses_them_by_name(build_dir):
    """What simulate_ssp's first step does to the mocap, through its FMI interface."""
    with initialised(build_dir, "Mocap") as (slave, vr, log):
        slave.setReal([vr[n] for n in ("r1", "r2", "r3", "q0", "q1", "q2", "q3")], [0.0] * 7)
        with pytest.raises(FMICallException, match="discard"):
            slave.doStep(0.0, 0.002)
        assert "q=(0.0, 0.0, 0.0, 0.0) is not a unit quaternion" in log.last("mocap")


@contextmanager
def initialised(build_dir, model):
    """One of our FMUs through fmpy's FMI interface, initialised with its defaults."""
    fmu = build_dir / "fmus" / f"{model}.fmu"
    description = read_model_description(str(fmu))
    log = FmuLog()
    slave = FMU2Slave(
        guid=description.guid,
        unzipDirectory=extract(str(fmu)),
        modelIdentifier=description.coSimulation.modelIdentifier,
        instanceName=model.lower(),
    )
    slave.instantiate(callbacks=log.callbacks, loggingOn=True)
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        yield slave, {v.name: v.valueReference for v in description.modelVariables}, log
    finally:
        slave.terminate()
        slave.freeInstance()


def test_compare_passes_identical_folders_and_fails_a_difference_above_the_tolerance(ours, tmp_path, capsys):
    folder = ours["robobee-hover"]
    assert main(["compare", str(folder), str(folder)]) == 0
    assert f"{sum(len(c.outputs) for c in REGISTRY.values())} variables" in capsys.readouterr().out  # every output
    changed = tmp_path / "changed"
    changed.mkdir()
    lines = (folder / "result.csv").read_text().splitlines()
    columns = lines[0].split(",")
    row = lines[100].split(",")
    at = columns.index("plant.r3")
    row[at] = repr(float(row[at]) + 1e-3)  # 1 mm in one row: 1 % of the range
    lines[100] = ",".join(row)
    (changed / "result.csv").write_text("\n".join(lines) + "\n")
    assert main(["compare", str(folder), str(changed), "--tolerance", "0.02"]) == 0
    capsys.readouterr()
    assert main(["compare", str(folder), str(changed)]) == 1
    out, err = capsys.readouterr()
    assert out.splitlines()[1].split()[0] == "plant.r3"
    assert "plant.r3 differs by" in err and "above 1e-09" in err


def test_compare_of_a_missing_folder_is_a_one_line_error(ours, tmp_path, capsys):
    assert main(["compare", str(ours["robobee-hover"]), str(tmp_path / "nothing")]) == 1
    err = capsys.readouterr().err.strip()
    assert "result.csv: no such file" in err and len(err.splitlines()) == 1
