"""The degradation as a ProgPy model: its events, and ProgPy's UKF and Monte Carlo on it.

The truth is a degradation growing at a known constant rate, observed with a known
noise: the filtered rate and the predicted time to failure are checked against the
analytic ones (the failed threshold minus the value, over the rate).
"""

from eha_ros.health.progpy_model import DegradationModel, track
from eha_ros.health.verdicts import THRESHOLDS
import numpy as np
import pytest


def test_the_event_state_is_the_margin_left_to_the_failed_threshold():
    model = DegradationModel(name='friction_factor')
    failed = THRESHOLDS['friction_factor'][1]
    for value, left in ((1.0, 1.0), ((1.0 + failed) / 2, 0.5), (failed, 0.0), (9.0, 0.0)):
        x = model.StateContainer({'damage': model.damage(value), 'rate': 0.0})
        assert model.event_state(x)['failed'] == pytest.approx(left)
        assert bool(model.threshold_met(x)['failed']) == (value >= failed)
    gain = DegradationModel(name='torque_motor_factor')
    x = gain.StateContainer({'damage': gain.damage(0.8), 'rate': 0.0})  # failed at 0.6
    assert gain.event_state(x)['failed'] == pytest.approx(0.5)
    bias = DegradationModel(name='sensor_bias_rad')
    x = bias.StateContainer({'damage': bias.damage(-THRESHOLDS['sensor_bias_rad'][1] / 4),
                             'rate': 0.0})
    assert bias.event_state(x)['failed'] == pytest.approx(0.75)
    with pytest.raises(ValueError, match='continuous'):
        DegradationModel(name='jam').initialize()


@pytest.mark.parametrize('name, start, rate', [('friction_factor', 1.0, 0.05),
                                               ('torque_motor_factor', 1.0, -0.01)])
def test_the_ukf_tracks_the_rate_and_the_predictor_gives_the_time_to_failure(
        name, start, rate):
    rng = np.random.default_rng(0)
    times = np.arange(0.0, 21.0, 2.0)  # operating hours between identification runs
    noise = 0.01
    values = start + rate * times + rng.normal(0.0, noise, len(times))
    result = track(name, times, values, [noise] * len(times), rate_noise=1e-4,
                   horizon=200.0)
    margin = THRESHOLDS[name][1] - start
    assert result['rate'] * margin == pytest.approx(rate, rel=0.05)
    expected = (THRESHOLDS[name][1] - (start + rate * times[-1])) / rate
    assert result['reached'] == 1.0
    assert result['time_to_failure'] == pytest.approx(expected, rel=0.1)


def test_a_degradation_that_does_not_grow_has_no_time_to_failure():
    times = np.arange(0.0, 11.0, 1.0)
    result = track('leakage_m3_per_s_pa', times, np.full(len(times), 1e-14),
                   [1e-15] * len(times), rate_noise=1e-4, horizon=100.0)
    assert result['time_to_failure'] is None
    assert result['rate'] == pytest.approx(0.0, abs=1e-3)


def test_the_time_to_failure_is_found_to_a_fraction_of_the_horizon():
    # Exact estimates of a linear growth: 1.5, 2.0, 2.5 at 0, 10, 20 h reach the failed
    # 3.0 at 30 h, 10 h after the last. The Monte Carlo steps are a 2000th of the
    # horizon: the event is found to within a step or two (the futures' rates spread).
    horizon = 100.0
    result = track('friction_factor', [0.0, 10.0, 20.0], [1.5, 2.0, 2.5], [1e-3] * 3,
                   rate_noise=1e-4, horizon=horizon)
    assert result['rate'] * 2.0 == pytest.approx(0.05, rel=1e-3)
    assert result['time_to_failure'] == pytest.approx(10.0, abs=2 * horizon / 2000)
