"""Profile texts and scenario files."""

import math

from eha_ros.sim.profiles import parse_profile, ProfileError
from eha_ros.sim.scenario import load_scenario, ScenarioError
import pytest


def test_profile_kinds_follow_their_definitions():
    assert parse_profile('step:20deg@0.1').value(0.05) == 0.0
    assert parse_profile('step:20deg@0.1').value(0.1) == pytest.approx(math.radians(20))
    assert parse_profile('ramp:2@1').value(1.5) == pytest.approx(1.0)
    sine = parse_profile('sine:10,2@0.5')
    assert sine.value(0.5 + 1 / 8) == pytest.approx(10.0)
    assert sine.value(0.4) == 0.0
    assert parse_profile('const:-3+sine:1,1@0').value(0.25) == pytest.approx(-2.0)
    assert parse_profile(4.5).value(0.0) == 4.5


def test_profile_text_round_trips():
    for text in ('step:20deg@0', 'sine:10,2@0.5+const:1', 'ramp:-5deg@2'):
        profile = parse_profile(text)
        assert parse_profile(str(profile)) == profile


@pytest.mark.parametrize('text, words', [
    ('sine:1', 'takes 2'), ('pulse:1', 'KIND'), ('step:abc', 'not a number'),
    ('step:1@-1', 'start time'), ('sine:1,2deg', 'deg'), ('step:nan', 'not finite'),
    ('', 'profile'), ('sine:1,-2', 'frequency'),
])
def test_bad_profiles_are_rejected_with_the_reason(text, words):
    with pytest.raises(ProfileError, match=words):
        parse_profile(text)


def test_paper_scenario_is_the_papers_test_case():
    scenario = load_scenario('paper_fig4')
    assert scenario.command.value(0.0) == pytest.approx(math.radians(20.0))
    for t in (0.0, 0.49, 0.6, 0.8125, 1.3):
        expected = 10.0 * math.sin(2 * math.pi * 2 * (t - 0.5)) if t >= 0.5 else 0.0
        assert scenario.load.value(t) == pytest.approx(expected, abs=1e-12)
    assert (scenario.duration_s, scenario.dt_s, scenario.model) == (1.5, 1e-3, 'first_order')
    assert load_scenario('paper_fig4_irreversible').params().aiding_efficiency < 0.0


@pytest.mark.parametrize('text, words', [
    ('command: step:1\nmodel: third_order\n', 'model'),
    ('command: step:1\nspeed: 3\n', 'unknown key'),
    ('load: const:1\n', 'command'),
    ('command: step:1\nparameters: {dynamic_friction_nm: 9.0}\n', 'dynamic_friction_nm'),
    ('command: step:1\ndt_s: 0\n', 'dt_s'),
    ('command: [unclosed\n', 'YAML'),
    ('command: sine:1\n', 'sine takes 2'),
])
def test_bad_scenarios_are_rejected_naming_the_problem(tmp_path, text, words):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ScenarioError, match=words):
        load_scenario(str(path))


def test_missing_scenario_lists_the_known_ones():
    with pytest.raises(FileNotFoundError, match='paper_fig4'):
        load_scenario('no_such_scenario')
