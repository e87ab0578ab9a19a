"""How fast the rig flies the 20-s robobee-hover (or another scenario), and what the FMI boundary costs.

    python benchmarks/rig_speed.py [--repeat N] [--scenario robobee-hover-flapping] [--hosts ...]

Prints, best of N runs each (this machine's timings vary by tens of percent run to run):
- the full four-FMU rig under the fmpy master (tools.cosim.master), recording every base tick;
- the same flight with the same components called in-process, no FMI, same coupling
  scheme, and the largest difference between the two flights (0 means the FMI boundary
  changes nothing but the speed);
- the ratio of the two wall times: the cost of the FMI boundary;
- one line per other host (`--hosts`, default ecos libcosim container), one run each of the same
  flight through `fwmav run --host`, with its wall time and its ratio to our master's wall time
  in that same sequence of runs.
"""

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from fwmav.tools.cosim.inprocess import fly_in_process
from fwmav.tools.cosim.master import Master
from fwmav.tools.experiments.run import build_all, run
from fwmav.tools.experiments.scenarios import SCENARIOS
from fwmav.tools.ssp.structure import open_system


def fly_through_fmus(archive, stop_time):
    with tempfile.TemporaryDirectory() as workdir:
        system = open_system(archive, workdir)
        result = Master(system, workdir, stop_signals=("controller.safety_cutoff",)).run(stop_time)
    col = {name: i for i, name in enumerate(result.columns)}
    names = [f"plant.{v}" for v in ("r1", "r2", "r3", "v1", "v2", "v3", "q0", "q1", "q2", "q3", "w1", "w2", "w3")]
    return result.data[:, [col[n] for n in names]], result.wall_time


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--hosts", nargs="*", default=["ecos", "libcosim", "container"])
    parser.add_argument("--scenario", default="robobee-hover", choices=SCENARIOS)
    args = parser.parse_args()
    SCENARIO = args.scenario
    scenario = SCENARIOS[SCENARIO]
    stop = scenario.stop_time
    with tempfile.TemporaryDirectory() as tmp:
        build_all(tmp)
        archive = Path(tmp) / "ssp" / f"{SCENARIO}.ssp"
        fmi_times, direct_times = [], []
        for _ in range(args.repeat):
            fmi_states, wall = fly_through_fmus(archive, stop)
            fmi_times.append(wall)
            started = time.perf_counter()
            direct_states = fly_in_process(scenario.parameters(), stop)
            direct_times.append(time.perf_counter() - started)
        host_walls = {}
        for host in ["fmpy", *args.hosts]:
            summary, _ = run(SCENARIO, out=Path(tmp) / host, build_dir=tmp, host=host)
            host_walls[host] = (summary["wall_time_s"], summary["status"])
    fmi, direct = min(fmi_times), min(direct_times)
    ticks = round(stop / 0.0005)  # base ticks of 0.5 ms
    print(f"{SCENARIO}, {stop:g} s of flight, {ticks} base ticks, best of {args.repeat}:")
    print(
        f"  four-FMU rig (fmpy master):   wall {fmi:6.2f} s   real-time factor {stop / fmi:5.1f}"
        f"   {1e6 * fmi / ticks:5.1f} us/tick"
    )
    print(
        f"  components in-process, no FMI: wall {direct:6.2f} s   real-time factor {stop / direct:5.1f}"
        f"   {1e6 * direct / ticks:5.1f} us/tick"
    )
    print(f"  FMI boundary cost: {fmi / direct:.2f} x the in-process time")
    print(
        f"  largest difference in a plant state between the two flights: "
        f"{np.max(np.abs(fmi_states - direct_states)):.3g}"
    )
    ours = host_walls["fmpy"][0]
    print(f"  hosts, one run each through fwmav run --host (fmpy: {ours:.2f} s in this sequence):")
    for host in args.hosts:
        wall, status = host_walls[host]
        print(
            f"    {host:<9} wall {wall:6.2f} s   real-time factor {stop / wall:5.2f}"
            f"   {wall / ours:5.1f} x our master   ({status})"
        )


if __name__ == "__main__":
    main()
