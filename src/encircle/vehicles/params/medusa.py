"""The Medusa-class ASV of the paper's lab (DSOR-ISR, IST Lisbon).

Sources: the lab's Gazebo/UUV-simulator model of the Medusa in its public "farol" stack
(mass, inertia, added mass, damping, thruster placement, limits, pole and delay) and its inner
loops (surge and yaw-rate PI gains, yaw gains in the lab's deg/s units), as gathered in
``docs/reference.md``. Derived figures: top surge about 1.62 m/s, top yaw rate about
1.03 rad/s. The surge damping feed-forward is this project's addition (see MedusaParams).
"""

from encircle.vehicles.asv import MedusaParams

MEDUSA = MedusaParams(
    mass_kg=30.0,
    inertia_z_kgm2=4.14,
    added_mass_surge_kg=20.0,
    added_mass_sway_kg=30.0,
    added_inertia_yaw_kgm2=0.5,
    damping_surge_lin=0.0,
    damping_sway_lin=-55.1,
    damping_yaw_lin=-4.14,
    damping_surge_quad=-27.5,
    damping_sway_quad=-101.0,
    damping_yaw_quad=-6.23,
    thruster_lateral_m=0.15,
    thruster_max_n=36.0,
    thruster_pole_rps=7.2115,
    thruster_delay_s=0.345,
    surge_kp=6.034,
    surge_ki=0.997,
    yaw_rate_kp=0.16,
    yaw_rate_ki=0.04444,
    damping_feedforward=True,
)
