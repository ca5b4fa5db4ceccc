"""LiveServer: a real foxglove-sdk server and a real WebSocket client, no ROS graph."""

import os
import queue
import socket
import subprocess
import sys

from eha_ros.model.actuators import Actuators
from eha_ros.recording.cdr import encode_joint_state
from eha_ros.recording.live_server import LiveServer, LiveServerError
from eha_ros.recording.live_topics import live_topics
from foxglove_client import FoxgloveClient, SUBPROTOCOL
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TOPICS = live_topics('/eha', Actuators(['eha']), False)


@pytest.fixture
def served():
    """Yield a server of a one-actuator node's topics on a free port, and its watches."""
    watches = queue.SimpleQueue()
    server = LiveServer('127.0.0.1', 0, on_watch=lambda i, w: watches.put((i, w)))
    server.advertise(TOPICS)
    yield server, watches
    server.close()


def test_the_channels_carry_cdr_with_ros2msg_schemas(served):
    server, _ = served
    assert server.url == f'ws://127.0.0.1:{server.port}'
    with FoxgloveClient(server.url) as client:
        assert client.subprotocol == SUBPROTOCOL
        channels = client.wait_for_channels([t.name for t in TOPICS])
    assert len(channels) == len(TOPICS)
    for topic in TOPICS:
        channel = channels[topic.name]
        assert (channel['encoding'], channel['schemaEncoding'], channel['schemaName']) == (
            'cdr', 'ros2msg', topic.msg_type)
        assert channel['schema'] == topic.schema


def test_a_subscribed_client_gets_the_bytes_published_and_its_watch_is_reported(served):
    server, watches = served
    index = next(i for i, t in enumerate(TOPICS) if t.name == '/joint_states')
    payload = encode_joint_state(12, 345, '', ['eha'], [0.25], [1.5], [-2.0])
    with FoxgloveClient(server.url) as client:
        client.wait_for_channels(['/joint_states'])
        assert not server.watched(index)
        client.subscribe(['/joint_states'])
        assert watches.get(timeout=10.0) == (index, True)
        assert server.watched(index)
        server.publish(index, payload, 1_000_000_007)
        topic, log_time_ns, data = next(client.messages(10.0))
        assert (topic, log_time_ns, data) == ('/joint_states', 1_000_000_007, payload)
        client.unsubscribe(['/joint_states'])
        assert watches.get(timeout=10.0) == (index, False)
        assert not server.watched(index)
        client.subscribe(['/joint_states'])
        assert watches.get(timeout=10.0) == (index, True)
    # the client left: its subscription ends with it
    assert watches.get(timeout=10.0) == (index, False)


def test_two_clients_of_one_topic_are_one_watch(served):
    server, watches = served
    index = next(i for i, t in enumerate(TOPICS) if t.name == '/actuator_states')
    with FoxgloveClient(server.url) as first, FoxgloveClient(server.url) as second:
        for client in (first, second):
            client.wait_for_channels(['/actuator_states'])
            client.subscribe(['/actuator_states'])
        assert watches.get(timeout=10.0) == (index, True)
        first.close()
        second.unsubscribe(['/actuator_states'])
        assert watches.get(timeout=10.0) == (index, False)
    assert watches.empty()


def test_a_port_in_use_is_a_one_line_error():
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(LiveServerError) as raised:
            LiveServer('127.0.0.1', port)
    assert str(raised.value).startswith(f'cannot serve on 127.0.0.1:{port}: ')
    assert 'Address already in use' in str(raised.value)


def test_without_foxglove_sdk_the_error_says_how_to_install_it():
    code = ('import sys; sys.modules["foxglove"] = None\n'
            'from eha_ros.recording.live_server import LiveServer, LiveServerError\n'
            'try:\n'
            '    LiveServer("127.0.0.1", 0)\n'
            'except LiveServerError as error:\n'
            '    print(error)\n')
    done = subprocess.run([sys.executable, '-c', code], cwd=REPO, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == ('foxglove-sdk is not installed: pip install eha_ros[live] '
                                   '(or pip install foxglove-sdk)')
