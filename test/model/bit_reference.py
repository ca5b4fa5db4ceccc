"""The runs whose every output bit is pinned by ``bit_reference.npz``, and their recorder.

``bit_reference.npz`` holds the golden outputs, written by this module::

    PYTHONPATH=<a checkout of the package> python test/model/bit_reference.py FILE

It uses only the package's public API (``make_model``, ``simulate``, ``FirstOrderFleet``),
so the same command run on any checkout gives that checkout's outputs to compare. Runs:

- ``paper/<preset>/<model>``: the paper's case (config/scenarios/paper_fig4.yaml through
  ``load_scenario`` and ``simulate``) for both presets and both models, every
  ``ActuatorState`` field after every step;
- ``harsh/<model>/<i>``: scalar models with random parameters (Kd included, torque motors
  strong enough to pin the flapper and spool) under commands beyond the end stops and
  loads beyond the stall torque, so every branch of the step is taken;
- ``fleet``: a ``FirstOrderFleet`` of random per-actuator parameter sets.

A run is stored as one SHA-256 digest per field over all its steps (the proof) and,
for a readable diff, the values at every ``SAMPLE_EVERY``-th step.
"""

import hashlib
import sys

import numpy as np

STATE_FIELDS = (
    'angle', 'velocity', 'spool_position', 'integral', 'error', 'motor_torque',
    'friction_torque', 'stuck', 'aiding', 'pressure', 'current', 'flapper_position',
    'current_saturated', 'spool_on_stop', 'pressure_saturated', 'end_stop',
)
FLEET_FIELDS = ('angle', 'velocity', 'spool_position', 'integral', 'error', 'current',
                'pressure', 'motor_torque', 'friction_torque', 'stuck', 'aiding',
                'current_saturated', 'spool_on_stop', 'pressure_saturated', 'end_stop')
SAMPLE_EVERY = 10
FLEET_SAMPLE_EVERY = 50
HARSH_SETS = 4
HARSH_STEPS = 600
FLEET_SIZE = 24
FLEET_STEPS = 900


def random_parameter_sets(rng, n):
    """Return ``n`` random ``EhaParameters`` (one in three irreversible)."""
    from eha_ros import preset
    sets = []
    for i in range(n):
        static = float(rng.uniform(0.5, 3.0))
        sets.append(preset(
            'irreversible' if i % 3 == 0 else 'reversible',
            kp_a_per_rad=float(rng.uniform(0.01, 0.3)),
            ki_a_per_rad_s=float(rng.uniform(0.0, 0.1)),
            kd_a_s_per_rad=float(rng.choice([0.0, 1e-3])),
            static_friction_nm=static,
            dynamic_friction_nm=static * float(rng.uniform(0.3, 1.0)),
            torque_motor_gain_nm_per_a=float(rng.uniform(1.0, 8.0)),
            supply_pressure_pa=float(rng.uniform(5e6, 30e6))))
    return sets


class _Recorder:
    """Stands in for a model in ``simulate``; keeps every field of every state."""

    def __init__(self, model):
        self.model = model
        self.dt = model.dt
        self.name = model.name
        self.substeps = getattr(model, 'substeps', 1)
        self.rows = []

    def step(self, command, load):
        state = self.model.step(command, load)
        self.rows.append([getattr(state, name) for name in STATE_FIELDS])
        return state


def _columns(rows, names):
    """Return {field: float64 array over the steps} and {field: Python type name}."""
    columns = {name: np.array([row[i] for row in rows], dtype=float)
               for i, name in enumerate(names)}
    types = {name: sorted({type(row[i]).__name__ for row in rows})
             for i, name in enumerate(names)}
    return columns, types


def paper_runs():
    """Yield (key, rows) for the paper's case, both presets and both models."""
    from eha_ros import make_model, preset
    from eha_ros.sim.scenario import load_scenario
    from eha_ros.sim.simulation import simulate
    scenario = load_scenario('paper_fig4')
    for preset_name in ('reversible', 'irreversible'):
        params = preset(preset_name, **scenario.parameters)
        for model_name in ('first_order', 'second_order'):
            recorder = _Recorder(make_model(model_name, params, scenario.dt_s))
            simulate(recorder, scenario.command, scenario.load, scenario.duration_s)
            yield f'paper/{preset_name}/{model_name}', recorder.rows


def harsh_inputs(rng, steps):
    """Return (commands [rad], loads [N*m]): held steps beyond THM, loads beyond stall."""
    commands = np.repeat(rng.uniform(-0.9, 0.9, steps // 100 + 1), 100)[:steps]
    loads = np.where(rng.random(steps) < 0.1, rng.uniform(-80.0, 80.0, steps),
                     rng.uniform(-30.0, 30.0, steps))
    return commands.tolist(), loads.tolist()


def harsh_runs():
    """Yield (key, rows) for random parameter sets driven hard, both models."""
    from eha_ros import make_model
    rng = np.random.default_rng(17)
    sets = random_parameter_sets(rng, HARSH_SETS)
    for model_name in ('first_order', 'second_order'):
        for i, params in enumerate(sets):
            model = make_model(model_name, params, 1e-3)
            commands, loads = harsh_inputs(rng, HARSH_STEPS)
            rows = []
            for command, load in zip(commands, loads):
                state = model.step(command, load)
                rows.append([getattr(state, name) for name in STATE_FIELDS])
            yield f'harsh/{model_name}/{i}', rows


def fleet_run():
    """Return {field: array (steps, n)} of a random per-actuator fleet."""
    from eha_ros.model.fleet import FirstOrderFleet
    rng = np.random.default_rng(2026)
    fleet = FirstOrderFleet(random_parameter_sets(rng, FLEET_SIZE), dt=1e-3)
    commands = np.repeat(rng.uniform(-0.8, 0.8, (FLEET_STEPS // 150, FLEET_SIZE)), 150, axis=0)
    loads = rng.uniform(-45.0, 45.0, commands.shape)
    out = {name: [] for name in FLEET_FIELDS}
    for k in range(len(commands)):
        fleet.step(commands[k], loads[k])
        for name in FLEET_FIELDS:
            out[name].append(np.array(getattr(fleet, name), dtype=float))
    return {name: np.array(values) for name, values in out.items()}


def digest(values):
    """Return the SHA-256 of a float64 array's bytes (every bit of every value)."""
    return hashlib.sha256(np.ascontiguousarray(values, dtype=float).tobytes()).hexdigest()


def collect():
    """Run everything on the importable eha_ros; return the arrays to store."""
    out = {}
    for key, rows in list(paper_runs()) + list(harsh_runs()):
        columns, types = _columns(rows, STATE_FIELDS)
        for name, values in columns.items():
            out[f'{key}/{name}/digest'] = np.array(digest(values))
            out[f'{key}/{name}/sample'] = values[::SAMPLE_EVERY]
            out[f'{key}/{name}/types'] = np.array(','.join(types[name]))
    for name, values in fleet_run().items():
        out[f'fleet/{name}/digest'] = np.array(digest(values))
        out[f'fleet/{name}/sample'] = values[::FLEET_SAMPLE_EVERY]
    return out


def main(path):
    """Write the reference file ``path``."""
    np.savez_compressed(path, **collect())
    print(f'wrote {path}', file=sys.stderr)


if __name__ == '__main__':
    main(sys.argv[1])
