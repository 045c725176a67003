"""PNG figures of a flight, like the paper's results section (matplotlib, Agg back-end).

Input: a dict of trace columns (quad_sitl.sim.TRACE_COLUMNS and, when present, the ESO
disturbance estimates ``eso_d_*``) and the payload event times.
"""

from __future__ import annotations

import numpy as np


def pyplot():
    """matplotlib.pyplot on the Agg back-end (files, no display); imported on first use, so that
    the tools that do not plot do not load matplotlib."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def mark_events(ax, event_times, color="0.4"):
    """A dashed vertical line at each payload event."""
    for te in event_times:
        ax.axvline(te, color=color, ls="--", lw=0.8)


def overview(data: dict, event_times, path, title="quad_control"):
    """One PNG: 3-D path vs reference, position errors, attitude, mass, thrust and torques."""
    plt = pyplot()
    fig = overview_figure(data, event_times, title)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def overview_figure(data: dict, event_times, title="quad_control"):
    """The figure of :func:`overview` (the caller saves and closes it)."""
    plt = pyplot()
    t = np.asarray(data["t_s"])
    fig = plt.figure(figsize=(15, 10), constrained_layout=True)
    fig.suptitle(title)
    gs = fig.add_gridspec(3, 3)
    ax3 = fig.add_subplot(gs[0:2, 0], projection="3d")
    ax3.plot(data["x_ref_m"], data["y_ref_m"], data["z_ref_m"], "k--", lw=1, label="reference")
    ax3.plot(data["x_m"], data["y_m"], data["z_m"], "C0", lw=1.2, label="flown")
    ax3.set_xlabel("X [m]")
    ax3.set_ylabel("Y [m]")
    ax3.set_zlabel("Z [m]")
    # a 3-D axes draws its labels outside the box constrained_layout gives it: shrink the box
    # so that "Z [m]" does not land on the next panel's axis label
    ax3.set_box_aspect(None, zoom=0.82)
    for axis in (ax3.xaxis, ax3.yaxis):  # the default 9 ticks of +-2 m run into each other
        axis.set_major_locator(plt.MaxNLocator(5))
    ax3.legend(loc="upper left")
    ax3.set_title("3-D path (ENU)")

    ax = fig.add_subplot(gs[0, 1])
    for i, a in enumerate("xyz"):
        ax.plot(t, np.asarray(data[f"{a}_m"]) - np.asarray(data[f"{a}_ref_m"]), f"C{i}",
                lw=0.9, label=f"e_{a}")
    mark_events(ax, event_times)
    ax.set_ylabel("position error [m]")
    ax.set_title("tracking error (dashed: payload events)")
    ax.legend(ncol=3)
    ax.grid(alpha=0.3)

    ax = fig.add_subplot(gs[0, 2])
    for i, a in enumerate("xyz"):
        ax.plot(t, np.asarray(data[f"{a}_m"]) - np.asarray(data[f"{a}_ref_m"]), f"C{i}", lw=0.9)
    mark_events(ax, event_times)
    ax.set_xlim(15.0, t[-1] if t.size else 1.0)
    mask = t >= 15.0
    if mask.any():
        errs = np.concatenate([np.abs(np.asarray(data[f"{a}_m"]) - np.asarray(data[f"{a}_ref_m"]))
                               [mask] for a in "xyz"])
        lim = max(float(np.percentile(errs, 95)) * 1.5, 1e-4)
        ax.set_ylim(-lim, lim)
    ax.set_title("tracking error, zoom (t >= 15 s)")
    ax.grid(alpha=0.3)

    ax = fig.add_subplot(gs[1, 1])
    for i, a in enumerate(("roll", "pitch", "yaw")):
        ax.plot(t, np.degrees(data[f"{a}_rad"]), f"C{i}", lw=0.9, label=a)
        ax.plot(t, np.degrees(data[f"{a}_ref_rad"]), f"C{i}--", lw=0.8)
    mark_events(ax, event_times)
    ax.set_ylabel("angle [deg]")
    ax.set_title("attitude (solid) vs setpoint (dashed)")
    ax.legend(ncol=3)
    ax.grid(alpha=0.3)

    ax = fig.add_subplot(gs[1, 2])
    ax.plot(t, data["mass_kg"], "k", lw=1.2, label="true m")
    ax.plot(t, data["mass_est_kg"], "C3", lw=1.0, label="estimate m_hat")
    mark_events(ax, event_times)
    ax.set_ylabel("mass [kg]")
    ax.set_title("total mass")
    ax.legend()
    ax.grid(alpha=0.3)

    ax = fig.add_subplot(gs[2, 0])
    ax.plot(t, data["thrust_n"], "C0", lw=0.9)
    mark_events(ax, event_times)
    ax.set_ylabel("thrust T [N]")
    ax.set_xlabel("t [s]")
    ax.set_title("collective thrust")
    ax.grid(alpha=0.3)

    ax = fig.add_subplot(gs[2, 1])
    for i, a in enumerate("xyz"):
        ax.plot(t, data[f"tau_{a}_nm"], f"C{i}", lw=0.8, label=f"tau_{a}")
    mark_events(ax, event_times)
    ax.set_ylabel("torque [N m]")
    ax.set_xlabel("t [s]")
    ax.set_title("control torques (body)")
    ax.legend(ncol=3)
    ax.grid(alpha=0.3)

    ax = fig.add_subplot(gs[2, 2])
    if "eso_d_roll" in data:
        for i, a in enumerate(("roll", "pitch", "yaw")):
            ax.plot(t, data[f"eso_d_{a}"], f"C{i}", lw=0.8, label=f"z3 {a}")
        ax.set_ylabel("ESO total disturbance [rad/s^2]")
        ax.set_title("ESO disturbance estimates")
        ax.legend(ncol=3)
    mark_events(ax, event_times)
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)
    return fig
