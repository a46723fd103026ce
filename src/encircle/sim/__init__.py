"""The simulator: the engine (one loop), the vehicle agents, the environment, fault injection.

Components get what they need as arguments (a per-tick context, the environment); the engine
knows only the contracts of ``contracts.py`` and emits records to whoever subscribes.
"""
