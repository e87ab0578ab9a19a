"""What writing result.csv costs a run: the compiled formatter (tools/cosim/csvtext.py, std::to_chars)
against numpy.savetxt, the same text to the byte, and what each gives a whole 20-s robobee-hover run.

    python benchmarks/result_writing.py [--repeat N] [--build DIR]

Prints, median of N rounds, each round running both side by side, in turn first (this machine is shared
and noisy):
- the time to format a 20-s flight's result.csv rows (40,001 rows in 2,000-row blocks, as the recorder
  writes them), per row and per flight, and the ratio;
- the same run's realtime_factor in summary.json (the flight with its recording, as a user reads it)
  with each formatter.
"""

import argparse
import statistics
import tempfile
import time

import numpy as np

import fwmav.tools.cosim.recording as recording
from fwmav.tools.cosim.csvtext import csv_lines, savetxt_lines
from fwmav.tools.cosim.recording import BLOCK_ROWS
from fwmav.tools.experiments.run import run


def format_all(formatter, rows):
    started = time.perf_counter()
    text = [formatter(rows[k : k + BLOCK_ROWS]) for k in range(0, len(rows), BLOCK_ROWS)]
    return time.perf_counter() - started, text


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--build", default="build")
    args = parser.parse_args()
    kinds = {"compiled (std::to_chars)": csv_lines, "numpy.savetxt": savetxt_lines}
    formatting = {name: [] for name in kinds}
    factor = {name: [] for name in kinds}
    with tempfile.TemporaryDirectory() as tmp:
        _, out = run("robobee-hover", out=f"{tmp}/rows", build_dir=args.build)
        rows = np.loadtxt(out / "result.csv", delimiter=",", skiprows=1)
        for i in range(args.repeat):
            texts = []
            for name, formatter in list(kinds.items())[:: 1 if i % 2 else -1]:  # each first in every other round
                seconds, text = format_all(formatter, rows)
                formatting[name].append(seconds)
                texts.append(text)
                recording.csv_lines = formatter  # what the Recorder formats its blocks with
                summary, _ = run("robobee-hover", out=f"{tmp}/{i}", build_dir=args.build)
                factor[name].append(summary["realtime_factor"])
            recording.csv_lines = csv_lines
            assert texts[0] == texts[1], "the two formatters differ"
    print(f"robobee-hover, 20 s of flight, {len(rows)} rows x {rows.shape[1]} columns, median of {args.repeat} rounds:")
    for name in kinds:
        seconds = statistics.median(formatting[name])
        print(
            f"  {name:<25} {1e6 * seconds / len(rows):5.1f} us per row, {seconds:5.2f} s per flight;"
            f"  the run's realtime_factor {statistics.median(factor[name]):5.1f}"
        )
    ratio = statistics.median(b / a for a, b in zip(*formatting.values()))
    print(f"  the compiled formatter is {ratio:.1f} x faster, and writes the same text to the byte")


if __name__ == "__main__":
    main()
