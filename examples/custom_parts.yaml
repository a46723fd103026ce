# A user's own parts in a scenario: a detector and a vessel model from examples/plugins/,
# named by file and class (a module path "my_pkg.detect:ThermalDetector" or an installed entry
# point of group "encircle.detector" work the same). Every field not given takes its default.
#
#   encircle run examples/custom_parts.yaml
name: custom-parts
description: >-
  paper-encircle with the drone's detector replaced by a CIELAB a* + Otsu one and the vessel
  by a first-order boat, both plug-ins from examples/plugins/.
duration_s: 600
world: {current: [0.05, 0.0]}
mission: {kind: encircle, laps: 1.0}
spill: {}
vehicles:
  - kind: quadrotor
    name: iris
    detector: {type: "plugins/lab_detector.py:LabDetector", min_a: 150}
  - kind: asv
    name: boat
    mu: [-5.0, 5.0, 0.0]
    model:
      type: "plugins/first_order_boat.py:FirstOrderBoat"
      surge_time_constant_s: 1.5
      yaw_time_constant_s: 0.6
    limits: {surge_max_mps: 1.0}
coordination:
  edges: [[iris, boat]]
