"""The levels of a status report: diagnostic_msgs/DiagnosticStatus's, as integers.

The recorder reports its health at these levels, and the node publishes them, and its
own, on ``/diagnostics`` (``eha_ros.ros.diagnostics``).
"""

__all__ = ['ERROR', 'OK', 'STALE', 'WARN']

OK, WARN, ERROR, STALE = 0, 1, 2, 3
