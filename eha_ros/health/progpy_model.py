"""One degradation of the actuator as a NASA ProgPy ``PrognosticsModel``.

ProgPy (``progpy`` on the package index) is the prognostics engineers' toolkit: models,
state estimators (UKF, particle filter), Monte Carlo prediction of the remaining useful
life. ``DegradationModel`` offers it one slowly varying degradation of the catalogue
(``friction_factor``, ``leakage_m3_per_s_pa``, ...) as two states, its ``damage`` and its
``rate`` of change per unit of operating time (a random walk on the rate: the process
noise), observed through its estimate from ``eha_identify`` (the measurement, with the
fit's uncertainty as its noise), both as a damage: the fraction of the way from healthy
to the failed threshold. Its event ``failed`` is the degradation reaching its
failed threshold (``verdicts.THRESHOLDS``); ``event_state`` is the fraction of the margin
from healthy to failed still left. So a series of identification runs over the
actuator's life is what ProgPy's estimators track, and its predictors give the
remaining time to failure. ``track`` runs ProgPy's UKF over such a series and its Monte
Carlo predictor from the last estimate.

The time unit is the caller's (hours, flights): the rates and the life are in it.
"""

from typing import Dict, Sequence

import numpy as np
from progpy import PrognosticsModel

from .verdicts import HEALTHY_VALUES, THRESHOLDS

__all__ = ['DegradationModel', 'track']

_MAGNITUDE = ('valve_bias_a', 'sensor_bias_rad')
# The Monte Carlo futures' steps in a horizon: the time to failure is found to within
# horizon/_STEPS, after the step at which the damage reaches 1.
_STEPS = 2000


class DegradationModel(PrognosticsModel):
    """``damage`` and ``rate`` of one degradation; output ``damage``; event ``failed``.

    ``damage`` is the degradation as the fraction of its way from healthy (0) to its
    failed threshold (1): ``(value - healthy)/(failed - healthy)``, ``|value|/failed``
    for a bias (``damage``), so that ProgPy's filters work on numbers of order 1
    whatever the unit (a leakage is of order 1e-14 m^3/(s*Pa)). Keyword arguments as
    ProgPy's (``process_noise``, ``measurement_noise``, ...), and ``name``: the
    catalogue field (default ``friction_factor``), ``damage0`` and ``rate0``: the
    initial state (default: healthy, not changing).
    """

    inputs = []
    states = ['damage', 'rate']
    outputs = ['damage']
    events = ['failed']
    default_parameters = {'name': 'friction_factor', 'damage0': 0.0, 'rate0': 0.0,
                          'process_noise': {'damage': 0.0, 'rate': 1e-4},
                          'measurement_noise': {'damage': 0.01}}

    def margin(self) -> float:
        """Return the degradation's margin from healthy to failed (a damage of 1)."""
        name = self.parameters['name']
        if name not in THRESHOLDS or isinstance(HEALTHY_VALUES[name], bool):
            raise ValueError(f'name: one of the continuous degradations (got {name!r})')
        failed = THRESHOLDS[name][1]
        return failed if name in _MAGNITUDE else failed - float(HEALTHY_VALUES[name])

    def damage(self, value: float) -> float:
        """Return the damage of ``value`` (the catalogue's unit) of this degradation."""
        name, margin = self.parameters['name'], self.margin()
        if name in _MAGNITUDE:
            return abs(value) / margin
        return (value - float(HEALTHY_VALUES[name])) / margin

    def initialize(self, u=None, z=None):
        """Return the initial state: ``damage0`` and ``rate0``."""
        self.margin()  # refuses a name that is not a continuous degradation
        return self.StateContainer({'damage': self.parameters['damage0'],
                                    'rate': self.parameters['rate0']})

    def next_state(self, x, u, dt: float):
        """Return the state after ``dt``: the damage moved at its rate, the rate kept."""
        return self.StateContainer(np.array([np.atleast_1d(x['damage'] + x['rate'] * dt),
                                             np.atleast_1d(x['rate'])]))

    def output(self, x):
        """Return the observed damage (``eha_identify``'s estimate, as a damage)."""
        return self.OutputContainer(np.array([np.atleast_1d(x['damage'])]))

    def event_state(self, x) -> Dict[str, float]:
        """Return the fraction of the margin to the failed threshold left (1 healthy)."""
        return {'failed': np.clip(1.0 - x['damage'], 0.0, 1.0)}

    def threshold_met(self, x) -> Dict[str, bool]:
        """Return whether the degradation is at or beyond its failed threshold."""
        return {'failed': x['damage'] >= 1.0}


def track(name: str, times: Sequence[float], values: Sequence[float],
          uncertainties: Sequence[float], rate_noise: float, horizon: float,
          samples: int = 200, seed: int = 0) -> dict:
    """Track one degradation over a series of estimates; predict its time to failure.

    ``times`` (increasing) and ``values`` with their ``uncertainties`` (the catalogue's
    unit): the estimates of ``name`` from successive runs. ProgPy's
    ``UnscentedKalmanFilter`` takes them in turn, the rate's random walk of
    ``rate_noise`` damage per time unit per square-root time unit; its ``MonteCarlo``
    predictor then runs ``samples`` futures from the last state for at most ``horizon``,
    in steps of ``horizon``/2000.
    Returns ``{'damage', 'rate'`` (the filtered state's means, damage per time unit),
    ``'rate_sd'``, ``'time_to_failure'`` (the median time from the last estimate to the
    failed threshold; None when fewer than half the samples reach it within the
    horizon), ``'reached'`` (the fraction that did)}.
    """
    from progpy.predictors import MonteCarlo
    from progpy.state_estimators import UnscentedKalmanFilter
    from progpy.uncertain_data import MultivariateNormalDist
    model = DegradationModel(name=name)
    damages = [model.damage(float(v)) for v in values]
    noise = max(float(np.mean(uncertainties)) / abs(model.margin()), 1e-6)
    model = DegradationModel(name=name, damage0=damages[0],
                             process_noise={'damage': 0.0, 'rate': rate_noise},
                             measurement_noise={'damage': noise})
    # The first estimate, and a rate not known yet (one whole margin per time unit).
    start = MultivariateNormalDist(['damage', 'rate'], [damages[0], 0.0],
                                   np.diag([noise ** 2, 1.0]))
    estimator = UnscentedKalmanFilter(model, start, t0=float(times[0]),
                                      Q=np.diag([1e-12, rate_noise ** 2]),
                                      R=np.diag([noise ** 2]))
    for t, damage in zip(times[1:], damages[1:]):
        estimator.estimate(float(t), {}, {'damage': damage}, dt=float(t) - estimator.t)
    np.random.seed(seed)
    prediction = MonteCarlo(model).predict(
        estimator.x, n_samples=samples, dt=max(horizon / _STEPS, 1e-9), horizon=horizon,
        save_freq=horizon, t0=float(times[-1]))
    events = [t for t in prediction.time_of_event.key('failed') if t is not None]
    reached = len(events) / samples
    mean, covariance = estimator.x.mean, estimator.x.cov
    return {'damage': float(mean['damage']), 'rate': float(mean['rate']),
            'rate_sd': float(np.sqrt(covariance[1][1])),
            'time_to_failure': float(np.median(events)) - float(times[-1])
            if reached >= 0.5 else None, 'reached': reached}
