"""The one base of every error meant for the user.

Each subclass carries a message that names the field or file and what was expected; the CLI
prints it as one line (exit code 2) and never a traceback. They also derive from ``ValueError``
so that code calling the algorithms directly can catch them as bad values.
"""

from __future__ import annotations


class EncircleError(ValueError):
    """A problem with what the user gave: a scenario, a file, an option, a message."""


class ScenarioError(EncircleError):
    """An invalid scenario, file or override."""


class OutlineError(EncircleError):
    """An outline file that cannot be read or is not a simple polygon."""


class FaultError(EncircleError):
    """A fault preset or file that cannot be used."""


class GraphError(EncircleError):
    """A communication graph that is not valid."""


class MessageError(EncircleError):
    """Bytes that are not a valid message."""


class PluginError(EncircleError):
    """A plug-in that cannot be found, built, or does not meet its contract."""


class ReportError(EncircleError):
    """A run folder that cannot be reported or compared."""


class SweepError(EncircleError):
    """An invalid sweep or evaluation request."""
