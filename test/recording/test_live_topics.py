"""What eha_live serves (live_topics), its rate limit, and the shipped live layout."""

import json
import os
import re

from eha_ros.model.actuators import Actuators
from eha_ros.recording.live_topics import live_topics, RateLimit
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LAYOUT = os.path.join(REPO, 'config', 'foxglove', 'eha_live.json')
# docs/node.md's topics of a one-actuator node (per_actuator_topics on), in its namespace.
ONE_ACTUATOR = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/actuator_states': 'sensor_msgs/msg/JointState',
    '/friction/torque': 'std_msgs/msg/Float64',
    '/friction/stuck': 'std_msgs/msg/Bool',
    '/friction/aiding': 'std_msgs/msg/Bool',
    '/valve/spool_position': 'std_msgs/msg/Float64',
    '/valve/pressure': 'std_msgs/msg/Float64',
    '/servo/current': 'std_msgs/msg/Float64',
    '/truth/angle': 'std_msgs/msg/Float64',
    '/applied/command': 'std_msgs/msg/Float64',
    '/applied/load': 'std_msgs/msg/Float64',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/joint_commands': 'sensor_msgs/msg/JointState',
    '/commands': 'std_msgs/msg/Float64MultiArray',
    '/joint_loads': 'sensor_msgs/msg/JointState',
    '/load_torques': 'std_msgs/msg/Float64MultiArray',
    '/command': 'std_msgs/msg/Float64',
    '/load_torque': 'std_msgs/msg/Float64',
}
INPUTS = {'/joint_commands', '/commands', '/joint_loads', '/load_torques', '/command',
          '/load_torque'}


def _msg_file(msg_type):
    package, _, name = msg_type.split('/')
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) + [
            os.path.dirname(os.path.dirname(os.path.dirname(os.__file__)))]:
        path = os.path.join(prefix, 'share', package, 'msg', name + '.msg')
        if os.path.isfile(path):
            return path
    raise FileNotFoundError(msg_type)


def test_a_one_actuator_node_s_topics_are_served_with_their_definitions():
    topics = live_topics('/eha', Actuators(['eha']), True)
    assert {t.name: t.msg_type for t in topics} == ONE_ACTUATOR
    assert {t.name for t in topics if not t.output} == INPUTS
    for topic in topics:
        with open(_msg_file(topic.msg_type), encoding='utf-8') as stream:
            assert topic.schema.startswith(stream.read()), topic.name
    joint_state = next(t for t in topics if t.name == '/joint_states').schema
    # rosbag2's layout: each nested type once, after a line of 80 '='.
    assert re.findall(r'^MSG: (\S+)$', joint_state, re.M) == [
        'std_msgs/Header', 'builtin_interfaces/Time']


def test_a_namespaced_node_of_several_actuators():
    topics = live_topics('/left_tab/eha', Actuators(['aileron', 'rudder']), False)
    names = [t.name for t in topics]
    assert names == ['/left_tab/joint_states', '/left_tab/actuator_states', '/diagnostics',
                     '/left_tab/joint_commands', '/left_tab/commands', '/left_tab/joint_loads',
                     '/left_tab/load_torques', '/left_tab/aileron/command',
                     '/left_tab/aileron/load_torque', '/left_tab/rudder/command',
                     '/left_tab/rudder/load_torque']
    with_own = live_topics('/left_tab/eha', Actuators(['aileron', 'rudder']), True)
    extra = {t.name for t in with_own} - set(names)
    assert '/left_tab/rudder/truth/angle' in extra
    assert '/left_tab/aileron/joint_states' in extra
    assert len(extra) == 2 * 10  # each actuator's joint_states and its 9 one-value topics


def test_the_rate_limit_passes_every_tenth_message_of_1_khz_at_100_hz():
    limit = RateLimit(100.0)
    passed = [t for t in range(1000) if limit.passes(t * 1_000_000)]
    assert passed == list(range(0, 1000, 10))


def test_the_rate_limit_keeps_its_schedule_through_jitter():
    # 1 kHz with +-0.4 ms of jitter: still one in ten, each at least k intervals after the first.
    limit = RateLimit(100.0)
    jitter = [0.4, -0.4, 0.1, -0.3, 0.0, 0.2, -0.1, 0.3, -0.2, 0.4]
    times = [k * 1_000_000 + round(jitter[k % 10] * 1e6) for k in range(1000)]
    passed = [t for t in times if limit.passes(t)]
    assert len(passed) == 100
    assert all(t - passed[0] >= k * 10_000_000 for k, t in enumerate(passed))


def test_after_a_gap_the_rate_limit_restarts_without_a_burst():
    limit = RateLimit(100.0)  # 10 ms
    assert limit.passes(0)
    assert limit.passes(500_000_000)  # 0.5 s later: passes, and the schedule restarts
    assert not limit.passes(505_000_000)
    assert limit.passes(510_000_000)


def test_rate_0_passes_everything_and_a_negative_rate_is_refused():
    limit = RateLimit(0.0)
    assert all(limit.passes(t) for t in (0, 0, 1, 2))
    with pytest.raises(ValueError, match='max_rate_hz must be >= 0'):
        RateLimit(-1.0)
    with pytest.raises(ValueError):
        RateLimit(float('nan'))


def _leaves(node):
    if isinstance(node, str):
        return [node]
    return _leaves(node['first']) + _leaves(node['second'])


def _layout_paths():
    with open(LAYOUT, encoding='utf-8') as stream:
        layout = json.load(stream)
    panels = layout['configById']
    assert sorted(_leaves(layout['layout'])) == sorted(panels)
    paths = [path['value'] for panel in panels.values() for path in panel.get('paths', ())]
    topics = [panel[key] for panel in panels.values()
              for key in ('topicPath', 'topicToRender') if key in panel]
    return paths, topics


def test_every_topic_of_the_live_layout_is_served_without_per_actuator_topics():
    """The layout works for a one-actuator node whatever its per_actuator_topics."""
    served = {t.name: t for t in live_topics('/eha', Actuators(['eha']), False)}
    paths, topics = _layout_paths()
    assert len(paths) >= 8
    for path in paths:
        topic, _, field = path.partition('.')
        assert topic in served, path
        name = re.match(r'([a-z_]+)', field).group(1)
        first_section = served[topic].schema.split('=' * 80)[0]
        # the field is one of the message's own (float64 data, float64[] position ...)
        assert re.search(rf'^\s*float64(\[\])?\s+{name}\b', first_section, re.M), path
    assert set(topics) <= set(served)
    assert '/diagnostics' in topics
