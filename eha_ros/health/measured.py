"""A measured run, read for identification: per step the inputs and what was measured.

Three sources give the same ``MeasuredRun``: a run file or bag directory (``eha_sim
--mcap``, ``eha_node``'s recordings: the inputs per step as the replay feeds them, the
recorded outputs at their steps), and a CSV of a rig or of ``eha_sim --csv`` (columns
``t`` [s], ``command`` [rad], ``load_torque`` [N*m], ``measured_angle`` [rad], and
``current`` [A], ``pressure`` [Pa] when present; one row per sample, uniform in time,
the command and load of row k held over the step that ends at ``t[k]``; or these
columns of one actuator named ``<actuator>/<column>``, as ``eha_replay --csv`` exports
one actuator of a run of several). Anything that cannot be fitted is a
``MeasuredRunError`` with a one-line reason.
"""

import csv
from dataclasses import dataclass, field
import math
import os
from typing import Dict, Optional

import numpy as np

from ..model.parameters import EhaParameters, PARAMETER_INFO, ParameterError, preset, PRESETS

__all__ = ['CSV_NEEDED', 'CSV_USED', 'MeasuredRun', 'MeasuredRunError', 'MIN_DURATION_S',
           'nominal_parameters', 'read_measured']

# The CSV's columns: those needed, and those used when present.
CSV_NEEDED = ('t', 'command', 'load_torque', 'measured_angle')
CSV_USED = ('current', 'pressure')
# A run shorter than this cannot show the loop's response (its time constants are a
# few tens of ms, the integrator's seconds).
MIN_DURATION_S = 0.5


class MeasuredRunError(ValueError):
    """A measured run that cannot be used; the message says which file and why."""


@dataclass
class MeasuredRun:
    """What identification fits: ``K`` steps of ``dt`` [s] from rest at angle 0.

    ``command`` [rad] and ``load`` [N*m] (K,): the inputs of each step; ``samples``
    (M,): the steps (0-based: the state after step ``samples[j]``) at which
    ``signals[name]`` (M,) were measured, ``measured_angle`` always, ``current`` and
    ``pressure`` when recorded; ``params``: the nominal parameters of the run (those
    recorded, or the defaults); ``source``: what was read.
    """

    dt: float
    command: np.ndarray
    load: np.ndarray
    samples: np.ndarray
    signals: Dict[str, np.ndarray]
    params: EhaParameters
    source: str
    model: str = 'first_order'
    notes: list = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        """The run's length [s]."""
        return len(self.command) * self.dt


def nominal_parameters(values: Dict[str, object], base: Optional[EhaParameters] = None
                       ) -> EhaParameters:
    """Return the ``EhaParameters`` of flat parameter ``values`` (a run's, a params file's).

    ``preset`` names the base set (default ``base`` or the reversible preset); the other
    names that are parameters replace its values, the rest (faults, node settings) are
    ignored.

    :raises ParameterError: an unknown preset or an invalid value.
    """
    name = values.get('preset')
    if name is not None and name not in PRESETS:
        raise ParameterError('preset', 'one of ' + ', '.join(PRESETS), name)
    params = preset(str(name)) if name is not None else (base or preset('reversible'))
    changes = {key: float(value) for key, value in values.items() if key in PARAMETER_INFO}
    return params.replace(**changes) if changes else params


def read_measured(path: str, params: Optional[EhaParameters] = None) -> MeasuredRun:
    """Return the ``MeasuredRun`` at ``path``: a CSV (``.csv``), else a run file or bag.

    ``params``, when given, replace the nominal parameters the file has.

    :raises MeasuredRunError: no such file, missing columns or signals, NaN samples, a
        non-uniform time base, or a run shorter than ``MIN_DURATION_S``.
    """
    if not os.path.exists(path):
        raise MeasuredRunError(f'{path}: no such file or directory')
    if os.path.isfile(path) and path.lower().endswith('.csv'):
        run = _read_csv(path, params)
    else:
        run = _read_run_file(path, params)
    for name, values in run.signals.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise MeasuredRunError(f'{path}: {name} is not finite at sample {bad[0]} '
                                   f'({bad.size} samples); remove or fill them')
    if not (np.isfinite(run.command).all() and np.isfinite(run.load).all()):
        raise MeasuredRunError(f'{path}: the command or the load is not finite')
    if run.duration_s < MIN_DURATION_S or len(run.samples) < 10:
        raise MeasuredRunError(f'{path}: {run.duration_s:g} s of data: too short to identify '
                               f'anything (at least {MIN_DURATION_S:g} s)')
    return run


def _actuator_prefix(path: str, header) -> str:
    """Return ``<actuator>/`` of a CSV of one actuator's named columns, else ''.

    :raises MeasuredRunError: the columns of several actuators.
    """
    if 'measured_angle' in header:
        return ''
    actuators = sorted({name[:-len('/measured_angle')] for name in header
                        if name.endswith('/measured_angle')})
    if len(actuators) > 1:
        raise MeasuredRunError(f'{path}: columns of several actuators ({", ".join(actuators)})'
                               ': give a CSV of one')
    return f'{actuators[0]}/' if actuators else ''


def _read_csv(path: str, params: Optional[EhaParameters]) -> MeasuredRun:
    """Read a CSV of a rig or of ``eha_sim --csv``."""
    try:
        with open(path, newline='') as stream:
            reader = csv.reader(stream)
            header = [name.strip() for name in next(reader, [])]
            prefix = _actuator_prefix(path, header)
            named = {name: name if name == 't' else prefix + name
                     for name in CSV_NEEDED + CSV_USED}
            missing = [named[name] for name in CSV_NEEDED if named[name] not in header]
            if missing:
                raise MeasuredRunError(f'{path}: missing column(s) {", ".join(missing)} '
                                       f'(needed: {", ".join(CSV_NEEDED)})')
            wanted = [name for name in CSV_NEEDED + CSV_USED if named[name] in header]
            index = [header.index(named[name]) for name in wanted]
            rows = []
            for number, row in enumerate(reader, start=2):
                if not row:
                    continue
                try:
                    rows.append([float(row[i]) if row[i].strip() else math.nan for i in index])
                except (IndexError, ValueError):
                    raise MeasuredRunError(f'{path}: line {number}: not a row of numbers '
                                           f'for {", ".join(wanted)}') from None
    except (OSError, UnicodeDecodeError) as error:
        raise MeasuredRunError(f'{path}: cannot be read ({error})') from None
    data = np.array(rows, dtype=float).reshape(-1, len(wanted))
    columns = {name: data[:, j] for j, name in enumerate(wanted)}
    t = columns['t']
    if len(t) < 2:
        raise MeasuredRunError(f'{path}: {len(t)} row(s): too short to identify anything')
    if not np.isfinite(t).all():
        raise MeasuredRunError(f'{path}: the time column t is not finite everywhere')
    steps = np.diff(t)
    dt = float(np.median(steps))
    if not dt > 0 or np.max(np.abs(steps - dt)) > 1e-3 * dt:
        raise MeasuredRunError(f'{path}: t is not uniform and increasing (one row per step)')
    signals = {name: columns[name] for name in ('measured_angle',) + CSV_USED
               if name in columns}
    return MeasuredRun(dt=dt, command=columns['command'], load=columns['load_torque'],
                       samples=np.arange(len(t)), signals=signals,
                       params=params or preset('reversible'), source=f'CSV {path}')


def _read_run_file(path: str, params: Optional[EhaParameters]) -> MeasuredRun:
    """Read a run file or bag directory through the replay (the inputs per step)."""
    from ..recording.run_file import read_run, RunFileError
    from ..sim.replay import replay_run
    try:
        run = read_run(path)
    except RunFileError as error:
        raise MeasuredRunError(str(error).splitlines()[0]) from None
    actuators = run.info.actuator_set()
    if len(actuators.names) != 1:
        raise MeasuredRunError(f'{path}: a run of {len(actuators.names)} actuators; '
                               'identification takes a run of one')
    if 'measured_angle' not in run.outputs or not len(run.output_steps):
        raise MeasuredRunError(f'{path}: no measured angle (joint_states) recorded')
    try:
        replay = replay_run(run)
    except (ParameterError, ValueError) as error:
        raise MeasuredRunError(f'{path}: its inputs cannot be read back ({error})') from None
    samples = np.asarray(run.output_steps, dtype=np.int64) - 1
    keep = (samples >= 0) & (samples < len(replay.command))
    signals = {name: np.asarray(run.outputs[name], dtype=float)[keep]
               for name in ('measured_angle',) + CSV_USED if name in run.outputs}
    nominal = params or replay.params[0]
    return MeasuredRun(dt=replay.dt, command=np.ascontiguousarray(replay.command[:, 0]),
                       load=np.ascontiguousarray(replay.load[:, 0]), samples=samples[keep],
                       signals=signals, params=nominal, source=f'run {path}',
                       model=run.info.model)
