# `fmfc launch --vehicles N` / `fmfc simulate --vehicles N` (fmfc_ros/graph/fleet.py): N
# vehicles of the run's airframe named <airframe>_0 .. <airframe>_{N-1}, on a grid. A fleet
# file (docs/fleet.md) says each vehicle's place itself. No node reads this file.
/**:
  ros__parameters:
    fleet:
      # Grid spacing: ceil(sqrt N) vehicles a row along x, rows along y. Each vehicle flies
      # its trajectory shifted by its place, so identical vehicles keep this distance
      # (three times safety.min_separation_m, config/sim.yaml).
      spacing_m: 2.0
