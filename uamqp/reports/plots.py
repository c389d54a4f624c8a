"""Report figures: stroboscopic snapshots, time series, method comparisons, step timings.

Conventions as everywhere in uamqp: the x-z plane with z up, SI units, angles in rad. Every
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
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import NullLocator  # noqa: E402

from uamqp.errors import ParameterError  # noqa: E402
from uamqp.model.builder import build_uam_model  # noqa: E402
from uamqp.model.configuration import UamConfiguration  # noqa: E402
from uamqp.model.params import UamParams  # noqa: E402
from uamqp.reports.figure_io import out_path, positive_or_nan, save_figure  # noqa: E402
from uamqp.simulation.result import SimulationResult  # noqa: E402

__all__ = ["plot_comparison", "plot_step_times", "plot_strobe", "plot_time_series"]

UAV_HALF_WIDTH_M = 0.15
_MARK_STYLE = {"color": "0.35", "linestyle": "--", "linewidth": 1.0}


def _ee_error(sim: SimulationResult) -> np.ndarray | None:
    """EE error with NaN where there is no desired point; None if there is none at all."""
    des = np.asarray(sim.ee_des, dtype=float)
    if des.size == 0 or not np.isfinite(des).all(axis=1).any():
        return None
    err = np.linalg.norm(np.asarray(sim.ee, dtype=float) - des, axis=1)
    return positive_or_nan(err)


def _symlog_axis(ax: plt.Axes, series: Sequence[np.ndarray]) -> None:
    """Symlog y axis whose linear band sits two decades below the smallest series peak, with
    at most about five labelled decades per sign so that the tick labels stay legible."""
    peaks = [float(np.nanmax(np.abs(s))) for s in series if s.size and np.isfinite(s).any()]
    peaks = [p for p in peaks if p > 0.0]
    if not peaks:
        ax.set_yscale("symlog", linthresh=1.0)
        return
    lo_dec = int(np.floor(np.log10(max(min(peaks), 1e-300)))) - 2
    hi_dec = int(np.ceil(np.log10(max(peaks))))
    lo_dec = max(lo_dec, -12, hi_dec - 14)
    ax.set_yscale("symlog", linthresh=10.0**lo_dec)
    step = max(1, int(np.ceil((hi_dec - lo_dec) / 5)))
    decs = list(range(hi_dec, lo_dec - 1, -step))
    ticks = sorted([-(10.0**d) for d in decs] + [0.0] + [10.0**d for d in decs])
    ax.set_yticks(ticks)
    ax.yaxis.set_minor_locator(NullLocator())
    ax.set_ylim(-(10.0**hi_dec), 10.0**hi_dec)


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
    params: UamParams,
    sim: SimulationResult,
    *,
    title: str,
    frames: int = 10,
    spring_z_m: float | None = None,
    splits: list[float] | None = None,
) -> Path:
    """Stroboscopic snapshots of the UAM in the x-z plane, one panel per time window.

    Each panel shows ``frames`` evenly spaced snapshots (UAV body as a thick segment
    +-0.15 m wide rotated by phi with a large green marker at its CoG, joints as black
    circles, links as blue lines, the EE as a red cross; later snapshots are more opaque),
    the desired EE path (dashed grey) and the simulated EE path (red) over that window.

    Args:
        path: output PNG file.
        params: the UAM parameters ``sim`` was run with (arm geometry for the snapshots).
        sim: the run to draw; ``sim.q`` must have ``params.n_joints`` columns.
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
    q = np.asarray(sim.q, dtype=float)
    base = np.asarray(sim.base, dtype=float)
    if t.size == 0:
        raise ParameterError("sim.t", t.shape, "at least one sample")
    if q.ndim != 2 or q.shape[1] != params.n_joints:
        raise ParameterError("sim.q", q.shape, f"(N, {params.n_joints}) joint angles")
    bounds = _panel_bounds(t, splits)
    out = out_path(path)

    cfg = UamConfiguration(build_uam_model(params))  # built once, reused for every frame
    q_full = np.zeros(cfg.nv)

    def snapshot(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q_full[:3] = base[k]
        q_full[3:] = q[k]
        cfg.update(q_full)
        phi = base[k, 2]
        axis = UAV_HALF_WIDTH_M * np.array([np.cos(phi), np.sin(phi)])
        body = np.vstack([cfg.r_uav - axis, cfg.r_uav + axis])
        return cfg.r_uav.copy(), body, cfg.joint_positions()

    panels = []
    pts = [np.asarray(sim.ee, dtype=float)]
    for a, b in bounds:
        shots = [snapshot(int(k)) for k in _frame_indices(t, a, b, int(frames))]
        panels.append(shots)
        for r, body, joints in shots:
            pts.extend([r[None, :], body, joints])
    des = np.asarray(sim.ee_des, dtype=float)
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
        ax.plot(sim.ee[win, 0], sim.ee[win, 1], color="red", linewidth=1.2,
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
# Time series of one run
# --------------------------------------------------------------------------------------------


def _draw_marks(axes: Sequence[plt.Axes], marks: Sequence[float] | None) -> None:
    if not marks:
        return
    for ax in axes:
        for m in marks:
            ax.axvline(float(m), **_MARK_STYLE)
    top = axes[0]
    for m in marks:
        top.annotate(f"{float(m):.2f} s", xy=(float(m), 1.0), xycoords=("data", "axes fraction"),
                     xytext=(3, -3), textcoords="offset points", fontsize=8, color="0.35",
                     ha="left", va="top")


def plot_time_series(
    path: str | os.PathLike[str],
    sim: SimulationResult,
    *,
    title: str,
    marks: list[float] | None = None,
) -> Path:
    """Stacked time series of one run, sharing t.

    Rows: joint angles q_i [rad]; UAV translations x - x0 and z - z0 [m]; UAV rotation
    phi [rad]; reaction torque on the UAV [N m]; and, if ``sim.ee_des`` has any finite
    sample, the EE position error [m] on a log scale (NaN/zero samples are left out).
    ``marks`` are instants (s) drawn as vertical dashed lines on every row, e.g. the grasp.
    """
    t = np.asarray(sim.t, dtype=float)
    q = np.asarray(sim.q, dtype=float)
    base = np.asarray(sim.base, dtype=float)
    err = _ee_error(sim)
    out = out_path(path)

    n_rows = 4 if err is None else 5
    fig, axes = plt.subplots(n_rows, 1, sharex=True, figsize=(9.0, 2.0 * n_rows + 0.8))
    ax_q, ax_xz, ax_phi, ax_tau = axes[:4]

    for i in range(q.shape[1]):
        ax_q.plot(t, q[:, i], label=f"$q_{{{i + 1}}}$")
    ax_q.set_ylabel("joint angle [rad]")
    ax_q.set_title("manipulator joint angles", fontsize=10)

    b0 = base[0]
    ax_xz.plot(t, base[:, 0] - b0[0], label="$x - x_0$")
    ax_xz.plot(t, base[:, 1] - b0[1], label="$z - z_0$")
    ax_xz.set_ylabel("translation [m]")
    ax_xz.set_title("UAV translations", fontsize=10)

    ax_phi.plot(t, base[:, 2], color="tab:purple", label=r"$\phi$")
    ax_phi.set_ylabel(r"$\phi$ [rad]")
    ax_phi.set_title("UAV rotation", fontsize=10)

    ax_tau.plot(t, np.asarray(sim.tau_reaction, dtype=float), color="tab:red",
                label=r"$\tau_m$")
    ax_tau.set_ylabel("torque [N m]")
    ax_tau.set_title("reaction torque on the UAV (about its CoG)", fontsize=10)

    if err is not None:
        ax_e = axes[4]
        ax_e.plot(t, err, color="black", label=r"$\|e\|$")
        if np.isfinite(err).any():
            ax_e.set_yscale("log")
        ax_e.set_ylabel("EE error [m]")
        ax_e.set_title("end-effector position error", fontsize=10)

    for ax in axes:
        ax.grid(True, which="major", alpha=0.4)
        if ax.get_yscale() == "linear":
            ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3), useOffset=False)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=8, ncol=4)
    axes[-1].set_xlabel("t [s]")
    if t.size > 1:
        axes[-1].set_xlim(t[0], t[-1])
    _draw_marks(axes, marks)
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, out)


# --------------------------------------------------------------------------------------------
# Several methods on one scenario
# --------------------------------------------------------------------------------------------


def plot_comparison(
    path: str | os.PathLike[str],
    runs: Mapping[str, SimulationResult],
    *,
    title: str,
) -> Path:
    """Overlay several methods' runs of the same scenario, one colour per method.

    Rows: EE error [m] (log; runs without a desired path are skipped), base x - x0 [m],
    base z - z0 [m], phi [rad], reaction torque [N m] on a symlog axis so that torques of
    very different magnitude (GJ vs. EGJ) stay readable.
    """
    if not runs:
        raise ParameterError("runs", runs, "at least one named SimulationResult")
    out = out_path(path)
    fig, axes = plt.subplots(5, 1, sharex=True, figsize=(9.0, 12.5),
                             gridspec_kw={"height_ratios": [1, 1, 1, 1, 1.6]})
    ax_e, ax_x, ax_z, ax_phi, ax_tau = axes
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    any_err = False
    taus = []
    t_lo, t_hi = np.inf, -np.inf
    for k, (name, sim) in enumerate(runs.items()):
        c = colors[k % len(colors)]
        t = np.asarray(sim.t, dtype=float)
        if t.size:
            t_lo, t_hi = min(t_lo, t[0]), max(t_hi, t[-1])
        base = np.asarray(sim.base, dtype=float)
        b0 = base[0]
        err = _ee_error(sim)
        if err is not None and np.isfinite(err).any():
            ax_e.plot(t, err, color=c, label=name)
            any_err = True
        ax_x.plot(t, base[:, 0] - b0[0], color=c, label=name)
        ax_z.plot(t, base[:, 1] - b0[1], color=c, label=name)
        ax_phi.plot(t, base[:, 2], color=c, label=name)
        tau = np.asarray(sim.tau_reaction, dtype=float)
        taus.append(tau)
        ax_tau.plot(t, tau, color=c, label=name)
    if any_err:
        ax_e.set_yscale("log")
    else:
        ax_e.text(0.5, 0.5, "no desired EE path", transform=ax_e.transAxes, ha="center",
                  va="center", color="0.4")
    _symlog_axis(ax_tau, taus)
    ax_e.set_ylabel("EE error [m]")
    ax_x.set_ylabel("$x - x_0$ [m]")
    ax_z.set_ylabel("$z - z_0$ [m]")
    ax_phi.set_ylabel(r"$\phi$ [rad]")
    ax_tau.set_ylabel("reaction torque [N m]")
    ax_e.set_title("end-effector position error", fontsize=10)
    ax_x.set_title("UAV horizontal translation", fontsize=10)
    ax_z.set_title("UAV vertical translation", fontsize=10)
    ax_phi.set_title("UAV rotation", fontsize=10)
    ax_tau.set_title("reaction torque on the UAV (symlog)", fontsize=10)
    for ax in (ax_x, ax_z, ax_phi):
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3), useOffset=False)
    for ax in axes:
        ax.grid(True, alpha=0.4)
    handles, labels = ax_x.get_legend_handles_labels()
    ax_e.legend(handles, labels, loc="best", fontsize=9, ncol=min(len(labels), 4))
    ax_tau.set_xlabel("t [s]")
    if np.isfinite(t_lo) and t_hi > t_lo:
        ax_tau.set_xlim(t_lo, t_hi)
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, out)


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
