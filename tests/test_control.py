"""Control building blocks: saturation, observers, projection bound, virtual-target step."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from encircle.control.asv_path_following import sigma
from encircle.control.gains import CurrentObserverGains, Diag3, DisturbanceObserverGains
from encircle.control.observers import CurrentObserver, DisturbanceObserver, projection
from encircle.control.virtual_target import advance


def test_sigma_is_norm_based_and_safe_at_zero():
    e = np.array([3.0, 4.0])
    np.testing.assert_allclose(sigma(e), math.tanh(5.0) * e / 5.0)
    np.testing.assert_array_equal(sigma(np.zeros(2)), np.zeros(2))
    assert np.linalg.norm(sigma(np.array([1e3, -1e3]))) == pytest.approx(1.0)


def test_current_observer_converges_on_a_moving_vehicle():
    obs = CurrentObserver(CurrentObserverGains(), (0.0, 0.0))
    current = np.array([0.2, -0.1])
    p = np.zeros(2)
    dt = 0.1
    for k in range(1000):
        psi = 0.01 * k
        body = (0.5, 0.05)
        ground = np.array(
            [math.cos(psi) * 0.5 - math.sin(psi) * 0.05, math.sin(psi) * 0.5 + math.cos(psi) * 0.05]
        )
        obs.update(p, psi, body, dt)
        p = p + dt * (ground + current)
    np.testing.assert_allclose(obs.current, current, atol=0.01 * 0.2)
    np.testing.assert_allclose(obs.position, p - dt * (ground + current), atol=0.05)


def test_projection_is_identity_inside_and_satisfies_eq33():
    gains = DisturbanceObserverGains()
    rng = np.random.default_rng(0)
    for _ in range(200):
        z = rng.normal(size=3) * 5
        inside = rng.normal(size=3)
        inside *= 0.99 * gains.d_max_mps2 / np.linalg.norm(inside)
        np.testing.assert_array_equal(projection(z, inside, gains), z)
        d_hat = rng.normal(size=3) * 6
        d_true = rng.normal(size=3)
        d_true *= rng.uniform(0, gains.d_max_mps2) / np.linalg.norm(d_true)
        d_tilde = d_true - d_hat
        assert d_tilde @ projection(z, d_hat, gains) >= d_tilde @ z - 1e-9  # eq. 33


finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


@given(
    zs=st.lists(st.tuples(finite, finite, finite), min_size=1, max_size=60),
    dt=st.floats(min_value=1e-4, max_value=1.0),
    kd=st.tuples(*(st.floats(min_value=0.0, max_value=50.0),) * 3),
    d_max=st.floats(min_value=0.1, max_value=20.0),
    beta=st.floats(min_value=0.01, max_value=20.0),
)
@settings(max_examples=300, deadline=None)
def test_projection_observer_stays_within_bound_under_adversarial_input(zs, dt, kd, d_max, beta):
    gains = DisturbanceObserverGains(
        kd=Diag3(x=kd[0], y=kd[1], z=kd[2]), d_max_mps2=d_max, beta=beta
    )
    obs = DisturbanceObserver(gains)
    for z in zs:
        estimate = obs.update(np.array(z), dt)
        assert np.all(np.isfinite(estimate))
        assert np.linalg.norm(estimate) <= d_max + beta + 1e-9  # eq. 34 at every step


def test_projection_observer_ignores_non_finite_input():
    obs = DisturbanceObserver(DisturbanceObserverGains())
    obs.update(np.array([1.0, 0.0, 0.0]), 0.1)
    before = obs.estimate.copy()
    obs.update(np.array([np.nan, 0.0, 0.0]), 0.1)
    np.testing.assert_array_equal(obs.estimate, before)


def test_virtual_target_step_is_stable_and_unbiased_for_a_stiff_coupling():
    # gamma'' = -S (gamma - x(t)) - k (gamma' - w) with x(t) = w t: the target must lock on
    # to the moving point with no lag, even at dt * sqrt(S) = 6.
    stiffness, k, w, dt = 3600.0, 0.5, 0.01, 0.1
    gamma, rate = 0.3, 0.0
    for n in range(400):
        t = n * dt
        f = -stiffness * (gamma - w * t) - k * (rate - w)
        gamma, rate = advance(gamma, rate, f, stiffness, k, dt, vehicle_rate=w)
        assert abs(gamma) < 10  # never blows up
    assert gamma == pytest.approx(w * 400 * dt, abs=1e-6)
    assert rate == pytest.approx(w, abs=1e-6)
