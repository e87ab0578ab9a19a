"""`fwmav thrust-margin`: the paper's hypothesis for the failed Bee+ position flight, put to the rig.

The paper suspects that Bee+ lost its position flight to actuator saturation, from too
little thrust. This repeats `beeplus-hover` (four FMUs, our master) with each unimorph's
largest amplitude set so that the maximum lift is a given multiple of the weight: at level 0
the lift is k_f (v1 + v2 + v3 + v4), so a_max_i = margin x the hover amplitude m g / (4 k_f).
With `flapping`, it repeats `beeplus-hover-flapping`, whose wings' lift grows as v^2, so
a_max_i = sqrt(margin) x the hover amplitude (as `components.robots.with_flapping_wings`).
Each margin is flown with both of the driver's saturation modes (plain clipping, as a simple
driver does, and keeping the torques first). Each flight reports how long it lasted, how
much of its airborne time the actuation was saturated, and how it ended (a fall, with its time,
or a robot that never rose from the table, are reported as such: tools/experiments/run.py); table.csv,
summary.json and figure.png go to the result folder.
"""

import csv
import json
import math
import sys
from math import sqrt
from pathlib import Path

import numpy as np

from fwmav.components.actuation import SATURATE_CLIP, SATURATE_KEEP_TORQUE
from fwmav.components.plant import G
from fwmav.tools.experiments.run import run
from fwmav.tools.experiments.scenarios import SCENARIOS

MARGINS = (1.02, 1.03, 1.04, 1.05, 1.1, 1.2, 1.3, 1.5, 2.0)  # maximum lift / weight
SCENARIO = "beeplus-hover"
MODES = {SATURATE_CLIP: "clip", SATURATE_KEEP_TORQUE: "keep torque"}


def overrides_for(margin, flapping=False):
    """--set values that make the maximum lift `margin` weights."""
    nominal = SCENARIOS[SCENARIO].parameters()
    hover = nominal["plant"]["m"] * G / (4 * nominal["actuation"]["M_nom11"])
    return {f"actuation.a_max{i}": (sqrt(margin) if flapping else margin) * hover for i in (1, 2, 3, 4)}


def experiment(out, margins=MARGINS, build_dir="build", flapping=False):
    """Fly every margin; write the table, summary and figure into `out`; return the rows."""
    for margin in margins:
        if not (math.isfinite(margin) and margin > 0):
            raise ValueError(f"--margins {margin:g}: the maximum lift must be a finite positive multiple of the weight")
    if len(set(margins)) != len(margins):
        raise ValueError(f"--margins {' '.join(f'{m:g}' for m in margins)}: a margin is given twice")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scenario = f"{SCENARIO}-flapping" if flapping else SCENARIO
    rows = []
    for mode, margin in ((mode, margin) for mode in MODES for margin in margins):
        summary, _ = run(
            scenario,
            out=out / f"{MODES[mode].replace(' ', '-')}-{margin:g}",
            build_dir=build_dir,
            overrides={**overrides_for(margin, flapping), "actuation.saturation_mode": mode},
        )
        rows.append(
            {
                "saturation": MODES[mode],
                "margin": margin,
                "status": summary["status"],
                "signal": summary["signal"],
                "end_time_s": summary["end_time"],
                "airborne_time_s": summary["airborne_time_s"],
                "fell_at_s": summary["fell_at_s"],
                "saturated_fraction": summary["saturated_fraction"],
                "max_horizontal_error_m": summary["max_horizontal_error_m"],
                "max_altitude_error_m": summary["max_altitude_error_m"],
                "max_roll_deg": summary["max_roll_deg"],
                "max_pitch_deg": summary["max_pitch_deg"],
                "reason": summary["reason"],
            }
        )
        print(
            f"{MODES[mode]:<11} margin {margin:5.2f}: {summary['status']:<14} {summary['end_time']:6.3f} s, airborne "
            f"{summary['airborne_time_s']:6.3f} s, saturated {_percent(summary['saturated_fraction'])}, "
            f"horizontal error {_mm(summary['max_horizontal_error_m'])}; {summary['reason']}"
        )
        if summary["status"] == "interrupted":  # Ctrl-C stops the experiment, not only this flight
            print(f"fwmav: thrust-margin interrupted: {len(rows)} flights in the table", file=sys.stderr)
            break
    with open(out / "table.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (out / "summary.json").write_text(json.dumps({"scenario": scenario, "flights": rows}, indent=2) + "\n")
    _plot(rows, scenario, out / "figure.png")
    return rows


def _percent(x):
    return "   -" if x is None else f"{100 * x:5.1f} %"


def _mm(x):
    return "-" if x is None else f"{1000 * x:.1f} mm"


def _plot(rows, scenario, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, middle, bottom) = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    for colour, mode in zip(("C0", "C1"), MODES.values()):
        series = [r for r in rows if r["saturation"] == mode]
        if not series:  # an experiment stopped before this mode
            continue
        margins = np.array([r["margin"] for r in series])
        completed = np.array([r["status"] == "completed" for r in series])
        airborne = np.array([r["airborne_time_s"] for r in series])
        top.plot(margins, airborne, "-", color=colour, lw=1, label=mode)
        top.plot(margins[~completed], airborne[~completed], "rx", ms=8)
        saturated = [np.nan if r["saturated_fraction"] is None else 100 * r["saturated_fraction"] for r in series]
        middle.plot(margins, saturated, "o-", color=colour, lw=1, label=mode)
        tilt = [np.nan if r["max_pitch_deg"] is None else max(r["max_roll_deg"], r["max_pitch_deg"]) for r in series]
        bottom.semilogy(margins, tilt, "o-", color=colour, lw=1, label=mode)
    top.set_ylabel("airborne time (s)")
    top.set_title("red x: the flight did not complete (fell, grounded, safety cut-off or error)", fontsize=9)
    top.legend(fontsize=8)
    middle.set_ylabel("saturated (% of airborne time)")
    bottom.set_ylabel("largest roll or pitch (deg)")
    bottom.set_xlabel("maximum lift / weight")
    fig.suptitle(f"{scenario}: thrust margin against flight time and saturation")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
