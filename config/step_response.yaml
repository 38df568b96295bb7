# The inner loops' roll step (fmfc_ros/engine/step_response.py), flown by `fmfc report`
# for docs/results.md ("Why they differ"). No node reads this file.
#
# The window is long enough that the response is at its steady behaviour: the slowest
# parts are the vehicle's sideways drift in the held tilt (its time constant, estimated
# as m / (4 omega_hover c_drag + c_body_y) = 0.716 / 0.197, is about 3.6 s) and today's
# PID's integrator. `fmfc report` and test/test_inner_loop.py fly every step again with
# twice the window and check that the printed figures do not change; a 2 s window does
# not pass the steadiness check below.
/**:
  ros__parameters:
    step_response:
      step_deg: 10.0                 # the roll step asked for at t = 0
      window_s: 40.0                 # how long each step is flown and measured
      steady_part_s: 10.0            # the end of the window: steady-state error and drift
      settling_band: 0.02            # +-2 % of the step
      # The response counts as steady when its least-squares slope over the steady part
      # is below this (% of the step per second) and it stays in or out of the band there.
      max_drift_percent_per_s: 0.01
