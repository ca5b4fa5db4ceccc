"""The emulator's ``/diagnostics`` content, built from its counters.

Pure functions, no rclpy: each returns ``diagnostic_msgs/DiagnosticStatus`` content as a
dict (``level``, ``name``, ``message``, ``hardware_id``, ``values``) that
``eha_ros.recording.cdr.encode_diagnostic_array`` encodes: ``<node>: timing``,
``<node>: inputs`` and ``<node>: actuator`` (``<node>: actuator <name>`` per actuator of
a node of several), at the levels a diagnostic aggregator expects. Timing's
``clock_state`` is the machine-readable state of the clock lock: ``waiting`` until the
lock is anchored (a sim-time node before its first ``/clock``; a real-time node before
its first tick), then ``locked``; programs that wait for the anchor (``eha_replay
--publish --clock``, the tests) read this value, never the message text. The statuses,
their values and levels: docs/node.md, "Diagnostics"; why a few late ticks are normal:
docs/conventions.md.
"""

__all__ = [
    'OK', 'WARN', 'ERROR', 'STALE', 'LATE_TICK_WARN_FRACTION', 'CLOCK_LOCKED',
    'CLOCK_STATE_KEY', 'CLOCK_WAITING', 'LOSS_COUNTERS',
    'ActuatorCounters', 'Counters', 'InputCounters',
    'actuator_status', 'input_status', 'timing_status',
]

from typing import Dict, Optional, Sequence

from ..recording.status_levels import ERROR, OK, STALE, WARN

LATE_TICK_WARN_FRACTION = 0.10
CLOCK_STATE_KEY = 'clock_state'
CLOCK_WAITING, CLOCK_LOCKED = 'waiting', 'locked'


class Counters:
    """Counters from zero, one per name of a subclass's ``__slots__``."""

    __slots__ = ()

    def __init__(self) -> None:
        """Start with every counter at zero."""
        for name in self.__slots__:
            setattr(self, name, 0)

    def as_dict(self) -> Dict[str, int]:
        """Return ``{counter: value}``."""
        return {name: getattr(self, name) for name in self.__slots__}


class InputCounters(Counters):
    """Inputs since start: accepted and rejected values, messages lost, parameter sets.

    Values: ``commands``, ``loads`` accepted, ``*_rejected`` refused (non-finite, unknown
    name, or a whole message). Messages: ``malformed`` (not a message of the topic's
    type), ``oversized`` (refused on their size, unread), ``lost`` (reported lost by the
    middleware on the way), ``unread_at_shutdown`` (queued when the node stopped),
    ``taken_inactive`` (taken while the managed node was inactive: not applied, not
    recorded).
    """

    __slots__ = ('commands', 'loads', 'commands_rejected', 'loads_rejected', 'malformed',
                 'oversized', 'lost', 'unread_at_shutdown', 'taken_inactive',
                 'parameters_rejected', 'parameters_applied')


# The message counters of InputCounters whose rise in a window makes the inputs WARN.
LOSS_COUNTERS = ('malformed', 'oversized', 'lost')


class ActuatorCounters(Counters):
    """Model steps since start spent on an end stop or in each saturation; failed steps."""

    __slots__ = ('end_stop_steps', 'current_saturated_steps', 'spool_on_stop_steps',
                 'pressure_saturated_steps', 'failed_steps')


def _delta(now, previous, key):
    return now[key] - (previous or {}).get(key, 0)


def _status(level, name, message, hardware_id, values):
    return {'level': level, 'name': name, 'message': message, 'hardware_id': hardware_id,
            'values': [(key, str(value)) for key, value in values]}


def timing_status(node: str, timing: dict, previous: Optional[dict], window_s: float, *,
                  model: str, rate_hz: float, substeps: int, sim_time: bool, started: bool,
                  failed_steps: int = 0, previous_failed_steps: int = 0,
                  model_steps: Optional[int] = None, worst_steps_behind: int = 0,
                  active: bool = True) -> dict:
    """Return the timing status.

    :param node: the node's fully qualified name (status name prefix and hardware id).
    :param timing: ``StepperCounters.as_dict()`` now; ``previous`` the same one window
        earlier (or None at the first report).
    :param window_s: steady-clock seconds between the two.
    :param model: model name; ``rate_hz`` the model rate; ``substeps`` per model step.
    :param sim_time: True when the node follows ``/clock``; ``started`` whether the clock
        lock is anchored (a sim-time node waits for its first ``/clock``).
    :param failed_steps: model steps that raised (non-finite state refused) since start,
        ``previous_failed_steps`` one window earlier.
    :param model_steps: the model's count of steps done (default ``timing['steps']``).
    :param worst_steps_behind: the most steps the model was behind the clock after a tick.
    :param active: False while a managed node is inactive (not stepping).
    """
    if model_steps is not None:
        timing = dict(timing, steps=model_steps)
    ticks = _delta(timing, previous, 'ticks')
    late = _delta(timing, previous, 'late_ticks')
    skipped = _delta(timing, previous, 'skipped_steps')
    jumps = _delta(timing, previous, 'clock_jumps_back')
    failed = failed_steps - previous_failed_steps
    steps = _delta(timing, previous, 'steps')
    tick_rate = ticks / window_s if window_s > 0 else 0.0
    step_rate = steps / window_s if window_s > 0 else 0.0
    if not active:
        level, message = OK, 'inactive: not stepping'
    elif skipped or failed:
        level = ERROR
        message = (f'{skipped} steps skipped (clock leap)' if skipped
                   else f'{failed} model steps failed')
    elif sim_time and not started:
        level, message = WARN, 'waiting for /clock'
    elif jumps:
        level, message = WARN, 'clock jumped back'
    elif ticks and late > LATE_TICK_WARN_FRACTION * ticks:
        level, message = WARN, f'{late} of {ticks} ticks late (caught up)'
    elif sim_time and not steps:
        level, message = OK, 'clock paused'
    else:
        level, message = OK, 'running'
    values = [
        ('model', model), ('clock', 'sim time (/clock)' if sim_time else 'steady'),
        (CLOCK_STATE_KEY, CLOCK_LOCKED if started else CLOCK_WAITING),
        ('rate_hz', rate_hz), ('substeps_per_step', substeps),
        ('tick_rate_hz', f'{tick_rate:.1f}'), ('step_rate_hz', f'{step_rate:.1f}'),
        ('steps', timing['steps']), ('catch_up_steps', timing['catch_up_steps']),
        ('late_ticks', timing['late_ticks']), ('idle_ticks', timing['idle_ticks']),
        ('worst_tick_latency_ms', f'{timing["worst_latency_ns"] * 1e-6:.3f}'),
        ('recent_worst_tick_latency_ms', f'{timing["recent_worst_latency_ns"] * 1e-6:.3f}'),
        ('clock_jumps_back', timing['clock_jumps_back']),
        ('skipped_steps', timing['skipped_steps']), ('failed_steps', failed_steps),
        ('worst_steps_behind', worst_steps_behind),
        ('lifecycle_state', 'active' if active else 'inactive'),
    ]
    return _status(level, f'{node}: timing', message, node, values)


def input_status(node: str, inputs: dict, previous: Optional[dict],
                 unmatched: Sequence[str] = (), wrong_type: Sequence[str] = (),
                 duplicate_nodes: int = 0) -> dict:
    """Return the inputs status from ``InputCounters.as_dict()`` now and a window earlier.

    ``unmatched``: the input publishers whose QoS the subscriptions cannot match (WARN);
    ``wrong_type``: the input publishers of another message type than their topic's
    (WARN); ``duplicate_nodes``: the other nodes in the graph named as this one (WARN).
    """
    rejected = {key: _delta(inputs, previous, key)
                for key in ('commands_rejected', 'loads_rejected', 'parameters_rejected')}
    level, problems = OK, []
    if any(rejected.values()):
        level = WARN
        problems.append('rejected: ' + ', '.join(
            f'{count} {key.split("_")[0]}' for key, count in rejected.items() if count))
    messages = {key: _delta(inputs, previous, key) for key in LOSS_COUNTERS}
    if any(messages.values()):
        level = WARN
        problems.append('messages ' + ', '.join(
            f'{key}: {count}' for key, count in messages.items() if count))
    if unmatched:
        level = WARN
        problems.append(f'{len(unmatched)} publisher(s) cannot connect (QoS)')
    if wrong_type:
        level = WARN
        problems.append(f'{len(wrong_type)} publisher(s) of the wrong message type')
    if duplicate_nodes:
        level = WARN
        problems.append(f'{duplicate_nodes} other node(s) named {node} in the graph')
    values = list(inputs.items()) + [('unmatched_publishers', '; '.join(unmatched)),
                                     ('wrong_type_publishers', '; '.join(wrong_type)),
                                     ('duplicate_nodes', duplicate_nodes)]
    return _status(level, f'{node}: inputs', '; '.join(problems) or 'ok', node, values)


def actuator_status(node: str, counters: dict, *, end_stop: int,
                    current_saturated: int, spool_on_stop: int,
                    pressure_saturated: int, actuator: str = '',
                    faults: Sequence[str] = (), command_lost: str = '') -> dict:
    """Return an actuator's status: the latest step's flags (-1/0/+1) and step counts.

    Named ``<node>: actuator``, or ``<node>: actuator <name>`` for ``actuator`` ``<name>``
    of a node of several. WARN while on a stop, while faults are injected (``faults``:
    their names, listed) or while the command watchdog holds it in its safe state
    (``command_lost``: the action).
    """
    problems = []
    if faults:
        problems.append('faults injected: ' + ', '.join(faults))
    if command_lost:
        problems.append(f'command lost: {command_lost}')
    if end_stop:
        problems.append(f'on {"+" if end_stop > 0 else "-"} end stop')
    level, message = (WARN, '; '.join(problems)) if problems else (OK, 'ok')
    values = [('end_stop', end_stop), ('current_saturated', current_saturated),
              ('spool_on_stop', spool_on_stop), ('pressure_saturated', pressure_saturated),
              ('active_faults', ', '.join(faults)), ('command_lost', command_lost)]
    values += [(key, value) for key, value in counters.items()]
    name = f'{node}: actuator' + (f' {actuator}' if actuator else '')
    return _status(level, name, message, node, values)
