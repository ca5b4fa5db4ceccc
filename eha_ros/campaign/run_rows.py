"""What every run kind shares: the metric, the kind's interface, the row of a sample.

A row (``row``) holds ``sample``, ``status`` (``ok`` or ``error``), ``error`` (the
failure's message), ``passed``, ``failed_items`` (the limited metrics that failed), the
varied values as drawn, each metric's value (NaN when not measured) and its margin to
its limit (``margin.<metric>``; >= 0 passes, NaN when it cannot decide); ``judge`` fills
in the metrics and the verdict. ``read_limits`` reads a campaign's ``limits`` key and
``check_onset`` a fault onset's distribution, for the kinds that take them.
"""

from dataclasses import dataclass
import math
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from .campaign_file import Campaign, CampaignError, physical_or_fault
from ..model.faults import Faults
from ..model.fleet import ActuatorFleet
from ..model.parameters import EhaParameters, PARAMETER_INFO
from ..sim.characterization_spec import Limit, margin

__all__ = ['ACTUATOR', 'actuator_target', 'all_distributions', 'apply_changes', 'base_value',
           'check_onset', 'checked', 'judge', 'Metric', 'new_row', 'ONSET', 'read_limits',
           'resolve', 'RunKind', 'Value']

ONSET = 'fault.onset_s'
ACTUATOR = 'actuator'


@dataclass(frozen=True)
class Metric:
    """One metric of a row: its name and its limit (None: reported, not judged)."""

    name: str
    limit: Optional[Limit] = None


class RunKind:
    """One kind of run: its keys, how it validates and runs a chunk of samples."""

    name = ''
    keys: Tuple[str, ...] = ()

    def load(self, campaign: Campaign, data: dict) -> object:
        """Return the kind's settings from the file's ``data``; check every varied name."""
        raise NotImplementedError

    def metrics(self, campaign: Campaign) -> List[Metric]:
        """Return the metrics of a row, in order."""
        raise NotImplementedError

    def identity(self, campaign: Campaign) -> str:
        """Return what the rows depend on beyond the campaign file, as text.

        The spec, scenario and params file it names are read from other files: a
        resumed campaign must find them as they were (``Campaign.fingerprint``).
        """
        raise NotImplementedError

    def run_chunk(self, campaign: Campaign, start: int, end: int) -> List[dict]:
        """Run samples ``start`` to ``end`` (excluded) as one fleet; return their rows."""
        raise NotImplementedError


def _figure_value(figure):
    return math.nan if figure is None or figure.value is None else float(figure.value)


def new_row(index, values, metrics, status='ok', error=''):
    """Return a row with every metric and margin column (NaN until measured)."""
    row = {'sample': index, 'status': status, 'error': error, 'passed': False,
           'failed_items': ''}
    row.update(values)
    for metric in metrics:
        row[metric.name] = math.nan
        if metric.limit is not None:
            row['margin.' + metric.name] = math.nan
    return row


def judge(row, metrics, figures):
    """Fill in a row's metrics, margins and verdict from ``figures`` (name -> Figure)."""
    failed = []
    for metric in metrics:
        figure = figures.get(metric.name)
        row[metric.name] = _figure_value(figure)
        if metric.limit is None:
            continue
        found = None if figure is None else margin(figure, metric.limit)
        row['margin.' + metric.name] = math.nan if found is None else float(found)
        if found is None or not found >= 0.0:  # NaN: it cannot decide, never passes
            failed.append(metric.name)
    row['passed'] = not failed
    row['failed_items'] = ','.join(failed)


def resolve(value, distribution, base):
    """Return the value to set: the drawn one, times the base value when relative."""
    return value * base if distribution.relative else value


def all_distributions(campaign):
    """Return every varied name's distribution: the grid's, then the vary's."""
    return {**campaign.grid, **campaign.vary}


def apply_changes(params: EhaParameters, faults: Faults, changes: Dict[str, object]):
    """Return ``params`` and ``faults`` with ``changes`` (physical or ``fault.`` names)."""
    physical = {k: v for k, v in changes.items() if k in PARAMETER_INFO}
    fault = {k[len('fault.'):]: v for k, v in changes.items() if k.startswith('fault.')}
    return params.replace(**physical), faults.replace(**fault)


def checked(model, dt, params, faults):
    """Raise ``ParameterError`` when the model cannot run ``params`` with ``faults``."""
    ActuatorFleet(model, params, n=1, dt=dt).set_faults(0, faults)


def actuator_target(name: str, names: Sequence[str]) -> Tuple[Optional[List[int]], str]:
    """Return (the indices of the actuators ``name`` varies, its physical or fault name).

    An unprefixed name varies every actuator; with several actuators,
    ``<actuator>.<name>`` varies that one. ``(None, name)`` when it is neither.
    """
    if physical_or_fault(name):
        return list(range(len(names))), name
    actuator, dot, rest = name.partition('.')
    if len(names) > 1 and dot and actuator in names and physical_or_fault(rest):
        return [names.index(actuator)], rest
    return None, name


def base_value(name, params, faults):
    """Return the base value of physical ``name`` or ``fault.<field>`` in these sets."""
    if name.startswith('fault.'):
        return getattr(faults, name[len('fault.'):])
    return getattr(params, name)


@dataclass
class Value:
    """A measured number as a figure the spec's ``margin`` reads (no bound)."""

    value: Optional[float]
    bound: str = ''


def read_limits(path: str, raw: object, metric_names: Sequence[str],
                targets: Callable[[str], List[str]] = lambda name: [name]
                ) -> Dict[str, Limit]:
    """Return the ``limits`` key of a campaign: ``{metric: Limit}``.

    ``raw``: the key's value (``{metric: {min: X, max: Y}}``, None for none);
    ``targets(name)``: the metrics a name written in the file limits (a scenario's
    ``peak_error_rad`` limits every actuator's).

    :raises CampaignError: an unknown metric or a bound that is not a finite number.
    """
    limits = {}
    raw = raw or {}
    if not isinstance(raw, dict):
        raise CampaignError(f'{path}: limits: must be a mapping of metric: {{min, max}}')
    for name, bounds in raw.items():
        named = targets(str(name))
        if any(t not in metric_names for t in named):
            raise CampaignError(f'{path}: limits: unknown metric {name!r}; metrics are '
                                + ', '.join(metric_names))
        if not isinstance(bounds, dict) or not bounds or set(bounds) - {'min', 'max'}:
            raise CampaignError(f'{path}: limits.{name}: expected {{min: X}} and/or '
                                '{max: Y}')
        for key, value in bounds.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise CampaignError(f'{path}: limits.{name}.{key}: must be a finite '
                                    f'number (got {value!r})')
        for target in named:
            limits[target] = Limit(bounds.get('min'), bounds.get('max'))
    return limits


def check_onset(path: str, key: str, distribution, duration: float, what: str) -> None:
    """Refuse an onset distribution that can leave [0, ``duration``) (``what`` has it).

    :raises CampaignError: naming the key, the rule and ``what`` the duration is of.
    """
    if distribution.relative:
        raise CampaignError(f'{path}: {key}: an onset cannot be relative')
    for value in distribution.extremes():
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not 0.0 <= value < duration:
            raise CampaignError(f'{path}: {key}: {distribution.text()} leaves the rule '
                                f'of {key.split(".", 1)[1]}: must be in [0, {duration:g}) '
                                f's, {what} (got {value!r})')
