"""RunEnvelope: the M4 rows of a run taken in parts, against the rows of the whole."""

import dataclasses

from eha_ros.model.outputs import OUTPUTS
from eha_ros.sim.run_envelope import RunEnvelope
from eha_ros.sim.simulation import SimulationResult
import numpy as np
import pytest

DT_S = 1e-3


def _run(steps, seed=1):
    """Return a run of ``steps`` steps: random walks, flags in runs of 37 steps."""
    rng = np.random.default_rng(seed)
    arrays = {'command': np.cumsum(rng.normal(size=steps)),
              'load_torque': np.repeat(rng.normal(size=steps // 50 + 1), 50)[:steps]}
    for row in OUTPUTS:
        arrays[row.name] = (np.repeat(rng.random(steps // 37 + 1) < 0.3, 37)[:steps]
                            if row.is_bool else np.cumsum(rng.normal(size=steps)))
    return SimulationResult(model='first_order', dt=DT_S, substeps=1, wall_time_s=1.0,
                            t=(np.arange(steps) + 1.0) * DT_S, **arrays)


def _part(result, start, stop):
    return dataclasses.replace(result, **{name: values[start:stop]
                                          for name, values in result.arrays().items()})


def _added(result, cuts, max_buckets):
    envelope = RunEnvelope(max_buckets)
    for start, stop in zip(cuts[:-1], cuts[1:]):
        envelope.add(_part(result, start, stop), start)
    return envelope


def test_each_bucket_keeps_its_first_last_and_every_arrays_extremes():
    steps, max_buckets = 100_003, 300
    whole = _run(steps)
    rng = np.random.default_rng(2)
    cuts = [0, *sorted(rng.choice(np.arange(1, steps), 40, replace=False).tolist()), steps,
            steps]  # the last part is empty
    envelope = _added(whole, cuts, max_buckets)
    kept = envelope.result()
    # The widths double from 1 until the run fits in max_buckets buckets.
    width = envelope.width
    assert width & (width - 1) == 0 and (steps - 1) // width < max_buckets
    assert (steps - 1) // (width // 2) >= max_buckets
    steps_kept = np.rint(kept.t / DT_S).astype(np.int64) - 1
    assert (np.diff(steps_kept) > 0).all()
    for name, values in kept.arrays().items():  # rows of the run, as they were
        assert (values == whole.arrays()[name][steps_kept]).all(), name
    buckets, kept_buckets = np.arange(steps) // width, steps_kept // width
    starts = np.flatnonzero(np.diff(buckets, prepend=-1))
    ends = np.append(starts[1:], steps) - 1
    assert set(starts) | set(ends) <= set(steps_kept)
    for name, values in whole.arrays().items():
        if name == 't':
            continue
        for extreme in (np.minimum, np.maximum):
            expected = extreme.reduceat(values, starts)
            got = extreme.reduceat(kept.arrays()[name], np.flatnonzero(
                np.diff(kept_buckets, prepend=-1)))
            assert (got == expected).all(), (name, extreme)
    # At most the first, the last and two rows per array and bucket.
    assert envelope.rows <= len(starts) * (2 + 2 * (len(whole.arrays()) - 1))
    assert envelope.rows < steps / 10


def test_the_rows_are_those_of_the_run_at_once_whatever_its_parts():
    whole = _run(20_000, seed=3)
    at_once = _added(whole, [0, 20_000], 250).result()
    for cuts in ([0, 1, 2, 4096, 20_000], list(range(0, 20_001, 1000)), [0, 19_999, 20_000]):
        parts = _added(whole, cuts, 250).result()
        for name, values in at_once.arrays().items():
            assert (parts.arrays()[name] == values).all(), (cuts, name)


def test_a_run_shorter_than_the_buckets_is_kept_whole():
    whole = _run(1000, seed=4)
    envelope = _added(whole, [0, 400, 1000], 1000)
    assert envelope.width == 1 and envelope.rows == 1000
    for name, values in envelope.result().arrays().items():
        assert (values == whole.arrays()[name]).all(), name


def test_parts_out_of_order_and_an_empty_envelope_are_refused():
    whole = _run(100)
    envelope = RunEnvelope(10)
    envelope.add(_part(whole, 50, 100), 50)
    with pytest.raises(ValueError, match='step 1 comes after step 100'):
        envelope.add(_part(whole, 0, 50), 0)
    with pytest.raises(ValueError, match='nothing was added'):
        RunEnvelope().result()
