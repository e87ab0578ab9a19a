"""The two robots' parameter sets: the one place every value comes from.

Each robot is a dict {component: {parameter: value}} covering every parameter of the four
components. The FMUs take RoboBee's values as their defaults; the SSP parameter files
(`ssp/*.ssv`) are written from these dicts by `tools/sspgen.py`. Sources are the paper
(Calderon et al. 2019), Ma et al. 2013 (Science) and its supplement, Fuller's and
Chirarattananon's RoboBee models, Helbling and Wood 2018; values marked *estimate* have no
published figure and are documented defaults. See docs/model.md for the derivations, and
docs/wings.md for the flapping wings'.
"""
from math import atan, cos, pi, radians, sqrt, tan

import numpy as np
from scipy.special import j1, jv

from .parameters import matrix, matrix_values
from .plant import WING_FLAPPING, G


def _gains(m, J, attitude_bandwidth, attitude_damping, position_bandwidth, position_damping):
    """Controller gains from bandwidths (rad/s) and damping ratios (model.md section 5).

    The small-angle form of EQ09 is tau ~ -K1 theta / 2 - K2 w, so K1 = 2 J w_a^2 and
    K2 = 2 zeta_a w_a J per axis; the position loop is Kp = m w_p^2, Kd = 2 zeta_p w_p m,
    Ki = 0.1 m w_p^3.
    """
    wa, za, wp, zp = attitude_bandwidth, attitude_damping, position_bandwidth, position_damping
    gains = {}
    for i in range(3):
        gains[f"K1_{i + 1}"] = 2 * J[i] * wa ** 2
        gains[f"K2_{i + 1}"] = 2 * za * wa * J[i]
        gains[f"Kp{i + 1}"] = m * wp ** 2
        gains[f"Kd{i + 1}"] = 2 * zp * wp * m
        gains[f"Ki{i + 1}"] = 0.1 * m * wp ** 3
    return gains


def _diagonal(*k):
    return [[k[i] if i == j else 0.0 for j in range(4)] for i in range(4)]


def _bee_plus_map(thrust, roll, pitch, yaw):
    """EQ05: (f, tau) from the four unimorph amplitudes v1..v4, given each row's force or
    torque per volt (EQ05's k_f, k_f d1, k_f d2, k_s d3)."""
    return [[thrust, thrust, thrust, thrust],
            [-roll, -roll, roll, roll],
            [pitch, -pitch, pitch, -pitch],
            [yaw, -yaw, -yaw, yaw]]


# The flight every scenario starts from: take off at 1 s, climb 2 s to 10 cm, hover,
# descend from 16 s for 2 s onto the table, power off at 19.5 s. Times in s, lengths in m.
FLIGHT = {
    "start1": 0.0, "start2": 0.0, "hover1": 0.0, "hover2": 0.0, "hover3": 0.10, "land3": -0.01,
    "t_takeoff": 1.0, "t_climb": 2.0, "t_land": 16.0, "t_descent": 2.0, "t_off": 19.5,
    "lateral_control": 1, "yaw_mode": 0, "psi_ref": 0.0,
    "box1": 0.3, "box2": 0.3, "box3": 0.4,
    "tilt_limit": radians(70.0),                    # Ma et al. 2013
    "airborne_altitude": 0.005,
    "period": 0.0005,                               # 2 kHz, the paper's ground computer
}

MOCAP = {
    "sigma_r": 1e-4, "sigma_a": radians(0.3),       # Vicon accuracy
    "latency": 1,                                   # one frame (2 ms); Vicon reports 2 to 5 ms
    "dropout_probability": 0.0, "seed": 1, "seed_high": 0,
    "lambda": 125.0,                                # estimate: trades noise for lag
    "period": 0.002,                                # 500 Hz, the paper's Vicon rate
}


FLAPPING_FREQUENCY = 100.0                          # Hz, the paper
STROKE = {"stroke_frequency": FLAPPING_FREQUENCY,   # resonance at the drive, estimate
          "stroke_damping": 0.5}                    # at resonance the gain 1 / (2 zeta) is then 1, estimate


def lift_centre(amplitude):
    """Lift-weighted mean of cos(phi) over a wingbeat phi = amplitude cos(w t): where, as a
    fraction of r_cp, the mean lift acts along the wing's mean span (2 J1(amplitude) / amplitude)."""
    return 2 * j1(amplitude) / amplitude


def lift_centre_slope(amplitude):
    """d lift_centre / d amplitude (1/rad): a larger stroke moves the mean lift inwards."""
    return -2 * jv(2, amplitude) / amplitude


def stroke_response(frequency):
    """The stroke's complex response to a drive at `frequency` (Hz), relative to its static gain."""
    x = frequency / STROKE["stroke_frequency"]
    return 1 / (1 - x ** 2 + 2j * STROKE["stroke_damping"] * x)


def split_cycle_yaw(r_cp, b_w, amplitude):
    """Mean yaw torque per unit theta_yaw (N m) of RoboBee's two wings at the hover stroke
    `amplitude` (rad), with c_D from b_w as in `_wings` (docs/wings.md):
    (2/3) r_cp^2 b_w amplitude w0 Re(H(2 w0) conj(H(w0))^2) / |H(w0)|^3."""
    H1, H2 = stroke_response(FLAPPING_FREQUENCY), stroke_response(2 * FLAPPING_FREQUENCY)
    w0 = 2 * pi * FLAPPING_FREQUENCY
    return 2 / 3 * r_cp ** 2 * b_w * amplitude * w0 * (H2 * H1.conjugate() ** 2).real / abs(H1) ** 3


def _wings(m, amplitude, gain, r_cp, b_w, hinges, sides, sweeps, tilt=0.0):
    """Level-1 wing parameters (docs/wings.md) for wings hinged at `hinges` (x, y, z) in m.

    Hover trim sets c_L: at the stroke amplitude `amplitude` (rad) the wings' mean lift,
    c_L (amplitude w0)^2 / 2 cos(tilt) each, carries the weight. c_D follows from b_w: in
    quasi-steady theory a body velocity v along the stroke changes a wing's drag by
    -4 c_D amplitude w0 / (pi r_cp) v on average (the flapping counter-force), and b_w is
    that summed over the wings. `tilt` is the magnitude of each stroke plane's inclination;
    its sign per wing is the sign of that wing's yaw torque in the map (wings 1 and 4 positive).
    """
    w0 = 2 * pi * FLAPPING_FREQUENCY
    n = len(hinges)
    values = {**STROKE, "r_cp": r_cp,
              "c_L": m * G / (n * (amplitude * w0) ** 2 / 2 * cos(tilt)),
              "c_D": pi * r_cp * b_w / (4 * n * amplitude * w0)}
    for i in range(4):
        present = i < n
        x, y, z = hinges[i] if present else (0.0, 0.0, 0.0)
        values.update({f"wing{i + 1}_gain": gain if present else 0.0,
                       f"wing{i + 1}_x": x, f"wing{i + 1}_y": y, f"wing{i + 1}_z": z,
                       f"wing{i + 1}_side": sides[i] if present else 1.0,
                       f"wing{i + 1}_sweep": sweeps[i] if present else 1.0,
                       f"wing{i + 1}_tilt": (tilt if i in (0, 3) else -tilt) if present else 0.0})
    return values


def _robot(m, J, drag, z_w, c_yaw, M, a_min, a_max, layout, G_stroke, U_max, wings, mocap=MOCAP):
    gains = _gains(m, J, 2 * pi * 6.0, 0.85, 2 * pi * 1.0, 0.85)
    return {
        "plant": {
            "m": m, "J1": J[0], "J2": J[1], "J3": J[2], "b_w": drag, "z_w": z_w, "c_yaw": c_yaw,
            "tau_offset1": 0.0, "tau_offset2": 0.0, "tau_offset3": 0.0,
            "r1_start": 0.0, "r2_start": 0.0, "yaw_start": 0.0,
            "wing_model": 0, "dt_internal": 0.0005, "period": 0.0005,
            **matrix_values(M, "M_true"), **wings,
        },
        "actuation": {
            **matrix_values(M, "M_nom"),
            **{f"a_min{i + 1}": a_min[i] for i in range(4)},
            **{f"a_max{i + 1}": a_max[i] for i in range(4)},
            "saturation_mode": 1, "drive_layout": layout, "frequency": FLAPPING_FREQUENCY,
            "G": G_stroke, "U_max": U_max, "period": 0.0005,
        },
        "mocap": dict(mocap),
        "controller": {"m": m, **gains, "integral_limit": 0.2 * m * G, **FLIGHT},
    }


def robobee():
    """75-mg two-winged RoboBee (EQ04)."""
    m = 75e-6                                        # the paper
    phi_hover = 0.96                                 # rad, estimate
    k_amp = m * G / phi_hover                        # N/rad, from hover trim
    k_pitch = 7e-6                                   # N m/rad: lift slope x 9 mm arm
    f_max = 1343e-6                                  # N (137 mg), the paper
    tau_max = 1.5e-6                                 # N m, Harvard models
    yaw_max = 5e-8                                   # N m, weak split-cycle authority (1e-7 N m x 0.5), estimate
    G_stroke, z_w, b_w = 7e-3, 9e-3, 2.0e-4          # estimate: hover at about 137 V; RoboBee models; wind tunnel
    # Level 1: both hinges on the mid-plane at z_w; a positive stroke angle moves the wings aft
    # (sweep -1), so that a positive mean-stroke offset puts the lift behind the centre of mass
    # and pitches the thrust forward, as k_pitch > 0 says. k_pitch sets r_cp; the same wings
    # then set the torques of the other channels near hover (docs/wings.md): a differential
    # amplitude (lift slope, less the lift centre moving inwards) and the split cycle.
    r_cp = k_pitch / (m * G * lift_centre(phi_hover))
    k_roll = r_cp * m * G * (lift_centre(phi_hover) / phi_hover + lift_centre_slope(phi_hover) / 2)
    k_yaw = split_cycle_yaw(r_cp, b_w, phi_hover)
    wings = _wings(m, phi_hover, G_stroke, r_cp, b_w, hinges=[(0.0, 0.0, z_w)] * 2, sides=(1.0, -1.0),
                   sweeps=(-1.0, -1.0))
    return _robot(
        m=m, J=(1.42e-9, 1.34e-9, 0.45e-9),          # kg m^2, Harvard models
        drag=b_w, z_w=z_w, c_yaw=2.6e-8,             # Fuller
        M=_diagonal(k_amp, k_roll, k_pitch, k_yaw),
        a_min=(0.0, -tau_max / k_roll, -tau_max / k_pitch, -yaw_max / k_yaw),
        a_max=(f_max / k_amp, tau_max / k_roll, tau_max / k_pitch, yaw_max / k_yaw),
        layout=0, G_stroke=G_stroke, U_max=300.0, wings=wings)


def bee_plus():
    """95-mg four-winged Bee+ (EQ05, EQ06); most values are estimates."""
    m = 95e-6                                        # the paper
    v_hover = 120.0                                  # V per unimorph at hover, estimate
    k_f = m * G / (4 * v_hover)                      # N/V, thrust per volt, from hover trim
    k_t = 2 * k_f                                    # N/V, lift slope at hover: a wing's lift grows as v^2
    k_s = 0.18 * k_t                                 # stroke-plane tilt of about 10 degrees
    thrust_margin = 1.3                              # maximum lift / weight, estimate
    d1, d2, d3 = 8e-3, 6e-3, 10e-3                   # m, lever arms from the 33-mm span
    z_w, b_w = 6e-3, 2.5e-4                          # estimates
    # Level 1: wing i's lift centre sits at EQ05's arms (x, y) = (-+d2, -+d1); each wing spans
    # outwards from a hinge 2 mm off the mid-plane (estimate), and r_cp puts its lift centre at d1.
    # The twins of a side are mirror images: a positive stroke moves each away from its twin.
    # The stroke planes lean by the tilt whose lift gives EQ05's yaw torque: k_s d3 = k_t tan(tilt) d1.
    # Near hover these wings' torques per volt are the lift slope k_t times arms (docs/wings.md):
    # for roll and yaw d1, less the lift centre moving inwards with a larger stroke; for pitch d2,
    # plus the fore-aft share of the tilted lift at z_w.
    phi_hover = 0.70                                 # rad, estimate: Bee+ has the smaller stroke
    y_hinge = 2e-3
    r_cp = (d1 - y_hinge) / lift_centre(phi_hover)
    tilt = atan(k_s * d3 / (k_t * d1))
    roll_arm = d1 + r_cp * phi_hover * lift_centre_slope(phi_hover) / 2
    pitch_arm = d2 + z_w * tan(tilt)
    sides, sweeps = (-1.0, -1.0, 1.0, 1.0), (-1.0, 1.0, -1.0, 1.0)
    wings = _wings(m, phi_hover, phi_hover / v_hover, r_cp, b_w,
                   hinges=[(sweep * d2, side * y_hinge, z_w) for side, sweep in zip(sides, sweeps)],
                   sides=sides, sweeps=sweeps, tilt=tilt)
    return _robot(
        m=m, J=(1.8e-9, 2.0e-9, 1.1e-9),             # estimate from mass and size
        drag=b_w, z_w=z_w, c_yaw=5e-8,               # estimates
        M=_bee_plus_map(k_f, k_t * roll_arm, k_t * pitch_arm, k_t * tan(tilt) * roll_arm),
        a_min=(0.0,) * 4, a_max=(thrust_margin * v_hover,) * 4,
        layout=1, G_stroke=7e-3, U_max=300.0, wings=wings)


ROBOTS = {"robobee": robobee, "beeplus": bee_plus}


def with_flapping_wings(parameters):
    """A copy of a parameter set that flies the flapping wings (level 1): the plant's wing model 1,
    and the lift channels' upper limits where the wings reach the robot's largest lift. At level 0
    that lift is the map's at a_max; the wings' lift grows as the square of the amplitude, so they
    reach it at sqrt(a_max a_hover), a_hover being the hover trim's amplitude."""
    p = {component: dict(values) for component, values in parameters.items()}
    p["plant"]["wing_model"] = WING_FLAPPING
    actuation = p["actuation"]
    hover = np.linalg.solve(matrix(actuation, "M_nom"), [p["plant"]["m"] * G, 0.0, 0.0, 0.0])
    for i, amplitude in enumerate(hover, start=1):
        if amplitude > 0:
            actuation[f"a_max{i}"] = sqrt(actuation[f"a_max{i}"] * amplitude)
    return p
