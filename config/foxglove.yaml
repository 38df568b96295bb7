# The Foxglove bridge (`fmfc launch --foxglove [HOST:]PORT`, docs/foxglove.md): a Foxglove
# WebSocket server that serves the graph's topics as they fly, the 3D view, the position
# controller's parameters, and set points from the app.
/**/foxglove_bridge:
  ros__parameters:
    host: 127.0.0.1                # this machine only; 0.0.0.0 serves every interface
    port: 8765                     # Foxglove's default; 0 picks a free port (logged)
    # Full topic names (regular expressions) served as channels: the whole graph.
    serve_include: ['.*']
    serve_exclude: []
    scene_topic: /foxglove/scene   # the 3D view, foxglove.SceneUpdate (protobuf)
    parameter_nodes: [position_controller]   # whose parameters clients get and set
    client_topics: [pose, trajectory]        # keys of topics.*: where clients may publish
    # Whether clients may steer at all (publish to client_topics, set the parameters of
    # parameter_nodes): auto only when host is a loopback address; allow always
    # (fmfc launch --foxglove-control; warned at start when host is not loopback); refuse
    # never. Reads (topics, parameters) are always served. docs/security.md.
    client_control: auto
    # Foxglove's 3D "Publish pose" tool clicks on the ground plane (z = 0): such a set
    # point is flown at this height (0: as sent, i.e. land there).
    client_pose_height_m: 1.0
    subscription_linger_s: 2.0     # a topic stays subscribed this long after its last viewer
    discovery_period_s: 0.2        # wall time between looks for new topics and viewers
    service_timeout_s: 5.0         # wait for a node's parameter services
    flood_requests_per_s: 50.0     # subscribe/unsubscribe requests a second that count as a flood
    # A fleet (docs/fleet.md): the vehicles drawn, each from its topics under /<name>/, its
    # airframe (vehicle_name) per vehicle; the parameter nodes and client topics are each
    # vehicle's. Empty: the one vehicle of this node's namespace.
    fleet:
      vehicles: []
      airframes: []
    scene:
      period_s: 0.05               # sim time between updates of the 3D view
      path_spacing_m: 0.02         # one point of the flown path per 2 cm of travel
      path_chunk_points: 200       # points per entity of the flown path
      path_max_points: 50000       # the oldest points go beyond this
      path_ahead_s: 3.0            # the reference path drawn ahead of the vehicle
      path_ahead_points: 61
      wind_arrow_s: 0.2            # wind arrow: 0.2 m per m/s of air speed
      rotor_diameter_m: 0.2        # Hummingbird 8-inch rotors, as drawn
