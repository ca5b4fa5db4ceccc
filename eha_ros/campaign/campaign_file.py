"""Campaign files: what varies, how it is drawn and what each run is, validated whole.

A campaign file (YAML; docs/campaigns.md has the keys and examples)::

    description: acceptance of the aircraft's actuators under manufacturing tolerances
    run: acceptance              # the run kind (``run_kinds.RUN_KINDS``)
    spec: default                # the kind's own keys (acceptance: spec, sequence, ...)
    params_file: aircraft.yaml
    samples: 100                 # Monte Carlo draws (with a grid: per grid point)
    seed: 1
    chunk_size: 16               # samples per task: one fleet run
    vary:                        # name: distribution
      static_friction_nm: {uniform: [0.85, 1.25], relative: true}
      torque_motor_gain_nm_per_a: {normal: [1.0, 0.03], relative: true}
    grid:                        # name: the values every sample set is run at
      actuator: [left_aileron, rudder]

A varied name is a physical parameter (``PARAMETER_INFO``), a fault field
(``fault.<name>``, ``FAULT_INFO``), what the run kind adds (``actuator``,
``fault.onset_s``), or in a run of several actuators either of the first two behind an
actuator's name (``rudder.static_friction_nm``). Every distribution is checked against
the rule of what it varies before any work starts: the ends of a uniform, every value
of a list or grid, and mean +- ``NORMAL_SIGMAS`` standard deviations of a normal,
multiplied by each base value when ``relative``. A sample can still break a rule
between two parameters (TFRd0 <= TFRs0, a step the model cannot run): that sample fails
and records why, the others run.
"""

from dataclasses import dataclass, field
import hashlib
import json
import math
import os
from typing import Dict, List, Optional, Tuple

import yaml

from ..model.faults import FAULT_BOOLEANS, FAULT_CHOICES, FAULT_INFO, HEALTHY
from ..model.parameters import PARAMETER_INFO, PARAMETER_RANGES, ParameterError

__all__ = ['Campaign', 'CampaignError', 'Distribution', 'KINDS', 'load_campaign',
           'NORMAL_SIGMAS', 'SEED_LIMIT']

# The keys every campaign has; a run kind adds its own (``RunKind.keys``).
_COMMON_KEYS = ('description', 'run', 'samples', 'seed', 'chunk_size', 'vary', 'grid')
KINDS = ('uniform', 'normal', 'list')
# A normal distribution must keep the rule over mean +- this many standard deviations.
NORMAL_SIGMAS = 4.0
SEED_LIMIT = 2 ** 63
CHUNK_SIZE = 16


class CampaignError(ValueError):
    """A campaign file that cannot run; the message names the file, the key and the rule."""


@dataclass(frozen=True)
class Distribution:
    """How one name is drawn: ``kind`` uniform (low, high), normal (mean, std) or list.

    ``values`` holds the two numbers or the list; ``relative`` multiplies the drawn value
    by the base value of what it varies (a tolerance: ``uniform: [0.9, 1.1]``).
    """

    kind: str
    values: tuple
    relative: bool = False

    def extremes(self) -> tuple:
        """Return the values the rule is checked at: the ends, the list, mean +- 4 std."""
        if self.kind == 'uniform':
            return self.values
        if self.kind == 'normal':
            mean, std = self.values
            return (mean - NORMAL_SIGMAS * std, mean + NORMAL_SIGMAS * std)
        return self.values

    def text(self) -> str:
        """Return the distribution as the file wrote it, e.g. ``uniform [0.9, 1.1] relative``."""
        values = ', '.join(str(v) for v in self.values)
        return f'{self.kind} [{values}]' + (' relative' if self.relative else '')


@dataclass
class Campaign:
    """A validated campaign: its run kind's settings, the distributions, the counts.

    ``vary`` and ``grid`` map a name to its ``Distribution`` (a grid's are lists), in
    file order; ``samples`` is the number of draws (per grid point with a grid),
    ``total`` every sample of the campaign. ``settings`` is what the run kind made of
    its own keys (``RunKind.load``); ``fingerprint`` identifies the campaign's samples and
    results (the file's content, what it reads from the files it names, the sample count
    and the chunk size), so that a resumed store belongs to the same campaign.
    """

    path: str
    name: str
    description: str
    run: str
    samples: int
    seed: int
    chunk_size: int
    vary: Dict[str, Distribution]
    grid: Dict[str, Distribution]
    settings: object = None
    raw: dict = field(default_factory=dict)

    @property
    def grid_points(self) -> int:
        """The number of grid points (1 without a grid)."""
        return math.prod(len(d.values) for d in self.grid.values()) if self.grid else 1

    @property
    def total(self) -> int:
        """Every sample of the campaign: grid points x samples."""
        return self.grid_points * self.samples

    @property
    def names(self) -> Tuple[str, ...]:
        """The varied names: the grid's, then the distributions', in file order."""
        return tuple(self.grid) + tuple(self.vary)

    @property
    def fingerprint(self) -> str:
        """A digest of the file's content, the files it names, the count and chunk size."""
        from .run_kinds import RUN_KINDS
        text = json.dumps({'campaign': self.raw, 'samples': self.samples,
                           'chunk_size': self.chunk_size,
                           'settings': RUN_KINDS[self.run].identity(self)},
                          sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def chunks(self) -> List[Tuple[int, int]]:
        """Return the chunks as ``(first sample, end)``, ``chunk_size`` samples each."""
        return [(start, min(start + self.chunk_size, self.total))
                for start in range(0, self.total, self.chunk_size)]


def _integer(path, key, value, low, high=None):
    if isinstance(value, bool) or not isinstance(value, int) or value < low or (
            high is not None and value >= high):
        limit = f'>= {low}' if high is None else f'in [{low}, {high})'
        raise CampaignError(f'{path}: {key}: must be an integer {limit} (got {value!r})')
    return value


def _finite(path, key, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise CampaignError(f'{path}: {key}: must be a finite number (got {value!r})')
    return float(value)


def _distribution(path, key, spec, grid):
    """Parse one distribution (a grid's: a list, or ``{list: [...], relative: ...}``)."""
    if grid and isinstance(spec, list):
        spec = {'list': spec}
    if not isinstance(spec, dict):
        expected = 'a list of values or {list: [...]}' if grid else \
            '{uniform: [LOW, HIGH]}, {normal: [MEAN, STD]} or {list: [...]}'
        raise CampaignError(f'{path}: {key}: expected {expected} (got {spec!r})')
    relative = spec.get('relative', False)
    if not isinstance(relative, bool):
        raise CampaignError(f'{path}: {key}.relative: must be true or false')
    kinds = [kind for kind in spec if kind != 'relative']
    allowed = ('list',) if grid else KINDS
    if len(kinds) != 1 or kinds[0] not in allowed:
        raise CampaignError(f'{path}: {key}: expected one of {", ".join(allowed)} '
                            f'(and relative: true/false), got {", ".join(map(str, kinds))}')
    kind, values = kinds[0], spec[kinds[0]]
    if kind == 'list':
        if not isinstance(values, list) or not values:
            raise CampaignError(f'{path}: {key}.list: must be a non-empty list')
        if relative:
            values = [_finite(path, f'{key}.list', v) for v in values]
        return Distribution('list', tuple(values), relative)
    if not isinstance(values, list) or len(values) != 2:
        names = '[LOW, HIGH]' if kind == 'uniform' else '[MEAN, STD]'
        raise CampaignError(f'{path}: {key}.{kind}: expected {names}')
    first, second = (_finite(path, f'{key}.{kind}', v) for v in values)
    if kind == 'uniform' and not first < second:
        raise CampaignError(f'{path}: {key}.uniform: LOW must be < HIGH (got {values})')
    if kind == 'normal' and not second > 0.0:
        raise CampaignError(f'{path}: {key}.normal: STD must be > 0 (got {second!r})')
    return Distribution(kind, (first, second), relative)


def check_value(name: str, value: object) -> None:
    """Raise ``ParameterError`` when ``value`` breaks the rule of physical or fault ``name``.

    ``name`` is a physical parameter or ``fault.<field>`` (no actuator prefix).
    """
    if name.startswith('fault.'):
        HEALTHY.replace(**{name[len('fault.'):]: value})
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(name, 'a real number', value)
    if not math.isfinite(value):
        raise ParameterError(name, 'finite', value)
    if value not in PARAMETER_RANGES[name]:
        raise ParameterError(name, PARAMETER_RANGES[name].rule, value)


def physical_or_fault(name: str) -> bool:
    """Return True when ``name`` is a physical parameter or ``fault.<field>``."""
    return name in PARAMETER_INFO or (name.startswith('fault.')
                                      and name[len('fault.'):] in FAULT_INFO)


def check_distribution(path: str, key: str, name: str, distribution: Distribution,
                       bases: List[object]) -> None:
    """Refuse a distribution of ``name`` that can leave its rule (``bases``: base values).

    Checked at every extreme (``Distribution.extremes``), times each base value when
    relative; a fault's booleans and choices only as a list.

    :raises CampaignError: naming the key, the parameter and its rule.
    """
    field_name = name[len('fault.'):] if name.startswith('fault.') else None
    discrete = field_name in FAULT_BOOLEANS or field_name in FAULT_CHOICES or field_name in (
        'runaway', 'seed')
    if discrete and (distribution.kind != 'list' or distribution.relative):
        raise CampaignError(f'{path}: {key}: {name} takes a list of its values '
                            '(not uniform, normal or relative)')
    for extreme in distribution.extremes():
        for base in (bases if distribution.relative else [None]):
            value = extreme if base is None else extreme * base
            if field_name in ('runaway', 'seed') and isinstance(value, float) \
                    and value.is_integer():
                value = int(value)
            try:
                check_value(name, value)
            except ParameterError as error:
                raise CampaignError(f'{path}: {key}: {distribution.text()} leaves the rule '
                                    f'of {name}: {error}') from None


def campaign_path(name_or_path: str) -> str:
    """Return the path of a campaign given as a file path or a name in config/campaigns."""
    if os.path.isfile(name_or_path):
        return name_or_path
    from ..sim.config_files import config_dir
    try:
        directory = os.path.join(config_dir(), 'campaigns')
    except FileNotFoundError:
        directory = ''
    path = os.path.join(directory, name_or_path + '.yaml')
    if directory and os.path.isfile(path):
        return path
    names = sorted(f[:-5] for f in os.listdir(directory) if f.endswith('.yaml')) \
        if os.path.isdir(directory) else []
    raise CampaignError(f'campaign {name_or_path!r}: no such file, and not one of '
                        f'{", ".join(names) or "(no shipped campaigns found)"}')


def load_campaign(name_or_path: str, samples: Optional[int] = None) -> Campaign:
    """Read and validate a campaign file whole; ``samples`` overrides its ``samples``.

    :raises CampaignError: the first problem, naming the file, the key and the rule.
    """
    from .run_kinds import RUN_KINDS
    path = campaign_path(name_or_path)
    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except (OSError, yaml.YAMLError) as error:
        raise CampaignError(f'{path}: cannot read: {" ".join(str(error).split())}') from None
    if not isinstance(data, dict):
        raise CampaignError(f'{path}: expected a mapping of {", ".join(_COMMON_KEYS)}, ...')
    run = data.get('run')
    if run not in RUN_KINDS:
        raise CampaignError(f'{path}: run: must be one of {", ".join(RUN_KINDS)} '
                            f'(got {run!r})')
    kind = RUN_KINDS[run]
    keys = _COMMON_KEYS + kind.keys
    unknown = [key for key in data if key not in keys]
    if unknown:
        raise CampaignError(f'{path}: unknown key {unknown[0]!r}; keys of a {run} campaign '
                            f'are {", ".join(keys)}')
    grid = {str(name): _distribution(path, f'grid.{name}', spec, True)
            for name, spec in _mapping(path, 'grid', data.get('grid')).items()}
    vary = {str(name): _distribution(path, f'vary.{name}', spec, False)
            for name, spec in _mapping(path, 'vary', data.get('vary')).items()}
    both = [name for name in vary if name in grid]
    if both:
        raise CampaignError(f'{path}: {both[0]!r} is both in grid and in vary')
    if not vary and not grid:
        raise CampaignError(f'{path}: nothing varies: give vary or grid')
    default_samples = 1 if grid else None
    count = data.get('samples', default_samples) if samples is None else samples
    if count is None:
        raise CampaignError(f'{path}: samples: missing (the number of samples)')
    campaign = Campaign(
        path=os.path.abspath(path), name=os.path.splitext(os.path.basename(path))[0],
        description=str(data.get('description', '')), run=run,
        samples=_integer(path, 'samples', count, 1),
        seed=_integer(path, 'seed', data.get('seed', 0), 0, SEED_LIMIT),
        chunk_size=_integer(path, 'chunk_size', data.get('chunk_size', CHUNK_SIZE), 1),
        vary=vary, grid=grid, raw=data)
    campaign.settings = kind.load(campaign, data)
    return campaign


def _mapping(path, key, value):
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise CampaignError(f'{path}: {key}: must be a mapping of name: distribution')
    return value
