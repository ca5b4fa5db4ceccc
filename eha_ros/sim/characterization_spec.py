"""Acceptance specifications (YAML) and the report against them: table, JSON.

A spec file::

    description: default trim-tab actuator, acceptance
    limits:                        # figure name: {min: X} and/or {max: Y}, in its unit
      bandwidth_hz_at_1deg: {min: 3.0}
      phase_lag_deg_at_1hz_1deg: {max: 25}
      no_load_rate_deg_s: {min: 250}
    sequence:                      # optional: settings of the test sequence
      amplitudes_deg: [1, 5]

Every limit must name a figure the sequence measures (``figure_names``); the margin is
``measured - min`` or ``max - measured`` (the smaller of the two when both are given)
in the figure's unit, and a figure passes when its margin is >= 0.
"""

import dataclasses
from dataclasses import dataclass
import json
import math
import os
from typing import Optional

import numpy as np

from .characterization import (Figure, figure_names, PROCEDURES, Results, Sequence,
                               SequenceError)
from .config_files import config_dir, ConfigFileError, read_yaml

__all__ = ['Limit', 'Spec', 'SpecError', 'evaluate', 'format_report', 'load_spec', 'margin',
           'results_json', 'spec_path', 'unjudged']

_SPEC_KEYS = ('description', 'limits', 'sequence')


class SpecError(ValueError):
    """A spec file that cannot be used; the message names the file and the problem."""


@dataclass(frozen=True)
class Limit:
    """The acceptance limit of one figure: ``minimum`` and/or ``maximum`` (None if absent)."""

    minimum: Optional[float] = None
    maximum: Optional[float] = None

    def text(self, unit: str) -> str:
        """Return the limit as ``>= X unit``, ``<= Y unit`` or ``X..Y unit``."""
        if self.minimum is not None and self.maximum is not None:
            return f'{self.minimum:g}..{self.maximum:g} {unit}'
        if self.minimum is not None:
            return f'>= {self.minimum:g} {unit}'
        return f'<= {self.maximum:g} {unit}'


@dataclass(frozen=True)
class Spec:
    """A parsed spec: its description, the limits by figure name, the sequence."""

    path: str
    description: str
    limits: dict
    sequence: Sequence


def _spec_directories():
    """Return the installed ``config/acceptance`` (if any), then the source tree's."""
    source = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__)))), 'config', 'acceptance')
    directories = []
    try:
        directories.append(os.path.join(config_dir(), 'acceptance'))
    except FileNotFoundError:
        pass
    if source not in directories:
        directories.append(source)
    return [d for d in directories if os.path.isdir(d)]


def spec_path(name_or_path: str) -> str:
    """Return the path of a spec given as a file path or a name in config/acceptance.

    :raises SpecError: if neither exists.
    """
    if os.path.isfile(name_or_path):
        return name_or_path
    names = set()
    for directory in _spec_directories():
        path = os.path.join(directory, name_or_path + '.yaml')
        if os.path.isfile(path):
            return path
        names.update(f[:-5] for f in os.listdir(directory) if f.endswith('.yaml'))
    raise SpecError(f'spec {name_or_path!r}: no such file, and not one of '
                    f'{", ".join(sorted(names)) or "(no shipped specs found)"}')


def load_spec(name_or_path: str, sequence_overrides: Optional[dict] = None) -> Spec:
    """Read and check a spec; ``sequence_overrides`` apply on top of its ``sequence``.

    :raises SpecError: naming the file and the unknown key, bad value or unmeasured
        figure.
    """
    path = spec_path(name_or_path)
    try:
        data = read_yaml(path)
    except ConfigFileError as error:
        raise SpecError(str(error)) from None
    if not isinstance(data, dict):
        raise SpecError(f'{path}: expected a mapping with {", ".join(_SPEC_KEYS)}')
    unknown = [key for key in data if key not in _SPEC_KEYS]
    if unknown:
        raise SpecError(f'{path}: unknown key {unknown[0]!r}; keys are {", ".join(_SPEC_KEYS)}')
    try:
        sequence = Sequence.from_dict({**(data.get('sequence') or {}),
                                       **(sequence_overrides or {})})
    except (SequenceError, TypeError) as error:
        raise SpecError(f'{path}: {error}') from None
    # Names of every procedure (a limit of a procedure left out of this run is kept, and
    # reported as not judged); the amplitudes and frequencies are the sequence's own.
    measured = figure_names(dataclasses.replace(sequence, procedures=PROCEDURES))
    limits = {}
    raw_limits = data.get('limits') or {}
    if not isinstance(raw_limits, dict):
        raise SpecError(f'{path}: limits: expected a mapping of figure names')
    for name, bounds in raw_limits.items():
        if name not in measured:
            raise SpecError(f'{path}: limits: unknown figure {name!r} (not measured by this '
                            f'sequence); figures are {", ".join(measured)}')
        if not isinstance(bounds, dict) or not bounds or set(bounds) - {'min', 'max'}:
            raise SpecError(f'{path}: limits.{name}: expected {{min: X}} and/or {{max: Y}}')
        for key, value in bounds.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise SpecError(f'{path}: limits.{name}.{key}: must be a finite number '
                                f'(got {value!r})')
        limits[name] = Limit(bounds.get('min'), bounds.get('max'))
    return Spec(path, str(data.get('description', '')), limits, sequence)


def margin(figure: Figure, limit: Limit) -> Optional[float]:
    """Return the margin, or None if the figure was not measured or its bound cannot decide.

    A bound ``>X`` (the value lies above X: a bandwidth beyond the highest frequency
    tested) meets ``min`` only when X does, and fails ``max`` when X exceeds it; ``<X``
    the other way round. What a bound leaves open (``>X`` below ``min``) is not measured:
    None, which never passes.
    """
    value, bound = figure.value, figure.bound
    if value is None:
        return None
    margins = []
    for margin, own_side in ((None if limit.minimum is None else value - limit.minimum, '>'),
                             (None if limit.maximum is None else limit.maximum - value, '<')):
        if margin is None:
            continue
        open_below = bound == own_side and margin < 0.0
        open_above = bound not in ('', own_side) and margin >= 0.0
        if open_below or open_above:
            return None
        margins.append(margin)
    return min(margins)


def evaluate(spec: Spec, figures: dict) -> list:
    """Return one row per figure: name, limit text, measured text, margin, verdict.

    Figures without a limit get verdict ``''`` (reported, not judged); a limited figure
    that could not be measured, or whose bound cannot decide (``margin``), fails with
    margin ``-``: the report never passes what it did not measure.
    """
    rows = []
    for name, figure in figures.items():
        measured = '-' if figure.value is None else f'{figure.bound}{figure.value:.4g}'
        limit = spec.limits.get(name)
        if limit is None:
            rows.append((name, '', measured + f' {figure.unit}', '', ''))
            continue
        found = margin(figure, limit)
        verdict = 'pass' if found is not None and found >= 0.0 else 'FAIL'
        rows.append((name, limit.text(figure.unit), measured + f' {figure.unit}',
                     '-' if found is None else f'{found:+.4g}', verdict))
    return rows


def unjudged(spec: Spec, figures: dict) -> list:
    """Return the limited figures this run did not measure (their procedure was left out)."""
    return [name for name in spec.limits if name not in figures]


def format_report(rows: list) -> str:
    """Return the rows as a Markdown table (figure, limit, measured, margin, result)."""
    header = ('figure', 'limit', 'measured', 'margin', 'result')
    table = [header, *rows]
    widths = [max(len(row[i]) for row in table) for i in range(len(header))]
    lines = ['| ' + ' | '.join(cell.ljust(width) for cell, width in zip(row, widths)) + ' |'
             for row in table]
    lines.insert(1, '|' + '|'.join('-' * (width + 2) for width in widths) + '|')
    return '\n'.join(lines)


def _plain(value):
    if isinstance(value, dict):
        return {str(key): _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    if isinstance(value, np.ndarray):
        return [_plain(item) for item in value.tolist()]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def results_json(results: Results, spec: Spec, rows: list,
                 extra: Optional[dict] = None) -> str:
    """Return the results as JSON: figures, verdicts, curves (no raw time series)."""
    verdicts = {row[0]: {'limit': row[1], 'margin': row[3], 'result': row[4]}
                for row in rows if row[4]}
    document = {
        'target': results.target, 'dt_s': results.dt, 'spec': spec.path,
        'description': spec.description,
        # A real-time run that did not keep its timing is not judged: it does not pass.
        'passed': (all(row[4] != 'FAIL' for row in rows)
                   and results.timing.get('timing_kept', True)),
        'figures': {name: {'value': figure.value, 'unit': figure.unit, 'bound': figure.bound,
                           'description': figure.description, **verdicts.get(name, {})}
                    for name, figure in results.figures.items()},
        'frequency_response': {f'{amplitude:g}deg': curve
                               for amplitude, curve in results.frequency.items()},
        'rate': results.rate, 'stall': results.stall, 'threshold': results.threshold,
        'hysteresis_deg': results.hysteresis.get('width_deg'),
        'step': {key: value for key, value in results.step.items()
                 if key not in ('time_s', 'response_deg')},
        'timing': results.timing,
        'sequence': dataclasses.asdict(results.sequence),
        **(extra or {}),
    }
    return json.dumps(_plain(document), indent=1)
