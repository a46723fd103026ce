"""Files in and out: spill outlines (GeoJSON, CSV)."""
