"""`fwmav failure-study`: which hypothesis explains the Bee+ position flight that failed (Fig. 7)?

Each hypothesis is a knob swept over its documented plausible range (docs/as-built.md) while the
others stay as designed: too little thrust (the largest lift over the weight, with the driver
keeping the torques first as designed, or clipping each channel as a simple driver does), mocap latency, the
velocity filter's lambda, the actuators' bandwidth (the lift lag), the downwash pitch coupling and
a fabrication pitch-torque offset; then combinations of their documented upper values. Every point
is flown RUNS times with its own mocap noise, and every flight is classified by the failure
signature (tools.analysis.signature). One campaign (a linked grid axis: each point sets every
knob); the report (table.csv, report.md, figure.png) says which hypotheses produce the signature,
at which values and how often.
"""

import csv
from pathlib import Path

import numpy as np

from fwmav.components.actuation import SATURATE_CLIP, SATURATE_KEEP_TORQUE
from fwmav.tools.campaign.as_built import ended_after, flights, share
from fwmav.tools.campaign.thrust_margin import SCENARIO, overrides_for

STOP_TIME = 3.5  # s: lift-off at 0.5 s, and the signature is decided by 2.5 s after it
RUNS = 20


# knob -> (what it is, its unit, its values, the as-designed value)
KNOBS = {
    "thrust": ("largest lift / weight", "", (1.01, 1.02, 1.03, 1.05, 1.1), 1.3),
    "thrust-clipped": ("largest lift / weight, clipping each channel", "", (1.01, 1.02, 1.03, 1.05, 1.1), 1.3),
    "latency": ("mocap latency", "frames of 2 ms", (1, 2, 3, 5, 8), 1),
    "lambda": ("velocity filter's lambda", "rad/s", (30.0, 60.0, 125.0, 250.0, 500.0), 125.0),
    "bandwidth": ("lift lag", "s", (0.0, 0.003, 0.006, 0.01, 0.015), 0.0),
    "downwash": ("downwash pitch coupling", "", (0.0, 0.15, 0.3, 0.45, 0.5, 0.55, 0.6), 0.0),
    "offset": ("pitch-torque offset", "N m", (0.0, 5e-8, 1e-7, 2e-7, 4e-7), 0.0),
}
# combinations of the documented upper values (docs/as-built.md): {knob: value}
COMBINATIONS = (
    {"latency": 3, "bandwidth": 0.006},
    {"downwash": 0.3, "latency": 3},
    {"downwash": 0.3, "bandwidth": 0.006},
    {"downwash": 0.3, "latency": 3, "bandwidth": 0.006},
    {"downwash": 0.3, "latency": 3, "bandwidth": 0.006, "thrust": 1.1, "offset": 1e-7},
)


def _parameters(knobs: dict) -> dict:
    """{parameter: value} of a point, every knob at its as-designed value unless given."""
    value = {k: knobs.get(k, KNOBS[k][3]) for k in KNOBS}
    clipped = "thrust-clipped" in knobs  # the driver clips each channel (saturation_mode 0), as a simple one does
    margin = value["thrust-clipped"] if clipped else value["thrust"]
    return {
        **overrides_for(margin),  # the thrust-margin study's limits (the same scenario)
        "actuation.saturation_mode": SATURATE_CLIP if clipped else SATURATE_KEEP_TORQUE,
        "mocap.latency": value["latency"],
        "mocap.lambda": value["lambda"],
        "plant.lift_lag": value["bandwidth"],
        "plant.downwash_pitch": value["downwash"],
        "plant.tau_offset2": value["offset"],
    }


def points() -> list[tuple[str, str, dict]]:
    """(hypothesis, its value as text, parameters) of every point."""
    out = [(k, f"{v:g}", _parameters({k: v})) for k, (_, _, values, _) in KNOBS.items() for v in values]
    for c in COMBINATIONS:
        out.append(("+".join(c), " ".join(f"{k}={v:g}" for k, v in c.items()), _parameters(c)))
    return out


def spec_text(runs: int = RUNS) -> str:
    """The campaign spec of the study (TOML), `runs` flights per point."""
    chosen = points()
    lines = [
        "# beeplus-hover: each hypothesis for the failed position flight swept over its range, then",
        "# combinations (tools/campaign/failure.py writes this; python -m fwmav.tools.ssp.generate)",
        f'target = "{SCENARIO}"',
        f"stop_time = {STOP_TIME!r}",
        f"runs = {runs}",
        "seed = 2019",
        "",
        "[grid.point]",
        "hypothesis = [" + ", ".join(f'"{h}"' for h, _, _ in chosen) + "]",
        "value = [" + ", ".join(f'"{v}"' for _, v, _ in chosen) + "]",
    ]
    for key in chosen[0][2]:
        lines.append(f'"{key}" = [' + ", ".join(repr(p[key]) for _, _, p in chosen) + "]")
    return "\n".join(lines) + "\n"


TABLE = ("hypothesis", "value", "runs", "signature", "signature_fraction", "ci95_low", "ci95_high", "ended_before_2s")


def table(runs: list[dict]) -> list[dict]:
    """Per point, in the spec's order: how many runs show the signature, and end before 2 s."""
    rows = []
    for hypothesis, value, _ in points():
        group = [r for r in flights(runs) if r["hypothesis"] == hypothesis and r["value"] == value]
        found = share([bool(r["failure_signature"]) for r in group])
        ended = [(e := ended_after(r)) is not None and e < 2.0 for r in group]
        rows.append(
            {
                "hypothesis": hypothesis,
                "value": value,
                "runs": found["n"],
                "signature": found["k"],
                "signature_fraction": found["fraction"],
                "ci95_low": None if found["ci95"] is None else found["ci95"][0],
                "ci95_high": None if found["ci95"] is None else found["ci95"][1],
                "ended_before_2s": sum(ended),
            }
        )
    return rows


def study(
    out: Path | str, build_dir: Path | str = "build", workers: int | None = None, runs: int = RUNS
) -> tuple[dict, list[dict]]:
    """Fly the study as a campaign into `out`, `runs` flights per point; write table.csv, report.md
    and figure.png there; return (the campaign's summary, the table's rows)."""
    from fwmav.tools.campaign import CampaignError

    if isinstance(runs, bool) or not isinstance(runs, int) or not 1 <= runs <= 100_000:
        raise CampaignError(f"--runs {runs!r}: must be a whole number from 1 to 100000")
    import pyarrow.parquet as pq

    from fwmav.tools.campaign.execute import campaign
    from fwmav.tools.campaign.spec import parse_spec

    summary, out = campaign(
        parse_spec(spec_text(runs), Path("beeplus-failure.toml")), out, workers=workers, build_dir=build_dir
    )
    rows = table(pq.read_table(out / "runs.parquet").to_pylist())
    with open(out / "table.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(TABLE))
        writer.writeheader()
        writer.writerows(rows)
    (out / "report.md").write_text(report(rows, runs))
    _plot(rows, runs, out / "figure.png")
    for row in rows:
        print(
            f"{row['hypothesis']:<34} {row['value']:<44} signature {row['signature']:>2}/{row['runs']:<2}"
            f" ended before 2 s {row['ended_before_2s']:>2}"
        )
    return summary, rows


def report(rows: list[dict], runs: int = RUNS) -> str:
    """report.md: per hypothesis, the values at which the signature appears and how often."""
    lines = ["| hypothesis | value | signature (of runs) | 95 % interval | ended before 2 s |", "|---|---|---|---|---|"]
    for r in rows:
        interval = "-" if r["ci95_low"] is None else f"{100 * r['ci95_low']:.0f}-{100 * r['ci95_high']:.0f} %"
        lines.append(
            f"| {r['hypothesis']} | {r['value']} | {r['signature']}/{r['runs']} | {interval} | {r['ended_before_2s']} |"
        )
    found = sorted({r["hypothesis"] for r in rows if r["runs"] and r["signature"] >= r["runs"] / 2})
    lines += [
        "",
        f"Hypotheses that produce the signature in at least half of a point's runs: {', '.join(found) or 'none'}.",
        f"The {runs} runs of a point differ only in their mocap noise: the fractions say how robust an outcome is",
        "to that noise, not how many built robots would show it (the as-built populations say that).",
    ]
    return "\n".join(lines) + "\n"


def _plot(rows, runs, path):
    from matplotlib.figure import Figure  # not pyplot: 0.2 s less to import, and no global state

    fig = Figure(figsize=(13, 9))
    axes = fig.subplot_mosaic("ABCD;EFG.;HHHH", height_ratios=(1, 1, 0.8))
    for ax, (knob, (what, unit, _, _)) in zip((axes[k] for k in "ABCDEFG"), KNOBS.items()):
        series = [r for r in rows if r["hypothesis"] == knob and r["runs"]]
        scale, unit = (1e6, "uN m") if unit == "N m" else (1.0, unit)
        x = [scale * float(r["value"]) for r in series]
        y = np.array([r["signature_fraction"] for r in series], dtype=float)
        low, high = (np.array([r[k] for r in series], dtype=float) for k in ("ci95_low", "ci95_high"))
        ax.errorbar(x, 100 * y, yerr=[100 * (y - low), 100 * (high - y)], fmt="o-", capsize=3, label="signature")
        ended = [100 * r["ended_before_2s"] / r["runs"] for r in series]
        ax.plot(x, ended, "x--", color="grey", label="ended < 2 s")
        ax.set_xlabel(f"{what}" + (f" ({unit})" if unit else ""), fontsize=8)
        ax.set_ylim(-5, 105)
        ax.set_title(knob, fontsize=9)
    axes["A"].legend(fontsize=7)
    axes["A"].set_ylabel("runs (%)")
    axes["E"].set_ylabel("runs (%)")
    combos = [r for r in rows if r["hypothesis"] not in KNOBS and r["runs"]]
    ax = axes["H"]
    ax.barh(range(len(combos)), [100 * r["signature_fraction"] for r in combos], label="signature")
    ax.plot([100 * r["ended_before_2s"] / r["runs"] for r in combos], range(len(combos)), "x", color="grey")
    for i, r in enumerate(combos):  # the labels inside, as the bars are short or empty
        ax.text(2, i, r["value"], va="center", fontsize=7)
    ax.set_yticks([])
    ax.set_xlim(0, 100)
    ax.set_xlabel("runs (%)", fontsize=8)
    ax.set_title("combinations", fontsize=9)
    fig.suptitle(f"{SCENARIO}: the failure signature per hypothesis ({runs} runs per point, 95 % intervals)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
