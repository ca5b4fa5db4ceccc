"""SIGINT and SIGTERM as a stop request that a program checks where stopping is safe."""

import signal

__all__ = ['StopRequest', 'StopSignals']


class StopRequest:
    """Catch SIGINT and SIGTERM: each only sets ``requested``.

    Raising ``KeyboardInterrupt`` wherever the signal lands could cut a callback, a
    recorder write or a call into Dask's client in half; the program checks
    ``requested`` (or calls the object) between two pieces of work instead.
    """

    def __init__(self):
        """Install the handlers."""
        self.received = []
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, lambda received, frame: self.received.append(received))

    @property
    def requested(self) -> bool:
        """True once SIGINT or SIGTERM arrived."""
        return bool(self.received)

    def __call__(self) -> bool:
        """Return ``requested``."""
        return self.requested


class StopSignals(StopRequest):
    """Initialise rclpy without its own signal handlers, then catch SIGINT and SIGTERM.

    rclpy's handlers shut the context down from under a running callback (a publish then
    fails, and a SIGTERMed node could exit 1); here both signals only set ``requested``,
    which the program's spin loop checks between two callbacks.
    """

    def __init__(self, args=None):
        """Call ``rclpy.init(args)`` and install the handlers."""
        import rclpy
        from rclpy.signals import SignalHandlerOptions
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        super().__init__()
