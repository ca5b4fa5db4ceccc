"""Samples: each depends on the seed and its index alone; grids cover every point."""

from collections import Counter
import itertools

from campaign_cases import write_campaign
from eha_ros.campaign.campaign_file import load_campaign
from eha_ros.campaign.sampling import sample_values, samples
import numpy as np
import pytest

TEXT = """\
run: acceptance
samples: {samples}
seed: {seed}
grid:
  fault.friction_factor: [1.0, 2.0, 4.0]
  preset_gain: [0.9, 1.1]
vary:
  static_friction_nm: {{uniform: [1.2, 1.8]}}
  kp_a_per_rad: {{normal: [0.05, 0.002]}}
  fault.sensor_frozen: {{list: [true, false]}}
"""


def _campaign(tmp_path, samples=4, seed=11):
    text = TEXT.replace('preset_gain: [0.9, 1.1]',
                        'torque_motor_gain_nm_per_a: {{list: [0.9, 1.1], relative: true}}')
    return load_campaign(write_campaign(tmp_path, text, samples=samples, seed=seed))


def test_a_sample_depends_on_the_seed_and_its_index_only(tmp_path):
    small, large = _campaign(tmp_path, samples=4), _campaign(tmp_path, samples=50)
    # Sample 3 is the 4th draw at the first grid point in both.
    assert sample_values(small, 3) == sample_values(large, 3)
    assert samples(large, 0, 10)[7] == sample_values(large, 7)
    assert [sample_values(large, i) for i in range(20, 25)] == samples(large, 20, 25)
    other_seed = _campaign(tmp_path, samples=50, seed=12)
    assert sample_values(other_seed, 3) != sample_values(large, 3)
    with pytest.raises(IndexError):
        sample_values(small, small.total)


def test_the_grid_covers_every_point_samples_times(tmp_path):
    campaign = _campaign(tmp_path, samples=3)
    assert campaign.total == 3 * 3 * 2
    points = Counter((v['fault.friction_factor'], v['torque_motor_gain_nm_per_a'])
                     for v in samples(campaign, 0, campaign.total))
    assert points == dict.fromkeys(itertools.product([1.0, 2.0, 4.0], [0.9, 1.1]), 3)
    # The samples of one grid point are contiguous, the last grid name varying fastest.
    first = samples(campaign, 0, 6)
    assert [v['torque_motor_gain_nm_per_a'] for v in first] == [0.9] * 3 + [1.1] * 3


def test_the_draws_follow_their_distributions(tmp_path):
    campaign = _campaign(tmp_path, samples=2000)
    drawn = samples(campaign, 0, 2000)
    uniform = np.array([v['static_friction_nm'] for v in drawn])
    normal = np.array([v['kp_a_per_rad'] for v in drawn])
    assert uniform.min() >= 1.2 and uniform.max() <= 1.8
    # Mean of a uniform [1.2, 1.8]: 1.5, standard error 0.6/sqrt(12*2000) = 0.0039.
    assert abs(uniform.mean() - 1.5) < 4 * 0.0039
    assert abs(normal.mean() - 0.05) < 4 * 0.002 / np.sqrt(2000)
    assert abs(normal.std() / 0.002 - 1.0) < 0.07
    frozen = Counter(v['fault.sensor_frozen'] for v in drawn)
    assert set(frozen) == {True, False} and abs(frozen[True] - 1000) < 4 * np.sqrt(500)
