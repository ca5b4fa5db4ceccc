"""The degradations that explain a measured run: a simulation-based fit on the fleet.

The cited method (Dalla Vedova, Maggiore, Pace 2014) fits the first-order model's fault
parameters to the measured response. Here each candidate set of degradations is one
member of an ``ActuatorFleet``, so a whole population is simulated over the run in one
kernel call per stretch between two samples; an evolution strategy searches the
bounded space ``SEARCH`` one generation (one fleet) at a time, and a
Gauss-Newton refinement from its best point, with its Jacobian evaluated as one fleet
too, ends the fit. The cost is the sum of squared residuals of the measured angle, and
of the current and pressure when the run has them, each divided by its channel's range
in the search and by its noise floor in the refinement (``Population.weigh``). Every
candidate's loop is given the run's sensor noise (``sensor_noise``) through its command,
one realisation for all; the refinement is repeated with a few, their mean the
estimate.
The optimiser is CMA-ES (``cma``) by default, differential evolution on request: both
were measured on the same runs (docs/prognostics.md, "The optimiser").

Uncertainty and identifiability come from the same Jacobian J of the weighted residuals:
the covariance ``(J^T J/s^2 + 12 I)^-1`` with ``s^2`` the residual variance (the search
box as a uniform prior) plus the spread of the fits with the other noise realisations,
one standard deviation per estimate, and the correlation of
each pair: a pair correlated beyond
``CONFOUNDED`` is reported as not separable by this run, and an estimate whose
deviation exceeds a tenth of its margin to the degraded threshold
(``verdicts.resolution``) is not identified: its verdict says so. A jam and a stuck spool are
discrete: each is tried at every onset of a grid (one fleet member per onset) and kept
when it explains the run much better than the continuous fit.
"""

from dataclasses import dataclass, field
import math
import time
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from .measured import MeasuredRun
from .verdicts import healthy_range, HEALTHY_VALUES, resolution, verdict
from ..model.faults import FAULT_INFO, Faults
from ..model.fleet import ActuatorFleet, state_array, state_source, StateSource

__all__ = ['CONFOUNDED', 'Identification', 'NOISE_SEED', 'SEARCH', 'identify', 'Population',
           'sensor_noise']

# name -> (low, high): the box searched, in the catalogue's units, inside its ranges.
SEARCH = {
    'friction_factor': (0.3, 8.0),
    'leakage_m3_per_s_pa': (0.0, 5e-13),
    'supply_factor': (0.4, 1.0),
    'valve_bias_a': (-2e-3, 2e-3),
    'torque_motor_factor': (0.3, 1.0),
    'sensor_bias_rad': (-0.02, 0.02),
    'backlash_rad': (0.0, 0.02),
}
DISCRETE = ('jam', 'spool_stuck')
# A pair of estimates correlated beyond this is not separated by the run.
CONFOUNDED = 0.95
# A discrete fault is kept when its cost is below this fraction of the continuous fit's.
DISCRETE_GAIN = 0.5
_ONSET_S = 0.1  # the grid of onsets tried for a jam or a stuck spool
NOISE_SEED = 1  # the seed of the sensor noise every candidate's loop is given
_REWEIGHTINGS = 2  # the refinements, each after the channels are weighed anew
_REALISATIONS = 5  # the noise realisations the fit is refined with (a noisy run)


class Population:
    """The measured run and its nominal actuator; simulates populations of candidates.

    ``names``: the degradations fitted (``SEARCH`` keys). A candidate is a vector ``u``
    in [0, 1]^D, the position of each in its ``SEARCH`` box. The cost uses the run's
    samples about ``every_s`` apart (``samples``, ``signals``): the loop's fastest time
    constants are tens of ms.
    """

    def __init__(self, run: MeasuredRun, names: Sequence[str] = tuple(SEARCH),
                 model: str = 'first_order', every_s: float = 0.005,
                 noise_rad: Optional[float] = None) -> None:
        """Keep ``run``'s samples ``every_s`` [s] apart and their channels' weights.

        ``noise_rad``: the position sensor's noise, default ``sensor_noise(run)``; every
        candidate is simulated with it, inside its loop (``command``).
        """
        self.run = run
        self.noise_rad = sensor_noise(run) if noise_rad is None else float(noise_rad)
        # The noise is inside the loop (the controller sees the measured angle), and in
        # a loop with friction or backlash it changes the mean response, not only the
        # measurement: it dithers the stick-slip and the play. A candidate simulated
        # without it is the truth of a noiseless run, and the fit of a noisy one moves
        # friction and backlash off their values to make up the difference. The loop
        # sees Com - (theta + n), so each candidate is given the command minus a noise
        # n of the run's level: the same error, and its angle without the noise. Every
        # candidate has the same n (common random numbers, seed ``NOISE_SEED``), so the
        # costs of two candidates differ by their degradations alone.
        self.reseed(NOISE_SEED)
        self.names = tuple(names)
        self.model = model
        self.low = np.array([SEARCH[n][0] for n in self.names])
        self.span = np.array([SEARCH[n][1] - SEARCH[n][0] for n in self.names])
        spacing = float(np.median(np.diff(run.samples))) if len(run.samples) > 1 else 1.0
        keep = np.arange(0, len(run.samples), max(1, int(round(every_s / (run.dt * spacing)))))
        self.samples = run.samples[keep]
        self.channels = tuple(run.signals)
        self.signals = {c: run.signals[c][keep] for c in self.channels}
        self.measured = np.concatenate([self.signals[c] for c in self.channels])
        self.weights = np.concatenate([
            np.full(len(keep), 1.0 / _range(c, self.signals[c])) for c in self.channels])
        self.evaluations = 0

    def reseed(self, seed: int) -> None:
        """Give every candidate's loop the noise realisation ``seed`` (``command``)."""
        noise = np.random.default_rng(seed).standard_normal(len(self.run.command))
        self.command = self.run.command - self.noise_rad * noise

    def weigh(self, u: np.ndarray) -> Dict[str, float]:
        """Weigh each channel by the inverse of its residual's rms at candidate ``u``.

        The residual a channel keeps at the truth is its noise floor, which is not its
        range's share: the sensor noise enters the loop, so the current and the pressure
        carry it amplified, and a stick-slip or a stall the noise moves by a few
        milliseconds leaves spikes of megapascals. Weighed by its own floor each channel
        counts as its information (the cost becomes the likelihood with one unknown
        variance per channel), and none buys a better fit of its spikes with a worse
        fit of the others. Returns the rms of each channel (its unit).
        """
        predicted = self.simulate([self.faults(u)])[0]
        count, rms, weights = len(self.samples), {}, []
        for c, channel in enumerate(self.channels):
            error = predicted[c * count:(c + 1) * count] - self.signals[channel]
            error = error[np.isfinite(error)]
            rms[channel] = float(np.sqrt(np.mean(error ** 2))) if len(error) else math.inf
            floor = _FLOOR * _range(channel, self.signals[channel])
            weights.append(np.full(count, 1.0 / min(max(rms[channel], floor),
                                                    _range(channel, self.signals[channel]))))
        self.weights = np.concatenate(weights)
        return rms

    def values(self, u: np.ndarray) -> Dict[str, float]:
        """Return the degradations ``{name: value}`` of one candidate ``u``."""
        x = self.low + self.span * np.clip(u, 0.0, 1.0)
        return {name: float(value) for name, value in zip(self.names, x)}

    def faults(self, u: np.ndarray, **fixed: object) -> Faults:
        """Return the ``Faults`` of candidate ``u`` (with ``fixed`` fields added)."""
        return Faults(**self.values(u), **fixed)

    def simulate(self, fault_sets: Sequence[Faults],
                 onsets: Optional[Sequence[int]] = None) -> np.ndarray:
        """Return the predicted channels of each set, shape (S, total samples).

        Every set is one member of one fleet, advanced from sample to sample in one
        kernel call each; member i's faults are injected at step ``onsets[i]`` (default
        0: from the start). At each sample the kernel's rows the channels live in are
        copied (``fleet.state_arrays``, ``state_source``), the channels read from the
        copies at the end (``state_array``).
        """
        run, n = self.run, len(fault_sets)
        fleet = ActuatorFleet(self.model, run.params, n=n, dt=run.dt)
        onsets = np.zeros(n, dtype=np.int64) if onsets is None else np.asarray(onsets)
        for i in np.flatnonzero(onsets == 0):
            fleet.set_faults(int(i), fault_sets[i])
        commands = np.repeat(self.command[:, None], n, axis=1)
        loads = np.repeat(run.load[:, None], n, axis=1)
        due: Dict[int, List[int]] = {}
        for i in np.flatnonzero(onsets > 0):
            due.setdefault(int(onsets[i]), []).append(int(i))
        sources = [state_source(channel) for channel in self.channels]
        float_rows, flag_rows = set(), set()
        for source in sources:
            if source.kind == StateSource.MEASURED:
                float_rows |= {source.row, source.measured_row}
                flag_rows.add(source.faulted_row)
            elif source.kind == StateSource.FLOAT:
                float_rows.add(source.row)
            else:
                flag_rows.add(source.row)
        float_rows, flag_rows = sorted(float_rows), sorted(flag_rows)
        floats, flags = fleet.state_arrays
        # Every row's place kept (the layout's), only those rows filled.
        taken_floats = np.empty((len(self.samples),) + floats.shape, dtype=floats.dtype)
        taken_flags = np.empty((len(self.samples),) + flags.shape, dtype=flags.dtype)
        ends = self.samples + 1
        stops = np.union1d(ends, np.array(sorted(due), dtype=np.int64))
        j, step = 0, 0
        for stop in stops:
            stop = int(stop)
            if stop > step:
                fleet.advance(commands[step:stop], loads[step:stop])
                step = stop
            for i in due.get(step, ()):
                fleet.set_faults(i, fault_sets[i])
            while j < len(ends) and ends[j] == step:
                taken_floats[j, float_rows] = floats[float_rows]
                taken_flags[j, flag_rows] = flags[flag_rows]
                j += 1
        out = [np.asarray(state_array(channel, taken_floats, taken_flags), dtype=float).T
               for channel in self.channels]  # each (n, samples)
        self.evaluations += n
        return np.concatenate(out, axis=1)

    def residuals(self, fault_sets: Sequence[Faults],
                  onsets: Optional[Sequence[int]] = None) -> np.ndarray:
        """Return the weighted residuals of each set, shape (S, total samples)."""
        predicted = self.simulate(fault_sets, onsets)
        residuals = (predicted - self.measured) * self.weights
        residuals[~np.isfinite(residuals)] = 1e3  # a member that failed explains nothing
        return residuals

    def costs(self, population: np.ndarray) -> np.ndarray:
        """Return the cost of each candidate, ``population`` of shape (S, D)."""
        return np.sum(self.residuals([self.faults(u) for u in population]) ** 2, axis=1)


def sensor_noise(run: MeasuredRun) -> float:
    """Return the standard deviation [rad] of the white noise on ``run``'s measured angle.

    From the second differences of successive samples: the noise's are 6 times its
    variance, the loop's own motion between two milliseconds is far smaller, and their
    median absolute deviation (x1.4826, a normal's) ignores the steps and the stops.
    """
    angle = run.signals['measured_angle']
    if len(angle) < 3:
        return 0.0
    second = np.diff(angle, 2)
    return float(1.4826 * np.median(np.abs(second - np.median(second))) / math.sqrt(6.0))


def _range(channel: str, values: np.ndarray) -> float:
    """Return a channel's range (its weight's inverse), at least ``_SMALLEST[channel]``."""
    return max(float(np.ptp(values)) if len(values) else 0.0, _SMALLEST[channel])


# The least range a channel is weighted by: a run that barely moves is not weighted as
# if its few micro-radians were the signal.
_SMALLEST = {'measured_angle': 1e-3, 'current': 1e-4, 'pressure': 1e5}
# The least residual rms a channel is weighed by, as a fraction of its range: a channel
# fitted exactly (a run without noise) is not weighted without bound.
_FLOOR = 1e-6


@dataclass
class Identification:
    """The result of ``identify``: estimates, uncertainties, verdicts, the fit."""

    estimates: Dict[str, dict]
    verdicts: Dict[str, dict]
    identifiability: dict
    residual: dict
    fitted: Dict[str, np.ndarray]
    measured: Dict[str, np.ndarray]
    time_s: np.ndarray
    cost: float
    evaluations: int
    wall_time_s: float
    source: str
    optimiser: str
    noise_rad: float = 0.0
    noise_given: bool = False
    notes: List[str] = field(default_factory=list)

    def as_json(self) -> dict:
        """Return the machine-readable report (no arrays but the residual summary)."""
        return {'source': self.source, 'estimates': self.estimates, 'verdicts': self.verdicts,
                'identifiability': self.identifiability, 'residual': self.residual,
                'cost': self.cost, 'evaluations': self.evaluations,
                'wall_time_s': self.wall_time_s, 'optimiser': self.optimiser,
                'sensor_noise': {'rad': self.noise_rad,
                                 'source': 'given' if self.noise_given else 'estimated'},
                'notes': self.notes}

    def table(self) -> str:
        """Return the human report: one row per degradation, then the residual."""
        lines = [f'{"degradation":<22} {"estimate":>12} {"+-":>10} {"unit":<11} '
                 f'{"healthy range":<22} verdict (threshold)']
        for name, estimate in self.estimates.items():
            value, sigma = estimate['value'], estimate['uncertainty']
            shown = str(value).lower() if isinstance(value, bool) else f'{value:.4g}'
            spread = '' if sigma is None else f'{sigma:.2g}'
            judged = self.verdicts[name]
            lines.append(f'{name:<22} {shown:>12} {spread:>10} {FAULT_INFO[name][0]:<11} '
                         f'{estimate["healthy_range"]:<22} {judged["verdict"]} '
                         f'({judged["threshold"]})')
        for channel, summary in self.residual.items():
            lines.append(f'residual {channel}: rms {summary["rms"]:.3g}, '
                         f'max {summary["max"]:.3g} ({summary["unit"]})')
        lines.append(f'sensor noise: {self.noise_rad:.3g} rad ' + (
            '(given)' if self.noise_given else
            "(estimated from the measured angle's second differences)"))
        for pair in self.identifiability.get('confounded', []):
            lines.append(f'not separable: {pair["names"][0]} and {pair["names"][1]} '
                         f'(correlation {pair["correlation"]:+.3f})')
        lines.extend(self.notes)
        return '\n'.join(lines)


def identify(run: MeasuredRun, names: Sequence[str] = tuple(SEARCH), seed: int = 0,
             optimiser: str = 'cma', popsize: int = 16, maxiter: int = 60,
             model: str = 'first_order', discrete: bool = True,
             noise_rad: Optional[float] = None) -> Identification:
    """Fit ``names`` (and, with ``discrete``, a jam or a stuck spool) to ``run``.

    ``optimiser``: ``cma`` (CMA-ES) or ``de`` (scipy's differential evolution), about
    ``popsize`` members per generation (DE: a multiple of D), at most ``maxiter``
    generations, each one fleet; ``seed`` makes the fit repeatable. ``noise_rad``: the
    position sensor's noise the candidates are simulated with (default: estimated from
    the run, ``sensor_noise``).
    """
    started = time.perf_counter()
    population = Population(run, names, model, noise_rad=noise_rad)
    if optimiser == 'cma':
        best, description = _cma(population, seed, popsize, maxiter)
    else:
        best, description = _differential_evolution(population, seed, popsize, maxiter)
    # The search weighs the channels by their ranges; the refinement by their noise
    # floors, each taken at the best point so far (``Population.weigh``), twice.
    u = np.clip(best, 0.0, 1.0)
    for _ in range(_REWEIGHTINGS):
        population.weigh(u)
        u = _refine(population, u)
    # The noise the candidates' loops are given is one realisation, not the run's own:
    # the fit is refined again with others, and the estimate is the mean of the fits,
    # their spread the part of its error that the noise makes (it adds to the
    # curvature's, which sees only the residuals of one realisation).
    fits = [u]
    if population.noise_rad > 0.0:
        for k in range(1, _REALISATIONS):
            population.reseed(NOISE_SEED + k)
            fits.append(_refine(population, u))
        population.reseed(NOISE_SEED)
    u = np.mean(fits, axis=0)
    spread = np.cov(np.array(fits).T, ddof=1).reshape(len(u), len(u)) if len(fits) > 1 \
        else np.zeros((len(u), len(u)))
    best = population.residuals([population.faults(u)])[0]
    cost = float(best @ best)
    jacobian, stepped = _jacobian(population, u)
    covariance, correlation = _covariance(jacobian, best, len(population.names), spread)
    sigma = np.sqrt(np.maximum(np.diag(covariance), 0.0)) * population.span
    values = population.values(u)
    fixed, discrete_notes = {}, []
    if discrete:
        fixed, discrete_cost, onset_s = _discrete(population, cost)
        if fixed:
            cost = discrete_cost
            (name,) = fixed
            discrete_notes.append(f'{name} from {onset_s:.2f} s explains the run better than '
                                  'any continuous degradation: those estimates are not '
                                  'identified')
    estimates, verdicts = {}, {}
    for j, name in enumerate(population.names):
        value = values[name]
        estimates[name] = {'value': value, 'uncertainty': float(sigma[j]),
                           'unit': FAULT_INFO[name][0], 'healthy_range': healthy_range(name),
                           'identified': bool(not fixed and stepped[j]
                                              and sigma[j] <= resolution(name)),
                           'search': list(SEARCH[name])}
    if discrete:
        for name in DISCRETE:
            present = name in fixed
            estimates[name] = {'value': present, 'uncertainty': None, 'unit': 'bool',
                               'healthy_range': healthy_range(name), 'identified': True,
                               'onset_s': fixed[name] if present else None}
    for name, estimate in estimates.items():
        if fixed and name not in fixed:
            judged, threshold = 'not identified', 'the run is dominated by ' + ', '.join(fixed)
        elif not estimate['identified']:
            judged, threshold = 'not identified', (
                f'uncertainty {estimate["uncertainty"]:.2g} > {resolution(name):g}')
        else:
            judged, threshold = verdict(name, estimate['value'])
        verdicts[name] = {'verdict': judged, 'threshold': threshold}
    if fixed:
        predicted = population.simulate([Faults(**{next(iter(fixed)): True})],
                                        [int(round(next(iter(fixed.values())) / run.dt))])[0]
    else:
        predicted = population.simulate([population.faults(u)])[0]
    fitted, measured, residual, position = {}, {}, {}, 0
    units = {'measured_angle': 'rad', 'current': 'A', 'pressure': 'Pa'}
    for channel in population.channels:
        count = len(population.samples)
        fitted[channel] = predicted[position:position + count]
        measured[channel] = population.signals[channel]
        error = measured[channel] - fitted[channel]
        residual[channel] = {'rms': float(np.sqrt(np.mean(error ** 2))),
                             'max': float(np.max(np.abs(error))), 'unit': units[channel]}
        position += count
    return Identification(
        estimates=estimates, verdicts=verdicts,
        identifiability=_identifiability(population.names, correlation, sigma, stepped),
        residual=residual, fitted=fitted, measured=measured,
        time_s=(population.samples + 1) * run.dt, cost=cost, evaluations=population.evaluations,
        wall_time_s=time.perf_counter() - started, source=run.source,
        optimiser=description + ' + Gauss-Newton', noise_rad=population.noise_rad,
        noise_given=noise_rad is not None, notes=discrete_notes)


def _healthy_point(population: Population) -> np.ndarray:
    """Return the healthy actuator as a candidate ``u``."""
    healthy = np.array([float(HEALTHY_VALUES[n]) for n in population.names])
    return (healthy - population.low) / population.span


def _cma(population: Population, seed: int, popsize: int, maxiter: int
         ) -> Tuple[np.ndarray, str]:
    """Return the best ``u`` CMA-ES finds from the healthy actuator, and what ran."""
    import cma
    options = {'bounds': [0.0, 1.0], 'popsize': popsize, 'maxiter': maxiter,
               'seed': seed + 1, 'verbose': -9, 'tolfun': 1e-12, 'tolx': 1e-7}
    strategy = cma.CMAEvolutionStrategy(np.clip(_healthy_point(population), 0.05, 0.95),
                                        0.3, options)
    best, best_cost = None, math.inf
    while not strategy.stop():
        candidates = strategy.ask()
        costs = population.costs(np.array(candidates))
        strategy.tell(candidates, costs.tolist())
        k = int(np.argmin(costs))
        if costs[k] < best_cost:
            best, best_cost = np.array(candidates[k]), float(costs[k])
    return best, f'CMA-ES (cma {cma.__version__}, popsize {popsize}, ' \
                 f'{strategy.countiter} generations)'


def _differential_evolution(population: Population, seed: int, popsize: int, maxiter: int
                            ) -> Tuple[np.ndarray, str]:
    """Return the best ``u`` scipy's vectorised differential evolution finds."""
    from scipy.optimize import differential_evolution
    dimension = len(population.names)
    size = max(1, popsize // dimension)
    result = differential_evolution(
        lambda x: population.costs(np.asarray(x).T), [(0.0, 1.0)] * dimension,
        vectorized=True, updating='deferred', popsize=size, maxiter=maxiter,
        tol=1e-8, seed=seed, polish=False, init='sobol',
        x0=_healthy_point(population))
    return result.x, (f'scipy differential_evolution (vectorised, {size * dimension} '
                      f'members, {result.nit} generations)')


def _jacobian(population: Population, u: np.ndarray, h: float = 2e-3
              ) -> Tuple[np.ndarray, np.ndarray]:
    """Return the Jacobian of the weighted residuals in ``u`` (central differences).

    All 2D perturbed candidates are one fleet. Also returns, per parameter, whether it
    moves the residuals at all (a parameter with no effect is not identified).
    """
    dimension = len(u)
    candidates = []
    for j in range(dimension):
        for sign in (1.0, -1.0):
            v = u.copy()
            v[j] = v[j] + sign * h
            candidates.append(v)
    low = np.clip(np.array(candidates), 0.0, 1.0)
    residuals = population.residuals([population.faults(v) for v in low])
    columns, moved = [], []
    for j in range(dimension):
        width = low[2 * j, j] - low[2 * j + 1, j]
        column = (residuals[2 * j] - residuals[2 * j + 1]) / width
        columns.append(column)
        moved.append(bool(np.any(column != 0.0)))
    return np.array(columns).T, np.array(moved)


def _refine(population: Population, u: np.ndarray, iterations: int = 6) -> np.ndarray:
    """Return ``u`` improved by damped Gauss-Newton steps within the box [0, 1]^D.

    Each iteration takes the Jacobian (one fleet) and tries several dampings at once
    (one fleet), keeping the best candidate if it lowers the cost.
    """
    residual = population.residuals([population.faults(u)])[0]
    cost = float(residual @ residual)
    for _ in range(iterations):
        jacobian, _ = _jacobian(population, u)
        normal = jacobian.T @ jacobian
        gradient = jacobian.T @ residual
        scale = np.maximum(np.diag(normal), 1e-12)
        trials = []
        for damping in (1e-4, 1e-2, 1e-1, 1.0):
            try:
                step = np.linalg.solve(normal + damping * np.diag(scale), -gradient)
            except np.linalg.LinAlgError:
                continue
            trials.append(np.clip(u + step, 0.0, 1.0))
        if not trials:
            break
        residuals = population.residuals([population.faults(v) for v in trials])
        costs = np.sum(residuals ** 2, axis=1)
        k = int(np.argmin(costs))
        if not costs[k] < cost:
            break
        converged = cost - costs[k] < 1e-9 * cost
        u, residual, cost = trials[k], residuals[k], float(costs[k])
        if converged:
            break
    return u


def _covariance(jacobian: np.ndarray, residual: np.ndarray, dimension: int,
                spread: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Return the covariance of ``u`` and the correlation matrix of the estimates.

    The residuals' information ``J^T J / s^2`` plus the search box as a uniform prior
    (variance 1/12 in ``u``), so that a degradation the run does not show gets the
    box's spread rather than none; its inverse plus ``spread``, the covariance of the
    fits with other noise realisations.
    """
    dof = max(len(residual) - dimension, 1)
    variance = max(float(residual @ residual) / dof, 1e-12)
    information = jacobian.T @ jacobian / variance + 12.0 * np.eye(dimension)
    covariance = np.linalg.inv(information) + spread
    deviation = np.sqrt(np.diag(covariance))
    correlation = covariance / np.outer(deviation, deviation)
    return covariance, correlation


def _identifiability(names: Sequence[str], correlation: np.ndarray, sigma: np.ndarray,
                     moved: np.ndarray) -> dict:
    """Return which estimates the run separates, and the pairs it does not."""
    confounded = []
    for a in range(len(names)):
        for b in range(a + 1, len(names)):
            if abs(correlation[a, b]) > CONFOUNDED:
                confounded.append({'names': [names[a], names[b]],
                                   'correlation': float(correlation[a, b])})
    unseen = [name for name, m in zip(names, moved) if not m]
    unresolved = [name for name, spread in zip(names, sigma) if spread > resolution(name)]
    advice = []
    if confounded or unseen or unresolved:
        advice.append('play the identification manoeuvre (config/scenarios/identification.yaml:'
                      ' steps of several sizes both ways under load steps of both signs, a '
                      'slow ramp through zero, an end-stop touch) to separate them')
    return {'confounded': confounded, 'no_effect': unseen, 'unresolved': unresolved,
            'correlation': {names[a]: {names[b]: float(correlation[a, b])
                                       for b in range(len(names))} for a in range(len(names))},
            'advice': advice}


def _discrete(population: Population, continuous_cost: float
              ) -> Tuple[Dict[str, float], float, float]:
    """Try a jam and a stuck spool at every onset of the grid, all in one fleet.

    Returns ``({name: onset_s}, cost, onset_s)`` of the one kept, or ``({}, inf, nan)``.
    """
    run = population.run
    steps = len(run.command)
    every = max(1, int(round(_ONSET_S / run.dt)))
    onsets = list(range(0, steps - every, every))
    sets = [Faults(jam=True)] * len(onsets) + [Faults(spool_stuck=True)] * len(onsets)
    residuals = population.residuals(sets, onsets + onsets)
    costs = np.sum(residuals ** 2, axis=1)
    k = int(np.argmin(costs))
    if not costs[k] < DISCRETE_GAIN * continuous_cost:
        return {}, math.inf, math.nan
    name = 'jam' if k < len(onsets) else 'spool_stuck'
    onset_s = onsets[k % len(onsets)] * run.dt
    return {name: onset_s}, float(costs[k]), onset_s
