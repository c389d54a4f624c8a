"""Payload of Sec. 7.1: contact spring (Eq. 36) and the load force on the end effector (Eq. 35)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from paper_paths import LOAD

from uamqp.errors import ParameterError
from uamqp.payload import Payload, PayloadParams
from uamqp.trajectories import LoadPickingTrajectory

G = 9.81
Z_GRASP = -0.31


@pytest.fixture
def payload() -> Payload:
    return Payload(PayloadParams(), G, Z_GRASP)


def test_params_defaults() -> None:
    p = PayloadParams()
    assert (p.mass_kg, p.spring_stiffness_N_per_m, p.grasp_time_s) == (0.2, 200.0, 1.6)
    assert p.spring_deflection_m(G) == pytest.approx(0.2 * 9.81 / 200.0, rel=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"mass_kg": -0.2}, "payload.mass_kg"),
        ({"mass_kg": 0.0}, "payload.mass_kg"),
        ({"mass_kg": math.nan}, "payload.mass_kg"),
        ({"spring_stiffness_N_per_m": -200.0}, "payload.spring_stiffness_N_per_m"),
        ({"spring_stiffness_N_per_m": math.inf}, "payload.spring_stiffness_N_per_m"),
        ({"grasp_time_s": 0.0}, "payload.grasp_time_s"),
        ({"grasp_time_s": True}, "payload.grasp_time_s"),
    ],
)
def test_params_bad_input(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        PayloadParams(**kwargs)
    assert info.value.field == field


def test_payload_bad_input() -> None:
    with pytest.raises(ParameterError) as info:
        Payload(PayloadParams(), math.nan, Z_GRASP)
    assert info.value.field == "payload.g"
    with pytest.raises(ParameterError) as info:
        Payload(PayloadParams(), G, math.inf)
    assert info.value.field == "payload.z_grasp_m"


def test_spring_height_and_contact_force(payload: Payload) -> None:
    m, k = 0.2, 200.0
    # Eq. 36: the load rests in equilibrium at the grasp height
    assert payload.z_spring_m == pytest.approx(Z_GRASP + m * G / k, abs=1e-16)
    assert payload.contact_force_z(Z_GRASP) == pytest.approx(m * G, rel=1e-12)
    assert payload.contact_force_z(payload.z_spring_m) == 0.0
    assert payload.contact_force_z(payload.z_spring_m + 0.01) == 0.0  # support cannot pull
    # linear with slope -k_S below the unloaded height
    dz = 0.003
    f0, f1 = payload.contact_force_z(Z_GRASP), payload.contact_force_z(Z_GRASP - dz)
    assert f1 - f0 == pytest.approx(k * dz, rel=1e-10)


def test_ee_force(payload: Payload) -> None:
    m = 0.2
    a = np.array([0.3, -0.7])
    assert not payload.attached(1.599) and payload.attached(1.6)
    np.testing.assert_array_equal(payload.ee_force(0.5, a, Z_GRASP - 0.1), [0.0, 0.0])
    # at rest at the grasp: weight balanced by the support, force continuous (zero)
    np.testing.assert_array_equal(payload.ee_force(1.6 - 1e-9, np.zeros(2), Z_GRASP), [0, 0])
    np.testing.assert_allclose(payload.ee_force(1.6, np.zeros(2), Z_GRASP), 0.0, atol=1e-13)
    # lifted clear of the support: weight pulls the EE down, inertia opposes the acceleration
    z_free = payload.z_spring_m + 0.01
    np.testing.assert_allclose(payload.ee_force(3.0, np.zeros(2), z_free), [0.0, -m * G])
    np.testing.assert_allclose(
        payload.ee_force(3.0, a, z_free), [-m * a[0], -m * G - m * a[1]], rtol=1e-15
    )
    # partially supported: Eq. 35 with the Eq. 36 contact term
    z = Z_GRASP + 0.004
    expected_z = -m * G - m * a[1] + 200.0 * (payload.z_spring_m - z)
    np.testing.assert_allclose(payload.ee_force(3.0, a, z), [-m * a[0], expected_z], rtol=1e-14)


def test_ee_force_along_load_picking_task() -> None:
    params = PayloadParams()
    start = np.array([0.2, -0.19])
    traj = LoadPickingTrajectory(start, **{**LOAD, "lift_m": params.spring_deflection_m(G)})
    z_grasp = float(traj.sample(params.grasp_time_s).p[1])
    payload = Payload(params, G, z_grasp)
    ts = np.linspace(0.0, 12.0, 120_001)
    P, _, A = traj.sample_many(ts)
    F = np.array([payload.ee_force(t, a, p[1]) for t, p, a in zip(ts, P, A, strict=True)])
    np.testing.assert_array_equal(F[ts < 1.6], 0.0)
    # continuous everywhere (the grasp happens at rest, the contact releases smoothly)
    assert np.abs(np.diff(F, axis=0)).max() < 1e-3
    # at 7 s the spring is just unloaded and the EE is not yet accelerating: pure weight
    k7 = 70_000
    np.testing.assert_allclose(F[k7], [0.0, -params.mass_kg * G], rtol=0, atol=1e-10)
    # after 7 s the load is carried: contact force zero, force = weight + inertia
    late = ts > 7.0
    np.testing.assert_allclose(
        F[late], -params.mass_kg * (A[late] + np.array([0.0, G])), rtol=0, atol=1e-12
    )
