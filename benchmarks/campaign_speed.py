"""Campaign throughput: flights per hour of the 20-s robobee-hover with 1 and 2 local workers, and
the per-run overhead with warm workers (everything that is not the flight's own loop).

    python benchmarks/campaign_speed.py [--runs 8] [--build build] [--thousand]

The 1- and 2-worker campaigns run here alternately, `--repeats` times each (this machine is shared:
the ratio is taken pair by pair, and the median pair is printed). From each run's row (its start, task time and
flight loop time, and its worker): the overhead of a run on a warm worker (every run after the
worker's first, which unpacks and instantiates the FMUs) is its task time less its flight loop
(reset, initialisation, the summary's analysis) plus the gap before the worker's next task starts
(scheduling, sending the row back); flights per hour count the runs over the span from the first
task's start to the last one's end. The whole command's time (cluster start, report) is printed
beside. It first times, side by side, the two ways a worker can reuse its FMUs between runs,
fmi2Reset and fresh instances of the extracted FMUs, and checks that both fly the fresh flight to
the bit. `--thousand` also flies a 1,000-run campaign with 2 workers and prints its wall time.
"""

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from fmpy.fmi2 import FMU2Slave

from fwmav.tools.campaign.execute import campaign
from fwmav.tools.campaign.spec import parse_spec
from fwmav.tools.cosim.master import Master
from fwmav.tools.ssp.structure import open_system

SPEC = 'target = "robobee-hover"\nstop_time = 20.0\nseed = 1\nruns = {runs}\n'


def fly(runs, workers, build, folder):
    """The figures of a campaign of `runs` flights on `workers` local workers."""
    spec = parse_spec(SPEC.format(runs=runs), Path(f"bench-{runs}.toml"))
    started = time.perf_counter()
    summary, out = campaign(spec, Path(folder) / f"w{workers}-{runs}", workers=workers, keep="none", build_dir=build)
    command = time.perf_counter() - started
    assert summary["counts"] == {"completed": runs}, summary["counts"]
    rows = sorted(pq.read_table(out / "runs.parquet").to_pylist(), key=lambda r: r["started_at"])
    span = max(r["started_at"] + r["task_time_s"] for r in rows) - rows[0]["started_at"]
    overheads, flights = [], []
    for worker in {r["worker"] for r in rows}:
        mine = [r for r in rows if r["worker"] == worker]
        for previous, run in zip(mine, mine[1:]):  # warm runs: each after the worker's first
            gap = run["started_at"] - (previous["started_at"] + previous["task_time_s"])
            overheads.append(run["task_time_s"] - run["wall_time_s"] + gap)
            flights.append(run["wall_time_s"])
    return {
        "command": command,
        "per_hour": 3600 * runs / span,
        "flight": sum(flights) / len(flights),
        "overhead": sum(overheads) / len(overheads),
    }


def reuse(build, folder, repeats=20):
    """(ms for fmi2Reset of the four FMUs, ms for fresh instances of them), each flight after
    either equal to the first flight of a fresh rig."""
    system = open_system(Path(build) / "ssp" / "robobee-hover.ssp", Path(folder) / "system")
    with Master(system, Path(folder) / "fmus") as master:
        first = master.fly(0.05)
        started = time.perf_counter()
        for _ in range(repeats):
            for fmu in master.fmus:
                fmu.reset()
        reset = (time.perf_counter() - started) / repeats
        master.flights = 0  # the FMUs are reset: the next flight needs no other
        assert np.array_equal(master.fly(0.05).data, first.data)
        started = time.perf_counter()
        for _ in range(repeats):
            for fmu in master.fmus:  # what a fresh instance costs, the library kept loaded
                fmu.free()
                fmu.slave = FMU2Slave(
                    guid=fmu.description.guid,
                    unzipDirectory=fmu.slave.unzipDirectory,
                    modelIdentifier=fmu.description.coSimulation.modelIdentifier,
                    instanceName=fmu.name,
                )
                fmu.slave.instantiate(callbacks=master.logger.callbacks, loggingOn=True)
                fmu.instantiated = True
                fmu.prepare_exchange(fmu.inputs, master.schedule.base)
        fresh = (time.perf_counter() - started) / repeats
        master.flights = 0
        assert np.array_equal(master.fly(0.05).data, first.data)
    return 1000 * reset, 1000 * fresh


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=8, help="flights per campaign (default 8)")
    parser.add_argument("--build", default="build")
    parser.add_argument("--repeats", type=int, default=3, help="pairs of campaigns (default 3)")
    parser.add_argument("--thousand", action="store_true", help="also fly 1,000 runs with 2 workers")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        reset, fresh = reuse(args.build, folder)
        print(f"reuse of the four FMUs between runs: fmi2Reset {reset:.1f} ms, fresh instances {fresh:.1f} ms "
              f"({fresh / reset:.1f} x); both fly the fresh flight to the bit")  # fmt: skip
        pairs = [{w: fly(args.runs, w, args.build, Path(folder) / str(i)) for w in (1, 2)} for i in range(args.repeats)]
        pairs.sort(key=lambda pair: pair[2]["per_hour"] / pair[1]["per_hour"])
        for i, pair in enumerate(pairs):
            print(f"pair {i + 1}: 2 workers / 1 worker = {pair[2]['per_hour'] / pair[1]['per_hour']:.2f} x")
        figures = pairs[len(pairs) // 2]
        for workers, f in figures.items():
            print(
                f"median pair, {workers} worker(s): {args.runs} flights, {f['per_hour']:.0f} flights/h (whole command "
                f"{f['command']:.1f} s); flight loop {f['flight']:.2f} s, per-run overhead on a warm worker "
                f"{1000 * f['overhead']:.0f} ms = {100 * f['overhead'] / f['flight']:.1f} % of the flight"
            )
        print(f"2 workers / 1 worker: {figures[2]['per_hour'] / figures[1]['per_hour']:.2f} x the flights per hour")
        print(f"1,000 runs with 2 workers at that rate: {1000 / figures[2]['per_hour']:.2f} h (extrapolated)")
        if args.thousand:
            started = time.perf_counter()
            fly(1000, 2, args.build, folder)
            wall = time.perf_counter() - started
            print(f"1,000 runs with 2 workers, flown: {wall:.0f} s ({wall / 3600:.2f} h)")


if __name__ == "__main__":
    main()
