"""``eha_node`` reads use_sim_time from its command line for its DDS profile.

Under sim time its readers answer heartbeats at once (a lock-step driver waits for their
acknowledgements); otherwise Fast DDS's delay holds. That Fast DDS applies the profile's
response delay is test/ros/test_dds_heartbeat.py.
"""

import os
import xml.etree.ElementTree as ElementTree

from eha_ros.cli.node import sim_time_requested
from eha_ros.ros.dds_heartbeat import PROFILES_VARIABLE
from eha_ros.ros.input_process import set_sim_time_profile, SIM_TIME_HEARTBEAT_NS
import pytest

_NS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'


def _params(tmp_path, text, name='params.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize('words, expected', [
    ([], False),
    (['--ros-args', '-p', 'use_sim_time:=true'], True),
    (['--ros-args', '-p', 'use_sim_time:=True'], True),
    (['--ros-args', '-p', 'use_sim_time:=false'], False),
    (['--ros-args', '--param', 'eha:use_sim_time:=true'], True),
    (['--ros-args', '-p', 'other_node:use_sim_time:=true'], False),
    (['-p', 'use_sim_time:=true'], False),  # not a ROS argument
    (['--ros-args', '-p', 'use_sim_time:=true', '--', '-p', 'use_sim_time:=false'], True),
    (['--ros-args', '-p', 'use_sim_time:=true', '-p', 'use_sim_time:=false'], False),
])
def test_the_p_rules_say_whether_the_node_runs_on_sim_time(words, expected):
    assert sim_time_requested(['eha_node', *words]) is expected


def test_a_params_file_entry_of_the_node_or_all_nodes_sets_it(tmp_path):
    mine = _params(tmp_path, 'eha:\n  ros__parameters:\n    use_sim_time: true\n')
    every = _params(tmp_path, '/**:\n  ros__parameters:\n    use_sim_time: true\n', 'all.yaml')
    other = _params(tmp_path, 'fdm:\n  ros__parameters:\n    use_sim_time: true\n', 'o.yaml')
    off = _params(tmp_path, 'eha:\n  ros__parameters:\n    use_sim_time: false\n', 'f.yaml')
    broken = _params(tmp_path, 'eha: [\n', 'broken.yaml')
    for path, expected in ((mine, True), (every, True), (other, False), (off, False),
                           (broken, False), (str(tmp_path / 'missing.yaml'), False)):
        assert sim_time_requested(['eha_node', '--ros-args', '--params-file', path]) \
            is expected, path
    # -p after the file wins, as rcl applies it
    assert not sim_time_requested(['eha_node', '--ros-args', '--params-file', mine,
                                   '-p', 'use_sim_time:=false'])


def _profile(monkeypatch):
    monkeypatch.delenv(PROFILES_VARIABLE, raising=False)
    path = set_sim_time_profile()
    try:
        assert os.environ[PROFILES_VARIABLE] == path
        return ElementTree.parse(path).getroot()
    finally:
        os.unlink(path)


def _ns(element, tag):
    found = element.find(f'.//{_NS}{tag}')
    return None if found is None else (int(found.find(f'{_NS}sec').text) * 10 ** 9
                                       + int(found.find(f'{_NS}nanosec').text))


def test_under_sim_time_the_readers_answer_at_once(monkeypatch):
    root = _profile(monkeypatch)
    assert _ns(root, 'heartbeatResponseDelay') == 0
    assert _ns(root, 'heartbeatPeriod') == SIM_TIME_HEARTBEAT_NS


def test_a_profile_the_user_set_holds(monkeypatch, tmp_path):
    monkeypatch.setenv(PROFILES_VARIABLE, str(tmp_path / 'mine.xml'))
    assert set_sim_time_profile() is None
    assert os.environ[PROFILES_VARIABLE] == str(tmp_path / 'mine.xml')
