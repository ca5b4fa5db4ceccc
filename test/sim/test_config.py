"""config/: eha.yaml holds exactly the built-in defaults; the config directory is found."""

import os
import subprocess
import sys

from eha_ros import EhaParameters, preset
from eha_ros.model.parameters import PARAMETER_INFO
from eha_ros.sim.characterization_spec import load_spec, SpecError
from eha_ros.sim.config_files import ConfigFileError, MAX_CONFIG_BYTES, read_yaml
from eha_ros.sim.scenario import load_scenario, ScenarioError
import pytest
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


def test_read_yaml_reads_utf8_yaml(tmp_path):
    path = tmp_path / 'ok.yaml'
    path.write_text('description: gouverne \u00e9\nlimits: {}\n', encoding='utf-8')
    assert read_yaml(str(path)) == {'description': 'gouverne \u00e9', 'limits': {}}


@pytest.mark.parametrize('content, problem', [
    ('gouverne \xe9: 1\n'.encode('latin-1'), 'not UTF-8 text (byte 0xe9 at offset 9)'),
    (b'\x89PNG\r\n\x1a\n', 'not UTF-8 text (byte 0x89 at offset 0)'),
    (b'a: [1, 2\n', 'not valid YAML'),
    (b'a: \x07\n', 'not valid YAML'),  # a control character
    (b'[' * 20000 + b']' * 20000, 'not valid YAML'),
    (b'#' * (MAX_CONFIG_BYTES + 1), f'larger than {MAX_CONFIG_BYTES} bytes'),
])
def test_every_bad_yaml_file_is_one_error_naming_it(tmp_path, content, problem):
    path = tmp_path / 'bad.yaml'
    path.write_bytes(content)
    with pytest.raises(ConfigFileError) as raised:
        read_yaml(str(path))
    message = str(raised.value)
    assert message.startswith(f'{path}: ') and problem in message
    # Every reader of YAML files reports it so: scenarios, params files, specs.
    with pytest.raises(ScenarioError, match='not UTF-8|not valid YAML|larger than'):
        load_scenario(str(path))
    (tmp_path / 'scenario.yaml').write_text('params_file: bad.yaml\ncommand: step:1\n')
    with pytest.raises(ScenarioError, match=f'params_file does not parse: {path}: '):
        load_scenario(str(tmp_path / 'scenario.yaml'))
    with pytest.raises(SpecError, match=f'{path}: '):
        load_spec(str(path))


def test_a_directory_or_unreadable_file_is_one_error(tmp_path):
    with pytest.raises(ConfigFileError, match=f'{tmp_path}: cannot read: Is a directory'):
        read_yaml(str(tmp_path))
