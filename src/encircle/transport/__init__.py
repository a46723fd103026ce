"""The team's messages over a real transport: ROS 2 types (``ros_types``), a transport
interface with an in-memory and a Cyclone DDS implementation (``base``, ``cyclone``), and the
radio that carries the team's messages over it (``radio``). Needs the ``dds`` extra
(``pip install 'encircle[dds]'``: cyclonedds, rosbags)."""
