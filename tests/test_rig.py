"""The composed rig: the four FMUs under the fmpy master, flying the paper's scenarios."""

import json
import sys

import numpy as np
import pytest

from fwmav.tools.cli import main
from fwmav.tools.experiments.run import run

PAPER_HORIZONTAL_M, PAPER_ALTITUDE_M = 0.07, 0.06  # section VI, RoboBee (Fig. 4)


def load(out):
    summary = json.loads((out / "summary.json").read_text())
    with open(out / "result.csv") as f:
        columns = f.readline().strip().split(",")
    data = np.loadtxt(out / "result.csv", delimiter=",", skiprows=1, ndmin=2)
    return summary, {name: data[:, i] for i, name in enumerate(columns)}


@pytest.fixture(scope="module")
def robobee_flight(build_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("robobee-hover")
    run("robobee-hover", out=out, build_dir=build_dir)
    return load(out)


@pytest.mark.slow
def test_robobee_takes_off_hovers_and_lands_within_the_papers_bounds(robobee_flight):
    summary, d = robobee_flight
    assert summary["status"] == "completed" and summary["end_time"] == 20.0
    assert summary["airborne_time_s"] > 14.0
    assert d["plant.r3"][d["time"] > 3.0].max() == pytest.approx(0.10, abs=0.005)  # hovered 10 cm up
    assert d["plant.airborne"][-1] == 0.0 and d["plant.r3"][-1] == 0.0  # back on the table
    assert summary["max_horizontal_error_m"] < PAPER_HORIZONTAL_M
    assert summary["max_altitude_error_m"] < PAPER_ALTITUDE_M
    # What this rig reaches (0.2 mm and 0.7 mm when written), with margin:
    assert summary["max_horizontal_error_m"] < 0.002
    assert summary["max_altitude_error_m"] < 0.005
    assert summary["max_roll_deg"] < 2.0 and summary["max_pitch_deg"] < 2.0
    assert summary["realtime_factor"] > 0


def test_multirate_mocap_changes_only_on_its_2_ms_grid(robobee_flight):
    _, d = robobee_flight
    ticks = np.rint(d["time"] / 0.0005).astype(int)
    assert np.array_equal(ticks, np.arange(len(ticks)))  # one row per base tick
    changed = np.flatnonzero(np.diff(d["mocap.r3_meas"]) != 0) + 1  # rows whose value is new
    # a mocap step starts on the 2-ms grid (tick % 4 == 0) and publishes at the next tick
    assert len(changed) > 0.9 * len(ticks) / 4
    assert np.all((ticks[changed] - 1) % 4 == 0)
    powered = (d["time"] > 1.001) & (d["time"] < 19.5)
    f_changed = np.flatnonzero(np.diff(d["controller.f"]) != 0) + 1
    assert np.isin(np.flatnonzero(powered), f_changed).mean() > 0.9  # 2 kHz while powered
    u_changed = np.flatnonzero(np.diff(d["actuation.u1"]) != 0) + 1
    assert np.isin(np.flatnonzero(powered), u_changed).mean() > 0.9  # the 100-Hz drive, sampled at 2 kHz


@pytest.mark.slow
def test_beeplus_holds_its_hover(build_dir, tmp_path):
    summary, d = load(run("beeplus-hover", out=tmp_path, build_dir=build_dir, stop_time=5.0)[1])
    assert summary["status"] == "completed"
    hover = d["time"] > 2.5
    assert np.abs(d["plant.r3"][hover] - 0.10).max() < 0.005
    assert np.hypot(d["plant.r1"][hover], d["plant.r2"][hover]).max() < 0.002


@pytest.mark.slow
def test_beeplus_altitude_flight_keeps_roll_and_pitch_within_10_degrees(build_dir, tmp_path):
    summary, d = load(run("beeplus-altitude", out=tmp_path, build_dir=build_dir)[1])
    assert summary["status"] in ("completed", "safety_cutoff")
    assert summary["max_roll_deg"] < 10.0 and summary["max_pitch_deg"] < 10.0
    # As in the paper, with no lateral control it drifts out of the safety box after a few seconds.
    assert summary["status"] == "safety_cutoff" and "left the safety box" in summary["reason"]
    assert 3.0 < summary["end_time"] < 9.0


@pytest.mark.slow
def test_one_seed_gives_one_result_and_another_seed_another(build_dir, tmp_path):
    outputs = []
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        _, out = run(
            "robobee-hover", out=tmp_path / name, build_dir=build_dir, stop_time=1.5, overrides={"mocap.seed": seed}
        )
        outputs.append((out / "result.csv").read_bytes())
    assert outputs[0] == outputs[1]
    assert outputs[0] != outputs[2]


@pytest.mark.slow
def test_a_safety_cutoff_keeps_the_files_and_exits_non_zero(build_dir, tmp_path, capsys):
    code = main(["run", "beeplus-altitude", "--build", str(build_dir), "--out", str(tmp_path), "--figures"])
    assert code == 3
    summary, d = load(tmp_path)
    assert summary["status"] == "safety_cutoff" and (tmp_path / "figure.png").stat().st_size > 0
    assert d["time"][-1] == pytest.approx(summary["end_time"])
    assert "safety cut-off" in capsys.readouterr().err


def test_an_fmu_error_keeps_the_files_and_exits_non_zero(build_dir, tmp_path, capsys):
    # Noise of 1e308 m overflows the measured position: the controller refuses it mid-flight.
    code = main(
        [
            "run",
            "robobee-hover",
            "--build",
            str(build_dir),
            "--out",
            str(tmp_path),
            "--set",
            "mocap.sigma_r=1e308",
            "--stop-time",
            "2",
        ]
    )
    assert code == 1
    summary, d = load(tmp_path)
    assert summary["status"] == "error"
    assert "controller" in summary["reason"] and "non-finite measurement" in summary["reason"]
    assert len(d["time"]) >= 2 and d["time"][-1] == pytest.approx(summary["end_time"])
    assert "error" in capsys.readouterr().err


def test_master_flies_the_documented_coupling_scheme_to_the_last_bit(build_dir, tmp_path):
    """tools.cosim.inprocess writes the scheme out over the bare components; the FMUs must agree exactly."""
    from fwmav.tools.cosim.inprocess import fly_in_process
    from fwmav.tools.experiments.scenarios import SCENARIOS

    _, d = load(run("robobee-hover", out=tmp_path, build_dir=build_dir, stop_time=3.0)[1])
    names = ["r1", "r2", "r3", "v1", "v2", "v3", "q0", "q1", "q2", "q3", "w1", "w2", "w3"]
    through_fmus = np.column_stack([d[f"plant.{n}"] for n in names])
    direct = fly_in_process(SCENARIOS["robobee-hover"].parameters(), 3.0)
    assert d["plant.r3"].max() > 0.02  # the comparison covers flight
    assert np.array_equal(through_fmus, direct)


def test_flying_our_fmus_leaves_no_copy_of_fwmav_on_the_path(build_dir, tmp_path):
    """pythonfmu puts an FMU's resources on the host's path: a process spawned after (a campaign's worker)
    would import the FMU's copy of fwmav, interpreted and of that build, instead of the installed one."""
    before = list(sys.path)
    run("robobee-hover", out=tmp_path, build_dir=build_dir, stop_time=0.01)
    assert sys.path == before
