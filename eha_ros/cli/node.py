"""``eha_node``: run the ``eha`` emulator node until SIGINT or SIGTERM, recording the run.

Run as ``eha_node --ros-args --params-file config/eha.yaml`` (``ros2 run eha_ros eha_node``).
Topics, parameters and QoS: the README; the node itself: ``eha_ros.ros.node``.
"""

import os
import sys

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from .stop_signals import StopSignals
from ..model.parameters import ParameterError
from ..recording.run_recorder import run_file_path, RunRecorder
from ..ros.node import EhaNode, SPIN_TIMEOUT_S

__all__ = ['main']


def _record(node: EhaNode) -> None:
    """Attach a recorder writing this run to a new file in ``record_dir`` (made if missing).

    A directory that cannot be created is logged here with its reason; the file then
    cannot be created either, which the recorder reports (logging ERROR on
    /diagnostics, logged here too). The emulation runs either way.
    """
    directory = node.get_parameter('record_dir').value
    try:
        os.makedirs(directory, exist_ok=True)
    except OSError as error:
        node.get_logger().error(f'cannot create record_dir {directory}: '
                                f'{error.strerror or error}')
    recorder = RunRecorder(run_file_path(directory, node.get_fully_qualified_name()))
    node.attach_recorder(recorder)
    if recorder.error is None:
        node.get_logger().info(f'recording the run to {recorder.path}')
    else:
        node.get_logger().error(f'not recording: {recorder.error}')


def main(args=None) -> int:
    """Run the ``eha`` node until SIGINT or SIGTERM; return the exit status."""
    stop = StopSignals(args)
    node = None
    try:
        node = EhaNode()
        if node.get_parameter('record').value:
            _record(node)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.requested and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    except (ParameterError, ParameterException) as error:
        print(f'eha_node: invalid start-up parameter: {error}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # a stop (Ctrl-C before the handlers, or rclpy shut down): exit 0 below
    finally:
        if node is not None:
            node.close_recorder()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
