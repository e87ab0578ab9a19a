"""What a user looks at: the progress line, summary.json and campaign.png."""

import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from fwmav.tools.campaign.spec import is_number
from fwmav.tools.cosim.recording import STATUS_COMPLETED

PAPER_METRICS = ("max_horizontal_error_m", "max_altitude_error_m", "max_roll_deg", "max_pitch_deg")
QUANTILES = {"min": 0.0, "p05": 0.05, "p25": 0.25, "median": 0.5, "p75": 0.75, "p95": 0.95, "max": 1.0}
NOT_METRICS = {"id", "seed", "gust_seed", "worker", "started_at"}


class Progress:
    """`done / total, failures, time left` on one terminal line (nothing when stderr is no terminal)."""

    def __init__(self, total: int, done: int):
        self.total, self.done, self.failed, self.first = total, done, 0, done
        self.started, self.shown = time.monotonic(), 0.0
        self.live = sys.stderr.isatty()

    def add(self, row: dict):
        self.done += 1
        self.failed += row["status"] != STATUS_COMPLETED
        if self.live and (time.monotonic() - self.shown > 0.2 or self.done == self.total):
            self.shown = time.monotonic()
            flown = self.done - self.first
            left = (self.total - self.done) * (self.shown - self.started) / flown
            sys.stderr.write(f"\r{self.done}/{self.total} runs, {self.failed} not completed, {_clock(left)} left   ")
            sys.stderr.flush()

    def close(self):
        if self.live:
            sys.stderr.write("\n")


def _clock(seconds):
    seconds = int(round(seconds))
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


def numeric_columns(rows: list[dict], varied: list[str]) -> list[str]:
    """The summary fields that are numbers in some row (the metrics), in the rows' order."""
    columns = dict.fromkeys(k for row in rows for k in row if k not in NOT_METRICS and k not in varied)
    return [c for c in columns if any(is_number(row.get(c)) for row in rows)]


def summarize_campaign(rows: list[dict], varied: list[str], head: dict) -> dict:
    """summary.json: `head`, the counts per status, and the quantiles of every metric over the runs
    that have it (a metric is None where a flight never rose, and is left out there)."""
    counts = {}
    for row in rows:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    metrics = {}
    for column in numeric_columns(rows, varied):
        values = np.array([row[column] for row in rows if is_number(row.get(column))], dtype=float)
        values = values[np.isfinite(values)]
        metrics[column] = {"runs": len(values)}
        if len(values):
            metrics[column].update({k: float(np.quantile(values, q)) for k, q in QUANTILES.items()})
            metrics[column]["mean"] = float(values.mean())
    return {**head, "counts": dict(sorted(counts.items())), "metrics": metrics}


def plot_campaign(rows: list[dict], axes, title: str, path: Path):
    """campaign.png: the distribution of each of the paper's metrics over the runs, the fraction of
    runs per status, and for a grid each metric against each axis (median, 5-95 % spread)."""
    from matplotlib.figure import Figure  # not pyplot: 0.2 s less to import, and no global state

    axes = [axis for axis in axes if len(axis) > 1]
    n = 1 + len(axes)
    fig = Figure(figsize=(15, 3.2 * n))
    panels = fig.subplots(n, len(PAPER_METRICS) + 1, squeeze=False)
    statuses = sorted({row["status"] for row in rows})
    fractions = [sum(row["status"] == s for row in rows) / max(len(rows), 1) for s in statuses]
    bar = panels[0][0]
    bar.bar(statuses, fractions, color=["C2" if s == STATUS_COMPLETED else "C3" for s in statuses])
    bar.set_ylabel("fraction of runs")
    bar.set_ylim(0, 1)
    bar.set_title(f"{len(rows)} runs", fontsize=9)
    bar.tick_params(axis="x", labelrotation=30, labelsize=8)
    for panel, metric in zip(panels[0][1:], PAPER_METRICS):
        values = np.array([row[metric] for row in rows if is_number(row.get(metric))], dtype=float)
        values = values[np.isfinite(values)]
        if len(values):
            panel.hist(values, bins=min(50, max(5, int(math.sqrt(len(values))))), color="C0")
        else:
            _none(panel)
        panel.set_xlabel(metric, fontsize=8)
        panel.set_ylabel("runs")
    for line, axis in zip(panels[1:], axes):
        name = next(iter(axis.values))
        points = axis.values[name]
        labels = [str(v) for v in points]
        _share(line[0], rows, axis, labels)
        for panel, metric in zip(line[1:], PAPER_METRICS):
            spread = [_by(rows, axis, i, metric) for i in range(len(points))]
            x = np.arange(len(points))
            median = [np.median(s) if len(s) else np.nan for s in spread]
            low = [np.quantile(s, 0.05) if len(s) else np.nan for s in spread]
            high = [np.quantile(s, 0.95) if len(s) else np.nan for s in spread]
            panel.fill_between(x, low, high, color="C0", alpha=0.3, lw=0)
            panel.plot(x, median, "o-", color="C0", ms=3)
            if all(np.isnan(median)):
                _none(panel)
            panel.set_xticks(x, labels, fontsize=7, rotation=30)
            panel.set_xlabel(name, fontsize=8)
            panel.set_ylabel(metric, fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    partial = Path(path).with_name(Path(path).name + ".partial")
    fig.savefig(partial, dpi=80, format="png")
    os.replace(partial, path)


def _none(panel):
    panel.text(0.5, 0.5, "no run has this figure\n(none was airborne)", ha="center", va="center",
               transform=panel.transAxes, fontsize=8, color="0.4")  # fmt: skip


def _share(panel, rows, axis, labels):
    """The fraction of completed runs at each point of the axis."""
    name = next(iter(axis.values))
    completed = []
    for value in axis.values[name]:
        at = [row for row in rows if row.get(name) == value]
        completed.append(sum(row["status"] == STATUS_COMPLETED for row in at) / len(at) if at else np.nan)
    panel.bar(np.arange(len(labels)), completed, color="C2")
    panel.set_xticks(np.arange(len(labels)), labels, fontsize=7, rotation=30)
    panel.set_ylim(0, 1)
    panel.set_xlabel(name, fontsize=8)
    panel.set_ylabel("fraction completed", fontsize=8)


def _by(rows, axis, index, metric):
    name = next(iter(axis.values))
    value = axis.values[name][index]
    values = np.array([row[metric] for row in rows if row.get(name) == value and is_number(row.get(metric))])
    return values[np.isfinite(values)] if len(values) else values
