"""The paced mode (`fwmav run --realtime`): ticks against the wall clock, the timing statistics,
the overload limit, and a flight that is the unpaced one to the bit."""

import json
import math
import time

import numpy as np
import pytest

from fwmav.tools.analysis.compare import load_result
from fwmav.tools.cli import main
from fwmav.tools.cosim.pacing import BIN_RATIO, Histogram, Pacer
from fwmav.tools.experiments.run import RunError, run


def test_the_histograms_percentiles_are_within_half_a_bin_of_the_exact_ones():
    rng = np.random.default_rng(3)
    values = np.concatenate([rng.lognormal(-9, 1.0, 20_000), np.zeros(100)])  # tens of us, and some zeros
    histogram = Histogram()
    for x in values:
        histogram.add(float(x))
    assert histogram.n == len(values) and histogram.largest == values.max()
    for p in (50, 90, 99):
        exact = np.percentile(values, p, method="inverted_cdf")
        assert histogram.percentile(p) == pytest.approx(exact, rel=math.sqrt(BIN_RATIO) - 1 + 1e-9)
    assert histogram.percentile(0.1) == 0.0  # the zeros
    assert Histogram().summary() == {"p50": None, "p99": None, "max": None}


def test_the_pacer_releases_every_tick_on_schedule_and_counts_an_overrun():
    pacer = Pacer(0.002, speed=1.0)
    starts = []
    with pacer.running():
        for k in range(50):
            pacer.wait(k)
            starts.append(time.perf_counter() - pacer.t0)
            if k == 20:
                time.sleep(0.005)  # a task of 5 ms in a 2-ms period: late past its deadline
            pacer.done(k)
    assert all(start >= k * 0.002 for k, start in enumerate(starts))  # never before its release
    # the late task delays the next two, and the schedule does not shift: tick 23 starts at its own release
    assert starts[21] > 21 * 0.002 + 0.002 and starts[23] < 23 * 0.002 + 0.0005
    s = pacer.summary()
    assert s["ticks"] == 50 and s["overruns"] >= 1 and s["execution_s"]["max"] >= 0.005
    assert s["longest_overrun_run"] >= 1


@pytest.mark.parametrize("speed", [1.0, 4.0])
def test_a_paced_run_takes_its_flight_time_over_the_speed_and_flies_the_unpaced_flight(build_dir, tmp_path, speed):
    summary, out = run(
        "robobee-hover", out=tmp_path / "paced", build_dir=build_dir, stop_time=1.0, realtime=True, speed=speed
    )
    assert summary["status"] == "completed", summary["reason"]
    assert 1.0 / speed <= summary["wall_time_s"] < 1.0 / speed + 0.5
    timing = summary["timing"]
    assert timing["ticks"] == 2000 and timing["speed"] == speed and timing["period_s"] == 0.0005 / speed
    for figure in ("execution_s", "lateness_s"):
        assert 0 <= timing[figure]["p50"] <= timing[figure]["p99"] <= timing[figure]["max"]
    assert 0 <= timing["longest_overrun_run"] <= timing["overruns"] <= 2000
    assert (out / "timing.png").stat().st_size > 10_000
    _, unpaced = run("robobee-hover", out=tmp_path / "unpaced", build_dir=build_dir, stop_time=1.0)
    assert np.array_equal(load_result(out)[1], load_result(unpaced)[1])  # to the last bit


def test_past_its_overload_limit_a_paced_run_halts_as_overrun_and_keeps_its_files(build_dir, tmp_path, capsys):
    out = tmp_path / "o"
    argv = ["run", "robobee-hover", "--build", str(build_dir), "--out", str(out), "--stop-time", "1"]
    assert main([*argv, "--realtime", "--speed", "1000", "--max-overruns", "3"]) == 6  # 0.5 us per tick
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "overrun" and "past --max-overruns 3" in summary["reason"]
    assert summary["timing"]["overruns"] == 4 and summary["timing"]["ticks"] == 4
    assert summary["end_time"] == pytest.approx(4 * 0.0005)
    assert len(load_result(out)[1]) == 5 and (out / "timing.png").is_file()
    assert "overrun" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"speed": 2.0}, "--speed and --max-overruns are options of the paced mode: add --realtime"),
        ({"max_overruns": 3}, "add --realtime"),
        ({"realtime": True, "host": "ecos"}, "--realtime paces the fmpy master, not ecos"),
        ({"realtime": True, "speed": 0.0}, "--speed 0.0: must be a finite number > 0"),
        ({"realtime": True, "speed": math.inf}, "--speed inf"),
        ({"realtime": True, "max_overruns": -1}, "--max-overruns -1: must be a whole number >= 0"),
        ({"realtime": True, "speed": 1e-300}, "--speed 1e-300: the 0.01-s flight would take 1e\\+298 s of wall time"),
    ],
)
def test_the_paced_options_are_refused_by_name_before_time_0(build_dir, tmp_path, options, message):
    with pytest.raises(RunError, match=message):
        run("robobee-hover", out=tmp_path / "o", build_dir=build_dir, stop_time=0.01, **options)
    assert not (tmp_path / "o").exists()
