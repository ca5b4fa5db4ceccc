"""eha_live between a real eha_node and a real Foxglove WebSocket client, over DDS.

The client (test/foxglove_client.py) speaks Foxglove's protocol as the app does; each
payload is decoded twice: by rosbags from the schema the server advertised (what the
app does with it) and by eha_ros's own CDR decoder.
"""

import json
import os
import re
import signal
import socket
import subprocess
import sys

from eha_ros.recording.cdr import decode_joint_state_fields
from foxglove_client import FoxgloveClient, SUBPROTOCOL
import pytest
from ros_helpers import node_env, NodeProcess, REPO, RosProbe, wait_until
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from sensor_msgs.msg import JointState

COMMAND_RAD = 0.1
LAYOUT = os.path.join(REPO, 'config', 'foxglove', 'eha_live.json')
# What the layout's actuator_states indices plot, as the node names them (docs/node.md).
LAYOUT_ENTRIES = {'/actuator_states.position[0]': 'eha/friction_torque',
                  '/actuator_states.position[1]': 'eha/stuck',
                  '/actuator_states.position[2]': 'eha/aiding',
                  '/actuator_states.position[4]': 'eha/pressure',
                  '/actuator_states.position[6]': 'eha/angle'}


def live(*args):
    """Start ``eha_live ARGS`` (any free port) beside the node."""
    return NodeProcess(module='eha_ros.cli.live', args=('--port', '0', *args))


def url_of(process, timeout_s=60.0):
    """Wait for eha_live's ws:// address line; return the address."""
    found = []

    def printed():
        found[:] = re.findall(r'on (ws://\S+)$', process.output(), re.M)
        assert process.process.poll() is None, process.output()
        return found
    wait_until(printed, timeout_s, what='the ws:// address eha_live prints')
    return found[0]


@pytest.fixture(scope='module')
def running():
    """Yield an eha_node of one actuator, eha_live of it passing every message, a probe."""
    with NodeProcess() as node, live('--max-rate', '0') as server, RosProbe() as probe:
        states = probe.collect(JointState, '/joint_states')
        probe.wait_for(lambda: states, 60.0, 'joint_states of the node')
        yield node, server, url_of(server), probe
        assert server.stop(signal.SIGINT) == 0, server.output()
        assert re.search(r'^eha_live: passed \d+ of \d+ messages received$', server.output(),
                         re.M), server.output()


def _typestore(channels, topics):
    """Return a rosbags typestore of the advertised schemas of ``topics``."""
    store = get_typestore(Stores.EMPTY)
    for topic in topics:
        channel = channels[topic]
        store.register(get_types_from_msg(channel['schema'], channel['schemaName']))
    return store


def _live_subscribers(probe, topic):
    return sum(info.node_name.startswith('eha_live')
               for info in probe.node.get_subscriptions_info_by_topic(topic))


def test_a_foxglove_client_sees_the_angle_follow_a_command(running):
    _, _, url, probe = running
    topics = ['/joint_states', '/joint_commands']
    with FoxgloveClient(url) as client:
        assert client.subprotocol == SUBPROTOCOL
        channels = client.wait_for_channels(topics)
        for topic in topics:
            assert (channels[topic]['encoding'], channels[topic]['schemaEncoding'],
                    channels[topic]['schemaName']) == ('cdr', 'ros2msg',
                                                       'sensor_msgs/msg/JointState')
        store = _typestore(channels, topics)
        client.subscribe(topics)
        probe.wait_for(lambda: _live_subscribers(probe, '/joint_commands') == 1, 20.0,
                       "eha_live's subscription to joint_commands")
        before = []
        for topic, _, data in client.messages(20.0):
            before.append(decode_joint_state_fields(data)[2][0])
            if len(before) == 20:
                break
        assert max(abs(angle) for angle in before) < 1e-6  # at rest before the command
        publisher = probe.node.create_publisher(JointState, '/joint_commands', 10)
        probe.wait_for(lambda: publisher.get_subscription_count() == 2, 20.0,
                       'the node and eha_live on joint_commands')
        publisher.publish(JointState(name=['eha'], position=[COMMAND_RAD]))
        commands, angles, stamps = [], [], []
        try:
            for topic, log_time_ns, data in client.messages(30.0):
                message = store.deserialize_cdr(data, 'sensor_msgs/msg/JointState')
                stamp, names, positions, *_ = decode_joint_state_fields(data)
                assert (list(message.name), list(message.position)) == (list(names),
                                                                        list(positions))
                if topic == '/joint_commands':
                    commands.append((list(names), list(positions)))
                    continue
                assert names == ('eha',)
                stamps.append(stamp)
                angles.append(positions[0])
                if commands and abs(angles[-1] - COMMAND_RAD) < 1e-3:
                    break
        except TimeoutError as error:  # what the client saw, to tell a stall from no command
            raise AssertionError(f'{error}: commands {commands}, {len(angles)} states, the '
                                 f'last angles {angles[-3:]}') from None
    assert commands == [(['eha'], [COMMAND_RAD])]
    assert stamps == sorted(stamps)
    assert len(angles) > 2 and min(angles) < COMMAND_RAD / 2  # it moved, on the way seen


def test_the_layout_s_topics_are_served_and_its_indices_plot_what_they_say(running):
    _, _, url, _ = running
    with open(LAYOUT, encoding='utf-8') as stream:
        panels = json.load(stream)['configById']
    paths = [path['value'] for panel in panels.values() for path in panel.get('paths', ())]
    topics = {path.partition('.')[0] for path in paths} | {
        panel[key] for panel in panels.values()
        for key in ('topicPath', 'topicToRender') if key in panel}
    assert set(LAYOUT_ENTRIES) <= set(paths)
    with FoxgloveClient(url) as client:
        client.wait_for_channels(sorted(topics))
        client.subscribe(['/actuator_states', '/joint_states', '/diagnostics'])
        first = {}
        for topic, _, data in client.messages(30.0):
            first.setdefault(topic, data)
            if len(first) == 3:
                break
    _, names, positions, _, _ = decode_joint_state_fields(first['/actuator_states'])
    for path, name in LAYOUT_ENTRIES.items():
        index = int(re.search(r'\[(\d+)\]$', path).group(1))
        assert names[index] == name, path
    _, names, positions, velocities, efforts = decode_joint_state_fields(first['/joint_states'])
    assert len(positions) == len(velocities) == len(efforts) == 1
    assert b'eha: timing' in first['/diagnostics']


def test_a_ros_topic_is_subscribed_only_while_a_client_watches_it(running):
    _, _, url, probe = running
    probe.wait_for(lambda: _live_subscribers(probe, '/actuator_states') == 0, 20.0,
                   'no eha_live subscription to actuator_states')
    with FoxgloveClient(url) as client:
        client.wait_for_channels(['/actuator_states'])
        assert _live_subscribers(probe, '/actuator_states') == 0
        client.subscribe(['/actuator_states'])
        probe.wait_for(lambda: _live_subscribers(probe, '/actuator_states') == 1, 20.0,
                       "eha_live's subscription once a client watches")
        next(client.messages(20.0))
    probe.wait_for(lambda: _live_subscribers(probe, '/actuator_states') == 0, 20.0,
                   "eha_live's subscription ended with the client")


def test_max_rate_spaces_the_messages_by_its_interval(running):
    with live('--max-rate', '50') as server:
        with FoxgloveClient(url_of(server)) as client:
            client.wait_for_channels(['/joint_states'])
            client.subscribe(['/joint_states'])
            times = []
            for _, log_time_ns, _ in client.messages(30.0):
                times.append(log_time_ns)
                if len(times) == 30:
                    break
        assert server.stop(signal.SIGTERM) == 0
    # The k-th message passed at least k intervals (20 ms) after the first.
    assert all(t - times[0] >= k * 20_000_000 for k, t in enumerate(times))


def test_a_namespaced_node_of_several_actuators_is_served_as_its_parameters_say():
    """Two actuators in /left_tab: no per-actuator output topics by default."""
    with NodeProcess('-r', '__ns:=/left_tab', '-p', 'actuators:=[aileron, rudder]') as node:
        with live('--node', '/left_tab/eha', '--max-rate', '0') as server:
            with FoxgloveClient(url_of(server, timeout_s=120.0)) as client:
                wanted = ['/left_tab/joint_states', '/left_tab/rudder/command']
                channels = client.wait_for_channels(wanted, 30.0)
                client.subscribe(['/left_tab/joint_states'])
                _, _, data = next(client.messages(60.0))
            assert server.stop(signal.SIGTERM) == 0, server.output()
            assert 'serving 11 topics of /left_tab/eha' in server.output()
        assert node.stop() == 0
    assert '/left_tab/rudder/truth/angle' not in channels  # per_actuator_topics false
    assert '/left_tab/rudder/load_torque' in channels and '/diagnostics' in channels
    _, names, positions, _, _ = decode_joint_state_fields(data)
    assert names == ('aileron', 'rudder')
    assert len(positions) == 2


def _run_live(*args, timeout_s=60.0):
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.live', *args], cwd=REPO,
                          env=node_env(), capture_output=True, text=True, timeout=timeout_s)


def _one_line_error(done):
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert 'Traceback' not in done.stderr
    return done.stderr.strip()


def test_a_port_in_use_exits_2_with_the_reason():
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        line = _one_line_error(_run_live('--port', str(port)))
    assert line.startswith(f'eha_live: error: cannot serve on 127.0.0.1:{port}: ')
    assert 'Address already in use' in line


def test_no_such_node_exits_2_with_the_reason():
    line = _one_line_error(_run_live('--port', '0', '--node', '/nowhere/eha', '--timeout',
                                     '1'))
    assert line.startswith('eha_live: error: ')
    assert '/nowhere/eha' in line


@pytest.mark.parametrize('args, message', [
    (('--port', '70000'), 'must be in [0, 65535]'),
    (('--max-rate', '-1'), 'must be >= 0 Hz'),
    (('--domain-id', '300'), 'must be in [0, 232]'),
])
def test_bad_arguments_exit_2_in_one_line(args, message):
    assert message in _one_line_error(_run_live(*args))


def test_without_foxglove_sdk_it_exits_2_saying_how_to_install_it():
    code = ('import sys; sys.modules["foxglove"] = None\n'
            'from eha_ros.cli.live import main\n'
            'sys.exit(main(["--port", "0"]))\n')
    done = subprocess.run([sys.executable, '-c', code], cwd=REPO, env=node_env(),
                          capture_output=True, text=True, timeout=60)
    assert _one_line_error(done) == ('eha_live: error: foxglove-sdk is not installed: '
                                     'pip install eha_ros[live] (or pip install foxglove-sdk)')
