"""``eha_managed_node``: the ``eha`` node as a managed (lifecycle) node.

Unconfigured until a lifecycle manager (``ros2 lifecycle set /eha configure``,
``eha_scenario --managed``, Nav2's lifecycle manager) drives it through
``/eha/change_state``; everything else as ``eha_node`` (``eha_ros.cli.node``). States
and what each does: docs/node.md.
"""

import sys

from .node import main as node_main

__all__ = ['main']


def main(args=None) -> int:
    """Run the managed node until SIGINT or SIGTERM; return the exit status."""
    return node_main(args, managed=True)


if __name__ == '__main__':
    sys.exit(main())
