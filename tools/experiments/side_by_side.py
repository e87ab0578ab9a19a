"""`fwmav plot`: the paper's unifying claim in one figure, robots' flights side by side.

One column per flight, the same rows for each: the position errors r - r_d (mm), roll and pitch
(deg), and the actuators' use, each command channel as a fraction of its limit (a_i over the
larger magnitude of a_min_i and a_max_i: 1 is a channel at its limit). By default the three
robots' hovers (scenarios.HOVERS: robobee-hover, beeplus-hover and quadrotor-hover), flown by the
same controller through the same FMUs.
"""

from pathlib import Path

import numpy as np

from fwmav.tools.analysis.compare import load_result
from fwmav.tools.analysis.wingbeat import rows_roll_pitch
from fwmav.tools.experiments.scenarios import SCENARIOS

FIGURE = "side-by-side.png"


def channel_limits(scenario: str) -> np.ndarray:
    """Each command channel's limit magnitude max(|a_min|, |a_max|) in the scenario's parameter set."""
    actuation = SCENARIOS[scenario].parameters()["actuation"]
    return np.array([max(abs(actuation[f"a_min{i}"]), abs(actuation[f"a_max{i}"])) for i in range(1, 5)])


def plot_side_by_side(flights: dict[str, Path], path: Path) -> None:
    """Draw the flights {scenario: result folder} side by side into `path` (a .png)."""
    from matplotlib.figure import Figure  # not pyplot: 0.2 s less to import, and no global state

    fig = Figure(figsize=(4.2 * len(flights), 8))
    axes = fig.subplots(3, len(flights), sharex="col", squeeze=False)
    for column, (scenario, folder) in enumerate(flights.items()):
        names, data = load_result(folder)
        col = {name: i for i, name in enumerate(names)}
        t = data[:, 0]
        errors, attitude, use = axes[:, column]
        for i in (1, 2, 3):
            reference = data[:, col[f"controller.rd{i}"]]
            if i == 3:
                reference = np.maximum(reference, 0.0)  # the landing reference ends below the table
            errors.plot(t, 1000 * (data[:, col[f"plant.r{i}"]] - reference), lw=0.8, label=f"$e_{i}$")
        roll, pitch = rows_roll_pitch(data, names)
        attitude.plot(t, roll, "C1", lw=0.8, label="roll")
        attitude.plot(t, pitch, "C2", lw=0.8, label="pitch")
        limits = channel_limits(scenario)
        for i in range(4):
            use.plot(t, data[:, col[f"actuation.a{i + 1}"]] / limits[i], lw=0.8, label=f"$a_{i + 1}$")
        robot = SCENARIOS[scenario].robot
        errors.set_title(f"{scenario} ({robot})", fontsize=10)
        use.set_xlabel("time (s)")
        use.set_ylim(-1.05, 1.05)
        if column == 0:
            errors.set_ylabel("position error (mm)")
            attitude.set_ylabel("angle (deg)")
            use.set_ylabel("channel / its limit")
        for ax in (errors, attitude, use):
            ax.legend(loc="upper right", fontsize=7)
    fig.suptitle("One controller, one method: the robots' flights side by side")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
