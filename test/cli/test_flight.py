"""``eha_flight`` as a user runs it: offline flights, their summary and plots, bad input."""

import math
import os
import subprocess
import sys

import eha_ros
from eha_ros.cli import flight
from eha_ros.ros.dds_heartbeat import PROFILES_VARIABLE
from flight_configs import scenario_file, variant
from interrupted_process import assert_interrupted, interrupt_when_working
import pytest
from ros_helpers import DOMAIN_ID

PACKAGE_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(eha_ros.__file__)))


def _run(*args, cwd, extra_path=()):
    env = dict(os.environ)
    env.pop(PROFILES_VARIABLE, None)  # the test probe's, not the programs'
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [*extra_path, PACKAGE_ROOT,
                                                      env.get('PYTHONPATH')]))
    return subprocess.run([sys.executable, '-m', 'eha_ros.cli.flight', *map(str, args)],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


def test_an_offline_faulty_flight_prints_its_effects_and_plots(tmp_path):
    done = _run('--offline', '--scenario', 'jammed_aileron', '--duration', '3',
                '--out', tmp_path / 'out', cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert 'scenario jammed_aileron' in out and '3000 steps at 1000 Hz, offline' in out
    assert 'bank error: RMS' in out and 'peak hinge load' in out
    assert 'fault effects (healthy -> faulty):' in out
    assert 'left_aileron (from 0.5 s): travel' in out
    assert os.path.getsize(tmp_path / 'out' / 'jammed_aileron.png') > 10000
    assert done.stderr == ''


@pytest.mark.parametrize('change, message', [
    (lambda d: d.update(aircraft='no_such_plane'), "'no_such_plane' is not a JSBSim aircraft"),
    (lambda d: d['surfaces'].update({'fcs/no-such-pos-rad': {'rudder': 1.0}}),
     "'fcs/no-such-pos-rad' is not a JSBSim property of the 737"),
    (lambda d: d['surfaces']['fcs/rudder-pos-rad'].update(tail_wheel=1.0),
     "'tail_wheel' is not an actuator of the actuators file"),
    (lambda d: d.update(initial_conditions={'altitude_ft': 30000.0, 'airspeed_kt': 60.0}),
     'the 737 does not trim at these initial conditions'),
])
def test_bad_configuration_is_one_line_and_exit_2(tmp_path, capfd, change, message):
    path = variant(tmp_path, change)
    assert flight.main(['--offline', '--config', path, '--out', str(tmp_path)]) == 2
    out, err = capfd.readouterr()
    assert out == ''
    assert err.count('\n') == 1 and err.startswith('eha_flight: error: ') and message in err


def test_a_bad_option_is_one_line_and_exit_2(tmp_path):
    done = _run('--offline', '--scenario', 'no_such_flight', cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.count('\n') == 1 and "'no_such_flight': no such file" in done.stderr
    assert 'Traceback' not in done.stderr


def test_without_jsbsim_the_flight_tools_say_so_and_the_node_still_starts(tmp_path):
    # A jsbsim that cannot be imported, first on the path.
    blocker = tmp_path / 'blocker'
    blocker.mkdir()
    (blocker / 'jsbsim.py').write_text("raise ImportError('no jsbsim here')\n")
    done = _run('--offline', cwd=tmp_path, extra_path=[str(blocker)])
    assert done.returncode == 2
    assert done.stderr == ('eha_flight: error: the flight tools need JSBSim: pip install '
                           "'jsbsim==1.3.*' (or pip install 'eha_ros[flight]')\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(blocker), PACKAGE_ROOT]))
    for module in ('eha_ros.cli.node', 'eha_ros.cli.demo'):
        started = subprocess.run([sys.executable, '-m', module, '--help'], cwd=tmp_path,
                                 env=env, capture_output=True, text=True, timeout=60)
        assert started.returncode == 0, started.stderr


def _decoded(bag, topic):
    """Return every message of ``topic`` in the bag's parts, decoded (mcap + mcap_ros2)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from eha_ros.recording.bag_directory import bag_parts
    found = []
    for part in bag_parts(bag):
        with open(part, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, _, message in reader.iter_decoded_messages(log_time_order=False):
                if channel.topic == topic:
                    found.append(message)
    return found


def _stamp_ns(message):
    return message.header.stamp.sec * 10 ** 9 + message.header.stamp.nanosec


def test_a_lock_step_flight_over_ros_is_checked_and_replayed(tmp_path):
    # The three nodes in the session's domain; the node's run recorded under --out, every
    # input taken at its step, the actuators replayed from it bit for bit; the same bag
    # holds the aircraft state and the autopilot's references and status.
    scenario = scenario_file(tmp_path, 'jammed_aileron', lambda d: d.update(
        duration_s=0.3, bank='step:20deg@0.05', faults={'left_aileron': ['jam=true@0.1']}))
    done = _run('--scenario', scenario, '--out', tmp_path / 'out', '--domain-id', DOMAIN_ID,
                cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    out = done.stdout
    assert 'eha_node + eha_autopilot + eha_fdm, lock-step on /clock' in out
    assert 'eha_autopilot exit 0, eha_node exit 0' in out
    assert ('every joint_loads and joint_commands message reached the node before the step '
            'it was stamped for') in out
    assert 'left_aileron (from 0.1 s): travel' in out
    assert 'faults: from step 101 left_aileron: ramp_s=0.0; from step 101 left_aileron: ' \
        'jam=True' in out
    assert 'the run is reproduced (steps 1-300)' in out
    assert os.path.getsize(tmp_path / 'out' / 'scenario.png') > 10000
    from eha_ros.flight.law import LAW_OUTPUTS
    from eha_ros.ros.fdm_node import AIR_DATA_LABELS, ORIGIN_NS
    bag, = [path for path in (tmp_path / 'out').iterdir() if path.is_dir()]
    # The state of every law step (100 Hz: every 10th of the 300 steps), each stamped with
    # its model time; the FDM repeats a state the autopilot has not answered yet (the
    # same message again), so each stamp is there once or more, and no other.
    law_steps = [ORIGIN_NS + k * 10_000_000 for k in range(30)]
    for topic in ('/aircraft/imu', '/aircraft/odometry'):
        stamps = [_stamp_ns(message) for message in _decoded(bag, topic)]
        assert sorted(set(stamps)) == law_steps, topic
        assert stamps == sorted(stamps), topic
    imu = {_stamp_ns(m): m for m in _decoded(bag, '/aircraft/imu')}
    assert all(m.header.frame_id == 'base_link' for m in imu.values())
    assert all(9.0 < m.linear_acceleration.z < 10.6 for m in imu.values())  # about 1 g up
    air_data = _decoded(bag, '/aircraft/air_data')
    assert air_data[0].layout.dim[0].label == ','.join(AIR_DATA_LABELS)
    times = sorted({round(m.data[0] * 1e9) for m in air_data})
    assert times == [stamp - ORIGIN_NS for stamp in law_steps]
    assert all(200.0 < m.data[1] < 260.0 for m in air_data)  # the cruise's true airspeed
    status = _decoded(bag, '/autopilot/status')
    assert status[0].layout.dim[0].label == ','.join(('imu_stamp_ns',) + LAW_OUTPUTS)
    assert sorted({round(m.data[0]) for m in status}) == law_steps
    bank = LAW_OUTPUTS.index('bank_ref_rad') + 1
    # The bank reference the law read: the scenario's 20 deg step at 0.05 s.
    assert all(m.data[bank] == (math.radians(20.0) if m.data[0] >= ORIGIN_NS + 50_000_000
                                else 0.0) for m in status)
    from eha_ros.recording.run_file import read_run
    run = read_run(str(bag))
    assert run.record_topic_losses == {}
    assert set(run.record_topics) == {'/aircraft/imu', '/aircraft/odometry',
                                      '/aircraft/air_data', '/autopilot/status'}
    assert 'recorded extras (messages; not actuator inputs, not replayed): /aircraft/imu ' \
        '(sensor_msgs/msg/Imu) ' in out and 'lost: none' in out


def test_a_real_time_flight_over_ros_runs_and_replays(tmp_path):
    # The nodes on their own clocks, the FDM at 120 Hz: nothing is exact, but the flight
    # is flown and summarized, and the node's recording replays bit for bit.
    done = _run('--real-time', '--scenario', 'bank_doublet', '--duration', '1.5', '--out',
                tmp_path / 'out', '--domain-id', DOMAIN_ID, cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    out = done.stdout
    assert 'eha_node + eha_autopilot + eha_fdm, real time' in out
    assert 'bank error: RMS' in out and 'eha_node exit 0' in out
    assert 'every output bit-identical to the recording: the run is reproduced' in out
    # The FDM publishes the state at every one of its steps (120 Hz: 180 in 1.5 s), once
    # each, stamped with its step's time on the FDM's clock; the node's bag has every one.
    from eha_ros.ros.fdm_node import ORIGIN_NS
    bag, = [path for path in (tmp_path / 'out').iterdir() if path.is_dir()]
    period_ns = round(1e9 / 120.0)
    for topic in ('/aircraft/imu', '/aircraft/odometry'):
        stamps = [_stamp_ns(message) for message in _decoded(bag, topic)]
        assert stamps == [ORIGIN_NS + k * period_ns for k in range(180)], topic
    assert len(_decoded(bag, '/aircraft/air_data')) == 180
    # The law at its own 100 Hz on the latest Imu: each status names a state published.
    status = _decoded(bag, '/autopilot/status')
    assert status and {round(m.data[0]) for m in status} <= set(stamps)


@pytest.mark.parametrize('program', ['fdm', 'autopilot'])
def test_the_nodes_refuse_a_bad_start_up_in_one_line(program, tmp_path, capfd):
    module = __import__(f'eha_ros.cli.{program}', fromlist=['main'])
    assert module.main(['--scenario', 'no_such_flight']) == 2
    path = variant(tmp_path, lambda d: d['hinge'].pop('rudder'))
    assert module.main(['--config', path]) == 2
    out, err = capfd.readouterr()
    lines = err.splitlines()
    assert out == '' and len(lines) == 2
    assert lines[0].startswith(f'eha_{program}: error: ') and 'no_such_flight' in lines[0]
    assert "no model for actuator 'rudder'" in lines[1]


def test_ctrl_c_during_an_offline_flight_exits_2_interrupted(tmp_path):
    status, out, err = interrupt_when_working(
        'eha_ros.cli.flight', ['--offline', '--duration', '600', '--out', tmp_path],
        lambda out, err: 'actuators,' in out)
    assert_interrupted(status, err, 'eha_flight')


@pytest.mark.parametrize('content, message', [
    (b'\xfe\xff' * 32, 'not UTF-8 text (byte 0xfe at offset 0)'),
    (b'aircraft: [unclosed', 'not valid YAML'),
    (b'- a list', 'expected a mapping of'),
])
def test_an_unreadable_flight_file_is_one_line_and_exit_2(tmp_path, capfd, content, message):
    for option in ('--config', '--scenario'):
        path = tmp_path / 'bad.yaml'
        path.write_bytes(content)
        assert flight.main(['--offline', option, str(path), '--out', str(tmp_path)]) == 2
        out, err = capfd.readouterr()
        assert out == '' and err.count('\n') == 1, err
        assert err.startswith(f'eha_flight: error: {path}: ') and message in err, err
