"""The fixed cost of a run: a whole `fwmav run robobee-hover --stop-time 0.01` process, whose flight
is 20 ticks, so that almost all of its wall time is start-up, loading and writing.

    python benchmarks/start_cost.py [--repeat N]

Prints the median and the best of N runs of each variant, interleaved so that the machine's
noise falls on all alike: the bare interpreter (`python -c pass`), the command's imports alone,
the run as a user types it (no figures), and the run with its figures (`--figures`: figure.png and
wingbeats.png). Each run writes into a fresh folder; the FMUs are built once, before.
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from fwmav.tools.experiments.run import build_all


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        build = Path(tmp) / "build"
        build_all(build)
        run = [sys.executable, "-m", "fwmav.tools.cli", "run", "robobee-hover", "--stop-time", "0.01"]
        variants = {
            "python -c pass": lambda i: [sys.executable, "-c", "pass"],
            "import fwmav.tools.cli": lambda i: [sys.executable, "-c", "import fwmav.tools.cli"],
            "run": lambda i: [*run, "--build", str(build), "--out", f"{tmp}/n{i}"],
            "run --figures": lambda i: [*run, "--build", str(build), "--out", f"{tmp}/f{i}", "--figures"],
        }
        times = {name: [] for name in variants}
        for i in range(args.repeat):
            for name, argv in variants.items():
                started = time.perf_counter()
                subprocess.run(argv(i), check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                times[name].append(time.perf_counter() - started)
    bare = statistics.median(times["python -c pass"])
    print(f"whole processes, {args.repeat} runs of each, interleaved:")
    for name, values in times.items():
        median = statistics.median(values)
        print(
            f"  {name:<24} median {median:6.3f} s   best {min(values):6.3f} s"
            f"   {median / bare:5.1f} x the bare interpreter"
        )


if __name__ == "__main__":
    main()
