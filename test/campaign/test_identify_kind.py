"""The identify run kind: truth runs identified, the accuracy study as a campaign."""

from campaign_cases import IDENTIFY, rows_of, write_campaign
from eha_ros.campaign.campaign_file import CampaignError, load_campaign
from eha_ros.campaign.execution import run_campaign
from eha_ros.campaign.identify_kind import IDENTIFIED, noise_seed
from eha_ros.campaign.run_kinds import RUN_KINDS
from eha_ros.campaign.store import read_results
from eha_ros.health.verdicts import expected_verdicts, HEALTHY_VALUES
from eha_ros.sim.fault_schedule import FaultEvent
import pytest


@pytest.mark.timeout(300)
def test_the_rows_are_the_same_whatever_the_workers_and_the_friction_is_found(tmp_path):
    path = write_campaign(tmp_path, IDENTIFY, chunk_size=4)
    results = []
    for workers, chunk_size in ((1, 4), (2, 1)):
        campaign = load_campaign(path)
        campaign.chunk_size = chunk_size
        out = str(tmp_path / f'out_{workers}_{chunk_size}')
        run = run_campaign(campaign, out, workers=workers)
        assert (run.ran, run.errors) == (4, 2)
        results.append(rows_of(read_results(out)))
    assert results[0] == results[1]
    healthy, broken, friction, broken_too = results[0]
    for row in (broken, broken_too):
        assert row['dynamic_friction_nm'] == 100.0 and row['status'] == 'error'
        assert 'dynamic_friction_nm: must be <= static_friction_nm' in row['error']
        assert row['estimate.friction_factor'] is None and row['passed'] is False
    # Within the identification tests' tolerance of the injected value (5 %); the
    # verdicts those tests expect: degraded, the others healthy.
    assert friction['fault.friction_factor'] == 2.0
    assert friction['estimate.friction_factor'] == pytest.approx(2.0, rel=0.05)
    assert friction['error.friction_factor'] == friction['estimate.friction_factor'] - 2.0
    assert friction['relative_error'] == abs(friction['error.friction_factor']) / 2.0
    assert healthy['relative_error'] == 0.0  # nothing injected
    assert healthy['estimate.friction_factor'] == pytest.approx(1.0, rel=0.05)
    for row in (healthy, friction):
        assert row['status'] == 'ok' and row['passed'] is True
        assert row['failed_items'] == ''
        assert all(row[f'verdict_right.{name}'] == 1.0 for name in HEALTHY_VALUES)
        assert row['estimate.jam'] == 0.0 and row['estimate.spool_stuck'] == 0.0
        assert row['residual_rms_rad'] < 3e-4  # down to the noise of 1e-4 rad
    assert abs(friction['error.leakage_m3_per_s_pa']) < 3e-14  # healthy side of degraded


def test_a_case_injects_its_specs_and_the_noise_is_seeded_per_sample(tmp_path):
    text = ('run: identify\nseed: 9\ngrid:\n  degradation: [friction_factor=1.0, '
            '"jam=true@8.0,backlash_rad=3e-3"]\n  fault.leakage_m3_per_s_pa: [6.0e-14]\n')
    campaign = load_campaign(write_campaign(tmp_path, text))
    kind = RUN_KINDS['identify']
    _, healthy, events = kind.truth(campaign, 0, {'degradation': 'friction_factor=1.0',
                                                  'fault.leakage_m3_per_s_pa': 6e-14})
    assert healthy == {'leakage_m3_per_s_pa': 6e-14}
    assert events[-2:] == [FaultEvent('sensor_noise_rad', 1e-4),
                           FaultEvent('seed', noise_seed(9, 0))]
    _, injected, events = kind.truth(campaign, 1, {'degradation': 'jam=true@8.0,backlash_rad'
                                                   '=3e-3', 'fault.leakage_m3_per_s_pa': 6e-14})
    assert injected == {'jam': True, 'backlash_rad': 3e-3, 'leakage_m3_per_s_pa': 6e-14}
    assert FaultEvent('jam', True, 8.0) in events
    assert events[-1] == FaultEvent('seed', noise_seed(9, 1))
    assert len({noise_seed(9, i) for i in range(100)}) == 100
    assert noise_seed(9, 3) == noise_seed(9, 3) != noise_seed(10, 3)


def test_the_right_verdicts_follow_the_thresholds_and_a_discrete_fault():
    right = expected_verdicts({'friction_factor': 2.0})
    assert right['friction_factor'] == ('degraded',)  # 1.5 <= 2.0 < 3.0
    assert right['supply_factor'] == ('healthy', 'not identified')
    assert right['jam'] == ('healthy',)
    assert expected_verdicts({'supply_factor': 0.6})['supply_factor'] == ('failed',)
    # A jam explains the run: identification judges nothing else (not even the spool).
    jammed = expected_verdicts({'jam': True})
    assert jammed['jam'] == ('failed',)
    assert all(jammed[name] == ('not identified',) for name in IDENTIFIED if name != 'jam')


def _refused(tmp_path, text):
    with pytest.raises(CampaignError) as error:
        load_campaign(write_campaign(tmp_path, text))
    message = str(error.value)
    assert '\n' not in message
    return message


@pytest.mark.parametrize('text, expected', [
    ('run: identify\ngrid: {fault.sensor_drift_rad_per_s: [0.01]}\n',
     'grid.fault.sensor_drift_rad_per_s: not a name an identify campaign varies'),
    ('run: identify\ngrid: {fault.sensor_noise_rad: [0.01]}\n',
     "the sensor noise is the campaign's sensor_noise_rad"),
    ('run: identify\ngrid: {degradation: [friction_factor=2@30]}\n',
     "grid.degradation: 'friction_factor=2@30': friction_factor: a case is injected at "
     'once within the run (in [0, 18) s'),
    ('run: identify\ngrid: {degradation: [sensor_frozen=true]}\n',
     'sensor_frozen is not a degradation identification estimates'),
    ('run: identify\ngrid: {degradation: [friction=2]}\n', "unknown fault 'friction'"),
    ('run: identify\nsensor_noise_rad: 2\ngrid: {fault.jam: [true]}\n',
     'sensor_noise_rad: must be a number in [0, 1] rad (got 2)'),
    ('run: identify\noptimiser: bfgs\ngrid: {fault.jam: [true]}\n',
     "optimiser: must be cma or de (got 'bfgs')"),
    ('run: identify\nscenario: aircraft_manoeuvre\ngrid: {fault.jam: [true]}\n',
     'has 7 actuators; identification takes a run of one'),
    ('run: identify\nlimits: {estimate.friction: {max: 2}}\ngrid: {fault.jam: [true]}\n',
     "limits: unknown metric 'estimate.friction'"),
    ('run: identify\ngrid: {fault.onset_s: [18.0], fault.jam: [true]}\n',
     "must be in [0, 18) s, the scenario's duration"),
])
def test_a_bad_identify_campaign_is_refused_naming_the_key_and_the_rule(
        tmp_path, text, expected):
    assert expected in _refused(tmp_path, text)
