"""Small campaign files for the tests, ``eha_campaign`` as a process, results compared.

The acceptance campaign plays a shortened sequence (two amplitudes, two frequencies,
two threshold steps, a coarse stall bisection) so that a sample takes a fraction of a
second; the scenario campaign sweeps a supply loss over its onset on the paper's case.
The flight campaign flies the bank doublet with the left aileron's supply loss at an
onset, and a rudder oscillation at 600 Hz in half the samples, above half the loop's
1000 Hz rate: those samples fail alone. The identify campaign identifies the healthy
actuator and a friction of 2.0 on the manoeuvre, and gives half its samples a dynamic
friction above the static one (TFRd0 <= TFRs0 broken): those fail alone.
"""

import math
import os
import subprocess
import sys
import time

import eha_ros

PACKAGE_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(eha_ros.__file__)))

ACCEPTANCE = """\
description: tolerances of the default actuator, a quick sequence
run: acceptance
spec: default
sequence:
  amplitudes_deg: [1.0, 15.0]
  frequencies_hz: [1.0, 4.0]
  threshold_steps_deg: [0.05, 0.2]
  stall_tolerance: 0.05
  hysteresis_period_s: 2.0
samples: {samples}
seed: 7
chunk_size: {chunk_size}
vary:
  static_friction_nm: {{uniform: [0.8, 1.3], relative: true}}
  dynamic_friction_nm: {{uniform: [0.6, 1.3], relative: true}}
  fault.leakage_m3_per_s_pa: {{uniform: [0.0, 2.0e-13]}}
"""

SCENARIO = """\
description: supply loss at an onset, the paper's case
run: scenario
scenario: paper_fig4
limits:
  peak_error_rad: {{max: 0.02}}
samples: {samples}
seed: 3
chunk_size: {chunk_size}
vary:
  fault.supply_factor: {{uniform: [0.05, 1.0]}}
  fault.onset_s: {{uniform: [0.0, 1.2]}}
"""

FLIGHT = """\
description: a supply loss of the left aileron in the bank doublet
run: flight
scenario: bank_doublet
limits:
  bank_settled_error_deg: {{max: 2.0}}
samples: {samples}
seed: 5
chunk_size: {chunk_size}
grid:
  rudder.fault.oscillation_hz: [0.0, 600.0]
vary:
  left_aileron.fault.supply_factor: {{uniform: [0.0, 1.0]}}
  left_aileron.fault.onset_s: {{uniform: [0.0, 11.0]}}
"""

IDENTIFY = """\
description: the healthy actuator and a friction of 2.0, identified
run: identify
seed: 4
chunk_size: {chunk_size}
grid:
  fault.friction_factor: [1.0, 2.0]
  dynamic_friction_nm: {{list: [1.0, 100.0], relative: true}}
"""


def write_campaign(directory, text, name='campaign', **values):
    """Write ``text`` as ``directory/name.yaml`` (formatted with ``values`` if any); its path."""
    path = os.path.join(str(directory), f'{name}.yaml')
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write(text.format(**values) if values else text)
    return path


def campaign_env():
    """Return the environment of a console script on the eha_ros the tests imported."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [PACKAGE_ROOT, env.get('PYTHONPATH')]))
    return env


def campaign_command(*args):
    """Return the command line of ``eha_campaign ARGS``."""
    return [sys.executable, '-m', 'eha_ros.cli.campaign', *map(str, args)]


def eha_campaign(*args, cwd, timeout_s=180):
    """Run ``eha_campaign ARGS`` in ``cwd`` to its end; return the completed process."""
    return subprocess.run(campaign_command(*args), cwd=cwd, env=campaign_env(),
                          capture_output=True, text=True, timeout=timeout_s)


def wait_for(condition, timeout_s, what):
    """Poll ``condition()`` every 20 ms until it is true; fail after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout_s} s waiting for {what}')
        time.sleep(0.02)


def rows_of(table):
    """Return a results table as a list of row dicts, NaN made comparable (None)."""
    rows = table.to_pylist()
    return [{key: (None if isinstance(value, float) and math.isnan(value) else value)
             for key, value in row.items()} for row in rows]
