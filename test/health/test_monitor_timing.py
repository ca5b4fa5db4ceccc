"""The monitor beside a node whose ticks ran late: the inputs it applied against their stamps.

The data, ``late_inputs.npz``: the ``joint_commands`` an ``eha_node`` took in two healthy
runs of ``test_monitor_node``'s triangle (recorded with the node's ``record_dir``) with
three CPU hogs on the two cores, in which the live monitor reported an oscillation and a
jam: per command its header stamp [ns from the stamp of step 0, the node's steps being
stamped 1 ms apart], the steps the node had done when it took it (the next step is the
first to use it) and its value. The node's steps are regenerated from them with the
model it runs (its replay is bit-identical, test/sim/test_replay.py): step k is given the
last command taken before it.

What the data shows: the node's ticks ran tens of ms late, in bursts, and each late
tick ran the steps due since on the command it had just taken, so a command acted from
steps stamped up to ~50 ms before its own stamp, and one taken after a starved tick
acted 0.2 to 0.9 s after it; a twin placing each command at its stamp then sees residuals of
the triangle's speed times those shifts, coming and going with the bursts. With the
inputs the node reports each step was given (``applied_command``, ``applied_load``) the
twin runs the node's own steps: nothing but rounding is left.
"""

import os

from eha_ros.health.monitor import HealthMonitor, MonitorThresholds
from eha_ros.model.fleet import ActuatorFleet
from eha_ros.recording.status_levels import OK
import numpy as np
import pytest

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'late_inputs.npz')
RUNS = ('load3', 'load4')
DT = 1e-3


def _node_run(run):
    """Return the recorded commands and the node's steps: (stamps [s], values, states).

    ``states``: ``(stamp [s], measured angle, applied command, applied load)`` per step.
    """
    data = np.load(DATA)
    stamps = data[f'{run}_stamp_ns'] * 1e-9
    done, values = data[f'{run}_steps_done'], data[f'{run}_command']
    steps = int(data[f'{run}_steps'])
    commands = np.zeros(steps)
    for taken, value in zip(done, values):  # in the order the node took them
        commands[taken:] = value
    fleet = ActuatorFleet('first_order', n=1, dt=DT)
    after = fleet.run(commands[:, None], np.zeros((steps, 1)))
    states = [getattr(after, name)[:, 0]
              for name in ('measured_angle', 'applied_command', 'applied_load')]
    return stamps, values, (np.arange(1, steps + 1) * DT, *states)


def _monitor(samples, timing_s=None):
    monitor = HealthMonitor(dt=DT)
    for t, command, load, measured in samples:
        monitor.update(t, command, load, measured, timing_s=timing_s)
    return monitor.status()


def _at_stamps(stamps, values, states):
    """Each step with the latest command stamped at or before it (from the first)."""
    t, measured = states[0], states[1]
    held = np.searchsorted(stamps, t + 1e-12, side='right') - 1
    first = int(np.argmax(held >= 0))
    return [(t[k], float(values[held[k]]), 0.0, float(measured[k]))
            for k in range(first, len(t))]


@pytest.mark.parametrize('run', RUNS)
def test_the_node_applied_commands_tens_of_ms_off_their_stamps(run):
    stamps, _, _ = _node_run(run)
    done = np.load(DATA)[f'{run}_steps_done']
    # The first step given each command, against the step its stamp falls in [s].
    shift = (done + 1) * DT - stamps
    timing = MonitorThresholds().command_timing_s
    assert np.percentile(shift, 5) < -10 * timing  # run on steps stamped before it
    assert np.max(shift) > 50 * timing  # taken after a starved tick
    assert np.mean(np.abs(shift) > 2.5 * timing) > 0.2


@pytest.mark.parametrize('run', RUNS)
def test_commands_placed_at_their_stamps_raise_a_false_failure(run):
    # The defect: a healthy actuator, and a monitor that places each command at its
    # stamp reports a failure.
    stamps, values, states = _node_run(run)
    status = _monitor(_at_stamps(stamps, values, states))
    kinds = [kind for kind, _ in status.failures]
    assert 'oscillation' in kinds, status.message


@pytest.mark.parametrize('run', RUNS)
def test_the_inputs_the_node_applied_raise_nothing(run):
    stamps, _, (t, measured, command, load) = _node_run(run)
    first = int(np.searchsorted(t, stamps[0]))
    status = _monitor(zip(t[first:], command[first:], load[first:], measured[first:]),
                      timing_s=0.0)
    assert status.failures == [] and status.level == OK, status.message
    # The twin is the node's model on the node's inputs: only rounding is left.
    assert status.residual_rms_rad < 1e-9, status.residual_rms_rad
