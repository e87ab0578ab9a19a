"""The two robots' parameter sets: the one place every value comes from.

Each robot is a dict {component: {parameter: value}} covering every parameter of the four
components. The FMUs take RoboBee's values as their defaults; the SSP parameter files
(`ssp/*.ssv`) are written from these dicts by `tools/sspgen.py`. Sources are the paper
(Calderon et al. 2019), Ma et al. 2013 (Science) and its supplement, Fuller's and
Chirarattananon's RoboBee models, Helbling and Wood 2018; values marked *estimate* have no
published figure and are documented defaults. See `docs/parameters.md` for the derivations.
"""
from math import pi, radians

from .parameters import matrix_values
from .plant import G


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


def _bee_plus_map(k_f, k_s, d1, d2, d3):
    """EQ05: (f, tau) from the four unimorph amplitudes v1..v4."""
    return [[k_f, k_f, k_f, k_f],
            [-k_f * d1, -k_f * d1, k_f * d1, k_f * d1],
            [k_f * d2, -k_f * d2, k_f * d2, -k_f * d2],
            [k_s * d3, -k_s * d3, -k_s * d3, k_s * d3]]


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
    "dropout_probability": 0.0, "seed": 1,
    "lambda": 125.0,                                # estimate: trades noise for lag
    "period": 0.002,                                # 500 Hz, the paper's Vicon rate
}


def _robot(m, J, drag, z_w, c_yaw, M, a_min, a_max, layout, G_stroke, U_max, mocap=MOCAP):
    gains = _gains(m, J, 2 * pi * 6.0, 0.85, 2 * pi * 1.0, 0.85)
    return {
        "plant": {
            "m": m, "J1": J[0], "J2": J[1], "J3": J[2], "b_w": drag, "z_w": z_w, "c_yaw": c_yaw,
            "tau_offset1": 0.0, "tau_offset2": 0.0, "tau_offset3": 0.0,
            "r1_start": 0.0, "r2_start": 0.0, "yaw_start": 0.0,
            "wing_model": 0, "dt_internal": 0.0005, "period": 0.0005,
            **matrix_values(M, "M_true"),
        },
        "actuation": {
            **matrix_values(M, "M_nom"),
            **{f"a_min{i + 1}": a_min[i] for i in range(4)},
            **{f"a_max{i + 1}": a_max[i] for i in range(4)},
            "saturation_mode": 1, "drive_layout": layout, "frequency": 100.0,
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
    k_roll = k_pitch = 7e-6                          # N m/rad: lift slope x 9 mm arm
    k_yaw = 1e-7                                     # N m, weak split-cycle authority, estimate
    f_max = 1343e-6                                  # N (137 mg), the paper
    tau_max = 1.5e-6                                 # N m, Harvard models
    roll_max = tau_max / k_roll
    return _robot(
        m=m, J=(1.42e-9, 1.34e-9, 0.45e-9),          # kg m^2, Harvard models
        drag=2.0e-4, z_w=9e-3, c_yaw=2.6e-8,         # wind tunnel; RoboBee models; Fuller
        M=_diagonal(k_amp, k_roll, k_pitch, k_yaw),
        a_min=(0.0, -roll_max, -tau_max / k_pitch, -0.5),
        a_max=(f_max / k_amp, roll_max, tau_max / k_pitch, 0.5),
        layout=0, G_stroke=7e-3, U_max=300.0)        # estimates: hover at about 137 V


def bee_plus():
    """95-mg four-winged Bee+ (EQ05, EQ06); most values are estimates."""
    m = 95e-6                                        # the paper
    v_hover = 120.0                                  # V per unimorph at hover, estimate
    k_f = m * G / (4 * v_hover)                      # N/V, from hover trim
    k_s = 0.18 * k_f                                 # stroke-plane tilt of about 10 degrees
    thrust_margin = 1.3                              # maximum lift / weight, estimate
    return _robot(
        m=m, J=(1.8e-9, 2.0e-9, 1.1e-9),             # estimate from mass and size
        drag=2.5e-4, z_w=6e-3, c_yaw=5e-8,           # estimates
        M=_bee_plus_map(k_f, k_s, 8e-3, 6e-3, 10e-3),  # lever arms from the 33-mm span
        a_min=(0.0,) * 4, a_max=(thrust_margin * v_hover,) * 4,
        layout=1, G_stroke=7e-3, U_max=300.0)


ROBOTS = {"robobee": robobee, "beeplus": bee_plus}
