"""Flight params files and scenarios for the tests: the shipped ones, changed.

``variant(directory, change)`` writes a copy of config/flight/737_cruise.yaml with
``change(data)`` applied to its parsed YAML and returns its path; ``scenario_file`` does
the same for a shipped flight scenario, pointed at a given flight params file.
"""

import os

from eha_ros.sim.config_files import config_dir
import yaml


def _copy(source, directory, name, change):
    with open(source, encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    change(data)
    path = os.path.join(str(directory), name)
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(data, stream)
    return path


def variant(directory, change, name='flight.yaml'):
    """Return the path of a changed copy of the 737_cruise flight params file."""
    return _copy(os.path.join(config_dir(), 'flight', '737_cruise.yaml'), directory, name,
                 change)


def scenario_file(directory, scenario, change=lambda data: None, name='scenario.yaml'):
    """Return the path of a changed copy of the shipped flight scenario ``scenario``."""
    return _copy(os.path.join(config_dir(), 'flight', 'scenarios', scenario + '.yaml'),
                 directory, name, change)
