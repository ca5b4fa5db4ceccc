"""Takes: a run file per test case, recorded beside the node's whole run.

A take begins with a reset of the actuators (``model.reset``), so that its file is a run
of its own from the initial conditions, which ``eha_replay`` verifies as it verifies a
whole run. :class:`TakeRecorder` hands a ``RunRecorder`` the node's hooks with the steps
counted from the take's start and the input losses counted from there;
:class:`RecorderTee` hands each hook to the whole run's recorder and the take's.
"""

import collections
import re
from typing import Mapping

from .run_recorder import UNREAD

__all__ = ['check_take_name', 'RecorderTee', 'TakeRecorder']

_TAKE_NAME = re.compile(r'[A-Za-z0-9][A-Za-z0-9_.-]*\Z')


def check_take_name(name: str) -> str:
    """Return ``name`` if it can name a take's bag directory, else raise ``ValueError``."""
    if not _TAKE_NAME.match(name) or name.startswith('..'):
        raise ValueError(f'take name {name!r}: a directory name of letters, digits, _ . - '
                         '(not a path), starting with a letter or digit')
    return name


class TakeRecorder:
    """A recorder's hooks with the steps counted from step ``first_step`` of the node.

    ``losses``: the node's input-loss totals at the take's start, taken off the later
    totals, so that the take reports only its own; ``record_losses`` the same for the
    recorded extras (``record_topics``).
    """

    def __init__(self, recorder, first_step: int, losses: Mapping[str, int],
                 record_losses: Mapping[str, int] = None) -> None:
        """Wrap ``recorder`` (a ``RunRecorder``, started by the caller's ``on_start``)."""
        self.recorder = recorder
        self.first_step = first_step
        self._losses_at_start = collections.Counter(losses)
        self._record_losses_at_start = collections.Counter(record_losses or {})

    @property
    def path(self):
        """The take's bag directory."""
        return self.recorder.path

    @property
    def error(self):
        """The recorder's error, or None."""
        return self.recorder.error

    def on_start(self, info) -> None:
        """Open the take's file with the identity ``info``."""
        self.recorder.on_start(info)

    def on_input(self, role, data, receive_time_ns, step, age_ns=0, clean=UNREAD) -> None:
        """Record an input."""
        self.recorder.on_input(role, data, receive_time_ns, step - self.first_step, age_ns,
                               clean)

    def on_step_failed(self, step, time_ns) -> None:
        """Record a failed step."""
        self.recorder.on_step_failed(step - self.first_step, time_ns)

    def on_steps_done(self, steps, time_ns) -> None:
        """Take the step count."""
        self.recorder.on_steps_done(steps - self.first_step, time_ns)

    def on_step(self, step, time_ns, payloads) -> None:
        """Record a step's outputs."""
        self.recorder.on_step(step - self.first_step, time_ns, payloads)

    def on_diagnostics(self, data, time_ns, step) -> None:
        """Record a /diagnostics message."""
        self.recorder.on_diagnostics(data, time_ns, step - self.first_step)

    def on_parameters(self, changes, time_ns, step) -> None:
        """Record parameter changes."""
        self.recorder.on_parameters(changes, time_ns, step - self.first_step)

    def on_event(self, kind, time_ns, step) -> None:
        """Record a reset or transition."""
        self.recorder.on_event(kind, time_ns, step - self.first_step)

    def on_input_losses(self, totals, time_ns, step) -> None:
        """Record the losses since the take began."""
        self.recorder.on_input_losses(_since(totals, self._losses_at_start), time_ns,
                                      step - self.first_step)

    def on_record_message(self, topic, data, receive_time_ns, age_ns=0) -> None:
        """Record a message of a recorded extra."""
        self.recorder.on_record_message(topic, data, receive_time_ns, age_ns)

    def on_record_losses(self, totals, time_ns, step) -> None:
        """Record the recorded extras' losses since the take began."""
        self.recorder.on_record_losses(_since(totals, self._record_losses_at_start), time_ns,
                                       step - self.first_step)

    def close(self) -> None:
        """Close the take's file."""
        self.recorder.close()

    def diagnostic_status(self):
        """Return the recorder's status (``RunRecorder.diagnostic_status``)."""
        return self.recorder.diagnostic_status()


def _since(totals, at_start):
    """Return the non-zero ``totals`` less ``at_start`` (a ``Counter``)."""
    own = collections.Counter(totals)
    own.subtract(at_start)
    return {key: count for key, count in own.items() if count > 0}


class RecorderTee:
    """The whole run's recorder and a take's, each hook handed to both in that order."""

    def __init__(self, run, take) -> None:
        """Hand the hooks to ``run`` (the whole run's, or None) and ``take``."""
        self.run, self.take = run, take
        self._all = [r for r in (run, take) if r is not None]

    def _each(name):  # noqa: N805 (builds the methods below)
        def hook(self, *args, **kwargs):
            for recorder in self._all:
                getattr(recorder, name)(*args, **kwargs)
        hook.__name__ = name
        hook.__doc__ = f'Hand ``{name}`` to each recorder.'
        return hook

    on_input = _each('on_input')
    on_step_failed = _each('on_step_failed')
    on_steps_done = _each('on_steps_done')
    on_step = _each('on_step')
    on_diagnostics = _each('on_diagnostics')
    on_parameters = _each('on_parameters')
    on_event = _each('on_event')
    on_input_losses = _each('on_input_losses')
    on_record_message = _each('on_record_message')
    on_record_losses = _each('on_record_losses')
    del _each

    def diagnostic_status(self):
        """Return the whole run's recorder's status (the take's without a whole run)."""
        recorder = self.run if self.run is not None else self.take
        return recorder.diagnostic_status()
