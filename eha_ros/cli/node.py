"""``eha_node``: run the ``eha`` emulator node until SIGINT or SIGTERM, recording the run.

Run as ``eha_node --ros-args --params-file config/eha.yaml`` (``ros2 run eha_ros eha_node``).
``eha_managed_node`` runs it as a managed (lifecycle) node, unconfigured until a lifecycle
manager configures and activates it through ``/eha/change_state``; each configure opens a
run file, each cleanup closes it. Topics, parameters, QoS and states: docs/node.md; the
node itself: ``eha_ros.ros.node``.

A bad start-up exits with status 2 and one line on stderr naming what is wrong, never a
traceback: ROS arguments and params files rcl cannot parse (rcl's message, without its
source locations; rcl's own log lines about it are dropped), a node name or namespace
that a ``-r __node:=`` / ``-r __ns:=`` rule makes invalid (the rule it breaks, from
rclpy's validators), and every invalid parameter value, type or misspelt name
(``eha_ros.ros.node``).
"""

import contextlib
import gc
import os
import re
import sys
import tempfile
import time
from typing import Iterator, List, Optional, TYPE_CHECKING

import rclpy
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.validate_namespace import validate_namespace
from rclpy.validate_node_name import validate_node_name
import yaml

from .arguments import wants_help
from .stop_signals import StopSignals
from ..model.parameters import ParameterError
from ..ros.input_process import keep_freed_heap, set_sim_time_profile
from ..ros.rclpy_private import RCLError, UnknownROSArgsError

if TYPE_CHECKING:  # the node and the recorder load the kernels: imported by main()
    from ..ros.node import EhaNode

__all__ = ['check_remapped_names', 'main', 'sim_time_requested', 'startup_error',
           'STARTUP_ERRORS']

# What a bad start-up raises: rclpy.init for the ROS arguments and params files (rcl's
# errors; RCLInvalidROSArgsError is an RCLError), the name checks and the node's creation
# for its name and namespace, its declarations and checks for the parameters.
STARTUP_ERRORS = (RCLError, UnknownROSArgsError, NameValidationException,
                  ParameterError, ParameterException)

_RCL_LOCATION = re.compile(r', at \S+:\d+')
# rcl's lexer detail ('Expected lexeme type (1) not found, search ended at index 8') says
# nothing a user can act on; the rule it quotes before it does.
_RCL_LEXER_DETAIL = re.compile(r'\. Error: (Expected lexeme type|error not set).*$')
_NAME_ERROR = re.compile(r'Invalid (?P<kind>[^:]+): (?P<rule>.*):$')


def _record(node: 'EhaNode') -> None:
    """Attach a recorder writing this run to a new bag directory in ``record_dir``.

    ``record_dir`` is made if missing; the run's parts split at ``record_max_duration_s``
    and ``record_max_size_mb``.

    A directory that cannot be created is logged here with its reason; the file then
    cannot be created either, which the recorder reports (logging ERROR on
    /diagnostics, logged here too). The emulation runs either way.
    """
    directory = node.get_parameter('record_dir').value
    try:
        os.makedirs(directory, exist_ok=True)
    except OSError as error:
        node.get_logger().error(f'cannot create record_dir {directory}: '
                                f'{error.strerror or error}')
    from ..recording.run_recorder import run_file_path, RunRecorder
    value = node.get_parameter
    recorder = RunRecorder(run_file_path(directory, node.get_fully_qualified_name(),
                                         extension=''),
                           max_duration_s=value('record_max_duration_s').value,
                           max_size_mb=value('record_max_size_mb').value)
    node.attach_recorder(recorder)
    if recorder.error is None:
        node.get_logger().info(f'recording the run to {recorder.path}')
    else:
        node.get_logger().error(f'not recording: {recorder.error}')


def _record_if_asked(node: 'EhaNode') -> None:
    """Attach the recorder (``_record``) when the parameter ``record`` is true."""
    if node.get_parameter('record').value:
        _record(node)


def check_remapped_names(args: Optional[List[str]] = None) -> None:
    """Validate every node name and namespace a ``-r __node:=`` or ``-r __ns:=`` rule gives.

    rcl refuses most such rules with a lexer error that does not say what is wrong, and
    takes some (``__ns:=/a/``) only to fail at the node's creation with the wrong reason;
    rclpy's validators name the rule the name breaks.

    :param args: the command line (default ``sys.argv``); only its ``--ros-args`` are read.
    :raises InvalidNodeNameException: for a ``__node`` (or ``__name``) value.
    :raises InvalidNamespaceException: for a ``__ns`` value.
    """
    for rule in _remap_rules(sys.argv if args is None else args):
        target, sep, value = rule.partition(':=')
        target = target.rpartition(':')[2]  # after a node prefix, as in eha:__ns:=/left
        if sep and target == '__ns':
            validate_namespace(value)
        elif sep and target in ('__node', '__name'):
            validate_node_name(value)


def _remap_rules(words: List[str]) -> Iterator[str]:
    """Yield the rule after every ``-r`` / ``--remap`` within ``--ros-args ... [--]``."""
    return _ros_arguments(words, ('-r', '--remap'))


def _ros_arguments(words: List[str], flags) -> Iterator[str]:
    """Yield the word after every one of ``flags`` within ``--ros-args ... [--]``."""
    ros_args = False
    for word, following in zip(words, [*words[1:], None]):
        if word == '--ros-args':
            ros_args = True
        elif word == '--':
            ros_args = False
        elif ros_args and word in flags and following is not None:
            yield following


def sim_time_requested(args: Optional[List[str]] = None, node_name: str = 'eha') -> bool:
    """Return whether the command line sets ``use_sim_time`` true for the node.

    Read before rclpy is initialized (the process's DDS profile depends on it,
    ``input_process.set_sim_time_profile``): the params files' ``/**`` and node entries,
    then the ``-p [node:]use_sim_time:=`` rules. A file or value rcl will refuse counts as
    false here; rcl reports it at start-up.
    """
    words = sys.argv if args is None else args
    value = False
    for path in _ros_arguments(words, ('--params-file',)):
        try:
            with open(path) as file:
                data = yaml.safe_load(file)
        except (OSError, yaml.YAMLError):
            continue
        for key, entry in (data.items() if isinstance(data, dict) else ()):
            parameters = entry.get('ros__parameters') if isinstance(entry, dict) else None
            if (str(key) in ('/**', node_name) or str(key).endswith('/' + node_name)) \
                    and isinstance(parameters, dict) and 'use_sim_time' in parameters:
                value = parameters['use_sim_time'] is True
    for rule in _ros_arguments(words, ('-p', '--param')):
        name, sep, text = rule.partition(':=')
        if sep and name.rpartition(':')[2] == 'use_sim_time' and name.rpartition(':')[0] in (
                '', node_name):
            value = text.strip().lower() == 'true'
    return value


@contextlib.contextmanager
def _stderr_held(dropped_on):
    """Hold what goes to file descriptor 2 in the block; drop it if ``dropped_on`` is raised.

    rcl logs its own lines (``[WARN] [rcl]: ...``, ``[ERROR] [rcl]: Failed to parse global
    arguments``) before rclpy raises, and rclpy warns on a node it could not create; the
    one line printed for a bad start-up says what they say. Otherwise (success, or any
    other exception) the held output is written out when the block ends.
    """
    if sys.stderr is not None:
        sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no stderr at all: nothing to hold
        yield
        return
    dropped = False
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            yield
        except dropped_on:
            dropped = True
            raise
        finally:
            if sys.stderr is not None:
                sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            if not dropped:
                held.seek(0)
                data = held.read()
                while data:
                    data = data[os.write(2, data):]


def startup_error(error: Exception) -> str:
    """Return one line saying what is wrong with a start-up that raised ``error``."""
    text = ' '.join(str(error).split())
    if isinstance(error, (ParameterError, ParameterException)):
        return 'invalid start-up parameter: ' + text
    if isinstance(error, NameValidationException):
        # rclpy's text: 'Invalid <kind>: <rule>:', the name quoted, a caret under it
        lines = str(error).splitlines()
        match = _NAME_ERROR.match(lines[0])
        if match and len(lines) > 1:
            return f'invalid {match["kind"]} {lines[1].strip()}: {match["rule"]}'
        return text
    if isinstance(error, UnknownROSArgsError):
        return 'unknown ROS arguments: ' + text.strip('[]')  # rclpy gives a list
    text = _RCL_LEXER_DETAIL.sub('', _RCL_LOCATION.sub('', text)).replace('. Error: ', ': ')
    if text.endswith(":='"):
        text += ': no value'  # '-p record_dir:=' (rcl: 'error not set')
    if text.startswith('error creating node: '):
        return 'cannot create the node: ' + text[len('error creating node: '):]
    return 'invalid ROS arguments: ' + text.replace('failed to initialize rcl: ', '', 1)


USAGE = """usage: {prog} [-h] [--ros-args [-p NAME:=VALUE] [--params-file FILE] [-r RULE] ...]

{what}

Everything is set through ROS arguments: parameters with -p NAME:=VALUE or
--params-file FILE (e.g. config/eha.yaml, config/aircraft.yaml), the namespace with
-r __ns:=/NAME. The node's parameters (NAME: default):
{parameters}
and every physical parameter and fault (fault.NAME) of docs/parameters.md and
docs/faults.md. Topics, QoS, clocking and diagnostics: docs/node.md.

options:
  -h, --help  show this help message and exit

Exit status: 0 after SIGINT or SIGTERM; 2 for a bad start-up (one line names the cause).
"""


_WHAT = {
    False: 'Run the eha actuator emulator node until SIGINT or SIGTERM, recording the run.',
    True: 'Run the eha actuator emulator as a managed (lifecycle) node until SIGINT or\n'
          'SIGTERM: unconfigured until /eha/change_state configures it (parameters\n'
          'checked, actuators built, run file opened), stepping while active; each\n'
          'cleanup closes the run file. States and services: docs/node.md.',
}


def usage(managed: bool = False) -> str:
    """Return the text of ``eha_node --help`` (``eha_managed_node --help``)."""
    from ..ros.parameter_descriptors import NODE_PARAMETER_DEFAULTS
    derived = {'actuators': '[joint_name]',
               'per_actuator_topics': 'true for one actuator, false for several'}
    parameters = '\n'.join(f'  {name}: {derived.get(name, repr(value))}'
                           for name, value in NODE_PARAMETER_DEFAULTS.items())
    return USAGE.format(prog='eha_managed_node' if managed else 'eha_node',
                        what=_WHAT[managed], parameters=parameters)


def _process_age_s() -> Optional[float]:
    """Return the seconds since this process started (Linux), or None where unknown."""
    try:
        with open('/proc/self/stat', 'rb') as stat:
            fields = stat.read().rpartition(b')')[2].split()
        started = int(fields[19]) / os.sysconf('SC_CLK_TCK')  # starttime, since boot
        return time.clock_gettime(time.CLOCK_BOOTTIME) - started
    except (OSError, ValueError, IndexError, AttributeError):
        return None


def main(args=None, managed: bool = False) -> int:
    """Run the ``eha`` node until SIGINT or SIGTERM; return the exit status.

    A bad start-up (ROS arguments, params file, node name or namespace, parameter value or
    name) prints one line naming what is wrong and returns 2. ``-h``/``--help`` prints the
    usage and returns 0 without starting a node. ``managed``: a lifecycle node (its
    parameter values are checked at each configure instead, a refused one logged).
    """
    program = 'eha_managed_node' if managed else 'eha_node'
    if wants_help(sys.argv if args is None else args):
        print(usage(managed), end='')
        return 0
    began = time.monotonic()
    from ..ros.node import EhaNode, SPIN_TIMEOUT_S  # loads the kernels (numba's cache)
    node = None
    keep_freed_heap()
    # before rclpy.init creates the participant
    profile = set_sim_time_profile() if sim_time_requested(args) else None
    try:
        try:
            check_remapped_names(args)
            with _stderr_held(STARTUP_ERRORS):
                stop = StopSignals(args)
                node = EhaNode(autostart=False, managed=managed,
                               on_configure=_record_if_asked if managed else None)
        except STARTUP_ERRORS as error:
            print(f'{program}: {startup_error(error)}', file=sys.stderr)
            return 2
        if not managed:
            _record_if_asked(node)
            node.start()
        age = _process_age_s()
        node.get_logger().info(
            'ready in %.3f s (%.3f s since the process started): %s'
            % (time.monotonic() - began, age if age is not None else float('nan'),
               'unconfigured' if managed else 'the clock runs'))
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        # What start-up made (the modules, the compiled kernels, the node) is kept for the
        # process's life: frozen, the collector does not walk it, in a tick nor at exit
        # (where walking it takes seconds after a flood).
        gc.freeze()
        while not stop.requested and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # a stop (Ctrl-C before the handlers, or rclpy shut down): exit 0 below
    finally:
        if node is not None:
            node.close_recorder()
            node.destroy_node()
        rclpy.try_shutdown()
        if profile is not None:
            os.remove(profile)
    return 0


if __name__ == '__main__':
    sys.exit(main())
