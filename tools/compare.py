"""`fwmav compare DIR_A DIR_B`: the largest difference per variable between two result folders."""
import numpy as np


def load_result(folder):
    from pathlib import Path
    path = Path(folder) / "result.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    with open(path) as f:
        columns = f.readline().strip().split(",")
    return columns, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def compare(folder_a, folder_b):
    """[(variable, largest absolute difference, relative to A's range)] over the common times
    and columns, largest relative difference first; and the number of common rows."""
    columns_a, a = load_result(folder_a)
    columns_b, b = load_result(folder_b)
    ticks_a, ticks_b = (np.rint(x[:, 0] * 1e9).astype(np.int64) for x in (a, b))
    common, rows_a, rows_b = np.intersect1d(ticks_a, ticks_b, return_indices=True)
    if len(common) == 0:
        raise ValueError(f"{folder_a} and {folder_b} share no time instant")
    shared = [c for c in columns_a[1:] if c in columns_b]
    report = []
    for name in shared:
        x, y = a[rows_a, columns_a.index(name)], b[rows_b, columns_b.index(name)]
        difference = float(np.max(np.abs(x - y)))
        span = float(np.ptp(x))
        report.append((name, difference, difference / span if span > 0 else (0.0 if difference == 0 else np.inf)))
    report.sort(key=lambda row: -row[2])
    return report, len(common)
