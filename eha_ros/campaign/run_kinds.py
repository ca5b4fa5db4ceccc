"""What one sample of a campaign runs: a registry of run kinds, one entry each.

A run kind reads its own keys of the campaign file (``load``: checks the varied names
and their distributions against what they vary), names its metrics and their limits
(``metrics``) and runs a chunk of samples (``run_chunk``: as one fleet where the kind
can), returning one row per sample (``run_rows``: the sample, its status and error,
its verdict, the varied values as drawn, each metric and its margin to its limit).

- ``acceptance``: the acceptance test (``eha_characterize`` offline) against a spec,
  of the default actuator or one actuator of a params file; a chunk is one fleet
  playing every sample's sequence in lock-step (``fleet_rig``).
- ``scenario``: a scenario file (``eha_sim --scenario``), every actuator of it; a chunk
  is one fleet of every sample's actuators, faults injected at each sample's onset.
- ``flight`` (``flight_kind``): a flight scenario flown offline (``eha_flight
  --offline``'s loop), each sample's parameters and faults at their onsets; a chunk is
  its samples flown one after the other.
- ``identify`` (``identify_kind``): the identification manoeuvre simulated with each
  sample's degradations and seeded sensor noise, then identified (``eha_identify``);
  a chunk is its samples one after the other.
"""

from dataclasses import dataclass
import os
import time
from typing import Dict, Tuple

import numpy as np

from .campaign_file import CampaignError, check_distribution, physical_or_fault
from .flight_kind import FlightKind
from .identify_kind import IdentifyKind
from .run_rows import (ACTUATOR, actuator_target, all_distributions, apply_changes,
                       base_value, check_onset, checked, judge, Metric, new_row, ONSET,
                       read_limits, resolve, RunKind, Value)
from .sampling import samples
from ..model.actuators import Actuators
from ..model.faults import Faults, HEALTHY
from ..model.fleet import ActuatorFleet
from ..model.outputs import OUTPUTS
from ..model.parameters import EhaParameters, PARAMETER_INFO, ParameterError, preset
from ..sim.characterization_spec import Limit, load_spec, SpecError

__all__ = ['ACTUATOR', 'Metric', 'ONSET', 'RUN_KINDS', 'RunKind']


@dataclass
class _AcceptanceSettings:
    spec: object
    model: str
    dt: float
    names: Tuple[str, ...]
    params: Dict[str, EhaParameters]
    faults: Dict[str, Faults]


class Acceptance(RunKind):
    """The acceptance test against a spec, each sample one actuator of a fleet."""

    name = 'acceptance'
    keys = ('spec', 'sequence', 'params_file', 'preset', 'parameters', 'model', 'dt_s')

    def load(self, campaign, data):
        """Read the spec, the base actuators and check the distributions against them."""
        from ..sim.scenario import read_params_file, ScenarioError
        path = campaign.path
        spec_name = str(data.get('spec', 'default'))
        beside = os.path.join(os.path.dirname(path), spec_name)
        try:
            # A spec path is relative to the campaign file (config/campaigns/specs/...).
            spec = load_spec(beside if os.path.isfile(beside) else spec_name,
                             data.get('sequence') or {})
        except SpecError as error:
            raise CampaignError(f'{path}: spec: {error}') from None
        given, names = {}, ('eha',)
        if data.get('params_file') is not None:
            try:
                _, given = read_params_file(data['params_file'],
                                            os.path.dirname(path))
            except ScenarioError as error:
                raise CampaignError(f'{path}: {error}') from None
            names = tuple(given.get('actuators') or (given.get('joint_name', 'eha'),))
        overrides = data.get('parameters') or {}
        if not isinstance(overrides, dict):
            raise CampaignError(f'{path}: parameters: must be a mapping of name: value')
        unknown = [k for k in overrides if k not in PARAMETER_INFO]
        if unknown:
            raise CampaignError(f'{path}: parameters: unknown parameter {unknown[0]!r}; '
                                f'parameters are {", ".join(PARAMETER_INFO)}')
        model = data.get('model', given.get('model', 'first_order'))
        dt = data.get('dt_s', 1.0 / float(given['rate']) if 'rate' in given else 1.0e-3)
        if model not in ('first_order', 'second_order'):
            raise CampaignError(f'{path}: model: must be first_order or second_order')
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not 0 < dt <= 0.1:
            raise CampaignError(f'{path}: dt_s: must be in (0, 0.1] s (got {dt!r})')
        try:
            if len(names) > 1 or data.get('params_file') is not None:
                actuators = Actuators(names)
                values = {**given, **({'preset': data['preset']} if 'preset' in data else {})}
                values.update({f'{a}.{k}' if actuators.prefixed else k: v
                               for a in names for k, v in overrides.items()})
                params = dict(zip(names, actuators.parameter_sets(
                    actuators.parameter_values(values))))
                faults = dict(zip(names, actuators.fault_sets(values)))
            else:
                params = {'eha': preset(str(data.get('preset', 'reversible')), **overrides)}
                faults = {'eha': HEALTHY}
            for name in names:
                checked(model, float(dt), params[name], faults[name])
        except ParameterError as error:
            raise CampaignError(f'{path}: {error}') from None
        settings = _AcceptanceSettings(spec, model, float(dt), names, params, faults)
        self._check_names(campaign, settings)
        return settings

    def _check_names(self, campaign, settings):
        path = campaign.path
        distributions = all_distributions(campaign)
        tested = list(settings.names)
        if ACTUATOR in distributions:
            chosen = distributions[ACTUATOR]
            if chosen.kind != 'list' or chosen.relative:
                raise CampaignError(f'{path}: {ACTUATOR}: takes a list of actuator names')
            missing = [a for a in chosen.values if a not in settings.names]
            if missing:
                raise CampaignError(f'{path}: {ACTUATOR}: {missing[0]!r} is not an actuator '
                                    f'of the params file ({", ".join(settings.names)})')
            tested = list(dict.fromkeys(chosen.values))
        elif len(settings.names) > 1:
            raise CampaignError(f'{path}: the params file has {len(settings.names)} actuators:'
                                f' vary or grid {ACTUATOR} (a list of them) says which a '
                                'sample tests')
        for name, distribution in distributions.items():
            key = ('grid.' if name in campaign.grid else 'vary.') + name
            if name == ACTUATOR:
                continue
            if name == ONSET:
                raise CampaignError(f'{path}: {key}: an acceptance test injects its faults '
                                    'from the start; fault onsets are for scenario runs')
            if not physical_or_fault(name):
                raise CampaignError(f'{path}: {key}: unknown name; an acceptance campaign '
                                    'varies a physical parameter (' + ', '.join(PARAMETER_INFO)
                                    + '), fault.<field> or actuator')
            bases = [base_value(name, settings.params[a], settings.faults[a]) for a in tested]
            check_distribution(path, key, name, distribution, bases)

    def identity(self, campaign):
        """Return the spec's limits and sequence, the model, the step, the actuators' sets."""
        settings = campaign.settings
        return repr((settings.spec.limits, settings.spec.sequence, settings.model,
                     settings.dt, settings.names, settings.params, settings.faults))

    def metrics(self, campaign):
        """Every figure the spec's sequence measures, with its limit if it has one."""
        from ..sim.characterization import figure_names
        spec = campaign.settings.spec
        return [Metric(name, spec.limits.get(name)) for name in figure_names(spec.sequence)]

    def run_chunk(self, campaign, start, end):
        """Check each sample's sets; play every runnable one in one fleet in lock-step."""
        from ..sim.characterization import run_sequence
        from .fleet_rig import run_sequences
        settings = campaign.settings
        metrics = self.metrics(campaign)
        distributions = all_distributions(campaign)
        rows, runnable = [], []
        for index, values in zip(range(start, end), samples(campaign, start, end)):
            row = new_row(index, values, metrics)
            rows.append(row)
            actuator = values.get(ACTUATOR, settings.names[0])
            params, faults = settings.params[actuator], settings.faults[actuator]
            changes = {name: resolve(value, distributions[name],
                                     base_value(name, params, faults))
                       for name, value in values.items() if name != ACTUATOR}
            try:
                params, faults = apply_changes(params, faults, changes)
                checked(settings.model, settings.dt, params, faults)
            except ParameterError as error:
                row.update(status='error', error=str(error))
                continue
            runnable.append((row, params, faults))
        sequence = settings.spec.sequence
        outcomes = run_sequences(settings.model, settings.dt, [r[1] for r in runnable],
                                 [r[2] for r in runnable],
                                 lambda target: run_sequence(target, sequence))
        for (row, _, _), outcome in zip(runnable, outcomes):
            if isinstance(outcome, Exception):
                row.update(status='error', error=f'{type(outcome).__name__}: {outcome}')
            else:
                judge(row, metrics, outcome.figures)
        return rows


@dataclass
class _ScenarioSettings:
    scenario: object
    names: Tuple[str, ...]
    params: Tuple[EhaParameters, ...]
    faults: Tuple[Faults, ...]
    limits: Dict[str, Limit]


_SCENARIO_METRICS = ('peak_error_rad', 'rms_error_rad', 'final_angle_rad', 'settle_time_s',
                     'overshoot_rad')


class ScenarioRun(RunKind):
    """A scenario file's run, every actuator of it; faults at each sample's onset."""

    name = 'scenario'
    keys = ('scenario', 'limits')

    def load(self, campaign, data):
        """Read the scenario and the limits; check the distributions against its actuators."""
        from ..sim.scenario import load_scenario, ScenarioError
        path = campaign.path
        if 'scenario' not in data:
            raise CampaignError(f'{path}: scenario: missing (a scenario name or file)')
        try:
            scenario = load_scenario(str(data['scenario']))
        except (ScenarioError, FileNotFoundError) as error:
            raise CampaignError(f'{path}: scenario: {error}') from None
        if scenario.faults:
            raise CampaignError(f'{path}: scenario {scenario.name}: has a faults schedule; '
                                'a campaign varies its faults itself (fault.<field>, '
                                f'{ONSET})')
        try:
            params, faults = scenario.parameter_sets(), scenario.fault_sets()
        except ParameterError as error:
            raise CampaignError(f'{path}: scenario {scenario.name}: {error}') from None
        names = scenario.names()
        metric_names = [m.name for m in self._metrics(names)]
        limits = read_limits(
            path, data.get('limits'), metric_names,
            lambda name: [f'{a}.{name}' for a in names] if len(names) > 1
            and name in _SCENARIO_METRICS else [name])
        settings = _ScenarioSettings(scenario, names, params, faults, limits)
        self._check_names(campaign, settings)
        return settings

    def _check_names(self, campaign, settings):
        path = campaign.path
        names = settings.names
        for name, distribution in all_distributions(campaign).items():
            key = ('grid.' if name in campaign.grid else 'vary.') + name
            if name == ONSET:
                check_onset(path, key, distribution, settings.scenario.duration_s,
                            "the scenario's duration")
                continue
            indices, own = actuator_target(name, names)
            if indices is None:
                prefixed = ' (or <actuator>.<name>, actuators ' + ', '.join(names) + ')' \
                    if len(names) > 1 else ''
                raise CampaignError(f'{path}: {key}: unknown name; a scenario campaign varies '
                                    'a physical parameter (' + ', '.join(PARAMETER_INFO)
                                    + f'), fault.<field>{prefixed} or {ONSET}')
            bases = [base_value(own, settings.params[i], settings.faults[i]) for i in indices]
            check_distribution(path, key, own, distribution, bases)

    @staticmethod
    def _metrics(names):
        if len(names) == 1:
            return [Metric(m) for m in _SCENARIO_METRICS]
        return [Metric(f'{a}.{m}') for a in names for m in _SCENARIO_METRICS]

    def identity(self, campaign):
        """Return the scenario's model, step, duration, actuators, sets, profiles, limits."""
        settings = campaign.settings
        scenario = settings.scenario
        return repr((scenario.model, scenario.dt_s, scenario.duration_s, settings.names,
                     settings.params, settings.faults, scenario.profiles(), settings.limits))

    def metrics(self, campaign):
        """Return the tracking metrics of every actuator (prefixed with several), with limits."""
        limits = campaign.settings.limits
        return [Metric(m.name, limits.get(m.name))
                for m in self._metrics(campaign.settings.names)]

    def run_chunk(self, campaign, start, end):
        """Run every runnable sample's actuators in one fleet; faults at their onsets."""
        from ..sim.fleet_simulation import FleetResult
        from ..sim.simulation import run_metrics, step_count
        settings = campaign.settings
        scenario, names = settings.scenario, settings.names
        per = len(names)
        metrics = self.metrics(campaign)
        distributions = all_distributions(campaign)
        rows, runnable = [], []
        for index, values in zip(range(start, end), samples(campaign, start, end)):
            row = new_row(index, values, metrics)
            rows.append(row)
            changes = [{} for _ in names]
            for name, value in values.items():
                if name == ONSET:
                    continue
                indices, own = actuator_target(name, names)
                for i in indices:
                    base = base_value(own, settings.params[i], settings.faults[i])
                    changes[i][own] = resolve(value, distributions[name], base)
            try:
                sets = [apply_changes(settings.params[i], settings.faults[i], changes[i])
                        for i in range(per)]
                for params, faults in sets:
                    checked(scenario.model, scenario.dt_s, params, faults)
            except ParameterError as error:
                row.update(status='error', error=str(error))
                continue
            runnable.append((row, sets, float(values.get(ONSET, 0.0))))
        if not runnable:
            return rows
        fleet = ActuatorFleet(scenario.model, [p for r in runnable for p, _ in r[1]],
                              dt=scenario.dt_s)
        dt = fleet.dt
        steps = step_count(scenario.duration_s, dt)
        column = np.empty((steps, per)), np.empty((steps, per))
        for i, (command, load) in enumerate(scenario.profiles()):
            column[0][:, i] = [command.value(k * dt) for k in range(steps)]
            column[1][:, i] = [load.value(k * dt) for k in range(steps)]
        commands = np.tile(column[0], (1, len(runnable)))
        loads = np.tile(column[1], (1, len(runnable)))
        # The faults of a sample go in at its onset's step: the fleet runs in segments
        # between the onsets (the kernel gives the same bits however a run is cut).
        # As in a scenario's fault schedule: at the step that starts at the onset, never
        # when that is past the run's end.
        onsets = {}
        for j, (_, sets, onset) in enumerate(runnable):
            at = int(round(onset / dt))
            if at < steps:
                onsets.setdefault(at, []).append(j)
        began = time.perf_counter()
        parts, done = [], 0
        for at in sorted(onsets) + [steps]:
            if at > done:
                parts.append(fleet.run(commands[done:at], loads[done:at]))
                done = at
            for j in onsets.get(at, ()):
                for i, (_, faults) in enumerate(runnable[j][1]):
                    if faults != HEALTHY:
                        fleet.set_faults(j * per + i, faults)
        wall = time.perf_counter() - began
        states = {row.name: np.concatenate([getattr(p, row.attribute) for p in parts])
                  for row in OUTPUTS}
        failed = np.concatenate([p.failed for p in parts])
        result = FleetResult([f'{j}.{a}' for j in range(len(runnable)) for a in names],
                             fleet.name, dt, max(fleet.substeps), wall, commands, loads, states)
        for j, (row, _, _) in enumerate(runnable):
            broken = [names[i] for i in range(per) if failed[:, j * per + i].any()]
            if broken:
                row.update(status='error', error='the model gave a non-finite state ('
                           + ', '.join(broken) + ')')
                continue
            figures = {}
            for i, actuator in enumerate(names):
                run = result.result(j * per + i)
                found = run_metrics(run)
                prefix = f'{actuator}.' if per > 1 else ''
                values = {'peak_error_rad': found.peak_error_rad,
                          'rms_error_rad': float(np.sqrt(np.mean((run.command - run.angle)
                                                                 ** 2))),
                          'final_angle_rad': found.final_angle_rad,
                          'settle_time_s': found.settle_time_s,
                          'overshoot_rad': found.overshoot_rad}
                for name, value in values.items():
                    figures[prefix + name] = Value(value)
            judge(row, metrics, figures)
        return rows


RUN_KINDS = {kind.name: kind for kind in (
    Acceptance(), ScenarioRun(), FlightKind(), IdentifyKind())}
