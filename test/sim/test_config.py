"""config/: eha.yaml holds exactly the built-in defaults; the config directory is found."""

import os
import subprocess
import sys

from eha_ros import EhaParameters, preset
from eha_ros.model.parameters import PARAMETER_INFO
import yaml

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CONFIG = os.path.join(REPO, 'config', 'eha.yaml')


def load_params_file():
    with open(CONFIG, encoding='utf-8') as stream:
        document = yaml.safe_load(stream)
    assert list(document) == ['eha']
    return document['eha']['ros__parameters']


def test_params_file_equals_built_in_defaults():
    values = load_params_file()
    physical = {k: v for k, v in values.items() if k in PARAMETER_INFO}
    # The efficiencies come from the preset; every other physical parameter is listed.
    assert set(PARAMETER_INFO) - set(physical) == {'opposing_efficiency', 'aiding_efficiency'}
    for name, value in physical.items():
        assert isinstance(value, float), f'{name} must read as a float, got {value!r}'
    assert preset(values['preset'], **physical) == EhaParameters()


def test_params_file_node_settings_are_the_documented_defaults():
    values = load_params_file()
    assert values['model'] == 'first_order'
    assert values['preset'] == 'reversible'
    assert values['rate'] == 1000.0
    assert values['publish_divider'] == 1


def test_a_source_checkout_finds_its_own_config_directory():
    # Neither an ament prefix nor an installed share/: the source tree's config/ is used.
    code = ('import sys; sys.prefix = "/nonexistent"\n'
            'from eha_ros.sim.config_files import config_dir, scenario_path\n'
            'print(config_dir()); print(scenario_path("paper_fig4"))\n')
    env = {key: value for key, value in os.environ.items() if key != 'AMENT_PREFIX_PATH'}
    env['PYTHONPATH'] = REPO
    result = subprocess.run([sys.executable, '-c', code], env=env, cwd='/',
                            capture_output=True, text=True, check=True)
    assert result.stdout.split() == [os.path.join(REPO, 'config'),
                                     os.path.join(REPO, 'config', 'scenarios', 'paper_fig4.yaml')]
