"""How much faster the C controller (build/examples/CController.fmu) flies than ours (Controller.fmu).

    python benchmarks/c_controller_speed.py [--rounds N] [--scenario robobee-hover]

Measured side by side in one process, alternating, median of N rounds (this machine is shared and its
timings vary by tens of percent):
- the flight: the fmpy master's loop (Result.wall_time) over the scenario's archive with ours, and
  over the same archive with the C controller in its place (flown.ssp of a `--fmu` run, the
  scenario's controller parameters bound), both in this process;
- the controller alone: its fmi2SetReal (13 inputs), fmi2DoStep (one period) and fmi2GetReal
  (9 outputs), called through ctypes once per control period with the inputs it had in our flight,
  less the same loop's with three calls of the C FMU's fmi2GetReal for no value (ctypes' cost, which
  the master's compiled exchange does not pay); the controller's share of the flight is that time
  over the flight's time. Ours' share is also given by the difference of the two flights, which
  counts what the isolated loop does not see (its calls amid the other pythonfmu FMUs' calls).
"""

import argparse
import statistics
import tempfile
import time
from ctypes import c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

from fwmav.tools.analysis.compare import load_result
from fwmav.tools.cosim.master import FmuLog, Master, _Fmu
from fwmav.tools.experiments.run import build_all, run
from fwmav.tools.ssp.structure import open_system

INPUTS = [f"{x}{i}" for x in "rv" for i in (1, 2, 3)] + [f"q{i}" for i in range(4)] + [f"w{i}" for i in (1, 2, 3)]
OUTPUTS = ["f", "tau1", "tau2", "tau3", "rd1", "rd2", "rd3", "safety_cutoff", "cutoff_reason"]


def bound(archive, workdir):
    """--set values binding the archive's controller parameters to the FMU in its place."""
    system = open_system(archive, workdir)
    controller = next(c for c in system.components if c.name == "controller")
    return {f"controller.{n}": v for n, (_, v) in controller.parameters.items()}


def flight_time(archive, workdir, stop):
    """The master's loop time (s) of one flight of the archive."""
    system = open_system(archive, workdir)
    return Master(system, workdir, stop_signals=("controller.safety_cutoff",)).run(stop).wall_time


def controller_loop(archive, workdir, inputs, call_fmu=True):
    """Seconds for one flight's control periods of the controller of `archive` alone, its inputs
    replayed from `inputs` (rows of r, v, q, w); call_fmu=False: the same loop with three calls of fmi2GetReal
    for no value instead (ctypes' cost of three calls)."""
    system = open_system(archive, workdir)
    spec = next(c for c in system.components if c.name == "controller")
    logger = FmuLog()
    FmuLog.collecting = logger
    fmu = _Fmu(spec, Path(workdir) / "controller", logger, 1)
    slave = fmu.slave
    slave.setupExperiment(startTime=0.0)
    for name, (_, value) in spec.parameters.items():
        fmu.set_value(name, value, "benchmark")
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    in_vr = (c_uint * 13)(*[fmu.variables[n].valueReference for n in INPUTS])
    out_vr = (c_uint * 9)(*[fmu.variables[n].valueReference for n in OUTPUTS])
    out = (c_double * 9)()
    rows = [(c_double * 13)(*row) for row in inputs]
    do_step, set_real, get_real = (slave.dll[f"fmi2{c}"] for c in ("DoStep", "SetReal", "GetReal"))
    component, h = c_void_p(slave.component), c_double(spec.step_size)
    n_in, n_out, one = c_size_t(13), c_size_t(9), c_int(1)
    times = [c_double(k * spec.step_size) for k in range(len(rows))]
    started = time.perf_counter()
    if call_fmu:
        for t, row in zip(times, rows):
            set_real(component, in_vr, n_in, row)
            do_step(component, t, h, one)
            get_real(component, out_vr, n_out, out)
    else:
        nothing = c_size_t(0)
        for _t, row in zip(times, rows):  # three calls that do nothing: what ctypes costs
            get_real(component, in_vr, nothing, row)
            get_real(component, in_vr, nothing, row)
            get_real(component, out_vr, nothing, out)
    spent = time.perf_counter() - started
    fmu.free()
    FmuLog.collecting = None
    return spent


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--scenario", default="robobee-hover")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        build_all(tmp)
        ours = tmp / "ssp" / f"{args.scenario}.ssp"
        c_fmu = tmp / "examples" / "CController.fmu"
        summary, folder = run(args.scenario, out=tmp / "c", build_dir=tmp, fmus={"controller": c_fmu},
                              overrides=bound(ours, tmp / "bound"))  # fmt: skip
        theirs, stop = folder / "flown.ssp", summary["end_time"]
        columns, rows = load_result(run(args.scenario, out=tmp / "ours", build_dir=tmp)[1])
        system = open_system(ours, tmp / "connections")
        source = {y: f"{a}.{x}" for a, x, b, y in system.connections if b == "controller"}
        inputs = rows[:, [columns.index(source[n]) for n in INPUTS]].tolist()  # one row per control period
        flights = {"ours": [], "C": []}
        loops = {"ours": [], "C": [], "empty": []}
        for k in range(args.rounds):
            for name, archive in (("ours", ours), ("C", theirs)):
                flights[name].append(flight_time(archive, tmp / f"f{k}{name}", stop))
                loops[name].append(controller_loop(archive, tmp / f"l{k}{name}", inputs))
            loops["empty"].append(controller_loop(theirs, tmp / f"e{k}", inputs, call_fmu=False))
    median = {
        name: statistics.median(v) for name, v in {**flights, **{f"loop {n}": v for n, v in loops.items()}}.items()
    }
    print(f"{args.scenario}, {stop:g} s of flight, {len(inputs)} control periods, median of {args.rounds} rounds:")
    for name in ("ours", "C"):
        spent = median[f"loop {name}"] - median["loop empty"]
        print(
            f"  {name:>4} controller: flight {median[name]:6.2f} s; controller alone {spent:6.3f} s "
            f"({1e6 * spent / len(inputs):5.2f} us a period), {100 * spent / median[name]:4.1f} % of its flight"
        )
    print(f"  the flight with the C controller takes {median['C'] / median['ours']:.3f} of ours' time")
    by_difference = (median["ours"] - median["C"] + median["loop C"] - median["loop empty"]) / median["ours"]
    print(
        f"  ours' share of its flight by the difference of the flights (plus the C controller's): {by_difference:.1%}"
    )
    alone = (median["loop C"] - median["loop empty"]) / (median["loop ours"] - median["loop empty"])
    print(f"  the controller alone: C takes {alone:.4f} of ours' time")


if __name__ == "__main__":
    main()
