"""Small dense least squares in a fixed order of operations.

numpy.linalg goes through BLAS and LAPACK, whose kernels are chosen per processor and round
differently (a calibration's fit came out different in its last bits under another OpenBLAS kernel),
while what the repository commits must come out the same on every machine. Here every value is a
Python float operation or a `math.fsum` (correctly rounded, so independent of the order of the
terms): the same bits wherever IEEE-754 doubles are, which is everywhere Python runs.
"""

from math import copysign, fsum, sqrt


def lstsq(A: list[list[float]], B: list[list[float]]) -> list[list[float]]:
    """X minimising |A X - B| (A is m x n with m >= n and full column rank, B is m x k), by
    Householder QR. A square A gives the solution of A X = B."""
    m, n = len(A), len(A[0])
    if m < n:
        raise ValueError(f"least squares of a {m} x {n} matrix: fewer rows than columns")
    R = [[float(x) for x in row] for row in A]
    Y = [[float(x) for x in row] for row in B]
    for j in range(n):  # reflect column j below the diagonal onto R[j][j]
        norm = sqrt(fsum(R[i][j] ** 2 for i in range(j, m)))
        if norm == 0.0:
            raise ValueError(f"least squares: column {j + 1} of the matrix depends on the others")
        v = [0.0] * j + [R[j][j] + copysign(norm, R[j][j])] + [R[i][j] for i in range(j + 1, m)]
        vv = fsum(x * x for x in v[j:])
        for M in (R, Y):
            for c in range(j if M is R else 0, len(M[0])):
                scale = 2.0 * fsum(v[i] * M[i][c] for i in range(j, m)) / vv
                for i in range(j, m):
                    M[i][c] -= scale * v[i]
    X = [[0.0] * len(Y[0]) for _ in range(n)]
    for j in reversed(range(n)):  # back substitution through the triangle R[:n]
        for c in range(len(Y[0])):
            X[j][c] = (Y[j][c] - fsum(R[j][i] * X[i][c] for i in range(j + 1, n))) / R[j][j]
    return X


def solve(A: list[list[float]], b: list[float]) -> list[float]:
    """x with A x = b, for a square non-singular A."""
    return [row[0] for row in lstsq(A, [[x] for x in b])]
