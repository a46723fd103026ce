"""Vehicle models: ASV kinematics (eqs. 8-9) and Medusa 3-DOF dynamics; quadrotor (eqs. 10-11)."""
