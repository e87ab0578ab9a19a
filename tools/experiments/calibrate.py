"""`fwmav calibrate ROBOT`: the rig's force sensor, on the flapping-resolved wings (level 1).

The paper measured the RoboBee's mean lift with a micro-force sensor. Here the body is held
fixed and the wings are driven, through the robot's actuation (its map, limits and 2-kHz
held drive voltages), along one sweep per wrench axis: the commands
a = a_hover + s M_nom^-1 e_j, for s spread over what the channel limits allow. The wrench
(f, tau1, tau2, tau3) is averaged over whole wingbeats once the strokes have settled, and
the linear map W = M a is fitted to all sweeps by least squares. The fitted map, written as
the actuation's M_nom in an .ssv file, is what the flapping scenarios fly with.

Only a robot with flapping wings (`Robot.has_wings`) can be calibrated: one without them has
nothing to measure, and is refused with a ValueError that names it.
"""

import hashlib
import json
from dataclasses import dataclass
from math import ceil, fsum
from pathlib import Path

import numpy as np

from fwmav.components import actuation as actuation_component
from fwmav.components.actuation import Actuation
from fwmav.components.linalg import lstsq
from fwmav.components.parameters import matrix_values
from fwmav.components.plant import WING_FLAPPING, G, Plant
from fwmav.components.robots import ROBOTS, has_wings, winged_robots, with_flapping_wings
from fwmav.tools.build import ROOT
from fwmav.tools.ssp.structure import read_parameter_set
from fwmav.tools.ssp.write import write_parameter_set

CALIBRATION_FOLDER = ROOT / "ssp" / "calibration"
AXES = ("f", "tau1", "tau2", "tau3")
LEVELS = 9  # commands per sweep
THRUST_RANGE = (0.5, 1.5)  # the thrust sweep, in weights: what a flight asks for (the torques sweep their full range)
SETTLE_BEATS = 10  # wingbeats before averaging: the stroke transient decays as exp(-zeta w_r t)
AVERAGE_BEATS = 10  # wingbeats averaged per command


def mean_body_wrench(parameters, a, settle=SETTLE_BEATS, beats=AVERAGE_BEATS):
    """(F1, F2, F3, T1, T2, T3) of the wings in the body frame, in N and N m, averaged over whole
    wingbeats with the body held fixed, for the command channels a held by the robot's driver.
    Sums are `math.fsum`s, so the mean does not depend on the order numpy's kernels would add in."""
    actuation = Actuation(parameters["actuation"])
    wings = Plant(dict(parameters["plant"], wing_model=WING_FLAPPING)).wings
    h = parameters["actuation"]["period"]
    n = max(1, ceil(h / parameters["plant"]["dt_internal"] - 1e-9))
    ticks_per_beat = round(1.0 / (parameters["actuation"]["frequency"] * h))
    simpson = [1.0] + [4.0, 2.0] * (n - 1) + [4.0, 1.0]  # Simpson's rule over each internal step: 2n + 1 instants
    per_tick = []
    for tick in range((settle + beats) * ticks_per_beat):
        u = actuation.voltages(a, tick * h)[0]
        wrenches = wings.advance(u, h, n)
        if tick >= settle * ticks_per_beat:
            per_tick.append([fsum(c * x for c, x in zip(simpson, column)) for column in zip(*wrenches)])
    return np.array([fsum(column) for column in zip(*per_tick)]) / (6 * n * beats * ticks_per_beat)


def mean_wrench(parameters, a, settle=SETTLE_BEATS, beats=AVERAGE_BEATS):
    """The map's part of `mean_body_wrench`: (f, tau1, tau2, tau3), f along b3. The horizontal
    force is not part of the maps; it averages out except under Bee+'s pitch command (docs/wings.md)."""
    return mean_body_wrench(parameters, a, settle, beats)[[2, 3, 4, 5]]


def sweeps(actuation, m):
    """{axis: list of commands a}: from the hover trim along each wrench axis, within the limits
    (and for the thrust within THRUST_RANGE)."""
    M_inv = np.array(lstsq(actuation.M_nom, np.eye(4).tolist()))  # fixed order: the commands are committed
    lo, hi = np.array(actuation.map_min), np.array(actuation.map_max)
    hover = M_inv[:, 0] * (m * G)
    result = {}
    for j, axis in enumerate(AXES):
        d = M_inv[:, j]
        with np.errstate(divide="ignore", invalid="ignore"):
            bounds = np.sort(np.stack([(lo - hover) / d, (hi - hover) / d]), axis=0)
        s_lo, s_hi = np.max(bounds[0][d != 0]), np.min(bounds[1][d != 0])
        if axis == "f":
            s_lo, s_hi = max(s_lo, (THRUST_RANGE[0] - 1) * m * G), min(s_hi, (THRUST_RANGE[1] - 1) * m * G)
        result[axis] = [hover + s * d for s in np.linspace(s_lo, s_hi, LEVELS)]
    return result


@dataclass
class Calibration:
    robot: str
    nominal: np.ndarray  # M_nom, 4 x 4
    fitted: np.ndarray  # M fitted to the sweeps, 4 x 4
    commands: dict  # {axis: array (LEVELS, 4)}
    wrenches: dict  # {axis: array (LEVELS, 4)} measured

    @property
    def gain(self):
        """M_fit M_nom^-1: the wrench the wings give per wrench the controller asks for (identity if
        the nominal map were right)."""
        return self.fitted @ np.linalg.inv(self.nominal)

    def nonlinearity(self):
        """{axis: largest |measured - fitted| along that axis's sweep, as a fraction of its swept range}."""
        result = {}
        for j, axis in enumerate(AXES):
            measured = self.wrenches[axis][:, j]
            fitted = self.commands[axis] @ self.fitted[j]
            result[axis] = float(np.max(np.abs(measured - fitted)) / np.ptp(measured))
        return result

    def report(self):
        lines = [
            f"{self.robot}: wingbeat-averaged wrench with the body held fixed, {LEVELS} commands "
            f"per axis, {AVERAGE_BEATS} wingbeats each"
        ]
        lines.append("wrench given per wrench asked (M_fit M_nom^-1; 1 on the diagonal if the nominal map were right):")
        for name, row in zip(AXES, self.gain):
            lines.append(f"  {name:<5}" + "".join(f"{x:10.3f}" for x in row))
        lines.append(
            "nonlinearity (largest departure from the fitted line / swept range): "
            + ", ".join(f"{axis} {100 * x:.1f} %" for axis, x in self.nonlinearity().items())
        )
        lines.append(
            "swept ranges: "
            + ", ".join(
                f"{axis} {np.min(self.wrenches[axis][:, j]):.3g}..{np.max(self.wrenches[axis][:, j]):.3g}"
                for j, axis in enumerate(AXES)
            )
            + " (N, N m)"
        )
        lines.extend(self._coefficients())
        return "\n".join(lines)

    def _coefficients(self):
        """The paper's coefficients: EQ04's k (RoboBee) or EQ05's k_f, k_s and lever arms (Bee+)."""

        def pair(name, nominal, fitted, unit):
            return f"  {name:<8} nominal {nominal:10.4g}  fitted {fitted:10.4g} {unit}  ({fitted / nominal:6.3f} x)"

        N, F = self.nominal, self.fitted
        if N[1, 0] == 0.0 and N[0, 1] == 0.0:  # EQ04: a diagonal map
            names = (("k_amp", "N/rad"), ("k_roll", "N m/rad"), ("k_pitch", "N m/rad"), ("k_yaw", "N m"))
            return ["EQ04 coefficients:"] + [pair(n, N[i, i], F[i, i], u) for i, (n, u) in enumerate(names)]

        def k(M, row):
            return np.mean(np.abs(M[row]))

        lines = ["EQ05 coefficients (row means of |M|):", pair("k_f", k(N, 0), k(F, 0), "N/V")]
        for row, name in ((1, "d1"), (2, "d2")):
            lines.append(pair(name, k(N, row) / k(N, 0), k(F, row) / k(F, 0), "m (with k_f)"))
        lines.append(pair("k_s d3", k(N, 3), k(F, 3), "N m/V"))
        return lines


def calibrate(robot, parameters):
    """Sweep, measure and fit one robot's parameter set {component: {parameter: value}}."""
    if not has_wings(parameters):
        raise ValueError(
            f"{robot}: the parameter set has no flapping wings (every wing's stroke gain is 0), "
            f"so there is nothing to calibrate"
        )
    actuation = Actuation(parameters["actuation"])
    commands = {axis: np.array(sweep) for axis, sweep in sweeps(actuation, parameters["plant"]["m"]).items()}
    wrenches = {axis: np.array([mean_wrench(parameters, a) for a in sweep]) for axis, sweep in commands.items()}
    A = np.concatenate(list(commands.values())).tolist()
    W = np.concatenate(list(wrenches.values())).tolist()
    fitted = np.array(lstsq(A, W)).T  # fixed order (components/linalg.py): the same map on every machine
    return Calibration(robot, np.array(actuation.M_nom), fitted, commands, wrenches)


def calibration_file(robot):
    return CALIBRATION_FOLDER / f"{robot}.ssv"


def digest(parameters: dict) -> str:
    """'sha256:...' of a parameter set {component: {parameter: value}}: what a calibration was fitted to."""
    return "sha256:" + hashlib.sha256(json.dumps(parameters, sort_keys=True).encode()).hexdigest()


def write_calibration(path, calibration, parameters):
    """The map fitted to `parameters` as the actuation's M_nom, an SSP parameter set named
    `<robot>-calibrated` that records the digest of what it was fitted to."""
    declared = [p for p in actuation_component.PARAMETERS if p.name.startswith("M_nom")]
    values = matrix_values(calibration.fitted, "M_nom")
    name, robot = f"{calibration.robot}-calibrated", calibration.robot
    write_parameter_set(path, name, declared, values, robot, digest(parameters))


_FITTED: dict[str, dict[str, float]] = {}  # {digest: map}: calibrations fitted in this process


def calibrated_map(robot: str) -> dict[str, float]:
    """{M_nom11: .., M_nom44: ..} fitted to `robot`'s flapping parameter set as the code gives it now:
    the committed calibration (ssp/calibration/) where it was fitted to that set, else a fit made
    here (a second or so; python -m fwmav.tools.ssp.generate commits it), so that a changed robot
    never flies the map of its old parameters."""
    parameters = with_flapping_wings(ROBOTS[robot].parameters())
    key = digest(parameters)
    path = calibration_file(robot)
    if path.is_file() and (committed := read_parameter_set(path)).fitted_to == key:
        return {name: value for name, (_, value) in committed.values.items()}
    if key not in _FITTED:
        _FITTED[key] = matrix_values(calibrate(robot, parameters).fitted, "M_nom")
    return dict(_FITTED[key])


def main(robot, out, overrides=None):
    """`fwmav calibrate`: calibrate a robot's parameter set (with overrides {"plant.c_L": value});
    write out/actuation.ssv and out/report.txt; print the report. Returns the folder."""
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r} (robots: {', '.join(ROBOTS)})")
    if not ROBOTS[robot].has_wings:
        raise ValueError(
            f"robot {robot!r} has no flapping wings: nothing to calibrate (robots with wings: "
            f"{', '.join(winged_robots()) or 'none'})"
        )
    parameters = with_flapping_wings(ROBOTS[robot].parameters())
    for key, value in (overrides or {}).items():
        component, _, name = key.partition(".")
        if name not in parameters.get(component, {}):
            raise ValueError(f"--set {key}: {robot} has no parameter {name!r} in component {component!r}")
        parameters[component][name] = value
    calibration = calibrate(robot, parameters)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_calibration(out / "actuation.ssv", calibration, parameters)
    (out / "report.txt").write_text(calibration.report() + "\n")
    print(calibration.report())
    print(
        f"fitted map in {out}/actuation.ssv (the actuation's M_nom); the committed ones are "
        f"{CALIBRATION_FOLDER.relative_to(ROOT)}/, regenerated by python -m fwmav.tools.ssp.generate"
    )
    return out
