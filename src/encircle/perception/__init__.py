"""The drone's camera (eqs. 49-52) and boundary detection; free of the simulator."""
