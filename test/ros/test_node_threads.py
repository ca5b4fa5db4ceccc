"""The eha node's threads: the stepping thread keeps its priority, the middleware's yield.

A real ``eha_node`` in real time; its threads read from ``/proc/<pid>/task`` (each
thread's ``stat``: its name, CPU time and nice). The stepping thread is found as the
thread that runs the 1 kHz steps: the one that used the most CPU over a second, far
more than any other of an idle node; the main thread's id is the process's; Fast DDS
names its own threads ``dds.*``.
"""

import os
import time

from eha_ros.ros.input_process import OTHER_THREADS_NICE
from ros_helpers import NodeProcess, RosProbe
from sensor_msgs.msg import JointState

CLOCK_TICKS = os.sysconf('SC_CLK_TCK')


def threads(pid):
    """Return ``{tid: (name, cpu_s, nice)}`` of process ``pid`` from ``/proc``."""
    found = {}
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{tid}/stat') as stat:
                text = stat.read()
        except FileNotFoundError:  # ended since the listing
            continue
        name = text[text.index('(') + 1:text.rindex(')')]
        fields = text[text.rindex(')') + 2:].split()  # from field 3 (state) on
        cpu_s = (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime, stime
        found[int(tid)] = (name, cpu_s, int(fields[16]))  # field 19: nice
    return found


def test_the_stepping_and_main_threads_keep_nice_0_the_middlewares_have_the_nodes():
    with NodeProcess('--params-file', 'config/eha.yaml') as node, RosProbe() as probe:
        states = probe.collect(JointState, 'joint_states', qos=1000, raw=True)
        probe.wait_for(lambda: len(states) > 200, 30.0, 'the node publishing')
        pid = node.process.pid
        before = threads(pid)
        time.sleep(1.0)  # the CPU each thread uses in a second of stepping
        after = threads(pid)
        used = {tid: after[tid][1] - before[tid][1] for tid in after if tid in before}
        stepping = max(used, key=used.get)
        others = sorted(used.values())[-2] if len(used) > 1 else 0.0
        assert used[stepping] > 0.05 and used[stepping] > 3 * others, used
        assert after[stepping][2] == 0 and after[pid][2] == 0, after
        middleware = {tid: nice for tid, (name, _, nice) in after.items()
                      if name.startswith('dds.')}
        assert middleware and set(middleware.values()) == {OTHER_THREADS_NICE}, after
        assert stepping not in middleware and pid not in middleware
        assert node.stop() == 0
