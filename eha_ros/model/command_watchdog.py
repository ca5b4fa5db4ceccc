"""The command watchdog: an actuator whose commands stop goes to a safe state.

The failure of the commanding computer, not of the actuator. ``command_timeout_s``
(0 = off) and ``on_command_loss``: ``hold`` | ``bypass`` | ``center``. It counts model
steps, so that a replay reproduces it exactly: actuator i's timer is the number of steps
done since its last accepted command (or since the start). Before a step runs, an
actuator whose timer has reached ``timeout_steps`` = round(``command_timeout_s``/dt)
(at least 1) enters the safe state:

- ``hold``: its command Com becomes its measured angle at that step (it stays where it is,
  under the loop);
- ``center``: its command becomes 0 rad;
- ``bypass``: its faults get ``bypass`` (the mode valve opens, the surface floats under
  the load against the bypass damping, as a standby actuator does).

The next accepted command for that actuator leaves the safe state (``bypass``: its faults
as they were).

A command counts from when it arrived, not from when the node took it: the node notes
each with the steps done at its arrival (:func:`arrival_steps_done`: the steps done when
taken, less its age in whole steps), so that a backlog taken late does not feed the
timer; one that arrived a timeout ago or more is stale when taken: it does not take an
actuator out of the safe state (its value gives way to the safe state's command), so a
backlog of stale commands leaves the actuator where the watchdog put it, engaged once.
The node (``eha_ros.ros.node``) and replay (``eha_ros.sim.replay``) both step the same
:class:`CommandWatchdog`. No rclpy.
"""

from typing import Iterable, List, Optional

import numpy as np

from .faults import Faults
from .parameters import ParameterError

__all__ = ['ACTIONS', 'arrival_steps_done', 'CommandWatchdog', 'check_watchdog']

ACTIONS = ('hold', 'bypass', 'center')


def check_watchdog(timeout_s: float, action: str) -> None:
    """Refuse a timeout that is not finite and >= 0 [s], or an unknown action.

    :raises ParameterError: naming ``command_timeout_s`` or ``on_command_loss``.
    """
    if not (isinstance(timeout_s, float) and timeout_s >= 0.0 and timeout_s < float('inf')):
        raise ParameterError('command_timeout_s', 'a finite time >= 0 [s] (0: off)',
                             timeout_s)
    if action not in ACTIONS:
        raise ParameterError('on_command_loss', ' | '.join(ACTIONS), action)


def arrival_steps_done(steps_done, age_ns, dt: float):
    """Return the steps done when a message taken at ``steps_done`` arrived ``age_ns`` ago.

    Its age in whole steps of ``dt`` [s] taken off (none for a negative age), never below
    0. Integers or arrays of them (the node takes one message, replay many at once).
    """
    return np.maximum(0, steps_done - np.maximum(age_ns, 0) // round(dt * 1e9))


class CommandWatchdog:
    """The safe state of ``n`` actuators stepped at ``dt`` [s] (see the module)."""

    def __init__(self, n: int, dt: float, timeout_s: float = 0.0, action: str = 'hold') -> None:
        """Start with every actuator commanded at step 0 and none in the safe state."""
        self._dt = dt
        self.last_command = np.zeros(n, dtype=np.int64)  # steps done at each last command
        self.engaged = np.zeros(n, dtype=bool)
        self._faults = [None] * n  # an actuator's own faults while the watchdog bypasses it
        self._safe_command = np.zeros(n)  # each engaged actuator's command in the safe state
        self.configure(timeout_s, action)

    def configure(self, timeout_s: float, action: str) -> None:
        """Set the timeout [s] and the action (from the next step on)."""
        check_watchdog(timeout_s, action)
        self.timeout_s, self.action = timeout_s, action
        self.timeout_steps = max(1, round(timeout_s / self._dt)) if timeout_s > 0.0 else 0

    def commanded(self, actuators: Iterable[int], steps_done: int, fleet,
                  commands: Optional[np.ndarray] = None,
                  taken_steps: Optional[int] = None) -> None:
        """Note accepted commands for ``actuators``; leave the safe state where engaged.

        ``steps_done``: the steps done at the command's arrival; ``taken_steps``: when it
        was taken (default: the same). A command that arrived ``timeout_steps`` or more
        before it was taken is stale: an engaged actuator stays in the safe state, its
        entry of ``commands`` set back to the safe state's command.
        """
        stale = (self.timeout_steps and taken_steps is not None
                 and taken_steps - steps_done >= self.timeout_steps)
        for i in actuators:
            self.last_command[i] = max(self.last_command[i], steps_done)
            if self.engaged[i]:
                if stale:
                    if commands is not None:
                        commands[i] = self._safe_command[i]
                    continue
                self.engaged[i] = False
                if self._faults[i] is not None:
                    fleet.set_faults(i, self._faults[i])
                    self._faults[i] = None

    def next_due(self) -> Optional[int]:
        """Return the steps done at which the next actuator engages, uncommanded until then.

        ``before_step`` of that count engages it. None: off, or every actuator engaged.
        """
        waiting = ~self.engaged
        if not self.timeout_steps or not waiting.any():
            return None
        return int((self.last_command[waiting] + self.timeout_steps).min())

    def before_step(self, steps_done: int, commands: np.ndarray, fleet) -> List[int]:
        """Engage the actuators whose timer ran out before step ``steps_done + 1``.

        Return the actuators engaged now (empty when none: the usual case, cheap).
        """
        if not self.timeout_steps:
            return []
        due = (steps_done - self.last_command >= self.timeout_steps) & ~self.engaged
        if not due.any():
            return []
        return self._engage(np.flatnonzero(due).tolist(), commands, fleet)

    def engage_all(self, commands: np.ndarray, fleet) -> List[int]:
        """Put every actuator not in the safe state in it now (the node deactivated).

        Its action applies whether the timeout is on or off; return the actuators engaged.
        """
        return self._engage(np.flatnonzero(~self.engaged).tolist(), commands, fleet)

    def _engage(self, actuators, commands, fleet):
        for i in actuators:
            self.engaged[i] = True
            if self.action == 'hold':
                commands[i] = fleet.measured_angle[i]
            elif self.action == 'center':
                commands[i] = 0.0
            else:
                self._faults[i] = fleet.faults[i]
                fleet.set_faults(i, self._faults[i].replace(bypass=True))
            self._safe_command[i] = commands[i]
        return actuators

    def restart(self, steps_done: int, fleet) -> None:
        """Start again as at construction, counting from ``steps_done``: none engaged.

        An actuator the watchdog bypasses gets its own faults back.
        """
        for i in np.flatnonzero(self.engaged).tolist():
            if self._faults[i] is not None:
                fleet.set_faults(i, self._faults[i])
                self._faults[i] = None
        self.engaged[:] = False
        self.last_command[:] = steps_done

    def set_faults(self, fleet, i: int, faults: Faults) -> None:
        """Inject ``faults`` in actuator ``i``, keeping the watchdog's bypass while engaged."""
        if self._faults[i] is not None:
            self._faults[i] = faults
            faults = faults.replace(bypass=True)
        fleet.set_faults(i, faults)
