"""The body's oscillation at the wingbeat frequency: its amplitude for the summary, and wingbeats.png.

The window is the longest stretch of uninterrupted flight, less half a second at each end
(take-off and landing), at most MAX_WINDOW_S in its middle, cut to whole wingbeats. The amplitude at frequency f is the
Hann-windowed Fourier coefficient there, 2 |sum w x exp(-2 pi i f t)| / sum w: exact for a
sinusoid of that frequency, while the slow control motions, hundreds of frequency bins away,
leak into it negligibly.
"""

import numpy as np

TRIM_S = 0.5  # s left out at each end of the flight
MAX_WINDOW_S = 30.0  # s: the longest window analysed (memory stays bounded for any flight)


def roll_pitch_deg(q0, q1, q2, q3):
    """(roll, pitch) in degrees of attitude quaternions given as arrays: components.quaternion.to_euler_zyx's
    ZYX angles, for all of them at once."""
    roll = np.arctan2(2 * (q0 * q1 + q2 * q3), 1 - 2 * (q1 * q1 + q2 * q2))
    pitch = np.arcsin(np.clip(2 * (q0 * q2 - q3 * q1), -1.0, 1.0))
    return np.degrees(roll), np.degrees(pitch)


def attitude_deg(result):
    """(roll, pitch) of the body at every row of a result, in degrees."""
    return rows_roll_pitch(result.data, result.columns)


def flight_window(stretch, dt, wingbeat_hz):
    """Row indices of the analysed window within an airborne stretch (start, end) of rows dt apart,
    or an empty range if it is too short or the robot has no wingbeat (wingbeat_hz 0: rotors; None: not known)."""
    start, end = stretch
    if end - start < 2 or dt <= 0 or not wingbeat_hz or wingbeat_hz <= 0:
        return range(0)
    trim = int(round(TRIM_S / dt))
    first, last = start + trim, end - trim
    longest = int(round(MAX_WINDOW_S / dt))
    if last - first > longest:
        first = (first + last - longest) // 2
        last = first + longest
    per_beat = 1.0 / (wingbeat_hz * dt)
    beats = int((last - first) // per_beat)
    return range(first, first + int(round(beats * per_beat))) if beats >= 4 else range(0)


def window_rows(result, window, csv_path):
    """The rows of `window` at full resolution: from the result in memory, or, where the recorder
    kept only every stride-th row, read back from result.csv (at most MAX_WINDOW_S of them)."""
    if not len(window):
        return np.empty((0, len(result.columns)))
    if result.stride == 1:
        return result.data[window.start : window.stop]
    return np.loadtxt(csv_path, delimiter=",", skiprows=1 + window.start, max_rows=len(window), ndmin=2)


def amplitude_at(t, x, frequency):
    """Amplitude of x(t) at `frequency` (Hz), Hann window."""
    w = np.hanning(len(t))
    return float(2 * abs(np.sum(w * (x - np.mean(x)) * np.exp(-2j * np.pi * frequency * t))) / np.sum(w))


def rows_roll_pitch(rows, columns):
    """(roll, pitch) in degrees of the body at each of `rows` (named by `columns`)."""
    col = {name: i for i, name in enumerate(columns)}
    return roll_pitch_deg(*(rows[:, col[f"plant.q{j}"]] for j in range(4)))


def oscillation(rows, columns, wingbeat_hz):
    """Summary fields: the body's roll and pitch amplitude at the wingbeat frequency (deg) over
    the analysed window's rows."""
    fields = {"wingbeat_hz": wingbeat_hz, "wingbeat_roll_amplitude_deg": None, "wingbeat_pitch_amplitude_deg": None}
    if len(rows):
        roll, pitch = rows_roll_pitch(rows, columns)
        fields["wingbeat_roll_amplitude_deg"] = amplitude_at(rows[:, 0], roll, wingbeat_hz)
        fields["wingbeat_pitch_amplitude_deg"] = amplitude_at(rows[:, 0], pitch, wingbeat_hz)
    return fields


def plot_wingbeats(rows, columns, summary, wingbeat_hz, path, beats=5):
    """wingbeats.png: roll and pitch over a few wingbeats mid-flight, and the spectrum of pitch,
    from the analysed window's rows."""
    from matplotlib.figure import Figure  # not pyplot: 0.2 s less to import, and no global state

    fig = Figure(figsize=(8, 7))

    (top, bottom) = fig.subplots(2, 1)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.08, top=0.93, hspace=0.3)  # fixed: tight_layout is slow
    if len(rows):
        t = rows[:, 0]
        roll, pitch = rows_roll_pitch(rows, columns)
        middle = len(t) // 2
        shown = slice(middle, middle + int(round(beats / (wingbeat_hz * (t[1] - t[0])))) + 1)
        top.plot(1000 * (t[shown] - t[shown][0]), roll[shown], "C1.-", lw=1, label="roll")
        top.plot(1000 * (t[shown] - t[shown][0]), pitch[shown], "C2.-", lw=1, label="pitch")
        top.set_xlabel(f"time from t = {t[shown][0]:.3f} s (ms)")
        top.set_ylabel("angle (deg)")
        top.legend(loc="upper right", fontsize=8)
        w = np.hanning(len(t))
        spectrum = 2 * np.abs(np.fft.rfft(w * (pitch - np.mean(pitch)))) / np.sum(w)
        frequencies = np.fft.rfftfreq(len(t), t[1] - t[0])
        bottom.semilogy(frequencies[1:], spectrum[1:], "C2", lw=1)
        bottom.axvline(wingbeat_hz, color="k", ls="--", lw=0.8)
        bottom.annotate(
            f"wingbeat {wingbeat_hz:g} Hz: pitch {summary['wingbeat_pitch_amplitude_deg']:.3g} deg",
            (wingbeat_hz, 0.95),
            xycoords=("data", "axes fraction"),
            ha="left",
            va="top",
            fontsize=8,
        )
        bottom.set_xlabel("frequency (Hz)")
        bottom.set_ylabel("pitch amplitude (deg)")
        bottom.set_title(f"spectrum of pitch over {t[-1] - t[0]:.1f} s of flight", fontsize=9)
    else:
        why = (
            "no stretch of flight long enough to analyse"
            if wingbeat_hz
            else "no wingbeat: the robot has no wings"
            if wingbeat_hz == 0
            else "no wingbeat known: the actuation is not ours"
        )
        top.text(0.5, 0.5, why, ha="center", transform=top.transAxes)
    fig.suptitle(f"{summary['scenario']} ({summary['robot']}): the body over a few wingbeats")
    fig.savefig(path, dpi=100)
