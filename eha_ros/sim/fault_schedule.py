"""Fault schedules of an offline run: which fault changes when, and over what ramp.

A spec is ``NAME=VALUE[@TIME_S][~RAMP_S]``: fault ``NAME`` (a field of
``eha_ros.model.faults.Faults``, e.g. ``friction_factor``, ``jam``) takes ``VALUE`` from
model time ``TIME_S`` (default 0), a magnitude moving there linearly over ``RAMP_S``
(default 0: at once; booleans and choices always act at once). Examples::

    friction_factor=3@2.0~5     # from 2.0 s, the friction factor ramps to 3 over 5 s
    jam=true@0.8                # the output jams at 0.8 s
    oscillation_hz=5            # a setting, from the start

An event at time t takes effect at the step that starts at t, step ``round(t/dt)``
(events of one step apply in the order given); ``eha_sim --fault SPEC`` (repeatable) and
a scenario's ``faults:`` list take these specs.
"""

from dataclasses import dataclass
import math
import re
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

from ..model.faults import FAULT_INFO, Faults, HEALTHY, parse_fault_value
from ..model.limits import check_faults
from ..model.parameters import EhaParameters, ParameterError
from ..model.runnable import MODELS

__all__ = ['FaultEvent', 'FaultSchedule', 'FaultScheduleError', 'parse_fault_spec']

_SPEC = re.compile(r'\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*([^@~]*?)\s*(?:@\s*([^@~]*?)\s*)?'
                   r'(?:~\s*([^@~]*?)\s*)?')


class FaultScheduleError(ValueError):
    """A fault spec that cannot be used; the message quotes it and says why."""


@dataclass(frozen=True)
class FaultEvent:
    """Fault ``name`` takes ``value`` from ``time_s`` [s], ramping over ``ramp_s`` [s]."""

    name: str
    value: object
    time_s: float = 0.0
    ramp_s: float = 0.0

    def step(self, dt: float) -> int:
        """Return the index of the model step the event takes effect at, for a step ``dt`` [s]."""
        return round(self.time_s / dt)


def _seconds(spec: str, what: str, text: Optional[str]) -> float:
    """Return ``text`` as a finite time >= 0 [s] (0 when absent), or refuse ``spec``."""
    if text is None:
        return 0.0
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0.0):
        raise FaultScheduleError(f'fault {spec!r}: the {what} must be a finite time >= 0 s '
                                 f'(got {text!r})')
    return value


def parse_fault_spec(spec: str) -> FaultEvent:
    """Return the ``FaultEvent`` of ``NAME=VALUE[@TIME_S][~RAMP_S]``.

    :raises FaultScheduleError: a malformed spec, an unknown fault, a value breaking the
        fault's rule, a negative or non-finite time or ramp.
    """
    if not isinstance(spec, str):
        raise FaultScheduleError(f'fault {spec!r}: must be text NAME=VALUE[@TIME_S][~RAMP_S]')
    match = _SPEC.fullmatch(spec)
    if match is None or not match.group(2):
        raise FaultScheduleError(f'fault {spec!r}: expected NAME=VALUE[@TIME_S][~RAMP_S], '
                                 'e.g. friction_factor=3@2.0~5 or jam=true@0.8')
    name, text, time_text, ramp_text = match.groups()
    if name not in FAULT_INFO:
        raise FaultScheduleError(f'fault {spec!r}: unknown fault {name!r}; faults are '
                                 + ', '.join(FAULT_INFO))
    try:
        value = parse_fault_value(name, text)
    except ParameterError as error:
        raise FaultScheduleError(f'fault {spec!r}: {error}') from None
    ramp_s = _seconds(spec, 'ramp', ramp_text)
    try:
        Faults(ramp_s=ramp_s)
    except ParameterError as error:
        raise FaultScheduleError(f'fault {spec!r}: {error}') from None
    return FaultEvent(name, value, _seconds(spec, 'time', time_text), ramp_s)


class FaultSchedule:
    """The fault events of a run, in time order (ties in the order given)."""

    def __init__(self, events: Iterable[FaultEvent] = ()) -> None:
        """Hold ``events`` sorted by time."""
        self.events: Tuple[FaultEvent, ...] = tuple(sorted(events, key=lambda e: e.time_s))

    @classmethod
    def parse(cls, specs: Sequence[str]) -> 'FaultSchedule':
        """Return the schedule of the specs ``NAME=VALUE[@TIME_S][~RAMP_S]``."""
        return cls(parse_fault_spec(spec) for spec in specs)

    def __bool__(self) -> bool:
        """Return True when the schedule holds an event."""
        return bool(self.events)

    def by_step(self, dt: float) -> Dict[int, List[FaultEvent]]:
        """Return ``{step index: [events taking effect at that step]}`` at step ``dt``."""
        steps: Dict[int, List[FaultEvent]] = {}
        for event in self.events:
            steps.setdefault(event.step(dt), []).append(event)
        return steps

    @staticmethod
    def apply(faults: Faults, events: Sequence[FaultEvent]) -> Faults:
        """Return ``faults`` with ``events`` applied in order (each sets its ramp_s)."""
        for event in events:
            changes = {event.name: event.value}
            if event.name != 'ramp_s':
                changes['ramp_s'] = event.ramp_s
            faults = faults.replace(**changes)
        return faults

    def check(self, model_name: str, params: EhaParameters, dt: float,
              start: Faults = HEALTHY) -> None:
        """Refuse a schedule whose faults the model could not run, before it runs.

        Every set of faults the schedule reaches from ``start`` is checked as
        ``model.faults = ...`` would check it (``limits.check_faults``); ``params`` must
        be runnable at ``dt``.

        :raises FaultScheduleError: naming the first event at fault, with the rule.
        """
        row, _ = MODELS[model_name].checked_row(params, dt)
        faults = start
        for step, events in sorted(self.by_step(dt).items()):
            faults = self.apply(faults, events)
            try:
                check_faults(model_name, faults, params, dt, row)
            except ParameterError as error:
                raise FaultScheduleError(
                    f'fault {events[-1].name} at {events[-1].time_s:g} s (step {step}): '
                    f'{error}') from None
