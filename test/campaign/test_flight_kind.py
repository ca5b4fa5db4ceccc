"""The flight run kind: each row the offline flight of its faults, the same on any cluster."""

import math
import os

from campaign_cases import eha_campaign, FLIGHT, rows_of, write_campaign
from eha_ros.campaign.campaign_file import CampaignError, load_campaign
from eha_ros.campaign.execution import run_campaign
from eha_ros.campaign.flight_kind import FLIGHT_METRICS
from eha_ros.campaign.report import _fault_map, load_report, write_plots
from eha_ros.campaign.run_kinds import RUN_KINDS
from eha_ros.campaign.store import read_results, ResultStore
from eha_ros.flight.loop import fly
from eha_ros.flight.report import summary
from eha_ros.flight.scenario import load_flight_scenario
import pytest

JAM = ('run: flight\nscenario: bank_doublet\n'
       'grid:\n  left_aileron.fault.jam: [false, true]\n  fault.onset_s: [0.5]\n')


def test_a_row_is_the_offline_flight_of_the_scenario_with_that_fault(tmp_path):
    # The shipped jammed_aileron scenario is the bank doublet with the left aileron
    # jamming at 0.5 s: the campaign's jammed sample must fly exactly that flight.
    campaign = load_campaign(write_campaign(tmp_path, JAM))
    healthy, jammed = RUN_KINDS['flight'].run_chunk(campaign, 0, 2)
    assert (healthy['status'], jammed['status']) == ('ok', 'ok')
    for row, scenario in ((healthy, 'bank_doublet'), (jammed, 'jammed_aileron')):
        figures = summary(fly(load_flight_scenario(scenario)))
        assert {name: row[name] for name in FLIGHT_METRICS} == {
            name: figures[name] for name in FLIGHT_METRICS}
    # The right aileron alone rolls the aircraft: the bank is tracked worse, the pitch
    # is not the jam's business.
    assert jammed['bank_rms_error_deg'] > healthy['bank_rms_error_deg'] + 1.0
    assert jammed['bank_settled_error_deg'] > 2.0 * healthy['bank_settled_error_deg']
    assert jammed['pitch_rms_error_deg'] < 0.5 and healthy['pitch_rms_error_deg'] < 0.5


def test_the_rows_are_the_same_whatever_the_workers_and_the_chunking(tmp_path):
    path = write_campaign(tmp_path, FLIGHT, samples=2, chunk_size=4)
    results = []
    for workers, chunk_size in ((1, 4), (2, 1)):
        campaign = load_campaign(path)
        campaign.chunk_size = chunk_size
        out = str(tmp_path / f'out_{workers}_{chunk_size}')
        run = run_campaign(campaign, out, workers=workers)
        assert (run.ran, run.errors, run.workers) == (4, 2, workers)
        results.append(rows_of(read_results(out)))
    assert results[0] == results[1]
    rows = results[0]
    assert [row['sample'] for row in rows] == [0, 1, 2, 3]
    for row in rows:
        if row['rudder.fault.oscillation_hz'] == 600.0:
            # Above half the loop's rate: the sample fails alone, saying why.
            assert row['status'] == 'error' and row['passed'] is False
            assert 'fault.oscillation_hz' in row['error'] and 'half the model' in row['error']
            assert row['bank_rms_error_deg'] is None
        else:
            assert row['status'] == 'ok' and row['error'] == ''
            assert row['passed'] == (row['bank_settled_error_deg'] <= 2.0)
            assert row['margin.bank_settled_error_deg'] == 2.0 - row['bank_settled_error_deg']
            assert all(math.isfinite(row[name]) for name in FLIGHT_METRICS)


def _refused(tmp_path, text):
    with pytest.raises(CampaignError) as error:
        load_campaign(write_campaign(tmp_path, text))
    message = str(error.value)
    assert '\n' not in message
    return message


HEAD = 'run: flight\nscenario: bank_doublet\n'


@pytest.mark.parametrize('text, expected', [
    (HEAD + 'grid: {left_aileron.stiffness: [1.0]}\n',
     'grid.left_aileron.stiffness: unknown name; a flight campaign varies'),
    (HEAD + 'grid: {nose_wheel.fault.jam: [true]}\n', 'actuators left_aileron, '),
    (HEAD + 'vary: {fault.onset_s: {uniform: [1.0, 12.0]}}\nsamples: 2\n',
     "must be in [0, 12) s, the flight scenario's duration (got 12.0)"),
    (HEAD + 'grid: {left_aileron.fault.onset_s: [-1.0], left_aileron.fault.jam: [true]}\n',
     'grid.left_aileron.fault.onset_s: list [-1.0] leaves the rule'),
    (HEAD + 'vary: {left_aileron.fault.supply_factor: {uniform: [0.5, 1.5]}}\nsamples: 2\n',
     'leaves the rule of fault.supply_factor'),
    (HEAD + 'grid: {left_aileron.fault.jam: [0.5]}\n', 'fault.jam: must be a bool'),
    (HEAD + 'limits: {bank_error: {max: 2}}\ngrid: {fault.jam: [true]}\n',
     "limits: unknown metric 'bank_error'; metrics are bank_rms_error_deg"),
    ('run: flight\nscenario: jammed_aileron\ngrid: {fault.onset_s: [1.0]}\n',
     'flight scenario jammed_aileron: has a faults schedule'),
    ('run: flight\ngrid: {fault.onset_s: [1.0]}\n', 'scenario: missing'),
    ('run: flight\nscenario: barrel_roll\ngrid: {fault.onset_s: [1.0]}\n', 'barrel_roll'),
    (HEAD + 'spec: default\ngrid: {fault.jam: [true]}\n',
     "unknown key 'spec'; keys of a flight campaign are"),
])
def test_a_bad_flight_campaign_is_refused_naming_the_key_and_the_rule(
        tmp_path, text, expected):
    assert expected in _refused(tmp_path, text)


def test_eha_campaign_refuses_a_bad_flight_campaign_before_starting_work(tmp_path):
    path = write_campaign(tmp_path, HEAD + 'vary: {fault.onset_s: {uniform: [0, 20]}}\n'
                          'samples: 3\n')
    run = eha_campaign('run', path, '--out', 'out', cwd=tmp_path, timeout_s=60)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and 'vary.fault.onset_s: uniform [0.0, 20.0] leaves the rule ' \
        "of fault.onset_s: must be in [0, 12) s, the flight scenario's duration" in lines[0]
    assert not os.path.exists(tmp_path / 'out')


def test_the_fault_map_of_a_flight_campaign_is_each_fault_against_its_onset(tmp_path):
    text = HEAD + ('limits: {bank_settled_error_deg: {max: 2.0}}\ngrid:\n'
                   '  left_aileron.fault.jam: [false, true]\n'
                   '  left_aileron.fault.supply_factor: [1.0, 0.0]\n'
                   '  fault.onset_s: [0.5, 6.0]\n')
    campaign = load_campaign(write_campaign(tmp_path, text))
    kind = RUN_KINDS['flight']
    rows = kind.run_chunk(campaign, 0, campaign.total)
    ResultStore(str(tmp_path / 'out'), campaign, kind.metrics(campaign)).write_chunk(0, rows)
    report = load_report(str(tmp_path / 'out'))
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    figure = _fault_map(report, plt)
    panels = [ax for ax in figure.axes if ax.get_visible() and ax.get_xlabel()]
    assert [ax.get_xlabel() for ax in panels] == [
        'left_aileron.fault.jam (the other faults healthy)',
        'left_aileron.fault.supply_factor (the other faults healthy)']
    assert all(ax.get_ylabel() == 'fault.onset_s [s]' for ax in panels)
    # Each panel: the four samples with the other fault healthy, one cell each,
    # coloured 1 (failed) or 0 (passed) as the rows say.
    for ax, name, other, healthy in zip(
            panels, ('left_aileron.fault.jam', 'left_aileron.fault.supply_factor'),
            ('left_aileron.fault.supply_factor', 'left_aileron.fault.jam'), (1.0, False)):
        cells = ax.collections[0]
        alone = sorted((float(row[name]), row['fault.onset_s'], 0.0 if row['passed'] else 1.0)
                       for row in rows if row[other] == healthy)
        drawn = sorted(zip(cells.get_offsets()[:, 0], cells.get_offsets()[:, 1],
                           cells.get_array()))
        assert [tuple(map(float, cell)) for cell in drawn] == alone
    plt.close(figure)
    names = [os.path.basename(p) for p in write_plots(report, str(tmp_path / 'plots'))]
    assert names == ['histograms.png', 'scatter.png', 'fault_map.png']
