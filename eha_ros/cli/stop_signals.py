"""SIGINT and SIGTERM as a stop request that a spin loop checks between two callbacks."""

import signal

import rclpy
from rclpy.signals import SignalHandlerOptions

__all__ = ['StopSignals']


class StopSignals:
    """Initialise rclpy without its own signal handlers and catch SIGINT and SIGTERM.

    rclpy's handlers shut the context down from under a running callback (a publish then
    fails, and a SIGTERMed node could exit 1); here both signals only set ``requested``,
    which the program's spin loop checks between two callbacks, so no callback, and no
    recorder write, is cut in half.
    """

    def __init__(self, args=None):
        """Call ``rclpy.init(args)`` and install the handlers."""
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        self.received = []
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, lambda received, frame: self.received.append(received))

    @property
    def requested(self) -> bool:
        """True once SIGINT or SIGTERM arrived."""
        return bool(self.received)
