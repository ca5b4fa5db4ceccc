"""The package's config files: where they are, and reading any YAML input file.

``read_yaml`` is how every program reads a YAML file it is given (scenario, params file,
acceptance spec): a missing, unreadable, oversized, non-UTF-8 or malformed file raises
``ConfigFileError``, one line naming the file and the problem.

Code run from a source checkout (``PYTHONPATH=.``, a worktree) uses that checkout's
``config/``, not a copy an older install left in the share directory; installed code
(no ``config/`` beside the package) uses the ament index, then ``sys.prefix/share``.
"""

import os
import sys

from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
import yaml

__all__ = ['ConfigFileError', 'config_dir', 'FLIGHT_SCENARIOS', 'flight_scenario_names',
           'MAX_CONFIG_BYTES', 'read_yaml', 'scenario_names', 'scenario_path']

# The largest YAML input file read [bytes]: a config file is a few kilobytes; this keeps
# a wrong path (a recording, a disk image) from being read into memory.
MAX_CONFIG_BYTES = 16 * 2 ** 20
FLIGHT_SCENARIOS = os.path.join('flight', 'scenarios')  # the flight scenarios' folder


class ConfigFileError(ValueError):
    """A YAML input file that cannot be read; the message names the file and the problem."""


def read_yaml(path: str, loader: type = yaml.SafeLoader):
    """Return the document of the YAML file ``path``, parsed with ``loader`` (a SafeLoader).

    :raises ConfigFileError: if the file cannot be read, is larger than
        ``MAX_CONFIG_BYTES``, is not UTF-8 text or is not valid YAML.
    """
    try:
        with open(path, 'rb') as stream:
            data = stream.read(MAX_CONFIG_BYTES + 1)
    except OSError as error:
        raise ConfigFileError(f'{path}: cannot read: {error.strerror or error}') from None
    if len(data) > MAX_CONFIG_BYTES:
        raise ConfigFileError(f'{path}: larger than {MAX_CONFIG_BYTES} bytes: not a config '
                              'file')
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError as error:
        raise ConfigFileError(f'{path}: not UTF-8 text (byte 0x{data[error.start]:02x} at '
                              f'offset {error.start})') from None
    try:
        return yaml.load(text, Loader=loader)
    except yaml.YAMLError as error:
        raise ConfigFileError(f'{path}: not valid YAML: {error}') from None
    except RecursionError:
        raise ConfigFileError(f'{path}: not valid YAML: nested too deeply') from None


def config_dir() -> str:
    """Return the ``config`` directory: the source tree's, then ament index, then share."""
    source_root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    candidates = [os.path.join(source_root, 'config')]
    try:
        candidates.append(os.path.join(get_package_share_directory('eha_ros'), 'config'))
    except (PackageNotFoundError, OSError):
        pass  # not in an ament prefix (OSError: AMENT_PREFIX_PATH unset): the next places
    candidates.append(os.path.join(sys.prefix, 'share', 'eha_ros', 'config'))
    for candidate in candidates:
        if os.path.isfile(os.path.join(candidate, 'eha.yaml')):
            return candidate
    raise FileNotFoundError('eha_ros config directory not found; looked in '
                            + ', '.join(candidates))


def config_names(folder: str) -> list:
    """Return the names of the shipped YAML files in ``config/<folder>``, sorted."""
    directory = os.path.join(config_dir(), folder)
    return sorted(f[:-5] for f in os.listdir(directory) if f.endswith('.yaml'))


def config_path(name_or_path: str, folder: str, what: str) -> str:
    """Return a file given as a path, or as the name of a shipped one in ``config/<folder>``.

    :raises FileNotFoundError: neither, naming ``what`` it is and the shipped names.
    """
    if os.path.isfile(name_or_path):
        return name_or_path
    path = os.path.join(config_dir(), folder, name_or_path + '.yaml')
    if not os.path.isfile(path):
        raise FileNotFoundError(f'{what} {name_or_path!r}: no such file, and not one of '
                                + ', '.join(config_names(folder)))
    return path


def scenario_names() -> list:
    """Return the names of the shipped scenarios (config/scenarios), sorted."""
    return config_names('scenarios')


def flight_scenario_names() -> list:
    """Return the names of the shipped flight scenarios (config/flight/scenarios), sorted."""
    return config_names(FLIGHT_SCENARIOS)


def scenario_path(name_or_path: str) -> str:
    """Return the path of a scenario given as a file path or a name in config/scenarios."""
    return config_path(name_or_path, 'scenarios', 'scenario')
