"""Scenario files: a repeatable run described in YAML.

Keys (all optional but ``command``)::

    description: text
    model: first_order | second_order        # default first_order
    preset: reversible | irreversible        # default reversible
    parameters: {NAME: VALUE, ...}           # EhaParameters overrides, SI
    duration_s: 1.5                          # run length [s]
    dt_s: 0.001                              # model step [s]
    command: step:20deg@0                    # profile text, see eha_ros.sim.profiles
    load: sine:10,2@0.5                      # profile text, N*m; default const:0
    faults: [jam=true@0.8, friction_factor=3@0.2~0.5]   # fault specs, see fault_schedule
"""

from dataclasses import dataclass, field
import math
import os

import yaml

from .config_files import scenario_path
from .fault_schedule import FaultSchedule, FaultScheduleError
from .profiles import parse_profile, Profile, ProfileError
from ..model.parameters import EhaParameters, ParameterError, preset as make_preset, PRESETS

__all__ = ['Scenario', 'ScenarioError', 'load_scenario']

_KEYS = ('description', 'model', 'preset', 'parameters', 'duration_s', 'dt_s', 'command',
         'load', 'faults')
MODELS = ('first_order', 'second_order')


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message names the file and the key."""


@dataclass
class Scenario:
    """One repeatable run: model, parameters, duration, step, input profiles and faults."""

    name: str
    command: Profile
    load: Profile = field(default_factory=lambda: parse_profile('const:0'))
    model: str = 'first_order'
    preset: str = 'reversible'
    parameters: dict = field(default_factory=dict)
    duration_s: float = 1.5
    dt_s: float = 1.0e-3
    description: str = ''
    faults: FaultSchedule = field(default_factory=FaultSchedule)

    def params(self) -> EhaParameters:
        """Return the ``EhaParameters`` of this scenario (preset, then overrides)."""
        return make_preset(self.preset, **self.parameters)


def load_scenario(name_or_path: str) -> Scenario:
    """Read a scenario file (a path, or a name in config/scenarios); validate it whole."""
    path = scenario_path(name_or_path)
    name = os.path.splitext(os.path.basename(path))[0]
    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except yaml.YAMLError as error:
        raise ScenarioError(f'{path}: not valid YAML: {error}') from None
    if not isinstance(data, dict):
        raise ScenarioError(f'{path}: expected a mapping of {", ".join(_KEYS)}')
    unknown = sorted(set(data) - set(_KEYS))
    if unknown:
        raise ScenarioError(f'{path}: unknown key {unknown[0]!r}; keys are {", ".join(_KEYS)}')
    if 'command' not in data:
        raise ScenarioError(f'{path}: the command profile is missing')
    try:
        scenario = Scenario(
            name=name, command=parse_profile(data['command']),
            load=parse_profile(data.get('load', 'const:0')),
            model=data.get('model', 'first_order'), preset=data.get('preset', 'reversible'),
            parameters=dict(data.get('parameters') or {}),
            duration_s=float(data.get('duration_s', 1.5)), dt_s=float(data.get('dt_s', 1e-3)),
            description=str(data.get('description', '')),
            faults=_faults(data.get('faults')))
    except (ProfileError, TypeError, ValueError) as error:
        raise ScenarioError(f'{path}: {error}') from None
    if scenario.model not in MODELS:
        raise ScenarioError(f'{path}: model must be one of {", ".join(MODELS)}')
    if scenario.preset not in PRESETS:
        raise ScenarioError(f'{path}: preset must be one of {", ".join(PRESETS)}')
    if not (math.isfinite(scenario.duration_s) and scenario.duration_s > 0.0):
        raise ScenarioError(f'{path}: duration_s must be > 0')
    if not (math.isfinite(scenario.dt_s) and 0.0 < scenario.dt_s <= 1.0):
        raise ScenarioError(f'{path}: dt_s must be in (0, 1] s')
    try:
        scenario.faults.check(scenario.model, scenario.params(), scenario.dt_s)
    except (ParameterError, FaultScheduleError) as error:
        raise ScenarioError(f'{path}: {error}') from None
    return scenario


def _faults(specs) -> FaultSchedule:
    """Return the ``FaultSchedule`` of a scenario's ``faults:`` list (None: no fault)."""
    if specs is None:
        return FaultSchedule()
    if not isinstance(specs, list):
        raise FaultScheduleError('faults: must be a list of NAME=VALUE[@TIME_S][~RAMP_S]')
    return FaultSchedule.parse(specs)
