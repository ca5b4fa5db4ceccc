"""eha_demo's summary of a run: settle time and the peak error after it."""

import math

from eha_ros.cli.demo import _peak_text, summarize
from eha_ros.sim.scenario import load_scenario


def test_a_run_that_settles_gives_its_settle_time_and_peak_error():
    case = load_scenario('paper_fig4')  # 20 deg step at 0 s, the load from 0.5 s
    final = case.command.value(case.duration_s)
    times = [k * 0.01 for k in range(150)]
    # Inside the 2 % band from 0.2 s on, 0.1 % off the command until the load, then 1 %.
    angles = [final * (0.5 if t < 0.2 else 0.999 if t < 0.5 else 0.99) for t in times]
    settle, peak, band = summarize(case, times, angles)
    assert band == 0.02 * abs(final)
    assert math.isclose(settle, 0.2) and math.isclose(peak, 0.01 * abs(final))
    assert _peak_text(settle, peak) == f'{math.degrees(peak):.3f} deg'


def test_a_run_that_never_settles_says_so_and_has_no_peak_error():
    case = load_scenario('paper_fig4')
    times = [k * 0.01 for k in range(150)]
    settle, peak, _ = summarize(case, times, [0.0] * len(times))
    assert settle is None and math.isnan(peak)
    assert _peak_text(settle, peak) == 'none (not settled)'
