"""result.csv's lines: every double as printf's %.17g, which reads back to its bits, NaN as `nan`.

setup.py compiles this file with Cython as C++ (its C declarations are in csvtext.pxd): each value is
then formatted by std::to_chars, which the C++ standard defines as printf's %.*g in the C locale and
libstdc++ implements with Ryu, 6 x faster than numpy.savetxt's Python formatting (docs/speed.md).
Where it is not compiled (or with FWMAV_SOURCES=1) numpy.savetxt writes the same text, byte for byte
(tests/test_compiled.py).
"""

import io

import cython
import numpy as np

CSV_FORMAT = "%.17g"  # every double back to its bits
WIDEST = 25  # characters a value takes at most: "-1.2345678901234567e-308" and its separator


# fmt: off
@cython.boundscheck(False)  # i < n, j < m
@cython.wraparound(False)
@cython.locals(table=cython.double[:, ::1], n=cython.Py_ssize_t, m=cython.Py_ssize_t, i=cython.Py_ssize_t,
    j=cython.Py_ssize_t, at=cython.Py_ssize_t, widest=cython.Py_ssize_t, x=cython.double, text=cython.p_char)
# fmt: on
def csv_lines(rows: np.ndarray) -> str:
    """The (n, m) rows as n lines of m comma-separated values."""
    if not cython.compiled:
        lines = io.StringIO()
        np.savetxt(lines, rows, delimiter=",", fmt=CSV_FORMAT)
        return lines.getvalue()
    table = np.ascontiguousarray(rows, dtype=np.float64)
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
    return buffer[:at].decode("ascii")
