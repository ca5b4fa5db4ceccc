"""The report of a campaign's results: pass rate, worst cases, influential parameters, plots.

- **Pass rate**: the samples that ran (status ``ok``) and passed every limited metric,
  with the Wilson score interval at 95 % (exact enough at any count, never outside
  [0, 1]); the same for each limited metric alone, and per value of each grid name.
- **Worst cases**: for each limited metric, the sample with the smallest margin and its
  varied values.
- **Influential parameters**: for each metric, Spearman's rank correlation with each
  numeric varied name (the ranks' Pearson correlation, ties ranked by their mean), the
  largest in magnitude first.
- **Plots** (``write_plots``): ``histograms.png`` (each limited metric's distribution
  and its limit), ``scatter.png`` (each limited metric against its most influential
  name) and, for a campaign varying faults, ``fault_map.png`` (each fault's magnitude
  against its onset coloured by the outcome, the other faults healthy, or without an
  onset, the first fault's against each limited metric coloured by the share failing
  it there).
"""

import math
import os
from typing import List, Optional, Tuple

import numpy as np

from .store import read_meta, read_results
from ..model.faults import HEALTHY

__all__ = ['format_summary', 'load_report', 'rank_correlation', 'Report', 'wilson_interval',
           'write_plots']

Z95 = 1.959963984540054


def wilson_interval(successes: int, trials: int, z: float = Z95) -> Tuple[float, float]:
    """Return the Wilson score interval of a proportion (95 % by default); (0, 1) if none."""
    if trials == 0:
        return 0.0, 1.0
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z / (1 + z * z / trials) * math.sqrt(p * (1 - p) / trials
                                                + z * z / (4 * trials * trials))
    return max(0.0, centre - half), min(1.0, centre + half)


def _ranks(values: np.ndarray) -> np.ndarray:
    """Return the ranks of ``values`` (1..n), ties given the mean of their ranks."""
    order = np.argsort(values, kind='stable')
    ranks = np.empty(len(values))
    sorted_values = values[order]
    start = 0
    for end in range(1, len(values) + 1):
        if end == len(values) or sorted_values[end] != sorted_values[start]:
            ranks[order[start:end]] = 0.5 * (start + end - 1) + 1.0
            start = end
    return ranks


def rank_correlation(x: np.ndarray, y: np.ndarray) -> float:
    """Return Spearman's rank correlation of ``x`` and ``y`` over the pairs both finite.

    NaN when fewer than three pairs remain or one of them is constant.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    keep = np.isfinite(x) & np.isfinite(y)
    if keep.sum() < 3:
        return math.nan
    rx, ry = _ranks(x[keep]), _ranks(y[keep])
    if rx.std() == 0.0 or ry.std() == 0.0:
        return math.nan
    return float(np.corrcoef(rx, ry)[0, 1])


class Report:
    """A results directory read for its report: the rows as columns, the campaign's facts."""

    def __init__(self, directory: str) -> None:
        """Read ``directory``'s campaign description and every finished row."""
        self.directory = directory
        self.meta = read_meta(directory)
        table = read_results(directory)
        self.columns = {name: table.column(name).to_pylist() for name in table.column_names}
        self.count = table.num_rows
        self.ok = np.array([s == 'ok' for s in self.columns['status']])
        self.passed = np.array(self.columns['passed'], dtype=bool) & self.ok
        self.metrics = [(m['name'], m['limit']) for m in self.meta['metrics']]
        self.limited = [name for name, limit in self.metrics if limit is not None]

    def array(self, name: str) -> np.ndarray:
        """Return column ``name`` as floats (NaN where missing); strings give NaN."""
        values = self.columns[name]
        if values and all(isinstance(v, str) for v in values):
            return np.full(len(values), math.nan)
        return np.array([math.nan if v is None else float(v) for v in values])

    def numeric_varied(self) -> List[str]:
        """Return the varied names whose values are numbers and not all equal."""
        names = []
        for name in self.meta['varied']:
            values = self.array(name)
            finite = values[np.isfinite(values)]
            if finite.size and finite.min() != finite.max():
                names.append(name)
        return names

    def influence(self, metric: str) -> List[Tuple[str, float]]:
        """Return ``(varied name, rank correlation)`` for ``metric``, largest |rho| first."""
        y = np.where(self.ok, self.array(metric), math.nan)
        found = [(name, rank_correlation(self.array(name), y)) for name in self.numeric_varied()]
        found = [(name, rho) for name, rho in found if math.isfinite(rho)]
        return sorted(found, key=lambda item: -abs(item[1]))

    def varied_text(self, row: int) -> str:
        """Return sample ``row``'s varied values, ``name=value`` separated by spaces."""
        parts = []
        for name, info in self.meta['varied'].items():
            value = self.columns[name][row]
            text = f'{value:.4g}' if isinstance(value, float) else str(value)
            parts.append(f'{name}={text}' + ('x' if info['relative'] else ''))
        return ' '.join(parts)


def load_report(directory: str) -> Report:
    """Return the ``Report`` of a results directory (``StoreError`` if it is none)."""
    return Report(directory)


def _rate_text(successes, trials):
    low, high = wilson_interval(successes, trials)
    share = successes / trials if trials else math.nan
    return (f'{successes}/{trials} = {100 * share:.1f} % '
            f'(95 % CI {100 * low:.1f}-{100 * high:.1f} %)')


def _limit_text(limit):
    if limit['min'] is not None and limit['max'] is not None:
        return f'{limit["min"]:g}..{limit["max"]:g}'
    return f'>= {limit["min"]:g}' if limit['min'] is not None else f'<= {limit["max"]:g}'


def format_summary(report: Report) -> str:
    """Return the report's text: counts, pass rates, per grid value, worst cases, influence."""
    meta = report.meta
    ran = int(report.ok.sum())
    lines = [f'campaign {meta["name"]} ({meta["run"]}): {meta["description"]}',
             f'samples: {report.count} of {meta["total"]} done, {ran} ran, '
             f'{report.count - ran} failed to run (their error is in the store)']
    errors = [e for e, ok in zip(report.columns['error'], report.ok) if not ok]
    if errors:
        common = max(set(errors), key=errors.count)
        lines.append(f'  most common error ({errors.count(common)}x): {common}')
    limits = dict(report.metrics)
    if not report.limited:
        lines.append('no metric has a limit: nothing judged')
    else:
        lines.append(f'pass rate: {_rate_text(int(report.passed.sum()), ran)}')
        lines.append('\nper limited metric (fail rate):')
        for name in report.limited:
            failing = int(sum(ok and name in items.split(',') for ok, items in
                              zip(report.ok, report.columns['failed_items'])))
            lines.append(f'  {name} {_limit_text(limits[name])}: {_rate_text(failing, ran)}')
        for grid_name in meta['grid']:
            lines.append(f'\nby {grid_name}:')
            lines.extend(_by_value(report, grid_name))
            sweep = 'fault.' in grid_name and not grid_name.endswith('onset_s') and all(
                isinstance(v, (int, float)) and not isinstance(v, bool)
                for v in meta['grid'][grid_name])
            if sweep and len(meta['grid'][grid_name]) > 2:
                lines.append(f'where each limited metric fails along {grid_name} '
                             "(in the grid's order):")
                lines.extend(_failure_onsets(report, grid_name))
        lines.append('\nworst cases (smallest margin):')
        for name in report.limited:
            margins = np.where(report.ok, report.array('margin.' + name), math.nan)
            if not np.isfinite(margins).any():
                lines.append(f'  {name}: no sample could be judged')
                continue
            row = int(np.nanargmin(margins))
            lines.append(f'  {name}: {report.array(name)[row]:.4g} (margin {margins[row]:+.4g})'
                         f' at sample {report.columns["sample"][row]}: '
                         f'{report.varied_text(row)}')
    lines.append('\nmost influential (Spearman rank correlation):')
    for name, _ in report.metrics:
        if report.limited and name not in report.limited:
            continue
        found = report.influence(name)[:3]
        text = ', '.join(f'{varied} {rho:+.2f}' for varied, rho in found) or '-'
        lines.append(f'  {name}: {text}')
    return '\n'.join(lines)


def _failing(report: Report, item: str) -> np.ndarray:
    """Return, per row, whether the row ran and limited metric ``item`` failed there."""
    return report.ok & np.array([item in items.split(',')
                                 for items in report.columns['failed_items']])


def _by_value(report: Report, name: str) -> List[str]:
    """Return one line per value of grid ``name``: its pass rate, its most failed item."""
    lines = []
    values = report.columns[name]
    for value in report.meta['grid'][name]:
        rows = np.array([v == value for v in values]) & report.ok
        if not rows.any():
            continue
        counts = {item: int((_failing(report, item) & rows).sum()) for item in report.limited}
        worst = max(counts, key=counts.get) if counts else None
        text = f'; most failed: {worst} {counts[worst]}/{rows.sum()}' \
            if worst is not None and counts[worst] else ''
        rate = _rate_text(int(report.passed[rows].sum()), int(rows.sum()))
        lines.append(f'  {value}: pass {rate}{text}')
    return lines


def _failure_onsets(report: Report, name: str) -> List[str]:
    """Return per limited metric the first value of grid ``name`` where it fails.

    And the value from which it fails in every sample (the grid's values in the file's
    order, from the healthy end to the severe one, as a sweep lists them).
    """
    values = report.columns[name]
    order = report.meta['grid'][name]
    others = [other for other in report.meta['grid'] if other != name]
    lines = []
    for item in report.limited:
        failing = _failing(report, item)
        first, every = None, None
        for position, value in enumerate(order):
            rows = np.array([v == value for v in values]) & report.ok
            if first is None and (failing & rows).any():
                where = sorted({str(report.columns[other][i]) for other in others
                                for i in np.nonzero(failing & rows)[0]})
                first = f'{value}' + (f' ({", ".join(where)})' if where else '')
            later = np.array([v in order[position:] for v in values]) & report.ok
            if every is None and later.any() and (failing[later]).all():
                every = value
        if first is None:
            lines.append(f'  {item}: never fails')
        else:
            lines.append(f'  {item}: first fails at {first}; '
                         + (f'fails in every sample from {every} on' if every is not None
                            else 'some sample passes at every value'))
    return lines


def _grid(count):
    columns = min(3, count)
    return columns, int(math.ceil(count / columns))


def write_plots(report: Report, directory: str) -> List[str]:
    """Write the report's plots as PNG files in ``directory``; return their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    os.makedirs(directory, exist_ok=True)
    limits = dict(report.metrics)
    shown = report.limited or [name for name, _ in report.metrics]
    paths = []
    if shown:
        columns, rows = _grid(len(shown))
        figure, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.0 * rows),
                                    squeeze=False)
        for ax, name in zip(axes.flat, shown):
            values = report.array(name)[report.ok]
            values = values[np.isfinite(values)]
            if values.size:
                ax.hist(values, bins=min(30, max(5, values.size // 4)), color='C0')
            for key in ('min', 'max'):
                if limits[name] is not None and limits[name][key] is not None:
                    ax.axvline(limits[name][key], color='C3', ls='--', label=f'{key} limit')
            ax.set_title(name, fontsize=8)
            ax.set_ylabel('samples', fontsize=8)
            ax.tick_params(labelsize=7)
        for ax in list(axes.flat)[len(shown):]:
            ax.set_visible(False)
        figure.suptitle(f'{report.meta["name"]}: metrics against their limits (red)')
        figure.tight_layout(rect=(0, 0, 1, 0.97))
        paths.append(_save(figure, directory, 'histograms.png'))
        figure, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.0 * rows),
                                    squeeze=False)
        for ax, name in zip(axes.flat, shown):
            influence = report.influence(name)
            if not influence:
                ax.set_visible(False)
                continue
            varied, rho = influence[0]
            colours = np.where(report.passed, 'C2', 'C3')[report.ok]
            ax.scatter(report.array(varied)[report.ok], report.array(name)[report.ok], s=8,
                       c=colours)
            ax.set_xlabel(f'{varied} (rho {rho:+.2f})', fontsize=8)
            ax.set_ylabel(name, fontsize=8)
            ax.tick_params(labelsize=7)
        for ax in list(axes.flat)[len(shown):]:
            ax.set_visible(False)
        figure.suptitle('each metric against its most influential parameter '
                        '(green: sample passed)')
        figure.tight_layout(rect=(0, 0, 1, 0.97))
        paths.append(_save(figure, directory, 'scatter.png'))
    fault_map = _fault_map(report, plt)
    if fault_map is not None:
        paths.append(_save(fault_map, directory, 'fault_map.png'))
    return paths


def _field_default(name: str) -> float:
    """Return the healthy value of fault name ``[<actuator>.]fault.<field>`` as a number."""
    return float(getattr(HEALTHY, name.split('fault.', 1)[1]))


def _onset_of(name: str, onsets: List[str]) -> str:
    """Return the onset that times fault ``name``: its actuator's, else the common one."""
    own = name.split('fault.', 1)[0] + 'fault.onset_s'
    return own if own in onsets else ('fault.onset_s' if 'fault.onset_s' in onsets
                                      else onsets[0])


def _cells(x, y, failing):
    """Return the distinct (x, y) points and the share of their samples ``failing``."""
    cells = {}
    for point, fails in zip(zip(x.tolist(), y.tolist()), failing.tolist()):
        cells.setdefault(point, []).append(fails)
    points = sorted(cells)
    return (np.array([p[0] for p in points]), np.array([p[1] for p in points]),
            np.array([np.mean(cells[p]) for p in points]))


def _log_scale(ax, x):
    positive = x[x > 0]
    if positive.size and positive.max() / positive.min() > 100:  # a sweep over decades
        if (x > 0).all():
            ax.set_xscale('log')
        else:
            ax.set_xscale('symlog', linthresh=float(positive.min()))


def _fault_map(report: Report, plt) -> Optional[object]:
    """Return the fault map figure, or None when the campaign varies no fault magnitude."""
    numeric = report.numeric_varied()
    faults = [name for name in numeric if 'fault.' in name and not name.endswith('onset_s')]
    onsets = [name for name in numeric if name.endswith('fault.onset_s')]
    if not faults or not (onsets or report.limited):
        return None
    if onsets:
        return _onset_map(report, plt, faults[:_MAP_PANELS], onsets)
    magnitude = faults[0]
    x = report.array(magnitude)
    figure, ax = plt.subplots(figsize=(7.5, 4.5))
    # Without an onset: each limited metric at each magnitude, coloured by the share
    # of the samples there (the other varied values: actuators, tolerances) failing it.
    items = report.limited
    magnitudes = sorted({float(v) for v in x[report.ok] if np.isfinite(v)})
    points = []
    for row, item in enumerate(items):
        failing = _failing(report, item)
        for value in magnitudes:
            here = report.ok & (x == value)
            points.append((value, row, failing[here].mean()))
    xs, ys, shares = (np.array(column) for column in zip(*points))
    drawn = ax.scatter(xs, ys, c=shares, cmap='RdYlGn_r', vmin=0.0, vmax=1.0, s=40,
                       marker='s')
    figure.colorbar(drawn, ax=ax, label='share of the samples failing it')
    ax.set_yticks(range(len(items)))
    ax.set_yticklabels(items, fontsize=7)
    ax.set_xlabel(magnitude)
    ax.set_title(f'{report.meta["name"]}: outcome by fault magnitude (green pass, red fail)',
                 fontsize=9)
    _log_scale(ax, x[report.ok])
    figure.tight_layout()
    return figure


# The most fault magnitudes the map draws against their onsets, one panel each.
_MAP_PANELS = 4


def _onset_map(report: Report, plt, faults: List[str], onsets: List[str]):
    """Return one panel per fault: its magnitude x its onset, coloured by the outcome.

    A panel shows the samples where the other faults are at their healthy values (all
    of them if none is), each point the share of its samples failing (one sample: pass
    green, fail red).
    """
    columns = min(2, len(faults))
    rows = int(math.ceil(len(faults) / columns))
    figure, axes = plt.subplots(rows, columns, figsize=(6.2 * columns, 4.2 * rows),
                                squeeze=False)
    failing = report.ok & ~report.passed
    drawn = None
    for ax, magnitude in zip(axes.flat, faults):
        others = report.ok.copy()
        for other in faults:
            if other != magnitude:
                others &= report.array(other) == _field_default(other)
        keep = others if others.any() else report.ok
        x, onset = report.array(magnitude), _onset_of(magnitude, onsets)
        y = report.array(onset)
        if keep.any():
            xs, ys, shares = _cells(x[keep], y[keep], failing[keep])
            drawn = ax.scatter(xs, ys, c=shares, cmap='RdYlGn_r', vmin=0.0, vmax=1.0,
                               s=30, marker='s')
        if (~report.ok).any():
            ax.scatter(x[~report.ok], y[~report.ok], c='k', marker='x', s=14,
                       label='did not run')
            ax.legend(fontsize=8)
        alone = ' (the other faults healthy)' if others.any() and len(faults) > 1 else ''
        ax.set_xlabel(magnitude + alone, fontsize=8)
        ax.set_ylabel(onset + ' [s]', fontsize=8)
        if all(isinstance(v, bool) for v in report.columns[magnitude]):
            ax.set_xticks([0.0, 1.0])
            ax.set_xticklabels(['false', 'true'])
            ax.set_xlim(-0.5, 1.5)
        else:
            _log_scale(ax, x[keep])
    for ax in list(axes.flat)[len(faults):]:
        ax.set_visible(False)
    if drawn is not None:
        figure.colorbar(drawn, ax=list(axes.flat), label='share of the samples failing')
    figure.suptitle(f'{report.meta["name"]}: outcome by fault magnitude and onset '
                    '(green pass, red fail)', fontsize=10)
    return figure


def _save(figure, directory, name):
    import matplotlib.pyplot as plt
    path = os.path.join(directory, name)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
