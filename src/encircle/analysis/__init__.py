"""Metrics, figures and reports computed from recorded runs."""
