"""The eha node's threads: its stepping thread keeps its priority, the others yield to it.

A real ``eha_node`` in real time; its threads read from ``/proc/<pid>/task`` (each
thread's ``stat``: its name, CPU time and nice). The stepping thread is found as the
thread that runs the 1 kHz steps: the one that used the most CPU over a second, far
more than any other of an idle node.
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


def test_the_stepping_thread_keeps_nice_0_and_every_other_thread_has_the_nodes_nice():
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
        assert after[stepping][2] == 0, after
        nices = {tid: nice for tid, (_, _, nice) in after.items() if tid != stepping}
        assert nices and all(nice == OTHER_THREADS_NICE for nice in nices.values()), after
        # Among them the middleware's own threads (Fast DDS names them dds.*).
        assert any(name.startswith('dds.') for name, _, _ in after.values()), after
        assert node.stop() == 0
