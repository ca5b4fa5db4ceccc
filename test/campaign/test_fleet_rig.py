"""Acceptance sequences in lock-step on one fleet: each sample as if it ran alone."""

import math

from campaign_cases import ACCEPTANCE, write_campaign
from eha_ros.campaign.campaign_file import load_campaign
from eha_ros.campaign.fleet_rig import run_sequences
from eha_ros.model.faults import HEALTHY
from eha_ros.model.parameters import preset
from eha_ros.sim.characterization import run_sequence
from eha_ros.sim.characterization_target import ModelTarget
import pytest


@pytest.fixture(scope='module')
def sequence(tmp_path_factory):
    directory = tmp_path_factory.mktemp('rig')
    path = write_campaign(directory, ACCEPTANCE, samples=1, chunk_size=1)
    return load_campaign(path).settings.spec.sequence


def _same(first, second):
    assert first.keys() == second.keys()
    for name in first:
        a, b = first[name].value, second[name].value
        assert (a is None and b is None) or a == b, name
        assert first[name].bound == second[name].bound, name


# An irreversible actuator holds the largest stall load (no bisection), the others bisect
# to different depths: their sequences ask for different segments.
SETS = [preset('reversible'), preset('irreversible'),
        preset('reversible', static_friction_nm=2.5, dynamic_friction_nm=2.0),
        preset('reversible', kp_a_per_rad=0.03)]


def test_each_sample_gets_the_figures_of_a_one_actuator_run(sequence):
    outcomes = run_sequences('first_order', 1e-3, SETS, [HEALTHY] * len(SETS),
                             lambda target: run_sequence(target, sequence))
    trials = [len(outcome.stall['trials']) for outcome in outcomes]
    assert len(set(trials)) > 1  # the sequences did differ
    for params, outcome in zip(SETS, outcomes):
        alone = run_sequence(ModelTarget('first_order', params, 1e-3), sequence)
        _same(outcome.figures, alone.figures)


def test_a_failing_sample_records_its_error_and_the_others_finish(sequence):
    def run(target):
        if target_index[id(target)] == 1:
            target.play([0.0] * 10, [0.0] * 10)
            target.play([math.nan] * 5, [0.0] * 5)
        return run_sequence(target, sequence)

    target_index = {}

    def numbered(target):
        target_index[id(target)] = len(target_index)
        return run(target)

    sets = SETS[:3]
    outcomes = run_sequences('first_order', 1e-3, sets, [HEALTHY] * 3, numbered)
    errors = [o for o in outcomes if isinstance(o, Exception)]
    assert len(errors) == 1 and 'finite' in str(errors[0])
    alone = {id(p): run_sequence(ModelTarget('first_order', p, 1e-3), sequence) for p in sets}
    for params, outcome in zip(sets, outcomes):
        if not isinstance(outcome, Exception):
            _same(outcome.figures, alone[id(params)].figures)
