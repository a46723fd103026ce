"""The team as separate processes (issue 18): a world process (physics, sensors, records) and
one onboard process per vehicle, over a transport (Cyclone DDS by default); ``launch`` starts
and watches them."""
