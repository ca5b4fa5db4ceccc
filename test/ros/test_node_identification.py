"""eha_identify on a run recorded over ROS: the same estimates as the offline run.

``eha_scenario`` plays the identification manoeuvre into a real ``eha_node`` over DDS,
the faults set at runtime through the node's parameters at their times; the node records
the run. ``eha_sim`` runs the same scenario offline. Both are identified from their
files alone: the estimates agree with the truth and with each other.
"""

import json
import os
import signal

import pytest
from ros_helpers import NodeProcess, REPO, run_module

FAULTS = 'faults: [seed=3@0.2, sensor_noise_rad=1e-4@0.2, friction_factor=2@0.5, ' \
         'backlash_rad=0.004@0.5]\n'


def test_a_node_run_with_runtime_faults_gives_the_offline_estimates(tmp_path):
    with open(os.path.join(REPO, 'config', 'scenarios', 'identification.yaml')) as stream:
        scenario = stream.read()
    path = tmp_path / 'manoeuvre.yaml'
    path.write_text(scenario + FAULTS)
    with NodeProcess('-p', f'record_dir:={tmp_path / "runs"}') as node, \
            NodeProcess(module='eha_ros.cli.scenario', args=[str(path)]) as player:
        assert player.wait(90.0) == 0, player.output()
        assert node.stop(signal.SIGINT) == 0, node.output()
    (run,) = os.listdir(tmp_path / 'runs')
    offline = tmp_path / 'offline.csv'
    completed = run_module('eha_ros.cli.sim', '--scenario', path, '--csv', offline)
    assert completed.returncode == 0, completed.stderr
    estimates = {}
    for name, source in (('node', tmp_path / 'runs' / run), ('offline', offline)):
        report = tmp_path / f'{name}.json'
        completed = run_module('eha_ros.cli.identify', source, '--json', report,
                               timeout_s=240)
        assert completed.returncode == 0, completed.stdout + completed.stderr
        estimates[name] = json.loads(report.read_text())['estimates']
    for name in ('node', 'offline'):
        assert estimates[name]['friction_factor']['value'] == pytest.approx(2.0, rel=0.05)
        assert estimates[name]['backlash_rad']['value'] == pytest.approx(0.004, rel=0.10)
    for field in ('friction_factor', 'backlash_rad', 'torque_motor_factor'):
        assert estimates['node'][field]['value'] == pytest.approx(
            estimates['offline'][field]['value'], rel=0.02), field
