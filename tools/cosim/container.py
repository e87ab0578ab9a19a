"""The whole rig as one FMU: an fmu-manipulation-toolbox container of the four FMUs.

A container steps every embedded FMU with one internal step and exchanges in parallel (Jacobi)
after each. It has no per-FMU rates, and needs none here: with the base step (0.5 ms) as its
step, each of our FMUs keeps its own sample period (the mocap frames every 2 ms however often it
is stepped), and the flight equals our master's (tests/test_hosts.py). The container's JSON
description comes from the archive: its FMUs, its connections, its parameter set (as start
values), every other Real output exposed under its `component.variable` name. Connected outputs
are exposed by the toolbox itself as locals of that name, because a container names an
embedded FMU after its file's stem in lower case (`Plant.fmu` -> `plant`), which is our
component name. fmpy's `simulate_fmu` then runs it.
"""

import json
import shutil
import time
from pathlib import Path

from fwmav.tools.cosim.hosts import HostRun, base_step_of, output_columns
from fwmav.tools.cosim.master import MasterError
from fwmav.tools.cosim.recording import STATUS_COMPLETED, STATUS_ERROR
from fwmav.tools.ssp.archive import extract_fmu


def describe(system, step_size, overrides=None):
    """The container's JSON description: {fmu, link, output, start, step_size, ...}."""
    files = {c.name: c.fmu.name for c in system.components}
    for name, file in files.items():
        if Path(file).stem.lower() != name:
            raise MasterError(
                f"component {name}: a container would call its FMU {Path(file).stem.lower()!r}; "
                f"the component must be named after its FMU file"
            )
    linked = {(a, x) for a, x, _, _ in system.connections}
    kinds = {(c.name, n): kind for c in system.components for n, (kind, _) in c.parameters.items()}
    start = {(c.name, n): v for c in system.components for n, (_, v) in c.parameters.items()}
    for key, value in (overrides or {}).items():  # names checked by the run before
        name = tuple(key.split(".", 1))
        start[name] = int(value) if kinds[name] == "Integer" else float(value)  # --set gives floats
    return {
        "name": "rig.fmu",
        "step_size": step_size,
        "auto_link": False,
        "auto_input": False,
        "auto_output": False,
        "fmu": sorted(files.values()),
        "link": [[files[a], x, files[b], y] for a, x, b, y in system.connections],
        "output": [[files[c], v, f"{c}.{v}"] for c, v in output_columns(system) if (c, v) not in linked],
        "start": [[files[c], p, value] for (c, p), value in start.items()],
    }


def build_container(system, target, overrides=None):
    """Write the container FMU of the rig to `target` (a path ending in .fmu)."""
    from fmu_manipulation_toolbox.assembly import Assembly, AssemblyError
    from fmu_manipulation_toolbox.container.errors import FMUContainerError

    target = Path(target)
    folder = target.parent / f"{target.stem}-parts"
    folder.mkdir(parents=True, exist_ok=True)
    for component in system.components:
        shutil.copyfile(component.fmu, folder / component.fmu.name)
    description = describe(system, base_step_of(system), overrides)
    (folder / "rig.json").write_text(json.dumps(description, indent=1))
    try:
        Assembly(folder / "rig.json", fmu_directory=folder).make_fmu()
    except (AssemblyError, FMUContainerError) as error:
        raise MasterError(f"fmu-manipulation-toolbox: {error}") from None
    shutil.move(folder / "rig.fmu", target)
    shutil.rmtree(folder)
    return target


def run_container(
    system, workdir, stop_time, stop_signals=(), progress=None, overrides=None, recorder=None, stop_request=None
):
    """Build the container of the system and run it with fmpy.simulate_fmu."""
    from fmpy import simulate_fmu
    from fmpy.fmi1 import FMICallException

    container = build_container(system, Path(workdir) / "rig.fmu", overrides)  # before time 0, as the recorder opens
    # extracted in the run's folder: fmpy's own extraction into $TMPDIR is not removed when a step fails
    unzipped = extract_fmu(container, Path(workdir) / "rig")
    run = HostRun(system, stop_time, stop_signals, recorder, stop_request)
    names = [".".join(c) for c in run.columns]
    seen = {}

    def step_finished(t, fmpy_rows):
        """Hand fmpy's new rows to our recorder, keeping only its last one (fmpy keeps them all)."""
        if "order" not in seen:
            recorded = [c[0] for c in fmpy_rows.cols]
            seen["order"] = [recorded.index(n) for n in ["time"] + names]
            new = fmpy_rows.rows
        else:
            new = fmpy_rows.rows[1:]
        for row in new:
            values = [row[i] for i in seen["order"]]
            run.recorder.append(values)
            seen["end"] = float(values[0])
            stop = run.rule.after(values[1:], seen["end"])
            if stop:
                seen["stop"] = (stop[0], f"container: {stop[1]}")
        del fmpy_rows.rows[:-1]
        if "stop" not in seen and run.rule.before(t):
            seen["stop"] = run.rule.before(t)
        if progress:
            progress(t / stop_time)
        return "stop" not in seen

    started = time.perf_counter()
    try:
        simulate_fmu(
            str(unzipped),
            stop_time=stop_time,
            step_size=run.base,
            output_interval=run.base,
            output=names,
            step_finished=step_finished,
            set_stop_time=False,
        )
    except FMICallException as error:
        if "order" not in seen:
            raise MasterError(f"container: initialisation failed: {error}") from None
        seen.setdefault(
            "stop", (STATUS_ERROR, f"container: {error} (an embedded FMU failed; --host fmpy shows its message)")
        )
    wall = time.perf_counter() - started
    status, reason = seen.get("stop", (STATUS_COMPLETED, "reached the stop time"))
    return run.recorder.finish(status, seen["end"], reason, wall)
