"""Campaign files: good ones load, bad ones are refused whole, naming the key and the rule."""

from campaign_cases import ACCEPTANCE, SCENARIO, write_campaign
from eha_ros.campaign.campaign_file import CampaignError, load_campaign
from eha_ros.campaign.run_kinds import RUN_KINDS
import pytest


def _refused(tmp_path, text):
    with pytest.raises(CampaignError) as error:
        load_campaign(write_campaign(tmp_path, text))
    message = str(error.value)
    assert '\n' not in message
    return message


def _acceptance(vary, extra=''):
    head = ACCEPTANCE.format(samples=4, chunk_size=2).split('vary:')[0]
    return head + extra + 'vary:\n' + ''.join(f'  {line}\n' for line in vary)


def test_a_good_file_loads_with_its_counts_and_chunks(tmp_path):
    campaign = load_campaign(write_campaign(tmp_path, ACCEPTANCE, samples=10, chunk_size=4))
    assert campaign.run == 'acceptance'
    assert campaign.total == 10
    assert campaign.chunks() == [(0, 4), (4, 8), (8, 10)]
    assert campaign.names == ('static_friction_nm', 'dynamic_friction_nm',
                              'fault.leakage_m3_per_s_pa')
    assert load_campaign(write_campaign(tmp_path, ACCEPTANCE, samples=10, chunk_size=4),
                         samples=3).total == 3


def test_the_fingerprint_follows_the_samples_and_the_chunking(tmp_path):
    path = write_campaign(tmp_path, ACCEPTANCE, samples=10, chunk_size=4)
    first, again = load_campaign(path), load_campaign(path)
    assert first.fingerprint == again.fingerprint
    assert load_campaign(path, samples=11).fingerprint != first.fingerprint
    again.chunk_size = 5
    assert again.fingerprint != first.fingerprint


def test_the_fingerprint_follows_the_spec_the_campaign_names(tmp_path):
    spec = tmp_path / 'spec.yaml'
    spec.write_text('limits:\n  no_load_rate_deg_s: {min: 250}\n')
    text = 'run: acceptance\nspec: spec.yaml\nsamples: 3\nvary: {kp_a_per_rad: {list: [0.05]}}\n'
    path = write_campaign(tmp_path, text)
    first = load_campaign(path).fingerprint
    assert load_campaign(path).fingerprint == first
    spec.write_text('limits:\n  no_load_rate_deg_s: {min: 260}\n')
    assert load_campaign(path).fingerprint != first


def test_every_shipped_campaign_loads():
    for name in ('aircraft_tolerances', 'fault_friction', 'fault_leakage', 'fault_supply',
                 'supply_loss_onset', 'flight_faults', 'identification_accuracy'):
        campaign = load_campaign(name)
        assert campaign.total >= 17 and campaign.description


def test_an_unknown_parameter_is_refused_by_name(tmp_path):
    message = _refused(tmp_path, _acceptance(['static_frictoin_nm: {uniform: [1, 2]}']))
    assert 'vary.static_frictoin_nm: unknown name' in message
    assert 'static_friction_nm' in message  # the names it could be


def test_a_uniform_outside_the_rule_names_the_parameter_and_the_rule(tmp_path):
    message = _refused(tmp_path, _acceptance(['kp_a_per_rad: {uniform: [-0.01, 0.1]}']))
    assert 'vary.kp_a_per_rad' in message
    assert 'parameter kp_a_per_rad: must be >= 0 (got -0.01)' in message


def test_a_relative_tolerance_is_checked_against_the_base_value(tmp_path):
    # 1.2 x the default travel of 30 deg is 36 deg: fine; 7 x is beyond pi.
    load_campaign(write_campaign(tmp_path, _acceptance(
        ['travel_limit_rad: {uniform: [0.9, 1.2], relative: true}'])))
    message = _refused(tmp_path, _acceptance(
        ['travel_limit_rad: {uniform: [0.9, 7.0], relative: true}']))
    assert 'travel_limit_rad' in message and '< pi' in message


def test_a_normal_must_keep_the_rule_over_four_standard_deviations(tmp_path):
    load_campaign(write_campaign(tmp_path, _acceptance(
        ['static_friction_nm: {normal: [1.5, 0.3]}'])))
    message = _refused(tmp_path, _acceptance(['static_friction_nm: {normal: [1.5, 0.5]}']))
    assert 'normal [1.5, 0.5]' in message
    assert 'parameter static_friction_nm: must be >= 0' in message


def test_a_fault_magnitude_outside_its_range_is_refused(tmp_path):
    message = _refused(tmp_path, _acceptance(['fault.supply_factor: {list: [0.5, 1.5]}']))
    assert 'parameter fault.supply_factor: must be in [0, 1] (got 1.5)' in message
    message = _refused(tmp_path, _acceptance(['fault.jam: {uniform: [0, 1]}']))
    assert 'fault.jam takes a list of its values' in message


def test_zero_samples_are_refused(tmp_path):
    message = _refused(tmp_path, ACCEPTANCE.format(samples=0, chunk_size=2))
    assert 'samples: must be an integer >= 1 (got 0)' in message
    with pytest.raises(CampaignError, match='samples'):
        load_campaign(write_campaign(tmp_path, ACCEPTANCE, samples=5, chunk_size=2), samples=0)


@pytest.mark.parametrize('text, expected', [
    ('run: acceptance\nsamples: 2\nvary: {kp_a_per_rad: {uniform: [0.04, 0.06]}}\n'
     'colour: red\n', "unknown key 'colour'"),
    ('run: jump\n', 'run: must be one of acceptance, scenario, flight, identify'),
    ('run: acceptance\nsamples: 2\n', 'nothing varies'),
    ('run: acceptance\nsamples: 2\nvary: {kp_a_per_rad: {uniform: [0.06, 0.04]}}\n',
     'LOW must be < HIGH'),
    ('run: acceptance\nsamples: 2\nvary: {kp_a_per_rad: {normal: [0.05, 0]}}\n',
     'STD must be > 0'),
    ('run: acceptance\nsamples: 2\nvary: {fault.onset_s: {uniform: [0, 1]}}\n',
     'fault onsets are for scenario runs'),
    ('run: acceptance\nsamples: 2\nspec: nonesuch\nvary: {kp_a_per_rad: {list: [0.05]}}\n',
     "spec 'nonesuch': no such file"),
    ('run: acceptance\nparams_file: aircraft.yaml\nsamples: 2\n'
     'vary: {kp_a_per_rad: {list: [0.05]}}\n', 'vary or grid actuator'),
    ('run: acceptance\nparams_file: aircraft.yaml\nsamples: 2\n'
     'grid: {actuator: [left_aileron, nose_wheel]}\n',
     "'nose_wheel' is not an actuator of the params file"),
    ('run: acceptance\nsamples: 2\nseed: -1\nvary: {kp_a_per_rad: {list: [0.05]}}\n',
     'seed: must be an integer'),
    ('run: [acceptance\n', 'cannot read'),
])
def test_bad_files_are_refused_with_what_is_wrong(tmp_path, text, expected):
    assert expected in _refused(tmp_path, text)


def test_a_scenario_onset_must_lie_within_the_run(tmp_path):
    text = SCENARIO.format(samples=2, chunk_size=2)
    load_campaign(write_campaign(tmp_path, text))
    message = _refused(tmp_path, text.replace('[0.0, 1.2]', '[0.0, 1.5]'))
    assert 'fault.onset_s: must be in [0, 1.5) s' in message


def test_a_scenario_of_several_actuators_takes_per_actuator_names(tmp_path):
    text = ('run: scenario\nscenario: aircraft_manoeuvre\n'
            'limits: {peak_error_rad: {max: 0.1}}\n'
            'grid: {rudder.fault.friction_factor: [1, 4], left_spoiler.kp_a_per_rad: [0.08]}\n')
    campaign = load_campaign(write_campaign(tmp_path, text))
    assert campaign.total == 2
    names = [metric.name for metric in RUN_KINDS['scenario'].metrics(campaign)]
    assert 'rudder.peak_error_rad' in names and 'left_aileron.final_angle_rad' in names
    message = _refused(tmp_path, text.replace('rudder.fault', 'nose_wheel.fault'))
    assert 'nose_wheel.fault.friction_factor: unknown name' in message
