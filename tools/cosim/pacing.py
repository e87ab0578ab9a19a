"""The paced mode (`fwmav run --realtime [--speed X] [--max-overruns N]`): the base step ticked
against the wall clock, as the paper's 2-kHz real-time target ran it.

Tick k is released at t0 + k h / X (h the base step, X the speed; 1 is real time). The master waits
for the release, runs the tick's task (every component due, the exchange and the recording), and
the task's deadline is the next release. Per tick the pacer keeps the task's execution time and its
lateness (how long after its release the task started); an overrun is a task that ended after its
deadline. A late task starts at once, and the schedule is not shifted, as on a real-time target.
The wait sleeps until WAKE_AHEAD_S before the release and spins from there, which cuts the
lateness of a sleep's wake-up (tens of microseconds here) to about a microsecond.

The tick's idle time before a release does the background work (`idle`, the recorder writing a
few rows of result.csv at a time), as a real-time target logs in its background task, when it can
end before the release by what it took lately. Where the ticks leave no such time (a speed at
which a tick's task takes most of the period), the rows wait, and the recorder writes a whole
block of them inside a tick, as it does unpaced.

The statistics use bounded memory for any length of run: the percentiles come from a log-spaced
histogram whose bins are BIN_RATIO apart (0.5 %), the maxima, counts and the longest run of
consecutive overruns are exact, and timing.png draws the largest execution time and lateness of
each window of WINDOW_S of schedule.
"""

import gc
import math
import time
from contextlib import contextmanager

WAKE_AHEAD_S = 200e-6  # sleep until this long before a release, then spin
SLEEP_SLICE_S = 0.1  # the longest sleep between two looks at a stop request
IDLE_MARGIN_S = 300e-6  # s: what the background work is taken to cost until it has run once
SMALLEST_S, BIN_RATIO = 1e-7, 1.005  # the histogram's first bin edge and its bins' ratio
_LOG_RATIO = math.log(BIN_RATIO)
WINDOW_S = 0.1  # s of schedule per point of timing.png


class Histogram:
    """Counts of non-negative durations in log-spaced bins (below SMALLEST_S: bin 0), for percentiles."""

    def __init__(self):
        self.counts: dict[int, int] = {}
        self.n, self.largest = 0, 0.0

    def add(self, x: float) -> None:
        i = 0 if x < SMALLEST_S else 1 + int(math.log(x / SMALLEST_S) / _LOG_RATIO)
        self.counts[i] = self.counts.get(i, 0) + 1
        self.n += 1
        if x > self.largest:
            self.largest = x

    def percentile(self, p: float) -> float | None:
        """The p-th percentile (0-100), within half a bin (0.25 %); 0 for a bin below SMALLEST_S."""
        if not self.n:
            return None
        rank, seen = math.ceil(p / 100 * self.n), 0
        for i in sorted(self.counts):
            seen += self.counts[i]
            if seen >= max(rank, 1):
                return 0.0 if i == 0 else min(SMALLEST_S * BIN_RATIO ** (i - 0.5), self.largest)
        return self.largest

    def summary(self) -> dict:
        return {"p50": self.percentile(50), "p99": self.percentile(99), "max": self.largest if self.n else None}


class Pacer:
    """Paces a master's ticks, within `with pacer.running(idle):`: `wait(k)` before tick k's task,
    `done(k)` after it (True: halt). `idle` is the background work (the master's: write a few rows
    of result.csv)."""

    def __init__(self, base_step: float, speed: float = 1.0, max_overruns: int | None = None):
        """base_step (s) and speed (> 0) and max_overruns (>= 0 or None), as `fwmav run` checked them."""
        self.period, self.speed, self.max_overruns = base_step / speed, speed, max_overruns
        self.execution, self.lateness = Histogram(), Histogram()
        self.overruns = self.streak = self.longest_streak = 0  # streak: consecutive overruns now
        self.window = max(1, round(WINDOW_S / base_step))  # ticks per point of timing.png
        self.windows: list[tuple[float, float, float]] = []  # (schedule time s, largest execution, largest lateness)
        self._worst_execution = self._worst_lateness = 0.0  # in the window that is open
        self.idle, self.idle_cost = None, IDLE_MARGIN_S  # the background work, and what it last took (s)
        self.request = None
        self.t0 = None

    @contextmanager
    def running(self, idle=None, request=None):
        """The paced flight, its clock started at entry: `idle` as its background work, and no
        garbage collection meanwhile (a real-time loop runs none: a full one stalls tens of ms).
        A stop request (tools.cosim.interrupt) ends a wait within SLEEP_SLICE_S."""
        self.idle, self.request = idle, request
        gc.collect()
        gc.disable()
        self.t0 = time.perf_counter()
        try:
            yield self
        finally:
            gc.enable()

    def wait(self, k: int) -> None:
        """Wait for tick k's release (sleep, then spin), and note when its task starts. The
        background work runs first if it can end before the release, by what it took lately."""
        release = self.t0 + k * self.period
        now = time.perf_counter()
        if self.idle is not None and now + self.idle_cost < release:
            self.idle()
            done = time.perf_counter()
            # the larger of the last and a decaying past, at most half a period: a rare long piece of the
            # work (the observers' turn) must not stop the writing until the rows overflow a block
            self.idle_cost = min(max(done - now, 0.9 * self.idle_cost), 0.5 * self.period)
            now = done
        elif self.idle is not None:
            self.idle_cost *= 0.99  # a slow write once does not stop the writing for good
        while now < release - WAKE_AHEAD_S:  # a slow speed's long tick: a signal ends it (the caller sees why)
            if self.request is not None and self.request.signal is not None:
                return
            time.sleep(min(release - WAKE_AHEAD_S - now, SLEEP_SLICE_S))
            now = time.perf_counter()
        while (now := time.perf_counter()) < release:
            pass
        self.release, self.started = release, now

    def done(self, k: int) -> bool:
        """Record tick k's task, which has just ended; True when the overruns exceed the limit."""
        ended = time.perf_counter()
        execution, lateness = ended - self.started, self.started - self.release
        self.execution.add(execution)
        self.lateness.add(lateness)
        if execution > self._worst_execution:
            self._worst_execution = execution
        if lateness > self._worst_lateness:
            self._worst_lateness = lateness
        if (k + 1) % self.window == 0:
            self.windows.append(self._open_window())
            self._worst_execution = self._worst_lateness = 0.0
        if ended > self.release + self.period:
            self.overruns += 1
            self.streak += 1
            self.longest_streak = max(self.longest_streak, self.streak)
        else:
            self.streak = 0
        return self.max_overruns is not None and self.overruns > self.max_overruns

    def drawn(self) -> list[tuple[float, float, float]]:
        """The windows of timing.png, the last one however short."""
        partial = self.execution.n % self.window
        return self.windows + ([self._open_window()] if partial else [])

    def _open_window(self):
        """(schedule time s at the last tick's end, largest execution, largest lateness) of the open window."""
        return (self.execution.n * self.period * self.speed, self._worst_execution, self._worst_lateness)

    def summary(self) -> dict:
        """The timing fields of summary.json (durations in s)."""
        return {
            "speed": self.speed,
            "period_s": self.period,
            "ticks": self.execution.n,
            "execution_s": self.execution.summary(),
            "lateness_s": self.lateness.summary(),
            "overruns": self.overruns,
            "longest_overrun_run": self.longest_streak,
            "max_overruns": self.max_overruns,
        }


def plot_timing(pacer: Pacer, title: str, path) -> None:
    """timing.png: the largest execution time and lateness per window of schedule, against the period."""
    from matplotlib.figure import Figure  # not pyplot: 0.2 s less to import, and no global state

    fig = Figure(figsize=(8, 4))
    ax = fig.subplots()
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.13, top=0.9)  # fixed: tight_layout is slow
    windows = pacer.drawn()
    if windows:
        t, execution, lateness = zip(*windows)
        ax.semilogy(t, [1e6 * x for x in execution], "C0", lw=1, label=f"task execution, largest per {WINDOW_S:g} s")
        ax.semilogy(t, [max(1e6 * x, 1e-2) for x in lateness], "C1", lw=1, label="lateness (start after release)")
    ax.axhline(1e6 * pacer.period, color="k", ls="--", lw=0.8, label=f"period {1e6 * pacer.period:g} us")
    s = pacer.summary()
    ax.set_title(
        f"{title}: {s['ticks']} ticks at {pacer.speed:g} x real time, {s['overruns']} overruns "
        f"(longest run {s['longest_overrun_run']})",
        fontsize=9,
    )
    ax.set_xlabel("schedule time (s of flight)")
    ax.set_ylabel("us")
    ax.legend(loc="upper right", fontsize=8)
    fig.savefig(path, dpi=100)
