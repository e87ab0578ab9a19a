"""A record that travels: the first GOLDEN_STOP seconds of one flight of each robot at each wing
level, its rows at every GOLDEN_STEP, committed in tests/golden/<scenario>/result.csv (written on the
machine docs/reproducibility.md names, with the lock's versions).

A flight here is compared to its record within TOLERANCE of each variable's range, as
`fwmav compare` measures, so that a machine that flies differently is seen and the difference
sized (the message lists the largest). `pytest tests/test_golden.py --write-golden` writes the
records anew: do so only for a change that means to change the flights, and say so in its commit.
"""

from pathlib import Path

import numpy as np
import pytest

from fwmav.components import robots
from fwmav.components.robots import ROBOTS
from fwmav.tools.analysis.compare import compare
from fwmav.tools.experiments.run import run
from fwmav.tools.experiments.scenarios import SCENARIOS

GOLDEN = Path(__file__).parent / "golden"
GOLDEN_STOP = 2.0  # s
GOLDEN_STEP = 0.1  # s
TOLERANCE = 1e-9  # of each variable's range over the record: libm or a compiler may differ in the last bits


def recorded_scenarios() -> list[str]:
    """The first scenario of each of our robots (not a plugin's) at each wing level (map, and
    flapping where it has wings)."""
    first = {}
    for scenario in SCENARIOS.values():
        first.setdefault((scenario.robot, scenario.flapping), scenario.name)
    ours = {name: entry for name, entry in ROBOTS.items() if entry.make.__module__.startswith(robots.__name__)}
    levels = [(robot, flapping) for robot, entry in ours.items() for flapping in (False, True)[: 1 + entry.has_wings]]
    assert set(levels) <= set(first), f"a robot and level with no scenario: {set(levels) - set(first)}"
    return [first[level] for level in levels]


def keep_every_step(flown: Path, record: Path) -> None:
    """record/result.csv: the header and the rows of flown/result.csv at whole multiples of GOLDEN_STEP, as written."""
    lines = (flown / "result.csv").read_text().splitlines()
    times = np.array([float(line.split(",", 1)[0]) for line in lines[1:]])
    steps = np.rint(times / GOLDEN_STEP)
    kept = [lines[0]] + [line for line, t, k in zip(lines[1:], times, steps) if abs(t - k * GOLDEN_STEP) < 1e-9]
    record.mkdir(parents=True, exist_ok=True)
    (record / "result.csv").write_text("\n".join(kept) + "\n")


@pytest.mark.parametrize("scenario", recorded_scenarios())
def test_a_short_flight_flies_as_its_committed_record(scenario, build_dir, tmp_path, request):
    flown = tmp_path / scenario
    run(scenario, out=flown, stop_time=GOLDEN_STOP, build_dir=build_dir)
    record = GOLDEN / scenario
    if request.config.getoption("--write-golden"):
        keep_every_step(flown, record)
    assert (record / "result.csv").is_file(), f"no record of {scenario}: pytest tests/test_golden.py --write-golden"
    report, instants = compare(record, flown)
    assert instants == round(GOLDEN_STOP / GOLDEN_STEP) + 1
    worst = [f"{name} {relative:.3g} ({absolute:.3g})" for name, absolute, relative in report[:5]]
    assert report[0][2] <= TOLERANCE, f"{scenario} differs from its record by, of each variable's range: {worst}"
