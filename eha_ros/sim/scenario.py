"""Scenario files: a repeatable run described in YAML (``load_scenario``).

The keys, the bundled scenarios and how a ``params_file`` gives the actuators and their
parameters: docs/cli.md, "Scenario files". Every key is optional but ``command``, which a
scenario listing ``actuators`` may leave out when every actuator has its own. A scenario
of several actuators runs them together, as one node of them (``eha_ros.actuators``),
with the parameters the node started with ``--params-file FILE -p ...`` would compute; it
may give profiles to a subset of a params file's actuators, and naming one the file does
not have is an error. ``faults`` need a one-actuator scenario. A scenario without
``actuators`` and without a file listing them is a one-actuator scenario:
``Scenario.actuators == ()``.
"""

from dataclasses import dataclass, field
import math
import os
from typing import Dict, Mapping, Tuple

import yaml

from .config_files import config_dir, ConfigFileError, read_yaml, scenario_path
from .fault_schedule import FaultSchedule, FaultScheduleError
from .profiles import parse_profile, Profile, ProfileError
from ..model.actuators import Actuators
from ..model.faults import Faults
from ..model.parameters import (EhaParameters, PARAMETER_INFO, ParameterError,
                                preset as make_preset, PRESETS)

__all__ = ['check_parameter_names', 'load_scenario', 'read_params_file', 'Scenario',
           'ScenarioActuator', 'ScenarioError']

_KEYS = ('description', 'model', 'preset', 'parameters', 'duration_s', 'dt_s', 'command',
         'load', 'faults', 'params_file', 'actuators')
_ACTUATOR_KEYS = ('command', 'load', 'preset', 'parameters')
MODELS = ('first_order', 'second_order')
# The sections of a params file the node ``eha`` reads, in the order they apply.
_SECTIONS = ('/**', 'eha', '/eha')


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message names the file and the key."""


class _StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing a key that repeats in a mapping (an actuator twice)."""

    def construct_mapping(self, node, deep=False):
        keys = [self.construct_object(key, deep=deep) for key, _ in node.value]
        for index, key in enumerate(keys):
            if key in keys[:index]:
                raise yaml.constructor.ConstructorError(
                    None, None, f'{key!r} is given twice', node.value[index][0].start_mark)
        return super().construct_mapping(node, deep=deep)


@dataclass(frozen=True)
class ScenarioActuator:
    """One actuator of a scenario of several: its name and its command and load profiles."""

    name: str
    command: Profile
    load: Profile


@dataclass
class Scenario:
    """One repeatable run: model, parameters, duration, step, input profiles and faults.

    One actuator: ``command``, ``load``, ``preset`` and ``parameters`` (``params()``).
    Several: ``actuators`` (``ScenarioActuator``, in the node's order), the node-level
    ``preset``, ``parameters`` (the scenario's own values, ``<actuator>.NAME`` included)
    on top of ``file_parameters`` (the flattened params file, ``params_file`` its path);
    ``parameter_values()`` and ``parameter_sets()`` give what the node would run.
    """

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
    actuators: Tuple[ScenarioActuator, ...] = ()
    params_file: str = ''
    file_parameters: dict = field(default_factory=dict)

    def names(self) -> Tuple[str, ...]:
        """Return the actuator names: the listed ones, else the one-actuator node's."""
        if self.actuators:
            return tuple(actuator.name for actuator in self.actuators)
        return (str(self.file_parameters.get('joint_name', 'eha')),)

    def actuator_set(self) -> Actuators:
        """Return the scenario's ``Actuators`` (one, named ``joint_name``, when not listed).

        :raises ParameterError: (``actuators``) for invalid or repeated names.
        """
        return Actuators(self.names())

    def given(self) -> Dict[str, object]:
        """Return the explicitly given parameter values: the file's, then the scenario's."""
        return {**self.file_parameters, 'preset': self.preset, **self.parameters}

    def parameter_values(self) -> Dict[str, object]:
        """Return ``Actuators.parameter_values`` of ``given()``: every ``<actuator>.NAME``."""
        return self.actuator_set().parameter_values(self.given())

    def parameter_sets(self) -> Tuple[EhaParameters, ...]:
        """Return each actuator's ``EhaParameters``, as the node would compute them.

        :raises ParameterError: naming the parameter (``left_aileron.kp_a_per_rad``).
        """
        if not self.actuators:
            return (self.params(),)
        return self.actuator_set().parameter_sets(self.parameter_values())

    def fault_sets(self) -> Tuple[Faults, ...]:
        """Return each actuator's ``Faults`` given as parameters (``rudder.fault.jam``).

        What a params file injects from the start, as the node reads it.
        """
        return self.actuator_set().fault_sets(self.given())

    def run_parameters(self) -> Dict[str, object]:
        """Return what a run file records: ``parameter_values()`` and the given faults."""
        actuators = self.actuator_set()
        given = self.given()
        return {**self.parameter_values(),
                **{name: value for name, value in given.items()
                   if actuators.split_fault(name)[0] >= 0}}

    def params(self) -> EhaParameters:
        """Return the ``EhaParameters`` of a one-actuator scenario (preset, then overrides).

        For a scenario of several actuators: the first actuator's.
        """
        if self.actuators:
            return self.parameter_sets()[0]
        physical = {name: value for name, value in self.file_parameters.items()
                    if name in PARAMETER_INFO}
        return make_preset(self.preset, **{**physical, **self.parameters})

    def profiles(self) -> Tuple[Tuple[Profile, Profile], ...]:
        """Return ``(command, load)`` of each actuator, in order (one: the scenario's)."""
        if not self.actuators:
            return ((self.command, self.load),)
        return tuple((actuator.command, actuator.load) for actuator in self.actuators)

    def check_sampling(self, period_s: float) -> None:
        """Refuse a sine of the profiles at or above the Nyquist frequency of ``period_s``.

        Sampled every ``period_s`` [s] (the model step, or a player's sample period), a
        sine of ``1/(2*period_s)`` or more is played as a lower frequency (aliased).

        :raises ScenarioError: naming the actuator (several), the profile and the bound.
        """
        nyquist = 0.5 / period_s
        names = self.names() if self.actuators else ('',)
        for name, pair in zip(names, self.profiles()):
            for what, profile in zip(('command', 'load'), pair):
                for kind, args, _ in profile.terms:
                    if kind == 'sine' and args[1] >= nyquist:
                        where = f'actuators.{name}.{what}' if name else what
                        raise ScenarioError(
                            f'{where}: a sine of {args[1]:g} Hz is not below the Nyquist '
                            f'frequency {nyquist:g} Hz of a sample every {period_s:g} s')


def read_params_file(name_or_path: str, near: str = '') -> Tuple[str, Dict[str, object]]:
    """Return ``(path, flat values)`` of the ROS params file of the node ``eha``.

    ``name_or_path``: a path (absolute, relative to the working directory or to the
    directory ``near``), or a file name in config/ (``aircraft.yaml``, ``.yaml`` may be
    left out). The values are its ``/**`` section, then its ``eha`` (``/eha``) section's
    ``ros__parameters``, nested mappings flattened with dots (``left_aileron:
    {kp_a_per_rad: 0.06}`` is ``left_aileron.kp_a_per_rad``).

    :raises ScenarioError: if the file is not found, does not parse or has no section.
    """
    text = str(name_or_path)
    candidates = [text]
    if near and not os.path.isabs(text):
        candidates.append(os.path.join(near, text))
    try:
        directory = config_dir()
    except FileNotFoundError:
        directory = None
    if directory is not None:
        candidates += [os.path.join(directory, text), os.path.join(directory, text + '.yaml')]
    path = next((c for c in candidates if os.path.isfile(c)), None)
    if path is None:
        raise ScenarioError(f'params_file {text!r}: no such file (looked in '
                            f'{", ".join(dict.fromkeys(candidates))})')
    try:
        document = read_yaml(path)
    except ConfigFileError as error:
        raise ScenarioError(f'params_file does not parse: {error}') from None
    sections = [document[key] for key in _SECTIONS
                if isinstance(document, dict) and key in document]
    if not sections or not all(isinstance(s, dict) and isinstance(
            s.get('ros__parameters'), dict) for s in sections):
        raise ScenarioError(f'params_file {path}: expected an "eha: ros__parameters:" (or '
                            '"/**: ros__parameters:") mapping')
    values: Dict[str, object] = {}
    for section in sections:
        _flatten(section['ros__parameters'], '', values)
    return os.path.abspath(path), values


def _flatten(mapping, prefix, into):
    for key, value in mapping.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            _flatten(value, name + '.', into)
        else:
            into[name] = value


def _double(value):
    """Return an integer given for a double as the float it means (as the node does)."""
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def load_scenario(name_or_path: str) -> Scenario:
    """Read a scenario file (a path, or a name in config/scenarios); validate it whole."""
    path = scenario_path(name_or_path)
    name = os.path.splitext(os.path.basename(path))[0]
    try:
        data = read_yaml(path, _StrictLoader)
    except ConfigFileError as error:
        raise ScenarioError(str(error)) from None
    if not isinstance(data, dict):
        raise ScenarioError(f'{path}: expected a mapping of {", ".join(_KEYS)}')
    unknown = sorted(set(data) - set(_KEYS))
    if unknown:
        raise ScenarioError(f'{path}: unknown key {unknown[0]!r}; keys are {", ".join(_KEYS)}')
    file_values, params_file = {}, ''
    if data.get('params_file') is not None:
        try:
            params_file, file_values = read_params_file(data['params_file'],
                                                        os.path.dirname(path))
        except ScenarioError as error:
            raise ScenarioError(f'{path}: {error}') from None
    listed = data.get('actuators')
    several = listed is not None or 'actuators' in file_values
    if 'command' not in data and not several:
        raise ScenarioError(f'{path}: the command profile is missing')
    try:
        default_dt = 1.0 / float(file_values['rate']) if 'rate' in file_values else 1e-3
        scenario = Scenario(
            name=name, command=parse_profile(data.get('command', 'const:0')),
            load=parse_profile(data.get('load', 'const:0')),
            model=data.get('model', file_values.get('model', 'first_order')),
            preset=data.get('preset', file_values.get('preset', 'reversible')),
            parameters={key: _double(value)
                        for key, value in dict(data.get('parameters') or {}).items()},
            duration_s=float(data.get('duration_s', 1.5)),
            dt_s=float(data.get('dt_s', default_dt)),
            description=str(data.get('description', '')),
            faults=_faults(data.get('faults')), params_file=params_file,
            file_parameters={key: _double(value) for key, value in file_values.items()})
    except (ProfileError, TypeError, ValueError, ZeroDivisionError) as error:
        raise ScenarioError(f'{path}: {error}') from None
    if scenario.model not in MODELS:
        raise ScenarioError(f'{path}: model must be one of {", ".join(MODELS)}')
    if scenario.preset not in PRESETS:
        raise ScenarioError(f'{path}: preset must be one of {", ".join(PRESETS)}')
    if not (math.isfinite(scenario.duration_s) and scenario.duration_s > 0.0):
        raise ScenarioError(f'{path}: duration_s must be > 0')
    if not (math.isfinite(scenario.dt_s) and 0.0 < scenario.dt_s <= 1.0):
        raise ScenarioError(f'{path}: dt_s must be in (0, 1] s')
    if several:
        try:
            _list_actuators(scenario, data, listed)
        except (ParameterError, ProfileError, TypeError, ValueError) as error:
            raise ScenarioError(f'{path}: {error}') from None
    else:
        try:
            scenario.faults.check(scenario.model, scenario.params(), scenario.dt_s)
        except (ParameterError, FaultScheduleError) as error:
            raise ScenarioError(f'{path}: {error}') from None
    try:
        scenario.check_sampling(scenario.dt_s)
    except ScenarioError as error:
        raise ScenarioError(f'{path}: {error}') from None
    return scenario


def _list_actuators(scenario, data, listed):
    """Fill in ``scenario.actuators`` and its per-actuator parameters; check them all."""
    if listed is not None and not isinstance(listed, dict):
        raise ScenarioError('actuators: must be a mapping {NAME: {command: PROFILE, '
                            'load: PROFILE}, ...}')
    listed = dict(listed or {})
    from_file = scenario.file_parameters.get('actuators')
    if from_file is not None:
        if not isinstance(from_file, list):
            raise ScenarioError(f'params_file {scenario.params_file}: actuators must be a '
                                'list of names')
        missing = [name for name in listed if name not in from_file]
        if missing:
            raise ScenarioError(f'actuators: {missing[0]!r} is not an actuator of params_file '
                                f'{scenario.params_file} ({", ".join(map(str, from_file))})')
        names = list(from_file)
    else:
        names = list(listed)
    actuators = Actuators(names)  # ParameterError: invalid or repeated names
    if scenario.faults:
        raise ScenarioError('faults: a scenario of several actuators cannot have faults yet '
                            '(a fault schedule is for one actuator); drop faults or actuators')
    entries = []
    for i, actuator in enumerate(actuators.names):
        entry = listed.get(actuator)
        entry = {} if entry is None else entry
        if not isinstance(entry, dict):
            raise ScenarioError(f'actuators.{actuator}: must be a mapping of '
                                f'{", ".join(_ACTUATOR_KEYS)}')
        unknown = sorted(set(entry) - set(_ACTUATOR_KEYS))
        if unknown:
            raise ScenarioError(f'actuators.{actuator}: unknown key {unknown[0]!r}; keys are '
                                f'{", ".join(_ACTUATOR_KEYS)}')
        if 'command' not in entry and 'command' not in data:
            raise ScenarioError(f'actuators.{actuator}: no command profile, and no top-level '
                                'command to default to')
        profiles = []
        for key, default in (('command', scenario.command), ('load', scenario.load)):
            try:
                profiles.append(parse_profile(entry[key]) if key in entry else default)
            except ProfileError as error:
                raise ScenarioError(f'actuators.{actuator}.{key}: {error}') from None
        entries.append(ScenarioActuator(actuator, *profiles))
        if 'preset' in entry:
            scenario.parameters[actuators.parameter(i, 'preset')] = entry['preset']
        own = entry.get('parameters') or {}
        if not isinstance(own, dict):
            raise ScenarioError(f'actuators.{actuator}.parameters: must be a mapping')
        for key, value in own.items():
            if key not in PARAMETER_INFO:
                raise ParameterError(actuators.parameter(i, key),
                                     'a physical parameter (see PARAMETER_INFO)', value)
            scenario.parameters[actuators.parameter(i, key)] = _double(value)
    scenario.actuators = tuple(entries)
    check_parameter_names(actuators, scenario.parameters)
    scenario.parameter_sets()  # ParameterError: a set the library refuses, named
    scenario.fault_sets()


def check_parameter_names(actuators: Actuators, parameters: Mapping[str, object]) -> None:
    """Refuse a scenario parameter that is none of the node's physical ones or presets."""
    for name in parameters:
        index, physical = actuators.split_parameter(name)
        if index >= 0 or name in PARAMETER_INFO:
            continue
        actuator, dot, rest = name.partition('.')
        if actuators.prefixed and dot and actuator in actuators.index and rest == 'preset':
            continue
        raise ParameterError(name, 'a physical parameter, or <actuator>.<parameter> / '
                             '<actuator>.preset with an actuator of '
                             + ', '.join(actuators.names), parameters[name])


def _faults(specs) -> FaultSchedule:
    """Return the ``FaultSchedule`` of a scenario's ``faults:`` list (None: no fault)."""
    if specs is None:
        return FaultSchedule()
    if not isinstance(specs, list):
        raise FaultScheduleError('faults: must be a list of NAME=VALUE[@TIME_S][~RAMP_S]')
    return FaultSchedule.parse(specs)
