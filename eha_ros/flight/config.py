"""The aircraft loop's configuration: a params file of ``config/flight/`` (``load_flight_config``).

One YAML file says which JSBSim aircraft flies, from which initial conditions, on which
actuators (an ``eha`` node's params file, ``config/aircraft.yaml`` by default), which
JSBSim property each surface drives (a linear combination of actuator deflections), the
hinge-moment model of each actuator's surface and the flight-control law's gains. The
keys, their units and the defaults: docs/flight.md, "The flight params file". Every
error is a ``FlightConfigError`` whose message names the file and the key.
"""

from dataclasses import dataclass, field
import math
import os
from typing import Dict, Mapping, Optional, Tuple

from ..model.parameters import EhaParameters, ParameterError
from ..sim.config_files import config_names, config_path, ConfigFileError, read_yaml
from ..sim.scenario import read_params_file, ScenarioError

__all__ = ['AngleSource', 'FlightConfig', 'FlightConfigError', 'flight_config_names',
           'flight_config_path', 'HingeModel', 'LawGains', 'load_flight_config', 'SurfaceMap']

_KEYS = ('description', 'aircraft', 'initial_conditions', 'trim', 'rate', 'fdm_rate',
         'actuators_file', 'gated_channels', 'surfaces', 'hinge', 'law')
_HINGE_KEYS = ('ratio', 'area_m2', 'chord_m', 'ch0', 'ch_alpha_per_rad', 'ch_delta_per_rad',
               'incidence')
_INITIAL_KEYS = ('altitude_ft', 'airspeed_kt', 'mach', 'heading_deg', 'gamma_deg',
                 'latitude_deg', 'longitude_deg')
DEFAULT_CONFIG = '737_cruise'


class FlightConfigError(ValueError):
    """A flight configuration that cannot be used; the message names the file and key."""


@dataclass(frozen=True)
class AngleSource:
    """An angle read from a JSBSim property, times ``sign`` (``-aero/beta-rad``)."""

    prop: str
    sign: float = 1.0

    @classmethod
    def parse(cls, text: str) -> 'AngleSource':
        """Return the source written ``[-]PROPERTY``."""
        text = str(text).strip()
        sign = -1.0 if text.startswith('-') else 1.0
        return cls(text.lstrip('-').strip(), sign)


@dataclass(frozen=True)
class HingeModel:
    """One surface's hinge moment H = qbar*S*c*(Ch0 + Cha*alpha + Chd*delta) [N*m].

    ``ratio``: the surface deflection per actuator angle (delta = ratio*theta); the load
    on the actuator is then TLD = -ratio*H (virtual work; positive TLD resists a positive
    rotation, as the node's convention says, and H > 0 pushes the surface to positive
    deflection). ``incidence``: where the surface's local angle alpha comes from.
    """

    ratio: float
    area_m2: float
    chord_m: float
    ch0: float
    ch_alpha_per_rad: float
    ch_delta_per_rad: float
    incidence: AngleSource

    def hinge_moment(self, qbar_pa: float, alpha_rad: float, delta_rad: float) -> float:
        """Return H [N*m] at dynamic pressure ``qbar_pa``, angle ``alpha_rad``, ``delta_rad``."""
        return qbar_pa * self.area_m2 * self.chord_m * (
            self.ch0 + self.ch_alpha_per_rad * alpha_rad + self.ch_delta_per_rad * delta_rad)

    def load_coefficients(self) -> Tuple[float, float, float]:
        """Return (k0, k_alpha, k_theta): TLD = qbar*(k0 + k_alpha*alpha + k_theta*theta).

        The hinge moment through the ratio, per unit of dynamic pressure: k0 =
        -ratio*S*c*Ch0, k_alpha = -ratio*S*c*Cha, k_theta = -ratio*S*c*Chd*ratio.
        """
        scale = -self.ratio * self.area_m2 * self.chord_m
        return (scale * self.ch0, scale * self.ch_alpha_per_rad,
                scale * self.ch_delta_per_rad * self.ratio)

    def load_torque(self, qbar_pa: float, alpha_rad: float, theta_rad: float) -> float:
        """Return the actuator's TLD [N*m] at actuator angle ``theta_rad``."""
        k0, k_alpha, k_theta = self.load_coefficients()
        return qbar_pa * (k0 + k_alpha * alpha_rad + k_theta * theta_rad)


@dataclass(frozen=True)
class SurfaceMap:
    """JSBSim property ``prop`` = its trimmed value + sum of weight * surface deflection.

    ``weights``: ``{actuator name: weight}``; a surface deflection is the actuator's
    angle times its hinge ``ratio``.
    """

    prop: str
    weights: Tuple[Tuple[str, float], ...]


@dataclass(frozen=True)
class LawGains:
    """The example flight-control law's gains and limits (``law`` in the params file).

    ``*_axis``: the surface property (of ``surfaces``) each axis's deflection goes to,
    shared out among its actuators by their weights (the least-norm split that gives the
    property that value). The law itself: ``law.FlightLaw``. Gains in rad per rad, per
    rad*s (integral) and per rad/s (rates); ``yaw_k_ay`` in rad per m/s^2; each
    deflection limited to +- its ``*_limit_rad``, each integral to
    ``integral_limit_rad_s``.
    """

    roll_axis: str = 'fcs/left-aileron-pos-rad'
    pitch_axis: str = 'fcs/elevator-pos-rad'
    yaw_axis: str = 'fcs/rudder-pos-rad'
    rate_hz: float = 100.0
    roll_kp: float = 2.5
    roll_ki: float = 0.15
    roll_kd: float = 1.0
    pitch_kp: float = 6.0
    pitch_ki: float = 1.5
    pitch_kd: float = 1.2
    yaw_k_ay: float = 0.02
    yaw_k_r: float = 1.5
    yaw_washout_s: float = 2.0
    aileron_limit_rad: float = 0.35
    elevator_limit_rad: float = 0.3
    rudder_limit_rad: float = 0.3
    integral_limit_rad_s: float = 0.5


@dataclass
class FlightConfig:
    """A loaded flight params file (``load_flight_config``); SI units but where named."""

    name: str
    path: str
    aircraft: str
    initial_conditions: object  # a file name in the aircraft's folder, or a dict
    rate_hz: float
    fdm_rate_hz: float
    actuators_file: str
    actuator_names: Tuple[str, ...]
    actuator_params: Tuple[EhaParameters, ...]
    actuator_values: Dict[str, object]
    model: str
    gated_channels: Tuple[str, ...]
    surfaces: Tuple[SurfaceMap, ...]
    hinge: Dict[str, HingeModel]
    law: LawGains
    description: str = ''
    trim: int = 1
    initial_values: Dict[str, float] = field(default_factory=dict)

    @property
    def dt(self) -> float:
        """The loop's step [s]: one actuator step."""
        return 1.0 / self.rate_hz

    def law_divider(self) -> int:
        """Return the steps per law update (the law at ``law.rate_hz``)."""
        return max(1, round(self.rate_hz / self.law.rate_hz))


def flight_config_names() -> list:
    """Return the names of the shipped flight params files (config/flight), sorted."""
    return config_names('flight')


def flight_config_path(name_or_path: str) -> str:
    """Return the path of a flight params file given as a path or a name in config/flight.

    :raises FlightConfigError: neither a file nor a shipped name.
    """
    try:
        return config_path(name_or_path, 'flight', 'flight config')
    except FileNotFoundError as error:
        raise FlightConfigError(str(error)) from None


def _number(path, key, value, low=-math.inf, positive=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or value < low or (positive and value <= 0.0):
        rule = 'a number > 0' if positive else 'a finite number'
        raise FlightConfigError(f'{path}: {key}: must be {rule} (got {value!r})')
    return float(value)


def read_mapping(path: str, keys) -> dict:
    """Return the mapping the YAML file ``path`` holds, each of its keys one of ``keys``.

    :raises FlightConfigError: naming the file and what is wrong (``read_yaml``'s rules:
        unreadable, too large, not UTF-8, not YAML; not a mapping; an unknown key).
    """
    try:
        data = read_yaml(path)
    except ConfigFileError as error:
        raise FlightConfigError(str(error)) from None
    if not isinstance(data, dict):
        raise FlightConfigError(f'{path}: expected a mapping of {", ".join(keys)}')
    unknown = sorted(set(data) - set(keys), key=str)
    if unknown:
        raise FlightConfigError(f'{path}: unknown key {unknown[0]!r}; keys are '
                                + ', '.join(keys))
    return data


def load_flight_config(name_or_path: str = DEFAULT_CONFIG) -> FlightConfig:
    """Read and check a flight params file (a path, or a name in config/flight).

    The aircraft and its properties are checked when JSBSim loads it
    (``aircraft.Aircraft``); here the file's own rules and the actuators: every actuator
    the surfaces and hinge models name must be one of the actuators file's.

    :raises FlightConfigError: naming the file and the key.
    """
    path = flight_config_path(name_or_path)
    data = read_mapping(path, _KEYS)
    aircraft = data.get('aircraft')
    if not isinstance(aircraft, str) or not aircraft.strip():
        raise FlightConfigError(f'{path}: aircraft: must be the name of a JSBSim aircraft')
    initial = data.get('initial_conditions')
    initial_values = {}
    if isinstance(initial, dict):
        bad = sorted(set(initial) - set(_INITIAL_KEYS))
        if bad:
            raise FlightConfigError(f'{path}: initial_conditions: unknown key {bad[0]!r}; '
                                    'keys are ' + ', '.join(_INITIAL_KEYS))
        initial_values = {key: _number(path, f'initial_conditions.{key}', value)
                          for key, value in initial.items()}
    elif not isinstance(initial, str):
        raise FlightConfigError(f'{path}: initial_conditions: must be an initialisation file '
                                'of the aircraft (e.g. cruise_init) or a mapping of '
                                + ', '.join(_INITIAL_KEYS))
    rate = _number(path, 'rate', data.get('rate', 1000.0), positive=True)
    fdm_rate = _number(path, 'fdm_rate', data.get('fdm_rate', 120.0), positive=True)
    trim = data.get('trim', 1)
    if trim not in (0, 1, 2, 3, 4, 5, 6):
        raise FlightConfigError(f'{path}: trim: must be a JSBSim trim mode 0..6 (1: full)')
    actuators_file = data.get('actuators_file', 'aircraft.yaml')
    try:
        actuators_path, values = read_params_file(actuators_file, os.path.dirname(path))
    except ScenarioError as error:
        raise FlightConfigError(f'{path}: actuators_file: {error}') from None
    from ..model.actuators import Actuators
    try:
        actuators = Actuators(values.get('actuators') or [values.get('joint_name', 'eha')])
        given = dict(values)
        parameter_values = actuators.parameter_values(given)
        params = actuators.parameter_sets(parameter_values)
    except ParameterError as error:
        raise FlightConfigError(f'{path}: actuators_file {actuators_path}: {error}') from None
    if float(values.get('rate', 1000.0)) != rate:
        raise FlightConfigError(f'{path}: rate: {rate:g} Hz differs from the actuators '
                                f"file's rate {values.get('rate', 1000.0)!r} Hz")
    names = actuators.names
    hinge = _hinge(path, data.get('hinge'), names)
    surfaces = _surfaces(path, data.get('surfaces'), names)
    channels = data.get('gated_channels', [])
    if not isinstance(channels, list) or not all(isinstance(c, str) for c in channels):
        raise FlightConfigError(f'{path}: gated_channels: must be a list of FCS channel names')
    law = _law(path, data.get('law'))
    for key in ('roll_axis', 'pitch_axis', 'yaw_axis'):
        if getattr(law, key) not in [s.prop for s in surfaces]:
            raise FlightConfigError(f'{path}: law.{key}: {getattr(law, key)!r} is not one of '
                                    'the surfaces (' + ', '.join(s.prop for s in surfaces)
                                    + ')')
    return FlightConfig(
        name=os.path.splitext(os.path.basename(path))[0], path=os.path.abspath(path),
        aircraft=aircraft.strip(), initial_conditions=initial, rate_hz=rate,
        fdm_rate_hz=fdm_rate, actuators_file=actuators_path, actuator_names=names,
        actuator_params=params, actuator_values={**parameter_values, **{
            k: v for k, v in given.items() if actuators.split_fault(k)[0] >= 0}},
        model=str(values.get('model', 'first_order')), gated_channels=tuple(channels),
        surfaces=surfaces, hinge=hinge, law=law,
        description=str(data.get('description', '')), trim=int(trim),
        initial_values=initial_values)


def _known_actuator(path, key, name, names):
    if name not in names:
        raise FlightConfigError(f'{path}: {key}: {name!r} is not an actuator of the actuators '
                                'file (' + ', '.join(names) + ')')


def _hinge(path, data, names) -> Dict[str, HingeModel]:
    if not isinstance(data, dict):
        raise FlightConfigError(f'{path}: hinge: must be a mapping {{ACTUATOR: {{...}}}}')
    models = {}
    for name, entry in data.items():
        _known_actuator(path, 'hinge', name, names)
        if not isinstance(entry, dict):
            raise FlightConfigError(f'{path}: hinge.{name}: must be a mapping of '
                                    + ', '.join(_HINGE_KEYS))
        missing = [key for key in _HINGE_KEYS if key not in entry]
        unknown = sorted(set(entry) - set(_HINGE_KEYS))
        if missing or unknown:
            word, key = ('missing', missing[0]) if missing else ('unknown key', unknown[0])
            raise FlightConfigError(f'{path}: hinge.{name}: {word} {key!r}; keys are '
                                    + ', '.join(_HINGE_KEYS))
        numbers = {key: _number(path, f'hinge.{name}.{key}', entry[key])
                   for key in _HINGE_KEYS if key != 'incidence'}
        for key in ('ratio', 'area_m2', 'chord_m'):
            _number(path, f'hinge.{name}.{key}', numbers[key], positive=True)
        models[name] = HingeModel(incidence=AngleSource.parse(entry['incidence']), **numbers)
    missing = [name for name in names if name not in models]
    if missing:
        raise FlightConfigError(f'{path}: hinge: no model for actuator {missing[0]!r}')
    return models


def _surfaces(path, data, names) -> Tuple[SurfaceMap, ...]:
    if not isinstance(data, dict) or not data:
        raise FlightConfigError(f'{path}: surfaces: must be a mapping '
                                '{JSBSIM_PROPERTY: {ACTUATOR: WEIGHT, ...}}')
    maps = []
    for prop, weights in data.items():
        if not isinstance(weights, dict) or not weights:
            raise FlightConfigError(f'{path}: surfaces.{prop}: must be a mapping '
                                    '{ACTUATOR: WEIGHT}')
        for name, weight in weights.items():
            _known_actuator(path, f'surfaces.{prop}', name, names)
            _number(path, f'surfaces.{prop}.{name}', weight)
        maps.append(SurfaceMap(str(prop), tuple((n, float(w)) for n, w in weights.items())))
    return tuple(maps)


def _law(path, data: Optional[Mapping]) -> LawGains:
    if data is None:
        return LawGains()
    if not isinstance(data, dict):
        raise FlightConfigError(f'{path}: law: must be a mapping of gains')
    known = LawGains.__dataclass_fields__
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise FlightConfigError(f'{path}: law: unknown key {unknown[0]!r}; keys are '
                                + ', '.join(known))
    axes = ('roll_axis', 'pitch_axis', 'yaw_axis')
    gains = {key: _number(path, f'law.{key}', value, low=0.0) for key, value in data.items()
             if key not in axes}
    for key in axes:
        if key in data:
            if not isinstance(data[key], str):
                raise FlightConfigError(f'{path}: law.{key}: must be a surface property')
            gains[key] = data[key]
    for key in ('rate_hz', 'yaw_washout_s'):
        if key in gains:
            _number(path, f'law.{key}', gains[key], positive=True)
    return LawGains(**gains)
