"""The simulated world: spill outlines and (later) the spill field, current and wind."""
