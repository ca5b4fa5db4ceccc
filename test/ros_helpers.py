"""Shared helpers for tests that run real rclpy nodes over real DDS, isolated per session.

Importing this module isolates the test process: a ROS_DOMAIN_ID that no other process
holds (see :func:`claim_domain_id`) and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, set in
``os.environ`` before any rclpy context exists, so the in-process probe and every node
subprocess share them. Each pytest-xdist worker is a process of its own and so gets a
domain of its own; so does each concurrent session. Nothing sleeps a fixed time: every
wait is on a condition with a timeout.
"""

import atexit
import ctypes
import fcntl
import os
import signal
import subprocess
import sys
import tempfile
import time

from domain_claims import claim_domain_id
from eha_ros.ros.dds_heartbeat import PROFILES_VARIABLE, write_profile
from eha_ros.ros.message_types import message_class
from rcl_interfaces.srv import GetParameters, SetParameters
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter, parameter_value_to_python

__all__ = ['COMMAND_SENDER', 'DOMAIN_ID', 'INPUT_FLOODER', 'JOINT_COMMAND_FLOODER',
           'NodeProcess', 'RosProbe', 'REPO',
           'STALLING_SUBSCRIBER', 'claim_domain_id', 'clock_locked', 'diagnostic_values',
           'message_class', 'node_env', 'run_bag_in', 'run_module', 'wait_until']

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# A node that subscribes to command and load_torque and hangs at its first command.
STALLING_SUBSCRIBER = os.path.join(REPO, 'test', 'stalling_subscriber.py')
# A node that publishes a constant command at a rate (python command_sender.py VALUE HZ).
COMMAND_SENDER = os.path.join(REPO, 'test', 'command_sender.py')
# command and load_torque as fast as it can (python input_flooder.py SECONDS).
INPUT_FLOODER = os.path.join(REPO, 'test', 'input_flooder.py')
# The largest accepted JointState on joint_commands as fast as it can
# (python joint_command_flooder.py SECONDS).
JOINT_COMMAND_FLOODER = os.path.join(REPO, 'test', 'joint_command_flooder.py')

DOMAIN_ID, _DOMAIN_LOCK = claim_domain_id()
os.environ['ROS_DOMAIN_ID'] = str(DOMAIN_ID)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)

# The probe's writers send a heartbeat every 5 ms instead of Fast DDS's 3 s, so that
# ``Publisher.wait_for_all_acked`` (the proof that an input sits in the node's reader)
# returns within milliseconds. Only the probe gets it: node processes run with defaults.
os.environ[PROFILES_VARIABLE] = write_profile(5_000_000)
atexit.register(os.unlink, os.environ[PROFILES_VARIABLE])


def node_env():
    """Return the environment for a node subprocess: this session's, the repo importable."""
    env = dict(os.environ)
    env.pop(PROFILES_VARIABLE)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (REPO, env.get('PYTHONPATH')) if p)
    env['PYTHONUNBUFFERED'] = '1'
    return env


def run_module(module, *args, timeout_s=60.0):
    """Run ``python -m module args`` to its end, output captured (a CompletedProcess)."""
    return subprocess.run([sys.executable, '-m', module, *map(str, args)], cwd=REPO,
                          env=node_env(), capture_output=True, text=True, timeout=timeout_s)


def run_bag_in(directory, timeout_s=10.0):
    """Wait for the one run (a bag directory, or a file) in ``directory``; return its path."""
    wait_until(lambda: len(os.listdir(directory)) == 1, timeout_s,
               what=f'one run in {directory}')
    return os.path.join(directory, os.listdir(directory)[0])


def wait_until(condition, timeout_s, step=None, what='condition'):
    """Call ``step()`` (default: nothing) until ``condition()`` is true; fail after timeout."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout_s} s waiting for {what}')
        if step is None:
            time.sleep(0.01)
        else:
            step()


_LIBC = ctypes.CDLL(None, use_errno=True)
_PR_SET_PDEATHSIG = 1


def _dies_with(parent_pid):
    """Return a ``preexec_fn`` that has the kernel SIGKILL the child when its parent ends.

    A test process that ends without its cleanup (a timeout, a crash, a SIGKILL) would
    otherwise leave its nodes running on a domain id the next claimer gets.
    """
    def die_with_parent():
        _LIBC.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != parent_pid:  # the parent ended before the prctl
            os._exit(1)
    return die_with_parent


class NodeProcess:
    """A node run as ``sys.executable -m MODULE --ros-args ARGS`` with its output captured."""

    def __init__(self, *ros_args, module='eha_ros.cli.node', args=(), script=None):
        """Start the process (``script``, a path, instead of ``-m module`` if given).

        ``ros_args`` go after ``--ros-args``.
        """
        self._log = tempfile.TemporaryFile(mode='w+')
        # The child shares the file's offset: without O_APPEND its writes land where
        # output() last seeked, at 0, over what it printed before.
        fcntl.fcntl(self._log, fcntl.F_SETFL, fcntl.fcntl(self._log, fcntl.F_GETFL) | os.O_APPEND)
        command = [sys.executable, *((script,) if script else ('-m', module)), *args]
        if module == 'eha_ros.cli.node' and not any(
                str(a).startswith(('record:=', 'record_dir:=')) for a in ros_args):
            # Record only where a test asks: users get record:=true, tests a clean tree.
            ros_args = (*ros_args, '-p', 'record:=false')
        if ros_args:
            command += ['--ros-args', *ros_args]
        self.process = subprocess.Popen(command, cwd=REPO, env=node_env(), stdout=self._log,
                                        stderr=subprocess.STDOUT,
                                        preexec_fn=_dies_with(os.getpid()))

    def output(self):
        """Return everything the process printed so far."""
        self._log.seek(0)
        return self._log.read()

    def wait(self, timeout_s=20.0):
        """Wait for the process to exit; return its status."""
        return self.process.wait(timeout_s)

    def stop(self, sig=signal.SIGINT, timeout_s=10.0):
        """Send ``sig`` and return the exit status."""
        if self.process.poll() is None:
            self.process.send_signal(sig)
        return self.wait(timeout_s)

    def __enter__(self):
        """Use as a context manager: the process never outlives the block."""
        return self

    def __exit__(self, *exc):
        """Kill the process if it is still running; close the log."""
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(10.0)
        self._log.close()


class RosProbe:
    """An in-process rclpy node on its own context: subscribe, publish, call services."""

    def __init__(self, name='probe'):
        """Create the context, node and executor."""
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._clients = {}

    def spin(self, timeout_s=0.01):
        """Process whatever is ready, waiting at most ``timeout_s``."""
        self.executor.spin_once(timeout_sec=timeout_s)

    def wait_for(self, condition, timeout_s=10.0, what='condition'):
        """Spin until ``condition()`` is true; fail after ``timeout_s``."""
        wait_until(condition, timeout_s, self.spin, what)

    def collect(self, msg_type, topic, qos=100, raw=False):
        """Subscribe to ``topic``; return the list that receives every message."""
        received = []
        self.node.create_subscription(msg_type, topic, received.append, qos, raw=raw)
        return received

    def publisher(self, msg_type, topic, qos=10, timeout_s=10.0):
        """Create a publisher and wait until a subscriber matches it."""
        publisher = self.node.create_publisher(msg_type, topic, qos)
        self.wait_for(lambda: publisher.get_subscription_count() > 0, timeout_s,
                      f'a subscriber on {topic}')
        return publisher

    def wait_for_publisher(self, topic, timeout_s=10.0):
        """Wait until some node publishes ``topic``."""
        self.wait_for(lambda: self.node.count_publishers(topic) > 0, timeout_s,
                      f'a publisher on {topic}')

    def client(self, srv_type, service, timeout_s=10.0):
        """Return this probe's client of ``service``, once its responses are known to arrive.

        ``service_is_ready()`` says only that this client found the server; the server may
        not have discovered the client's response reader yet, and a response it sends
        then is lost for good (rmw_fastrtps waits for that match only briefly). So a new
        client first sends an empty request, which changes nothing on any parameter
        service, again each second until one is answered; the client is then kept.
        """
        client = self._clients.get(service)
        if client is not None:
            return client
        client = self.node.create_client(srv_type, service)
        self.wait_for(client.service_is_ready, timeout_s, f'service {service}')
        deadline = time.monotonic() + timeout_s
        while True:
            future = client.call_async(srv_type.Request())
            try:
                self.wait_for(future.done, min(1.0, max(0.0, deadline - time.monotonic())),
                              f'a response from {service}')
                break
            except AssertionError:
                if time.monotonic() >= deadline:
                    raise
        self._clients[service] = client
        return client

    def call(self, srv_type, service, request, timeout_s=10.0):
        """Call ``service`` with ``request`` through :meth:`client`; return the response."""
        future = self.client(srv_type, service, timeout_s).call_async(request)
        self.wait_for(future.done, timeout_s, f'a response from {service}')
        return future.result()

    def set_parameters(self, node, values, timeout_s=10.0):
        """Set ``{name: value}`` on ``node`` one by one; return the SetParametersResults."""
        request = SetParameters.Request()
        request.parameters = [Parameter(name, value=value).to_parameter_msg()
                              for name, value in values.items()]
        return self.call(SetParameters, f'{node}/set_parameters', request, timeout_s).results

    def get_parameters(self, node, names, timeout_s=10.0):
        """Return ``{name: value}`` of ``names`` on ``node``."""
        request = GetParameters.Request(names=list(names))
        response = self.call(GetParameters, f'{node}/get_parameters', request, timeout_s)
        return {name: parameter_value_to_python(value)
                for name, value in zip(names, response.values)}

    def close(self):
        """Destroy the node and shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self):
        """Use as a context manager."""
        return self

    def __exit__(self, *exc):
        """Close on leaving the block."""
        self.close()


def diagnostic_values(array, suffix):
    """Return (level, message, {key: value}) of the status whose name ends with ``suffix``."""
    for status in array.status:
        if status.name.endswith(suffix):
            return (status.level[0] if isinstance(status.level, bytes) else status.level,
                    status.message, {v.key: v.value for v in status.values})
    raise KeyError(suffix)


def clock_locked(array, node=''):
    """Return whether a /diagnostics array says ``node``'s clock lock is anchored.

    Reads the machine-readable ``clock_state`` value of the ``<node>: timing`` status
    (``eha_ros.ros.diagnostics``), never the message text.
    """
    from eha_ros.ros.diagnostics import CLOCK_LOCKED, CLOCK_STATE_KEY
    try:
        _, _, values = diagnostic_values(array, node + ': timing')
    except KeyError:
        return False
    return values.get(CLOCK_STATE_KEY) == CLOCK_LOCKED
