"""The models give, bit for bit, the golden outputs stored in ``bit_reference.npz``.

``bit_reference.py`` names the runs and writes them (see its docstring for the command):
the paper's case for both presets and both models, random parameter sets driven into
every branch, a random per-actuator fleet. Every field of every step must match to the
bit, and have the same Python type; the fleet and N = 1 must agree too.
"""

import math
import os
import subprocess
import sys

import bit_reference
from eha_ros import make_model, preset
from eha_ros.model.fleet import FirstOrderFleet
import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
REFERENCE = os.path.join(HERE, 'bit_reference.npz')


@pytest.fixture(scope='module')
def reference():
    with np.load(REFERENCE) as data:
        return {name: data[name] for name in data.files}


def assert_run_matches(reference, key, rows):
    columns, types = bit_reference._columns(rows, bit_reference.STATE_FIELDS)
    for name, values in columns.items():
        sample = reference[f'{key}/{name}/sample']
        got = values[::bit_reference.SAMPLE_EVERY]
        assert np.array_equal(got.view(np.int64), sample.view(np.int64)), (
            key, name, np.flatnonzero(got.view(np.int64) != sample.view(np.int64))[:5])
        assert bit_reference.digest(values) == str(reference[f'{key}/{name}/digest']), (
            key, name)
        assert ','.join(types[name]) == str(reference[f'{key}/{name}/types']), (key, name)


def test_paper_case_both_presets_both_models_are_bit_identical(reference):
    runs = list(bit_reference.paper_runs())
    assert len(runs) == 4
    for key, rows in runs:
        assert len(rows) == 1500
        assert_run_matches(reference, key, rows)


def test_harsh_runs_through_every_branch_are_bit_identical(reference):
    for key, rows in bit_reference.harsh_runs():
        assert_run_matches(reference, key, rows)


def test_fleet_of_random_parameter_sets_is_bit_identical(reference):
    for name, values in bit_reference.fleet_run().items():
        assert bit_reference.digest(values) == str(reference[f'fleet/{name}/digest']), name


def test_one_actuator_and_a_fleet_give_the_same_bits():
    """Actuator i of a fleet = a scalar model = a fleet of one, bit for bit."""
    rng = np.random.default_rng(3)
    sets = bit_reference.random_parameter_sets(rng, 6)
    fleet = FirstOrderFleet(sets, dt=1e-3)
    singles = [FirstOrderFleet([p], dt=1e-3) for p in sets]
    models = [make_model('first_order', p, 1e-3) for p in sets]
    commands, loads = bit_reference.harsh_inputs(rng, 400)
    for k, (command, load) in enumerate(zip(commands, loads)):
        inputs = np.array([command * (1 + 0.1 * i) for i in range(len(sets))])
        fleet.step(inputs, load)
        for i, (single, model) in enumerate(zip(singles, models)):
            single.step(inputs[i], load)
            state = model.step(float(inputs[i]), load)
            for name in bit_reference.FLEET_FIELDS:
                expected = getattr(state, name)
                for got in (getattr(fleet, name)[i], getattr(single, name)[0]):
                    assert np.float64(got).view(np.int64) == np.float64(expected).view(
                        np.int64), (k, i, name)


def test_compiled_exp_is_cpython_exp():
    """The spool's in-step exp(-t/tau_sv) is libm's exp in both CPython and numba."""
    from numba import njit

    @njit
    def compiled(values, out):
        for i in range(values.size):
            out[i] = math.exp(values[i])
    rng = np.random.default_rng(11)
    values = np.concatenate((-rng.uniform(0.0, 1.0, 100_000), -rng.uniform(0.0, 60.0, 10_000),
                             -10.0 ** rng.uniform(-12.0, 0.0, 10_000)))
    out = np.empty_like(values)
    compiled(values, out)
    expected = np.array([math.exp(v) for v in values.tolist()])
    assert np.array_equal(out.view(np.int64), expected.view(np.int64))


def test_pure_python_run_with_numba_disabled_is_bit_identical(reference):
    """NUMBA_DISABLE_JIT=1 runs the same source as plain Python: same bits, same types."""
    script = (
        'import bit_reference, sys\n'
        'from eha_ros.model._jit import JIT_ENABLED\n'
        'assert not JIT_ENABLED\n'
        'key, rows = next(bit_reference.paper_runs())\n'
        'columns, types = bit_reference._columns(rows[:300], bit_reference.STATE_FIELDS)\n'
        'for name in bit_reference.STATE_FIELDS:\n'
        '    print(name, bit_reference.digest(columns[name]), ",".join(types[name]))\n')
    root = os.path.dirname(os.path.dirname(HERE))
    env = dict(os.environ, NUMBA_DISABLE_JIT='1',
               PYTHONPATH=os.pathsep.join((root, HERE, os.environ.get('PYTHONPATH', ''))))
    done = subprocess.run([sys.executable, '-c', script], env=env, capture_output=True,
                          text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    key, rows = next(bit_reference.paper_runs())
    columns, types = bit_reference._columns(rows[:300], bit_reference.STATE_FIELDS)
    expected = [f'{name} {bit_reference.digest(columns[name])} {",".join(types[name])}'
                for name in bit_reference.STATE_FIELDS]
    assert done.stdout.splitlines() == expected


@pytest.mark.parametrize('name', ('first_order', 'second_order'))
def test_a_step_refused_as_non_finite_still_counts_and_keeps_the_state(name):
    """Model time stays locked to the caller's step count after a failed step."""
    # XS and I near their (huge) limits: XS + I overflows, so the step is refused.
    params = preset('reversible', spool_max_m=1.5e308, current_max_a=1e308)
    model = make_model(name, params, 1e-3)
    model.reset(spool_position=1e308, integral=1e308)
    before = model.state.as_dict()
    with pytest.raises(FloatingPointError, match='non-finite'):
        model.step(0.0, 0.0)
    assert model.steps == 1
    assert model.time_s == pytest.approx(1e-3)
    assert model.state.as_dict() == before
