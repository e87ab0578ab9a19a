"""`fwmav compare DIR_A DIR_B`: the largest difference per variable between two result folders.

A result folder holds `result.csv`: a header `time,component.variable,...` and one row of numbers
per recorded instant (a run writes it with numpy savetxt). Instants are matched to the
nanosecond. A value that is NaN (or +-inf) in one folder and not at the same instant in the other
is an infinite difference; NaN against NaN, or inf against the same inf, is equal.
"""

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

TICKS_PER_S = 1e9  # instants are matched to the nanosecond


class CompareError(ValueError):
    """A result folder or an option that cannot be compared; the message is one line that names
    the file (and the line or column) at fault."""


def load_result(folder):
    """(columns, data) of `folder/result.csv`: the header's names, `columns[0] == "time"`, and an
    (instants x columns) float array, times strictly increasing. FileNotFoundError if there is no
    such file; CompareError (a ValueError) naming the file and the line for anything malformed."""
    path = Path(folder) / "result.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as error:
        raise CompareError(f"{path}: not a text file (byte {error.start} is not UTF-8)") from None
    lines = [line.rstrip("\r") for line in text.split("\n")]
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise CompareError(
            f"{path}: empty file, expected a header line 'time,component.variable,...' and one row per instant"
        )
    columns = _header(path, lines[0])
    body = lines[1:]
    if not body:
        raise CompareError(f"{path}: a header and no rows (a flight that recorded no instant?)")
    for number, line in enumerate(body, start=2):
        if not line.strip():
            raise CompareError(f"{path}: line {number}: empty line")
    try:
        data = np.loadtxt(body, delimiter=",", comments=None, ndmin=2, dtype=np.float64)
    except ValueError as error:
        raise CompareError(_first_bad_row(path, columns, body) or f"{path}: not a table of numbers ({error})") from None
    if data.shape != (len(body), len(columns)):
        raise CompareError(
            _first_bad_row(path, columns, body)
            or f"{path}: {data.shape[1]} values per row, the header has {len(columns)} columns"
        )
    _check_times(path, data[:, 0])
    return columns, data


def _header(path, line):
    columns = [name.strip() for name in line.split(",")]
    if columns[0] != "time":
        raise CompareError(
            f"{path}: line 1: the first column is {columns[0][:40]!r}, expected 'time' "
            "(a header line 'time,component.variable,...')"
        )
    seen = {}
    for number, name in enumerate(columns, start=1):
        if not name:
            raise CompareError(f"{path}: line 1: column {number} has no name")
        if name in seen:
            raise CompareError(f"{path}: line 1: column {name!r} appears twice (columns {seen[name]} and {number})")
        seen[name] = number
    return columns


def _first_bad_row(path, columns, body):
    """The message for the first row that is not len(columns) numbers, or None."""
    for number, line in enumerate(body, start=2):
        fields = line.split(",")
        if len(fields) != len(columns):
            return f"{path}: line {number}: {len(fields)} values, the header has {len(columns)} columns"
        for name, field in zip(columns, fields):
            value = field.strip()
            if not value:
                return f"{path}: line {number}: no value in column {name!r}"
            try:
                if "_" in value:
                    raise ValueError
                float(value)
            except ValueError:
                return f"{path}: line {number}: {value[:40]!r} in column {name!r} is not a number"
    return None


def _check_times(path, times):
    finite = np.isfinite(times)
    if not finite.all():
        row = int(np.argmin(finite))
        raise CompareError(f"{path}: line {row + 2}: time is {float(times[row])!r}")
    ticks = _ticks(times)
    steps = np.diff(ticks)
    if np.any(steps <= 0):
        row = int(np.argmax(steps <= 0)) + 1
        raise CompareError(
            f"{path}: line {row + 2}: time {float(times[row])!r} does not increase "
            f"(the row before has {float(times[row - 1])!r})"
        )


def _ticks(times):
    return np.rint(times * TICKS_PER_S).astype(np.int64)


@dataclass
class Comparison:
    """Two results matched on their common instants and shared variables."""

    path_a: Path
    path_b: Path
    columns_a: list
    columns_b: list
    a: np.ndarray
    b: np.ndarray
    rows_a: np.ndarray  # indices of the common instants in a and in b
    rows_b: np.ndarray
    shared: list  # the variables both have, in A's order

    @property
    def same_instants(self):
        return len(self.rows_a) == len(self.a) == len(self.b)

    def pair(self, name):
        """A's and B's values of `name` at the common instants."""
        return (self.a[self.rows_a, self.columns_a.index(name)], self.b[self.rows_b, self.columns_b.index(name)])

    def report(self):
        """[(variable, largest absolute difference, relative to A's range)], largest relative first."""
        report = []
        for name in self.shared:
            x, y = self.pair(name)
            absolute = float(_differences(x, y).max())
            finite = x[np.isfinite(x)]
            span = float(np.ptp(finite)) if finite.size else 0.0
            if span > 0:
                relative = absolute / span
                relative = math.inf if math.isnan(relative) else relative
            else:
                relative = 0.0 if absolute == 0 else math.inf
            report.append((name, absolute, relative))
        report.sort(key=lambda row: -row[2])
        return report

    def instants(self):
        """One line on how the instants of A and B differ."""

        def span(path, data):
            return f"{path} has {len(data)} ({data[0, 0]:g} to {data[-1, 0]:g} s)"

        return (
            f"the instants differ: {span(self.path_a, self.a)}, {span(self.path_b, self.b)}, "
            f"{len(self.rows_a)} in common"
        )

    def why(self, name):
        """One line on where `name` differs most, for a difference that is not a finite share of
        its range (NaN or inf in one folder only, or a variable constant in A)."""
        x, y = self.pair(name)
        d = _differences(x, y)
        times = self.a[self.rows_a, 0]
        for values, here, there in ((x, self.path_a, self.path_b), (y, self.path_b, self.path_a)):
            other = y if values is x else x
            odd = np.isnan(values) & ~np.isnan(other)
            if odd.any():
                first = int(np.argmax(odd))
                return (
                    f"{name} is NaN in {here} and not in {there} at {int(odd.sum())} instants, "
                    f"the first t={times[first]:g} s"
                )
        worst = int(np.argmax(d))
        if not np.isfinite(d[worst]):
            return f"{name} is {x[worst]:g} in {self.path_a} and {y[worst]:g} in {self.path_b} at t={times[worst]:g} s"
        return f"{name} is constant in {self.path_a} and differs by {d[worst]:.3g} at t={times[worst]:g} s"


def _differences(x, y):
    """|x - y| per instant: 0 where both are equal (NaN and NaN included), inf where one is NaN."""
    with np.errstate(invalid="ignore", over="ignore"):
        d = np.abs(x - y)
    d[(x == y) | (np.isnan(x) & np.isnan(y))] = 0.0
    d[np.isnan(d)] = np.inf
    return d


def match(folder_a, folder_b):
    """The Comparison of two result folders. CompareError if they share no variable besides time,
    or no instant."""
    columns_a, a = load_result(folder_a)
    columns_b, b = load_result(folder_b)
    path_a, path_b = Path(folder_a) / "result.csv", Path(folder_b) / "result.csv"
    in_b = set(columns_b[1:])
    shared = [c for c in columns_a[1:] if c in in_b]
    if not shared:

        def names(columns):
            listed = ", ".join(columns[1:4]) + (", ..." if len(columns) > 4 else "")
            return f"{len(columns) - 1} ({listed})" if len(columns) > 1 else "none"

        raise CompareError(
            f"{path_a} and {path_b} share no variable besides time: {names(columns_a)} against {names(columns_b)}"
        )
    _, rows_a, rows_b = np.intersect1d(_ticks(a[:, 0]), _ticks(b[:, 0]), assume_unique=True, return_indices=True)
    if len(rows_a) == 0:
        raise CompareError(
            f"{path_a} ({a[0, 0]:g} to {a[-1, 0]:g} s) and {path_b} "
            f"({b[0, 0]:g} to {b[-1, 0]:g} s) share no time instant"
        )
    return Comparison(path_a, path_b, columns_a, columns_b, a, b, rows_a, rows_b, shared)


def compare(folder_a, folder_b, common_times=True):
    """[(variable, largest absolute difference, relative to A's range)] over the shared columns,
    largest relative difference first; and the number of instants compared. With common_times
    (the default here, for hosts whose first row is after the first step) over the instants both
    have; without, CompareError unless both have the same instants."""
    comparison = match(folder_a, folder_b)
    if not common_times and not comparison.same_instants:
        raise CompareError(comparison.instants())
    return comparison.report(), len(comparison.rows_a)


def check_tolerance(tolerance):
    """The tolerance as a float; CompareError unless it is a finite number >= 0."""
    try:
        value = float(tolerance)
    except (TypeError, ValueError):
        raise CompareError(f"--tolerance {tolerance!r}: not a number") from None
    if not math.isfinite(value) or value < 0:
        raise CompareError(f"--tolerance {tolerance!r}: must be a finite number >= 0")
    return value


def main(folder_a, folder_b, tolerance=1e-9, show=10, common_times=False, out=None, err=None):
    """`fwmav compare`: prints the largest differences to `out`, why it fails to `err`; 0 if every
    shared variable is within `tolerance` of its range in A at every instant (and, unless
    common_times, both folders have the same instants), 1 otherwise. CompareError (a ValueError)
    or FileNotFoundError, one line naming the file, for an option or a result that is not valid."""
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    tolerance = check_tolerance(tolerance)
    if isinstance(show, bool) or not isinstance(show, int) or show < 0:
        raise CompareError(f"--show {show!r}: must be a whole number >= 0")
    comparison = match(folder_a, folder_b)
    report = comparison.report()
    print(
        f"{len(report)} variables over {len(comparison.rows_a)} common instants; largest differences "
        f"(absolute, relative to the range in {folder_a}):",
        file=out,
    )
    for name, absolute, relative in report[:show]:
        print(f"  {name:<28} {absolute:12.4g} {relative:12.4g}", file=out)
    failed = False
    if not common_times and not comparison.same_instants:
        print(f"fwmav: {comparison.instants()}; --common-times compares only those", file=err)
        failed = True
    above = [row for row in report if row[2] > tolerance]
    if above:
        name, _, relative = above[0]
        more = f" ({len(above) - 1} more variables above it)" if len(above) > 1 else ""
        if math.isfinite(relative):
            print(f"fwmav: {name} differs by {relative:.3g} of its range, above {tolerance:g}{more}", file=err)
        else:
            print(f"fwmav: {comparison.why(name)}{more}", file=err)
        failed = True
    return 1 if failed else 0
