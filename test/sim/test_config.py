"""config/eha.yaml: ROS params-file layout holding exactly the built-in defaults."""

import os

from eha_ros import EhaParameters, preset
from eha_ros.model.parameters import PARAMETER_INFO
import yaml

CONFIG = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                      'config', 'eha.yaml')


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
