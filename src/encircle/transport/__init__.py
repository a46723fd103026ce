"""The team's messages over a real transport: ROS 2 types (``ros_types``), a transport
interface with an in-memory and a Cyclone DDS implementation (``base``, ``cyclone``), and the
radio that carries the team's messages over it (``radio``). Needs the ``dds`` extra
(``pip install 'encircle[dds]'``: cyclonedds, rosbags)."""

import importlib.util

from encircle.errors import ScenarioError

DDS_EXTRA = ("cyclonedds", "rosbags")


def require_dds(what: str = "network.transport: cyclonedds") -> None:
    """Raise a :class:`ScenarioError` naming the extra when its packages are not installed
    (instead of a ModuleNotFoundError from deep inside a run)."""
    missing = [name for name in DDS_EXTRA if importlib.util.find_spec(name) is None]
    if missing:
        raise ScenarioError(
            f"{what} needs {' and '.join(missing)}, which are not installed: "
            "pip install 'encircle[dds]'"
        )
