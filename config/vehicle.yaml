# Which airframe the nodes fly: a vehicle file of config/vehicles/ by name, or a path to
# one of the same form (fmfc_ros/model/vehicle.py). `fmfc ... --vehicle NAME` sets it for
# every node; `--nominal-vehicle NAME` for the controllers only (a model mismatch on
# purpose). Each node declares the vehicle.* parameters with that file's values.
/**:
  ros__parameters:
    vehicle_name: hummingbird
