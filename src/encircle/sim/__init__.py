"""Simulation: scenario schema, built-in missions, fixed-step multi-rate engine, vehicle agents."""
