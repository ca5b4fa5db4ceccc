"""The ``flight`` run kind: each sample one closed-loop offline flight with its faults.

Each sample flies a flight scenario (``config/flight/scenarios``, without a faults
schedule of its own) with the flight library's offline loop (``flight.loop.fly``:
the law, the seven actuators' fleet and JSBSim in one process), the sample's actuator
parameters and its faults:

- ``<name>`` or ``fault.<field>`` varies every actuator, ``<actuator>.<name>`` and
  ``<actuator>.fault.<field>`` one (``rudder.static_friction_nm``,
  ``left_aileron.fault.jam``); a physical parameter holds from the start;
- the faults of an actuator go in at its onset: ``<actuator>.fault.onset_s`` if varied,
  else ``fault.onset_s``, else 0 (the start); each fault field as one event of that
  actuator's fault schedule (``FaultSchedule``, as a scenario's ``faults`` would write
  ``jam=true@0.5``), ``fault.ramp_s`` the ramp of its magnitudes.

A sample whose parameters or fault schedule the model cannot run, or whose flight
fails or gives a non-finite error, records its error. The metrics are the flight report's
(``flight.report.summary``): the bank and pitch tracking errors, RMS, peak and settled
(the largest over the last second of each hold of the reference), in degrees, judged
against the campaign's ``limits``. One JSBSim aircraft flies one flight at a time, so
a chunk is its samples flown one after the other in one task (each on a freshly
trimmed aircraft).
"""

from dataclasses import dataclass, replace
import math
from typing import Dict, List, Tuple

from .campaign_file import CampaignError, check_distribution
from .run_rows import (actuator_target, all_distributions, base_value, check_onset, checked,
                       judge, Metric, new_row, ONSET, read_limits, resolve, RunKind, Value)
from .sampling import samples
from ..flight.config import FlightConfigError
from ..flight.loop import fly, initial_faults
from ..flight.report import summary
from ..flight.scenario import FlightScenario, load_flight_scenario
from ..model.faults import Faults
from ..model.parameters import EhaParameters, PARAMETER_INFO, ParameterError
from ..sim.fault_schedule import FaultEvent, FaultSchedule, FaultScheduleError

__all__ = ['FLIGHT_METRICS', 'FlightKind']

FLIGHT_METRICS = tuple(f'{axis}_{kind}_error_deg' for axis in ('bank', 'pitch')
                       for kind in ('rms', 'peak', 'settled'))
_RAMP = 'fault.ramp_s'


@dataclass
class _FlightSettings:
    scenario: FlightScenario
    names: Tuple[str, ...]
    params: Tuple[EhaParameters, ...]
    faults: Tuple[Faults, ...]
    limits: Dict[str, object]


def _onset_names(names):
    return {f'{actuator}.{ONSET}': i for i, actuator in enumerate(names)}


class FlightKind(RunKind):
    """A flight scenario flown offline, the sample's parameters and faults at its onsets."""

    name = 'flight'
    keys = ('scenario', 'config', 'limits')

    def load(self, campaign, data):
        """Read the flight scenario and the limits; check every varied name against it."""
        path = campaign.path
        if 'scenario' not in data:
            raise CampaignError(f'{path}: scenario: missing (a flight scenario name or file)')
        try:
            scenario = load_flight_scenario(str(data['scenario']), str(data.get('config') or ''))
        except FlightConfigError as error:
            raise CampaignError(f'{path}: scenario: {error}') from None
        if scenario.faults:
            raise CampaignError(f'{path}: flight scenario {scenario.name}: has a faults '
                                'schedule; a campaign varies its faults itself '
                                f'(<actuator>.fault.<field>, {ONSET})')
        config = scenario.config
        names = tuple(config.actuator_names)
        try:
            faults = tuple(initial_faults(scenario))
        except ParameterError as error:
            raise CampaignError(f'{path}: flight scenario {scenario.name}: {error}') from None
        limits = read_limits(path, data.get('limits'), FLIGHT_METRICS)
        settings = _FlightSettings(scenario, names, tuple(config.actuator_params), faults,
                                   limits)
        self._check_names(campaign, settings)
        return settings

    @staticmethod
    def _check_names(campaign, settings):
        path, names = campaign.path, settings.names
        onsets = _onset_names(names)
        for name, distribution in all_distributions(campaign).items():
            key = ('grid.' if name in campaign.grid else 'vary.') + name
            if name == ONSET or name in onsets:
                check_onset(path, key, distribution, settings.scenario.duration_s,
                            "the flight scenario's duration")
                continue
            indices, own = actuator_target(name, names)
            if indices is None:
                raise CampaignError(
                    f'{path}: {key}: unknown name; a flight campaign varies a physical '
                    'parameter (' + ', '.join(PARAMETER_INFO) + '), fault.<field>, '
                    "either behind an actuator's name (<actuator>.<name>, actuators "
                    + ', '.join(names) + f'), {ONSET} or <actuator>.{ONSET}')
            bases = [base_value(own, settings.params[i], settings.faults[i]) for i in indices]
            check_distribution(path, key, own, distribution, bases)

    def identity(self, campaign):
        """Return the flight config (aircraft, law, actuators), the references, the limits."""
        settings = campaign.settings
        scenario = settings.scenario
        return repr((scenario.config, scenario.duration_s, scenario.bank, scenario.pitch,
                     settings.faults, settings.limits))

    def metrics(self, campaign):
        """Return the bank and pitch tracking errors, with the campaign's limits."""
        return [Metric(name, campaign.settings.limits.get(name)) for name in FLIGHT_METRICS]

    def flight_of(self, campaign, values):
        """Return the ``FlightScenario`` sample ``values`` fly: its parameters and faults.

        :raises ParameterError: the model cannot run a sample's parameters.
        :raises FaultScheduleError: or the faults its schedule reaches.
        """
        settings = campaign.settings
        scenario, names = settings.scenario, settings.names
        config = scenario.config
        distributions = all_distributions(campaign)
        onsets = _onset_names(names)
        physical = [{} for _ in names]
        fault_values = [{} for _ in names]
        for name, value in values.items():
            if name == ONSET or name in onsets:
                continue
            indices, own = actuator_target(name, names)
            for i in indices:
                base = base_value(own, settings.params[i], settings.faults[i])
                target = fault_values[i] if own.startswith('fault.') else physical[i]
                target[own] = resolve(value, distributions[name], base)
        params, schedules = [], {}
        for i, actuator in enumerate(names):
            changed = settings.params[i].replace(**physical[i])
            checked(config.model, config.dt, changed, settings.faults[i])
            params.append(changed)
            onset = float(values.get(f'{actuator}.{ONSET}', values.get(ONSET, 0.0)))
            ramp = float(fault_values[i].pop(_RAMP, 0.0))
            events = [FaultEvent(own[len('fault.'):], value, onset, ramp)
                      for own, value in fault_values[i].items()]
            if events:
                schedule = FaultSchedule(events)
                schedule.check(config.model, changed, config.dt, settings.faults[i])
                schedules[actuator] = schedule
        flown = replace(config, actuator_params=tuple(params))
        return FlightScenario(scenario.name, flown, scenario.duration_s, scenario.bank,
                              scenario.pitch, schedules, scenario.description)

    def run_chunk(self, campaign, start, end):
        """Fly each sample's flight in turn, on a freshly trimmed aircraft each."""
        metrics = self.metrics(campaign)
        rows: List[dict] = []
        for index, values in zip(range(start, end), samples(campaign, start, end)):
            row = new_row(index, values, metrics)
            rows.append(row)
            try:
                flight = self.flight_of(campaign, values)
            except (ParameterError, FaultScheduleError) as error:
                row.update(status='error', error=str(error))
                continue
            try:
                figures = summary(fly(flight))
            except Exception as error:  # the sample's failure, recorded; the others go on
                row.update(status='error', error=f'{type(error).__name__}: {error}')
                continue
            broken = [name for name in FLIGHT_METRICS if not math.isfinite(figures[name])]
            if broken:
                row.update(status='error', error='the flight gave a non-finite '
                           + ', '.join(broken))
                continue
            judge(row, metrics, {name: Value(float(figures[name])) for name in FLIGHT_METRICS})
        return rows
