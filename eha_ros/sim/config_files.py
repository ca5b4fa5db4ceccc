"""Where the package's config files are: the source tree's, else the installed share.

Code run from a source checkout (``PYTHONPATH=.``, a worktree) uses that checkout's
``config/``, not a copy an older install left in the share directory; installed code
(no ``config/`` beside the package) uses the ament index, then ``sys.prefix/share``.
"""

import os
import sys

from ament_index_python.packages import get_package_share_directory, PackageNotFoundError

__all__ = ['config_dir', 'scenario_names', 'scenario_path']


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


def scenario_names() -> list:
    """Return the names of the shipped scenarios (config/scenarios), sorted."""
    directory = os.path.join(config_dir(), 'scenarios')
    return sorted(f[:-5] for f in os.listdir(directory) if f.endswith('.yaml'))


def scenario_path(name_or_path: str) -> str:
    """Return the path of a scenario given as a file path or a name in config/scenarios."""
    if os.path.isfile(name_or_path):
        return name_or_path
    path = os.path.join(config_dir(), 'scenarios', name_or_path + '.yaml')
    if not os.path.isfile(path):
        raise FileNotFoundError(f'scenario {name_or_path!r}: no such file, and not one of '
                                + ', '.join(scenario_names()))
    return path
