"""The ``identify`` run kind: identification's accuracy, each sample one truth run fitted.

Each sample simulates a scenario (``config/scenarios``, default the identification
manoeuvre ``identification``; one actuator, no faults schedule of its own) offline as
``eha_sim --csv`` does, with the sample's degradations injected at its onset
(``fault.onset_s``, default 0: from the start) and the catalogue's sensor noise
(``fault.sensor_noise_rad`` of ``sensor_noise_rad``, default 1e-4 rad), seeded from the
campaign's seed and the sample's index alone
(``numpy.random.SeedSequence([seed, index])``'s first 32-bit word). The run is written
as that CSV and identified from the file alone (``health.identification.identify``,
as ``eha_identify`` runs it, with the scenario's nominal parameters); a physical
parameter varied is the truth actuator's, which the identification does not know.

The varied faults are the degradations identification estimates
(``identification.SEARCH``, a jam, a stuck spool), as ``fault.<field>`` (at
``fault.onset_s``) or as ``degradation``: a list of cases, each one or more fault specs
``NAME=VALUE[@TIME_S]`` joined by commas (``friction_factor=2.0``,
``jam=true@8,backlash_rad=3e-3``), the way an accuracy study lists its cases (a grid of
them gives the report's pass rate per case). The metrics of each sample: every
estimate (``estimate.<name>``, a discrete fault 1 or 0), its error against the truth
(``error.<name>``, estimate - truth, in the catalogue's units) and whether its verdict is
right (``verdict_right.<name>``, 1 or 0, limited to >= 1: a sample passes when every
verdict is right, ``failed_items`` names the wrong ones; ``verdicts.expected_verdicts``
says which are right); ``relative_error``, the largest relative error of the injected
continuous degradations (|estimate - truth| / |truth|; 0 when none is injected, the
healthy actuator or a discrete fault alone); ``residual_rms_rad``, the fit's residual.
The campaign's ``limits`` may limit any of them but the verdicts. A chunk is its
samples run one after the other (each fit is a search of fleets of its own).
"""

from dataclasses import dataclass
import math
import os
import tempfile
from typing import Dict, List, Tuple

import numpy as np

from .campaign_file import CampaignError, check_distribution
from .run_rows import (all_distributions, apply_changes, base_value, check_onset, checked,
                       judge, Metric, new_row, ONSET, read_limits, resolve, RunKind, Value)
from .sampling import samples
from ..health.identification import DISCRETE, SEARCH
from ..health.verdicts import expected_verdicts, HEALTHY_VALUES
from ..model.faults import FAULT_RANGES, Faults, HEALTHY
from ..model.parameters import PARAMETER_INFO, ParameterError
from ..sim.characterization_spec import Limit
from ..sim.fault_schedule import (FaultEvent, FaultSchedule, FaultScheduleError,
                                  parse_fault_spec)

__all__ = ['DEFAULT_NOISE_RAD', 'IdentifyKind', 'noise_seed']

DEFAULT_SCENARIO = 'identification'
DEFAULT_NOISE_RAD = 1e-4
IDENTIFIED = tuple(SEARCH) + DISCRETE
DEGRADATION = 'degradation'
_RIGHT = Limit(1.0, None)


def noise_seed(seed: int, index: int) -> int:
    """Return the sensor noise's seed of sample ``index`` of a campaign seeded ``seed``."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


@dataclass
class _IdentifySettings:
    scenario: object
    noise_rad: float
    optimiser: str
    limits: Dict[str, Limit]


def _metric_names():
    names = [f'estimate.{name}' for name in IDENTIFIED]
    names += [f'error.{name}' for name in IDENTIFIED]
    return names + ['relative_error', 'residual_rms_rad']


class IdentifyKind(RunKind):
    """A truth run with the sample's degradations, identified from its CSV alone."""

    name = 'identify'
    keys = ('scenario', 'sensor_noise_rad', 'optimiser', 'limits')

    def load(self, campaign, data):
        """Read the scenario, the noise, the optimiser, the limits; check the varied names."""
        from ..sim.scenario import load_scenario, ScenarioError
        path = campaign.path
        try:
            scenario = load_scenario(str(data.get('scenario', DEFAULT_SCENARIO)))
        except (ScenarioError, FileNotFoundError) as error:
            raise CampaignError(f'{path}: scenario: {error}') from None
        if len(scenario.names()) != 1:
            raise CampaignError(f'{path}: scenario {scenario.name}: has '
                                f'{len(scenario.names())} actuators; identification '
                                'takes a run of one')
        if scenario.faults:
            raise CampaignError(f'{path}: scenario {scenario.name}: has a faults schedule; '
                                'a campaign injects its degradations itself (fault.<field>, '
                                f'{ONSET})')
        noise = data.get('sensor_noise_rad', DEFAULT_NOISE_RAD)
        low, high = FAULT_RANGES['sensor_noise_rad'][:2]
        if isinstance(noise, bool) or not isinstance(noise, (int, float)) or \
                not low <= noise <= high:
            raise CampaignError(f'{path}: sensor_noise_rad: must be a number in '
                                f'[{low:g}, {high:g}] rad (got {noise!r})')
        optimiser = data.get('optimiser', 'cma')
        if optimiser not in ('cma', 'de'):
            raise CampaignError(f'{path}: optimiser: must be cma or de (got {optimiser!r})')
        limits = read_limits(path, data.get('limits'), _metric_names())
        settings = _IdentifySettings(scenario, float(noise), str(optimiser), limits)
        self._check_names(campaign, settings)
        return settings

    @staticmethod
    def _check_names(campaign, settings):
        path = campaign.path
        scenario = settings.scenario
        params = scenario.params()
        for name, distribution in all_distributions(campaign).items():
            key = ('grid.' if name in campaign.grid else 'vary.') + name
            if name == ONSET:
                check_onset(path, key, distribution, scenario.duration_s,
                            "the scenario's duration")
                continue
            if name == DEGRADATION:
                if distribution.kind != 'list' or distribution.relative:
                    raise CampaignError(f'{path}: {key}: takes a list of cases '
                                        '(NAME=VALUE[@TIME_S], joined by commas)')
                for case in distribution.values:
                    try:
                        _case_events(case, scenario, params)
                    except (FaultScheduleError, ParameterError) as error:
                        raise CampaignError(f'{path}: {key}: {error}') from None
                continue
            fault = name[len('fault.'):] if name.startswith('fault.') else None
            if fault in ('sensor_noise_rad', 'seed'):
                raise CampaignError(f"{path}: {key}: the sensor noise is the campaign's "
                                    "sensor_noise_rad, seeded from each sample's index")
            if fault not in IDENTIFIED and name not in PARAMETER_INFO:
                raise CampaignError(
                    f'{path}: {key}: not a name an identify campaign varies: the '
                    'degradations identified (' + ', '.join(f'fault.{n}' for n in IDENTIFIED)
                    + f'), {DEGRADATION}, {ONSET} or a physical parameter of the truth actuator ('
                    + ', '.join(PARAMETER_INFO) + ')')
            check_distribution(path, key, name, distribution,
                               [base_value(name, params, HEALTHY)])

    def identity(self, campaign):
        """Return the scenario (model, step, duration, parameters, profiles), the settings."""
        settings = campaign.settings
        scenario = settings.scenario
        return repr((scenario.model, scenario.dt_s, scenario.duration_s, scenario.params(),
                     scenario.profiles(), settings.noise_rad, settings.optimiser,
                     settings.limits))

    def metrics(self, campaign):
        """Return the estimates, their errors, the verdicts right (limited) and the residual."""
        limits = campaign.settings.limits
        names = _metric_names()
        found = [Metric(name, limits.get(name)) for name in names[:-2]]
        found += [Metric(f'verdict_right.{name}', _RIGHT) for name in HEALTHY_VALUES]
        return found + [Metric(name, limits.get(name)) for name in names[-2:]]

    def truth(self, campaign, index, values) -> Tuple[object, Dict[str, object], list]:
        """Return (the truth's parameters, the injected degradations, the fault specs).

        :raises ParameterError: the model cannot run the sample's parameters.
        """
        scenario = campaign.settings.scenario
        distributions = all_distributions(campaign)
        base = scenario.params()
        changes = {name: resolve(value, distributions[name], base_value(name, base, HEALTHY))
                   for name, value in values.items() if name not in (ONSET, DEGRADATION)}
        params, faults = apply_changes(base, HEALTHY, changes)
        checked(scenario.model, scenario.dt_s, params, HEALTHY)
        onset = float(values.get(ONSET, 0.0))
        events = _case_events(values[DEGRADATION], scenario, params) \
            if DEGRADATION in values else []
        events += [FaultEvent(name[len('fault.'):], value, onset)
                   for name, value in changes.items() if name.startswith('fault.')]
        injected = {}
        for event in events:
            injected[event.name] = event.value
        injected = {name: value for name, value in injected.items()
                    if value != HEALTHY_VALUES[name]}
        events += [FaultEvent('sensor_noise_rad', campaign.settings.noise_rad),
                   FaultEvent('seed', noise_seed(campaign.seed, index))]
        return params, injected, events

    def run_chunk(self, campaign, start, end):
        """Simulate, write and identify each sample's run in turn."""
        from .. import make_model
        from ..health.identification import identify
        from ..health.measured import read_measured
        from ..sim.simulation import simulate
        settings = campaign.settings
        scenario = settings.scenario
        metrics = self.metrics(campaign)
        rows: List[dict] = []
        with tempfile.TemporaryDirectory(prefix='eha-identify-') as directory:
            path = os.path.join(directory, 'truth.csv')
            for index, values in zip(range(start, end), samples(campaign, start, end)):
                row = new_row(index, values, metrics)
                rows.append(row)
                try:
                    params, injected, events = self.truth(campaign, index, values)
                    schedule = FaultSchedule(events)
                    schedule.check(scenario.model, params, scenario.dt_s)
                except (ParameterError, FaultScheduleError) as error:
                    row.update(status='error', error=str(error))
                    continue
                try:
                    model = make_model(scenario.model, params, scenario.dt_s)
                    simulate(model, scenario.command, scenario.load, scenario.duration_s,
                             schedule).write_csv(path)
                    result = identify(read_measured(path, scenario.params()),
                                      optimiser=settings.optimiser, model=scenario.model)
                except Exception as error:  # the sample's failure, recorded; others go on
                    row.update(status='error', error=f'{type(error).__name__}: {error}')
                    continue
                judge(row, metrics, _figures(result, injected))
        return rows


def _case_events(case, scenario, params) -> list:
    """Return the fault events of a ``degradation`` case (specs joined by commas).

    :raises FaultScheduleError: a spec that does not parse, a fault not identified or
        timed past the scenario's end, or faults the model cannot run.
    """
    events = [parse_fault_spec(spec.strip()) for spec in str(case).split(',')]
    for event in events:
        if event.name not in IDENTIFIED:
            raise FaultScheduleError(f'{case!r}: {event.name} is not a degradation '
                                     'identification estimates (' + ', '.join(IDENTIFIED)
                                     + ')')
        if event.ramp_s or not event.time_s < scenario.duration_s:
            raise FaultScheduleError(f'{case!r}: {event.name}: a case is injected at '
                                     f'once within the run (in [0, {scenario.duration_s:g})'
                                     ' s, no ramp)')
    FaultSchedule(events).check(scenario.model, params, scenario.dt_s)
    return events


def _figures(result, injected) -> Dict[str, Value]:
    """Return the row's figures of an ``Identification`` against the ``injected`` truth."""
    truth = Faults(**injected)
    right = expected_verdicts(injected)
    figures, relative = {}, [0.0]
    for name in IDENTIFIED:
        estimate, true = float(result.estimates[name]['value']), float(getattr(truth, name))
        figures[f'estimate.{name}'] = Value(estimate)
        figures[f'error.{name}'] = Value(estimate - true)
        if name in injected and name in SEARCH:
            relative.append(abs(estimate - true) / (abs(true) or 1.0))
    figures['relative_error'] = Value(max(relative))
    for name, verdicts in right.items():
        figures[f'verdict_right.{name}'] = Value(
            1.0 if result.verdicts[name]['verdict'] in verdicts else 0.0)
    rms = result.residual['measured_angle']['rms']
    figures['residual_rms_rad'] = Value(rms if math.isfinite(rms) else None)
    return figures
