"""The eha node's threads: with ``other_threads_nice``, the middleware's yield to stepping.

An ``EhaNode`` stepping in real time in a process of its own (``niced_node.py``); its
threads read from ``/proc/<pid>/task/<tid>/stat`` (name and nice). Fast DDS names its
own threads ``dds.*``; the main thread's id is the process's; the stepping thread's is
the one the node reports. ``eha_node`` itself (the default, 0) changes no thread.
"""

import os
import re

from eha_ros.ros.input_process import OTHER_THREADS_NICE
import pytest
from ros_helpers import NodeProcess, REPO, RosProbe
from sensor_msgs.msg import JointState

NICED_NODE = os.path.join(REPO, 'test', 'niced_node.py')


def threads(pid):
    """Return ``{tid: (name, nice)}`` of process ``pid`` from ``/proc``."""
    found = {}
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{tid}/stat') as stat:
                text = stat.read()
        except FileNotFoundError:  # ended since the listing
            continue
        name = text[text.index('(') + 1:text.rindex(')')]
        fields = text[text.rindex(')') + 2:].split()  # from field 3 (state) on
        found[int(tid)] = (name, int(fields[16]))  # field 19: nice
    return found


@pytest.mark.parametrize('nice', [10, 19])
def test_the_stepping_and_main_threads_keep_nice_0_the_middlewares_get_the_nice(nice):
    with NodeProcess(script=NICED_NODE, args=[str(nice)]) as node, RosProbe() as probe:
        probe.wait_for(lambda: re.search(r'stepping (\d+)\n', node.output()), 60.0,
                       'the node stepping')
        stepping = int(re.search(r'stepping (\d+)\n', node.output())[1])
        pid = node.process.pid
        found = threads(pid)
        assert found[stepping][1] == 0 and found[pid][1] == 0, found
        middleware = {tid: value for tid, (name, value) in found.items()
                      if name.startswith('dds.')}
        assert middleware and set(middleware.values()) == {nice}, found
        assert node.stop() == 0, node.output()


def test_by_default_the_node_changes_no_threads_priority():
    assert OTHER_THREADS_NICE == 0
    with NodeProcess('--params-file', 'config/eha.yaml') as node, RosProbe() as probe:
        states = probe.collect(JointState, 'joint_states', qos=1000, raw=True)
        probe.wait_for(lambda: len(states) > 200, 30.0, 'the node publishing')
        found = threads(node.process.pid)
        assert any(name.startswith('dds.') for name, _ in found.values()), found
        assert {value for _, value in found.values()} == {0}, found
        assert node.stop() == 0
