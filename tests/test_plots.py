"""Report figures render to non-trivial PNG files from a small synthetic 3-D record, and
draw what they claim: the strobe of a planar-base robot in its x-z plane from the 3-D
record (UAV CoG, EE, paths, spring), the others in side and top views; the time series and
comparison panels carry the record's series."""

import dataclasses

import matplotlib.colors
import numpy as np
import pinocchio as pin
import pytest

import uamqp.reports.plots as plots
from uamqp.errors import ParameterError
from uamqp.reports.plots import plot_comparison, plot_step_times, plot_strobe, plot_time_series
from uamqp.robot import RobotState, paper_robot
from uamqp.robot.table1 import UamParams
from uamqp.simulation import SimulationResult

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
XZ = [0, 2]


def synthetic_run(robot, n_samples: int = 200, duration_s: float = 5.0,
                  torque_scale: float = 1.0) -> SimulationResult:
    """A smooth arm motion with a small base drift and pitch; EE and B from the real
    kinematics (RobotState), so the strobe's snapshots must land on the recorded points."""
    t = np.linspace(0.0, duration_s, n_samples)
    s = t / duration_s
    n = robot.n
    theta = np.column_stack([0.6 * np.sin(np.pi * s + k) * (1 + 0.2 * k) for k in range(n)])
    dtheta = np.gradient(theta, t, axis=0)
    x, z, phi = 0.02 * s**2, 1.0 - 0.01 * np.sin(np.pi * s), 0.03 * np.sin(2 * np.pi * s)
    if robot.base == "planar":
        q_base = np.column_stack([x, z, phi])
    else:  # the same motion as a free flyer: phi about -y
        quats = [pin.Quaternion(pin.exp3(np.array([0.0, -p, 0.0]))).coeffs() for p in phi]
        q_base = np.column_stack([x, np.zeros(n_samples), z, np.array(quats)])
    st = RobotState(robot)
    ee, r_B, quat, rpy = (np.empty((n_samples, 3)), np.empty((n_samples, 3)),
                          np.empty((n_samples, 4)), np.empty((n_samples, 3)))
    for k in range(n_samples):
        st.update(robot.configuration(theta[k], q_base[k]))
        ee[k], r_B[k] = st.ee, st.r_B
        quat[k] = pin.Quaternion(st.R_B).coeffs()
        rpy[k] = pin.rpy.matrixToRpy(st.R_B)
    ee_des = ee + 1e-5 * np.column_stack([np.sin(7 * t), np.zeros(n_samples), np.cos(5 * t)])
    tau = np.zeros((n_samples, 3))
    tau[:, 1] = torque_scale * 0.5 * np.sin(2 * np.pi * s)
    U = np.zeros((n_samples, 4))
    U[:, 0] = robot.total_mass_kg * robot.gravity_mps2
    z3 = np.zeros((n_samples, 3))
    return SimulationResult(
        t=t, theta=theta, dtheta_replay=dtheta, q_base=q_base,
        v_base=np.zeros((n_samples, robot.nb)), r_B=r_B, quat=quat, rpy=rpy,
        v_B=np.gradient(r_B, t, axis=0), w_B=z3.copy(), ee=ee, ee_des=ee_des, U=U, tau=tau,
        reaction_force=z3.copy(), contact_force=np.zeros(n_samples),
        pid_integral=np.zeros((n_samples, 4)), mode="pid", dt_s=float(t[1] - t[0]))


@pytest.fixture(scope="module")
def robot():
    return paper_robot(UamParams.table1(3), "planar")


@pytest.fixture(scope="module")
def sim(robot):
    return synthetic_run(robot)


@pytest.fixture
def figures(monkeypatch):
    """Every figure the plot functions save, in order (inspected after they are closed)."""
    saved = []
    save = plots.save_figure

    def keep(fig, path):
        saved.append(fig)
        return save(fig, path)

    monkeypatch.setattr(plots, "save_figure", keep)
    return saved


def assert_png(path, min_bytes: int = 5_000):
    assert path.exists()
    assert path.stat().st_size > min_bytes
    assert path.read_bytes()[:8] == PNG_SIGNATURE


def _lines(ax, **props):
    """The Line2D artists of ``ax`` whose properties match ``props``."""
    out = []
    for ln in ax.get_lines():
        if all((ln.get_marker() if k == "marker" else ln.get_label() if k == "label"
                else ln.get_linewidth() if k == "linewidth" else None) == v
               for k, v in props.items()):
            out.append(ln)
    return out


def _has_vline(ax, x: float) -> bool:
    """Whether ``ax`` has a vertical line at x (axvline: two points at x)."""
    return any(np.shape(ln.get_xdata()) == (2,) and np.allclose(ln.get_xdata(), [x, x])
               for ln in ax.get_lines())


def _frames(sim, a, b, frames):
    return plots._frame_indices(sim.t, a, b, frames)


def test_strobe_two_panels(tmp_path, robot, sim, figures):
    out = plot_strobe(tmp_path / "sub" / "strobe.png", robot, sim, title="synthetic strobe")
    assert out == tmp_path / "sub" / "strobe.png"
    assert_png(out)
    fig = figures[-1]
    axes = fig.axes
    assert len(axes) == 2
    assert fig._suptitle.get_text() == "synthetic strobe"
    tm = 0.5 * (sim.t[0] + sim.t[-1])
    for ax, (a, b) in zip(axes, [(sim.t[0], tm), (tm, sim.t[-1])]):
        idx = _frames(sim, a, b, 10)
        assert ax.get_title() == f"t = {a:.2f} \u2013 {b:.2f} s"
        # the UAV CoG markers (large o) and EE crosses (x): the record's B and EE in x-z
        cogs = np.array([ln.get_xydata()[0] for ln in _lines(ax, marker="o")
                         if ln.get_markersize() == 13])
        ees = np.array([ln.get_xydata()[0] for ln in _lines(ax, marker="x")])
        assert len(cogs) == len(ees) == len(idx) >= 5
        np.testing.assert_allclose(cogs, sim.r_B[idx][:, XZ], atol=1e-12)
        np.testing.assert_allclose(ees, sim.ee[idx][:, XZ], atol=1e-12)
        win = (sim.t >= a) & (sim.t <= b)
        (path,) = _lines(ax, label="simulated EE path")
        np.testing.assert_allclose(path.get_xydata(), sim.ee[win][:, XZ], atol=0)
        (des,) = _lines(ax, label="desired EE path")
        np.testing.assert_allclose(des.get_xydata(), sim.ee_des[win][:, XZ], atol=0)
        assert ax.get_xlabel() == "x [m]"
    assert axes[0].get_ylabel() == "z [m]"
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert {"desired EE path", "simulated EE path", "links", "joints", "end-effector",
            "UAV CoG"} <= set(labels)


def test_strobe_three_panels_with_spring(tmp_path, robot, sim, figures):
    out = plot_strobe(tmp_path / "strobe3.png", robot, sim, title="load", frames=6,
                      spring_z_m=0.7, splits=[0.0, 1.6, 3.0, 5.0])
    assert_png(out)
    axes = figures[-1].axes
    assert len(axes) == 3
    for ax, (a, b) in zip(axes, [(0.0, 1.6), (1.6, 3.0), (3.0, 5.0)]):
        assert len(_lines(ax, marker="x")) == len(_frames(sim, a, b, 6)) <= 6
        (spring,) = _lines(ax, label=r"undeformed spring $z_S$")
        np.testing.assert_allclose(spring.get_ydata(), [0.7, 0.7])
        assert ax.get_ylim()[0] <= 0.7 <= ax.get_ylim()[1]


def test_strobe_rejects_bad_input(tmp_path, robot, sim):
    with pytest.raises(ParameterError):
        plot_strobe(tmp_path / "bad.png", robot, sim, title="x", splits=[0.0, 3.0, 2.0])
    with pytest.raises(ParameterError):
        plot_strobe(tmp_path / "bad.png", robot, sim, title="x", frames=0)
    with pytest.raises(ParameterError, match="sim.theta"):  # a record of another robot
        plot_strobe(tmp_path / "bad.png", paper_robot(UamParams.table1(2), "planar"), sim,
                    title="x")
    assert not (tmp_path / "bad.png").exists()


def test_strobe_of_a_free_flyer_has_side_and_top_views(tmp_path, figures):
    ff = paper_robot(UamParams.table1(3), "free_flyer")
    rec = synthetic_run(ff)
    out = plot_strobe(tmp_path / "ff.png", ff, rec, title="free flyer", frames=5)
    assert_png(out)
    fig = figures[-1]
    axes = [ax for ax in fig.axes if ax.get_title()]
    assert [ax.get_title() for ax in axes] == ["side (x-z)", "top (x-y)"]
    # time has a colour bar, in s, spanning the run; one legend for both views
    (cbar,) = [ax for ax in fig.axes if ax not in axes]
    assert cbar.get_ylabel() == "t [s]"
    assert cbar.get_ylim() == pytest.approx((rec.t[0], rec.t[-1]))
    (legend,) = fig.legends
    assert {"simulated EE", "desired EE", "UAV body (B, body x axis)",
            "arm: joints and links"} == {t.get_text() for t in legend.get_texts()}
    for ax, (i, j) in zip(axes, [(0, 2), (0, 1)]):
        (ee,) = _lines(ax, label="simulated EE")
        np.testing.assert_allclose(ee.get_xydata(), rec.ee[:, [i, j]], atol=0)
        # the arm chains end on the recorded EE at the snapshot instants
        chains = [ln for ln in _lines(ax, marker="o")]
        assert len(chains) == 5
        idx = np.unique(np.linspace(0, len(rec.t) - 1, 5).round().astype(int))
        tips = np.array([ln.get_xydata()[-1] for ln in chains])
        np.testing.assert_allclose(tips, rec.ee[idx][:, [i, j]], atol=1e-12)
        # each snapshot has the colour of its instant on the colour bar
        viridis = matplotlib.colormaps["viridis"]
        for ln, k in zip(chains, idx):
            frac = (rec.t[k] - rec.t[0]) / (rec.t[-1] - rec.t[0])
            np.testing.assert_allclose(matplotlib.colors.to_rgba(ln.get_color()),
                                       viridis(frac), atol=1e-12)


def test_time_series(tmp_path, sim, figures):
    out = plot_time_series(tmp_path / "ts.png", sim, title="synthetic series", marks=[1.6])
    assert_png(out)
    fig = figures[-1]
    assert len(fig.axes) == 7  # 3 x 2 panels and the body-torque twin axis
    arm = fig.axes[0]
    theta_lines = [ln for ln in arm.get_lines() if ln.get_label().startswith("q")]
    assert len(theta_lines) == sim.theta.shape[1]
    for k, ln in enumerate(theta_lines):
        np.testing.assert_allclose(ln.get_ydata(), sim.theta[:, k], atol=0)
    tau_ax = next(ax for ax in fig.axes if ax.get_ylabel().startswith("reaction torque"))
    (ty,) = _lines(tau_ax, label="tau_y")
    np.testing.assert_allclose(ty.get_ydata(), sim.tau[:, 1], atol=0)
    assert tau_ax.get_yscale() == "symlog"
    err_ax = next(ax for ax in fig.axes if ax.get_ylabel() == "EE error [m]")
    assert err_ax.get_yscale() == "log"
    (err,) = _lines(err_ax, label="|EE - desired EE|")
    np.testing.assert_allclose(err.get_ydata(), sim.ee_error, rtol=1e-12)
    for ax in fig.axes[:6]:  # the mark on every panel, named in its legend
        assert _has_vline(ax, 1.6)
        assert "t = 1.60 s" in [t.get_text() for t in ax.get_legend().get_texts()]
    # a legend on every panel, above the axes (never on the curves)
    for ax in fig.axes[:6]:
        leg = ax.get_legend()
        assert leg is not None, ax.get_ylabel()
        assert leg.get_window_extent().y0 >= ax.get_window_extent().y1 - 1.0
    # U1..U4: each in the one legend of the inputs panel, each with its own colour
    u_ax = next(ax for ax in fig.axes if ax.get_ylabel().startswith("thrust U1"))
    labels = [t.get_text() for t in u_ax.get_legend().get_texts()]
    assert [lab.split()[0] for lab in labels] == ["U1", "U2", "U3", "U4", "t"]
    twin = next(ax for ax in fig.axes if ax.get_ylabel().startswith("U2..U4"))
    u_lines = u_ax.get_lines()[:1] + twin.get_lines()[:3]
    assert len({matplotlib.colors.to_hex(ln.get_color()) for ln in u_lines}) == 4
    for k, ln in enumerate(u_lines):
        np.testing.assert_allclose(ln.get_ydata(), sim.U[:, k], atol=0)


def _tick_labels_overlap(fig, ax) -> list[tuple[str, str]]:
    """Pairs of visible y tick labels of ``ax`` whose drawn boxes overlap."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)  # the saved figure is closed: draw it on a new canvas
    canvas.draw()
    r = canvas.get_renderer()
    boxes = [(t.get_text(), t.get_window_extent(r)) for t in ax.get_yticklabels()
             if t.get_visible() and t.get_text()]
    return [(a, b) for i, (a, ba) in enumerate(boxes) for b, bb in boxes[i + 1:]
            if ba.overlaps(bb)]


@pytest.mark.parametrize("peaks", [(4e-5, 1e-5, 1.2e-7), (1.7e-4, 0.0, 0.0),
                                   (0.5, 3e-3, 1e-14)])
def test_reaction_torque_axis_labels_do_not_overprint(tmp_path, sim, figures, peaks):
    """The 7-DOF arm's torques (tau_z 300 x below tau_y) put the old symlog labels 10^-8, 0,
    -10^-8 on top of one another; the linear band now comes from the data."""
    s = np.sin(np.linspace(0, 6 * np.pi, sim.t.size))
    tau = np.column_stack([p * s for p in peaks])
    run = dataclasses.replace(sim, tau=tau)
    plot_time_series(tmp_path / "tau.png", run, title="torques")
    fig = figures[-1]
    tau_ax = next(ax for ax in fig.axes if ax.get_ylabel().startswith("reaction torque"))
    linthresh = tau_ax.yaxis.get_transform().linthresh
    assert linthresh == plots.symlog_linthresh(list(tau.T) + [run.tau_norm])[0]
    top = max(np.max(np.abs(tau)), np.max(run.tau_norm))
    assert tau_ax.get_ylim()[1] >= top  # nothing clipped
    assert linthresh >= top * 10.0 ** -(plots.SYMLOG_DECADES + 1)  # at most ~4 decades shown
    assert _tick_labels_overlap(fig, tau_ax) == []


def test_symlog_linthresh_from_the_data():
    f = plots.symlog_linthresh
    # one decade under the smallest peak, limit the decade over the largest
    assert f([np.array([4e-5, -3e-5]), np.array([1.2e-7])]) == (pytest.approx(1e-8), -4)
    # a series of rounding noise does not stretch the axis over 14 decades
    assert f([np.array([0.5]), np.array([1e-14])]) == (pytest.approx(1e-4), 0)
    # zeros are not peaks; nothing at all gives a plain axis
    assert f([np.array([1.7e-4]), np.zeros(3)]) == (pytest.approx(1e-5), -3)
    assert f([np.zeros(3), np.array([np.nan])]) == (1.0, 0)


def test_comparison(tmp_path, robot, sim, figures):
    egj = synthetic_run(robot, torque_scale=1e-4)
    out = plot_comparison(tmp_path / "cmp.png", {"gj": sim, "egj": egj}, title="comparison")
    assert_png(out)
    fig = figures[-1]
    axes = fig.axes
    assert len(axes) == 6
    for ax in axes:
        assert [ln.get_label() for ln in ax.get_lines()] == ["gj", "egj"]
    assert axes[0].get_yscale() == "log" and axes[-1].get_yscale() == "log"
    tau_gj, tau_egj = (ln.get_ydata() for ln in axes[-1].get_lines())
    np.testing.assert_allclose(np.nanmax(tau_gj), sim.tau_norm.max())
    assert np.nanmax(tau_egj) == pytest.approx(1e-4 * np.nanmax(tau_gj))
    dx = axes[1].get_lines()[0].get_ydata()
    np.testing.assert_allclose(dx, sim.r_B[:, 0] - sim.r_B[0, 0], atol=0)
    # one legend for all panels, outside (above) them; no coincidence note: tau differs
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["gj", "egj"]
    assert legend.get_window_extent().y0 >= axes[0].get_window_extent().y1
    assert not [t for t in fig.texts if "=" in t.get_text()]


def _style(ln):
    return (matplotlib.colors.to_hex(ln.get_color()), str(ln.get_linestyle()),
            ln.get_marker())


def test_comparison_of_coinciding_methods_shows_each(tmp_path, robot, sim, figures):
    """egj, qp-daqp and qp-proxqp draw one curve: each keeps its own colour, line style and
    marker (markers at shifted samples), and the figure says that they agree and to what."""
    egj = synthetic_run(robot, torque_scale=1e-4)
    daqp = dataclasses.replace(egj, tau=egj.tau * (1 + 3e-10))
    prox = dataclasses.replace(egj, tau=egj.tau * (1 - 4e-8))
    sims = {"gj": sim, "egj": egj, "qp-daqp": daqp, "qp-proxqp": prox}
    plot_comparison(tmp_path / "same.png", sims, title="same")
    fig = figures[-1]
    for ax in fig.axes:
        lines = ax.get_lines()
        assert len({_style(ln) for ln in lines}) == len(sims)
        assert len({str(ln.get_markevery()) for ln in lines}) == len(sims)
    notes = [t.get_text() for t in fig.texts]
    assert ("egj = qp-daqp = qp-proxqp to 1e-7 of their scale (curves drawn over each other)"
            in notes)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == list(sims)


def test_coinciding_groups_from_the_data():
    from uamqp.reports.figure_io import coincidence_note, coinciding_groups

    a = np.linspace(1.0, 2.0, 50)
    groups = coinciding_groups({"a": [a, a], "b": [a * (1 + 2e-9), a], "c": [a * 1.1, a],
                                "d": [a[:-1], a[:-1]]})
    assert [m for m, _ in groups] == [["a", "b"]]
    assert groups[0][1] == pytest.approx(2e-9, rel=1e-6)
    assert coincidence_note(groups) == "a = b to 1e-8 of their scale (curves drawn over each other)"
    assert coincidence_note(coinciding_groups({"x": [a], "y": [a.copy()]})) == \
        "x = y exactly (curves drawn over each other)"
    assert coinciding_groups({"x": [a], "y": [2 * a]}) == []


def test_step_times(tmp_path, figures):
    rng = np.random.default_rng(0)
    samples = {"gj": rng.lognormal(np.log(30.0), 0.3, 2000),
               "qp-osqp": rng.lognormal(np.log(400.0), 0.5, 2000),
               "empty": np.array([])}
    out = plot_step_times(tmp_path / "steps.png", samples, title="step times", budget_us=1000)
    assert_png(out)
    (ax,) = figures[-1].axes
    assert [t.get_text() for t in ax.get_yticklabels()] == ["gj", "qp-osqp", "empty"]
    assert ax.get_xscale() == "log"
    texts = [t.get_text() for t in ax.texts]
    assert any(f"median {np.median(samples['gj']):.3g}" in t for t in texts)
    assert _has_vline(ax, 1000.0)
    with pytest.raises(ParameterError):
        plot_step_times(tmp_path / "none.png", {"a": np.array([np.nan, -1.0])}, title="x")


def test_nan_ee_des(tmp_path, robot, sim, figures):
    free = dataclasses.replace(sim, ee_des=np.full_like(sim.ee_des, np.nan))
    partial_des = sim.ee_des.copy()
    partial_des[:50] = np.nan
    partial = dataclasses.replace(sim, ee_des=partial_des)
    for name, run in (("free", free), ("partial", partial)):
        assert_png(plot_strobe(tmp_path / f"strobe_{name}.png", robot, run, title=name))
        has_des = [bool(_lines(ax, label="desired EE path")) for ax in figures[-1].axes]
        assert has_des == ([False, False] if name == "free" else [True, True])
        assert_png(plot_time_series(tmp_path / f"ts_{name}.png", run, title=name))
    assert_png(plot_comparison(tmp_path / "cmp_nan.png", {"free": free, "partial": partial},
                               title="nan"))


def test_sweep_line_plot_shows_coinciding_methods(tmp_path, monkeypatch):
    """A sweep where egj and qp-proxqp give the same figure at every grid point: both lines
    drawn in their own style, the legend outside the axes, the title says they agree."""
    from types import SimpleNamespace as NS

    import uamqp.sweeps.plots as sweep_plots

    saved = []
    save = sweep_plots.save_figure
    monkeypatch.setattr(sweep_plots, "save_figure", lambda f, p: (saved.append(f), save(f, p))[1])
    scales = [0.9, 1.0, 1.1]
    axes = [NS(key="method.name", values=["egj", "qp-proxqp", "gj"]),
            NS(key="validation.model.arm_mass_scale", values=scales)]
    cases = [NS(values={"method.name": m, "validation.model.arm_mass_scale": s})
             for m in ("egj", "qp-proxqp", "gj") for s in scales]
    summaries = [{"max_ee_error_m": (3.0 if c.values["method.name"] == "gj" else 1.0)
                  * 1e-4 * c.values["validation.model.arm_mass_scale"]} for c in cases]
    spec = NS(name="sw", samples=0, plot=NS(x=None, log_y=True, figures=("max_ee_error_m",)))
    sr = NS(sweep=NS(spec=spec, cases=cases, grid_axes=axes, random_axes=()),
            summaries=summaries)
    paths = sweep_plots.write_sweep_plots(sr, tmp_path)
    assert list(paths) == ["max_ee_error_m_vs_validation_model_arm_mass_scale"]
    assert_png(paths["max_ee_error_m_vs_validation_model_arm_mass_scale"], min_bytes=2_000)
    (ax,) = saved[-1].axes
    lines = ax.get_lines()
    assert [ln.get_label() for ln in lines] == ["egj", "qp-proxqp", "gj"]
    assert len({_style(ln) for ln in lines}) == 3
    np.testing.assert_allclose(lines[0].get_ydata(), lines[1].get_ydata(), rtol=0)
    note = ax.get_title().splitlines()[1]
    assert note == "egj = qp-proxqp exactly (curves drawn over each other)"
    legend = ax.get_legend()
    assert legend.get_window_extent().x0 >= ax.get_window_extent().x1  # outside, right
