"""result.csv's lines: every double as printf's %.17g, which reads back to its bits, NaN as `nan`.

setup.py compiles this file with Cython as C++ (its C declarations are in csvtext.pxd): each value is
then formatted by std::to_chars, 6 x faster than numpy.savetxt's Python formatting (docs/speed.md).
The C++ standard gives it printf's %.*g layout; libstdc++'s digits (Ryu) and CPython's (David Gay's
dtoa, under numpy.savetxt) are both correctly rounded, ties to even, so where it is not compiled (or
with FWMAV_SOURCES=1) numpy.savetxt writes the same text, byte for byte (tests/test_compiled.py).
"""

import io

import cython
import numpy as np

CSV_FORMAT = "%.17g"  # every double back to its bits
WIDEST = 25  # characters a value takes at most: "-1.2345678901234567e-308" and its separator


def csv_lines(rows) -> str:
    """The rows (n x m) as n lines of m comma-separated values: compiled for what the recorder
    writes (a 2-D float64 array), numpy.savetxt for anything else."""
    rows = np.asarray(rows)
    if cython.compiled and rows.ndim == 2 and rows.shape[1] and rows.dtype == np.float64:
        return _formatted(np.ascontiguousarray(rows))
    return savetxt_lines(rows)


def savetxt_lines(rows) -> str:
    """csv_lines by numpy.savetxt: where this file is not compiled, and the reference it is timed against."""
    lines = io.StringIO()
    np.savetxt(lines, rows, delimiter=",", fmt=CSV_FORMAT)
    return lines.getvalue()


# fmt: off
@cython.boundscheck(False)  # i < n, j < m
@cython.wraparound(False)
@cython.locals(n=cython.Py_ssize_t, m=cython.Py_ssize_t, i=cython.Py_ssize_t,
    j=cython.Py_ssize_t, at=cython.Py_ssize_t, widest=cython.Py_ssize_t, x=cython.double, text=cython.p_char)
# fmt: on
def _formatted(table) -> str:
    """csv_lines of a C-contiguous float64 table, by std::to_chars (compiled only)."""
    n, m = table.shape[0], table.shape[1]
    buffer = bytearray(n * m * WIDEST)
    text = buffer
    at, widest = 0, WIDEST
    with cython.nogil:
        for i in range(n):
            for j in range(m):
                x = table[i, j]
                if x != x:  # NaN, which savetxt writes as nan whatever its sign bit
                    text[at] = 110  # n
                    text[at + 1] = 97  # a
                    text[at + 2] = 110  # n
                    at += 3
                else:
                    at = to_chars(text + at, text + at + widest, x, chars_format.general, 17).ptr - text  # noqa: F821
                text[at] = 44 if j < m - 1 else 10  # "," or "\n"
                at += 1
    return str(memoryview(buffer)[:at], "ascii")  # one copy, not two
