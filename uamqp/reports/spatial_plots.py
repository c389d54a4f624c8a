"""Figures of a spatial run: stroboscopic side (x-z) and top (x-y) views of the UAV and arm
with the desired and actual EE paths, and the time series (joints, base motion, attitude,
reaction torque per axis, EE error). Off-screen (Agg), PNG, SI units, rad."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from uamqp.reports.figure_io import out_path, positive_or_nan, save_figure  # noqa: E402
from uamqp.robot.model import RobotModel  # noqa: E402
from uamqp.simulation.spatial_result import SpatialSimulationResult  # noqa: E402

UAV_HALF_SPAN_M = 0.15
VIEWS = (("side (x-z)", 0, 2), ("top (x-y)", 0, 1))


def chain_points(robot: RobotModel, q: np.ndarray, data: pin.Data) -> np.ndarray:
    """(n + 2, 3) world points B, arm joints in Pinocchio order, EE at configuration q."""
    pin.forwardKinematics(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    pts = [data.oMf[robot.uav_frame].translation]
    pts += [data.oMi[j.joint_id].translation for j in robot.arm]
    pts.append(data.oMf[robot.ee_frame].translation)
    return np.array(pts)


def _snapshots(robot: RobotModel, sim: SpatialSimulationResult, frames: int
               ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(chain points, B, UAV body x axis) at ``frames`` instants evenly spread in time."""
    data = robot.model.createData()
    idx = np.unique(np.linspace(0, len(sim.t) - 1, max(frames, 2)).round().astype(int))
    out = []
    for k in idx:
        q = robot.configuration(sim.theta[k], sim.q_base[k])
        pts = chain_points(robot, q, data)
        R = data.oMf[robot.uav_frame].rotation
        out.append((pts, pts[0], R[:, 0]))
    return out


def plot_strobe_3d(path: str | Path, robot: RobotModel, sim: SpatialSimulationResult, *,
                   title: str = "", frames: int = 10) -> Path:
    """Side and top projections of the UAV (a bar along its body x axis through B), the arm
    and the EE paths, at ``frames`` instants (light to dark in time)."""
    p = out_path(path)
    snaps = _snapshots(robot, sim, frames)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    shades = np.linspace(0.25, 1.0, len(snaps))
    for ax, (label, i, j) in zip(axes, VIEWS):
        for (pts, B, bx), s in zip(snaps, shades):
            col = plt.cm.viridis(s)
            ends = np.array([B - UAV_HALF_SPAN_M * bx, B + UAV_HALF_SPAN_M * bx])
            ax.plot(ends[:, i], ends[:, j], color=col, lw=3, solid_capstyle="round")
            ax.plot(pts[:, i], pts[:, j], "-o", color=col, lw=1.2, ms=2.5)
        if np.isfinite(sim.ee_des).all():
            ax.plot(sim.ee_des[:, i], sim.ee_des[:, j], "--", color="tab:red", lw=1.0,
                    label="desired EE")
        ax.plot(sim.ee[:, i], sim.ee[:, j], "-", color="k", lw=0.8, label="simulated EE")
        ax.set_xlabel("xyz"[i] + " [m]")
        ax.set_ylabel("xyz"[j] + " [m]")
        ax.set_title(label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, lw=0.3)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(title or "strobe")
    return save_figure(fig, p)


def plot_time_series_3d(path: str | Path, sim: SpatialSimulationResult, *, title: str = "",
                        joint_names: tuple[str, ...] = ()) -> Path:
    """Six panels over time: arm coordinates, base translation of B, attitude change (roll,
    pitch, yaw), reaction torque per body axis and its norm (symlog), EE error (log)."""
    p = out_path(path)
    t = sim.t
    fig, ax = plt.subplots(3, 2, figsize=(12, 9), sharex=True)
    for k in range(sim.theta.shape[1]):
        ax[0, 0].plot(t, sim.theta[:, k], lw=1, label=joint_names[k] if joint_names else
                      f"q{k + 1}")
    ax[0, 0].set_ylabel("arm coordinates [rad | m]")
    ax[0, 0].legend(fontsize=6, ncol=2)
    d = sim.r_B - sim.r_B[0]
    for k, c in enumerate("xyz"):
        ax[0, 1].plot(t, d[:, k], lw=1, label=f"d{c}")
    ax[0, 1].set_ylabel("UAV CoG motion [m]")
    ax[0, 1].legend(fontsize=7)
    drpy = sim.rpy - sim.rpy[0]
    for k, c in enumerate(("roll", "pitch", "yaw")):
        ax[1, 0].plot(t, drpy[:, k], lw=1, label=c)
    ax[1, 0].set_ylabel("attitude change [rad]")
    ax[1, 0].legend(fontsize=7)
    for k, c in enumerate("xyz"):
        ax[1, 1].plot(t, sim.tau[:, k], lw=1, label=f"tau_{c}")
    ax[1, 1].plot(t, sim.tau_norm, "k", lw=0.8, label="|tau|")
    peak = float(np.nanmax(sim.tau_norm)) if sim.tau_norm.size else 0.0
    ax[1, 1].set_yscale("symlog", linthresh=max(peak * 1e-3, 1e-12))
    ax[1, 1].set_ylabel("reaction torque, body [N m]")
    ax[1, 1].legend(fontsize=7)
    for k, lab in enumerate(("U1 [N]",)):
        ax[2, 0].plot(t, sim.U[:, k], lw=1, label=lab)
    ax2 = ax[2, 0].twinx()
    for k, c in enumerate(("U2", "U3", "U4"), start=1):
        ax2.plot(t, sim.U[:, k], lw=0.8, ls="--", label=f"{c} [N m]")
    ax[2, 0].set_ylabel("thrust U1 [N]")
    ax2.set_ylabel("body torques [N m]")
    ax2.legend(fontsize=7, loc="upper right")
    err = positive_or_nan(sim.ee_error) if np.isfinite(sim.ee_des).all() else None
    if err is not None and np.isfinite(err).any():
        ax[2, 1].semilogy(t, err, lw=1)
    ax[2, 1].set_ylabel("EE error [m]")
    for a in ax[2]:
        a.set_xlabel("t [s]")
    for a in ax.flat:
        a.grid(True, lw=0.3)
    fig.suptitle(title or "time series")
    fig.tight_layout()
    return save_figure(fig, p)


def comparison_series(sim) -> dict[str, np.ndarray]:
    """t, EE error, UAV displacement (dx, dy, dz), rotation angle and |tau| of a planar
    (:class:`~uamqp.simulation.result.SimulationResult`) or a spatial record, so that runs of
    both kinds overlay in one comparison."""
    if isinstance(sim, SpatialSimulationResult):
        d = sim.r_B - sim.r_B[0]
        return {"t": sim.t, "err": sim.ee_error, "dx": d[:, 0], "dy": d[:, 1], "dz": d[:, 2],
                "rot": sim.attitude_change()[2], "tau": sim.tau_norm}
    b = sim.base - sim.base[0]
    return {"t": sim.t, "err": sim.ee_error, "dx": b[:, 0], "dy": np.zeros_like(b[:, 0]),
            "dz": b[:, 1], "rot": np.abs(b[:, 2]), "tau": np.abs(sim.tau_reaction)}


def plot_comparison_3d(path: str | Path, sims: dict[str, object], *, title: str) -> Path:
    """One colour per method: EE error (log), the UAV CoG's dx, dy, dz, its rotation angle
    |log3(R_0^T R)| and the reaction torque's norm (log), over time."""
    p = out_path(path)
    rows = (("err", "EE error [m]", "log"), ("dx", "UAV dx [m]", "linear"),
            ("dy", "UAV dy [m]", "linear"), ("dz", "UAV dz [m]", "linear"),
            ("rot", "UAV rotation [rad]", "linear"), ("tau", "|reaction torque| [N m]", "log"))
    fig, axes = plt.subplots(len(rows), 1, sharex=True, figsize=(9.0, 14.0))
    for name, sim in sims.items():
        s = comparison_series(sim)
        for ax, (key, _, scale) in zip(axes, rows):
            y = positive_or_nan(s[key]) if scale == "log" else s[key]
            ax.plot(s["t"], y, lw=1, label=name)
    for ax, (_, label, scale) in zip(axes, rows):
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3)
        if scale == "log":
            ax.set_yscale("log")
    axes[0].legend(fontsize=8, ncol=min(len(sims), 4))
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, p)
