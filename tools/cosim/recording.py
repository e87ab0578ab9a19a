"""One result type and one recorder for every host: result.csv written as the flight goes.

A host hands the recorder one row per recorded tick (time first, then every Real output as
`component.variable`). Every `block_rows` rows the recorder writes them to result.csv and flushes,
so a run that is killed leaves a valid file up to its last block; it passes each block to its
observers (tools.analysis.metrics keeps the paper's figures exactly, over every row); and it keeps a copy in
memory for the figures, every row up to `keep_rows`, then every second row, every fourth, ...,
so memory stays bounded for any stop time.
"""

import json
import os
from contextlib import contextmanager
from dataclasses import dataclass
from math import isfinite
from pathlib import Path

import numpy as np

from fwmav.tools.cosim.csvtext import csv_lines

STATUS_COMPLETED = "completed"
STATUS_SAFETY_CUTOFF = "safety_cutoff"
STATUS_ERROR = "error"
STATUS_INTERRUPTED = "interrupted"
STATUS_OVERRUN = "overrun"  # a paced run past its --max-overruns (tools.cosim.pacing)
STATUS_RUNNING = "running"  # in summary.json while the run goes on; left there if it was killed

BLOCK_ROWS = 2000  # rows per flushed block: 1 s of flight at 2 kHz
KEEP_ROWS = 20_000  # rows kept in memory at full resolution (10 s at 2 kHz, ~8 MB), for the figures


@contextmanager
def writing(path: Path):
    """Writes to `path` within: an OSError names it (a write to a full disk names no file)."""
    try:
        yield
    except OSError as error:
        if error.filename is None:
            raise OSError(error.errno, error.strerror, str(path)) from None
        raise


def save_csv(path: Path, columns: list, data: np.ndarray):
    """A result.csv of rows held in memory, the same to the byte as the Recorder writes it."""
    with writing(path), open(path, "w") as file:
        file.write(",".join(columns) + "\n" + csv_lines(data))


@dataclass
class Result:
    status: str  # one of the STATUS_* above
    end_time: float  # s, the last recorded instant
    reason: str
    columns: list  # "time", then "component.variable"
    data: np.ndarray  # the recorded rows; every `stride`-th one of them past KEEP_ROWS
    wall_time: float  # s
    rows: int = 0  # rows recorded (in result.csv)
    stride: int = 1  # data holds rows 0, stride, 2 stride, ... of result.csv
    last: np.ndarray = None  # the last recorded row


OBSERVED_ROWS = 500  # rows the observers see at a time of what write_some wrote


class Recorder:
    """Rows in, result.csv and a bounded copy out. Without a path it only keeps them in memory
    (keep_rows=None keeps all)."""

    def __init__(self, path: Path | None = None, observers=(), block_rows=BLOCK_ROWS, keep_rows=KEEP_ROWS):
        self.path, self.observers = path, list(observers)
        self.block_rows, self.keep_rows = block_rows, keep_rows
        self.columns, self.file = None, None
        self.pending, self.kept, self.kept_rows = [], [], 0
        self.written, self.written_rows = [], 0  # in result.csv, not yet seen by the observers (write_some)
        self.count, self.stride, self.last = 0, 1, None

    def open(self, columns: list):
        """Called by the host once it knows its columns ("time" first)."""
        self.columns = list(columns)
        if self.path is not None:
            with writing(self.path):
                self.file, self.size = open(self.path, "wb", buffering=0), 0
            self._write(",".join(self.columns) + "\n")
        for observer in self.observers:
            observer.open(self.columns)

    def append(self, row: list):
        self.pending.append(row)
        if len(self.pending) >= self.block_rows:
            self.flush()

    def extend(self, block: np.ndarray):
        """Rows already in an array (the master's exchange records into one), after the rows appended
        before; copied, as the caller fills its array again. They wait with the pending rows (a paced run
        hands over one at a time, for write_some) until `block_rows` would be pending; then the pending
        rows and the block are written."""
        block = np.array(block, dtype=float)
        if len(self.pending) + len(block) < self.block_rows:
            self.pending.extend(block)
            return
        self.flush()
        self._to_file(block)
        self._observe(block)

    def flush(self):
        self._observe_written()
        if not self.pending:
            return
        block = np.array(self.pending, dtype=float)
        self.pending = []
        self._to_file(block)
        self._observe(block)

    def write_some(self, rows: int):
        """Write the first `rows` pending rows to result.csv, if as many are pending: the paced mode
        writes in the ticks' idle time (tools.cosim.pacing), a few rows at a time, instead of a whole
        block in a tick. The observers see them OBSERVED_ROWS at a time (their cost is per call)."""
        if len(self.pending) >= rows:
            block = np.array(self.pending[:rows], dtype=float)
            del self.pending[:rows]
            self._to_file(block)
            self.written.append(block)
            self.written_rows += rows
            if self.written_rows >= OBSERVED_ROWS:
                self._observe_written()

    def _observe_written(self):
        if self.written:
            block = np.concatenate(self.written)
            self.written, self.written_rows = [], 0
            self._observe(block)

    def _to_file(self, block):
        if self.file is not None:
            self._write(csv_lines(block))  # formatted whole, one write: a kill leaves no half line

    def _write(self, text: str):
        """Append whole lines to result.csv, unbuffered; a write that fails (a full disk) leaves none of them."""
        data = text.encode()
        with writing(self.path):
            try:
                left = memoryview(data)
                while left:
                    left = left[self.file.write(left) :]
            except OSError:
                os.ftruncate(self.file.fileno(), self.size)
                raise
        self.size += len(data)

    def _observe(self, block):
        for observer in self.observers:
            observer.add(block)
        self._keep(block)
        self.count += len(block)
        self.last = block[-1]

    def _keep(self, block):
        kept = block[(-self.count) % self.stride :: self.stride]
        self.kept.append(kept if self.stride == 1 else kept.copy())  # a view would hold the whole block
        self.kept_rows += len(kept)
        if self.keep_rows is not None and self.kept_rows > self.keep_rows:
            merged = np.concatenate(self.kept)[::2].copy()
            self.kept, self.kept_rows, self.stride = [merged], len(merged), 2 * self.stride

    def finish(self, status: str, end_time: float, reason: str, wall_time: float) -> Result:
        """Write what is pending, close result.csv, and return the Result."""
        self.close()
        width = len(self.columns or ())
        data = np.concatenate(self.kept) if self.kept else np.empty((0, width))
        return Result(status, end_time, reason, self.columns, data, wall_time, self.count, self.stride, self.last)

    def abort(self, status: str, reason: str) -> Result:
        """The Result of a flight cut short outside the host's loop: what was recorded up to now
        (rows that cannot be written any more, the disk being full, are left out)."""
        try:
            self.flush()
        except OSError:
            self.pending = []
        end = float(self.last[0]) if self.last is not None else 0.0
        return self.finish(status, end, reason, 0.0)

    def close(self):
        self.flush()
        if self.file is not None:
            self.file.close()
            self.file = None


class StopRule:
    """Why a flight ends before its stop time, the same in every host: (status, reason), or None.

    Before a tick: a stop request (Ctrl-C, SIGTERM) -> interrupted. After a tick: a value that is not
    finite -> error (an FMU failed: ours make their outputs NaN, and some hosts, ecos, pass them on and
    ignore the failed step), where the host cannot see the FMU's own failure (`finite`; our master
    sees it, and the FMU's message, in doStep's status); a stop signal that became nonzero ->
    safety_cutoff.
    """

    def __init__(self, columns: list, stop_signals=(), request=None, finite: bool = True):
        self.columns = list(columns)  # "component.variable" of each value, in order (no time)
        self.stops = [self.columns.index(s) for s in stop_signals]
        self.request, self.finite = request, finite

    def before(self, t: float):
        request = self.request
        if request is not None and request.signal is not None:
            return STATUS_INTERRUPTED, f"stopped by {request.name} at t = {t:.4f} s"
        return None

    def after(self, values, t: float):
        bad = self.finite and self.non_finite(values)
        if bad:
            return STATUS_ERROR, f"{bad} at t = {t:.4f} s: the flight cannot go on (a failed FMU publishes NaN)"
        for i in self.stops:  # every tick of the other hosts: no list built unless one fired
            if values[i] != 0.0:
                fired = ", ".join(self.columns[j] for j in self.stops if values[j] != 0.0)
                return STATUS_SAFETY_CUTOFF, f"{fired} at t = {t:.4f} s"
        return None

    def non_finite(self, values):
        """'component.variable = value' for the first value that is not finite, else None."""
        if isfinite(sum(values)) or all(map(isfinite, values)):  # the sum's overflow is no NaN
            return None
        i = next(i for i, x in enumerate(values) if not isfinite(x))
        return f"{self.columns[i]} = {values[i]}"


def write_json(path: Path, data: dict):
    """A summary as JSON, beside, then renamed (a reader never sees half a file); a number that is
    not finite (a diverged flight's figures) is written as null, as JSON has no NaN."""

    def finite(x):
        if isinstance(x, float) and not isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: finite(v) for k, v in x.items()}
        return [finite(v) for v in x] if isinstance(x, (list, tuple)) else x

    partial = Path(path).with_name(Path(path).name + ".partial")
    try:
        with writing(path):
            partial.write_text(json.dumps(finite(data), indent=2, allow_nan=False) + "\n")
    except OSError:
        partial.unlink(missing_ok=True)
        raise
    os.replace(partial, path)
