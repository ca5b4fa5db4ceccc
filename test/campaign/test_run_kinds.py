"""The run kinds: a chunk's rows, a failing sample recorded, each row as if run alone."""

import math

from campaign_cases import ACCEPTANCE, rows_of, SCENARIO, write_campaign
from eha_ros import make_model
from eha_ros.campaign.campaign_file import load_campaign
from eha_ros.campaign.run_kinds import RUN_KINDS
from eha_ros.campaign.run_rows import judge, Metric, new_row, Value
from eha_ros.sim.characterization_spec import Limit
from eha_ros.sim.fault_schedule import FaultSchedule
from eha_ros.sim.simulation import run_metrics, simulate
import pyarrow as pa


def _same_rows(first, second):
    assert rows_of(pa.Table.from_pylist(first)) == rows_of(pa.Table.from_pylist(second))


def test_an_acceptance_chunk_records_a_failing_sample_and_runs_the_rest(tmp_path):
    # Each distribution keeps its own rule, but a dynamic friction of 1.6 N*m is above
    # the static 1.5 N*m: those samples break TFRd0 <= TFRs0 and fail alone.
    text = ACCEPTANCE.format(samples=3, chunk_size=6).split('vary:')[0] + (
        'grid:\n  dynamic_friction_nm: [1.0, 1.6]\n'
        'vary:\n  fault.leakage_m3_per_s_pa: {uniform: [0.0, 2.0e-13]}\n')
    campaign = load_campaign(write_campaign(tmp_path, text))
    kind = RUN_KINDS['acceptance']
    rows = kind.run_chunk(campaign, 0, 6)
    assert [row['sample'] for row in rows] == list(range(6))
    failed = [row for row in rows if row['status'] == 'error']
    ran = [row for row in rows if row['status'] == 'ok']
    assert len(failed) == 3 and len(ran) == 3
    for row in failed:
        assert row['dynamic_friction_nm'] == 1.6
        assert 'dynamic_friction_nm: must be <= static_friction_nm' in row['error']
        assert math.isnan(row['threshold_deg']) and row['passed'] is False
    for row in ran:
        assert row['error'] == ''
        assert math.isfinite(row['no_load_rate_deg_s']) and row['no_load_rate_deg_s'] > 0
        limited = [m.name for m in kind.metrics(campaign) if m.limit is not None]
        failing = [name for name in limited if not row['margin.' + name] >= 0]
        assert row['failed_items'] == ','.join(failing)
        assert row['passed'] == (not failing)
    # A sample's row is the same in a chunk of six and alone, or with only failing mates.
    _same_rows([rows[1]], kind.run_chunk(campaign, 1, 2))
    _same_rows(rows[2:5], kind.run_chunk(campaign, 2, 5))


def test_a_scenario_row_is_what_eha_sim_gives_with_that_fault_schedule(tmp_path):
    campaign = load_campaign(write_campaign(tmp_path, SCENARIO, samples=5, chunk_size=5))
    rows = RUN_KINDS['scenario'].run_chunk(campaign, 0, 5)
    scenario = campaign.settings.scenario
    for row in rows:
        assert row['status'] == 'ok'
        schedule = FaultSchedule.parse(
            [f'supply_factor={row["fault.supply_factor"]!r}@{row["fault.onset_s"]!r}'])
        model = make_model(scenario.model, scenario.params(), scenario.dt_s)
        expected = run_metrics(simulate(model, scenario.command, scenario.load,
                                        scenario.duration_s, schedule))
        assert row['peak_error_rad'] == expected.peak_error_rad
        assert row['final_angle_rad'] == expected.final_angle_rad
        assert row['passed'] == (expected.peak_error_rad <= 0.02)
        assert row['margin.peak_error_rad'] == 0.02 - expected.peak_error_rad


def test_a_jammed_rudder_stays_at_zero_and_the_other_surfaces_do_not_notice(tmp_path):
    text = ('run: scenario\nscenario: aircraft_manoeuvre\n'
            'grid: {rudder.fault.jam: [false, true]}\n')
    campaign = load_campaign(write_campaign(tmp_path, text))
    healthy, jammed = RUN_KINDS['scenario'].run_chunk(campaign, 0, 2)
    assert jammed['rudder.fault.jam'] is True
    assert jammed['rudder.final_angle_rad'] == 0.0
    # The rudder's command is a 6 deg sine: its error peaks at the sine's amplitude.
    assert math.isclose(jammed['rudder.peak_error_rad'], math.radians(6.0), rel_tol=1e-6)
    assert healthy['rudder.peak_error_rad'] < 0.2 * math.radians(6.0)
    others = [name for name in healthy if name.startswith(('left_', 'right_'))]
    assert others and all(healthy[name] == jammed[name] or (
        math.isnan(healthy[name]) and math.isnan(jammed[name])) for name in others)


def test_a_metric_that_is_not_a_number_never_passes_its_limit():
    metrics = [Metric('peak_error_rad', Limit(None, 0.02)), Metric('rms_error_rad')]
    row = new_row(0, {}, metrics)
    judge(row, metrics, {'peak_error_rad': Value(math.nan), 'rms_error_rad': Value(0.1)})
    assert row['passed'] is False and row['failed_items'] == 'peak_error_rad'
    judge(row, metrics, {'peak_error_rad': Value(0.01), 'rms_error_rad': Value(math.nan)})
    assert row['passed'] is True and row['margin.peak_error_rad'] == 0.02 - 0.01
