"""A node on a context and executor of its own, for the programs that drive the emulator.

The replay player and the live characterisation target each run one beside the
program's other work; an optional short writer heartbeat (``dds_heartbeat``) makes their
waits for acknowledgements take milliseconds instead of seconds.
"""

import os
from typing import Callable, Optional, Type

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from .dds_heartbeat import PROFILES_VARIABLE, write_profile
from .spin_until import spin_until

__all__ = ['PrivateNode']


class PrivateNode:
    """``node`` and ``executor`` on their own rclpy context; :meth:`close` ends all three.

    :param name: the node name.
    :param heartbeat_ns: the writer heartbeat period [ns] of this process's Fast DDS
        writers, unless a profile is already set in the environment (None: the default).
    """

    def __init__(self, name: str, heartbeat_ns: Optional[int] = None) -> None:
        """Set the heartbeat profile if asked, then create the context, node and executor."""
        self._profile = None
        if heartbeat_ns is not None and PROFILES_VARIABLE not in os.environ:
            self._profile = write_profile(heartbeat_ns)
            os.environ[PROFILES_VARIABLE] = self._profile
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, condition: Callable[[], bool], timeout_s: float, what: str, *,
                   retry: Optional[Callable[[], None]] = None, spin_s: float = 0.005,
                   error: Type[Exception] = TimeoutError) -> None:
        """Spin until ``condition()``, as :func:`spin_until.spin_until` does."""
        spin_until(self.executor, condition, timeout_s, what, retry=retry, spin_s=spin_s,
                   error=error)

    def close(self) -> None:
        """Destroy the node and the context; remove the heartbeat profile this one set."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        if self._profile is not None:
            os.environ.pop(PROFILES_VARIABLE, None)
            os.unlink(self._profile)
            self._profile = None
