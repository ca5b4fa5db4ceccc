"""The signal analysis and the JSBSim fit on synthetic signals with known answers."""

import math
import xml.etree.ElementTree as ElementTree

from eha_ros.sim.characterization_analysis import (crossing, fit_sine, hysteresis_width,
                                                   max_window_slope, step_figures)
from eha_ros.sim.characterization_jsbsim import fit_lag_per_s, jsbsim_actuator_xml
import numpy as np
import pytest


def test_fit_sine_recovers_gain_and_phase_despite_offset_drift_and_harmonics():
    t = np.arange(1, 2001) * 1e-3  # two periods at 1 Hz
    w = 2.0 * math.pi
    signal = (0.7 * np.sin(w * t - 0.6) + 0.3 + 0.05 * t
              + 0.2 * np.sin(3 * w * t + 1.0))
    phasor = fit_sine(t, signal, 1.0)
    assert abs(phasor) == pytest.approx(0.7, rel=1e-3)
    assert math.atan2(phasor.imag, phasor.real) == pytest.approx(-0.6, abs=1e-3)


@pytest.mark.parametrize('frequency_hz', [250.0, 400.0, 499.0])
def test_fit_sine_near_nyquist_fits_no_aliased_harmonic(frequency_hz):
    # At 250 Hz sampled every 1 ms the third harmonic (750 Hz) is sampled as -250 Hz:
    # fitted, it would take half of the fundamental. Only harmonics below 500 Hz count.
    t = np.arange(1, 1001) * 1e-3
    signal = 0.8 * np.sin(2.0 * math.pi * frequency_hz * t + 0.3) + 0.1
    phasor = fit_sine(t, signal, frequency_hz)
    assert abs(phasor) == pytest.approx(0.8, rel=1e-9)
    assert math.atan2(phasor.imag, phasor.real) == pytest.approx(0.3, abs=1e-9)


def test_crossing_interpolates_in_log_frequency_and_reports_none_otherwise():
    f = np.array([1.0, 10.0])
    assert crossing(f, np.array([0.0, -6.0]), -3.0) == pytest.approx(math.sqrt(10.0))
    assert crossing(f, np.array([0.0, -1.0]), -3.0) is None
    assert crossing(f, np.array([-4.0, -6.0]), -3.0) is None


def test_max_window_slope_is_the_sustained_rate():
    t = np.arange(1000) * 1e-3
    y = np.minimum(t * 200.0, 50.0)  # 200/s until 50, then holds
    assert max_window_slope(t, y, 0.02) == pytest.approx(200.0)
    assert max_window_slope(t, -y, 0.02, sign=-1.0) == pytest.approx(200.0)


def test_step_figures_of_a_first_order_lag():
    tau = 0.05
    t = np.arange(0, 2000) * 1e-3
    y = 2.0 * (1.0 - np.exp(-t / tau))
    figures = step_figures(t, y, 0.0, 2.0, 0.05)
    assert figures['rise_time_s'] == pytest.approx(tau * math.log(9.0), rel=1e-3)
    assert figures['settling_time_s'] == pytest.approx(tau * math.log(20.0), abs=1.5e-3)
    assert figures['overshoot_pct'] == 0.0
    assert figures['steady_state_error'] < 1e-9


def test_hysteresis_width_of_a_backlash():
    amplitude, half_width = 2.0, 0.1
    command = np.concatenate([np.linspace(amplitude, -amplitude, 401),
                              np.linspace(-amplitude, amplitude, 401)[1:]])
    response, output = [], amplitude - half_width
    for c in command:  # backlash: the output follows once the input is half_width away
        output = min(max(output, c - half_width), c + half_width)
        response.append(output)
    assert hysteresis_width(command, np.array(response), amplitude) == pytest.approx(
        2.0 * half_width, rel=1e-9)


def test_fit_lag_recovers_a_first_order_lag_and_the_xml_is_well_formed():
    f = np.geomspace(0.1, 10.0, 15)
    c1 = 25.0
    response = c1 / (1j * 2.0 * math.pi * f + c1)
    fitted = fit_lag_per_s(f, np.abs(response), np.degrees(np.angle(response)))
    assert fitted == pytest.approx(c1, rel=1e-4)
    xml = jsbsim_actuator_xml({'lag_per_s': fitted, 'rate_limit_deg_s': 283.4,
                               'deadband_width_deg': 0.0, 'hysteresis_width_deg': 0.21,
                               'amplitude_deg': 1.0}, 'left_tab')
    element = ElementTree.fromstring(xml)
    assert element.tag == 'actuator' and element.get('name') == 'fcs/left_tab-actuator'
    assert float(element.find('lag').text) == pytest.approx(c1, rel=1e-3)
    assert float(element.find('rate_limit').text) == pytest.approx(283.4)
    assert float(element.find('hysteresis_width').text) == pytest.approx(0.21)
    assert element.find('deadband_width') is not None
