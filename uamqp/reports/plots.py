"""Report figures of any run: stroboscopic snapshots, time series, method comparisons, step
timings.

A robot on a planar base is drawn in its plane of motion (x-z, z up, the paper's figures),
any other in side (x-z) and top (x-y) views, both from the same 3-D record
(:class:`~uamqp.simulation.result.SimulationResult`). SI units, angles in rad. Every
function renders off-screen (Agg backend), creates the output directory if needed, writes a
PNG, closes its figure and returns the path of the file it wrote. A path without a suffix
gets ``.png`` appended; the file is always PNG-encoded.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import NullLocator  # noqa: E402

from uamqp.errors import ParameterError  # noqa: E402
from uamqp.reports.figure_io import (  # noqa: E402
    coincidence_note,
    coinciding_groups,
    curve_style,
    out_path,
    positive_or_nan,
    save_figure,
)
from uamqp.robot.model import RobotModel  # noqa: E402
from uamqp.simulation.result import SimulationResult  # noqa: E402

__all__ = ["plot_comparison", "plot_step_times", "plot_strobe", "plot_time_series"]

UAV_HALF_WIDTH_M = 0.15
VIEWS = (("side (x-z)", 0, 2), ("top (x-y)", 0, 1))
_MARK_STYLE = {"color": "0.35", "linestyle": "--", "linewidth": 1.0}


SYMLOG_DECADES = 4
"""Decades shown per sign on a symlog axis: the linear band starts this many decades below
the largest peak (or one decade below the smallest peak, when that is higher)."""


def symlog_linthresh(series: Sequence[np.ndarray]) -> tuple[float, int]:
    """(linthresh, decade of the axis limit) of a symlog axis for ``series``, from the data:
    the limit is the decade above the largest peak |y|, the linear band reaches one decade
    below the smallest nonzero peak but at most :data:`SYMLOG_DECADES` decades below the
    limit (a series smaller than that is drawn in the linear band, near 0). All zero or no
    finite sample: (1, 0)."""
    peaks = [float(np.nanmax(np.abs(s))) for s in series if s.size and np.isfinite(s).any()]
    peaks = [p for p in peaks if p > 0.0]
    if not peaks:
        return 1.0, 0
    hi_dec = int(np.ceil(np.log10(max(peaks))))
    lo_dec = max(int(np.floor(np.log10(min(peaks)))) - 1, hi_dec - SYMLOG_DECADES)
    lo_dec = min(lo_dec, hi_dec - 1)
    return 10.0**lo_dec, hi_dec


def _symlog_axis(ax: plt.Axes, series: Sequence[np.ndarray]) -> None:
    """Symlog y axis with the linear band from :func:`symlog_linthresh`, labelled at 0 and at
    the decades above the band (at most three per sign), so that no two labels touch."""
    linthresh, hi_dec = symlog_linthresh(series)
    lo_dec = int(round(np.log10(linthresh)))
    ax.set_yscale("symlog", linthresh=linthresh, linscale=0.6)
    decs = list(range(hi_dec, lo_dec, -max(1, int(np.ceil((hi_dec - lo_dec) / 3)))))
    ticks = sorted([-(10.0**d) for d in decs] + [0.0] + [10.0**d for d in decs])
    ax.set_yticks(ticks)
    ax.yaxis.set_minor_locator(NullLocator())
    ax.set_ylim(-(10.0**hi_dec), 10.0**hi_dec)


def _legend_above(ax: plt.Axes, handles: Sequence[object] | None = None,
                  labels: Sequence[str] | None = None, ncol: int | None = None) -> None:
    """The panel's legend in one or two rows just above the panel (never on the curves)."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return
    ax.legend(handles, labels, loc="lower left", bbox_to_anchor=(0.0, 1.0),
              ncol=ncol or len(handles), fontsize=7.5, frameon=False, borderaxespad=0.2,
              handlelength=2.2, columnspacing=1.2)


# --------------------------------------------------------------------------------------------
# Stroboscopic snapshots
# --------------------------------------------------------------------------------------------


def _panel_bounds(t: np.ndarray, splits: Sequence[float] | None) -> list[tuple[float, float]]:
    if splits is None:
        t0, t1 = float(t[0]), float(t[-1])
        tm = 0.5 * (t0 + t1)
        return [(t0, tm), (tm, t1)]
    s = [float(v) for v in splits]
    if len(s) < 2 or not all(np.isfinite(s)) or any(b <= a for a, b in zip(s, s[1:])):
        raise ParameterError("splits", splits, "at least two finite, strictly increasing times")
    return list(zip(s[:-1], s[1:]))


def _frame_indices(t: np.ndarray, a: float, b: float, frames: int) -> np.ndarray:
    """Indices of ``frames`` samples nearest to evenly spaced instants in [a, b]."""
    inside = np.flatnonzero((t >= a) & (t <= b))
    if inside.size == 0:
        return inside
    targets = np.linspace(max(a, t[inside[0]]), min(b, t[inside[-1]]), frames)
    idx = inside[np.abs(t[inside][None, :] - targets[:, None]).argmin(axis=1)]
    return np.unique(idx)


_STROBE_LEGEND = {
    "desired EE path": lambda: Line2D([], [], color="0.55", linestyle="--", linewidth=1.6),
    "simulated EE path": lambda: Line2D([], [], color="red", linewidth=1.2),
    "links": lambda: Line2D([], [], color="tab:blue", linewidth=1.8),
    "joints": lambda: Line2D([], [], linestyle="none", marker="o", markersize=5,
                             markerfacecolor="white", markeredgecolor="black"),
    "end-effector": lambda: Line2D([], [], linestyle="none", marker="x", markersize=7,
                                   markeredgewidth=1.6, color="red"),
    "UAV CoG": lambda: Line2D([], [], linestyle="none", marker="o", markersize=11,
                              color="limegreen", markeredgecolor="darkgreen"),
    r"undeformed spring $z_S$": lambda: Line2D([], [], color="black", linewidth=1.5),
}


def plot_strobe(
    path: str | os.PathLike[str],
    robot: RobotModel,
    sim: SimulationResult,
    *,
    title: str,
    frames: int = 10,
    spring_z_m: float | None = None,
    splits: list[float] | None = None,
) -> Path:
    """Stroboscopic snapshots of the run: a robot on a planar base in its x-z plane, one
    panel per time window (below); any other base in side and top views
    (:func:`plot_strobe_views`).

    Each panel shows ``frames`` evenly spaced snapshots (UAV body as a thick segment
    +-0.15 m wide rotated by phi with a large green marker at its CoG, joints as black
    circles, links as blue lines, the EE as a red cross; later snapshots are more opaque),
    the desired EE path (dashed grey) and the simulated EE path (red) over that window.

    Args:
        path: output PNG file.
        robot: the robot ``sim`` was run with (arm geometry for the snapshots).
        sim: the run to draw; ``sim.theta`` must have ``robot.n`` columns.
        title: figure title.
        frames: snapshots per panel, >= 1.
        spring_z_m: if given, height of the undeformed contact spring, drawn as a black
            horizontal line (the load-picking case, Fig. 22).
        splits: panel boundaries in s, e.g. ``[0, 1.6, 7, 12]`` for three panels; default
            two panels, the first and second half of ``sim.t``.
    """
    if not isinstance(frames, (int, np.integer)) or frames < 1:
        raise ParameterError("frames", frames, "an integer >= 1")
    t = np.asarray(sim.t, dtype=float)
    if t.size == 0:
        raise ParameterError("sim.t", t.shape, "at least one sample")
    if sim.theta.ndim != 2 or sim.theta.shape[1] != robot.n:
        raise ParameterError("sim.theta", sim.theta.shape, f"(N, {robot.n}) arm coordinates")
    if robot.base != "planar":
        return plot_strobe_views(path, robot, sim, title=title, frames=frames)
    bounds = _panel_bounds(t, splits)
    out = out_path(path)
    data = robot.model.createData()  # built once, reused for every frame
    xz = [0, 2]

    def snapshot(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pts3 = chain_points(robot, robot.configuration(sim.theta[k], sim.q_base[k]), data)
        axis = UAV_HALF_WIDTH_M * data.oMf[robot.uav_frame].rotation[xz, 0]
        r = pts3[0, xz]
        return r, np.vstack([r - axis, r + axis]), pts3[1:, :][:, xz]

    panels = []
    pts = [np.asarray(sim.ee, dtype=float)[:, xz]]
    for a, b in bounds:
        shots = [snapshot(int(k)) for k in _frame_indices(t, a, b, int(frames))]
        panels.append(shots)
        for r, body, joints in shots:
            pts.extend([r[None, :], body, joints])
    des = np.asarray(sim.ee_des, dtype=float)[:, xz]
    ee = np.asarray(sim.ee, dtype=float)[:, xz]
    if np.isfinite(des).any():
        pts.append(des)
    allp = np.vstack(pts)
    allp = allp[np.isfinite(allp).all(axis=1)]
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    if spring_z_m is not None:
        lo[1], hi[1] = min(lo[1], spring_z_m), max(hi[1], spring_z_m)
    pad = 0.08 * max(float((hi - lo).max()), 0.1)
    xlim = (lo[0] - pad, hi[0] + pad)
    zlim = (lo[1] - pad, hi[1] + pad)
    aspect_w = (xlim[1] - xlim[0]) / (zlim[1] - zlim[0])

    n_pan = len(bounds)
    panel_h = 4.8
    panel_w = float(np.clip(panel_h * aspect_w, 2.5, 8.0))
    fig, axes = plt.subplots(1, n_pan, figsize=(panel_w * n_pan + 0.6, panel_h + 1.0),
                             squeeze=False)
    axes = axes[0]
    for i, ((a, b), shots, ax) in enumerate(zip(bounds, panels, axes)):
        win = (t >= a) & (t <= b)
        if np.isfinite(des[win]).any():
            ax.plot(des[win, 0], des[win, 1], color="0.55", linestyle="--", linewidth=1.6,
                    label="desired EE path", zorder=1)
        ax.plot(ee[win, 0], ee[win, 1], color="red", linewidth=1.2,
                label="simulated EE path", zorder=2)
        n_s = len(shots)
        for j, (r, body, joints) in enumerate(shots):
            alpha = 0.35 + 0.65 * (j + 1) / n_s
            first = j == 0
            ax.plot(body[:, 0], body[:, 1], color="darkgreen", linewidth=4.0, alpha=alpha,
                    solid_capstyle="round", zorder=3)
            ax.plot([r[0], joints[0, 0]], [r[1], joints[0, 1]], color="0.3", linewidth=1.0,
                    alpha=alpha, zorder=3)
            ax.plot(joints[:, 0], joints[:, 1], color="tab:blue", linewidth=1.8, alpha=alpha,
                    label="links" if first else None, zorder=4)
            ax.plot(joints[:-1, 0], joints[:-1, 1], linestyle="none", marker="o",
                    markersize=5, markerfacecolor="white", markeredgecolor="black",
                    alpha=alpha, label="joints" if first else None, zorder=5)
            ax.plot(joints[-1, 0], joints[-1, 1], linestyle="none", marker="x", markersize=7,
                    markeredgewidth=1.6, color="red", alpha=alpha,
                    label="end-effector" if first else None, zorder=6)
            ax.plot(r[0], r[1], linestyle="none", marker="o", markersize=13, color="limegreen",
                    markeredgecolor="darkgreen", alpha=alpha,
                    label="UAV CoG" if first else None, zorder=6)
        if spring_z_m is not None:
            ax.axhline(spring_z_m, color="black", linewidth=1.5,
                       label=r"undeformed spring $z_S$", zorder=2)
        ax.set_xlim(*xlim)
        ax.set_ylim(*zlim)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x [m]")
        if i == 0:
            ax.set_ylabel("z [m]")
        ax.set_title(f"t = {a:.2f} \u2013 {b:.2f} s")
        ax.grid(True, alpha=0.35)
    labels: list[str] = []
    for ax in axes:  # a panel may be the only one with a desired path or the spring
        labels += [lab for lab in ax.get_legend_handles_labels()[1] if lab not in labels]
    handles = [_STROBE_LEGEND[lab]() for lab in labels]  # full-opacity proxies
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 7), fontsize=9,
               frameon=False, bbox_to_anchor=(0.5, -0.02))
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return save_figure(fig, out)


# --------------------------------------------------------------------------------------------
# Views of a 3-D robot, time series, comparisons
# --------------------------------------------------------------------------------------------


def _draw_marks(axes: Sequence[plt.Axes], marks: Sequence[float] | None) -> None:
    """A dashed vertical line per mark on every axis, labelled "t = 1.60 s" (legend entry)."""
    if not marks:
        return
    for ax in axes:
        for m in marks:
            ax.axvline(float(m), label=f"t = {float(m):.2f} s", **_MARK_STYLE)


def chain_points(robot: RobotModel, q: np.ndarray, data: pin.Data) -> np.ndarray:
    """(n + 2, 3) world points B, arm joints in Pinocchio order, EE at configuration q."""
    pin.forwardKinematics(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    pts = [data.oMf[robot.uav_frame].translation]
    pts += [data.oMi[j.joint_id].translation for j in robot.arm]
    pts.append(data.oMf[robot.ee_frame].translation)
    return np.array(pts)


def _snapshots(robot: RobotModel, sim: SimulationResult, frames: int
               ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
    """(chain points, B, UAV body x axis, t) at ``frames`` instants evenly spread in time."""
    data = robot.model.createData()
    idx = np.unique(np.linspace(0, len(sim.t) - 1, max(frames, 2)).round().astype(int))
    out = []
    for k in idx:
        q = robot.configuration(sim.theta[k], sim.q_base[k])
        pts = chain_points(robot, q, data)
        R = data.oMf[robot.uav_frame].rotation
        out.append((pts, pts[0], R[:, 0], float(sim.t[k])))
    return out


def plot_strobe_views(path: str | Path, robot: RobotModel, sim: SimulationResult, *,
                      title: str = "", frames: int = 10) -> Path:
    """Side and top projections of the UAV (a bar along its body x axis through B), the arm
    and the EE paths, at ``frames`` instants coloured by time (viridis, with its colour bar
    in s); one legend for both views below them."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    p = out_path(path)
    snaps = _snapshots(robot, sim, frames)
    fig, axes = plt.subplots(1, 2, figsize=(11.5, 5.6), layout="constrained")
    t0, t1 = float(sim.t[0]), float(sim.t[-1])
    norm = Normalize(vmin=t0, vmax=t1 if t1 > t0 else t0 + 1.0)
    cmap = plt.get_cmap("viridis")
    for ax, (label, i, j) in zip(axes, VIEWS):
        for pts, B, bx, tk in snaps:
            col = cmap(norm(tk))
            ends = np.array([B - UAV_HALF_WIDTH_M * bx, B + UAV_HALF_WIDTH_M * bx])
            ax.plot(ends[:, i], ends[:, j], color=col, lw=3, solid_capstyle="round")
            ax.plot(pts[:, i], pts[:, j], "-o", color=col, lw=1.2, ms=2.5)
        ax.plot(sim.ee[:, i], sim.ee[:, j], "-", color="k", lw=2.2, label="simulated EE",
                zorder=5)
        if np.isfinite(sim.ee_des).all():
            ax.plot(sim.ee_des[:, i], sim.ee_des[:, j], "--", color="tab:red", lw=1.2,
                    label="desired EE", zorder=6)
        ax.set_xlabel("xyz"[i] + " [m]")
        ax.set_ylabel("xyz"[j] + " [m]")
        ax.set_title(label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, lw=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    handles += [Line2D([], [], color=cmap(0.6), lw=3), Line2D([], [], color=cmap(0.6),
                                                              marker="o", ms=3, lw=1.2)]
    labels += ["UAV body (B, body x axis)", "arm: joints and links"]
    fig.suptitle(title or "strobe")
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=list(axes), label="t [s]",
                 shrink=0.85)
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=9,
               frameon=False)
    return save_figure(fig, p)


def plot_time_series(path: str | Path, sim: SimulationResult, *, title: str = "",
                     joint_names: tuple[str, ...] = (), marks: Sequence[float] | None = None
                     ) -> Path:
    """Six panels over time: arm coordinates, base translation of B, attitude change (roll,
    pitch, yaw), reaction torque per body axis and its norm (symlog, :func:`_symlog_axis`),
    the inputs U1 (thrust) and U2..U4 (body torques, right axis), EE error (log). Every panel
    has its legend above it. ``marks`` are instants (s) drawn as vertical dashed lines on
    every panel (the grasp)."""
    p = out_path(path)
    t = sim.t
    fig, ax = plt.subplots(3, 2, figsize=(12, 10), sharex=True)
    for k in range(sim.theta.shape[1]):
        ax[0, 0].plot(t, sim.theta[:, k], lw=1, label=joint_names[k] if joint_names else
                      f"q{k + 1}")
    ax[0, 0].set_ylabel("arm coordinates [rad | m]")
    d = sim.r_B - sim.r_B[0]
    for k, c in enumerate("xyz"):
        ax[0, 1].plot(t, d[:, k], lw=1, label=f"d{c}")
    ax[0, 1].set_ylabel("UAV CoG motion [m]")
    drpy = sim.rpy - sim.rpy[0]
    for k, c in enumerate(("roll", "pitch", "yaw")):
        ax[1, 0].plot(t, drpy[:, k], lw=1, label=c)
    ax[1, 0].set_ylabel("attitude change [rad]")
    for k, c in enumerate("xyz"):
        ax[1, 1].plot(t, sim.tau[:, k], lw=1, label=f"tau_{c}")
    ax[1, 1].plot(t, sim.tau_norm, "k", lw=0.8, label="|tau|")
    _symlog_axis(ax[1, 1], [sim.tau[:, k] for k in range(3)] + [sim.tau_norm])
    ax[1, 1].set_ylabel("reaction torque, body [N m]")
    twin = _plot_inputs(ax[2, 0], t, sim.U)
    err = positive_or_nan(sim.ee_error) if np.isfinite(sim.ee_des).all() else None
    if err is not None and np.isfinite(err).any():
        ax[2, 1].semilogy(t, err, lw=1, label="|EE - desired EE|")
    ax[2, 1].set_ylabel("EE error [m]")
    for a in ax[2]:
        a.set_xlabel("t [s]")
    for a in ax.flat:
        a.grid(True, lw=0.3)
    _draw_marks(list(ax.flat), marks)
    for a in (ax[0, 0], ax[0, 1], ax[1, 0], ax[1, 1], ax[2, 1]):
        _legend_above(a, ncol=min(len(a.get_lines()), 8) or None)
    h1, l1 = ax[2, 0].get_legend_handles_labels()
    h2, l2 = twin.get_legend_handles_labels()
    _legend_above(ax[2, 0], h1[:1] + h2 + h1[1:], l1[:1] + l2 + l1[1:])  # U1..U4, marks
    fig.suptitle(title or "time series")
    fig.tight_layout(h_pad=2.2)
    _offsets_into_labels(fig, list(ax.flat) + [twin])
    fig.tight_layout(h_pad=2.2, w_pad=2.0)
    return save_figure(fig, p)


def _offsets_into_labels(fig: plt.Figure, axes: Sequence[plt.Axes]) -> None:
    """Move each y axis' offset or scale text ("1e-6", "+5.886e1") from the top of the axis,
    where the legend above the panel sits, into its label: "attitude change [rad] x 1e-6"."""
    fig.canvas.draw()
    for a in axes:
        off = a.yaxis.get_offset_text()
        text = off.get_text()
        if text:
            off.set_visible(False)
            a.set_ylabel(f"{a.get_ylabel()} \u00d7 {text.replace(chr(0x2212), '-')}")


def _plot_inputs(ax: plt.Axes, t: np.ndarray, U: np.ndarray) -> plt.Axes:
    """U1 [N] on ``ax``, U2..U4 [N m] on a right-hand twin axis, each with its own colour;
    returns the twin axis (the caller puts one legend naming all four above the panel)."""
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ax.plot(t, U[:, 0], lw=1.2, color=colors[0], label="U1 thrust [N] (left)")
    twin = ax.twinx()
    for k, (c, ls) in enumerate(zip(("U2", "U3", "U4"), ("--", "-.", ":")), start=1):
        twin.plot(t, U[:, k], lw=1.0, ls=ls, color=colors[k], label=f"{c} [N m]")
    ax.set_ylabel("thrust U1 [N]")
    twin.set_ylabel("U2..U4 [N m]")
    return twin


def comparison_series(sim: SimulationResult) -> dict[str, np.ndarray]:
    """t, EE error, UAV displacement (dx, dy, dz), rotation angle and |tau| of a record."""
    d = sim.r_B - sim.r_B[0]
    return {"t": sim.t, "err": sim.ee_error, "dx": d[:, 0], "dy": d[:, 1], "dz": d[:, 2],
            "rot": sim.attitude_change()[2], "tau": sim.tau_norm}


COMPARISON_ROWS = (("err", "EE error [m]", "log"), ("dx", "UAV dx [m]", "linear"),
                   ("dy", "UAV dy [m]", "linear"), ("dz", "UAV dz [m]", "linear"),
                   ("rot", "UAV rotation [rad]", "linear"),
                   ("tau", "|reaction torque| [N m]", "log"))
"""(series key, y label, scale) of the panels of :func:`plot_comparison`, top to bottom."""


def plot_comparison(path: str | Path, sims: Mapping[str, SimulationResult], *, title: str
                    ) -> Path:
    """One curve per method: EE error (log), the UAV CoG's dx, dy, dz, its rotation angle
    |log3(R_0^T R)| and the reaction torque's norm (log), over time.

    Each method has its own colour, line style and marker (:func:`curve_style`), so that
    methods whose curves coincide all stay visible; one legend for every panel sits above
    them, with a note naming the methods whose curves agree to within
    :data:`~uamqp.reports.figure_io.COINCIDE_REL` of their scale on every panel
    (:func:`coinciding_groups`), e.g. "egj = qp-daqp to 1e-9"."""
    p = out_path(path)
    rows = COMPARISON_ROWS
    fig, axes = plt.subplots(len(rows), 1, sharex=True, figsize=(9.0, 14.0))
    series = {name: comparison_series(sim) for name, sim in sims.items()}
    for k, (name, s) in enumerate(series.items()):
        style = curve_style(k, len(s["t"]), len(series))
        for ax, (key, _, scale) in zip(axes, rows):
            y = positive_or_nan(s[key]) if scale == "log" else s[key]
            ax.plot(s["t"], y, label=name, **style)
    for ax, (_, label, scale) in zip(axes, rows):
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3)
        if scale == "log":
            ax.set_yscale("log")
    axes[-1].set_xlabel("t [s]")
    handles, labels = axes[0].get_legend_handles_labels()
    note = coincidence_note(coinciding_groups(
        {n: [s[key] for key, _, _ in rows] for n, s in series.items()}))
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0, 1, 0.955 - 0.012 * note.count("\n")))
    top = axes[0].get_position().y1
    fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, top + 0.002),
               ncol=min(len(labels), 6), fontsize=9, frameon=False, handlelength=3.2)
    if note:
        fig.text(0.5, top + 0.026, note, ha="center", va="bottom", fontsize=9, color="0.2")
    return save_figure(fig, p)


# --------------------------------------------------------------------------------------------
# Per-step computation time
# --------------------------------------------------------------------------------------------


def plot_step_times(
    path: str | os.PathLike[str],
    samples_us: Mapping[str, np.ndarray],
    *,
    title: str,
    budget_us: float | None = None,
) -> Path:
    """Per-method distributions of the per-step computation time, microseconds, log x.

    One horizontal box per method (whiskers at the 1st and 99th percentiles, outliers as
    dots) with its median and 99th percentile written to the right of the axes. Non-finite and
    non-positive samples are dropped. ``budget_us``, if given, is drawn as a vertical red
    line (e.g. 1000 us for a 1 ms control step).
    """
    if not samples_us:
        raise ParameterError("samples_us", samples_us, "at least one method")
    names = list(samples_us)
    data = []
    for name in names:
        s = np.asarray(samples_us[name], dtype=float).ravel()
        data.append(s[np.isfinite(s) & (s > 0.0)])
    if not any(d.size for d in data):
        raise ParameterError("samples_us", {n: d.size for n, d in zip(names, data)},
                             "at least one finite, positive sample")
    out = out_path(path)
    fig, ax = plt.subplots(figsize=(9.0, 1.0 + 0.6 * len(names) + 0.8))
    pos = np.arange(1, len(names) + 1)[::-1]  # first method at the top
    keep = [i for i, d in enumerate(data) if d.size]
    # ``orientation`` exists from matplotlib 3.10; ``vert`` is deprecated since 3.11.
    mpl_ver = tuple(int(v) for v in matplotlib.__version__.split(".")[:2] if v.isdigit())
    horiz = {"orientation": "horizontal"} if mpl_ver >= (3, 10) else {"vert": False}
    bp = ax.boxplot([data[i] for i in keep], positions=pos[keep], **horiz, widths=0.55,
                    whis=(1, 99), patch_artist=True, showfliers=True,
                    flierprops={"marker": ".", "markersize": 2, "alpha": 0.4})
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for box, i in zip(bp["boxes"], keep):
        box.set_facecolor(colors[i % len(colors)])
        box.set_alpha(0.55)
    for m in bp["medians"]:
        m.set_color("black")
    ax.set_xscale("log")
    ax.set_yticks(pos)
    ax.set_yticklabels(names)
    ax.set_ylim(0.4, len(names) + 0.6)
    allv = np.concatenate([d for d in data if d.size])
    lo, hi = float(allv.min()), float(allv.max())
    if budget_us is not None:
        lo, hi = min(lo, budget_us), max(hi, budget_us)
        ax.axvline(budget_us, color="tab:red", linestyle="--", linewidth=1.2,
                   label=f"budget {budget_us:g} \u00b5s")
        ax.legend(loc="best", fontsize=9)
    ax.set_xlim(lo / 1.5, hi * 1.5)
    for i, d in enumerate(data):
        if d.size:
            txt = (f"median {np.median(d):.3g} \u00b5s, p99 {np.percentile(d, 99):.3g} \u00b5s"
                   f"  (n={d.size})")
        else:
            txt = "no samples"
        ax.annotate(txt, xy=(1.0, pos[i]), xycoords=("axes fraction", "data"),
                    xytext=(6, 0), textcoords="offset points", ha="left", va="center",
                    fontsize=8, color="0.2")
    ax.set_xlabel("time per step [\u00b5s]")
    ax.grid(True, axis="x", which="both", alpha=0.35)
    ax.set_title(title)
    fig.tight_layout()
    return save_figure(fig, out)
