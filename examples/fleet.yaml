# A mixed fleet in one world (docs/fleet.md): `fmfc launch --fleet examples/fleet.yaml`
# over DDS, `fmfc simulate --fleet examples/fleet.yaml` in process. Each vehicle flies
# its own airframe, controller and trajectory under its own namespace, moved by its
# formation offset (its start and its trajectory alike).
fleet:
  vehicles:
  - name: hummingbird_0
    airframe: hummingbird
    controller: fipd
    trajectory: square
    offset_m: [0.0, 0.0, 0.0]
  - name: pelican_1
    airframe: pelican
    controller: ipd
    trajectory: circle
    offset_m: [6.0, 0.0, 0.0]
    set:
      position_controller: {ipd.kp: [0.7, 0.7, 8.0]}
  - name: firefly_2
    airframe: firefly
    controller: lee
    trajectory: helix
    offset_m: [0.0, 6.0, 0.0]
