"""What a model runs: the step's range, the sub-step budget, and a trial step before use.

The rules here need the model and its step ``dt`` as well as the parameters (which
``EhaParameters.validate`` keeps finite). Both models and the fleet apply them whenever
they are built and whenever their ``params`` is replaced, before anything is changed;
``runnable.check_runnable`` applies the very same rules without building a model. A
refusal is a ``ParameterError`` naming the parameter (for a combination, the one most
likely at fault) and the rule, limits and values included. The limits and why, with their
measured costs: docs/parameters.md, "The limits and why".
"""

import math
from typing import Callable, Optional, Tuple

import numpy as np

from .faults import Faults
from .layout import new_arrays, NO_FAILED_AFTER, NO_FLAGS_AFTER, NO_FLOATS_AFTER, STEP
from .parameters import (distance_from_default, EhaParameters, most_extreme,
                         PARAMETER_INFO, ParameterError)
from .step_bounds import MAX_RATE_HZ, MAX_STEP_S, MIN_STEP_S

__all__ = ['COMMAND_LIMIT_RAD', 'LOAD_LIMIT_NM', 'MAX_RATE_HZ', 'MAX_SPOOL_STEPS', 'MAX_STEP_S',
           'MAX_SUBSTEPS', 'MAX_SUBSTEPS_PER_S', 'MIN_STEP_S', 'check_faults', 'check_row',
           'check_spool',
           'check_realtime_step', 'check_step', 'max_substeps', 'substep_count']

MAX_SUBSTEPS = 10_000
MAX_SUBSTEPS_PER_S = 1.0e7
MAX_SPOOL_STEPS = 1.0e8

# Finite inputs are clipped to these magnitudes (``actuator.clip_inputs``) so that every
# product in a step stays finite. Both are far beyond anything physical (the stops are
# within one turn, the stall torque is tens of N*m), so the clip never changes a realistic
# run.
COMMAND_LIMIT_RAD = 1.0e6
LOAD_LIMIT_NM = 1.0e9

# The trial: from rest, TRIAL_STEPS steps with each (Com [rad], TLD [N*m]) in turn.
TRIAL_INPUTS = ((0.0, 0.0), (COMMAND_LIMIT_RAD, LOAD_LIMIT_NM),
                (COMMAND_LIMIT_RAD, -LOAD_LIMIT_NM), (-COMMAND_LIMIT_RAD, LOAD_LIMIT_NM),
                (-COMMAND_LIMIT_RAD, -LOAD_LIMIT_NM), (0.0, 0.0))
TRIAL_STEPS = 2
_SPOOL = ('flapper_stiffness_nm_per_m', 'spool_rate_gain_per_s', 'feedback_stiffness_nm_per_m')
_SUBSTEP = ('inertia_kg_m2', 'motor_damping_nm_s_per_rad', 'pressure_gain_pa_per_m',
            'flow_gain_m2_per_s', 'displacement_m3_per_rad')


def check_step(dt: float) -> float:
    """Return the model step ``dt`` [s] as a float, or refuse it.

    :raises ParameterError: named ``dt``, when it is not a real number in
        (0, ``MAX_STEP_S``].
    """
    if isinstance(dt, bool) or not isinstance(dt, (int, float)):
        raise ParameterError('dt', 'a real number [s]', dt)
    if not (math.isfinite(dt) and 0.0 < dt <= MAX_STEP_S):
        raise ParameterError('dt', f'in (0, {MAX_STEP_S:g}] s, the model step', dt)
    return float(dt)


def check_realtime_step(dt: float) -> float:
    """Return the step ``dt`` [s] of a model run in real time, or refuse it.

    :raises ParameterError: named ``dt``, when it is not in [``MIN_STEP_S``,
        ``MAX_STEP_S``] (a node's ``rate`` = 1/dt of 1 Hz to ``MAX_RATE_HZ``).
    """
    dt = check_step(dt)
    if dt < MIN_STEP_S:
        raise ParameterError(
            'dt', f'in [{MIN_STEP_S:g}, {MAX_STEP_S:g}] s, the model step in real time (a '
            f'rate 1/dt of {1.0 / MAX_STEP_S:g} to {MAX_RATE_HZ:g} Hz)', dt)
    return dt


def max_substeps(dt: float) -> int:
    """Return the most second-order sub-steps a step ``dt`` [s] may take (at least 1).

    ``min(MAX_SUBSTEPS, dt*MAX_SUBSTEPS_PER_S)``: a bound on one step's work and on the
    work of one second of model time.
    """
    return max(1, min(MAX_SUBSTEPS, math.floor(dt * MAX_SUBSTEPS_PER_S * (1.0 + 1e-12))))


def substep_count(params: EhaParameters, dt: float,
                  max_substep_s: Optional[float] = None) -> int:
    """Return the number of second-order sub-steps of a step ``dt`` [s], or refuse it.

    The sub-step is at most ``max_substep_s`` [s], by default J/Ceq (half the explicit
    integration's stability limit 2*J/Ceq), so the count is ``ceil(dt/(J/Ceq))``, and it
    may not exceed ``max_substeps(dt)``.

    :raises ParameterError: named ``max_substep_s`` when that is not finite and > 0, or
        when it is given and too small; else, when J/Ceq is too small, named J
        (``inertia_kg_m2``) or, if one is farther from its default, CM, GP, GQ or Disp
        (the terms of Ceq), the message giving Ceq, dt, the count needed and the limit.
    """
    if max_substep_s is None:
        limit = params.inertia_kg_m2 / params.equivalent_damping
    else:
        if (isinstance(max_substep_s, bool) or not isinstance(max_substep_s, (int, float))
                or not (math.isfinite(max_substep_s) and max_substep_s > 0.0)):
            raise ParameterError('max_substep_s', 'a finite number > 0 [s]', max_substep_s)
        limit = max_substep_s
    allowed = max_substeps(dt)
    needed = dt / limit * (1.0 - 1e-12) if limit > 0.0 else math.inf
    if not needed <= allowed:  # also refuses an infinite count
        budget = (f'more than the {allowed} allowed (at most {MAX_SUBSTEPS} per step and '
                  f'{MAX_SUBSTEPS_PER_S:g} per second of model time)')
        count = f'{math.ceil(needed)}' if needed < 1e9 else f'{needed:.3g}'
        if max_substep_s is not None:
            raise ParameterError(
                'max_substep_s', f'>= about {dt / allowed:.3g} s at dt = {dt:g} s: it needs '
                f'{count} sub-steps per step, {budget}', max_substep_s)
        name = most_extreme(params, _SUBSTEP)
        ceq = params.equivalent_damping
        case = (f'with Ceq = {ceq:.3g} N*m*s/rad and dt = {dt:g} s, the sub-step J/Ceq = '
                f'{limit:.3g} s needs {count} sub-steps per step, {budget}')
        if name == 'inertia_kg_m2':
            rule = f'>= about {ceq * dt / allowed:.3g} kg*m^2 here: {case}'
        else:
            rule = (f'a value for which J/Ceq >= about {dt / allowed:.3g} s (J = '
                    f'{params.inertia_kg_m2:g} kg*m^2): {case}')
        raise ParameterError(name, rule, getattr(params, name))
    return max(1, math.ceil(dt / limit * (1.0 - 1e-12)))


def check_faults(model_name: str, faults: Faults, params: EhaParameters, dt: float,
                 row) -> None:
    """Refuse ``faults`` that model ``model_name`` cannot run with ``params`` at ``dt``.

    ``row`` is the model's parameter row for ``params`` (its sub-step h). The rules
    beyond each fault's own range: the oscillation at most at the Nyquist frequency of
    the step, ``oscillation_hz <= 1/(2*dt)``; in bypass in the second-order model the
    bypass damping CB at most J/h, so that the explicit speed update
    ``omega*(1 - h*CB/J)`` stays stable and does not ring (as J/Ceq keeps it healthy).

    :raises ParameterError: named ``fault.<name>``, with the rule and the limit.
    """
    nyquist = 0.5 / dt
    if faults.oscillation_hz > nyquist:
        raise ParameterError('fault.oscillation_hz', f'<= {nyquist:g} Hz, half the model '
                             f'rate 1/dt at dt = {dt:g} s', faults.oscillation_hz)
    if model_name == 'second_order' and faults.bypass:
        limit = params.inertia_kg_m2 / row[STEP]
        if faults.bypass_damping_nm_s_per_rad > limit:
            raise ParameterError(
                'fault.bypass_damping_nm_s_per_rad', f'<= J/h = {limit:.6g} N*m*s/rad in '
                f'the second-order model (J = {params.inertia_kg_m2:g} kg*m^2, sub-step '
                f'h = {row[STEP]:.3g} s): the bypass speed update must stay stable',
                faults.bypass_damping_nm_s_per_rad)


def check_spool(params: EhaParameters, step_s: float) -> None:
    """Refuse a spool time constant tau_sv longer than ``MAX_SPOOL_STEPS`` steps ``step_s``.

    :raises ParameterError: naming the one of KF, GXF and KFB farthest from its default.
    """
    tau = params.servo_time_constant
    if not tau <= MAX_SPOOL_STEPS * step_s:
        name = most_extreme(params, _SPOOL)
        raise ParameterError(
            name, f'a value for which tau_sv = KF/(GXF*KFB) <= {MAX_SPOOL_STEPS:g} model '
            f'(sub-)steps (here tau_sv = {tau:.3g} s, step {step_s:.3g} s: exp(-step/tau_sv) '
            "and the spool's mean-decay factor would lose their precision)",
            getattr(params, name))


def _trial(kernel, row: list) -> str:
    """Return what went wrong in a trial of ``kernel`` with the parameter ``row``, or ''."""
    floats, flags = new_arrays(1)
    rows = np.array([row], dtype=float)
    for command, load in TRIAL_INPUTS:
        commands, loads = np.array([[command]]), np.array([[load]])
        for _ in range(TRIAL_STEPS):
            try:
                status = kernel(floats, flags, rows, commands, loads, 0, NO_FLOATS_AFTER,
                                NO_FLAGS_AFTER, NO_FAILED_AFTER)[0]
            except (ArithmeticError, ValueError) as error:
                return f'{type(error).__name__} ({error})'
            if status:
                return f'a non-finite state with Com = {command:g} rad and TLD = {load:g} N*m'
    return ''


def _failure(kernel, build, params: EhaParameters) -> str:
    """Return why ``params`` cannot be run (``build`` makes its row and facts), or ''."""
    try:
        row, _ = build(params)
        check_spool(params, row[STEP])
    except ParameterError as error:
        return str(error)
    except ArithmeticError as error:
        return f'{type(error).__name__} ({error}) in computing the parameter row'
    if not all(math.isfinite(value) for value in row):
        return 'a non-finite constant in the parameter row'
    return _trial(kernel, row)


def _culprit(kernel, build, params: EhaParameters) -> str:
    """Return the parameter whose default value lets ``params`` run (else the farthest).

    Tried from the farthest from its default (in orders of magnitude) on.
    """
    defaults = EhaParameters().as_dict()
    names = sorted(PARAMETER_INFO, key=lambda name: -distance_from_default(params, name))
    for name in names:
        if getattr(params, name) == defaults[name]:
            continue
        try:
            candidate = params.replace(**{name: defaults[name]})
        except ParameterError:
            continue
        if not _failure(kernel, build, candidate):
            return name
    return names[0]


def check_row(kernel: Callable, params: EhaParameters,
              build: Callable[[EhaParameters], Tuple[list, dict]]) -> tuple:
    """Return ``build(params)``, ``(row, facts)``, once the model can run its ``row``.

    ``kernel`` is the model's compiled step; ``build`` makes the ``layout.parameter_row``
    and the model's facts (e.g. its sub-steps) from an ``EhaParameters`` and may raise
    ``ParameterError`` itself. Then come the spool's rule and the trial (see the module
    docstring). Nothing but local arrays is touched.

    :raises ParameterError: naming the parameter at fault and the rule it broke.
    """
    failure = ''
    try:
        row, facts = build(params)
    except ArithmeticError as error:
        failure = f'{type(error).__name__} ({error}) in computing the parameter row'
    else:
        check_spool(params, row[STEP])
        if not all(math.isfinite(value) for value in row):
            failure = 'a non-finite constant in the parameter row'
        else:
            failure = _trial(kernel, row)
    if failure:
        name = _culprit(kernel, build, params)
        raise ParameterError(
            name, f'a value with which the model can step (its trial from rest gave '
            f'{failure}; with {name} at its default it does not)', getattr(params, name))
    return row, facts
