"""A client of a running ``eha`` node: its parameters, one input message, its outputs.

What ``eha_ctl`` does by hand on a rig, through the node's standard parameter services
and topics only (docs/node.md, "Controlling a running node").
"""

import os
from typing import Callable, Dict, List, Sequence, Tuple

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.duration import Duration
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from .message_types import message_class
from .private_node import PrivateNode

__all__ = ['NodeClient', 'NodeNotFound', 'topic_of']

# This client's writers announce their samples every 5 ms, so that waiting for the node
# to acknowledge an input takes milliseconds (Fast DDS's default heartbeat is 3 s).
_HEARTBEAT_NS = 5_000_000
# The message type of each output topic ``watch`` knows without asking the graph.
_KNOWN_TYPES = {'joint_states': JointState, 'actuator_states': JointState,
                '/diagnostics': DiagnosticArray}


class NodeNotFound(TimeoutError):
    """The node, or the subscriber of an input topic, did not answer in time."""


def topic_of(node: str, topic: str) -> str:
    """Return ``topic`` resolved in the namespace of the node ``node`` (fully qualified)."""
    if topic.startswith('/'):
        return topic
    namespace = node.rpartition('/')[0]
    return f'{namespace}/{topic}'


class NodeClient:
    """Talk to the node ``node`` (e.g. ``/eha``, ``/left_tab/eha``) within ``timeout_s``."""

    def __init__(self, node: str, timeout_s: float) -> None:
        """Create a private node named after this process (never a second ``eha``)."""
        self.target = node
        self.timeout_s = timeout_s
        self._ros = PrivateNode(f'eha_ctl_{os.getpid()}', _HEARTBEAT_NS)
        self._clients = {}

    def close(self) -> None:
        """Destroy the private node and its context."""
        self._ros.close()

    def _wait(self, condition: Callable[[], bool], what: str, retry=None) -> None:
        self._ros.spin_until(condition, self.timeout_s, what, retry=retry, spin_s=0.01,
                             error=NodeNotFound)

    def _call(self, srv_type, name: str, request):
        """Call the node's service ``name`` and return the response.

        A new client's first response can be lost while the server has not matched the
        client's response reader yet, so an empty request (which changes nothing) is sent
        each 0.5 s until one is answered; then ``request`` goes once.
        """
        service = f'{self.target}/{name}'
        client = self._clients.get(service)
        if client is None:
            client = self._ros.node.create_client(srv_type, service)
            self._wait(client.service_is_ready, f'the service {service} (is {self.target} '
                       'running, in this ROS domain?)')
            probe = [client.call_async(srv_type.Request())]

            def again():
                probe.append(client.call_async(srv_type.Request()))
            self._ros.spin_until(lambda: any(f.done() for f in probe), self.timeout_s,
                                 f'a response from {service}', retry=again,
                                 error=NodeNotFound)
            self._clients[service] = client
        future = client.call_async(request)
        self._wait(future.done, f'a response from {service}')
        return future.result()

    def get_parameters(self, names: Sequence[str]) -> Dict[str, object]:
        """Return ``{name: value}`` (None for a parameter the node does not have)."""
        request = GetParameters.Request()
        request.names = list(names)
        response = self._call(GetParameters, 'get_parameters', request)
        if len(response.values) != len(names):  # rclpy answers nothing if one is unknown
            return {name: value for one in names
                    for name, value in self.get_parameters([one]).items()} if len(
                        names) > 1 else {names[0]: None}
        return {name: (None if value.type == ParameterType.PARAMETER_NOT_SET
                       else parameter_value_to_python(value))
                for name, value in zip(names, response.values)}

    def set_parameters(self, values: Sequence[Tuple[str, object]]) -> List[Tuple[str, bool, str]]:
        """Set each ``(name, value)`` in order; return ``[(name, successful, reason)]``."""
        request = SetParameters.Request()
        request.parameters = [self._parameter(name, value) for name, value in values]
        response = self._call(SetParameters, 'set_parameters', request)
        return [(name, result.successful, result.reason)
                for (name, _), result in zip(values, response.results)]

    @staticmethod
    def _parameter(name: str, value) -> ParameterMsg:
        return Parameter(name, value=value).to_parameter_msg()

    def actuators(self) -> List[str]:
        """Return the node's actuator names, in its order."""
        values = self.get_parameters(['actuators', 'joint_name'])
        if values['joint_name'] is None:
            raise NodeNotFound(f'{self.target} has no joint_name parameter: not an eha node')
        return list(values['actuators'] or [values['joint_name']])

    def send(self, topic: str, message) -> None:
        """Publish ``message`` once on ``topic`` (relative to the node) and await its ack."""
        name = topic_of(self.target, topic)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        publisher = self._ros.node.create_publisher(type(message), name, qos)
        self._wait(lambda: publisher.get_subscription_count() > 0, f'a subscriber on {name}')
        publisher.publish(message)
        if not publisher.wait_for_all_acked(Duration(seconds=self.timeout_s)):
            raise NodeNotFound(f'the subscribers of {name} did not acknowledge the message '
                               f'within {self.timeout_s:g} s')

    def watch(self, topic: str, handle: Callable[[object], bool]) -> None:
        """Call ``handle(message)`` for each message on ``topic`` until it returns False."""
        name = topic_of(self.target, topic)
        msg_type = _KNOWN_TYPES.get(topic) or self._graph_type(name)
        more = [True]

        def on_message(message):
            if more[0]:
                more[0] = handle(message)
        self._ros.node.create_subscription(msg_type, name, on_message, 100)
        while more[0]:
            self._ros.executor.spin_once(timeout_sec=0.1)

    def _graph_type(self, name: str):
        """Return the message class of topic ``name`` as the graph gives it."""
        self._wait(lambda: any(t == name for t, _ in
                               self._ros.node.get_topic_names_and_types()),
                   f'a publisher of {name}')
        return message_class(dict(self._ros.node.get_topic_names_and_types())[name][0])
