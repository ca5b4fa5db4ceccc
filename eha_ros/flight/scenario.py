"""Flight scenarios: references for the law and faults in flight (``load_flight_scenario``).

A file of ``config/flight/scenarios/`` (keys: docs/flight.md, "Flight scenarios"):
``config`` (the flight params file, default ``737_cruise``), ``duration_s``, ``bank``
(the bank reference, a profile of ``sim.profiles``: ``step:20deg@1``), ``pitch`` (the
pitch reference relative to the trimmed pitch, a profile) and ``faults``:
``{ACTUATOR: [NAME=VALUE[@TIME_S][~RAMP_S], ...]}``, each list a ``FaultSchedule`` of
that actuator. A scenario with faults is flown twice by ``eha_flight``: as written and
healthy, to compare.
"""

from dataclasses import dataclass, field
import math
import os
from typing import Dict

from .config import (DEFAULT_CONFIG, FlightConfig, FlightConfigError, load_flight_config,
                     read_mapping)
from ..model.parameters import ParameterError
from ..sim.config_files import config_path, flight_scenario_names, FLIGHT_SCENARIOS
from ..sim.fault_schedule import FaultSchedule, FaultScheduleError
from ..sim.profiles import parse_profile, Profile, ProfileError

__all__ = ['FlightScenario', 'flight_scenario_names', 'load_flight_scenario']

_KEYS = ('description', 'config', 'duration_s', 'bank', 'pitch', 'faults')


@dataclass
class FlightScenario:
    """A loaded flight scenario; ``config`` its loaded ``FlightConfig``."""

    name: str
    config: FlightConfig
    duration_s: float
    bank: Profile
    pitch: Profile
    faults: Dict[str, FaultSchedule] = field(default_factory=dict)
    description: str = ''

    def healthy(self) -> 'FlightScenario':
        """Return the same scenario without its faults."""
        return FlightScenario(self.name + ' (healthy)', self.config, self.duration_s,
                              self.bank, self.pitch, {}, self.description)

    def steps(self) -> int:
        """Return the number of loop steps of the run."""
        return int(round(self.duration_s / self.config.dt))


def _path(name_or_path):
    try:
        return config_path(name_or_path, FLIGHT_SCENARIOS, 'flight scenario')
    except FileNotFoundError as error:
        raise FlightConfigError(str(error)) from None


def load_flight_scenario(name_or_path: str, config: str = '') -> FlightScenario:
    """Read and check a flight scenario (a path, or a name in config/flight/scenarios).

    ``config``: a flight params file to use instead of the scenario's.

    :raises FlightConfigError: naming the file and the key.
    """
    path = _path(name_or_path)
    data = read_mapping(path, _KEYS)
    flight = load_flight_config(config or str(data.get('config', DEFAULT_CONFIG)))
    duration = data.get('duration_s', 10.0)
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or \
            not math.isfinite(duration) or not 0.0 < duration <= 3600.0:
        raise FlightConfigError(f'{path}: duration_s: must be in (0, 3600] s')
    try:
        bank, pitch = (parse_profile(data.get(key, 'const:0')) for key in ('bank', 'pitch'))
    except ProfileError as error:
        raise FlightConfigError(f'{path}: {error}') from None
    faults = {}
    given = data.get('faults') or {}
    if not isinstance(given, dict):
        raise FlightConfigError(f'{path}: faults: must be a mapping {{ACTUATOR: [SPEC, ...]}}')
    for actuator, specs in given.items():
        if actuator not in flight.actuator_names:
            raise FlightConfigError(f'{path}: faults: {actuator!r} is not an actuator of '
                                    f'{flight.actuators_file} ('
                                    + ', '.join(flight.actuator_names) + ')')
        i = flight.actuator_names.index(actuator)
        if not isinstance(specs, list):
            raise FlightConfigError(f'{path}: faults.{actuator}: must be a list of '
                                    'NAME=VALUE[@TIME_S][~RAMP_S]')
        try:
            schedule = FaultSchedule.parse(specs)
            schedule.check(flight.model, flight.actuator_params[i], flight.dt)
        except (FaultScheduleError, ParameterError, TypeError) as error:
            raise FlightConfigError(f'{path}: faults.{actuator}: {error}') from None
        faults[actuator] = schedule
    return FlightScenario(os.path.splitext(os.path.basename(path))[0], flight, float(duration),
                          bank, pitch, faults, str(data.get('description', '')))
