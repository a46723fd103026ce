"""Run the ASV path-following law and its observers without the simulator, as onboard code would.

A real vessel would feed GNSS fixes, DVL velocities and AHRS headings from its drivers; here a
trivial kinematic stand-in plays the vessel so that the example runs in a second.

    python examples/onboard_asv_law.py
"""

import math

from encircle.control.asv_path_following import ASVPathFollowing
from encircle.control.gains import ASVPathFollowingGains, CurrentObserverGains
from encircle.control.observers import ComplementaryPositionFilter, CurrentObserver
from encircle.geometry.formation import FormationPath, SpeedProfile
from encircle.geometry.paths import lawn_mower

reference = lawn_mower()  # the lab's lawn-mower, one gamma unit per section
my_path = FormationPath(reference, mu=(-5.0, -5.0, 0.0))  # 5 m behind, 5 m to the right
law = ASVPathFollowing(my_path, SpeedProfile(reference, speed_mps=0.5), ASVPathFollowingGains())
gains = CurrentObserverGains()

# the "vessel": position, heading, and the water current it does not know about
x, y, psi, current = -8.0, -3.0, 0.5, (0.1, 0.05)
observer = CurrentObserver(gains, (x, y))
position_filter = ComplementaryPositionFilter(gains.position_gain, (x, y))
dt = 0.1  # [s] the law's rate: 10 Hz
surge, sway = 0.0, 0.0  # what the DVL reports [m/s]
for step in range(1200):
    observer.update((x, y), psi, (surge, sway), dt)  # GNSS fix, heading, DVL
    ground = (
        math.cos(psi) * surge + observer.current[0],
        math.sin(psi) * surge + observer.current[1],
    )
    estimate = position_filter.update((x, y), ground, dt)
    cmd = law.step(estimate, psi, (surge, sway), observer.current, dt)
    surge = min(max(cmd.surge_mps, -0.3), 0.7)  # what the inner loop would track
    psi += max(-1.0, min(1.0, cmd.yaw_rate_rps)) * dt
    x += (math.cos(psi) * surge + current[0]) * dt
    y += (math.sin(psi) * surge + current[1]) * dt
    if step % 200 == 0:
        print(
            f"t={step * dt:5.1f} s  |e|={float((law.error @ law.error) ** 0.5):6.3f} m  "
            f"gamma={law.gamma:5.3f}  current estimate=({observer.current[0]:+.3f}, "
            f"{observer.current[1]:+.3f}) m/s"
        )
print(f"final path-following error {float((law.error @ law.error) ** 0.5):.3f} m")
