"""Parameter sets, the rigid-body model and its hover linearisation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from models.quadrotor import (
    CF2X,
    GRAVITY,
    RECON,
    RPM_PER_RAD_S,
    VEHICLES,
    VehicleState,
    euler_to_quat,
    f,
    hover_input,
    hover_state,
    linearize_hover,
    quat_to_euler,
    state_to_vector,
)


@pytest.mark.parametrize("params", list(VEHICLES.values()), ids=list(VEHICLES))
def test_hover_is_an_equilibrium(params):
    xdot = f(hover_state((3.0, -2.0, 100.0)), hover_input(params), params)
    np.testing.assert_allclose(xdot, 0.0, atol=1e-12)


@pytest.mark.parametrize("params", list(VEHICLES.values()), ids=list(VEHICLES))
@pytest.mark.parametrize("yaw", [0.0, 0.7])
def test_linearisation_matches_finite_differences(params, yaw):
    x0 = hover_state((0.0, 0.0, 10.0), yaw)
    u0 = hover_input(params)
    A, B = linearize_hover(params, yaw)
    assert A.shape == (12, 12) and B.shape == (12, 4)
    eps_x, eps_u = 1e-6, 1e-3 * params.hover_rotor_speed
    A_fd = np.column_stack(
        [
            (f(x0 + eps_x * e, u0, params) - f(x0 - eps_x * e, u0, params)) / (2 * eps_x)
            for e in np.eye(12)
        ]
    )
    B_fd = np.column_stack(
        [
            (f(x0, u0 + eps_u * e, params) - f(x0, u0 - eps_u * e, params)) / (2 * eps_u)
            for e in np.eye(4)
        ]
    )
    np.testing.assert_allclose(A, A_fd, atol=1e-6 * max(1.0, np.abs(A).max()))
    np.testing.assert_allclose(B, B_fd, rtol=1e-5, atol=1e-9 * np.abs(B).max())


def test_derived_values():
    for p in VEHICLES.values():
        assert 4 * p.kf * p.hover_rotor_speed**2 == pytest.approx(p.mass * GRAVITY)
        assert p.max_thrust == pytest.approx(p.thrust_to_weight * p.weight)
        assert 4 * p.kf * p.max_rotor_speed**2 == pytest.approx(p.max_thrust)
        np.testing.assert_allclose(p.mixer @ p.mixer_inverse, np.eye(4), atol=1e-9)
        # Equal rotor speeds: pure thrust, no torque.
        wrench = p.mixer @ np.full(4, 100.0**2)
        np.testing.assert_allclose(wrench[1:], 0.0, atol=1e-12)
    assert 2.0 <= RECON.mass <= 5.0 and RECON.thrust_to_weight == pytest.approx(2.0)
    assert 10.0 <= RECON.max_speed <= 15.0


def test_cf2x_public_figures():
    assert CF2X.mass == 0.027 and CF2X.arm == 0.0397
    assert (CF2X.ixx, CF2X.iyy, CF2X.izz) == (1.4e-5, 1.4e-5, 2.17e-5)
    # kf, km published per rpm^2; stored per (rad/s)^2.
    assert CF2X.kf / RPM_PER_RAD_S**2 == pytest.approx(3.16e-10)
    assert CF2X.km / RPM_PER_RAD_S**2 == pytest.approx(7.94e-12)
    hover_rpm = CF2X.hover_rotor_speed * RPM_PER_RAD_S
    assert hover_rpm == pytest.approx(math.sqrt(0.027 * GRAVITY / (4 * 3.16e-10)), rel=1e-9)


def test_params_are_frozen_and_validated():
    with pytest.raises(dataclasses.FrozenInstanceError):
        RECON.mass = 3.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="mass"):
        dataclasses.replace(RECON, mass=-1.0)


def test_roll_pitch_signs_and_euler_roundtrip():
    p = RECON
    # Pitching nose-down (positive pitch about body y = left) accelerates towards +x.
    x = hover_state()
    x[7] = 0.1
    assert f(x, hover_input(p), p)[3] > 0
    x = hover_state()
    x[6] = 0.1
    assert f(x, hover_input(p), p)[4] < 0
    angles = (0.2, -0.3, 1.1)
    np.testing.assert_allclose(quat_to_euler(euler_to_quat(*angles)), angles, atol=1e-12)
    state = VehicleState((1.0, 2.0, 3.0), (0.0, 0.0, 0.0), euler_to_quat(*angles), (0, 0, 0.5))
    vec = state_to_vector(state)
    np.testing.assert_allclose(vec[6:9], angles, atol=1e-12)
