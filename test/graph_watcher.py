"""A plain rclpy peer of a running graph, as another person's tool would be (default QoS,
the documented names only, none of the package's code): ``python graph_watcher.py NS
NODE...`` waits until each NODE is in the graph under /NS and one message has arrived on
each of the loop's topics, then prints one JSON line: the graph's nodes, its topics with
their types, how many messages arrived, and every parameter of each NODE (its own
parameter services)."""
import json
import sys
import time

import rclpy
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import GetParameters, ListParameters
from sensor_msgs.msg import JointState

TIMEOUT_S = 60.0


def value_of(value):
    """A ParameterValue as plain JSON."""
    fields = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value',
              5: 'byte_array_value', 6: 'bool_array_value', 7: 'integer_array_value',
              8: 'double_array_value', 9: 'string_array_value'}
    got = getattr(value, fields[value.type]) if value.type in fields else None
    return list(got) if value.type >= 5 else got


def call(node, service_type, name, request):
    client = node.create_client(service_type, name)
    if not client.wait_for_service(timeout_sec=TIMEOUT_S):
        raise SystemExit(f'no service {name}')
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=TIMEOUT_S)
    if future.result() is None:
        raise SystemExit(f'no answer from {name}')
    return future.result()


def main() -> None:
    namespace, expected = '/' + sys.argv[1].strip('/'), sys.argv[2:]
    rclpy.init()
    node = rclpy.create_node('graph_watcher')
    received = {'odometry_sensor1/odometry': 0, 'command/motor_speed': 0}

    def count(key):
        def take(_msg):
            received[key] += 1
        return take
    node.create_subscription(Odometry, f'{namespace}/odometry_sensor1/odometry',
                             count('odometry_sensor1/odometry'), 10)
    node.create_subscription(JointState, f'{namespace}/command/motor_speed',
                             count('command/motor_speed'), 10)
    deadline = time.monotonic() + TIMEOUT_S

    def present():
        names = {(ns, name) for name, ns in node.get_node_names_and_namespaces()}
        return all((namespace, name) in names for name in expected)
    while not (present() and all(received.values())):
        if time.monotonic() > deadline:
            raise SystemExit(f'not seen within {TIMEOUT_S:g} s: nodes '
                             f'{node.get_node_names_and_namespaces()}, messages {received}')
        rclpy.spin_once(node, timeout_sec=0.05)
    parameters = {}
    for name in expected:
        listed = call(node, ListParameters, f'{namespace}/{name}/list_parameters',
                      ListParameters.Request()).result.names
        values = call(node, GetParameters, f'{namespace}/{name}/get_parameters',
                      GetParameters.Request(names=list(listed))).values
        parameters[name] = dict(zip(listed, map(value_of, values)))
    print(json.dumps({
        'nodes': sorted(f'{ns.rstrip("/")}/{name}' for name, ns in
                        node.get_node_names_and_namespaces() if name != 'graph_watcher'),
        'topics': {topic: types for topic, types in sorted(node.get_topic_names_and_types())},
        'received': received, 'parameters': parameters}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main()
