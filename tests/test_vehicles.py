"""Vehicle models against their parameters and closed-form behaviour."""

import math

import numpy as np
import pytest

from encircle.geometry.frames import GRAVITY, euler_zyx, rot_zyx
from encircle.vehicles.asv import ASVKinematic, ASVLimits, ASVState, MedusaDynamic
from encircle.vehicles.params.iris import IRIS
from encircle.vehicles.quadrotor import (
    Quadrotor,
    QuadrotorState,
    attitude_setpoint,
)


def _run_medusa(force_port, force_stbd, seconds=60.0, dt=0.01):
    model = MedusaDynamic(ASVState(), physics_dt=dt)
    for _ in range(int(seconds / dt)):
        model.thrusters[0].command = force_port
        model.thrusters[1].command = force_stbd
        model.step(dt, (0.0, 0.0))
    return model


def test_medusa_top_surge_and_yaw_rate_match_the_derived_limits():
    forward = _run_medusa(36.0, 36.0)
    assert forward.state.u == pytest.approx(1.62, abs=0.01)  # 72 N = 27.5 u^2
    turning = _run_medusa(-36.0, 36.0)
    assert turning.state.r == pytest.approx(1.03, abs=0.01)  # 10.8 N m = 4.14 r + 6.23 r^2
    assert turning.state.r > 0  # starboard forward, port back: turn left (CCW, ENU)


def test_thruster_delay_and_lag():
    dt = 0.01
    model = MedusaDynamic(ASVState(), physics_dt=dt)
    forces = []
    for _ in range(100):
        model.thrusters[0].command = 10.0
        forces.append(model.thrusters[0].step(dt))
    delay_steps = round(0.345 / dt)
    assert max(forces[:delay_steps]) == 0.0  # nothing before the transport delay
    tau = 1 / 7.2115
    k = delay_steps + round(tau / dt)  # one time constant after the delay: 63 %
    assert forces[k - 1] == pytest.approx(10 * (1 - math.exp(-1)), rel=0.05)


def test_medusa_inner_loops_track_surge_and_yaw_rate():
    dt = 0.01
    model = MedusaDynamic(ASVState(), physics_dt=dt)
    for k in range(int(40 / dt)):
        if k % 10 == 0:
            model.set_reference(0.5, 0.1)
            model.inner_loop(0.1)
        model.step(dt, (0.0, 0.0))
    assert model.state.u == pytest.approx(0.5, abs=0.02)
    assert model.state.r == pytest.approx(0.1, abs=0.01)


def test_kinematic_model_integrates_an_exact_arc_and_adds_the_current():
    model = ASVKinematic(ASVState(), ASVLimits(surge_max_mps=2.0, yaw_rate_max_rps=1.0))
    model.set_reference(1.0, 0.1)
    for _ in range(200):
        model.step(math.pi / 10, (0.0, 0.0))  # 20 pi s at 0.1 rad/s: one full turn
    assert model.state.x == pytest.approx(0.0, abs=1e-9)
    assert model.state.y == pytest.approx(0.0, abs=1e-9)
    drift = ASVKinematic(ASVState())
    drift.set_reference(0.0, 0.0)
    drift.step(10.0, (0.2, -0.1))
    assert (drift.state.x, drift.state.y) == pytest.approx((2.0, -1.0))


def test_reference_limits_are_applied():
    model = ASVKinematic(ASVState())
    model.set_reference(5.0, -5.0)
    model.step(0.1, (0.0, 0.0))
    assert model.state.u == pytest.approx(0.7)
    assert model.state.r == pytest.approx(-1.03)


def test_rotation_convention_round_trip():
    rng = np.random.default_rng(3)
    for _ in range(50):
        phi, theta, psi = rng.uniform(-1.2, 1.2, 3)
        r = rot_zyx(phi, theta, psi)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
        np.testing.assert_allclose(euler_zyx(r), (phi, theta, psi), atol=1e-12)


def test_attitude_setpoint_delivers_the_desired_acceleration():
    params = IRIS
    for accel, yaw in (((1.0, -0.5, 0.3), 0.7), ((0.0, 0.0, 0.0), -2.0), ((2.0, 2.0, -1.0), 3.0)):
        thrust, roll, pitch, yaw_sp = attitude_setpoint(np.array(accel), yaw, params)
        produced = rot_zyx(roll, pitch, yaw_sp)[:, 2] * thrust / params.mass_kg
        produced[2] -= GRAVITY
        np.testing.assert_allclose(produced, accel, atol=1e-9)
        assert yaw_sp == pytest.approx(yaw)


def test_attitude_setpoint_limits_tilt_and_keeps_altitude_authority():
    params = IRIS
    thrust, roll, pitch, _ = attitude_setpoint(np.array([50.0, 0.0, 0.0]), 0.0, params)
    tilt = math.acos(math.cos(roll) * math.cos(pitch))
    assert tilt == pytest.approx(math.radians(params.tilt_max_deg))
    assert thrust * math.cos(tilt) == pytest.approx(params.mass_kg * GRAVITY)


def test_quadrotor_hovers_and_follows_its_setpoint_with_lag():
    quad = Quadrotor(QuadrotorState(position=np.array([0.0, 0.0, 30.0])))
    for _ in range(200):
        quad.set_reference(np.zeros(3), 0.0)
        quad.step(0.01)
    np.testing.assert_allclose(quad.state.position, (0, 0, 30), atol=1e-9)
    quad.set_reference(np.array([1.0, 0.0, 0.0]), 1.0)
    for _ in range(300):
        quad.step(0.01)
    np.testing.assert_allclose(quad.acceleration(), (1.0, 0.0, 0.0), atol=1e-3)
    assert quad.state.yaw == pytest.approx(1.0, abs=1e-3)
