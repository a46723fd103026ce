"""Missions: what the team is asked to do (follow a path; search and encircle a spill)."""
