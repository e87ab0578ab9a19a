"""figure.png of a run, in the paper's style: reference dashed, measured solid, per axis."""

from matplotlib.figure import Figure  # not pyplot: 0.2 s less to import, and no global state

from fwmav.tools.analysis.wingbeat import attitude_deg


def plot(result, summary, path):
    col = {name: i for i, name in enumerate(result.columns)}
    d = result.data
    t = d[:, 0]
    fig = Figure(figsize=(8, 9))
    axes = fig.subplots(4, 1, sharex=True)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.06, top=0.95, hspace=0.12)  # fixed: tight_layout takes 0.2 s
    for ax, i in zip(axes[:3], (1, 2, 3)):
        ax.plot(t, 100 * d[:, col[f"controller.rd{i}"]], "k--", lw=1, label="reference")
        ax.plot(t, 100 * d[:, col[f"mocap.r{i}_meas"]], "C0", lw=1, label="measured")
        ax.set_ylabel(f"$r_{i}$ (cm)")
    axes[0].legend(loc="upper right", fontsize=8)
    roll, pitch = attitude_deg(result)
    axes[3].plot(t, roll, "C1", lw=1, label="roll")
    axes[3].plot(t, pitch, "C2", lw=1, label="pitch")
    axes[3].set_ylabel("angle (deg)")
    axes[3].legend(loc="upper right", fontsize=8)
    axes[3].set_xlabel("time (s)")
    if summary["status"] != "completed":
        when = summary.get("fell_at_s") or summary["end_time"]
        for ax in axes:
            ax.axvline(when, color="r", lw=1)
        axes[0].annotate(
            summary["status"].replace("_", " "),
            (when, 0.95),
            xycoords=("data", "axes fraction"),
            color="r",
            ha="right",
            va="top",
            fontsize=8,
        )
    ended = (
        f"fell at {summary['fell_at_s']:.2f} s"
        if summary.get("fell_at_s")
        else f"{summary['status']}, {summary['end_time']:.2f} s"
    )
    fig.suptitle(f"{summary['scenario']} ({summary['robot']}): {ended}")
    fig.savefig(path, dpi=100)
