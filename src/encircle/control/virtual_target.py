"""Integration of the virtual target ``gamma'' = f`` (eqs. 22, 38), stable at any control step.

The coupling term of both laws (``(e_p - eps)^T R p_d'`` for the ASV, ``e_p^T p_d' + ...`` for the
quadrotor) pulls ``gamma`` towards the vehicle with a stiffness ``S`` of about ``|p_d'|^2``: with
a 60 m lawn-mower leg spanning one unit of gamma that is a natural frequency of 60 rad/s, which an
explicit step at 10-50 Hz cannot follow. The state ``(gamma, gamma')`` is therefore advanced with
a linearly implicit Euler step. Over the step the coupling is predicted to change by
``-S (d_gamma - dt * w_vehicle)``, where ``w_vehicle`` is the rate at which the vehicle itself
moves along the path (its ground velocity projected on ``p_d'``, in gamma per second): the pull
relaxes as the target moves and grows as the vehicle moves away. Treating the vehicle as static
instead would leave the target one step behind for good (a bias of ``dt`` times the speed).
The step reduces to the law itself as ``dt -> 0`` and is unconditionally stable in ``S``.
"""

from __future__ import annotations


def advance(
    gamma: float,
    gamma_dot: float,
    gamma_ddot: float,
    stiffness: float,
    k_gamma: float,
    dt: float,
    vehicle_rate: float = 0.0,
) -> tuple[float, float]:
    """One step of ``(gamma, gamma')`` with ``gamma''`` as given by the law at the current state.

    ``stiffness`` is ``-d gamma'' / d gamma`` (>= 0) and ``vehicle_rate`` the vehicle's own rate
    along the path [gamma/s].
    """
    a = -max(stiffness, 0.0)
    drift = gamma_dot - vehicle_rate
    d_rate = dt * (gamma_ddot + a * dt * drift) / (1.0 + k_gamma * dt - a * dt * dt)
    return gamma + dt * (gamma_dot + d_rate), gamma_dot + d_rate
