"""Curves and paths: cubic B-splines (eqs. 2-7, App. D), path primitives, formation (67-70)."""
