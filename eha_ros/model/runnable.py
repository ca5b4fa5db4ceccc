"""One check for a node about to build or reconfigure a model: can it run the set.

``check_runnable(model_name, params, dt)`` applies the rules a model applies when it is
built (``make_model``) or when its ``params`` is replaced (the derived constants, the
second-order sub-step budget, a trial step on a copy) and the real-time bound on the step
(see ``limits``, whose module docstring gives the limits and why). It builds no model and
touches none, so a node can call it at start-up and on every parameter request, and
refuse a set before anything changes.
"""

from typing import Optional

from .faults import Faults
from .first_order import FirstOrderModel
from .limits import (check_faults, check_realtime_step, MAX_RATE_HZ, MAX_STEP_S, MAX_SUBSTEPS,
                     max_substeps, MAX_SUBSTEPS_PER_S, MIN_STEP_S)
from .parameters import EhaParameters, ParameterError
from .second_order import SecondOrderModel

__all__ = ['MAX_RATE_HZ', 'MAX_STEP_S', 'MAX_SUBSTEPS', 'MAX_SUBSTEPS_PER_S', 'MIN_STEP_S',
           'MODELS', 'check_runnable', 'max_substeps']

MODELS = {model.name: model for model in (FirstOrderModel, SecondOrderModel)}


def check_runnable(model_name: str, params: EhaParameters, dt: float,
                   max_substep_s: Optional[float] = None,
                   faults: Optional[Faults] = None) -> None:
    """Refuse what ``make_model`` would refuse, or a step too short for real time.

    Returns None when the model can run ``params`` at the step ``dt`` [s] (a node's
    ``1/rate``); the model in use, if any, is never involved.

    :param model_name: ``first_order`` or ``second_order``.
    :param params: the full parameter set to run (already validated, as every
        ``EhaParameters`` is).
    :param dt: the model step [s].
    :param max_substep_s: the second-order model's bound on its sub-step [s] (default
        J/Ceq); ignored by the first-order model.
    :param faults: the ``faults.Faults`` to inject, checked as ``model.faults = faults``
        checks them (``limits.check_faults``); None: no fault.
    :raises ParameterError: naming the parameter at fault and the rule: ``model``, ``dt``
        (out of [``MIN_STEP_S``, ``MAX_STEP_S``]: a rate above ``MAX_RATE_HZ``),
        ``inertia_kg_m2`` (more sub-steps than ``max_substeps(dt)``), or the parameter of
        a derived constant, of the spool's precision or of a failed trial step, or
        ``fault.<name>`` (an oscillation above the Nyquist frequency, a second-order
        bypass damping above J/h).
    :raises TypeError: ``params`` is not an ``EhaParameters`` or ``faults`` not ``Faults``.
    """
    if model_name not in MODELS:
        raise ParameterError('model', 'one of ' + ', '.join(MODELS), model_name)
    check_realtime_step(dt)
    model = MODELS[model_name]
    options = {'max_substep_s': max_substep_s} if model is SecondOrderModel else {}
    row, _ = model.checked_row(params, dt, **options)
    if faults is not None:
        if not isinstance(faults, Faults):
            raise TypeError(f'faults: must be Faults (got {type(faults).__name__})')
        check_faults(model_name, faults, params, dt, row)
