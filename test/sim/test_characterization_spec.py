"""Spec files, the report against them and ``eha_characterize``'s exit statuses (offline)."""

import json

from eha_ros.cli.characterize import main
from eha_ros.sim.characterization import Figure, Results, Sequence
from eha_ros.sim.characterization_spec import (evaluate, format_report, load_spec,
                                               results_json, SpecError, unjudged)
import pytest


def _write(tmp_path, text, name='spec.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_shipped_specs_load_and_name_only_measured_figures():
    for name in ('default', 'fine_threshold'):
        spec = load_spec(name)
        assert spec.limits and spec.description
    assert load_spec('fine_threshold').limits['threshold_deg'].maximum == 0.05


@pytest.mark.parametrize('text, message', [
    ('limits: {}\ncolour: red\n', "unknown key 'colour'"),
    ('limits:\n  bandwidth_hz_at_2deg: {min: 3}\n', "unknown figure 'bandwidth_hz_at_2deg'"),
    ('limits:\n  threshold_deg: {below: 3}\n', 'expected {min: X} and/or {max: Y}'),
    ('limits:\n  threshold_deg: {max: fast}\n', 'must be a finite number'),
    ('sequence:\n  amplitudes: [1]\n', "unknown setting 'amplitudes'"),
    ('- a list\n', 'expected a mapping'),
])
def test_bad_specs_are_refused_naming_the_problem(tmp_path, text, message):
    with pytest.raises(SpecError, match=message.replace('{', r'\{').replace('}', r'\}')):
        load_spec(_write(tmp_path, text))


def test_a_limit_needs_its_figure_in_the_sequence(tmp_path):
    text = 'limits:\n  bandwidth_hz_at_2deg: {min: 3}\nsequence:\n  amplitudes_deg: [2]\n'
    assert 'bandwidth_hz_at_2deg' in load_spec(_write(tmp_path, text)).limits
    # A limit of a procedure left out is kept, and reported as not judged.
    spec = load_spec(_write(tmp_path, 'limits:\n  no_load_rate_deg_s: {min: 1}\n'),
                     {'procedures': ['step']})
    assert unjudged(spec, {'step_rise_time_s': Figure(0.1, 's')}) == ['no_load_rate_deg_s']


@pytest.mark.parametrize('timing, passed', [
    ({}, True), ({'mode': 'sim time', 'timing_kept': True}, True),
    ({'mode': 'real time', 'timing_kept': False}, False)])
def test_a_run_that_did_not_keep_its_timing_does_not_pass(tmp_path, timing, passed):
    spec = load_spec(_write(tmp_path, 'limits:\n  no_load_rate_deg_s: {min: 250}\n'))
    results = Results('live node', 1e-3, spec.sequence, timing=timing,
                      figures={'no_load_rate_deg_s': Figure(283.0, 'deg/s')})
    rows = evaluate(spec, results.figures)
    assert rows[0][4] == 'pass'
    assert json.loads(results_json(results, spec, rows))['passed'] is passed


def test_margins_verdicts_and_bounds(tmp_path):
    text = ('limits:\n  no_load_rate_deg_s: {min: 250}\n  threshold_deg: {max: 0.1}\n'
            '  bandwidth_hz_at_1deg: {min: 3}\n  hysteresis_deg: {min: 0.1, max: 0.3}\n')
    spec = load_spec(_write(tmp_path, text))
    figures = {'no_load_rate_deg_s': Figure(283.0, 'deg/s'),
               'threshold_deg': Figure(0.2, 'deg'),
               'bandwidth_hz_at_1deg': Figure(30.0, 'Hz', '>'),
               'hysteresis_deg': Figure(0.25, 'deg'),
               'step_rise_time_s': Figure(0.08, 's')}
    rows = {row[0]: row for row in evaluate(spec, figures)}
    assert rows['no_load_rate_deg_s'][3:] == ('+33', 'pass')
    assert rows['threshold_deg'][3:] == ('-0.1', 'FAIL')
    assert rows['bandwidth_hz_at_1deg'][2:] == ('>30 Hz', '+27', 'pass')
    assert rows['hysteresis_deg'][3:] == ('+0.05', 'pass')
    assert rows['step_rise_time_s'][4] == ''  # reported, not judged
    table = format_report(list(rows.values()))
    assert table.splitlines()[0].split('|')[1].strip() == 'figure'
    # A figure that was not measured fails its limit.
    rows = evaluate(spec, {'threshold_deg': Figure(None, 'deg')})
    assert rows[0][4] == 'FAIL'


def test_default_spec_passes_and_writes_json_and_plots(tmp_path, capsys):
    out = tmp_path / 'out'
    status = main(['--spec', 'default', '--json', str(out / 'r.json'), '--plots', str(out)])
    report = capsys.readouterr().out
    assert status == 0, report
    assert '<actuator name="fcs/eha-actuator">' in report and 'passed' in report
    document = json.loads((out / 'r.json').read_text())
    assert document['passed'] is True
    assert document['figures']['no_load_rate_deg_s']['result'] == 'pass'
    assert set(document['frequency_response']) == {'0.2deg', '1deg', '5deg', '15deg'}
    assert document['sequence']['amplitudes_deg'] == [0.2, 1.0, 5.0, 15.0]
    assert document['jsbsim_fit']['rate_limit_deg_s'] == pytest.approx(283.4, abs=0.1)
    for name in ('bode', 'step', 'hysteresis'):
        assert (out / f'{name}.png').stat().st_size > 10_000


def test_fine_threshold_spec_fails_on_the_threshold_only(capsys):
    status = main(['--spec', 'fine_threshold'])
    out = capsys.readouterr().out
    assert status == 1
    assert out.strip().splitlines()[-1] == 'eha_characterize: FAILED: threshold_deg'


@pytest.mark.parametrize('argv, message', [
    (['--spec', 'no_such_spec'], "spec 'no_such_spec': no such file"),
    (['--set', 'colour=1'], "'colour' is not a parameter"),
    (['--amplitudes', '1,x'], 'expected numbers'),
    (['--procedures', 'rate,bode'], "unknown 'bode'"),
    (['--dt', '0'], "--dt: must be > 0 s (got '0')"),
    (['--target', 'ros', '--set', 'kp_a_per_rad=0.1'], '--set applies to the offline model'),
])
def test_bad_input_exits_2_with_one_line(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('eha_characterize: error: ')
    assert message in err[0]


def test_sequence_from_spec_and_command_line_combine(tmp_path):
    text = 'limits: {}\nsequence:\n  amplitudes_deg: [2]\n  step_deg: 3\n'
    spec = load_spec(_write(tmp_path, text), {'amplitudes_deg': [1.0, 4.0]})
    assert spec.sequence == Sequence(amplitudes_deg=(1.0, 4.0), step_deg=3.0)


@pytest.mark.parametrize('limit, figure, margin, verdict', [
    # >X: the value lies above X (a bandwidth beyond the highest frequency tested).
    ('{min: 3}', Figure(30.0, 'Hz', '>'), '+27', 'pass'),   # above 30, so above 3
    ('{min: 3}', Figure(3.0, 'Hz', '>'), '+0', 'pass'),
    ('{min: 50}', Figure(30.0, 'Hz', '>'), '-', 'FAIL'),    # above 30: 50 not measured
    ('{max: 20}', Figure(30.0, 'Hz', '>'), '-10', 'FAIL'),  # above 30, so above 20
    ('{max: 50}', Figure(30.0, 'Hz', '>'), '-', 'FAIL'),    # above 30: not measured
    ('{max: 30}', Figure(30.0, 'Hz', '>'), '-', 'FAIL'),
    # <X: the value lies below X (a threshold below the smallest step tried).
    ('{max: 0.05}', Figure(0.005, 'deg', '<'), '+0.045', 'pass'),
    ('{max: 0.001}', Figure(0.005, 'deg', '<'), '-', 'FAIL'),
    ('{min: 0.01}', Figure(0.005, 'deg', '<'), '-0.005', 'FAIL'),
    ('{min: 0.001}', Figure(0.005, 'deg', '<'), '-', 'FAIL'),
    ('{min: 0.001, max: 0.01}', Figure(0.005, 'deg', '<'), '-', 'FAIL'),
    ('{min: 3}', Figure(None, 'Hz'), '-', 'FAIL'),
])
def test_a_bound_passes_only_what_it_measured(tmp_path, limit, figure, margin, verdict):
    spec = load_spec(_write(tmp_path, f'limits:\n  bandwidth_hz_at_1deg: {limit}\n'))
    (row,) = evaluate(spec, {'bandwidth_hz_at_1deg': figure})
    assert row[3:] == (margin, verdict)
