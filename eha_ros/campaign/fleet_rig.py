"""Many acceptance sequences played on one fleet, one kernel call per segment for them all.

The acceptance test (``sim.characterization.run_sequence``) plays one segment at a time
on a target and decides the next from what it measured (the stall trials bisect), so
the samples of a chunk do not play the same inputs. Each sample's sequence runs in a
thread of its own against a ``_SampleTarget``; a driver waits until every sequence
still running has asked for its next segment, then steps the whole fleet over the
shortest of the segments asked (``ActuatorFleet.run``: each actuator with its own
inputs), hands each sample its part and waits again. A sample whose segment is longer
keeps the rest for the next call. Each actuator of the fleet is stepped only by its
own inputs, and the kernel steps each one independently, so a sample gets bit for bit
the record a one-actuator ``ModelTarget`` gives, whatever the chunk and its other
samples. A finished or failed sample's actuator is held at 0 without load while the
others finish: its results are already taken.
"""

import threading
from typing import Callable, List, Optional, Sequence

import numpy as np

from ..model.actuator import InputError
from ..model.faults import Faults, HEALTHY
from ..model.fleet import ActuatorFleet
from ..model.parameters import EhaParameters
from ..sim.characterization_target import Record

__all__ = ['run_sequences']


class _Request:
    """One segment a sample asked for: its inputs, the part played so far, its outcome."""

    def __init__(self, command: np.ndarray, load: np.ndarray) -> None:
        self.command = np.asarray(command, dtype=float)
        self.load = np.asarray(load, dtype=float)
        self.played = 0
        self.parts: List[tuple] = []
        self.error: Optional[BaseException] = None
        self.done = False

    def record(self) -> Record:
        """Return the record of the whole segment (or raise the error that ended it)."""
        if self.error is not None:
            raise self.error
        if not self.parts:
            empty = np.empty(0)
            return Record(empty, empty.copy(), empty.copy())
        return Record(*(np.concatenate(column) for column in zip(*self.parts)))


class _Lockstep:
    """The fleet and the segments its samples wait for, under one condition."""

    def __init__(self, fleet: ActuatorFleet, live: Sequence[int]) -> None:
        self.fleet = fleet
        self.condition = threading.Condition()
        self.pending = {}
        self.live = set(live)

    def play(self, i: int, command: np.ndarray, load: np.ndarray) -> Record:
        """Ask for a segment of actuator ``i``; return its record once it is played.

        :raises InputError: a command or load is not finite (this sample only).
        """
        request = _Request(command, load)
        if request.command.shape != request.load.shape or request.command.ndim != 1:
            raise ValueError('command and load: expected two arrays of one shape')
        if not (np.isfinite(request.command).all() and np.isfinite(request.load).all()):
            raise InputError('commands and loads: must be finite')
        with self.condition:
            if len(request.command):
                self.pending[i] = request
                self.condition.notify_all()
                self.condition.wait_for(lambda: request.done)
        return request.record()

    def finish(self, i: int) -> None:
        """Say that sample ``i``'s sequence ended (its actuator plays no more)."""
        with self.condition:
            self.live.discard(i)
            self.condition.notify_all()

    def drive(self) -> None:
        """Step the fleet whenever every live sample waits, until none is live."""
        with self.condition:
            while True:
                self.condition.wait_for(
                    lambda: all(i in self.pending for i in self.live))
                if not self.live:
                    return
                self._advance()
                self.condition.notify_all()

    def _advance(self) -> None:
        """Run the fleet over the shortest remaining segment; hand out the parts."""
        n = self.fleet.n
        length = min(len(r.command) - r.played for r in self.pending.values())
        commands, loads = np.zeros((length, n)), np.zeros((length, n))
        for i, request in self.pending.items():
            commands[:, i] = request.command[request.played:request.played + length]
            loads[:, i] = request.load[request.played:request.played + length]
        steps = self.fleet.run(commands, loads)  # finite: ``play`` refuses the others
        angle, velocity, effort = steps.angle, steps.velocity, steps.motor_torque
        failed = steps.failed
        first_step = self.fleet.steps - length + 1
        for i in list(self.pending):
            request = self.pending[i]
            if failed[:, i].any():
                step = first_step + int(np.argmax(failed[:, i]))
                request.error = FloatingPointError(
                    f'the model gave a non-finite state at step {step}')
            request.parts.append((angle[:, i].copy(), velocity[:, i].copy(),
                                  effort[:, i].copy()))
            request.played += length
            if request.error is not None or request.played == len(request.command):
                request.done = True
                del self.pending[i]


class _SampleTarget:
    """What one sample's sequence plays on: its actuator of the shared fleet."""

    def __init__(self, lockstep: _Lockstep, i: int, description: str) -> None:
        self._lockstep = lockstep
        self._i = i
        self.dt = lockstep.fleet.dt
        self.description = description

    def timing(self) -> dict:
        """Nothing to report: offline steps are exact."""
        return {}

    def play(self, command_rad: np.ndarray, load_nm: np.ndarray) -> Record:
        """Play one segment on this sample's actuator; return the states after each step."""
        return self._lockstep.play(self._i, command_rad, load_nm)


def run_sequences(model: str, dt: float, params: Sequence[EhaParameters],
                  faults: Sequence[Faults], run: Callable[[object], object]) -> list:
    """Run ``run(target)`` for each actuator of one fleet in lock-step; return the outcomes.

    ``params`` and ``faults``: each sample's sets (already checked). ``run`` is called
    once per sample, in a thread of its own, with that sample's target (``dt``,
    ``description``, ``timing()``, ``play``); the outcome of sample i is what it
    returned, or the exception it raised.
    """
    n = len(params)
    if not n:
        return []
    fleet = ActuatorFleet(model, list(params), dt=dt)
    for i, injected in enumerate(faults):
        if injected != HEALTHY:
            fleet.set_faults(i, injected)
    lockstep = _Lockstep(fleet, range(n))
    description = f'{fleet.name} model offline in a fleet, dt = {fleet.dt:g} s'
    outcomes: list = [None] * n

    def sample(i):
        try:
            outcomes[i] = run(_SampleTarget(lockstep, i, description))
        except Exception as error:  # the sample's failure, recorded; the others go on
            outcomes[i] = error
        finally:
            lockstep.finish(i)

    threads = [threading.Thread(target=sample, args=(i,), daemon=True) for i in range(n)]
    for thread in threads:
        thread.start()
    lockstep.drive()
    for thread in threads:
        thread.join()
    return outcomes
