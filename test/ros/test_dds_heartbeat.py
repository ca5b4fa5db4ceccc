"""The DDS profile's reader response delay is the one Fast DDS applies to a node's readers.

A subscriber process answers heartbeats after the delay its profile sets; this test's
writer (heartbeat 5 ms, ``ros_helpers``) waits for its acknowledgement: with a delay of
0 it comes, with a delay of 30 s it cannot within 3 s.
"""

import os
import subprocess
import sys

from eha_ros.ros.dds_heartbeat import PROFILES_VARIABLE, write_profile
import pytest
from rclpy.duration import Duration
from ros_helpers import node_env, REPO, RosProbe
from std_msgs.msg import Float64

# A subscriber to /acked that spins until killed.
_SUBSCRIBER = """
import rclpy
from std_msgs.msg import Float64
rclpy.init()
node = rclpy.create_node('eha_acknowledging')
node.create_subscription(Float64, '/acked', lambda message: None, 10)
rclpy.spin(node)
"""


@pytest.mark.parametrize('delay_ns, acknowledged', [(0, True), (30_000_000_000, False)])
def test_the_reader_response_delay_decides_when_an_acknowledgement_comes(delay_ns,
                                                                         acknowledged):
    profile = write_profile(100_000_000, delay_ns)
    env = dict(node_env(), **{PROFILES_VARIABLE: profile})
    subscriber = subprocess.Popen([sys.executable, '-c', _SUBSCRIBER], cwd=REPO, env=env,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        with RosProbe() as probe:
            publisher = probe.publisher(Float64, '/acked', timeout_s=30.0)
            # The reader's first acknowledgement after the match (its initial acknack)
            # may come on its own: one sample first, acknowledged or not, then the one
            # whose acknowledgement only a heartbeat's answer can bring.
            publisher.publish(Float64(data=1.0))
            publisher.wait_for_all_acked(Duration(seconds=5))
            publisher.publish(Float64(data=2.0))
            timeout = Duration(seconds=10 if acknowledged else 3)
            assert publisher.wait_for_all_acked(timeout) is acknowledged
    finally:
        subscriber.kill()
        subscriber.wait(10)
        os.unlink(profile)
