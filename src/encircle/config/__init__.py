"""Scenario files: the schema (reusing each component's own settings), loading with
``--set`` overrides and one-line errors, the built-in scenarios, path and fault specs."""
