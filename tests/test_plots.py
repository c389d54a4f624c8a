"""Report figures render to non-trivial PNG files from a small synthetic run."""

import dataclasses

import numpy as np
import pytest

from uamqp.errors import ParameterError
from uamqp.model import UamConfiguration, UamParams, build_uam_model
from uamqp.reports import plot_comparison, plot_step_times, plot_strobe, plot_time_series
from uamqp.simulation import SimulationResult

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def synthetic_run(params: UamParams, n_samples: int = 200, duration_s: float = 5.0,
                  torque_scale: float = 1.0) -> SimulationResult:
    """A smooth 3-joint arm motion with a small base drift; EE from the real kinematics."""
    t = np.linspace(0.0, duration_s, n_samples)
    s = t / duration_s
    n = params.n_joints
    q = np.column_stack([0.6 * np.sin(np.pi * s + k) * (1 + 0.2 * k) for k in range(n)])
    dq = np.gradient(q, t, axis=0)
    base = np.column_stack([0.02 * s**2, 1.0 - 0.01 * np.sin(np.pi * s),
                            0.03 * np.sin(2 * np.pi * s)])
    cfg = UamConfiguration(build_uam_model(params))
    ee = np.empty((n_samples, 2))
    for k in range(n_samples):
        cfg.update(np.concatenate([base[k], q[k]]))
        ee[k] = cfg.ee
    ee_des = ee + 1e-5 * np.column_stack([np.sin(7 * t), np.cos(5 * t)])
    tau = torque_scale * 0.5 * np.sin(2 * np.pi * s)
    zeros = np.zeros(n_samples)
    return SimulationResult(
        t=t, q=q, dq=dq, base=base, base_rate=np.gradient(base, t, axis=0), ee=ee,
        ee_des=ee_des, U1=np.full(n_samples, params.total_mass_kg * params.gravity_mps2),
        U2=zeros.copy(), tau_reaction=tau, reaction_force=np.zeros((n_samples, 2)),
        contact_force=zeros.copy(), mode="pid", dt_s=float(t[1] - t[0]))


@pytest.fixture(scope="module")
def params():
    return UamParams.table1(3)


@pytest.fixture(scope="module")
def sim(params):
    return synthetic_run(params)


def assert_png(path, min_bytes: int = 5_000):
    assert path.exists()
    assert path.stat().st_size > min_bytes
    assert path.read_bytes()[:8] == PNG_SIGNATURE


def test_strobe_two_panels(tmp_path, params, sim):
    out = plot_strobe(tmp_path / "sub" / "strobe.png", params, sim, title="synthetic strobe")
    assert out == tmp_path / "sub" / "strobe.png"
    assert_png(out)


def test_strobe_three_panels_with_spring(tmp_path, params, sim):
    out = plot_strobe(tmp_path / "strobe3.png", params, sim, title="load", frames=6,
                      spring_z_m=0.7, splits=[0.0, 1.6, 3.0, 5.0])
    assert_png(out)


def test_strobe_rejects_bad_splits(tmp_path, params, sim):
    with pytest.raises(ParameterError):
        plot_strobe(tmp_path / "bad.png", params, sim, title="x", splits=[0.0, 3.0, 2.0])
    with pytest.raises(ParameterError):
        plot_strobe(tmp_path / "bad.png", params, sim, title="x", frames=0)


def test_time_series(tmp_path, sim):
    out = plot_time_series(tmp_path / "ts.png", sim, title="synthetic series", marks=[1.6])
    assert_png(out)


def test_comparison(tmp_path, params, sim):
    egj = synthetic_run(params, torque_scale=1e-4)
    out = plot_comparison(tmp_path / "cmp.png", {"gj": sim, "egj": egj}, title="comparison")
    assert_png(out)


def test_step_times(tmp_path):
    rng = np.random.default_rng(0)
    samples = {"gj": rng.lognormal(np.log(30.0), 0.3, 2000),
               "qp-osqp": rng.lognormal(np.log(400.0), 0.5, 2000),
               "empty": np.array([])}
    out = plot_step_times(tmp_path / "steps.png", samples, title="step times")
    assert_png(out)


def test_nan_ee_des(tmp_path, params, sim):
    free = dataclasses.replace(sim, ee_des=np.full_like(sim.ee_des, np.nan))
    partial_des = sim.ee_des.copy()
    partial_des[:50] = np.nan
    partial = dataclasses.replace(sim, ee_des=partial_des)
    for name, run in (("free", free), ("partial", partial)):
        assert_png(plot_strobe(tmp_path / f"strobe_{name}.png", params, run, title=name))
        assert_png(plot_time_series(tmp_path / f"ts_{name}.png", run, title=name))
    assert_png(plot_comparison(tmp_path / "cmp_nan.png", {"free": free, "partial": partial},
                               title="nan"))
