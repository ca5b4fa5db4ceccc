"""What a bench script hands ``bench/run_all.py``: its figures, as one JSON object.

A script run with ``--json`` prints, as the last line of its standard output, one JSON
object ``{"script": NAME, "figures": [...], "notes": [...]}`` (``emit``). Each figure
(``figure``) is a dict:

- ``subject``: the group of the page it belongs to, one of ``SUBJECTS``;
- ``figure``: what is measured, in words;
- ``value`` and ``unit``: the figure as this run measured it (None: not measured); ``text``,
  when set, is shown instead of the value (e.g. ``15000/15000``);
- ``baseline``: what it is compared with, measured in the same run, as ``{"name",
  "value", "unit"}``, or None;
- ``ratio``: value / baseline value (None without a baseline or with a zero one);
- ``target``: the target in words (``<= 0.25x``, ``<= 2 us``), None when none is set;
- ``met``: True or False against the target, None without a target.

``notes`` are sentences the page prints under the subject's table (``[subject, text]``).
Non-finite numbers are written as None (JSON has no NaN).
"""

import json
import math

SUBJECTS = ('model', 'node timing', 'recording', 'replay/plot', 'start-up', 'demo',
            'campaign', 'prognostics', 'live view')


def _finite(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def figure(subject, name, value, unit='', *, baseline=None, baseline_value=None,
           baseline_unit=None, ratio=None, target=None, met=None, text=None):
    """Return one figure's dict; ``ratio`` defaults to value / baseline_value."""
    if subject not in SUBJECTS:
        raise ValueError(f'unknown subject {subject!r}')
    value, baseline_value = _finite(value), _finite(baseline_value)
    if ratio is None and value is not None and baseline_value:
        ratio = value / baseline_value
    return {
        'subject': subject, 'figure': name, 'value': value, 'unit': unit, 'text': text,
        'baseline': None if baseline is None else {
            'name': baseline, 'value': baseline_value,
            'unit': unit if baseline_unit is None else baseline_unit},
        'ratio': _finite(ratio), 'target': target,
        'met': None if target is None or met is None else bool(met)}


def emit(script, figures, notes=()):
    """Print the script's figures and notes as one JSON object on one line (the last)."""
    print(json.dumps({'script': script, 'figures': list(figures),
                      'notes': [list(note) for note in notes]}, allow_nan=False),
          flush=True)
