"""The Iris quadrotor of PX4's SITL (the airframe the paper's simulation flies).

Sources: PX4 SITL Gazebo "iris" model (mass 1.5 kg, 4 rotors of 10.34 N) as gathered in
``docs/reference.md``; the largest tilt is PX4's default MPC_TILTMAX_AIR (45 deg). The
closed attitude-loop, yaw-loop and thrust time constants stand in for PX4's inner loops
(this project's choice: first-order lags, see ``vehicles/quadrotor.py``); the drag coefficients
are PX4's EKF2 defaults for a multirotor of this size (see below).
"""

from encircle.vehicles.quadrotor import QuadrotorParams

IRIS = QuadrotorParams(
    mass_kg=1.5,
    thrust_max_n=41.4,
    tilt_max_deg=45.0,
    attitude_time_constant_s=0.1,
    yaw_time_constant_s=0.3,
    yaw_rate_max_rps=1.5,
    thrust_time_constant_s=0.02,
    # PX4's EKF2_MCOEF default (propeller momentum drag, 0.15 1/s) and a ballistic coefficient
    # of 25 kg/m^2 (EKF2_BCOEF_X/Y range for small multirotors): 0.5 * 1.225 / 25 [1/m]
    drag_linear_per_s=0.15,
    drag_quadratic_per_m=0.0245,
)
