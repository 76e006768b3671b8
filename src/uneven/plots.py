"""Figures of a run: time histories (paper Fig. 3 / Fig. 6) and stick-figure snapshots (Fig. 4 / Fig. 7).

Angles are drawn in degrees; everything else in SI (x_g in mm for legibility).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from uneven.dynamics import PlanarModel  # noqa: E402
from uneven.simulate import Trajectory  # noqa: E402


def _mark_events(ax: plt.Axes, traj: Trajectory) -> None:
    for k, event in enumerate(traj.events):
        ax.axvline(event.time, color="0.4", ls="--", lw=0.8, label=event.name.replace("_", " ") if k == 0 else None)


def time_histories(traj: Trajectory, joint_names: list[str], title: str, path: Path) -> None:
    """Four panels: (a) CoM x [mm], (b) foot angle [deg], (c) joint velocities [rad/s], (d) torques [N m]."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True, constrained_layout=True)
    t = traj.t
    ax = axes[0, 0]
    ax.plot(t, traj.com_x * 1e3, color="C0")
    ax.set_ylabel("CoM position $x_g$ [mm]")
    ax.set_title("(a) CoM position")
    ax = axes[0, 1]
    ax.plot(t, np.degrees(traj.phi), color="C1")
    ax.set_ylabel(r"foot angle $\phi$ [deg]")
    ax.set_title("(b) foot angle")
    ax = axes[1, 0]
    for i, name in enumerate(joint_names):
        ax.plot(t, traj.theta_dot[:, i], label=name)
    ax.set_ylabel(r"joint velocity $\dot\theta$ [rad/s]")
    ax.set_title("(c) joint velocities")
    ax.legend(loc="best", fontsize=8)
    ax = axes[1, 1]
    for i, name in enumerate(joint_names):
        ax.plot(t, traj.tau[:, i], label=name)
    ax.set_ylabel(r"torque $\tau$ [N m]")
    ax.set_title("(d) joint torques")
    ax.legend(loc="best", fontsize=8)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        _mark_events(ax, traj)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    if traj.events:
        axes[0, 0].legend(loc="best", fontsize=8)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def snapshots(
    model: PlanarModel,
    traj: Trajectory,
    title: str,
    path: Path,
    count: int = 7,
    heel_in_foot: np.ndarray | None = None,
) -> None:
    """The robot to scale as stick figures at ``count`` evenly spaced times, side by side.

    Args:
        model: the robot's model (for the kinematics).
        traj: the run.
        title: figure title.
        path: PNG file to write.
        count: number of snapshots.
        heel_in_foot: if given, the heel [m] in the foot frame; the sole (contact -> heel -> ankle) is drawn.
    """
    index = np.linspace(0, len(traj.t) - 1, count).round().astype(int)
    frames = [model.chain_points(traj.q[k]) for k in index]
    allpts = np.vstack(frames)
    span_x = max(0.25, float(np.ptp(allpts[:, 0])) + 0.1)
    lo_z, hi_z = min(0.0, allpts[:, 1].min()) - 0.03, allpts[:, 1].max() + 0.03
    fig, axes = plt.subplots(1, count, figsize=(1.6 * count, 3.6), sharey=True, constrained_layout=True)
    center = float(np.mean(allpts[:, 0]))
    for ax, k, pts in zip(axes, index, frames, strict=True):
        ax.axhline(0.0, color="0.5", lw=1)
        if heel_in_foot is not None:
            angle = traj.phi[k]
            rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
            heel = pts[0] + rot @ heel_in_foot
            sole = np.array([pts[0], heel, pts[1]])
            ax.fill(sole[:, 0], sole[:, 1], color="C0", alpha=0.35, lw=0)
        ax.plot(pts[:, 0], pts[:, 1], "-", color="C0", lw=2.5, solid_capstyle="round")
        ax.plot(pts[:-1, 0], pts[:-1, 1], "o", color="k", ms=3)
        ax.plot(traj.com_x[k], _com_z(model, traj.q[k]), "x", color="C3", ms=7, mew=2)
        ax.axvline(0.0, color="C3", lw=0.6, ls=":")
        ax.set_xlim(center - span_x / 2, center + span_x / 2)
        ax.set_ylim(lo_z, hi_z)
        ax.set_aspect("equal")
        ax.set_title(f"t = {traj.t[k]:.2f} s\n{traj.mode[k]}", fontsize=9)
        ax.set_xlabel("x [m]")
    axes[0].set_ylabel("z [m]")
    fig.suptitle(f"{title} (x: CoM; dotted: contact)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _com_z(model: PlanarModel, q: np.ndarray) -> float:
    return float(model.com(q, np.zeros_like(q))[0][1])
